// White furnace: a closed box whose walls all emit L_e and reflect with
// Lambertian albedo rho has radiance L_e / (1 - rho) everywhere (the Neumann
// series sum_k rho^k L_e), for any path length cut-off far beyond 1/(1-rho).
#include <cstdio>
#include <cstdlib>

#include "common.h"

using namespace mlt;

namespace {

// Generates a furnace variant with the project's scene generator.
std::string furnace_scene(double albedo, double emission) {
    mlt_test::ensure_tmp_dir();
    char name[64];
    std::snprintf(name, sizeof name, "furnace_%g_%g.gltf", albedo, emission);
    std::string out = mlt_test::tmp_path(name);
    std::string cmd = "python3 " + std::string(MLT_SOURCE_DIR) + "/tools/make_scenes.py --furnace-albedo " +
                      std::to_string(albedo) + " --furnace-emission " + std::to_string(emission) + " --out " + out +
                      " > /dev/null";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
    return out;
}

void check_furnace(const std::string& path, double expected, int spp, int max_depth, const std::string& integrator) {
    auto ls = mlt_test::load(path, 24, 24);
    RenderSettings st;
    st.integrator = integrator;
    st.spp = spp;
    st.max_depth = max_depth;
    RenderStats rs;
    auto img = mlt_test::render_image(ls, st, &rs);
    ASSERT_TRUE(mlt_test::all_finite(img));
    double mean = 0, var = 0, worst = 0;
    size_t n = img.size();
    for (float v : img) mean += v;
    mean /= n;
    for (float v : img) { var += (v - mean) * (v - mean); worst = std::max(worst, std::fabs(v - expected)); }
    double sd = std::sqrt(var / (n - 1));
    // Truncation at max_depth leaves rho^(D+1) of the answer: below 1e-6 here.
    std::printf("[%s furnace %s] expected %.4f, mean %.5f, pixel sd %.4f, worst pixel error %.4f\n", integrator.c_str(),
                path.substr(path.rfind('/') + 1).c_str(), expected, mean, sd, worst);
    // The image mean is an average of n/3 independent pixels: 5 standard errors.
    EXPECT_NEAR(mean, expected, 5.0 * sd / std::sqrt(n / 3.0) + 1e-4 * expected);
    // Each pixel within 6 pixel standard deviations, and the spread itself small.
    EXPECT_LT(worst, 6.0 * sd + 1e-4 * expected);
    // Chains revisit pixels in correlated runs, so their pixel spread is larger
    // than the path tracer's at equal samples; bound it loosely for them.
    EXPECT_LT(sd, (integrator == "pt" ? 0.1 : 0.3) * expected) << "much noisier than expected at this budget";
}

TEST(Furnace, PathTracerHalfAlbedo) { check_furnace(mlt_test::scene_path("furnace.gltf"), 2.0, 256, 64, "pt"); }

TEST(Furnace, PathTracerHighAlbedo) {
    // rho = 0.9: paths of ~10 bounces matter; Russian roulette must stay unbiased.
    check_furnace(furnace_scene(0.9, 0.5), 0.5 / (1 - 0.9), 256, 256, "pt");
}

// The Markov chains must give the same analytic answer: PSSMLT through b and the
// mutation count, PMC-ERPT through energy quanta.
TEST(Furnace, Pssmlt) { check_furnace(mlt_test::scene_path("furnace.gltf"), 2.0, 256, 64, "pssmlt"); }
TEST(Furnace, Pmc) { check_furnace(mlt_test::scene_path("furnace.gltf"), 2.0, 256, 64, "pmc"); }
TEST(Furnace, PssmltHighAlbedo) { check_furnace(furnace_scene(0.9, 0.5), 5.0, 256, 256, "pssmlt"); }
TEST(Furnace, PmcHighAlbedo) { check_furnace(furnace_scene(0.9, 0.5), 5.0, 256, 256, "pmc"); }

}  // namespace
