// closed_form_test.cpp: every integrator against answers in closed form on
// images that are not uniform, judged block by block (issue 22 item 2).
//
// The scene: a Lambertian plane (albedo 0.5, KHR_materials_specular factor 0,
// so f = rho / pi exactly) at z = -2 facing the camera, nothing else (no
// second bounce exists), lit by
//  - a point light of intensity I at q: L(p) = rho/pi I cos(theta) / r^2,
//    cos(theta) = (q - p).n / r;
//  - a spot at q, turned from the plane's normal, cone angles 0.3 and 0.6:
//    the same times the KHR_lights_punctual falloff
//    clamp((cos - cos_outer) / (cos_inner - cos_outer), 0, 1)^2, whose edge
//    crosses the image;
//  - the point light again, seen by an orthographic camera (no light tracing
//    there: bdpt's and mlt's remaining strategies must still weigh to 1);
//  - a square area light (one-sided, facing the plane) seen through a clear
//    glass slab between it and the plane (`slab`): a slab of parallel faces
//    keeps a ray's direction and shifts it sideways, so the plane's irradiance
//    is E(p) = Int_light L_e T(theta)^2 cos(theta) dw, T = 1 - F the glass's
//    Schlick transmittance at each face (the air-side cosine at both: the
//    radiance scale eta^2 of entering cancels leaving's 1/eta^2) and dw the
//    solid angle of the light point as seen through the slab: for the light
//    point at horizontal distance rho, theta solves
//    rho = H tan(theta) + t tan(theta_t) (H the air above p, t the slab,
//    sin(theta_t) = sin(theta) / eta) and dw = sin(theta) / (rho rho'(theta)) dA.
//    Max depth 4 keeps the one path E D S S L: a reflection inside the slab or
//    off its underside and back to the plane adds two vertices or more.
// A pixel's answer is the mean of L over its box (16 x 16 points of the
// midpoint rule: the radiance is smooth, the rule's error is below 1e-5 of a
// block's value, far below the runs' standard error).
//
// Method: K = 8 renders with independent seeds, 64 x 64, blocks of 16 x 16
// pixels (16; those below 1% of the image mean are left out). The mean: t = (runs' mean - answer) / its standard error
// from the runs, |t| < 5. The shape: each run's blocks over its own image
// mean (the chains' normalisation b is common to a run's blocks and would
// correlate them) against the answer's; t_b from the runs' spread; sum t_b^2
// and max |t_b| against Student-t nulls with 7 degrees of freedom
// (block_stats.h), p > 1e-4 each. Power: the same runs with a bias injected
// in one quadrant (the 2 x 2 blocks of the quadrant with the most light, so
// that the biased blocks are judged ones, scaled by 1 + e) must fail; e
// = 5% must fail for every integrator and case, and the smallest e of 1%, 2%,
// 3%, 5% that fails is printed.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <tuple>

#include "block_stats.h"
#include "common.h"
#include "gltf_writer.h"
#include "shared/camera.h"

using namespace mlt;
using namespace mlt_test;

namespace {

const int K = 16, RES = 64, BLOCK = 16;
const double RHO = 0.5;
const double LIGHT[3] = {0.4, 0.3, -1.0};  // the point light and the spot, 1 above the plane
const double INTENSITY = 2.0;
// The mirror case: a floor y = 0 (z in [-3, 20]) before a perfect mirror z = -3
// (metal, base colour 1: Schlick's F = 1 at every angle), the light at MLIGHT.
const double MLIGHT[3] = {0.3, 1.2, -1.0};
// The slab case: the plane z = -2 seen from the origin looking down -z, a glass slab of ior 1.5
// filling z in [SLAB_LO, SLAB_HI] (40 x 40, so no light path passes beside it) and above it a
// one-sided square light of side SLAB_SIDE at z = SLAB_LIGHT_Z facing the plane, radiance SLAB_LE
// (large: the path tracers find it by BSDF sampling alone, through the glass).
const double SLAB_LO = 0.5, SLAB_HI = 0.7, SLAB_LIGHT_Z = 1.5, SLAB_LE = 2.0, SLAB_IOR = 1.5, SLAB_SIDE = 4.0;
// The directional case: E = 1.5 along -z turned 30 degrees about +x: d = (0, sin 30, -cos 30).
const double SUN_E = 1.5, SUN_TURN = 30.0 * M_PI / 180.0;

enum Light { POINT, SPOT, SUN, AREA };
struct ClosedCase {
    const char* name;
    Light light;
    bool ortho, mirror, slab;
};
void PrintTo(const ClosedCase& c, std::ostream* os) { *os << c.name; }

// The spot's axis: -z turned by 20 degrees about +y (toward -x), as the glTF node's quaternion does.
const double SPOT_TURN = 20.0 * M_PI / 180.0, SPOT_OUTER = 0.6, SPOT_INNER = 0.5 * SPOT_OUTER;  // gltf_writer.h: inner = outer / 2

MiniGltf closed_scene(const ClosedCase& c) {
    MiniGltf g;
    int white = g.add_material_json(
        "{\"pbrMetallicRoughness\":{\"baseColorFactor\":[0.5,0.5,0.5,1],\"metallicFactor\":0,\"roughnessFactor\":1},"
        "\"extensions\":{\"KHR_materials_specular\":{\"specularFactor\":0}}}");
    if (c.mirror) {
        int mirror = g.add_material("[1,1,1,1]", "1", "0");
        g.add_quad({-20, 0, -3}, {-20, 0, 20}, {20, 0, 20}, {20, 0, -3}, {0, 1, 0}, white);
        g.add_quad({-20, 0, -3}, {20, 0, -3}, {20, 20, -3}, {-20, 20, -3}, {0, 0, 1}, mirror);
        g.set_camera({0, 1, 3}, 0.9f);
        g.set_punctual_light({(float)MLIGHT[0], (float)MLIGHT[1], (float)MLIGHT[2]}, {0, 0, 0, 1}, (float)INTENSITY);
        return g;
    }
    g.add_quad({-4, -4, -2}, {4, -4, -2}, {4, 4, -2}, {-4, 4, -2}, {0, 0, 1}, white);
    if (c.slab) {
        int glass = g.add_material_json(
            "{\"pbrMetallicRoughness\":{\"baseColorFactor\":[1,1,1,1],\"metallicFactor\":0,\"roughnessFactor\":0},"
            "\"extensions\":{\"KHR_materials_transmission\":{\"transmissionFactor\":1},\"KHR_materials_ior\":{\"ior\":1.5},"
            "\"KHR_materials_volume\":{\"thicknessFactor\":0.2}}}");
        const float lo = (float)SLAB_LO, hi = (float)SLAB_HI, w = 20, z = (float)SLAB_LIGHT_Z;
        g.add_quad({-w, -w, lo}, {-w, w, lo}, {w, w, lo}, {w, -w, lo}, {0, 0, -1}, glass);
        g.add_quad({-w, -w, hi}, {w, -w, hi}, {w, w, hi}, {-w, w, hi}, {0, 0, 1}, glass);
        g.add_quad({w, -w, lo}, {w, w, lo}, {w, w, hi}, {w, -w, hi}, {1, 0, 0}, glass);
        g.add_quad({-w, -w, lo}, {-w, -w, hi}, {-w, w, hi}, {-w, w, lo}, {-1, 0, 0}, glass);
        g.add_quad({-w, w, lo}, {-w, w, hi}, {w, w, hi}, {w, w, lo}, {0, 1, 0}, glass);
        g.add_quad({-w, -w, lo}, {w, -w, lo}, {w, -w, hi}, {-w, -w, hi}, {0, -1, 0}, glass);
        int light = g.add_material("[0,0,0,1]", "0", "1", "[1,1,1]", SLAB_LE);
        const float a = (float)(0.5 * SLAB_SIDE);
        g.add_quad({-a, -a, z}, {-a, a, z}, {a, a, z}, {a, -a, z}, {0, 0, -1}, light);
        g.set_camera({0, 0, 0}, 0.9f);
        return g;
    }
    if (c.ortho) g.set_orthographic({0, 0, 0}, 1.0f);
    else g.set_camera({0, 0, 0}, 0.9f);
    MiniGltf::V3 q = {(float)LIGHT[0], (float)LIGHT[1], (float)LIGHT[2]};
    if (c.light == SPOT) {
        double h = 0.5 * SPOT_TURN;  // rotation about +y: (0, sin(h), 0, cos(h))
        g.set_punctual_light(q, {0, (float)std::sin(h), 0, (float)std::cos(h)}, (float)INTENSITY, (float)SPOT_OUTER);
    } else if (c.light == SUN) {
        double h = 0.5 * SUN_TURN;  // about +x
        g.set_directional_light({(float)std::sin(h), 0, 0, (float)std::cos(h)}, (float)SUN_E);
    } else {
        g.set_punctual_light(q, {0, 0, 0, 1}, (float)INTENSITY);
    }
    return g;
}

// Radiance leaving point p of a Lambertian surface of normal n lit by a point
// light (or spot) of intensity I at q, unoccluded.
double lit(const ClosedCase& c, const double p[3], const double n[3], const double q[3]) {
    double v[3] = {q[0] - p[0], q[1] - p[1], q[2] - p[2]};
    double r2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2], r = std::sqrt(r2);
    double cos_p = (v[0] * n[0] + v[1] * n[1] + v[2] * n[2]) / r;
    if (!(cos_p > 0)) return 0;
    double L = RHO / M_PI * INTENSITY * cos_p / r2;
    if (c.light == SPOT) {
        // the spot's axis: R_y(SPOT_TURN) (0, 0, -1) = (-sin, 0, -cos); the cosine of -v with it
        double ax[3] = {-std::sin(SPOT_TURN), 0.0, -std::cos(SPOT_TURN)};
        double cd = -(v[0] * ax[0] + v[1] * ax[1] + v[2] * ax[2]) / r;
        double ci = std::cos(SPOT_INNER), co = std::cos(SPOT_OUTER);
        double a = std::clamp((cd - co) / (ci - co), 0.0, 1.0);
        L *= a * a;
    }
    return L;
}

// Irradiance at p (on the plane z = -2) from the light through the slab: the
// midpoint rule over the light (24 x 24 points; the integrand is smooth there).
// theta by Newton's method on the monotone rho(theta) (the same function for
// every p on the plane), started from a table of it.
double slab_irradiance(const double p[3]) {
    const int n = 24;
    const double H = (SLAB_LO - p[2]) + (SLAB_LIGHT_Z - SLAB_HI), t = SLAB_HI - SLAB_LO, eta = SLAB_IOR;
    const double f0 = ((eta - 1) / (eta + 1)) * ((eta - 1) / (eta + 1));
    auto rho_of = [&](double th, double* drho) {
        double st = std::sin(th) / eta, ct = std::sqrt(1 - st * st), c = std::cos(th);
        *drho = H / (c * c) + t * c / (eta * ct * ct * ct);
        return H * std::tan(th) + t * st / ct;
    };
    // theta at rho = k * STEP by bisection, once
    static const double STEP = 0.01;
    static std::vector<double> table;
    if (table.empty())
        for (int k = 0; k <= 2000; ++k) {
            double lo = 0, hi = 0.5 * M_PI - 1e-9, d;
            for (int it = 0; it < 60; ++it) {
                double mid = 0.5 * (lo + hi);
                (rho_of(mid, &d) < k * STEP ? lo : hi) = mid;
            }
            table.push_back(0.5 * (lo + hi));
        }
    double sum = 0;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            double lx = SLAB_SIDE * ((i + 0.5) / n - 0.5), ly = SLAB_SIDE * ((j + 0.5) / n - 0.5);
            double rho = std::hypot(lx - p[0], ly - p[1]), rp = 0;
            double u = std::min(rho / STEP, (double)table.size() - 1.001);
            int k = (int)u;
            double th = table[k] + (u - k) * (table[k + 1] - table[k]);
            for (int it = 0; it < 3; ++it) th -= (rho_of(th, &rp) - rho) / rp;
            rho_of(th, &rp);
            // dw / dA = sin(theta) / (rho rho'); at rho -> 0 its limit 1 / rho'(0)^2
            double jac = rho > 1e-9 ? std::sin(th) / (rho * rp) : 1.0 / (rp * rp);
            double c = 1 - std::cos(th), T = 1 - (f0 + (1 - f0) * c * c * c * c * c);
            sum += SLAB_LE * T * T * std::cos(th) * jac * (SLAB_SIDE * SLAB_SIDE) / (n * n);
        }
    return sum;
}

// Radiance along the camera ray (o, d). virtual_source: the floor also lit by
// the light's image in the mirror (paths E D S L, which only light tracing
// samples with a point light: bdpt, mmlt, mlt; pt, pssmlt, pmc and erpt
// converge to the image without them). No integrator samples E S D S L (no
// edge joins two non-specular vertices), so the floor seen in the mirror has
// the direct light only; the floor cannot see itself in the mirror (a ray
// leaving the floor upward still rises after the vertical mirror).
double trace(const ClosedCase& c, float3 of, float3 df, bool virtual_source) {
    double o[3] = {of.x, of.y, of.z}, d[3] = {df.x, df.y, df.z};
    if (!c.mirror) {
        double t = (-2.0 - o[2]) / d[2];
        double p[3] = {o[0] + t * d[0], o[1] + t * d[1], -2.0}, n[3] = {0, 0, 1};
        if (c.light == SUN) return RHO / M_PI * SUN_E * std::cos(SUN_TURN);
        if (c.slab) return RHO / M_PI * slab_irradiance(p);
        return lit(c, p, n, LIGHT);
    }
    double n[3] = {0, 1, 0}, image[3] = {MLIGHT[0], MLIGHT[1], -6.0 - MLIGHT[2]};
    bool via_mirror = false;
    for (int bounce = 0; bounce < 2; ++bounce) {
        double tf = d[1] < 0 ? -o[1] / d[1] : INFINITY;   // the floor
        double tm = d[2] < 0 ? (-3.0 - o[2]) / d[2] : INFINITY;  // the mirror
        if (tf < tm) {
            double p[3] = {o[0] + tf * d[0], 0.0, o[2] + tf * d[2]};
            if (std::fabs(p[0]) > 20 || p[2] > 20) return 0;
            double L = lit(c, p, n, MLIGHT);
            if (virtual_source && !via_mirror) L += lit(c, p, n, image);
            return L;
        }
        if (!std::isfinite(tm)) return 0;
        for (int k = 0; k < 3; ++k) o[k] += tm * d[k];
        d[2] = -d[2];
        via_mirror = true;
    }
    return 0;
}

// The answer per pixel (grey: luminance = the value), by the midpoint rule over the pixel.
// The slab's irradiance costs a quadrature of its own per point: the pixel's centre alone there (E is
// smooth over a pixel: the rule's error is of order (pixel / distance)^2 / 24, 1e-5 of the value).
std::vector<float> answer(const ClosedCase& c, const Camera& cam, bool virtual_source) {
    std::vector<float> img(3 * RES * RES);
    const int n = c.slab ? 1 : 16;
    for (int py = 0; py < RES; ++py)
        for (int px = 0; px < RES; ++px) {
            double sum = 0;
            for (int j = 0; j < n; ++j)
                for (int i = 0; i < n; ++i) {
                    float3 o, d = camera_ray(cam, px + (i + 0.5f) / n, py + (j + 0.5f) / n, &o);
                    sum += trace(c, o, d, virtual_source);
                }
            for (int k = 0; k < 3; ++k) img[3 * (py * RES + px) + k] = (float)(sum / (n * n));
        }
    return img;
}

struct Judged {
    double t_mean;
    BlockVerdict shape;
};

// Runs (per-run block means and image means) judged against the answer, with
// the blocks of the brightest quadrant (of the answer) scaled by 1 + bias.
Judged judge(const std::vector<std::vector<double>>& blocks, const std::vector<double>& truth, double bias) {
    int cw = RES / BLOCK, h = cw / 2;
    auto quadrant = [&](int c) { return (c / cw >= h) * 2 + (c % cw >= h); };
    double light[4] = {0, 0, 0, 0};
    for (int c = 0; c < (int)truth.size(); ++c) light[quadrant(c)] += truth[c];
    int brightest = (int)(std::max_element(light, light + 4) - light);
    std::vector<std::vector<double>> shape;
    std::vector<std::vector<double>> means;
    for (auto b : blocks) {
        for (int c = 0; c < (int)b.size(); ++c)
            if (quadrant(c) == brightest) b[c] *= 1 + bias;
        double m = 0;
        for (double x : b) m += x / b.size();
        for (double& x : b) x /= m;
        shape.push_back(b);
        means.push_back({m});
    }
    double tm = 0;
    for (double x : truth) tm += x / truth.size();
    BlockRuns s = block_runs(shape), mr = block_runs(means);
    std::vector<double> t;
    // Standard errors get a floor of 1e-6 of the value: float sums (a deterministic image, as pt's
    // under the sun, has no spread between runs at all).
    for (size_t c = 0; c < truth.size(); ++c) {
        // blocks the light barely reaches (below 1% of the image mean: the spot's cone edge) are left
        // out: K runs' spread cannot estimate the variance of what few of their samples see
        if (truth[c] < 0.01 * tm) continue;
        double se = std::sqrt(s.var[c] / K + 1e-12 * (truth[c] / tm) * (truth[c] / tm));
        t.push_back((s.mean[c] - truth[c] / tm) / se);
        if (getenv("MLT_TEST_VERBOSE") && bias == 0 && std::fabs(t.back()) > 3)
            std::printf("  block %zu: t %.1f, %.5g vs %.5g (se %.3g)\n", c, t.back(), s.mean[c], truth[c] / tm, se);
    }
    Judged j;
    j.t_mean = (mr.mean[0] - tm) / std::sqrt(mr.var[0] / K + 1e-12 * tm * tm);
    j.shape = judge_t(t, K - 1);
    return j;
}

bool passes(const Judged& j) { return std::fabs(j.t_mean) < 5 && j.shape.p_sum > 1e-4 && j.shape.p_max > 1e-4; }

// One test per case and integrator (ctest -j balances them).
class ClosedForm : public ::testing::TestWithParam<std::tuple<ClosedCase, const char*>> {};

TEST_P(ClosedForm, BlockByBlock) {
    const ClosedCase& c = std::get<0>(GetParam());
    const char* integ = std::get<1>(GetParam());
    std::string in = integ;
    // "mlt+manifold": mlt with the manifold perturbation (mlt_manifold.h, --manifold all) in place of
    // the caustic one (E D S S L here)
    const bool manifold = in == "mlt+manifold";
    if (manifold) in = "mlt";
    // "pt+mnee": pt with manifold next-event estimation (mnee.h): E D S S L by a connection
    const bool mnee = in == "pt+mnee";
    if (mnee) in = "pt";
    mlt_test::ensure_tmp_dir();
    // other processes write the same scene at once: each its own file, renamed over the shared name
    std::string path = mlt_test::tmp_path(std::string("closed_form_") + c.name + ".gltf"), tmp = unique_tmp(path);
    std::ofstream(tmp) << closed_scene(c).json();
    std::filesystem::rename(tmp, path);
    auto ls = mlt_test::load(path, RES, RES);
    ASSERT_EQ(ls.scene.camera.orthographic != 0, c.ortho);
    bool light_tracing = in == "bdpt" || in == "mmlt" || in == "mlt";
    auto ta = std::chrono::steady_clock::now();
    std::vector<double> truth = block_means(answer(c, ls.scene.camera, light_tracing), RES, RES, BLOCK);
    double answer_secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - ta).count();
    RenderSettings st;
    st.integrator = in;
    st.manifold = manifold ? 2 : 0;
    if (mnee) st.mnee = 1;  // else the default (bdpt: on; no path here is one it owns)
    // the mirror case's paths have two bounces, the slab's three (E D S S L); none has four, and the
    // slab's next paths (a reflection inside it or off its underside and back) have five
    st.max_depth = 4;
    st.spp = in == "pt" || in == "bdpt" ? 8 : (in == "mlt" || in == "mmlt" ? 128 : 64);
    // mlt's and mmlt's blocks spread most (at 64 per pixel the smallest bias they rejected was 5%,
    // the others' 1-2%): twice the budget, and mlt's chains of 32 mutations instead of 256 (they start
    // where seeds land: more chains, less spread between runs' blocks)
    if (in == "mlt") st.chain_length = 32;
    // through the slab the path tracers find the light by BSDF sampling alone: 4 times their budget
    // (at 8 per pixel pt and bdpt rejected 5% and not 3%)
    if (c.slab && (in == "pt" || in == "bdpt") && !mnee) st.spp *= 4;
    std::vector<std::vector<double>> blocks;
    auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < K; ++k) {
        st.seed = 300 + 11 * k;
        auto img = mlt_test::render_image(ls, st);
        ASSERT_TRUE(mlt_test::all_finite(img)) << integ;
        blocks.push_back(block_means(img, RES, RES, BLOCK));
    }
    double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    Judged j = judge(blocks, truth, 0.0);
    double smallest = 0;
    for (double e : {0.01, 0.02, 0.03, 0.05})
        if (!passes(judge(blocks, truth, e))) { smallest = e; break; }
    std::printf("[%s %s] answer %.1f s, %d runs %.1f s; mean t %+.2f; %d blocks: sum t^2 %.1f (p %.3g), max |t| %.2f (p %.3g); "
                "smallest quadrant bias rejected: %s\n",
                c.name, integ, answer_secs, K, secs, j.t_mean, j.shape.blocks, j.shape.sum_t2, j.shape.p_sum, j.shape.max_t, j.shape.p_max,
                smallest > 0 ? (std::to_string((int)std::lround(100 * smallest)) + "%").c_str() : "none up to 5%");
    EXPECT_LT(std::fabs(j.t_mean), 5.0) << integ << ": the image mean";
    EXPECT_GT(j.shape.p_sum, 1e-4) << integ << ": a bias over a region of blocks";
    EXPECT_GT(j.shape.p_max, 1e-4) << integ << ": a block far from the answer";
    EXPECT_FALSE(passes(judge(blocks, truth, 0.05))) << integ << ": a 5% bias in one quadrant is not seen";
}

INSTANTIATE_TEST_SUITE_P(Plane, ClosedForm,
                         ::testing::Combine(::testing::Values(ClosedCase{"point", POINT, false, false, false},
                                                              ClosedCase{"spot", SPOT, false, false, false},
                                                              ClosedCase{"point_ortho", POINT, true, false, false},
                                                              ClosedCase{"sun", SUN, false, false, false},
                                                              ClosedCase{"mirror", POINT, false, true, false},
                                                              ClosedCase{"slab", AREA, false, false, true}),
                                            ::testing::Values("pt", "bdpt", "pssmlt", "mmlt", "pmc", "erpt", "mlt")),
                         [](const auto& info) {
                             return std::string(std::get<0>(info.param).name) + "_" + std::get<1>(info.param);
                         });

// The manifold perturbation where it works: the plane lit through the slab (E D S S L, an area light;
// the mirror's light is a point, which no perturbation of mlt reconnects through a mirror); and
// manifold next-event estimation, which connects the plane to the light through both faces.
INSTANTIATE_TEST_SUITE_P(Manifold, ClosedForm,
                         ::testing::Combine(::testing::Values(ClosedCase{"slab", AREA, false, false, true}),
                                            ::testing::Values("mlt+manifold", "pt+mnee")),
                         [](const auto& info) {
                             std::string in = std::get<1>(info.param);
                             return std::string(std::get<0>(info.param).name) + "_" + (in == "pt+mnee" ? "pt_mnee" : "mlt_manifold");
                         });

}  // namespace
