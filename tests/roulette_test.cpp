// Russian roulette's survival law (kernels/tests/rr_test.cl, path.h
// pt_roulette): one BSDF sample then the roulette, on the device. Checks that
// the survival probability is rr_survival(max3(beta), eta_scale) — the
// throughput with the refractions' 1/eta^2 multiplied back, so a path inside
// glass is not cut for the change of radiance units — and that the expected
// throughput after the roulette equals the throughput before it, for paths
// entering glass, leaving it, reflected off it, through rough glass and off
// a diffuse surface.
#include <algorithm>
#include <cmath>

#include "common.h"
#include "bsdf_params.h"
#include "shared/bsdf.h"

using namespace mlt;

namespace {

BsdfParams glass(float roughness) {
    BsdfParams p{};
    p.base = make_float3(1, 1, 1);
    p.spec_color = make_float3(1, 1, 1);
    p.alpha = std::max(roughness * roughness, MLT_MIN_ALPHA);
    p.delta = roughness < MLT_DELTA_ROUGHNESS;
    p.specular = 1.0f;
    p.ior = 1.5f;
    p.transmission = 1.0f;
    return p;
}
BsdfParams diffuse() {
    BsdfParams p{};
    p.base = make_float3(0.73f, 0.73f, 0.73f);
    p.spec_color = make_float3(1, 1, 1);
    p.alpha = 1.0f;
    p.specular = 1.0f;
    p.ior = 1.5f;
    return p;
}

// out[i] = {max3(beta) before the roulette, after it (0 if cut), eta_scale, refracted (1), reflected (0), invalid (-1)}.
std::vector<float4> roulette_samples(const BsdfParams& p, float cos_o, float beta0, float eta0, int n, unsigned seed) {
    Device& dev = mlt_test::device();
    Program& prog = dev.program("tests/rr_test.cl", "-DHAS_TRANSMISSION");
    cl_kernel k = prog.kernel("rr_sample_test");
    float prm[16];
    pack_bsdf_params(p, prm);
    Buffer pb = dev.alloc(sizeof prm, prm, "params", CL_MEM_READ_ONLY);
    Buffer ob = dev.alloc((size_t)n * sizeof(float4), nullptr, "samples");
    float s = std::sqrt(std::max(0.0f, 1.0f - cos_o * cos_o));
    cl_float4 wo = {{s * 0.8f, s * 0.6f, cos_o, 0}};
    set_arg(k, 0, pb);
    set_arg(k, 1, wo);
    set_arg(k, 2, (cl_float)beta0);
    set_arg(k, 3, (cl_float)eta0);
    set_arg(k, 4, ob);
    set_arg(k, 5, (cl_uint)seed);
    set_arg(k, 6, (cl_int)n);
    dev.run(k, n);
    std::vector<float4> out((size_t)n);
    dev.read(ob, out.data(), out.size() * sizeof(float4));
    return out;
}

struct Law {
    int n = 0, survived = 0;
    double expected_survivors = 0, var_survivors = 0;  // sum of p, p (1 - p)
    double before = 0, after = 0, var_after = 0;       // sums; variance of the sum of after
    double eta_min = INFINITY, eta_max = 0;
};

// Tallies the samples of one kind (refracted or not).
Law tally(const std::vector<float4>& s, bool refracted) {
    Law l;
    for (const float4& x : s) {
        if (x.w < 0.0f || (x.w > 0.5f) != refracted) continue;
        float p = rr_survival(x.x, x.z);
        ++l.n;
        l.survived += x.y > 0.0f;
        l.expected_survivors += p;
        l.var_survivors += p * (1.0 - p);
        l.before += x.x;
        l.after += x.y;
        l.var_after += (double)x.x * x.x * (1.0 - p) / p;
        l.eta_min = std::min(l.eta_min, (double)x.z);
        l.eta_max = std::max(l.eta_max, (double)x.z);
    }
    return l;
}

// Survivors within 4 binomial standard errors of the law's count, and the
// mean throughput after the roulette within 4 standard errors of the mean before.
void check_law(const Law& l, const char* what) {
    ASSERT_GT(l.n, 1000) << what;
    double sd = std::sqrt(l.var_survivors);
    EXPECT_NEAR(l.survived, l.expected_survivors, 4.0 * sd + 1.0) << what << ": survivors against rr_survival";
    EXPECT_NEAR(l.after, l.before, 4.0 * std::sqrt(l.var_after) + 1e-6 * l.before)
        << what << ": expected throughput after the roulette";
}

const int kN = 200000;

TEST(Roulette, EnteringSmoothGlassKeepsItsChance) {
    // From outside, beta 0.3: refraction leaves beta ~0.3 * 1.05 / 2.25 = 0.14 with eta_scale 2.25;
    // the law survives it with ~0.315, not 0.14.
    auto s = roulette_samples(glass(0.0f), 0.8f, 0.3f, 1.0f, kN, 1);
    Law in = tally(s, true);
    check_law(in, "refracted into glass");
    EXPECT_NEAR(in.eta_min, 2.25, 1e-5);
    EXPECT_NEAR(in.eta_max, 2.25, 1e-5);
    double mean_before = in.before / in.n, frac = (double)in.survived / in.n;
    EXPECT_LT(mean_before, 0.16);
    EXPECT_NEAR(frac, std::min(0.95, mean_before * 2.25), 0.01) << "survival of a path inside glass";
    EXPECT_GT(frac, 2.0 * mean_before) << "cut for the 1/eta^2 of radiance";
    check_law(tally(s, false), "reflected off glass");
}

TEST(Roulette, LeavingSmoothGlassAndRoughGlass) {
    // From inside (eta_scale 2.25 from the way in), beta 0.3/2.25 ~ what entering left:
    // leaving multiplies beta by ~2.25 and eta_scale back to 1.
    auto out = roulette_samples(glass(0.0f), -0.9f, 0.3f / 2.25f, 2.25f, kN, 2);
    Law l = tally(out, true);
    check_law(l, "refracted out of glass");
    EXPECT_NEAR(l.eta_min, 1.0, 1e-5);
    EXPECT_NEAR(l.eta_max, 1.0, 1e-5);
    check_law(tally(out, false), "reflected inside glass");
    // Rough glass: the GGX btdf holds the same 1/eta^2.
    auto rough = roulette_samples(glass(0.3f), 0.7f, 0.5f, 1.0f, kN, 3);
    Law r = tally(rough, true);
    check_law(r, "refracted into rough glass");
    EXPECT_NEAR(r.eta_min, 2.25, 1e-5);
    check_law(tally(rough, false), "reflected off rough glass");
}

TEST(Roulette, DiffuseAndUnitThroughput) {
    Law d = tally(roulette_samples(diffuse(), 0.6f, 0.5f, 1.0f, kN, 4), false);
    check_law(d, "diffuse");
    EXPECT_EQ(d.eta_max, 1.0);
    // A throughput of one or more is never cut (rr_survival is 1).
    auto one = roulette_samples(glass(0.0f), -0.9f, 1.0f, 2.25f, 20000, 5);
    for (const float4& x : one)
        if (x.w > 0.5f && x.x * x.z >= 1.0f) ASSERT_EQ(x.y, x.x) << "a throughput above one was rouletted";
    EXPECT_FLOAT_EQ(rr_survival(0.5f, 1.0f), 0.5f);
    EXPECT_FLOAT_EQ(rr_survival(0.43f, 2.25f), 0.95f);
    EXPECT_FLOAT_EQ(rr_survival(0.2f, 2.25f), 0.45f);
    EXPECT_FLOAT_EQ(rr_survival(0.5f, 2.25f), 1.0f);
    EXPECT_FLOAT_EQ(rr_survival(1.2f, 1.0f), 1.0f);
}

}  // namespace
