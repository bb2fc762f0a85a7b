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
//    there: bdpt's and mlt's remaining strategies must still weigh to 1).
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
#include <cmath>
#include <cstdio>
#include <fstream>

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
// The directional case: E = 1.5 along -z turned 30 degrees about +x: d = (0, sin 30, -cos 30).
const double SUN_E = 1.5, SUN_TURN = 30.0 * M_PI / 180.0;

enum Light { POINT, SPOT, SUN };
struct ClosedCase {
    const char* name;
    Light light;
    bool ortho, mirror;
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
std::vector<float> answer(const ClosedCase& c, const Camera& cam, bool virtual_source) {
    std::vector<float> img(3 * RES * RES);
    const int n = 16;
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

class ClosedForm : public ::testing::TestWithParam<ClosedCase> {};

TEST_P(ClosedForm, EveryIntegratorBlockByBlock) {
    const ClosedCase& c = GetParam();
    mlt_test::ensure_tmp_dir();
    std::string path = mlt_test::tmp_path(std::string("closed_form_") + c.name + ".gltf");
    std::ofstream(path) << closed_scene(c).json();
    auto ls = mlt_test::load(path, RES, RES);
    ASSERT_EQ(ls.scene.camera.orthographic != 0, c.ortho);
    for (const char* integ : {"pt", "bdpt", "pssmlt", "mmlt", "pmc", "erpt", "mlt"}) {
        std::string in = integ;
        if (c.light == SUN && in == "mlt") continue;  // mlt refuses distant lights (issue 25)
        bool light_tracing = in == "bdpt" || in == "mmlt" || in == "mlt";
        std::vector<double> truth = block_means(answer(c, ls.scene.camera, light_tracing), RES, RES, BLOCK);
        RenderSettings st;
        st.integrator = integ;
        st.max_depth = 4;  // at most two bounces exist (the mirror case)
        st.spp = in == "pt" || in == "bdpt" ? 8 : (in == "mlt" || in == "mmlt" ? 128 : 64);
        // mlt's and mmlt's blocks spread most (at 64 per pixel the smallest bias they rejected was 5%,
        // the others' 1-2%): twice the budget, and mlt's chains of 32 mutations instead of 256 (they start
        // where seeds land: more chains, less spread between runs' blocks)
        if (in == "mlt") st.chain_length = 32;
        std::vector<std::vector<double>> blocks;
        for (int k = 0; k < K; ++k) {
            st.seed = 300 + 11 * k;
            auto img = mlt_test::render_image(ls, st);
            ASSERT_TRUE(mlt_test::all_finite(img)) << integ;
            blocks.push_back(block_means(img, RES, RES, BLOCK));
        }
        Judged j = judge(blocks, truth, 0.0);
        double smallest = 0;
        for (double e : {0.01, 0.02, 0.03, 0.05})
            if (!passes(judge(blocks, truth, e))) { smallest = e; break; }
        std::printf("[%s %s] mean t %+.2f; %d blocks: sum t^2 %.1f (p %.3g), max |t| %.2f (p %.3g); smallest quadrant "
                    "bias rejected: %s\n",
                    c.name, integ, j.t_mean, j.shape.blocks, j.shape.sum_t2, j.shape.p_sum, j.shape.max_t, j.shape.p_max,
                    smallest > 0 ? (std::to_string((int)std::lround(100 * smallest)) + "%").c_str() : "none up to 5%");
        EXPECT_LT(std::fabs(j.t_mean), 5.0) << integ << ": the image mean";
        EXPECT_GT(j.shape.p_sum, 1e-4) << integ << ": a bias over a region of blocks";
        EXPECT_GT(j.shape.p_max, 1e-4) << integ << ": a block far from the answer";
        EXPECT_FALSE(passes(judge(blocks, truth, 0.05))) << integ << ": a 5% bias in one quadrant is not seen";
    }
}

INSTANTIATE_TEST_SUITE_P(Plane, ClosedForm,
                         ::testing::Values(ClosedCase{"point", POINT, false, false}, ClosedCase{"spot", SPOT, false, false},
                                           ClosedCase{"point_ortho", POINT, true, false},
                                           ClosedCase{"sun", SUN, false, false}, ClosedCase{"mirror", POINT, false, true}),
                         [](const auto& info) { return std::string(info.param.name); });

}  // namespace
