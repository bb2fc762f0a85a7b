// End to end: the path tracer still reproduces the committed references, and
// PSSMLT and PMC-ERPT converge to them, judged block by block against each
// estimator's own variance.
//
// What is independent and what is not: the committed references
// (tests/data/ref_*_48.exr, tools/make_references.sh) were made by our own
// path tracer, so these tests prove agreement between our estimators and with
// an earlier version of our path tracer, not correctness against an outside
// answer. The independent checks are the analytic furnaces
// (estimators_test.cpp, stress_test.cpp: L_e / (1 - rho) for every integrator).
//
// Method: K independent renders (seeds) of each integrator, judged against the
// reference R and its variance v (per pixel, from the spread of the 16
// independent parts it was rendered in: ref_*_48_var.exr; per channel,
// combined for luminance as if the channels were fully correlated, an upper
// bound; the path tracer's pixels are independent, so a region's variance is
// the sum of its pixels').
//
// Every estimator here rests its brightness on uniform (path-traced) samples:
// pt's own, pssmlt's bootstrap and large steps (b), pmc's seeds. Their rare
// paths (the caustic seen through glass, light through the door gap) make
// them heavy-tailed: 8 runs of 64 spp mostly miss them, so the runs' spread
// understates the variance and their mean sits a few percent low (measured
// on the caustic: every block of the path tracer 3-4% low with t down to -50
// when judged by the runs' own spread, while a second 32768-spp reference
// agrees with the first within its noise, sum of t^2 35 over 36 blocks). So
// an estimator's variance is taken as at least the path tracer's at its
// count of uniform samples, v 32768 / (K n), n per pixel per run.
//
// - The mean: t = (mean of runs - mean of R) / sqrt(own + v_mean), within 5.
// - The shape: each run's 8x8-pixel block means divided by its image mean,
//   against R's; t_b from the runs' spread (for pt and pmc, whose blocks are
//   their uniform samples moved at most a few pixels, at least the variance
//   above; pssmlt's shape comes from its chains and its uniform samples only
//   set b, which the division removes and the mean test checks) plus R's. Two
//   statistics, each with its null distribution simulated from Student-t draws
//   with K - 1 degrees of freedom (Welch), so the tolerance is a p-value, not
//   a multiple of one observed run: the sum of t_b^2 (a bias spread over a
//   region) and the largest |t_b| (one wrong block); both p > 1e-4.
#include <algorithm>
#include <cctype>
#include <cstdio>

#include "block_stats.h"
#include "common.h"

using namespace mlt;
using namespace mlt_test;

namespace {

const int K = 8;                // independent runs per integrator
const int BLOCK = 8;            // block edge in pixels
const double REF_SPP = 32768;   // spp of the committed references

// Sum over each block x block cell of an image of pixel(p), p the pixel's 3 floats.
template <typename Pixel>
std::vector<double> sum_cells(const std::vector<float>& img, int w, int h, int block, Pixel pixel) {
    int cw = w / block, ch = h / block;
    std::vector<double> out(cw * ch, 0.0);
    for (int y = 0; y < ch * block; ++y)
        for (int x = 0; x < cw * block; ++x) out[(y / block) * cw + x / block] += pixel(&img[3 * (y * w + x)]);
    return out;
}

// Mean luminance of each block x block cell of an image.
std::vector<double> cells_of(const std::vector<float>& img, int w, int h, int block) {
    double n = (double)block * block;
    return sum_cells(img, w, h, block, [&](const float* p) { return (0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]) / n; });
}

// Per-cell variance of the reference's mean luminance from its per-channel
// variance image: channels taken as fully correlated, pixels as independent.
std::vector<double> ref_variance(const std::vector<float>& var, int w, int h, int block) {
    double n = (double)block * block;
    return sum_cells(var, w, h, block, [&](const float* p) {
        double sd = 0.2126 * std::sqrt(std::max(0.0f, p[0])) + 0.7152 * std::sqrt(std::max(0.0f, p[1])) +
                    0.0722 * std::sqrt(std::max(0.0f, p[2]));
        return sd * sd / (n * n);
    });
}

struct Runs {
    std::vector<double> mean, var;   // per block: mean and variance over runs of the block / image mean
    double image_mean = 0, image_var = 0;  // the image mean luminance over runs
    double uniform_spp = 0;          // uniform samples per pixel per run
};

// K renders with independent seeds.
Runs render_runs(const mlt_test::LoadedScene& ls, RenderSettings st, int w, int h) {
    std::vector<std::vector<double>> shape;
    std::vector<double> means;
    Runs r;
    for (int k = 0; k < K; ++k) {
        st.seed = 1000 + 17 * k;
        RenderStats rs;
        auto img = mlt_test::render_image(ls, st, &rs);
        EXPECT_TRUE(mlt_test::all_finite(img)) << st.integrator;
        double m = mlt_test::mean_luminance(img);
        std::vector<double> c = cells_of(img, w, h, BLOCK);
        for (double& x : c) x /= m;
        shape.push_back(c);
        means.push_back(m);
        r.uniform_spp += rs.uniform_samples / ((double)w * h) / K;
    }
    size_t cells = shape[0].size();
    r.mean.assign(cells, 0.0);
    r.var.assign(cells, 0.0);
    for (size_t c = 0; c < cells; ++c) {
        for (int k = 0; k < K; ++k) r.mean[c] += shape[k][c] / K;
        for (int k = 0; k < K; ++k) r.var[c] += (shape[k][c] - r.mean[c]) * (shape[k][c] - r.mean[c]) / (K - 1);
    }
    for (double m : means) r.image_mean += m / K;
    for (double m : means) r.image_var += (m - r.image_mean) * (m - r.image_mean) / (K - 1);
    return r;
}

// Shape statistics of x against the reference's shape (ref / ref_mean, with
// variance ref_var / ref_mean^2); floor: the least variance of x's mean per
// block. bias: x's top-left quadrant of blocks taken as scaled by 1 + bias
// (the power check), which moves its shape by the same factor over the
// image mean's change.
BlockVerdict judge_shape(const Runs& x, const std::vector<double>& ref, double ref_mean, const std::vector<double>& ref_var,
                         bool floor, double bias = 0) {
    std::vector<double> t;
    int cw = 48 / BLOCK;
    auto in_quadrant = [&](size_t c) { return (int)c % cw < cw / 2 && (int)c / cw < cw / 2; };
    double scale_mean = 1;  // the image mean's factor: the shapes average 1 over the blocks
    for (size_t c = 0; c < ref.size(); ++c)
        if (in_quadrant(c)) scale_mean += bias * x.mean[c] / ref.size();
    for (size_t c = 0; c < ref.size(); ++c) {
        bool q = in_quadrant(c);
        double f = (q ? 1 + bias : 1.0) / scale_mean;
        double own = x.var[c] * f * f / K;
        if (floor) own = std::max(own, ref_var[c] * REF_SPP / (K * x.uniform_spp) / (x.image_mean * x.image_mean));
        double se2 = own + ref_var[c] / (ref_mean * ref_mean);
        double d = x.mean[c] * f - ref[c] / ref_mean;
        if (!(se2 > 0)) {  // black in every run and in the reference
            EXPECT_NEAR(d, 0.0, 1e-9) << "a noiseless block differs, block " << c;
            continue;
        }
        t.push_back(d / std::sqrt(se2));
        if (getenv("MLT_TEST_VERBOSE") && bias == 0 && std::fabs(t.back()) > 3)
            std::printf("  block %zu: %.5g, reference %.5g, t %.1f (se %.3g, runs' sd %.3g)\n", c, x.mean[c],
                        ref[c] / ref_mean, t.back(), std::sqrt(se2), std::sqrt(x.var[c]));
    }
    return judge_t(t, K - 1);
}

struct ConvergeCase {
    const char* scene;
    const char* integrator;  // "mlt:S": mlt at perturbation share S; "pmc+P": pmc with P's path chains
};
void PrintTo(const ConvergeCase& c, std::ostream* os) { *os << c.scene << " " << c.integrator; }

class Converges : public ::testing::TestWithParam<ConvergeCase> {};

// One test per scene and integrator (ctest -j balances them). mlt also with
// each kind of move alone: "mlt:0" the bidirectional mutation alone (perturb
// share 0), "mlt:1" the perturbations alone (share 1: paths none moves stay;
// the seeds supply ergodicity, as in erpt). "pmc+erpt", "pmc+mlt": pmc with
// erpt's or mlt's path chains among its generations (--pmc-paths, the
// probability of a path generation adapted). Power: the same runs with their
// top-left quadrant of blocks scaled by 1 + e are judged again and the
// smallest e of 2%, 5%, 10% that fails is printed. Not asserted: measured,
// this test is weak: it catches gross errors on scenes with glass and a door
// gap, not small biases. At 64 spp per run cornell pt and bdpt reject 5% and
// every other case none up to 10%; the image means of the chain integrators
// on the door lie up to 13% from the reference at |t| near 1 (erpt and mlt
// have 4 uniform spp per run, mmlt 3). 256 spp per run (four times the suite
// time: 908 s of its 2056) bought cornell bdpt 2% and pssmlt 10% and nothing
// elsewhere. The power of the suite's block tests is in closed_form_test.cpp
// (1-3% for every integrator).
TEST_P(Converges, BlockByBlockToTheReference) {
    const ConvergeCase& c = GetParam();
    auto ls = mlt_test::load(mlt_test::scene_path(std::string(c.scene) + ".gltf"), 48, 48);
    int w = 0, h = 0;
    std::string base = std::string(MLT_SOURCE_DIR) + "/tests/data/ref_" + c.scene + "_48";
    auto ref_img = read_image(base + ".exr", &w, &h);
    ASSERT_EQ(w, 48);
    ASSERT_EQ(h, 48);
    auto ref_var_img = read_image(base + "_var.exr", &w, &h);
    ASSERT_EQ(w, 48);
    RenderSettings st;
    st.max_depth = 8;  // the references' depth
    st.spp = 64;
    std::vector<double> ref_blocks = cells_of(ref_img, w, h, BLOCK), var_blocks = ref_variance(ref_var_img, w, h, BLOCK);
    double ref_mean = mlt_test::mean_luminance(ref_img), ref_mean_var = 0;
    for (double v : ref_variance(ref_var_img, w, h, 1)) ref_mean_var += v / ((double)w * h * w * h);
    std::string integ = c.integrator;
    st.perturb_share = 0.5;
    st.pmc_paths = "none";
    if (integ.rfind("mlt:", 0) == 0) {
        st.perturb_share = std::atof(integ.c_str() + 4);
        integ = "mlt";
    }
    if (integ.rfind("pmc+", 0) == 0) {
        st.pmc_paths = integ.substr(4);
        integ = "pmc";
    }
    // "pt+mnee", "bdpt+mnee": manifold next-event estimation (mnee.h). On the glass sphere most of its
    // connections fail, so the other strategies keep part of the paths it could own: the partition
    // is tested there; on the pool (E S D S L through a water surface) nearly all succeed.
    if (integ.size() > 5 && integ.compare(integ.size() - 5, 5, "+mnee") == 0) {
        st.mnee = 1;
        integ = integ.substr(0, integ.size() - 5);
    }
    st.integrator = integ;
    Runs x = render_runs(ls, st, w, h);
    double own = std::max(x.image_var / K, ref_mean_var * REF_SPP / (K * x.uniform_spp));
    double t_mean = (x.image_mean - ref_mean) / std::sqrt(own + ref_mean_var);
    bool floor = integ != "pssmlt" && integ != "mmlt";
    BlockVerdict v = judge_shape(x, ref_blocks, ref_mean, var_blocks, floor);
    auto fails = [](const BlockVerdict& b) { return b.p_sum <= 1e-4 || b.p_max <= 1e-4; };
    double smallest = 0;
    for (double e : {0.02, 0.05, 0.10})
        if (fails(judge_shape(x, ref_blocks, ref_mean, var_blocks, floor, e))) { smallest = e; break; }
    std::printf("[%s %s] mean %+.2f%% of the reference (t %.2f, %.0f uniform spp per run); %d blocks: sum t^2 "
                "%.1f (p %.3g), max |t| %.2f (p %.3g); smallest quadrant bias rejected: %s\n",
                c.scene, c.integrator, 100 * (x.image_mean / ref_mean - 1), t_mean, x.uniform_spp, v.blocks, v.sum_t2,
                v.p_sum, v.max_t, v.p_max,
                smallest > 0 ? (std::to_string((int)std::lround(100 * smallest)) + "%").c_str() : "none up to 10%");
    EXPECT_LT(std::fabs(t_mean), 5.0) << c.integrator << ": the image mean";
    EXPECT_GT(v.p_sum, 1e-4) << c.integrator << ": a bias over a region of blocks";
    EXPECT_GT(v.p_max, 1e-4) << c.integrator << ": a block far from the reference";
}

std::vector<ConvergeCase> converge_cases() {
    std::vector<ConvergeCase> v;
    for (const char* scene : {"cornell", "caustic", "door"})
        for (const char* integ :
             {"pt", "bdpt", "pssmlt", "mmlt", "pmc", "pmc+erpt", "pmc+mlt", "erpt", "mlt", "mlt:0", "mlt:1"})
            v.push_back({scene, integ});
    for (const char* scene : {"caustic", "pool"})
        for (const char* integ : {"pt+mnee", "bdpt+mnee"}) v.push_back({scene, integ});
    return v;
}

INSTANTIATE_TEST_SUITE_P(Scenes, Converges, ::testing::ValuesIn(converge_cases()), [](const auto& info) {
    std::string n = std::string(info.param.scene) + "_" + info.param.integrator;
    for (char& ch : n)
        if (!std::isalnum((unsigned char)ch)) ch = '_';
    return n;
});

}  // namespace
