#include "chains.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "error.h"

namespace mlt {

MutationParams MutationMixture::params(int dims) const {
    MutationParams p{};
    p.jump_cap2 = jump_cap * jump_cap;
    MLT_CHECK(!kinds.empty() && kinds.size() <= MAX_KINDS && weights.size() == kinds.size(), "mixture size");
    double acc = 0;
    for (size_t k = 0; k < kinds.size(); ++k) {
        acc += weights[k];
        p.cdf[k] = (float)acc;
        p.lo[k] = kinds[k].lo;
        p.hi[k] = kinds[k].hi;
    }
    p.cdf[kinds.size() - 1] = 1.0f;
    for (size_t k = kinds.size(); k < MAX_KINDS; ++k) p.cdf[k] = 1.0f;
    p.num_kinds = (int)kinds.size();
    p.dims = dims;
    return p;
}

MutationMixture default_mixture(const RenderSettings& st) {
    MutationMixture m;
    m.kinds.push_back({"large", 0, 0});
    std::stringstream ss(st.small_steps);
    std::string tok;
    while (std::getline(ss, tok, ',')) {
        auto c = tok.find(':');
        char* e1 = nullptr;
        char* e2 = nullptr;
        double lo = c == std::string::npos ? 0 : std::strtod(tok.substr(0, c).c_str(), &e1);
        double hi = c == std::string::npos ? 0 : std::strtod(tok.substr(c + 1).c_str(), &e2);
        if (c == std::string::npos || *e1 || *e2 || !(lo > 0 && hi > lo && hi < 0.5))
            throw InputError("--small-steps '" + st.small_steps + "': expected lo:hi pairs with 0 < lo < hi < 0.5");
        char name[64];
        std::snprintf(name, sizeof name, "small[%g,%g]", lo, hi);
        m.kinds.push_back({name, (float)lo, (float)hi});
    }
    if (m.kinds.size() < 2 || m.kinds.size() > MAX_KINDS)
        throw InputError("--small-steps: between 1 and " + std::to_string(MAX_KINDS - 1) + " small-step kinds");
    if (!(st.large_step >= 0 && st.large_step <= 1)) throw InputError("--large-step must be in [0, 1]");
    m.jump_cap = (float)st.jump_cap;
    m.weights.push_back(st.large_step);
    for (size_t k = 1; k < m.kinds.size(); ++k) m.weights.push_back((1.0 - st.large_step) / (m.kinds.size() - 1));
    return m;
}

void KindTotals::add(const KindStats& s) {
    proposed += s.proposed; accepted += s.accepted; sum_accept += s.sum_accept; sum_jump2 += s.sum_jump2;
    sum_jump += s.sum_jump; sum_f += s.sum_f_proposed; zero_f += s.zero_f;
}
void KindTotals::add(const KindTotals& o) {
    proposed += o.proposed; accepted += o.accepted; sum_accept += o.sum_accept; sum_jump2 += o.sum_jump2;
    sum_jump += o.sum_jump; sum_f += o.sum_f; zero_f += o.zero_f;
}

size_t ChainPipeline::bytes_per_chain(int dims) {
    // u and u' vectors, state, proposal, two splat records
    return 2 * sizeof(float) * dims + sizeof(ChainState) + sizeof(Proposal) + 2 * sizeof(SplatRecord) + sizeof(unsigned);
}

int ChainPipeline::default_chains(const DeviceInfo& d, int dims, size_t npix) {
    // Enough work items to fill the device (8192 per CPU compute unit, 4096 per
    // GPU compute unit, at least 16384), capped by a quarter of device memory and
    // by a quarter of the pixel count, so that small images still get long chains.
    bool gpu = (d.type & CL_DEVICE_TYPE_GPU) != 0;
    double n = (double)d.compute_units * (gpu ? 4096 : 8192);
    n = std::clamp(n, 16384.0, 1048576.0);
    n = std::min(n, std::max(1024.0, (double)npix / 4));
    double mem_cap = (double)std::min<cl_ulong>(d.global_mem / 4, d.max_alloc) / bytes_per_chain(dims);
    return (int)std::max(1024.0, std::min(n, mem_cap));
}

static int path_dims(int max_depth) { return CAMERA_DIMS + PATH_DIMS * std::max(0, max_depth); }

ChainPipeline::ChainPipeline(Device& dev, const Scene& scene, const FlatBvh& bvh, const RenderSettings& st, int n_chains,
                             BuildStats* build)
    : dev_(dev),
      gs_(dev, scene, bvh, make_scene_info(scene, bvh, st.max_depth, st.rr_depth, make_filter(st.filter))),
      prog_(dev.program("chains.cl", program_defines(scene, st.features == "generic"), build)),
      n_(n_chains),
      dims_(path_dims(st.max_depth)),
      npix_((size_t)scene.camera.width * scene.camera.height) {
    size_t n = (size_t)n_;
    u_ = dev.alloc(n * dims_ * sizeof(float), nullptr, "chain states u");
    u_prop_ = dev.alloc(n * dims_ * sizeof(float), nullptr, "chain proposals u'");
    states_ = dev.alloc(n * sizeof(ChainState), nullptr, "chain states");
    proposals_ = dev.alloc(n * sizeof(Proposal), nullptr, "proposals");
    records_ = dev.alloc(2 * n * sizeof(SplatRecord), nullptr, "splat records");
    stats_ = dev.alloc(MAX_KINDS * sizeof(KindStats), nullptr, "kind statistics");
    params_ = dev.alloc(sizeof(MutationParams), nullptr, "mutation parameters");
    film_ = dev.alloc(npix_ * 3 * sizeof(float), nullptr, "film");
    ray_count_ = dev.alloc(sizeof(cl_uint), nullptr, "ray counter");
    seed_idx_ = dev.alloc(n * sizeof(unsigned), nullptr, "seed indices");
    bytes_ = n * bytes_per_chain(dims_) + npix_ * 3 * sizeof(float) + gs_.bytes;
}

void ChainPipeline::read_rays() {
    cl_uint r = 0;
    dev_.read(ray_count_, &r, sizeof r);
    dev_.fill_zero(ray_count_);
    rays_ += r;
}

std::vector<float> ChainPipeline::bootstrap(unsigned key, unsigned first, int n) {
    std::vector<float> f(n);
    cl_kernel k = prog_.kernel("bootstrap");
    const int chunk = 1 << 18;  // keeps the 32-bit ray counter and the buffer small
    if (f_out_cap_ < std::min(n, chunk)) {
        f_out_cap_ = std::min(n, chunk);
        f_out_ = dev_.alloc((size_t)f_out_cap_ * sizeof(float), nullptr, "bootstrap F");
    }
    for (int off = 0; off < n; off += chunk) {
        int m = std::min(chunk, n - off);
        cl_uint i = gs_.bind(k, 0);
        set_arg(k, i++, (cl_uint)key);
        set_arg(k, i++, (cl_uint)(first + off));
        set_arg(k, i++, (cl_int)m);
        set_arg(k, i++, f_out_);
        set_arg(k, i++, ray_count_);
        dev_.run(k, m);
        dev_.read(f_out_, f.data() + off, m * sizeof(float));
        read_rays();
    }
    return f;
}

void ChainPipeline::seed(const std::vector<unsigned>& seed_index, unsigned key, unsigned rng_seed) {
    int n = (int)seed_index.size();
    MLT_CHECK(n <= n_, "more seeds than chains");
    if (n == 0) return;
    dev_.write(seed_idx_, seed_index.data(), n * sizeof(unsigned));
    cl_kernel k = prog_.kernel("seed_chains");
    cl_uint i = gs_.bind(k, 0);
    set_arg(k, i++, seed_idx_);
    set_arg(k, i++, (cl_int)n);
    set_arg(k, i++, (cl_uint)key);
    set_arg(k, i++, (cl_int)dims_);
    set_arg(k, i++, (cl_uint)rng_seed);
    set_arg(k, i++, u_);
    set_arg(k, i++, states_);
    dev_.run(k, n);
}

void ChainPipeline::set_mixture(const MutationMixture& m) {
    MutationParams p = m.params(dims_);
    num_kinds_ = p.num_kinds;
    dev_.write(params_, &p, sizeof p);
}

void ChainPipeline::step(int n, float scale, double* times) {
    bool prof = times != nullptr;
    cl_kernel km = prog_.kernel("mutate");
    set_arg(km, 0, params_);
    set_arg(km, 1, u_);
    set_arg(km, 2, u_prop_);
    set_arg(km, 3, states_);
    set_arg(km, 4, (cl_int)n);
    double t0 = dev_.run(km, n, prof);

    cl_kernel ke = prog_.kernel("evaluate");
    cl_uint i = gs_.bind(ke, 0);
    set_arg(ke, i++, u_prop_);
    set_arg(ke, i++, (cl_int)dims_);
    set_arg(ke, i++, proposals_);
    set_arg(ke, i++, (cl_int)n);
    set_arg(ke, i++, ray_count_);
    double t1 = dev_.run(ke, n, prof);

    cl_kernel ka = prog_.kernel("accept");
    set_arg(ka, 0, params_);
    set_arg(ka, 1, u_);
    set_arg(ka, 2, u_prop_);
    set_arg(ka, 3, states_);
    set_arg(ka, 4, proposals_);
    set_arg(ka, 5, records_);
    set_arg(ka, 6, stats_);
    set_arg(ka, 7, (cl_int)dims_);
    set_arg(ka, 8, (cl_int)n);
    double t2 = dev_.run(ka, n, prof);

    cl_kernel ks = prog_.kernel("splat");
    set_arg(ks, 0, gs_.info);
    set_arg(ks, 1, records_);
    set_arg(ks, 2, (cl_int)(2 * n));
    set_arg(ks, 3, scale);
    set_arg(ks, 4, film_);
    double t3 = dev_.run(ks, 2 * (size_t)n, prof);
    if (times) { times[0] += t0; times[1] += t1; times[2] += t2; times[3] += t3; }
}

std::vector<KindTotals> ChainPipeline::flush(std::vector<double>& film) {
    std::vector<float> f(npix_ * 3);
    dev_.read(film_, f.data(), f.size() * sizeof(float));
    dev_.fill_zero(film_);
    for (size_t i = 0; i < f.size(); ++i) film[i] += f[i];
    KindStats ks[MAX_KINDS];
    dev_.read(stats_, ks, sizeof ks);
    dev_.fill_zero(stats_);
    read_rays();
    std::vector<KindTotals> out(num_kinds_);
    for (int k = 0; k < num_kinds_; ++k) out[k].add(ks[k]);
    return out;
}

unsigned ChainPipeline::longest_rejection_run() {
    std::vector<ChainState> s(n_);
    dev_.read(states_, s.data(), s.size() * sizeof(ChainState));
    unsigned m = 0;
    for (const auto& c : s) m = std::max(m, std::max(c.longest_run, c.run));
    return m;
}

}  // namespace mlt
