// Stiff and extreme cases (issue: numerical stability): scale, distance from
// the origin, very long paths, scenes where no path carries light, running out
// of device memory. Every integrator must give the analytic answer, finite.
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "common.h"

using namespace mlt;

namespace {

const char* kIntegrators[] = {"pt", "bdpt", "pssmlt", "mmlt", "pmc", "erpt", "mlt"};

// A closed white furnace at 1e-4 and 1e5 units and 1e6 away from the origin:
// the ray offsets (integer ulps along the normal) must avoid self-intersection
// without leaking through the closed corners, at any scale.
class FurnaceScale : public ::testing::TestWithParam<std::pair<double, double>> {};

TEST_P(FurnaceScale, AnalyticForEveryIntegrator) {
    auto [scale, offset] = GetParam();
    std::string path = mlt_test::furnace_scene(0.5, 1.0, scale, offset);
    // 1e6 from the origin, positions carry an ulp of 0.0625: bdpt's connections
    // (distances between two such points) read +0.25% there (4096 spp, with
    // either sampler and before the Sobol' one), seen once the quasi-random
    // sampler took the noise below it; 0.5% is allowed for that.
    double precision = offset > 0 ? 0.005 * 2.0 : 0.0;
    for (const char* integ : kIntegrators)
        mlt_test::check_furnace(path, 2.0, 256, 64, integ, 0, mlt::RenderSettings(), precision);
}

std::string scale_case_name(const ::testing::TestParamInfo<std::pair<double, double>>& info) {
    static const char* names[] = {"scale_1e_4", "scale_1e5", "scale_100_offset_1e6", "scale_1000_offset_1e6"};
    return names[info.index];
}

// At 1e6 a float's ulp is 0.0625: a box of half-size 1 there spans 32 ulps, less
// than any safe ray offset, and leaks (measured: 1.17 instead of 2). The cases
// far from the origin are therefore 100 and 1000 units in size (3200 and 32000 ulps).
INSTANTIATE_TEST_SUITE_P(Stress, FurnaceScale,
                         ::testing::Values(std::make_pair(1e-4, 0.0), std::make_pair(1e5, 0.0),
                                           std::make_pair(100.0, 1e6), std::make_pair(1000.0, 1e6)),
                         scale_case_name);

// Albedo 0.999 at max depth 1000: the truncated Neumann series
// L_e (1 - rho^1001) / (1 - rho); Russian roulette keeps the paths finite.
TEST(Stress, LongPathsFurnace) {
    const double rho = 0.999, le = 0.001;
    std::string path = mlt_test::furnace_scene(rho, le);
    double expected = le * (1 - std::pow(rho, 1001)) / (1 - rho);
    // 64 evaluations per pixel of ~600 bounces each; the chains get few
    // mutations per chain at this budget, hence the looser spread bound (0.5).
    // PMC's default generation (256 seeds per chain, 256 mutations each) is
    // larger than this whole budget, so it runs shorter generations here.
    RenderSettings small_generations;
    small_generations.seeds_per_chain = 8;
    small_generations.chain_length = 32;
    // Not bdpt and mmlt: a bidirectional sample of two ~600-vertex subpaths
    // makes ~180000 connections (the cost is the product of the lengths), and
    // an MMLT chain walks its depth in full at every mutation; the furnaces at
    // depth 64 and 256 (FurnaceScale, furnace_test.cpp) cover them.
    // The chains at 12 x 12 (a quarter of the pixels: ~1100 bounces per path make them 30-45 s each
    // at 24 x 24 on two cores), the path tracer at 24 x 24.
    for (const char* integ : {"pt", "pssmlt", "pmc"}) {
        bool pt = std::string(integ) == "pt";
        mlt_test::check_furnace(path, expected, 64, 1000, integ, pt ? 0.1 : 0.5, small_generations, 0, pt ? 24 : 12);
    }
}



// A light exists but no path reaches the camera (closed cube, light outside):
// every integrator writes the black image, exits 0 and says why in one
// warning; nothing crashes or writes NaN.
TEST(Stress, NoLightCarryingPathIsABlackImageAndAWarning) {
    mlt_test::ensure_tmp_dir();
    std::string scene = mlt_test::tmp_path("dark.gltf");
    std::string gen = "python3 " + std::string(MLT_SOURCE_DIR) +
                      "/tools/make_scenes.py --furnace-emission 0 --furnace-light-outside --out " + scene + " > /dev/null";
    ASSERT_EQ(std::system(gen.c_str()), 0);
    for (const char* integ : kIntegrators) {
        int rc = 0;
        std::string img = mlt_test::tmp_path(std::string("dark_") + integ + ".exr");
        std::remove(img.c_str());
        std::string out = mlt_test::run_mlt("render " + scene + " --width 16 --height 16 --spp 64 --quiet --integrator " + integ +
                                      " -o " + img, &rc);
        EXPECT_EQ(rc, 0) << integ << ": " << out;
        EXPECT_NE(out.find("no light reaches the view"), std::string::npos) << integ << ": the warning says why\n" << out;
        // (mlt's own summary lines start with "mlt: " too; an error would also have exited non-zero)
        if (std::string(integ) != "mlt") EXPECT_EQ(mlt_test::error_lines(out), 0) << out;
        int w = 0, h = 0;
        std::vector<float> px = mlt::read_image(img, &w, &h);
        ASSERT_EQ(px.size(), 16u * 16u * 3u) << integ;
        for (float v : px) ASSERT_EQ(v, 0.0f) << integ;
    }
}

// Asking for more chains than the device can hold: a one-line error naming the buffer.
TEST(Stress, OutOfDeviceMemoryIsAClearError) {
    int rc = 0;
    std::string out = mlt_test::run_mlt("render " + mlt_test::scene_path("cornell.gltf") +
                                  " --width 16 --height 16 --spp 4 --quiet --integrator pssmlt --chains 60000000 -o " +
                                  mlt_test::tmp_path("oom.png"),
                              &rc);
    EXPECT_NE(rc, 0) << out;
    EXPECT_NE(out.find("buffer"), std::string::npos) << out;
    EXPECT_EQ(mlt_test::error_lines(out), 1) << out;
}

}  // namespace

namespace {

// A device that fails mid-render: the image so far is still written, with a
// one-line error and a non-zero exit.
TEST(Stress, DeviceFailureMidRenderWritesThePartialImage) {
    std::string png = mlt_test::tmp_path("partial.png");
    std::remove(png.c_str());
    int rc = 0;
    std::string out = mlt_test::run_mlt("render " + mlt_test::scene_path("cornell.gltf") +
                                            " --width 24 --height 24 --spp 100000 --quiet -o " + png,
                                        &rc, "MLT_FAULT_AFTER_PASSES=3");
    EXPECT_NE(rc, 0) << out;
    EXPECT_NE(out.find("injected device fault"), std::string::npos) << out;
    EXPECT_NE(out.find("(partial)"), std::string::npos) << out;
    EXPECT_EQ(mlt_test::error_lines(out), 1) << out;
    int w = 0, h = 0;
    auto img = read_image(png, &w, &h);
    EXPECT_EQ(w, 24);
    EXPECT_TRUE(mlt_test::all_finite(img));
    EXPECT_GT(mlt_test::mean_luminance(img), 0.1) << "the partial image holds the passes rendered before the fault";
}

}  // namespace

namespace {

// Chains stuck on an outlier: the longest run of rejections is reported; PMC
// bounds it by the chain length (every chain restarts from a fresh seed after
// L mutations), PSSMLT only reports it (a chain at an outlier of F keeps
// rejecting, large steps included, as Metropolis-Hastings must).
TEST(Stress, LongestRejectionRunIsReportedAndBoundedForPmc) {
    for (const char* integ : {"pssmlt", "pmc"}) {
        std::string json = mlt_test::tmp_path(std::string("stuck_") + integ + ".json");
        int rc = 0;
        std::string out = mlt_test::run_mlt("render " + mlt_test::scene_path("door.gltf") +
                                                " --width 32 --height 32 --spp 256 --quiet --integrator " + integ +
                                                (std::string(integ) == "pmc" ? " --chain-length 24" : "") + " --stats " +
                                                json + " -o " + mlt_test::tmp_path("stuck.exr"),
                                            &rc);
        ASSERT_EQ(rc, 0) << out;
        std::ifstream f(json);
        std::stringstream ss;
        ss << f.rdbuf();
        std::string s = ss.str();
        auto pos = s.find("\"longest_rejection_run\": ");
        ASSERT_NE(pos, std::string::npos) << s;
        long run = std::atol(s.c_str() + pos + 25);
        std::printf("%s: longest rejection run %ld\n", integ, run);
        EXPECT_GT(run, 0) << integ << ": the door scene makes chains reject";
        if (std::string(integ) == "pmc") EXPECT_LE(run, 24) << "bounded by --chain-length";
    }
}

}  // namespace
