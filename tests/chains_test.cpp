// Kernel-level tests of the chain stages: the Kelemen small step, the mixture
// selection, the Metropolis-Hastings acceptance, a 1-D Metropolis-Hastings run
// against its target, and the host's PMC resampling.
#include <cstdio>
#include <random>

#include "chain_render.h"
#include "chains.h"
#include "common.h"
#include "resample.h"
#include "shared/sampling.h"

using namespace mlt;

namespace {


struct Stages {
    Device& dev = mlt_test::device();
    Program& prog = dev.program("mh_test.cl", "");
    int n, dims;
    Buffer params, u, u_prop, chains, proposals, records, stats;
    Stages(int n_, int dims_) : n(n_), dims(dims_) {
        params = dev.alloc(sizeof(MutationParams), nullptr, "params");
        u = dev.alloc((size_t)n * dims * sizeof(float), nullptr, "u");
        u_prop = dev.alloc((size_t)n * dims * sizeof(float), nullptr, "u'");
        chains = dev.alloc(n * sizeof(ChainState), nullptr, "chains");
        proposals = dev.alloc(n * sizeof(Proposal), nullptr, "proposals");
        records = dev.alloc(2 * n * sizeof(SplatRecord), nullptr, "records");
        stats = dev.alloc(MAX_KINDS * sizeof(KindStats), nullptr, "stats");
    }
    void set_mixture(const MutationMixture& m) {
        MutationParams p = m.params(dims);
        dev.write(params, &p, sizeof p);
    }
    void init_chains(const std::vector<float>& u0, float f0, unsigned seed) {
        dev.write(u, u0.data(), u0.size() * sizeof(float));
        std::vector<ChainState> cs(n);
        for (int i = 0; i < n; ++i) {
            cs[i] = ChainState{};
            cs[i].contrib = make_float4(f0, f0, f0, f0);
            cs[i].rng = pcg_hash(seed ^ pcg_hash((unsigned)i)) | 1u;
        }
        dev.write(chains, cs.data(), cs.size() * sizeof(ChainState));
    }
    void mutate() {
        cl_kernel k = prog.kernel("mutate");
        set_arg(k, 0, params); set_arg(k, 1, u); set_arg(k, 2, u_prop); set_arg(k, 3, chains); set_arg(k, 4, (cl_int)n);
        dev.run(k, n);
    }
    void gaussian(float mu, float sigma) {
        cl_kernel k = prog.kernel("evaluate_gaussian");
        set_arg(k, 0, u_prop); set_arg(k, 1, (cl_int)dims); set_arg(k, 2, mu); set_arg(k, 3, sigma);
        set_arg(k, 4, proposals); set_arg(k, 5, (cl_int)n);
        dev.run(k, n);
    }
    void accept() {
        cl_kernel k = prog.kernel("accept");
        set_arg(k, 0, params); set_arg(k, 1, u); set_arg(k, 2, u_prop); set_arg(k, 3, chains); set_arg(k, 4, proposals);
        set_arg(k, 5, records); set_arg(k, 6, stats); set_arg(k, 7, (cl_int)dims); set_arg(k, 8, (cl_int)n);
        dev.run(k, n);
    }
    template <typename T>
    std::vector<T> read(const Buffer& b, size_t count) {
        std::vector<T> v(count);
        dev.read(b, v.data(), count * sizeof(T));
        return v;
    }
};

MutationMixture small_only(float lo, float hi) {
    MutationMixture m;
    m.kinds = {{"large", 0, 0}, {"small", lo, hi}};
    m.weights = {0.0, 1.0};
    return m;
}

// T(u -> v) = T(v -> u): the wrapped displacement v - u is symmetric about 0,
// and every coordinate stays in [0, 1), including from the ends of the range.
TEST(Chains, SmallStepIsSymmetricAndStaysInUnitInterval) {
    const int n = 1 << 16, dims = 8;
    Stages s(n, dims);
    s.set_mixture(small_only(1.0f / 1024, 1.0f / 64));
    std::vector<float> u0((size_t)n * dims);
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> U(0, 1);
    for (size_t i = 0; i < u0.size(); ++i) {
        int d = (int)(i % dims);
        // Dims 0 and 1 sit at the edges (just below 1 and at 0), where wrapping happens.
        u0[i] = d == 0 ? 0x1.fffffep-1f : (d == 1 ? 0.0f : U(rng));
    }
    s.init_chains(u0, 1.0f, 1);
    s.mutate();
    auto up = s.read<float>(s.u_prop, u0.size());
    const int bins = 32;
    std::vector<double> pos(bins, 0), neg(bins, 0);
    size_t out_of_range = 0;
    for (size_t i = 0; i < up.size(); ++i) {
        if (!(up[i] >= 0.0f && up[i] < 1.0f)) ++out_of_range;
        double d = (double)up[i] - u0[i];
        d -= std::round(d);  // wrapped displacement in [-0.5, 0.5]
        int b = std::min(bins - 1, (int)(std::fabs(d) / (1.0 / 64) * bins));
        (d >= 0 ? pos : neg)[b] += 1;
    }
    EXPECT_EQ(out_of_range, 0u) << "a mutated coordinate left [0,1)";
    // Two-sample chi-square of + against - displacements, bin by bin.
    double chi2 = 0;
    int dof = 0;
    for (int b = 0; b < bins; ++b)
        if (pos[b] + neg[b] > 10) { chi2 += (pos[b] - neg[b]) * (pos[b] - neg[b]) / (pos[b] + neg[b]); ++dof; }
    double p = mlt_test::chi2_pvalue(chi2, dof);
    std::printf("small step symmetry: chi2 %.1f dof %d p %.3g\n", chi2, dof, p);
    EXPECT_GT(p, 1e-3);
    // The step sizes are within [lo, hi] (before wrapping).
    for (size_t i = 0; i < up.size(); ++i) {
        double d = std::fabs(std::remainder((double)up[i] - u0[i], 1.0));
        ASSERT_LE(d, 1.0 / 64 + 1e-6);
        ASSERT_GE(d, 1.0 / 1024 - 1e-6);
    }
}

TEST(Chains, MixtureSelectionMatchesWeights) {
    const int n = 1 << 17, dims = 2;
    Stages s(n, dims);
    MutationMixture m;
    m.kinds = {{"large", 0, 0}, {"a", 0.001f, 0.01f}, {"b", 0.01f, 0.1f}, {"c", 0.1f, 0.2f}};
    m.weights = {0.1, 0.2, 0.3, 0.4};
    s.set_mixture(m);
    s.init_chains(std::vector<float>((size_t)n * dims, 0.5f), 1.0f, 2);
    s.mutate();
    auto cs = s.read<ChainState>(s.chains, n);
    std::vector<double> count(4, 0);
    for (auto& c : cs) count[c.kind] += 1;
    double chi2 = 0;
    for (int k = 0; k < 4; ++k) {
        double e = n * m.weights[k];
        chi2 += (count[k] - e) * (count[k] - e) / e;
        std::printf("kind %d: %.4f (weight %.2f)\n", k, count[k] / n, m.weights[k]);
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
    s.set_mixture(small_only(0.001f, 0.01f));
    s.init_chains(std::vector<float>((size_t)n * dims, 0.25f), 1.0f, 3);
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

// Chains run by the mutate and accept kernels on a 1-D Gaussian target: the
// final states of independent chains follow the target (chi-square).
TEST(Chains, MetropolisHastingsOneDimensionalGaussian) {
    const int n = 1 << 15, dims = 1, iters = 400;
    const float mu = 0.5f, sigma = 0.1f;
    Stages s(n, dims);
    MutationMixture m;
    m.kinds = {{"large", 0, 0}, {"small", 1.0f / 256, 1.0f / 8}};
    m.weights = {0.1, 0.9};
    s.set_mixture(m);
    // Start far from the mode (all chains at 0.05) to show burn-in is forgotten.
    std::vector<float> u0(n, 0.05f);
    float f0 = std::exp(-0.5f * (0.05f - mu) * (0.05f - mu) / (sigma * sigma));
    s.init_chains(u0, f0, 4);
    for (int it = 0; it < iters; ++it) {
        s.mutate();
        s.gaussian(mu, sigma);
        s.accept();
    }
    auto u = s.read<float>(s.u, n);
    const int bins = 40;
    std::vector<double> obs(bins, 0), ex(bins, 0);
    for (float x : u) obs[std::min(bins - 1, (int)(x * bins))] += 1;
    double z = 0;
    for (int b = 0; b < bins; ++b) {
        double lo = (double)b / bins, hi = (b + 1.0) / bins;
        ex[b] = std::erf((hi - mu) / (sigma * std::sqrt(2.0))) - std::erf((lo - mu) / (sigma * std::sqrt(2.0)));
        z += ex[b];
    }
    double chi2 = 0;
    int dof = -1;
    double po = 0, pe = 0;
    for (int b = 0; b < bins; ++b) {
        double e = ex[b] / z * n;
        if (e < 5) { po += obs[b]; pe += e; continue; }
        chi2 += (obs[b] - e) * (obs[b] - e) / e;
        ++dof;
    }
    if (pe > 0) { chi2 += (po - pe) * (po - pe) / std::max(pe, 1.0); ++dof; }
    double p = mlt_test::chi2_pvalue(chi2, dof);
    std::printf("1-D MH: chi2 %.1f dof %d p %.3g\n", chi2, dof, p);
    EXPECT_GT(p, 1e-3);
}

// PMC: a seed of energy e starts floor(e / e_d + xi) chains, E[count] = e / e_d.
TEST(Pmc, ChainCountExpectationEqualsEnergyOverQuantum) {
    std::vector<double> e = {0.0, 0.3, 1.0, 1.7, 2.5, 0.05};
    const double ed = 0.8;
    const int trials = 200000;
    std::mt19937 rng(9);
    std::vector<double> sum(e.size(), 0), sum2(e.size(), 0);
    for (int t = 0; t < trials; ++t) {
        std::vector<double> c(e.size(), 0);
        for (unsigned i : chains_from_energy(e, ed, rng)) c[i] += 1;
        for (size_t i = 0; i < e.size(); ++i) { sum[i] += c[i]; sum2[i] += c[i] * c[i]; }
    }
    for (size_t i = 0; i < e.size(); ++i) {
        double mean = sum[i] / trials, var = sum2[i] / trials - mean * mean;
        double sd = std::sqrt(std::max(var, 1e-12) / trials);
        std::printf("energy %.2f: mean chains %.4f, expected %.4f\n", e[i], mean, e[i] / ed);
        EXPECT_NEAR(mean, e[i] / ed, 5 * sd + 1e-9);
        // Stochastic rounding: the count is floor or ceil of e/e_d, never further.
        EXPECT_LE(var, 0.25 + 1e-3);
    }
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

}  // namespace
