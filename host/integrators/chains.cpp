#include "chains.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "error.h"
#include "shared/mutation.h"

namespace mlt {

double MutationKind::sigma() const { return std::sqrt(std::ldexp((double)var_units, -VAR_UNIT_BITS)); }
double MutationKind::cam_sigma() const { return std::sqrt(std::ldexp((double)cam_var_units, -VAR_UNIT_BITS)); }

static unsigned var_units_of(double sigma) {
    return (unsigned)std::clamp(std::round(std::ldexp(sigma * sigma, VAR_UNIT_BITS)), 1.0, 4294967295.0);
}

MutationKind small_step_kind(double sigma) {
    MutationKind k;
    k.var_units = k.cam_var_units = var_units_of(sigma);
    char name[64];
    std::snprintf(name, sizeof name, "small[%.3g]", k.sigma());
    k.name = name;
    return k;
}

MutationKind film_step_kind(double sigma, const std::string& label) {
    MutationKind k;
    k.cam_var_units = var_units_of(sigma);
    k.name = "film[" + label + "]";
    return k;
}

MutationParams MutationMixture::params() const {
    MutationParams p{};
    p.jump_cap2 = jump_cap * jump_cap;
    MLT_CHECK(!kinds.empty() && kinds.size() <= MAX_KINDS && weights.size() == kinds.size(), "mixture size");
    double acc = 0;
    for (size_t k = 0; k < kinds.size(); ++k) {
        acc += weights[k];
        p.cdf[k] = (float)acc;
        p.var_units[k] = kinds[k].var_units;
        p.cam_var_units[k] = kinds[k].cam_var_units;
    }
    p.cdf[kinds.size() - 1] = 1.0f;
    for (size_t k = kinds.size(); k < MAX_KINDS; ++k) p.cdf[k] = 1.0f;
    p.num_kinds = (int)kinds.size();
    return p;
}

// "0.01" or "1/128".
static bool parse_sigma(const std::string& tok, double* out) {
    char* e = nullptr;
    auto slash = tok.find('/');
    if (slash == std::string::npos) {
        *out = std::strtod(tok.c_str(), &e);
        return !tok.empty() && *e == 0;
    }
    std::string num = tok.substr(0, slash), den = tok.substr(slash + 1);
    char* e2 = nullptr;
    double a = std::strtod(num.c_str(), &e), b = std::strtod(den.c_str(), &e2);
    if (num.empty() || den.empty() || *e || *e2 || !(b != 0)) return false;
    *out = a / b;
    return true;
}

MutationMixture default_mixture(const RenderSettings& st, int image_width) {
    MutationMixture m;
    m.kinds.push_back({"large", 0});
    const std::string small_steps = st.small_steps_or_default();
    const double large_step = st.large_step_or_default();
    std::stringstream ss(small_steps == "none" ? "" : small_steps);
    std::string tok;
    while (std::getline(ss, tok, ',')) {
        double sigma = 0;
        // sigma^2 in 2^-36 units must be at least one unit and fit 32 bits: 3.8e-6 <= sigma < 0.25.
        if (!parse_sigma(tok, &sigma) || !(sigma >= 4e-6 && sigma < 0.25))
            throw InputError("--small-steps '" + small_steps +
                             "': expected standard deviations s,s,... (a number or 1/N) with 4e-6 <= s < 0.25");
        m.kinds.push_back(small_step_kind(sigma));
    }
    const double width = std::max(1, image_width);
    if (st.film_steps.empty()) {
        // 2 and 8 pixels, no more than an eighth of a small image's width.
        for (double px : {2.0, 8.0}) {
            char label[32];
            px = std::min(px, width / 8);
            std::snprintf(label, sizeof label, "%gpx", px);
            m.kinds.push_back(film_step_kind(px / width, label));
        }
    }
    std::stringstream fs(st.film_steps == "none" ? "" : st.film_steps);
    while (std::getline(fs, tok, ',')) {
        double px = 0;
        if (!parse_sigma(tok, &px) || !(px > 0 && px / width >= 4e-6 && px / width < 0.25))
            throw InputError("--film-steps '" + st.film_steps +
                             "': expected standard deviations in pixels p,p,... with 0 < p < width / 4");
        m.kinds.push_back(film_step_kind(px / width, tok + "px"));
    }
    if (m.kinds.size() < 2 || m.kinds.size() > MAX_KINDS)
        throw InputError("--small-steps: between 1 and " + std::to_string(MAX_KINDS - 1) + " small-step kinds");
    if (!(large_step >= 0 && large_step <= 1)) throw InputError("--large-step must be in [0, 1]");
    m.jump_cap = (float)st.jump_cap;
    m.weights.push_back(large_step);
    for (size_t k = 1; k < m.kinds.size(); ++k) m.weights.push_back((1.0 - large_step) / (m.kinds.size() - 1));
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

RngKey chain_rng_key(unsigned seed, int device_index) {
    // Philox mixes its key: the seed and the device index are used as they are.
    return RngKey{seed, 0x6d6c7400u + (unsigned)device_index};
}

size_t ChainPipeline::bytes_per_chain(int dims) {
    // Lazy rows (value + stamp, and their backups for rejection), state,
    // proposal, seed index; the two splat records of step() are allocated only
    // when the staged path is used.
    return (size_t)dims * 2 * (sizeof(float) + sizeof(cl_ulong)) + sizeof(ChainState) + sizeof(Proposal) +
           sizeof(unsigned);
}

static int path_dims(int max_depth) { return CAMERA_DIMS + PATH_DIMS * std::max(0, max_depth); }

static std::string chain_defines(const Scene& scene, const RenderSettings& st) {
    std::string d = program_defines(scene, st.features == "generic");
    if (st.integrator == "mmlt") d += " -DMMLT";
    if (st.integrator == "mmlt" && st.path_class) d += " -DPATH_CLASS=" + std::to_string(st.path_class);
    return d;
}

ChainPipeline::ChainPipeline(Device& dev, const Scene& scene, const FlatBvh& bvh, const RenderSettings& st, RngKey key,
                             BuildStats* build)
    : dev_(dev),
      gs_(dev, scene, bvh, make_scene_info(scene, bvh, st.max_depth, st.rr_depth, make_filter(st.filter))),
      prog_(dev.program("integrators/chains.cl", chain_defines(scene, st), build)),
      dims_(st.integrator == "mmlt" ? bd_dims(std::max(0, st.max_depth)) : path_dims(st.max_depth)),
      width_(scene.camera.width),
      height_(scene.camera.height),
      npix_((size_t)scene.camera.width * scene.camera.height),
      key_(key) {
    stats_ = dev.alloc(MAX_KINDS * sizeof(KindStats), nullptr, "kind statistics");
    params_ = dev.alloc(sizeof(MutationParams), nullptr, "mutation parameters");
    film_ = dev.alloc(2 * npix_ * 3 * sizeof(float), nullptr, "film");  // the even and the odd chains' images
    ray_count_ = dev.alloc(sizeof(cl_uint), nullptr, "ray counter");
    dev.fill_zero(stats_);
    dev.fill_zero(film_);
    dev.fill_zero(ray_count_);
    bytes_ = 2 * npix_ * 3 * sizeof(float) + gs_.bytes;
    if (st.integrator == "mmlt") {
        mmlt_ = true;
        depths_ = std::max(0, st.max_depth) + 1;
        std::vector<float> ones(2 * depths_, 1.0f);  // [half][depth] (chains.cl)
        depth_weight_ = dev.alloc(ones.size() * sizeof(float), ones.data(), "MMLT depth weights");
        depth_f_ = dev.alloc(depths_ * sizeof(float), nullptr, "MMLT depth sums");
        depth_n_ = dev.alloc(depths_ * sizeof(cl_uint), nullptr, "MMLT depth counts");
        dev.fill_zero(depth_f_);
        dev.fill_zero(depth_n_);
    }
}

void ChainPipeline::set_depth_weights(const std::vector<float>& w) {
    MLT_CHECK(mmlt_ && (int)w.size() == 2 * depths_, "depth weights");
    dev_.write(depth_weight_, w.data(), w.size() * sizeof(float));
}

void ChainPipeline::flush_depths(std::vector<double>& sum_f, std::vector<double>& count) {
    MLT_CHECK(mmlt_, "depth statistics");
    std::vector<float> f(depths_);
    std::vector<cl_uint> n(depths_);
    dev_.read(depth_f_, f.data(), f.size() * sizeof(float));
    dev_.read(depth_n_, n.data(), n.size() * sizeof(cl_uint));
    dev_.fill_zero(depth_f_);
    dev_.fill_zero(depth_n_);
    sum_f.resize(depths_, 0.0);
    count.resize(depths_, 0.0);
    for (int d = 0; d < depths_; ++d) { sum_f[d] += f[d]; count[d] += n[d]; }
}

void ChainPipeline::set_population(int n_chains) {
    MLT_CHECK(n_ == 0, "the population is set once");
    MLT_CHECK(n_chains > 0, "population size");
    n_ = n_chains;
    size_t n = (size_t)n_, cells = n * dims_;
    u_ = dev_.alloc(cells * sizeof(float), nullptr, "chain sample values");
    stamp_ = dev_.alloc(cells * sizeof(cl_ulong), nullptr, "chain sample stamps");
    bu_ = dev_.alloc(cells * sizeof(float), nullptr, "chain sample backups");
    bstamp_ = dev_.alloc(cells * sizeof(cl_ulong), nullptr, "chain stamp backups");
    states_ = dev_.alloc(n * sizeof(ChainState), nullptr, "chain states");
    proposals_ = dev_.alloc(n * sizeof(Proposal), nullptr, "proposals");
    seed_idx_ = dev_.alloc(n * sizeof(unsigned), nullptr, "seed indices");
    // Stamps 0 and clocks 0: every coordinate is older than a chain's first
    // seeding and is drawn fresh when first read.
    dev_.fill_zero(stamp_);
    dev_.fill_zero(states_);
    bytes_ += n * bytes_per_chain(dims_);
    // Seeding reads the layout (stride) before any mixture is set.
    MutationMixture only_large;
    only_large.kinds = {{"large", 0}};
    only_large.weights = {1.0};
    set_mixture(only_large);
}

size_t ChainPipeline::work_group() { return dev_.preferred_local(prog_.kernel("chain_steps")); }

void ChainPipeline::read_rays() {
    cl_uint r = 0;
    dev_.read(ray_count_, &r, sizeof r);
    dev_.fill_zero(ray_count_);
    rays_ += r;
}

cl_uint ChainPipeline::bind_rows(cl_kernel k, cl_uint i) {
    set_arg(k, i++, u_);
    set_arg(k, i++, stamp_);
    set_arg(k, i++, bu_);
    set_arg(k, i++, bstamp_);
    return i;
}

std::vector<float> ChainPipeline::bootstrap(unsigned gen, unsigned first, int n, int depth) {
    MLT_CHECK(depth < 0 || (mmlt_ && depth < depths_), "bootstrap depth");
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
        set_arg(k, i++, (cl_uint)key_.k0);
        set_arg(k, i++, (cl_uint)key_.k1);
        set_arg(k, i++, (cl_uint)gen);
        set_arg(k, i++, (cl_uint)(first + off));
        set_arg(k, i++, (cl_int)m);
        set_arg(k, i++, (cl_int)depth);
        set_arg(k, i++, f_out_);
        set_arg(k, i++, ray_count_);
        dev_.run(k, m);
        dev_.read(f_out_, f.data() + off, m * sizeof(float));
        read_rays();
    }
    return f;
}

void ChainPipeline::seed(const std::vector<unsigned>& seed_index, unsigned gen) {
    int n = (int)seed_index.size();
    MLT_CHECK(n <= n_, "more seeds than chains (or no population set)");
    if (n == 0) return;
    dev_.write(seed_idx_, seed_index.data(), n * sizeof(unsigned));
    cl_kernel k = prog_.kernel("seed_chains");
    cl_uint i = gs_.bind(k, 0);
    set_arg(k, i++, params_);
    set_arg(k, i++, seed_idx_);
    set_arg(k, i++, (cl_int)n);
    set_arg(k, i++, (cl_uint)key_.k0);
    set_arg(k, i++, (cl_uint)key_.k1);
    set_arg(k, i++, (cl_uint)gen);
    i = bind_rows(k, i);
    set_arg(k, i++, states_);
    dev_.run(k, n);
}

void ChainPipeline::set_mixture(const MutationMixture& m) {
    MutationParams p = m.params();
    p.dims = dims_;
    p.stride = n_;
    p.width = width_;
    p.height = height_;
    p.key0 = key_.k0;
    p.key1 = key_.k1;
    num_kinds_ = p.num_kinds;
    dev_.write(params_, &p, sizeof p);
}
void ChainPipeline::run(int n, int steps, float scale) {
    if (n <= 0 || steps <= 0) return;
    cl_kernel k = prog_.kernel("chain_steps");
    cl_uint i = gs_.bind(k, 0);
    set_arg(k, i++, params_);
    i = bind_rows(k, i);
    set_arg(k, i++, states_);
    set_arg(k, i++, stats_);
    set_arg(k, i++, film_);
    set_arg(k, i++, ray_count_);
    set_arg(k, i++, (cl_int)n);
    set_arg(k, i++, (cl_int)steps);
    set_arg(k, i++, scale);
    if (mmlt_) {
        set_arg(k, i++, depth_weight_);
        set_arg(k, i++, depth_f_);
        set_arg(k, i++, depth_n_);
        // The work-group's depth sums in local memory when a quarter of it holds them (chains.cl).
        int nloc = (uint64_t)depths_ * 8 <= dev_.info().local_mem / 4 ? depths_ : 0;
        set_local_arg(k, i++, (size_t)nloc * sizeof(float));
        set_local_arg(k, i++, (size_t)nloc * sizeof(cl_uint));
        set_arg(k, i++, (cl_int)nloc);
        set_arg(k, i++, (cl_int)depths_);
    }
    dev_.run(k, n);
}

void ChainPipeline::step(int n, float scale, double* times) {
    bool prof = times != nullptr;
    if (records_.bytes() < 2 * (size_t)n_ * sizeof(SplatRecord))
        records_ = dev_.alloc(2 * (size_t)n_ * sizeof(SplatRecord), nullptr, "splat records");
    cl_kernel km = prog_.kernel("mutate");
    set_arg(km, 0, params_);
    set_arg(km, 1, states_);
    set_arg(km, 2, (cl_int)n);
    double t0 = dev_.run(km, n, prof);

    cl_kernel ke = prog_.kernel("evaluate");
    cl_uint i = gs_.bind(ke, 0);
    set_arg(ke, i++, params_);
    i = bind_rows(ke, i);
    set_arg(ke, i++, states_);
    set_arg(ke, i++, proposals_);
    set_arg(ke, i++, (cl_int)n);
    set_arg(ke, i++, ray_count_);
    double t1 = dev_.run(ke, n, prof);

    cl_kernel ka = prog_.kernel("accept");
    i = 0;
    set_arg(ka, i++, params_);
    i = bind_rows(ka, i);
    set_arg(ka, i++, states_);
    set_arg(ka, i++, proposals_);
    set_arg(ka, i++, records_);
    set_arg(ka, i++, stats_);
    set_arg(ka, i++, (cl_int)n);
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

std::vector<KindTotals> ChainPipeline::flush(std::vector<double>& film, std::vector<double>* even) {
    const size_t m = npix_ * 3;
    std::vector<float> f(2 * m);
    dev_.read(film_, f.data(), f.size() * sizeof(float));
    dev_.fill_zero(film_);
    for (size_t i = 0; i < m; ++i) film[i] += (double)f[i] + (double)f[m + i];
    if (even)
        for (size_t i = 0; i < m; ++i) (*even)[i] += f[i];
    KindStats ks[MAX_KINDS];
    dev_.read(stats_, ks, sizeof ks);
    dev_.fill_zero(stats_);
    read_rays();
    std::vector<KindTotals> out(num_kinds_);
    for (int k = 0; k < num_kinds_; ++k) out[k].add(ks[k]);
    return out;
}

std::vector<ChainState> ChainPipeline::states() {
    std::vector<ChainState> s(n_);
    dev_.read(states_, s.data(), s.size() * sizeof(ChainState));
    return s;
}

std::vector<float> ChainPipeline::values() {
    std::vector<float> v((size_t)n_ * dims_);
    dev_.read(u_, v.data(), v.size() * sizeof(float));
    return v;
}

unsigned ChainPipeline::longest_rejection_run() {
    unsigned m = 0;
    for (const auto& c : states()) m = std::max(m, std::max(c.longest_run, c.run));
    return m;
}

}  // namespace mlt
