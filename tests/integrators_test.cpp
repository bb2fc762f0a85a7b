// End to end: PSSMLT and PMC-ERPT converge to the path tracer's image on the
// test scenes (a long PT render is the reference), with no NaN or Inf.
#include <cstdio>

#include "common.h"

using namespace mlt;

namespace {

struct SceneCase {
    const char* name;
    int spp;            // budget of every integrator (path evaluations per pixel)
    double max_relmse;  // bound on relMSE(image, reference) for the chains
    double lum_tol;     // bound on the relative error of the mean luminance
};
void PrintTo(const SceneCase& c, std::ostream* os) { *os << c.name; }

class Converges : public ::testing::TestWithParam<SceneCase> {};

// The reference: 48x48, 32768 spp path tracing, committed in tests/data
// (tools/make_references.sh regenerates it).
TEST_P(Converges, ToPathTracedReference) {
    const SceneCase& c = GetParam();
    auto ls = mlt_test::load(mlt_test::scene_path(std::string(c.name) + ".gltf"), 48, 48);
    int w = 0, h = 0;
    auto ref = read_image(std::string(MLT_SOURCE_DIR) + "/tests/data/ref_" + c.name + "_48.exr", &w, &h);
    ASSERT_EQ(w, 48);
    ASSERT_EQ(h, 48);
    double ref_lum = mlt_test::mean_luminance(ref);
    ASSERT_GT(ref_lum, 0);
    RenderSettings st;
    st.max_depth = 8;
    st.spp = c.spp;
    st.seed = 7;
    for (const char* integ : {"pt", "pssmlt", "pmc"}) {
        st.integrator = integ;
        RenderStats rs;
        auto img = mlt_test::render_image(ls, st, &rs);
        ASSERT_TRUE(mlt_test::all_finite(img)) << integ;
        double err = mlt_test::rel_mse(img, ref);
        double lum = mlt_test::mean_luminance(img);
        std::printf("[%s %s] relMSE %.5f, mean luminance %.5f vs %.5f (%+.2f%%), %.3g samples/s\n", c.name, integ, err,
                    lum, ref_lum, 100 * (lum / ref_lum - 1), rs.samples / rs.seconds);
        EXPECT_LT(err, c.max_relmse) << integ;
        EXPECT_NEAR(lum / ref_lum, 1.0, c.lum_tol) << integ;
    }
}

// Bounds: about 3x the relMSE and mean-luminance errors observed on PoCL at
// this budget (cornell: relMSE 0.006/0.004, luminance -0.3%/-0.4%; caustic:
// 0.54/0.56, -0.8%/+0.9%; door: 0.0004/0.0013, +6%/+4% for pssmlt/pmc), so
// noise does not fail the test while a bias over a region of the image (a
// normalisation error, a lost lobe, F^2 resampling, non-uniform seed density:
// +8% on the Cornell box when it happened) exceeds them. The door's mean is
// noisy for every estimator here: the chains' mean luminance is that of their
// uniform samples (b for PSSMLT, the seeds for PMC, ~200-330 per pixel), and
// the path tracer at 332 spp spreads -4%..+8% over six seeds.
INSTANTIATE_TEST_SUITE_P(Scenes, Converges,
                         ::testing::Values(SceneCase{"cornell", 1024, 0.02, 0.02},
                                           SceneCase{"caustic", 1024, 1.5, 0.03},
                                           SceneCase{"door", 1024, 0.005, 0.15}),
                         [](const auto& info) { return std::string(info.param.name); });

}  // namespace
