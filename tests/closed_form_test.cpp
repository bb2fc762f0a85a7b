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
// in one quadrant (the top-left 2 x 2 blocks scaled by 1 + e) must fail; e
// = 5% must fail for every integrator and case, and the smallest e of 1%, 2%,
// 3%, 5% that fails is printed.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>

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

struct ClosedCase {
    const char* name;
    bool spot, ortho;
};
void PrintTo(const ClosedCase& c, std::ostream* os) { *os << c.name; }

// The spot's axis: -z turned by 20 degrees about +y (toward -x), as the glTF node's quaternion does.
const double SPOT_TURN = 20.0 * M_PI / 180.0, SPOT_OUTER = 0.6, SPOT_INNER = 0.5 * SPOT_OUTER;  // gltf_writer.h: inner = outer / 2

MiniGltf plane_scene(const ClosedCase& c) {
    MiniGltf g;
    int white = g.add_material_json(
        "{\"pbrMetallicRoughness\":{\"baseColorFactor\":[0.5,0.5,0.5,1],\"metallicFactor\":0,\"roughnessFactor\":1},"
        "\"extensions\":{\"KHR_materials_specular\":{\"specularFactor\":0}}}");
    g.add_quad({-4, -4, -2}, {4, -4, -2}, {4, 4, -2}, {-4, 4, -2}, {0, 0, 1}, white);
    if (c.ortho) g.set_orthographic({0, 0, 0}, 1.0f);
    else g.set_camera({0, 0, 0}, 0.9f);
    MiniGltf::V3 q = {(float)LIGHT[0], (float)LIGHT[1], (float)LIGHT[2]};
    if (c.spot) {
        double h = 0.5 * SPOT_TURN;  // rotation about +y: (0, sin(h), 0, cos(h))
        g.set_punctual_light(q, {0, (float)std::sin(h), 0, (float)std::cos(h)}, (float)INTENSITY, (float)SPOT_OUTER);
    } else {
        g.set_punctual_light(q, {0, 0, 0, 1}, (float)INTENSITY);
    }
    return g;
}

// Radiance leaving plane point (x, y, -2) toward the camera.
double radiance(const ClosedCase& c, double x, double y) {
    double v[3] = {LIGHT[0] - x, LIGHT[1] - y, LIGHT[2] + 2.0};
    double r2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2], r = std::sqrt(r2);
    double L = RHO / M_PI * INTENSITY * (v[2] / r) / r2;
    if (c.spot) {
        // the spot's axis: R_y(SPOT_TURN) (0, 0, -1) = (-sin, 0, -cos); the cosine of -v with it
        double ax[3] = {-std::sin(SPOT_TURN), 0.0, -std::cos(SPOT_TURN)};
        double cd = -(v[0] * ax[0] + v[1] * ax[1] + v[2] * ax[2]) / r;
        double ci = std::cos(SPOT_INNER), co = std::cos(SPOT_OUTER);
        double a = std::clamp((cd - co) / (ci - co), 0.0, 1.0);
        L *= a * a;
    }
    return L;
}

// The answer per pixel (grey: luminance = the value), by the midpoint rule over the pixel.
std::vector<float> answer(const ClosedCase& c, const Camera& cam) {
    std::vector<float> img(3 * RES * RES);
    const int n = 16;
    for (int py = 0; py < RES; ++py)
        for (int px = 0; px < RES; ++px) {
            double sum = 0;
            for (int j = 0; j < n; ++j)
                for (int i = 0; i < n; ++i) {
                    float3 o, d = camera_ray(cam, px + (i + 0.5f) / n, py + (j + 0.5f) / n, &o);
                    double t = (-2.0 - o.z) / d.z;
                    sum += radiance(c, o.x + t * d.x, o.y + t * d.y);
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
// the blocks of the top-left quadrant scaled by 1 + bias.
Judged judge(const std::vector<std::vector<double>>& blocks, const std::vector<double>& truth, double bias) {
    int cw = RES / BLOCK;
    std::vector<std::vector<double>> shape;
    std::vector<std::vector<double>> means;
    for (auto b : blocks) {
        for (int c = 0; c < (int)b.size(); ++c)
            if (c % cw < cw / 2 && c / cw < cw / 2) b[c] *= 1 + bias;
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
    for (size_t c = 0; c < truth.size(); ++c) {
        double se = std::sqrt(s.var[c] / K);
        // blocks the light barely reaches (below 1% of the image mean: the spot's cone edge) are left
        // out: K runs' spread cannot estimate the variance of what few of their samples see
        if (truth[c] < 0.01 * tm) continue;
        if (se > 0) t.push_back((s.mean[c] - truth[c] / tm) / se);
        if (getenv("MLT_TEST_VERBOSE") && bias == 0 && std::fabs(t.back()) > 3)
            std::printf("  block %zu: t %.1f, %.5g vs %.5g (se %.3g)\n", c, t.back(), s.mean[c], truth[c] / tm, se);
    }
    Judged j;
    j.t_mean = (mr.mean[0] - tm) / std::sqrt(mr.var[0] / K);
    j.shape = judge_t(t, K - 1);
    return j;
}

bool passes(const Judged& j) { return std::fabs(j.t_mean) < 5 && j.shape.p_sum > 1e-4 && j.shape.p_max > 1e-4; }

class ClosedForm : public ::testing::TestWithParam<ClosedCase> {};

TEST_P(ClosedForm, EveryIntegratorBlockByBlock) {
    const ClosedCase& c = GetParam();
    mlt_test::ensure_tmp_dir();
    std::string path = mlt_test::tmp_path(std::string("closed_form_") + c.name + ".gltf");
    std::ofstream(path) << plane_scene(c).json();
    auto ls = mlt_test::load(path, RES, RES);
    ASSERT_EQ(ls.scene.camera.orthographic != 0, c.ortho);
    std::vector<double> truth = block_means(answer(c, ls.scene.camera), RES, RES, BLOCK);
    for (const char* integ : {"pt", "bdpt", "pssmlt", "mmlt", "pmc", "erpt", "mlt"}) {
        RenderSettings st;
        st.integrator = integ;
        st.max_depth = 4;  // one bounce exists
        std::string in = integ;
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
                         ::testing::Values(ClosedCase{"point", false, false}, ClosedCase{"spot", true, false},
                                           ClosedCase{"point_ortho", false, true}),
                         [](const auto& info) { return std::string(info.param.name); });

}  // namespace
