// End to end: PSSMLT and PMC-ERPT converge to the path tracer's image on the
// test scenes (a long PT render is the reference), with no NaN or Inf.
#include <cstdio>

#include "common.h"

using namespace mlt;

namespace {

struct SceneCase {
    const char* file;
    int ref_spp;        // reference path-tracer samples per pixel
    int spp;            // budget of the chain integrators (path evaluations per pixel)
    double max_relmse;  // bound on relMSE(chain image, reference)
    double lum_tol;     // bound on the relative error of the mean luminance
};

class Converges : public ::testing::TestWithParam<SceneCase> {};

TEST_P(Converges, ToPathTracedReference) {
    const SceneCase& c = GetParam();
    auto ls = mlt_test::load(mlt_test::scene_path(c.file), 48, 48);
    RenderSettings st;
    st.max_depth = 8;
    st.spp = c.ref_spp;
    st.seed = 1234;
    auto ref = mlt_test::render_image(ls, st);
    ASSERT_TRUE(mlt_test::all_finite(ref));
    double ref_lum = mlt_test::mean_luminance(ref);
    ASSERT_GT(ref_lum, 0);
    // The path tracer at the chains' budget, for scale.
    st.spp = c.spp;
    st.seed = 7;
    auto pt = mlt_test::render_image(ls, st);
    double pt_err = mlt_test::rel_mse(pt, ref);
    for (const char* integ : {"pssmlt", "pmc"}) {
        st.integrator = integ;
        RenderStats rs;
        auto img = mlt_test::render_image(ls, st, &rs);
        ASSERT_TRUE(mlt_test::all_finite(img)) << integ;
        double err = mlt_test::rel_mse(img, ref);
        double lum = mlt_test::mean_luminance(img);
        std::printf("[%s %s] relMSE %.5f (pt at equal samples %.5f), mean luminance %.5f vs %.5f (%+.2f%%), %.3g mut/s\n",
                    c.file, integ, err, pt_err, lum, ref_lum, 100 * (lum / ref_lum - 1), rs.samples / rs.seconds);
        EXPECT_LT(err, c.max_relmse) << integ;
        EXPECT_NEAR(lum / ref_lum, 1.0, c.lum_tol) << integ;
    }
}

// Budgets and bounds: measured on PoCL (2 cores), bounds ~2-3x the observed
// error so noise does not fail the test, while a bias of a few percent in any
// region (wrong normalisation, a missing lobe, F^2 resampling) exceeds them.
INSTANTIATE_TEST_SUITE_P(Scenes, Converges,
                         ::testing::Values(SceneCase{"cornell.gltf", 4096, 512, 0.02, 0.02},
                                           SceneCase{"caustic.gltf", 4096, 512, 0.05, 0.03},
                                           SceneCase{"door.gltf", 4096, 512, 0.10, 0.05}),
                         [](const auto& info) {
                             std::string s = info.param.file;
                             return s.substr(0, s.find('.'));
                         });

}  // namespace
