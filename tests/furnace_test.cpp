// White furnace: a closed box whose walls all emit L_e and reflect with
// Lambertian albedo rho has radiance L_e / (1 - rho) everywhere (the Neumann
// series sum_k rho^k L_e), for any path length cut-off far beyond 1/(1-rho).
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "common.h"

using namespace mlt;

namespace {

TEST(Furnace, PathTracerHalfAlbedo) { mlt_test::check_furnace(mlt_test::scene_path("furnace.gltf"), 2.0, 256, 64, "pt"); }

TEST(Furnace, PathTracerHighAlbedo) {
    // rho = 0.9: paths of ~10 bounces matter; Russian roulette must stay unbiased.
    mlt_test::check_furnace(mlt_test::furnace_scene(0.9, 0.5), 0.5 / (1 - 0.9), 256, 256, "pt");
}

// The Markov chains must give the same analytic answer: PSSMLT through b and the
// mutation count, PMC-ERPT through energy quanta.
TEST(Furnace, Pssmlt) { mlt_test::check_furnace(mlt_test::scene_path("furnace.gltf"), 2.0, 256, 64, "pssmlt"); }
TEST(Furnace, Pmc) { mlt_test::check_furnace(mlt_test::scene_path("furnace.gltf"), 2.0, 256, 64, "pmc"); }
TEST(Furnace, PssmltHighAlbedo) { mlt_test::check_furnace(mlt_test::furnace_scene(0.9, 0.5), 5.0, 256, 256, "pssmlt"); }
TEST(Furnace, PmcHighAlbedo) { mlt_test::check_furnace(mlt_test::furnace_scene(0.9, 0.5), 5.0, 256, 256, "pmc"); }

}  // namespace
TEST(Furnace, Bdpt) { mlt_test::check_furnace(mlt_test::scene_path("furnace.gltf"), 2.0, 256, 64, "bdpt"); }
TEST(Furnace, Mmlt) { mlt_test::check_furnace(mlt_test::scene_path("furnace.gltf"), 2.0, 256, 64, "mmlt"); }
// ERPT in path space: energy quanta and lens perturbations (energy_chains.cpp).
TEST(Furnace, Erpt) { mlt_test::check_furnace(mlt_test::scene_path("furnace.gltf"), 2.0, 256, 64, "erpt"); }
TEST(Furnace, ErptHighAlbedo) { mlt_test::check_furnace(mlt_test::furnace_scene(0.9, 0.5), 5.0, 256, 256, "erpt"); }
// Veach's MLT over whole paths (mlt.h): bidirectional seeds, both mutation
// kinds, the perturbations alone (share 1: paths none can move stay) and the
// bidirectional mutation alone (share 0).
TEST(Furnace, Mlt) { mlt_test::check_furnace(mlt_test::scene_path("furnace.gltf"), 2.0, 256, 64, "mlt"); }
// mlt holds paths of 65 vertices at most: the Neumann series to rho^64 (0.1% short of 5).
TEST(Furnace, MltHighAlbedo) {
    mlt_test::check_furnace(mlt_test::furnace_scene(0.9, 0.5), 5.0 * (1 - std::pow(0.9, 65)), 256, 64, "mlt");
}
TEST(Furnace, MltPerturbationsAlone) {
    RenderSettings st;
    st.perturb_share = 1;
    mlt_test::check_furnace(mlt_test::scene_path("furnace.gltf"), 2.0, 256, 64, "mlt", 0, st);
}
TEST(Furnace, MltBidirectionalAlone) {
    RenderSettings st;
    st.perturb_share = 0;
    mlt_test::check_furnace(mlt_test::scene_path("furnace.gltf"), 2.0, 256, 64, "mlt", 0, st);
}
TEST(Furnace, BdptHighAlbedo) { mlt_test::check_furnace(mlt_test::furnace_scene(0.9, 0.5), 5.0, 256, 256, "bdpt"); }
TEST(Furnace, MmltHighAlbedo) { mlt_test::check_furnace(mlt_test::furnace_scene(0.9, 0.5), 5.0, 256, 256, "mmlt"); }
// pmc with path-space chains among its generations (--pmc-paths, docs/pmc.md
// "Two state spaces"): whichever family each generation draws, with the
// probability adapted or fixed, the average of the generations is one image.
TEST(Furnace, PmcWithErptChains) {
    RenderSettings st;
    st.pmc_paths = "erpt";
    mlt_test::check_furnace(mlt_test::scene_path("furnace.gltf"), 2.0, 256, 64, "pmc", 0, st);
}
TEST(Furnace, PmcWithErptChainsHighAlbedo) {
    RenderSettings st;
    st.pmc_paths = "erpt";
    mlt_test::check_furnace(mlt_test::furnace_scene(0.9, 0.5), 5.0, 256, 256, "pmc", 0, st);
}
TEST(Furnace, PmcWithMltChainsAtAFixedProbability) {
    RenderSettings st;
    st.pmc_paths = "mlt";
    st.path_weight = 0.3;
    mlt_test::check_furnace(mlt_test::scene_path("furnace.gltf"), 2.0, 256, 64, "pmc", 0, st);
}
TEST(Furnace, PmcWithPathChainsAlone) {
    RenderSettings st;
    st.pmc_paths = "erpt";
    st.path_weight = 1;  // no primary-sample chains at all
    mlt_test::check_furnace(mlt_test::scene_path("furnace.gltf"), 2.0, 256, 64, "pmc", 0, st);
}
