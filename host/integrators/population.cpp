#include "population.h"

#include <algorithm>
#include <cmath>

namespace mlt {

int parallel_width(const DeviceInfo& d, size_t work_group) {
    bool gpu = (d.type & CL_DEVICE_TYPE_GPU) != 0;
    double waves = gpu ? 16 : 8;
    return (int)std::max(1.0, (double)std::max<cl_uint>(1, d.compute_units) * (double)std::max<size_t>(1, work_group) * waves);
}

PopulationRule population_rule(const DeviceInfo& d, size_t work_group, size_t bytes_per_chain) {
    PopulationRule r;
    r.mutations_per_chain = kMutationsPerChain;
    r.min_chains = parallel_width(d, work_group);
    double mem = (double)std::min<cl_ulong>(d.global_mem / 4, d.max_alloc) / (double)std::max<size_t>(1, bytes_per_chain);
    r.max_chains = (int)std::clamp(mem, 1.0, 16777216.0);
    r.min_chains = std::min(r.min_chains, r.max_chains);
    return r;
}

int pssmlt_chains(const PopulationRule& r, double mutations) {
    double n = mutations / r.mutations_per_chain;
    n = std::clamp(n, (double)r.min_chains, (double)r.max_chains);
    return (int)std::max(1.0, std::floor(n));
}

}  // namespace mlt
