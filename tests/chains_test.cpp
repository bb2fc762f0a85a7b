// Kernel-level tests of the chain stages with analytic targets read through the
// real lazy sampler (kernels/tests/mh_test.cl): the Gaussian small step, composition
// of pending steps, restoration on rejection, mixture selection, the
// Metropolis-Hastings acceptance, lazy chains against their targets; the
// fused launch against the four stage kernels on a real scene; the host's PMC
// resampling.
#include <cmath>
#include <cstdio>
#include <random>

#include "chain_render.h"
#include "chains.h"
#include "common.h"
#include "resample.h"
#include "shared/mutation.h"
#include "shared/sampling.h"

using namespace mlt;

namespace {

const int TARGET_GAUSSIAN = 0, TARGET_SWITCH = 1, TARGET_FLAT = 2, TARGET_ZERO = 3;
const uint KEY0 = 7, KEY1 = 11;

struct Stages {
    Device& dev = mlt_test::device();
    Program& prog = dev.program("tests/mh_test.cl", "");
    int n, dims;
    MutationParams p{};
    Buffer params, u, stamp, bu, bstamp, chains, proposals, records, stats, u0;
    Stages(int n_, int dims_) : n(n_), dims(dims_) {
        size_t cells = (size_t)n * dims;
        params = dev.alloc(sizeof(MutationParams), nullptr, "params");
        u = dev.alloc(cells * sizeof(float), nullptr, "u");
        stamp = dev.alloc(cells * sizeof(cl_ulong), nullptr, "stamps");
        bu = dev.alloc(cells * sizeof(float), nullptr, "u backups");
        bstamp = dev.alloc(cells * sizeof(cl_ulong), nullptr, "stamp backups");
        u0 = dev.alloc(cells * sizeof(float), nullptr, "u0");
        chains = dev.alloc(n * sizeof(ChainState), nullptr, "chains");
        proposals = dev.alloc(n * sizeof(Proposal), nullptr, "proposals");
        records = dev.alloc(2 * n * sizeof(SplatRecord), nullptr, "records");
        stats = dev.alloc(MAX_KINDS * sizeof(KindStats), nullptr, "stats");
        dev.fill_zero(stamp);
        dev.fill_zero(chains);
        dev.fill_zero(stats);
    }
    void set_mixture(const MutationMixture& m) {
        p = m.params();
        p.dims = dims;
        p.stride = n;
        p.width = p.height = 1;
        p.key0 = KEY0;
        p.key1 = KEY1;
        dev.write(params, &p, sizeof p);
    }
    cl_uint rows(cl_kernel k, cl_uint i) {
        set_arg(k, i++, u); set_arg(k, i++, stamp); set_arg(k, i++, bu); set_arg(k, i++, bstamp);
        return i;
    }
    // Starts every chain at values (dimension-major) with F = f0.
    void seed(const std::vector<float>& values, float f0) {
        dev.write(u0, values.data(), values.size() * sizeof(float));
        cl_kernel k = prog.kernel("seed_target");
        cl_uint i = 0;
        set_arg(k, i++, params); set_arg(k, i++, u0); set_arg(k, i++, (cl_int)dims); set_arg(k, i++, f0);
        i = rows(k, i);
        set_arg(k, i++, chains); set_arg(k, i++, (cl_int)n);
        dev.run(k, n);
    }
    void mutate() {
        cl_kernel k = prog.kernel("mutate");
        set_arg(k, 0, params); set_arg(k, 1, chains); set_arg(k, 2, (cl_int)n);
        dev.run(k, n);
    }
    void evaluate(int target, float a, float b) {
        cl_kernel k = prog.kernel("evaluate_target");
        cl_uint i = 0;
        set_arg(k, i++, params);
        i = rows(k, i);
        set_arg(k, i++, chains); set_arg(k, i++, proposals); set_arg(k, i++, (cl_int)n); set_arg(k, i++, (cl_int)target);
        set_arg(k, i++, a); set_arg(k, i++, b);
        dev.run(k, n);
    }
    void accept() {
        cl_kernel k = prog.kernel("accept");
        cl_uint i = 0;
        set_arg(k, i++, params);
        i = rows(k, i);
        set_arg(k, i++, chains); set_arg(k, i++, proposals); set_arg(k, i++, records); set_arg(k, i++, stats);
        set_arg(k, i++, (cl_int)n);
        dev.run(k, n);
    }
    void step(int target, float a, float b) { mutate(); evaluate(target, a, b); accept(); }
    template <typename T>
    std::vector<T> read(const Buffer& b, size_t count) {
        std::vector<T> v(count);
        dev.read(b, v.data(), count * sizeof(T));
        return v;
    }
    float value(const std::vector<float>& rows_u, int d, int i) const { return rows_u[(size_t)d * n + i]; }
    // The kind chain i draws at step t (the host runs mutate.cl's arithmetic).
    int kind(int i, uint t) const {
        return select_kind(p.cdf, p.num_kinds, rng_u01(KEY0, KEY1, (uint)i, t, DIM_KIND, RNG_CHAIN));
    }
};

MutationMixture mixture(double large, const std::vector<double>& sigmas, const std::vector<double>& small_weights) {
    MutationMixture m;
    m.kinds.push_back({"large", 0});
    m.weights.push_back(large);
    for (size_t k = 0; k < sigmas.size(); ++k) {
        m.kinds.push_back(small_step_kind(sigmas[k]));
        m.weights.push_back((1 - large) * small_weights[k]);
    }
    return m;
}

// n uniform values in [0, 1) (the rows chains start from).
std::vector<float> uniform_values(size_t n, unsigned seed) {
    std::vector<float> v(n);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> U(0, 1);
    for (float& x : v) x = U(rng);
    return v;
}

// Wrapped displacement b - a in [-0.5, 0.5).
double wrapped(double a, double b) {
    double d = b - a;
    return d - std::floor(d + 0.5);
}

// Chi-square of standard-normal samples over 24 equiprobable-ish bins in [-3, 3] plus both tails.
double normal_pvalue(const std::vector<double>& z, const char* what) {
    const int bins = 24;
    std::vector<double> obs(bins + 2, 0), ex(bins + 2, 0);
    auto cdf = [](double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); };
    for (double v : z) {
        int b = v < -3 ? 0 : (v >= 3 ? bins + 1 : 1 + std::min(bins - 1, (int)((v + 3) / 6 * bins)));
        obs[b] += 1;
    }
    ex[0] = cdf(-3);
    ex[bins + 1] = 1 - cdf(3);
    for (int b = 0; b < bins; ++b) ex[b + 1] = cdf(-3 + 6.0 * (b + 1) / bins) - cdf(-3 + 6.0 * b / bins);
    double chi2 = 0;
    int dof = -1;
    for (int b = 0; b < bins + 2; ++b) {
        double e = ex[b] * z.size();
        if (e < 5) continue;
        chi2 += (obs[b] - e) * (obs[b] - e) / e;
        ++dof;
    }
    double p = mlt_test::chi2_pvalue(chi2, dof);
    std::printf("%s: %zu samples, chi2 %.1f (%d dof), p %.3g\n", what, z.size(), chi2, dof, p);
    return p;
}

// One small step moves every coordinate the target reads by N(0, sigma^2) on
// the torus: the wrapped displacement over sigma is standard normal (so the
// proposal is symmetric) and every coordinate stays in [0, 1), including from
// the ends of the range.
TEST(Chains, SmallStepIsGaussianOnTheTorus) {
    const int n = 1 << 15, dims = 8;
    const double sigma = 1.0 / 64;
    Stages s(n, dims);
    s.set_mixture(mixture(0, {sigma}, {1}));
    std::vector<float> u0((size_t)n * dims);
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> U(0, 1);
    for (int d = 0; d < dims; ++d)
        for (int i = 0; i < n; ++i) u0[(size_t)d * n + i] = d == 0 ? 0x1.fffffep-1f : (d == 1 ? 0.0f : U(rng));
    s.seed(u0, 1.0f);
    s.step(TARGET_FLAT, (float)(dims - 1), 1e9f);  // dims 0..6, and 7 at step 0
    auto up = s.read<float>(s.u, u0.size());
    std::vector<double> z;
    size_t out_of_range = 0;
    for (size_t i = 0; i < up.size(); ++i) {
        if (!(up[i] >= 0.0f && up[i] < 1.0f)) ++out_of_range;
        z.push_back(wrapped(u0[i], up[i]) / sigma);
    }
    EXPECT_EQ(out_of_range, 0u) << "a mutated coordinate left [0,1)";
    EXPECT_GT(normal_pvalue(z, "one small step, displacement / sigma"), 1e-3);
    // Symmetry directly: as many moves up as down.
    double up_moves = 0;
    for (double v : z) up_moves += v > 0;
    EXPECT_NEAR(up_moves / z.size(), 0.5, 5 * 0.5 / std::sqrt((double)z.size()));
}

// Pending steps compose: a coordinate read only every 16th step has moved, when
// it is read again, by N(0, sum of the variances of the small steps in between)
// (the kinds drawn are known on the host: mutate.cl's arithmetic is shared);
// after a large step in between it is a fresh uniform, as an eager chain that
// redrew every coordinate would have it.
TEST(Chains, PendingStepsComposeAndLargeStepsRefresh) {
    const int n = 1 << 15, dims = 2, every = 16;
    Stages s(n, dims);
    s.set_mixture(mixture(0.02, {1.0 / 512, 1.0 / 128}, {0.5, 0.5}));
    std::vector<float> u0 = uniform_values((size_t)n * dims, 6);
    s.seed(u0, 1.0f);
    s.step(TARGET_FLAT, 1, (float)every);  // step 0 reads dims 0 and 1
    auto before = s.read<float>(s.u, u0.size());
    for (int t = 1; t <= every; ++t) s.step(TARGET_FLAT, 1, (float)every);  // dim 1 read again at step 16
    auto after = s.read<float>(s.u, u0.size());
    std::vector<double> z, fresh;
    for (int i = 0; i < n; ++i) {
        double var = 0;
        bool large = false;
        for (uint t = 1; t <= (uint)every; ++t) {
            int k = s.kind(i, t);
            if (k == KIND_LARGE) large = true;
            else var += std::ldexp((double)s.p.var_units[k], -VAR_UNIT_BITS);
        }
        double a = s.value(before, 1, i), b = s.value(after, 1, i);
        if (large) fresh.push_back(b);
        else z.push_back(wrapped(a, b) / std::sqrt(var));
    }
    EXPECT_GT(normal_pvalue(z, "16 pending small steps, displacement / sqrt(sum of variances)"), 1e-3);
    // Chains with a large step in between: uniform (chi-square over 16 bins).
    std::vector<double> h(16, 0);
    for (double v : fresh) h[std::min(15, (int)(v * 16))] += 1;
    double chi2 = 0, e = fresh.size() / 16.0;
    for (double o : h) chi2 += (o - e) * (o - e) / e;
    double p = mlt_test::chi2_pvalue(chi2, 15);
    std::printf("refreshed after a large step: %zu chains, chi2 %.1f, p %.3g\n", fresh.size(), chi2, p);
    ASSERT_GT(fresh.size(), 1000u);
    EXPECT_GT(p, 1e-3);
}

// A film step moves the camera coordinates by N(0, sigma_f^2) and keeps every
// path coordinate (CAMERA_DIMS and up) as it was; the path coordinates' own
// clock counts only the small steps, so one read after 16 mixed steps has
// moved by N(0, sum of the small steps' variances).
TEST(Chains, FilmStepsMoveOnlyTheCamera) {
    const int n = 1 << 15, dims = CAMERA_DIMS + 2, every = 16;
    const double sf = 1.0 / 64;
    Stages s(n, dims);
    MutationMixture m = mixture(0, {1.0 / 512}, {1});
    m.kinds.push_back(film_step_kind(sf, "test"));
    m.weights = {0.0, 0.5, 0.5};
    s.set_mixture(m);
    std::vector<float> u0 = uniform_values((size_t)n * dims, 8);
    s.seed(u0, 1.0f);
    // Reads dims 0 .. CAMERA_DIMS (camera and the first path coordinate) every
    // step, and the last path coordinate at steps 0 and 16.
    const float reads = (float)(CAMERA_DIMS + 1), last = (float)every;
    s.step(TARGET_FLAT, reads, last);
    auto before = s.read<float>(s.u, u0.size());
    std::vector<double> z_cam, z_path;
    size_t moved_by_film = 0;
    std::vector<float> prev = before;
    for (int t = 1; t <= every; ++t) {
        s.step(TARGET_FLAT, reads, last);
        auto now = s.read<float>(s.u, u0.size());
        for (int i = 0; i < n; ++i)
            if (s.kind(i, (uint)t) == 2) {  // the film step
                z_cam.push_back(wrapped(s.value(prev, 0, i), s.value(now, 0, i)) / sf);
                moved_by_film += s.value(prev, CAMERA_DIMS, i) != s.value(now, CAMERA_DIMS, i);
            }
        prev = now;
    }
    for (int i = 0; i < n; ++i) {
        double var = 0;
        for (uint t = 1; t <= (uint)every; ++t)
            if (s.kind(i, t) == 1) var += std::ldexp((double)s.p.var_units[1], -VAR_UNIT_BITS);
        if (var > 0) z_path.push_back(wrapped(s.value(before, dims - 1, i), s.value(prev, dims - 1, i)) / std::sqrt(var));
    }
    EXPECT_EQ(moved_by_film, 0u) << "a film step changed a path coordinate";
    EXPECT_GT(normal_pvalue(z_cam, "film steps, camera displacement / sigma_f"), 1e-3);
    EXPECT_GT(normal_pvalue(z_path, "path coordinate after 16 mixed steps / sqrt(small-step variances)"), 1e-3);
}

// A rejected proposal leaves the state exactly as it was (values and stamps),
// whatever the proposal read.
TEST(Chains, RejectionRestoresTheStateExactly) {
    const int n = 4096, dims = 12;
    Stages s(n, dims);
    s.set_mixture(mixture(0.3, {1.0 / 256, 1.0 / 16}, {0.5, 0.5}));
    std::vector<float> u0 = uniform_values((size_t)n * dims, 7);
    s.seed(u0, 1.0f);
    for (int t = 0; t < 5; ++t) s.step(TARGET_FLAT, 6, 3);  // some coordinates pending, some fresh
    auto u_before = s.read<float>(s.u, u0.size());
    auto st_before = s.read<cl_ulong>(s.stamp, u0.size());
    auto c_before = s.read<ChainState>(s.chains, n);
    s.step(TARGET_ZERO, (float)dims, 1);  // every proposal has F' = 0 and is rejected
    auto u_after = s.read<float>(s.u, u0.size());
    auto st_after = s.read<cl_ulong>(s.stamp, u0.size());
    auto c_after = s.read<ChainState>(s.chains, n);
    for (size_t i = 0; i < u0.size(); ++i) {
        ASSERT_EQ(u_before[i], u_after[i]) << "cell " << i;
        ASSERT_EQ(st_before[i], st_after[i]) << "cell " << i;
    }
    for (int i = 0; i < n; ++i) {
        EXPECT_EQ(c_after[i].rejected, c_before[i].rejected + 1);
        EXPECT_EQ(c_after[i].clock_lo, c_before[i].clock_lo);
        EXPECT_EQ(c_after[i].iter, c_before[i].iter + 1);
    }
}

TEST(Chains, MixtureSelectionMatchesWeights) {
    const int n = 1 << 17, dims = 2;
    Stages s(n, dims);
    MutationMixture m = mixture(0.1, {0.001, 0.01, 0.1}, {2.0 / 9, 3.0 / 9, 4.0 / 9});
    s.set_mixture(m);
    s.seed(std::vector<float>((size_t)n * dims, 0.5f), 1.0f);
    s.mutate();
    auto cs = s.read<ChainState>(s.chains, n);
    std::vector<double> count(4, 0);
    for (auto& c : cs) count[c.kind] += 1;
    double chi2 = 0;
    for (int k = 0; k < 4; ++k) {
        double e = n * m.weights[k];
        chi2 += (count[k] - e) * (count[k] - e) / e;
        std::printf("kind %d: %.4f (weight %.3f)\n", k, count[k] / n, m.weights[k]);
    }
    EXPECT_GT(mlt_test::chi2_pvalue(chi2, 3), 1e-3);
}

// Acceptance frequencies match min(1, F'/F); expected-value records carry a and
// 1 - a; F = 0 accepts anything; F' = NaN or Inf is rejected without NaN records.
TEST(Chains, AcceptanceMatchesMetropolisHastings) {
    struct Pair { float f, fp; };
    std::vector<Pair> pairs = {{1, 0.5f}, {1, 0.1f}, {1, 2}, {0.3f, 0.3f}, {0, 0.7f}, {1, NAN}, {1, INFINITY}, {1, 0}, {1e-30f, 1e30f}};
    const int per = 20000, n = per * (int)pairs.size(), dims = 2;
    Stages s(n, dims);
    s.set_mixture(mixture(0, {0.01}, {1}));
    s.seed(std::vector<float>((size_t)n * dims, 0.25f), 1.0f);
    std::vector<ChainState> cs = s.read<ChainState>(s.chains, n);
    std::vector<Proposal> pr(n);
    for (int i = 0; i < n; ++i) {
        const Pair& p = pairs[i / per];
        cs[i].contrib = make_float4(p.f, p.f, p.f, p.f);
        cs[i].kind = 1;
        pr[i] = Proposal{};
        pr[i].contrib = make_float4(p.fp, p.fp, p.fp, p.fp);
    }
    s.dev.write(s.chains, cs.data(), n * sizeof(ChainState));
    s.dev.write(s.proposals, pr.data(), n * sizeof(Proposal));
    s.accept();
    auto out = s.read<ChainState>(s.chains, n);
    auto rec = s.read<SplatRecord>(s.records, 2 * (size_t)n);
    for (size_t q = 0; q < pairs.size(); ++q) {
        const Pair& p = pairs[q];
        double a = std::isfinite(p.fp) ? (p.f > 0 ? std::min(1.0, (double)p.fp / p.f) : 1.0) : 0.0;
        int acc = 0;
        for (int i = q * per; i < (int)(q + 1) * per; ++i) {
            acc += out[i].accepted;
            for (int r = 0; r < 2; ++r) {
                const float4& c = rec[2 * i + r].rgb;
                ASSERT_TRUE(std::isfinite(c.x) && std::isfinite(c.y) && std::isfinite(c.z)) << "pair " << q;
            }
            // Records: proposal a * C'/F' = a (C = F here), current (1 - a) * C/F.
            if (p.fp > 0 && std::isfinite(p.fp)) EXPECT_NEAR(rec[2 * i].rgb.x, a, 1e-5) << "pair " << q;
            if (p.f > 0) EXPECT_NEAR(rec[2 * i + 1].rgb.x, 1 - a, 1e-5) << "pair " << q;
        }
        double freq = (double)acc / per, sd = std::sqrt(a * (1 - a) / per);
        std::printf("F %g F' %g: accepted %.4f, min(1,F'/F) %.4f\n", p.f, p.fp, freq, a);
        EXPECT_NEAR(freq, a, 5 * sd + 1e-9) << "pair " << q;
    }
}

// Chi-square of observed counts against expected probabilities (bins with
// fewer than 5 expected pooled).
double pvalue_of(const std::vector<double>& obs, const std::vector<double>& prob, double n, const char* what) {
    double chi2 = 0, po = 0, pe = 0, z = 0;
    for (double q : prob) z += q;
    int dof = -1;
    for (size_t b = 0; b < obs.size(); ++b) {
        double e = prob[b] / z * n;
        if (e < 5) { po += obs[b]; pe += e; continue; }
        chi2 += (obs[b] - e) * (obs[b] - e) / e;
        ++dof;
    }
    if (pe > 0) { chi2 += (po - pe) * (po - pe) / std::max(pe, 1.0); ++dof; }
    double p = mlt_test::chi2_pvalue(chi2, dof);
    std::printf("%s: chi2 %.1f (%d dof), p %.3g\n", what, chi2, dof, p);
    return p;
}

// Lazy chains through the real mutate and accept kernels on a 1-D Gaussian
// target: the final states of independent chains follow the target.
TEST(Chains, LazyChainsFollowAOneDimensionalTarget) {
    const int n = 1 << 15, dims = 1, iters = 400;
    const float mu = 0.5f, sigma = 0.1f;
    Stages s(n, dims);
    s.set_mixture(mixture(0.1, {1.0 / 64}, {1}));
    // Start far from the mode (all chains at 0.05) to show burn-in is forgotten.
    float f0 = std::exp(-0.5f * (0.05f - mu) * (0.05f - mu) / (sigma * sigma));
    s.seed(std::vector<float>(n, 0.05f), f0);
    for (int it = 0; it < iters; ++it) s.step(TARGET_GAUSSIAN, mu, sigma);
    auto u = s.read<float>(s.u, n);
    const int bins = 40;
    std::vector<double> obs(bins, 0), prob(bins, 0);
    for (float x : u) obs[std::min(bins - 1, (int)(x * bins))] += 1;
    for (int b = 0; b < bins; ++b) {
        double lo = (double)b / bins, hi = (b + 1.0) / bins;
        prob[b] = std::erf((hi - mu) / (sigma * std::sqrt(2.0))) - std::erf((lo - mu) / (sigma * std::sqrt(2.0)));
    }
    EXPECT_GT(pvalue_of(obs, prob, n, "1-D Gaussian target"), 1e-3);
}

// A target whose read set depends on the state, as a path's does: u0 picks
// which of u1..u3 is read (k = floor(3 u0)), F = (1 + u0)(0.2 + v^2) with v the
// coordinate read. Coordinates go unread for many steps and come back with
// pending steps or after large steps. The 1-D marginal of u0 (prop. to 1 + u0)
// and the 2-D marginal of (u0, v) (prop. to F) match the target.
TEST(Chains, LazyChainsFollowATargetThatReadsDifferentDimensions) {
    const int n = 1 << 15, dims = 4, iters = 600;
    Stages s(n, dims);
    s.set_mixture(mixture(0.1, {1.0 / 256, 1.0 / 32, 1.0 / 8}, {1.0 / 3, 1.0 / 3, 1.0 / 3}));
    std::vector<float> u0((size_t)n * dims, 0.1f);
    s.seed(u0, (1 + 0.1f) * (0.2f + 0.01f));
    for (int it = 0; it < iters; ++it) s.step(TARGET_SWITCH, 0, 0);
    auto u = s.read<float>(s.u, u0.size());
    const int bx = 12, bv = 12;
    std::vector<double> obs1(bx, 0), prob1(bx, 0), obs2(bx * bv, 0), prob2(bx * bv, 0);
    for (int i = 0; i < n; ++i) {
        float x = s.value(u, 0, i);
        int k = std::min(2, (int)(3.0f * x));
        float v = s.value(u, 1 + k, i);
        int ix = std::min(bx - 1, (int)(x * bx)), iv = std::min(bv - 1, (int)(v * bv));
        obs1[ix] += 1;
        obs2[ix * bv + iv] += 1;
    }
    // Integrals of (1 + x) and (0.2 + v^2) over the bins.
    auto ix1 = [](double a, double b) { return (b - a) + 0.5 * (b * b - a * a); };
    auto iv1 = [](double a, double b) { return 0.2 * (b - a) + (b * b * b - a * a * a) / 3; };
    for (int i = 0; i < bx; ++i) {
        prob1[i] = ix1((double)i / bx, (i + 1.0) / bx);
        for (int j = 0; j < bv; ++j) prob2[i * bv + j] = prob1[i] * iv1((double)j / bv, (j + 1.0) / bv);
    }
    EXPECT_GT(pvalue_of(obs1, prob1, n, "switching target, 1-D marginal of u0"), 1e-3);
    EXPECT_GT(pvalue_of(obs2, prob2, n, "switching target, 2-D marginal of (u0, v)"), 1e-3);
}

// chain_steps (the fused launch the integrators use) computes exactly what the
// four stage kernels compute: the same states and samples bit for bit after a
// few steps on a real scene (the counter-based numbers make this checkable),
// and the same film up to the order of float atomics.
TEST(Chains, FusedLaunchEqualsTheStageKernels) {
    auto ls = mlt_test::load(mlt_test::scene_path("cornell.gltf"), 32, 32);
    RenderSettings st;
    st.max_depth = 8;
    const int n = 512, steps = 6;
    std::vector<std::vector<ChainState>> states;
    std::vector<std::vector<float>> values;
    std::vector<std::vector<double>> films;
    for (int fused = 0; fused < 2; ++fused) {
        ChainPipeline cp(mlt_test::device(), ls.scene, ls.bvh, st, chain_rng_key(3, 0), nullptr);
        cp.set_population(n);
        std::vector<float> f = cp.bootstrap(0, 0, 32 * 32 * 4);
        std::mt19937 rng(1);
        cp.seed(resample_systematic(f, n, rng), 0);
        cp.set_mixture(default_mixture(st, 32));
        if (fused) cp.run(n, steps, 1.0f);
        else
            for (int k = 0; k < steps; ++k) cp.step(n, 1.0f);
        std::vector<double> film(32 * 32 * 3, 0.0);
        cp.flush(film);
        states.push_back(cp.states());
        values.push_back(cp.values());
        films.push_back(film);
    }
    for (int i = 0; i < n; ++i) {
        const ChainState &a = states[0][i], &b = states[1][i];
        ASSERT_EQ(a.iter, b.iter);
        ASSERT_EQ(a.accepted, b.accepted) << i;
        ASSERT_EQ(a.clock_lo, b.clock_lo) << i;
        ASSERT_EQ(a.contrib.w, b.contrib.w) << i;
        ASSERT_EQ(a.fx, b.fx) << i;
    }
    EXPECT_EQ(values[0], values[1]);
    double diff = 0, sum = 0;
    for (size_t i = 0; i < films[0].size(); ++i) { diff += std::fabs(films[0][i] - films[1][i]); sum += films[0][i]; }
    EXPECT_GT(sum, 0);
    EXPECT_LT(diff, 1e-5 * sum);
}

// The film jump is measured on the torus of the film dimensions: a small step
// across an edge is a few pixels, not the width of the image.
TEST(Chains, FilmJumpIsWrapped) {
    EXPECT_FLOAT_EQ(film_jump2(0.5f, 10.0f, 255.5f, 10.0f, 256.0f, 256.0f), 1.0f);
    EXPECT_FLOAT_EQ(film_jump2(3.0f, 0.25f, 3.0f, 127.75f, 256.0f, 128.0f), 0.25f);
    EXPECT_FLOAT_EQ(film_jump2(10.0f, 10.0f, 13.0f, 14.0f, 256.0f, 256.0f), 25.0f);
}

// PMC: a seed of energy e starts about e / e_d chains, E[count] = e / e_d, and
// one systematic offset fixes the total to floor(sum e / e_d + xi).
TEST(Pmc, ChainCountExpectationEqualsEnergyOverQuantum) {
    std::vector<double> e = {0.0, 0.3, 1.0, 1.7, 2.5, 0.05};
    const double ed = 0.8, total = 5.55;
    const int trials = 200000;
    std::mt19937 rng(9);
    std::vector<double> sum(e.size(), 0), sum2(e.size(), 0);
    for (int t = 0; t < trials; ++t) {
        std::vector<double> c(e.size(), 0);
        auto list = chains_from_energy(e, ed, rng);
        ASSERT_TRUE(list.size() == (size_t)std::floor(total / ed) || list.size() == (size_t)std::ceil(total / ed));
        for (unsigned i : list) c[i] += 1;
        for (size_t i = 0; i < e.size(); ++i) { sum[i] += c[i]; sum2[i] += c[i] * c[i]; }
    }
    for (size_t i = 0; i < e.size(); ++i) {
        double mean = sum[i] / trials, var = sum2[i] / trials - mean * mean;
        double sd = std::sqrt(std::max(var, 1e-12) / trials);
        std::printf("energy %.2f: mean chains %.4f, expected %.4f\n", e[i], mean, e[i] / ed);
        EXPECT_NEAR(mean, e[i] / ed, 5 * sd + 1e-9);
        // Systematic: the count is floor or ceil of e/e_d, never further.
        EXPECT_LE(var, 0.25 + 1e-3);
    }
    // With e_d = total / C the population is exactly C: no leftover batch.
    std::vector<double> many(10000);
    std::uniform_real_distribution<double> U(0, 1);
    double tot = 0;
    for (double& x : many) tot += x = U(rng) * U(rng);
    for (int t = 0; t < 100; ++t) EXPECT_EQ(chains_from_energy(many, tot / 512, rng).size(), 512u);
}

TEST(Pmc, SystematicResamplingIsProportional) {
    std::vector<float> f = {0, 1, 2, 0, 5, 0.5f, 1.5f};
    std::mt19937 rng(1);
    const int n = 1000;
    auto idx = resample_systematic(f, n, rng);
    ASSERT_EQ(idx.size(), (size_t)n);
    std::vector<int> c(f.size(), 0);
    for (unsigned i : idx) c[i]++;
    double sum = 10;
    for (size_t i = 0; i < f.size(); ++i) {
        double e = n * f[i] / sum;
        EXPECT_GE(c[i], std::floor(e) - 1e-9) << i;  // systematic: floor or ceil of the expectation
        EXPECT_LE(c[i], std::ceil(e) + 1e-9) << i;
    }
    EXPECT_TRUE(resample_systematic(std::vector<float>(5, 0.0f), 10, rng).empty());
}

TEST(Pmc, AdaptedWeightsKeepTheFloorAndSumToOne) {
    std::vector<double> w = {0.25, 0.25, 0.25, 0.25};
    std::vector<KindTotals> k(4);
    k[0].proposed = 100; k[0].sum_jump2 = 0;        // never moves
    k[1].proposed = 100; k[1].sum_jump2 = 1000;     // moves far
    k[2].proposed = 100; k[2].sum_jump2 = 10;
    k[3].proposed = 0;                              // not tried: keeps its weight
    for (int g = 0; g < 20; ++g) w = adapt_weights(w, k, 0.5, 0.05);
    double s = 0;
    for (double x : w) { EXPECT_GE(x, 0.05 - 1e-12); s += x; }
    EXPECT_NEAR(s, 1.0, 1e-12);
    EXPECT_GT(w[1], w[2]);
    EXPECT_GT(w[2], w[0] - 1e-12);
}

// pmc --pmc-paths: the probability of a path generation steps half way toward
// cost_primary^k / (cost_paths^k + cost_primary^k), k = 4 from 16 generations
// measured a family (1 at 4 and fewer), and stays in [floor, 1 - floor].
TEST(Pmc, PathWeightMovesTowardTheCheaperFamily) {
    EXPECT_NEAR(next_path_weight(0.5, 1.0, 2.0, 0.02, 16), 0.5 * 0.5 + 0.5 * 16.0 / 17.0, 1e-12);  // paths half the cost
    EXPECT_NEAR(next_path_weight(0.5, 2.0, 1.0, 0.02, 16), 0.5 * 0.5 + 0.5 * 1.0 / 17.0, 1e-12);
    EXPECT_NEAR(next_path_weight(0.5, 1.0, 2.0, 0.02, 4), 0.5 * 0.5 + 0.5 * 2.0 / 3.0, 1e-12);  // k = 1
    EXPECT_NEAR(next_path_weight(0.5, 1.0, 2.0, 0.02, 8), 0.5 * 0.5 + 0.5 * 4.0 / 5.0, 1e-12);  // k = 2
    EXPECT_NEAR(next_path_weight(0.3, 1.0, 1.0, 0.02, 16), 0.5 * 0.3 + 0.5 * 0.5, 1e-12);  // equal costs: toward 1/2
    double up = 0.5, down = 0.5;
    for (int g = 0; g < 100; ++g) {
        up = next_path_weight(up, 1.0, 10.0, 0.02, 16);  // target 1 - 1e-4, held at the ceiling
        down = next_path_weight(down, 10.0, 1.0, 0.02, 16);
    }
    EXPECT_NEAR(up, 0.98, 1e-12);
    EXPECT_NEAR(down, 0.02, 1e-12);
    // Nothing measured (or a NaN or infinite cost) leaves the probability as it is.
    EXPECT_EQ(next_path_weight(0.4, 0.0, 1.0, 0.02, 16), 0.4);
    EXPECT_EQ(next_path_weight(0.4, std::nan(""), 1.0, 0.02, 16), 0.4);
    EXPECT_EQ(next_path_weight(0.4, 1.0, INFINITY, 0.02, 16), 0.4);
}

}  // namespace
