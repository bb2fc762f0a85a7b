// population.h: how many chains a device runs. See docs/pmc.md ("Population")
// for the measurements behind the rule.
#pragma once
#include <cstddef>
#include <string>

#include "device.h"

namespace mlt {

// Mutations each PSSMLT chain should get (docs/pmc.md, "Population").
constexpr double kMutationsPerChain = 50000;
// Chain mutations per second as a fraction of bootstrap paths per second (the
// bootstrap is timed before the population is chosen under --time).
constexpr double kMutationRateOfPathRate = 0.7;

// Work-items that keep the device busy: compute units x the kernel's
// work-group size x waves (CPU devices: 8 groups per core; GPUs: 16 warps
// or wavefronts per compute unit).
int parallel_width(const DeviceInfo& d, size_t work_group);

struct PopulationRule {
    double mutations_per_chain = 0;  // each chain should make at least this many
    int min_chains = 0;              // parallel_width
    int max_chains = 0;              // from device memory
};
PopulationRule population_rule(const DeviceInfo& d, size_t work_group, size_t bytes_per_chain);

// PSSMLT: chains for a render expected to make `mutations` mutations on this
// device: mutations / mutations_per_chain, at least the parallel width and at
// most what memory allows.
int pssmlt_chains(const PopulationRule& r, double mutations);

}  // namespace mlt
