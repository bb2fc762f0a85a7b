// BSDF sampling on the device (kernels/tests/bsdf_test.cl) against the pdf that the
// same shared header computes on the host: chi-square goodness of fit per lobe
// configuration, and pdf/eval consistency of every sample.
#include <algorithm>
#include <cstdio>
#include <random>

#include "common.h"
#include "bsdf_double.h"
#include "bsdf_params.h"
#include "shared/bsdf.h"

using namespace mlt;

namespace {

struct Case {
    const char* name;
    BsdfParams p;
    float cos_o;  // wo's cosine; negative = from inside a solid
};
void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

BsdfParams params(float base, float metallic, float roughness, float specular, float transmission, bool thin,
                  float ior = 1.5f) {
    BsdfParams p{};
    p.base = make_float3(base, base * 0.9f, base * 0.8f);
    p.spec_color = make_float3(1, 1, 1);
    p.metallic = metallic;
    p.alpha = std::max(roughness * roughness, MLT_MIN_ALPHA);
    p.delta = roughness < MLT_DELTA_ROUGHNESS;
    p.specular = specular;
    p.ior = ior;
    p.transmission = transmission;
    p.thin = thin;
    return p;
}

float3 wo_from_cos(float c) {
    float s = std::sqrt(std::max(0.0f, 1.0f - c * c));
    return make_float3(s * 0.8f, s * 0.6f, c);
}

// Device samples: out[2i] = (wi, pdf), out[2i+1] = (weight, is_delta + 2*valid).
std::vector<float4> device_samples(const BsdfParams& p, float3 wo, int n, unsigned seed) {
    Device& dev = mlt_test::device();
    Program& prog = dev.program("tests/bsdf_test.cl", "-DHAS_TRANSMISSION");
    cl_kernel k = prog.kernel("bsdf_sample_test");
    float prm[16];
    pack_bsdf_params(p, prm);
    Buffer pb = dev.alloc(sizeof prm, prm, "params", CL_MEM_READ_ONLY);
    Buffer ob = dev.alloc((size_t)n * 2 * sizeof(float4), nullptr, "samples");
    cl_float4 w = {{wo.x, wo.y, wo.z, 0}};
    set_arg(k, 0, pb);
    set_arg(k, 1, w);
    set_arg(k, 2, ob);
    set_arg(k, 3, (cl_uint)seed);
    set_arg(k, 4, (cl_int)n);
    dev.run(k, n);
    std::vector<float4> out((size_t)n * 2);
    dev.read(ob, out.data(), out.size() * sizeof(float4));
    return out;
}


const int kZ = 20, kPhi = 40, kSub = 24;  // bins over the sphere in (cos theta, phi): equal solid angle

class BsdfLobe : public ::testing::TestWithParam<Case> {};

TEST_P(BsdfLobe, ChiSquareAndConsistency) {
    const Case& c = GetParam();
    float3 wo = wo_from_cos(c.cos_o);
    const int n = 400000;
    auto s = device_samples(c.p, wo, n, 1);

    // Observed histogram; delta and invalid samples counted apart.
    std::vector<double> obs(kZ * kPhi, 0.0);
    int n_delta = 0, n_invalid = 0, bad_pdf = 0, bad_weight = 0;
    float max_werr = 0;
    for (int i = 0; i < n; ++i) {
        float4 a = s[2 * i], b = s[2 * i + 1];
        int flags = (int)b.w;
        if (!(flags & 2)) { ++n_invalid; continue; }
        if (flags & 1) { ++n_delta; continue; }
        float3 wi = make_float3(a.x, a.y, a.z);
        float pdf_host = bsdf_pdf(&c.p, wo, wi);
        float3 f = bsdf_eval(&c.p, wo, wi);
        if (!(std::fabs(pdf_host - a.w) <= 2e-3f * pdf_host + 1e-6f)) ++bad_pdf;
        float3 wexp = f * (std::fabs(wi.z) / pdf_host);
        float3 wdev = make_float3(b.x, b.y, b.z);
        float err = max3(fabs(wexp - wdev)) / std::max(1e-3f, max3(wexp));
        if (!std::isfinite(max3(wdev))) err = INFINITY;
        max_werr = std::max(max_werr, err);
        if (!(err < 2e-3f)) ++bad_weight;
        int zi = std::clamp((int)((wi.z + 1.0f) * 0.5f * kZ), 0, kZ - 1);
        float phi = std::atan2(wi.y, wi.x);
        if (phi < 0) phi += 2 * MLT_PI;
        int pi = std::clamp((int)(phi / (2 * MLT_PI) * kPhi), 0, kPhi - 1);
        obs[zi * kPhi + pi] += 1;
    }
    // Device and host run the same code in float; they may differ only where the
    // function is steep (Fresnel at the critical angle from inside a solid, where
    // the transmitted cosine goes as a square root): allow 1 in 10^4 beyond 0.2%,
    // none beyond 10%.
    EXPECT_LE(bad_pdf, n / 10000) << "device pdf differs from host bsdf_pdf";
    EXPECT_LE(bad_weight, n / 10000) << "sample weight differs from eval * |cos| / pdf";
    EXPECT_LT(max_werr, 0.1f) << "largest relative weight difference";

    // Expected counts: the host pdf integrated over each bin (midpoint rule on a kSub^2 grid).
    std::vector<double> expct(kZ * kPhi, 0.0);
    double total = 0;
    for (int zi = 0; zi < kZ; ++zi)
        for (int pi = 0; pi < kPhi; ++pi) {
            double acc = 0;
            for (int a = 0; a < kSub; ++a)
                for (int b = 0; b < kSub; ++b) {
                    double z = -1.0 + 2.0 * (zi + (a + 0.5) / kSub) / kZ;
                    double phi = 2 * M_PI * (pi + (b + 0.5) / kSub) / kPhi;
                    double r = std::sqrt(std::max(0.0, 1 - z * z));
                    float3 wi = make_float3((float)(r * std::cos(phi)), (float)(r * std::sin(phi)), (float)z);
                    acc += bsdf_pdf(&c.p, wo, wi);
                }
            double e = acc * (2.0 / kZ) * (2 * M_PI / kPhi) / (kSub * kSub) * n;
            expct[zi * kPhi + pi] = e;
            total += e;
        }
    // Non-delta mass plus the delta fraction plus failed samples must account for all samples.
    double frac_cont = total / n;
    double frac_obs = (double)(n - n_delta - n_invalid) / n;
    EXPECT_NEAR(frac_cont, frac_obs, 0.01) << "integral of the pdf differs from the share of non-delta samples";

    // Chi-square with bins of expected count < 5 pooled (Numerical Recipes practice).
    double chi2 = 0, pool_o = 0, pool_e = 0;
    int dof = -1;
    for (size_t i = 0; i < obs.size(); ++i) {
        if (expct[i] < 5) { pool_o += obs[i]; pool_e += expct[i]; continue; }
        chi2 += (obs[i] - expct[i]) * (obs[i] - expct[i]) / expct[i];
        ++dof;
    }
    if (pool_e >= 5) { chi2 += (pool_o - pool_e) * (pool_o - pool_e) / pool_e; ++dof; }
    else EXPECT_LT(pool_o, 25) << "samples fell where the pdf is ~0";
    ASSERT_GT(dof, 0);
    double p = mlt_test::chi2_pvalue(chi2, dof);
    std::printf("[%s] chi2 %.1f dof %d p %.3g; delta %.4f invalid %.4f; max weight error %.2g\n", c.name, chi2, dof,
                p, (double)n_delta / n, (double)n_invalid / n, max_werr);
    // 12 cases: significance 1e-3 per case keeps a false alarm below ~1%; the
    // integration error of the expected counts is far below the sampling noise.
    EXPECT_GT(p, 1e-3);
}

INSTANTIATE_TEST_SUITE_P(
    Lobes, BsdfLobe,
    ::testing::Values(Case{"lambert", params(0.8f, 0, 1, 0, 0, true), 0.7f},
                      Case{"plastic_rough", params(0.5f, 0, 0.7f, 1, 0, true), 0.5f},
                      Case{"plastic_grazing", params(0.5f, 0, 0.5f, 1, 0, true), 0.08f},
                      Case{"metal_rough", params(0.9f, 1, 0.6f, 1, 0, true), 0.6f},
                      Case{"metal_glossy", params(0.9f, 1, 0.35f, 1, 0, true), 0.9f},
                      Case{"mixed", params(0.6f, 0.4f, 0.5f, 0.8f, 0, true), 0.4f},
                      Case{"glass_rough_outside", params(1, 0, 0.5f, 1, 1, false), 0.7f},
                      Case{"glass_rough_inside", params(1, 0, 0.5f, 1, 1, false), -0.8f},
                      Case{"thin_rough", params(1, 0, 0.5f, 1, 1, true), 0.6f},
                      Case{"translucent_mix", params(0.7f, 0.2f, 0.6f, 1, 0.5f, false), 0.5f},
                      Case{"smooth_plastic", params(0.6f, 0, 0, 1, 0, true), 0.5f},
                      Case{"smooth_glass_diffuse_mix", params(0.6f, 0, 0, 1, 0.5f, false), 0.5f}),
    [](const auto& info) { return std::string(info.param.name); });

// Smooth dielectric: delta reflection with probability ~F, refraction obeying
// Snell's law, and the expected weight equal to F + (1 - F) / eta^2.
TEST(BsdfDelta, SmoothGlass) {
    BsdfParams p = params(1, 0, 0, 1, 1, false);
    p.base = make_float3(1, 1, 1);
    for (float c : {0.9f, 0.5f, 0.2f, -0.9f, -0.5f}) {
        float3 wo = wo_from_cos(c);
        const int n = 100000;
        auto s = device_samples(p, wo, n, 99);
        double sum_w = 0;
        int refl = 0, valid = 0;
        float eta = c > 0 ? 1.5f : 1.0f / 1.5f;
        for (int i = 0; i < n; ++i) {
            float3 wi = make_float3(s[2 * i].x, s[2 * i].y, s[2 * i].z);
            int flags = (int)s[2 * i + 1].w;
            if (!(flags & 2)) continue;
            ++valid;
            ASSERT_TRUE(flags & 1) << "smooth glass has only delta lobes";
            sum_w += s[2 * i + 1].x;
            if (wi.z * wo.z > 0) {
                ++refl;
                EXPECT_NEAR(wi.x, -wo.x, 1e-5);
                EXPECT_NEAR(wi.z, wo.z, 1e-5);
            } else {
                // Snell: sin_o = eta * sin_i
                float so = std::sqrt(wo.x * wo.x + wo.y * wo.y), si = std::sqrt(wi.x * wi.x + wi.y * wi.y);
                EXPECT_NEAR(so, eta * si, 1e-4);
            }
        }
        float co = std::fabs(c);
        float3 F = fresnel_dielectric(&p, co, eta);
        double expected = F.x + (1.0 - F.x) / (eta * eta);
        double mean = sum_w / n;
        std::printf("[smooth glass cos %.1f] reflect %.4f (F %.4f) mean weight %.4f expected %.4f\n", c, (double)refl / n,
                    F.x, mean, expected);
        // Weights are bounded by 1/0.1 = 10 (lobe floor), so 5 sigma of the mean is < 0.02.
        EXPECT_NEAR(mean, expected, 0.02);
    }
}


// Near-specular lobes (roughness 1e-2 .. 0, conductors and dielectrics) at
// normal and grazing (89.1 degrees) incidence: every sample finite, weights
// bounded (the lobe's throughput over its selection probability, <= 1/0.03
// with the selection floor), non-delta samples consistent with the host pdf.
TEST(BsdfStress, NearSpecularStaysFiniteAndConsistent) {
    for (float rough : {1e-2f, 1e-3f, 1e-4f, 0.0f})
        for (int kind = 0; kind < 3; ++kind)
            for (float c : {1.0f, 0.5f, 0.015f, -0.5f, -0.015f}) {
                if (kind != 2 && c < 0) continue;  // inside only for the solid dielectric
                BsdfParams p = kind == 0 ? params(0.9f, 1, rough, 1, 0, true)      // conductor
                             : kind == 1 ? params(0.5f, 0, rough, 1, 0, true)      // plastic
                                         : params(1, 0, rough, 1, 1, false);       // glass
                float3 wo = wo_from_cos(c);
                const int n = 20000;
                auto s = device_samples(p, wo, n, 5);
                int bad = 0, inconsistent = 0;
                float max_w = 0;
                for (int i = 0; i < n; ++i) {
                    float4 a = s[2 * i], b = s[2 * i + 1];
                    int flags = (int)b.w;
                    if (!(flags & 2)) continue;
                    if (!std::isfinite(a.x + a.y + a.z + a.w + b.x + b.y + b.z) || b.x < 0 || b.y < 0 || b.z < 0) ++bad;
                    max_w = std::max(max_w, std::max(b.x, std::max(b.y, b.z)));
                    if (!(flags & 1)) {
                        float hp = bsdf_pdf(&p, wo, make_float3(a.x, a.y, a.z));
                        if (!(std::fabs(hp - a.w) <= 1e-2f * hp)) ++inconsistent;
                    }
                }
                SCOPED_TRACE("roughness " + std::to_string(rough) + " kind " + std::to_string(kind) + " cos " + std::to_string(c));
                EXPECT_EQ(bad, 0);
                EXPECT_LE(inconsistent, n / 1000);
                EXPECT_LE(max_w, 1.0f / 0.03f);
            }
}

// The device's float BSDF against the same code in double on the host, at the
// directions the device sampled: largest relative error of pdf and f.
TEST(BsdfStress, FloatAgainstDouble) {
    std::mt19937 rng(21);
    std::uniform_real_distribution<float> U(0, 1);
    double worst_pdf = 0, worst_f = 0;
    std::vector<double> errs;
    for (int m = 0; m < 24; ++m) {
        BsdfParams p = params(0.2f + 0.8f * U(rng), U(rng) < 0.3f ? 1.0f : U(rng) * 0.5f, 0.05f + 0.95f * U(rng), U(rng),
                              U(rng) < 0.5f ? U(rng) : 0.0f, U(rng) < 0.5f, 1.2f + U(rng));
        float c = 0.02f + 0.98f * U(rng);
        if (bsdf_is_solid(&p) && U(rng) < 0.5f) c = -c;
        float3 wo = wo_from_cos(c);
        auto s = device_samples(p, wo, 5000, 100 + m);
        bsdf_f64::Params q{{p.base.x, p.base.y, p.base.z}, {1, 1, 1}, p.metallic, p.alpha, p.specular, p.ior,
                           p.transmission, p.thin, p.delta};
        double wod[3] = {wo.x, wo.y, wo.z};
        for (int i = 0; i < 5000; ++i) {
            float4 a = s[2 * i], b = s[2 * i + 1];
            int flags = (int)b.w;
            if (!(flags & 2) || (flags & 1)) continue;
            double wi[3] = {a.x, a.y, a.z}, f[3];
            double pdf = bsdf_f64::eval_pdf(q, wod, wi, f);
            if (!(pdf > 0)) continue;
            double ep = std::fabs(a.w - pdf) / pdf;
            // weight = f |cos| / pdf: compare f through it.
            double wd = f[0] * std::fabs(wi[2]) / pdf;
            double ew = std::fabs(b.x - wd) / std::max(wd, 1e-6);
            errs.push_back(std::max(ep, ew));
            worst_pdf = std::max(worst_pdf, ep);
            worst_f = std::max(worst_f, ew);
        }
    }
    std::sort(errs.begin(), errs.end());
    double p999 = errs[(size_t)(0.999 * (errs.size() - 1))];
    std::printf("float vs double over %zu samples: median %.2g, 99.9%% %.2g, max pdf %.2g, max weight %.2g\n", errs.size(),
                errs[errs.size() / 2], p999, worst_pdf, worst_f);
    // Observed on PoCL: median 1.1e-7, 99.9% 6.3e-7, max 8.1e-6 (float has 6e-8
    // relative precision). Bounds 10x that, looser at the very tail: the Fresnel
    // factor near the critical angle (square root of a vanishing cosine) turns
    // a float rounding of wi into a larger change of the value itself.
    EXPECT_LT(errs[errs.size() / 2], 1e-6);
    EXPECT_LT(p999, 1e-5);
    EXPECT_LT(std::max(worst_pdf, worst_f), 1e-2);
}

// The sharpest non-delta lobes (roughness 0.01, GGX alpha 1e-4) do not resolve
// on a sphere-wide grid, so this chi-square bins the sampled directions in the
// tangent plane of each lobe's centre c (the mirror direction; for a solid
// dielectric also the refracted one): wi = normalize(c + a t1 + b t2), over a
// square holding ~99% of a pilot sample (drawn with another seed). Expected
// counts integrate bsdf_pdf with d(omega) = da db / (1 + a^2 + b^2)^(3/2).
TEST(BsdfStress, SharpestGlossyLobesChiSquare) {
    struct Lobe { const char* name; BsdfParams p; float cos_o; };
    std::vector<Lobe> cases = {{"metal", params(0.9f, 1, 0.01f, 1, 0, true), 0.7f},
                               {"metal", params(0.9f, 1, 0.01f, 1, 0, true), 0.3f},
                               {"metal", params(0.9f, 1, 0.01f, 1, 0, true), 0.05f},
                               {"glass", params(1, 0, 0.01f, 1, 1, false), 0.7f},
                               {"glass inside", params(1, 0, 0.01f, 1, 1, false), -0.9f}};
    for (const Lobe& L : cases) {
        const BsdfParams& p = L.p;
        ASSERT_FALSE(p.delta);
        float3 wo = wo_from_cos(L.cos_o);
        // Lobe centres: mirror, and the refracted direction for a solid dielectric.
        std::vector<float3> centres = {make_float3(-wo.x, -wo.y, wo.z)};
        if (bsdf_is_solid(&p)) {
            float3 w = wo, t;
            float eta = bsdf_orient(&p, &w, &w);
            if (refract_local(make_float3(wo.x, wo.y, std::fabs(wo.z)), make_float3(0, 0, 1), eta, &t))
                centres.push_back(make_float3(t.x, t.y, wo.z < 0 ? -t.z : t.z));
        }
        struct Plane { float3 c, t1, t2; double R = 0; };
        std::vector<Plane> planes;
        for (float3 c : centres) {
            Plane pl;
            pl.c = c;
            make_frame(c, &pl.t1, &pl.t2);
            planes.push_back(pl);
        }
        // The plane a direction belongs to (same side of the surface as its centre).
        auto locate = [&](float3 wi, double* a, double* b) -> int {
            for (size_t k = 0; k < planes.size(); ++k) {
                const Plane& pl = planes[k];
                double z = dot(wi, pl.c);
                if (z <= 0 || (wi.z > 0) != (pl.c.z > 0)) continue;
                *a = dot(wi, pl.t1) / z;
                *b = dot(wi, pl.t2) / z;
                return (int)k;
            }
            return -1;
        };
        auto pilot = device_samples(p, wo, 40000, 77);
        std::vector<std::vector<double>> ext(planes.size());
        for (int i = 0; i < 40000; ++i) {
            int flags = (int)pilot[2 * i + 1].w;
            double a, b;
            int k = (flags & 2) && !(flags & 1) ? locate(make_float3(pilot[2 * i].x, pilot[2 * i].y, pilot[2 * i].z), &a, &b) : -1;
            if (k >= 0) ext[k].push_back(std::max(std::fabs(a), std::fabs(b)));
        }
        for (size_t k = 0; k < planes.size(); ++k) {
            ASSERT_GT(ext[k].size(), 500u) << L.name << " lobe " << k;
            std::sort(ext[k].begin(), ext[k].end());
            planes[k].R = ext[k][(size_t)(0.99 * ext[k].size())];
        }
        const int nb = 24, sub = 32, n = 300000;
        auto smp = device_samples(p, wo, n, 1);
        std::vector<double> obs(planes.size() * nb * nb, 0), ex(obs.size(), 0);
        double outside = 0, valid = 0;
        for (int i = 0; i < n; ++i) {
            int flags = (int)smp[2 * i + 1].w;
            if (!(flags & 2) || (flags & 1)) continue;
            valid += 1;
            double a, b;
            int k = locate(make_float3(smp[2 * i].x, smp[2 * i].y, smp[2 * i].z), &a, &b);
            double R = k >= 0 ? planes[k].R : 0;
            if (k < 0 || std::fabs(a) >= R || std::fabs(b) >= R) { outside += 1; continue; }
            int ia = std::min(nb - 1, (int)((a + R) / (2 * R) * nb)), ib = std::min(nb - 1, (int)((b + R) / (2 * R) * nb));
            obs[(k * nb + ia) * nb + ib] += 1;
        }
        double inside_exp = 0;
        for (size_t k = 0; k < planes.size(); ++k) {
            const Plane& pl = planes[k];
            double cell = 2 * pl.R / nb;
            for (int ia = 0; ia < nb; ++ia)
                for (int ib = 0; ib < nb; ++ib) {
                    double acc = 0;
                    for (int u = 0; u < sub; ++u)
                        for (int v = 0; v < sub; ++v) {
                            double a = -pl.R + cell * (ia + (u + 0.5) / sub), b = -pl.R + cell * (ib + (v + 0.5) / sub);
                            float3 d = normalize(pl.c + pl.t1 * (float)a + pl.t2 * (float)b);
                            acc += bsdf_pdf(&p, wo, d) / std::pow(1 + a * a + b * b, 1.5);
                        }
                    double e = acc * cell * cell / (sub * sub) * n;
                    ex[(k * nb + ia) * nb + ib] = e;
                    inside_exp += e;
                }
        }
        double chi2 = 0, po = 0, pe = 0;
        int dof = 0;
        for (size_t i = 0; i < obs.size(); ++i) {
            if (ex[i] < 5) { po += obs[i]; pe += ex[i]; continue; }
            chi2 += (obs[i] - ex[i]) * (obs[i] - ex[i]) / ex[i];
            ++dof;
        }
        // The rest of the continuous mass (outside the squares, or never reached) as one bin.
        double out_exp = valid - inside_exp;
        if (out_exp >= 5) { chi2 += (outside - out_exp) * (outside - out_exp) / out_exp; ++dof; }
        if (pe >= 5) { chi2 += (po - pe) * (po - pe) / pe; ++dof; }
        double pv = mlt_test::chi2_pvalue(chi2, dof - 1);
        std::printf("[alpha 1e-4 %s cos %.2f] %zu lobe(s), chi2 %.1f dof %d p %.3g, in squares %.4f of expected %.4f\n",
                    L.name, L.cos_o, planes.size(), chi2, dof - 1, pv, (valid - outside) / valid, inside_exp / valid);
        EXPECT_GT(pv, 1e-3) << L.name << " cos " << L.cos_o;
    }
}
}  // namespace

// bsdf_eval_pdfs (bidirectional methods: f and both pdfs at once, sharing
// the reflection terms) equals bsdf_eval, bsdf_pdf(wo, wi), bsdf_pdf(wi, wo),
// and bsdf_sample_bidir's reverse pdf equals bsdf_pdf(wi, wo): random
// materials (metallic, rough and smooth, thin and solid transmission) and
// directions on both sides. Tolerance 1e-4 relative (the shared form of the
// visible-normal pdf rounds differently) plus 1e-7 absolute.
TEST(Bsdf, FusedEvalAndPdfsMatchTheSeparateOnes) {
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    auto dir = [&] {
        float z = 2 * u(rng) - 1, ph = 6.2831853f * u(rng), r = std::sqrt(std::max(0.0f, 1 - z * z));
        return make_float3(r * std::cos(ph), r * std::sin(ph), z);
    };
    auto near = [](float a, float b) { return std::fabs(a - b) <= 1e-4f * std::max(std::fabs(a), std::fabs(b)) + 1e-7f; };
    int checked = 0, nonzero = 0;
    for (int i = 0; i < 20000; ++i) {
        BsdfParams p = params(u(rng), u(rng) < 0.3f ? 1.0f : u(rng) * 0.5f, u(rng) < 0.1f ? 0.0f : u(rng), u(rng),
                              u(rng) < 0.4f ? u(rng) : 0.0f, u(rng) < 0.3f, 1.2f + u(rng));
        float3 wo = dir(), wi = dir();
        float fwd = -1, rev = -1;
        float3 f = bsdf_eval_pdfs(&p, wo, wi, &fwd, &rev);
        float3 f0 = bsdf_eval(&p, wo, wi);
        float fwd0 = bsdf_pdf(&p, wo, wi), rev0 = bsdf_pdf(&p, wi, wo);
        ASSERT_TRUE(near(f.x, f0.x) && near(f.y, f0.y) && near(f.z, f0.z)) << i << ": f " << f.x << " vs " << f0.x;
        ASSERT_TRUE(near(fwd, fwd0)) << i << ": fwd " << fwd << " vs " << fwd0;
        ASSERT_TRUE(near(rev, rev0)) << i << ": rev " << rev << " vs " << rev0;
        nonzero += fwd0 > 0 && rev0 > 0;
        BsdfSample s = bsdf_sample_bidir(&p, wo, u(rng), u(rng), u(rng));
        if (s.valid && !s.is_delta) {
            ASSERT_TRUE(near(s.pdf_rev, bsdf_pdf(&p, s.wi, wo))) << i << ": sampled rev " << s.pdf_rev;
            ++checked;
        }
    }
    EXPECT_GT(nonzero, 5000);
    EXPECT_GT(checked, 10000);
}
