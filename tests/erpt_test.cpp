// Path-space ERPT with lens perturbations (kernels/integrators/lens.h):
// the perturbation's offset law, the path state against pt's own record of
// each path, and the estimator's mean (the furnace and the block-by-block
// convergence tests take erpt with the other integrators).
#include <cmath>
#include <cstdio>
#include <random>

#include "chain_render.h"
#include "common.h"
#include "gpu_scene.h"
#include "shared/sampling.h"

using namespace mlt;

namespace {

// The offset's radius has density 1/(r ln(r2/r1)) on [r1, r2]: ln r is
// uniform. 10^6 offsets in 32 bins of ln r and 16 of the angle: chi^2 below
// the 1e-4 quantile of chi^2 with 31 or 15 degrees of freedom (61.1, 41.2).
// The density per unit area integrates to 1 over the annulus (midpoint rule,
// 1e-4); an offset and its negative have the same density (symmetric).
TEST(Erpt, LensOffsetFollowsItsDensity) {
    const float r1 = 0.1f, r2 = 12.8f;
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> U(0.0f, 1.0f);
    const int n = 1000000, nb = 32, na = 16;
    std::vector<double> br(nb, 0), ba(na, 0);
    for (int i = 0; i < n; ++i) {
        mlt_cl::float2 o = mlt_cl::lens_offset(r1, r2, U(rng), U(rng));
        double r = std::hypot(o.x, o.y);
        ASSERT_GE(r, r1 * 0.9999);
        ASSERT_LE(r, r2 * 1.0001);
        int k = std::min(nb - 1, (int)(nb * std::log(r / r1) / std::log(r2 / r1)));
        br[k] += 1;
        double a = std::atan2(o.y, o.x) + M_PI;
        ba[std::min(na - 1, (int)(na * a / (2 * M_PI)))] += 1;
    }
    double c1 = 0, c2 = 0;
    for (double c : br) c1 += (c - n / nb) * (c - n / nb) / (n / nb);
    for (double c : ba) c2 += (c - n / na) * (c - n / na) / (n / na);
    std::printf("lens offset: chi^2 of ln r %.1f (31 dof), of the angle %.1f (15 dof)\n", c1, c2);
    EXPECT_LT(c1, 61.1);
    EXPECT_LT(c2, 41.2);
    double integral = 0;
    const int steps = 200000;
    for (int i = 0; i < steps; ++i) {
        double r = r1 + (r2 - r1) * (i + 0.5) / steps;
        integral += mlt_cl::lens_offset_pdf(r1, r2, (float)r) * 2 * M_PI * r * (r2 - r1) / steps;
    }
    EXPECT_NEAR(integral, 1.0, 1e-4);
    EXPECT_EQ(mlt_cl::lens_offset_pdf(r1, r2, 0.05f), 0.0f);
}

// Every kept seed path, evaluated from its state at its own film point
// (retracing its specular vertices and reconnecting to its anchor), has the
// colour of the contribution pt's walk recorded for it: f and C differ by
// the scalar pdf / MIS weight only, so their chromaticities agree (5e-3 of
// the largest channel: float rounding of products of up to 64 factors;
// observed at most 1.8e-3 on the Cornell box, 4e-16 on the caustic). A
// caustic path E D S+ L (caustic perturbation) is evaluated from its light,
// through its specular vertices, to the camera: it must also land on its own
// film point (1e-2 px). On the caustic, paths seen through the glass (m >= 1
// leading specular vertices) must be among them. At most 1% may fail to
// evaluate (shading-normal cases the walk's checks and the state's differ on;
// erpt deposits those where they are, counted in "chains_unevaluable").
TEST(Erpt, SeedStateReproducesItsPath) {
    Device& dev = mlt_test::device();
    for (const char* name : {"cornell", "caustic", "door"}) {
        auto ls = mlt_test::load(mlt_test::scene_path(std::string(name) + ".gltf"), 64, 64);
        SceneInfo si = make_scene_info(ls.scene, ls.bvh, 64, 3, make_filter("box"));
        GpuScene gs(dev, ls.scene, ls.bvh, si);
        Program& prog = dev.program("tests/lens_test.cl", program_defines(ls.scene, false));
        cl_kernel k = prog.kernel("lens_check");
        const size_t npix = 64 * 64;
        Buffer out = dev.alloc(npix * 10 * sizeof(float), nullptr, "lens check");
        size_t kept = 0, failed = 0, off = 0, through_glass = 0, caustics = 0, moved = 0;
        double worst = 0;
        // pt finds the floor's caustic (E D S S L) about once in 16k samples: more of them on the caustic.
        const unsigned seeds = std::string(name) == "caustic" ? 128 : 4;
        for (unsigned seed = 1; seed <= seeds; ++seed) {
            cl_uint i = gs.bind(k, 0);
            set_arg(k, i++, out);
            set_arg(k, i++, (cl_uint)seed);
            dev.run(k, npix);
            std::vector<float> r(npix * 10);
            dev.read(out, r.data(), r.size() * sizeof(float));
            for (size_t p = 0; p < npix; ++p) {
                const float* o = &r[10 * p];
                if (o[7] < 0) continue;
                ++kept;
                int kind = (int)o[7] % 16;
                if (kind == PS_CAUSTIC) ++caustics;
                else if ((int)o[7] >= 16) ++through_glass;
                double lc = 0.2126 * o[0] + 0.7152 * o[1] + 0.0722 * o[2];
                double lf = 0.2126 * o[4] + 0.7152 * o[5] + 0.0722 * o[6];
                ASSERT_TRUE(std::isfinite(lf)) << name << " pixel " << p;
                if (!(lf > 0)) { ++failed; continue; }
                double e = 0;
                for (int c = 0; c < 3; ++c) e = std::max(e, std::fabs(o[c] / lc - o[4 + c] / lf));
                double big = std::max({o[0] / lc, o[1] / lc, o[2] / lc});
                e /= big;
                worst = std::max(worst, e);
                if (e > 5e-3) ++off;
                // A caustic path is retraced from its light: it must land where the camera saw it.
                if (std::hypot(o[8], o[9]) > 1e-2) ++moved;
            }
        }
        std::printf("%s: %zu seeds kept, %zu do not evaluate, %zu of another colour (worst %.2e), %zu seen through "
                    "glass, %zu caustics (E D S+ L), %zu landing more than 0.01 px away\n",
                    name, kept, failed, off, worst, through_glass, caustics, moved);
        EXPECT_GT(kept, 100u);  // the door is dark: 116 of 4 x 4096 samples carry light
        EXPECT_LE(failed, kept / 100) << name;
        EXPECT_EQ(off, 0u) << name;
        EXPECT_EQ(moved, 0u) << name;
        if (std::string(name) == "caustic") {
            EXPECT_GT(through_glass, 500u);
            EXPECT_GT(caustics, 5u);
        }
    }
}

// The door (light through a gap) at 64x64: the seeds' energy is carried by
// chains that move (acceptance well above 0 and below 1, mean jumps of a
// pixel or more) and the image is finite. Its mean is checked against the
// reference by Converges.BlockByBlockToTheReference (integrators_test.cpp),
// over independent runs: one run's mean at this size spreads by about 10%
// (seeds 1-4: 0.131, 0.133, 0.104, 0.107 against 0.120; pt at the same
// number of seeds 0.120, 0.109, 0.117, 0.105).
TEST(Erpt, DoorChainsMove) {
    auto ls = mlt_test::load(mlt_test::scene_path("door.gltf"), 64, 64);
    RenderSettings st;
    st.integrator = "erpt";
    st.spp = 256;
    RenderStats rs;
    auto img = mlt_test::render_image(ls, st, &rs);
    auto num = [&](const char* key) {
        size_t at = rs.extra_json.find(key);
        return at == std::string::npos ? -1.0 : std::atof(rs.extra_json.c_str() + rs.extra_json.find(':', at) + 1);
    };
    double acc = num("\"accepted_fraction\""), chains = num("\"chains_started\""), jump = num("\"mean_jump_px\"");
    std::printf("door erpt: mean %.5f, %.0f chains, acceptance %.3f, mean jump %.2f px\n", mlt_test::mean_luminance(img),
                chains, acc, jump);
    ASSERT_TRUE(mlt_test::all_finite(img));
    EXPECT_GT(chains, 100);
    EXPECT_GT(acc, 0.2);
    EXPECT_LT(acc, 0.99);
    EXPECT_GT(jump, 0.5);
}

// pmc with erpt's chains beside its own (--pmc-paths erpt) on the door: both
// families run, the path chains' perturbations move, and the probability of a
// path generation is reported per generation, within [floor, 1 - floor] when
// adapted and the given number when fixed. (The image's correctness: the furnace tests and
// Converges.BlockByBlockToTheReference's "pmc+erpt".)
TEST(Erpt, PmcRunsPathChainsBeside) {
    auto ls = mlt_test::load(mlt_test::scene_path("door.gltf"), 64, 64);
    for (double fixed : {-1.0, 0.5}) {
        RenderSettings st;
        st.integrator = "pmc";
        st.pmc_paths = "erpt";
        st.path_weight = fixed;
        st.spp = 256;
        RenderStats rs;
        auto img = mlt_test::render_image(ls, st, &rs);
        ASSERT_TRUE(mlt_test::all_finite(img));
        const std::string& j = rs.extra_json;
        auto list = [&](const char* key) {
            std::vector<double> v;
            size_t at = j.find(key);
            if (at == std::string::npos) return v;
            for (const char* c = j.c_str() + j.find('[', at) + 1; *c && *c != ']';) {
                char* end = nullptr;
                v.push_back(std::strtod(c, &end));
                c = end;
                while (*c == ',' || *c == ' ') ++c;
            }
            return v;
        };
        std::vector<double> w = list("\"path_weight_per_generation\": ["), ran = list("\"path_generation\": [");
        ASSERT_FALSE(w.empty()) << j;
        ASSERT_EQ(ran.size(), w.size());
        double path_gens = 0;
        for (double x : ran) path_gens += x;
        size_t pc = j.find("\"path_chains\": {");
        ASSERT_NE(pc, std::string::npos);
        size_t acc_at = j.find("\"acceptance\": ", j.find("\"kinds\": [", pc));
        double acc = std::atof(j.c_str() + acc_at + 14);
        std::printf("door pmc+erpt (path generations %s): %.0f of %zu generations, last probability %.3f, lens "
                    "acceptance %.3f\n", fixed < 0 ? "adapted" : "0.5", path_gens, w.size(), w.back(), acc);
        ASSERT_GE(w.size(), 8u);
        // At probability 0.5 over this many generations both families run (both fail to: 2 x 2^-8 at worst).
        if (fixed > 0) {
            EXPECT_GE(path_gens, 1);
            EXPECT_LE(path_gens, (double)w.size() - 1);
        }
        for (double x : w) {
            if (fixed < 0) {
                EXPECT_GE(x, st.weight_floor - 1e-9);
                EXPECT_LE(x, 1 - st.weight_floor + 1e-9);
            } else {
                EXPECT_NEAR(x, fixed, 1e-9);
            }
        }
        EXPECT_NE(j.find("\"integrator\": \"erpt\"", pc), std::string::npos);
        EXPECT_GT(acc, 0.2);
        EXPECT_LT(acc, 0.99);
        EXPECT_NE(rs.extra_text.find("path chains (erpt"), std::string::npos) << rs.extra_text;
    }
}

// pmc --pmc-paths K --path-weight 1 runs K's generations alone, through the
// same device part (EnergyChainDevice) and random numbers: the image is erpt's
// or mlt's own, to the rounding of the host's average (pmc weighs generations
// by their seed count: observed differences 0 and 2e-6 of values near 1).
TEST(Erpt, PmcWithPathWeightOneIsThePathIntegrator) {
    auto ls = mlt_test::load(mlt_test::scene_path("cornell.gltf"), 24, 24);
    for (const char* k : {"erpt", "mlt"}) {
        RenderSettings st;
        st.integrator = k;
        st.spp = 64;
        st.max_depth = 8;
        auto alone = mlt_test::render_image(ls, st);
        st.integrator = "pmc";
        st.pmc_paths = k;
        st.path_weight = 1;
        auto in_pmc = mlt_test::render_image(ls, st);
        ASSERT_EQ(alone.size(), in_pmc.size());
        double worst = 0, mean = 0;
        for (size_t i = 0; i < alone.size(); ++i) {
            worst = std::max(worst, (double)std::fabs(alone[i] - in_pmc[i]));
            mean += alone[i] / alone.size();
        }
        std::printf("%s alone and in pmc: mean %.5f, largest difference %g\n", k, mean, worst);
        EXPECT_GT(mean, 0);
        EXPECT_LE(worst, 1e-5 * std::max(1.0, mean)) << k;
    }
}

}  // namespace
