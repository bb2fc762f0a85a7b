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
// them heavy-tailed: 8 runs of 256 spp mostly miss them, so the runs' spread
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
#include <cstdio>
#include <random>

#include "common.h"

using namespace mlt;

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

struct Verdict {
    double sum_t2 = 0, max_t = 0, p_sum = 1, p_max = 1;
};

// Shape statistics of x against the reference's shape (ref / ref_mean, with
// variance ref_var / ref_mean^2); floor: the least variance of x's mean per block.
Verdict judge_shape(const Runs& x, const std::vector<double>& ref, double ref_mean, const std::vector<double>& ref_var,
                    bool floor) {
    Verdict v;
    std::vector<double> t;
    for (size_t c = 0; c < ref.size(); ++c) {
        double own = x.var[c] / K;
        if (floor) own = std::max(own, ref_var[c] * REF_SPP / (K * x.uniform_spp) / (x.image_mean * x.image_mean));
        double se2 = own + ref_var[c] / (ref_mean * ref_mean);
        double d = x.mean[c] - ref[c] / ref_mean;
        if (!(se2 > 0)) {  // black in every run and in the reference
            EXPECT_NEAR(d, 0.0, 1e-9) << "a noiseless block differs, block " << c;
            continue;
        }
        t.push_back(d / std::sqrt(se2));
        if (getenv("MLT_TEST_VERBOSE") && std::fabs(t.back()) > 3)
            std::printf("  block %zu: %.5g, reference %.5g, t %.1f (se %.3g, runs' sd %.3g)\n", c, x.mean[c],
                        ref[c] / ref_mean, t.back(), std::sqrt(se2), std::sqrt(x.var[c]));
    }
    for (double z : t) { v.sum_t2 += z * z; v.max_t = std::max(v.max_t, std::fabs(z)); }
    std::mt19937 rng(12345);
    std::student_t_distribution<double> T(K - 1);
    const int sims = 200000;
    int ge_sum = 0, ge_max = 0;
    for (int s = 0; s < sims; ++s) {
        double s2 = 0, mx = 0;
        for (size_t c = 0; c < t.size(); ++c) {
            double z = T(rng);
            s2 += z * z;
            mx = std::max(mx, std::fabs(z));
        }
        ge_sum += s2 >= v.sum_t2;
        ge_max += mx >= v.max_t;
    }
    v.p_sum = (ge_sum + 1.0) / (sims + 1.0);
    v.p_max = (ge_max + 1.0) / (sims + 1.0);
    return v;
}

struct SceneCase {
    const char* name;
    int spp;  // per run, every integrator
};
void PrintTo(const SceneCase& c, std::ostream* os) { *os << c.name; }

class Converges : public ::testing::TestWithParam<SceneCase> {};

TEST_P(Converges, BlockByBlockToTheReference) {
    const SceneCase& c = GetParam();
    auto ls = mlt_test::load(mlt_test::scene_path(std::string(c.name) + ".gltf"), 48, 48);
    int w = 0, h = 0;
    std::string base = std::string(MLT_SOURCE_DIR) + "/tests/data/ref_" + c.name + "_48";
    auto ref_img = read_image(base + ".exr", &w, &h);
    ASSERT_EQ(w, 48);
    ASSERT_EQ(h, 48);
    auto ref_var_img = read_image(base + "_var.exr", &w, &h);
    ASSERT_EQ(w, 48);
    RenderSettings st;
    st.max_depth = 8;  // the references' depth
    st.spp = c.spp;
    std::vector<double> ref_blocks = cells_of(ref_img, w, h, BLOCK), var_blocks = ref_variance(ref_var_img, w, h, BLOCK);
    double ref_mean = mlt_test::mean_luminance(ref_img), ref_mean_var = 0;
    for (double v : ref_variance(ref_var_img, w, h, 1)) ref_mean_var += v / ((double)w * h * w * h);
    // mlt also with each kind of move alone: "mlt:0" the bidirectional mutation alone (perturb share 0),
    // "mlt:1" the perturbations alone (share 1: paths none moves stay; the seeds supply ergodicity, as in erpt).
    // "pmc+erpt", "pmc+mlt": pmc with erpt's or mlt's path chains among its generations (--pmc-paths, the
    // probability of a path generation adapted).
    for (const char* name :
         {"pt", "bdpt", "pssmlt", "mmlt", "pmc", "pmc+erpt", "pmc+mlt", "erpt", "mlt", "mlt:0", "mlt:1"}) {
        std::string integ = name;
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
        st.integrator = integ;
        Runs x = render_runs(ls, st, w, h);
        double own = std::max(x.image_var / K, ref_mean_var * REF_SPP / (K * x.uniform_spp));
        double t_mean = (x.image_mean - ref_mean) / std::sqrt(own + ref_mean_var);
        Verdict v = judge_shape(x, ref_blocks, ref_mean, var_blocks, integ != "pssmlt" && integ != "mmlt");
        std::printf("[%s %s] mean %+.2f%% of the reference (t %.2f, %.0f uniform spp per run); %zu blocks: sum t^2 "
                    "%.1f (p %.3g), max |t| %.2f (p %.3g)\n",
                    c.name, name, 100 * (x.image_mean / ref_mean - 1), t_mean, x.uniform_spp, ref_blocks.size(), v.sum_t2,
                    v.p_sum, v.max_t, v.p_max);
        EXPECT_LT(std::fabs(t_mean), 5.0) << name << ": the image mean";
        EXPECT_GT(v.p_sum, 1e-4) << name << ": a bias over a region of blocks";
        EXPECT_GT(v.p_max, 1e-4) << name << ": a block far from the reference";
    }
}

INSTANTIATE_TEST_SUITE_P(Scenes, Converges,
                         ::testing::Values(SceneCase{"cornell", 256}, SceneCase{"caustic", 256}, SceneCase{"door", 256}),
                         [](const auto& info) { return std::string(info.param.name); });

}  // namespace
