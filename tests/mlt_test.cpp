// Veach's MLT over whole paths (kernels/integrators/mlt.h): the bidirectional
// mutation's forward and reverse ratios, and the chains on the door (the
// furnace and the block-by-block convergence tests take mlt with the other
// integrators).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

#include <nlohmann/json.hpp>

#include "common.h"
#include "gltf_writer.h"
#include "energy_chains.h"
#include "gpu_scene.h"

using namespace mlt;

namespace {

// A test kernel of tests/mlt_test.cl run over the 64 x 64 candidates of a
// scene (max depth 16): its arguments are the scene, `slots` path slots per
// candidate, an output of `floats` per candidate, the seed and then `extra`'s.
class CandidateKernel {
public:
    CandidateKernel(const mlt_test::LoadedScene& ls, const char* kernel, int slots, int floats)
        : dev_(mlt_test::device()), floats_(floats),
          gs_(dev_, ls.scene, ls.bvh, make_scene_info(ls.scene, ls.bvh, 16, 3, make_filter("box"))) {
        k_ = dev_.program("tests/mlt_test.cl", program_defines(ls.scene, false)).kernel(kernel);
        // per candidate: its path slots, then a seed's scratch (mlt_test.cl test_slot)
        const MltLayout m = mlt_layout(16);
        slots_ = dev_.alloc(kNpix * (slots * m.slot + m.seed) * sizeof(LightVertex), nullptr, "mlt test paths");
        out_ = dev_.alloc(kNpix * floats * sizeof(float), nullptr, "mlt test outputs");
    }
    // One pass: `floats` numbers per candidate.
    std::vector<float> run(unsigned seed, const std::vector<float>& extra = {}) {
        cl_uint i = gs_.bind(k_, 0);
        set_arg(k_, i++, slots_);
        set_arg(k_, i++, out_);
        set_arg(k_, i++, (cl_uint)seed);
        for (float x : extra) set_arg(k_, i++, (cl_float)x);
        dev_.run(k_, kNpix);
        std::vector<float> r(kNpix * floats_);
        dev_.read(out_, r.data(), r.size() * sizeof(float));
        return r;
    }
    static constexpr size_t kNpix = 64 * 64;

private:
    Device& dev_;
    int floats_;
    GpuScene gs_;
    cl_kernel k_;
    Buffer slots_, out_;
};

// The scenes of the bookkeeping tests below at 64x64: cornell, caustic and
// door of scenes/, and light ends at infinity (issue 25): "caustic+sky", the
// caustic under a sky map beside its area light (rays leave through the open
// front; the map's directions sampled by importance: 0.2 with a patch of 40
// behind the camera), and "sun_glossy", "sun_mirror": a distant light over a
// floor and a glossy or a mirror wall (a delta end the camera side never hits).
mlt_test::LoadedScene load_named(const std::string& name) {
    if (name == "caustic+sky") {
        EnvSpec sky;
        sky.map_w = 32;
        sky.map_h = 16;
        sky.map.assign(3 * sky.map_w * sky.map_h, 0.2f);
        for (int y = 5; y < 7; ++y)
            for (int x = 0; x < 3; ++x)
                for (int c = 0; c < 3; ++c) sky.map[3 * (y * sky.map_w + x) + c] = 40.0f;
        return mlt_test::load(mlt_test::scene_path("caustic.gltf"), 64, 64, sky);
    }
    if (name == "sun_glossy" || name == "sun_mirror") {
        mlt_test::ensure_tmp_dir();
        std::string path = mlt_test::tmp_path("mlt_" + name + ".gltf");
        std::ofstream(path) << punctual_light_scene(name == "sun_mirror", 2).json();
        return mlt_test::load(path, 64, 64);
    }
    return mlt_test::load(mlt_test::scene_path(name + ".gltf"), 64, 64);
}

// For proposals x -> y of the bidirectional mutation, the ratio
// T(y->x) f(y) / (T(x->y) f(x)) and the same ratio computed for the move
// y -> x (y's new vertices deleted, x's put back: P_d and P_a of the other
// length, the other path's boundary flags and mixture share) multiply to 1:
// within 1e-3 (float sums over up to MV_NA_MAX + 1 splits), and a move
// that was proposed can always be undone (the reverse ratio is never 0).
// Cornell (diffuse), caustic (glass: delta vertices, light tracing) and
// door, with the lens share 0.5 (the share enters both ratios) and 0; and
// the three scenes of load_named with light ends at infinity.
TEST(Mlt, BidirectionalRatiosAreReciprocal) {
    for (const char* name : {"cornell", "caustic", "door", "caustic+sky", "sun_glossy", "sun_mirror"}) {
        auto ls = load_named(name);
        CandidateKernel k(ls, "mlt_reciprocity", 2, 4);
        for (float lens_p : {0.5f, 0.0f}) {
            size_t pairs = 0, off = 0, irreversible = 0, longer = 0, shorter = 0;
            double worst = 0;
            // The door is dark: 47 of 2 x 4096 seeds carry light; 24 passes there. Under the sun
            // and a mirror most proposals are the same length (a delta end and a delta wall leave few
            // splits): 8 passes, judged as the door.
            const bool door = std::string(name) == "door" || std::string(name) == "sun_mirror";
            for (unsigned seed = 1; seed <= (std::string(name) == "door" ? 24u : door ? 8u : 2u); ++seed) {
                std::vector<float> r = k.run(seed, {lens_p});
                for (size_t p = 0; p < CandidateKernel::kNpix; ++p) {
                    const float* o = &r[4 * p];
                    if (o[3] < 0) continue;
                    ++pairs;
                    if (o[3] > o[2]) ++longer;
                    if (o[3] < o[2]) ++shorter;
                    ASSERT_TRUE(std::isfinite(o[0]) && std::isfinite(o[1])) << name << " candidate " << p;
                    if (!(o[1] > 0)) { ++irreversible; continue; }
                    double e = std::fabs(std::log((double)o[0] * o[1]));
                    worst = std::max(worst, e);
                    if (e > 1e-3) ++off;
                }
            }
            std::printf("%s, lens share %.1f: %zu proposals (%zu longer, %zu shorter), %zu irreversible, %zu not "
                        "reciprocal (worst |ln(r r')| %.2e)\n",
                        name, lens_p, pairs, longer, shorter, irreversible, off, worst);
            EXPECT_GT(pairs, door ? 300u : 1000u) << name;
            EXPECT_GT(longer, door ? 20u : 50u) << name;
            EXPECT_GT(shorter, door ? 20u : 50u) << name;
            EXPECT_EQ(irreversible, 0u) << name;
            EXPECT_EQ(off, 0u) << name;
        }
    }
}

// The caustic perturbation's evaluation along a caustic path's own light
// direction retraces that path (mlt_perturb.h mv_caustic_eval): on the caustic
// scene, every seed path E D S+ L lands on its own y1 (1e-3 of the scene's
// size) at its own film point (1e-2 px), and its light-tracing weight has the
// colour of f (1e-3 of the largest channel: the two differ by scalar factors).
TEST(Mlt, CausticPerturbationRetracesItsPath) {
    auto ls = mlt_test::load(mlt_test::scene_path("caustic.gltf"), 64, 64);
    CandidateKernel k(ls, "mlt_caustic_self", 1, 8);
    size_t paths = 0, off = 0, moved = 0, other = 0;
    double worst_d = 0, worst_px = 0, worst_c = 0;
    for (unsigned seed = 1; seed <= 8; ++seed) {
        std::vector<float> r = k.run(seed);
        for (size_t p = 0; p < CandidateKernel::kNpix; ++p) {
            const float* o = &r[8 * p];
            if (o[6] < 0) continue;
            ++paths;
            worst_d = std::max(worst_d, (double)o[0]);
            worst_px = std::max(worst_px, std::hypot((double)o[1], (double)o[2]));
            worst_c = std::max(worst_c, (double)o[7]);
            if (o[0] > 1e-3 * ls.scene.radius()) ++off;
            if (std::hypot(o[1], o[2]) > 1e-2) ++moved;
            if (o[7] > 1e-3) ++other;
        }
    }
    std::printf("caustic: %zu seed paths E D S+ L; %zu land elsewhere (worst %.2e), %zu at another film point (worst "
                "%.2e px), %zu of another colour (worst %.2e)\n",
                paths, off, worst_d, moved, worst_px, other, worst_c);
    EXPECT_GT(paths, 50u);
    EXPECT_EQ(off, 0u);
    EXPECT_EQ(moved, 0u);
    EXPECT_EQ(other, 0u);
}

// The multi-chain perturbation's ratio (mlt_perturb.h mv_mchain) is F(y)/F(x) in its
// coordinates with F recomputed from scratch for each path
// (kernels/tests/mlt_test.cl mchain_scratch: everything after X evaluated on
// the path itself, so the vertex after X sees that path's X: its BSDF toward
// X, or the light's emission toward X). Within 1e-4 in log (float products
// of a few factors, no sums). Scenes where that vertex's factor changes
// with X: a spot light over a floor seen in a mirror (E D S D L: the spot's
// falloff toward the floor point X) and the caustic scene with a rough metal
// floor (GGX roughness 0.3: paths E D S S X M L with M on the floor).
// The manifold perturbation (mlt_manifold.h) on the caustic's seeds of its
// family (E D S+ L here; E S+ D S+ L seeds are too rare to meet in a test):
// a proposal x -> y and the reverse proposal from y (the opposite film
// offset) return to x's vertices (1e-3 of the scene radius) and their ratios,
// each F |det T| over the other's, multiply to 1 up to the walks' tolerance.
// mv_manifold makes the whole reverse move itself and rejects y unless it
// builds and returns to x, so every proposal's reverse builds up to rounding:
// the reverse from y returns to x within the walks' precision times the
// chain's magnification (not to x itself), and from there its own reverse
// check can fail. Measured over 8 passes: 131 proposals, the reverse built for
// 128 (98%; before the forward made the whole reverse, 121 of 132), median
// |ln(a a')| 5e-4, worst 8.4e-2 (near the sphere's focus, where the floor
// caustic is, det T changes fast with position).
TEST(Mlt, ManifoldRatioIsReciprocal) {
    auto ls = mlt_test::load(mlt_test::scene_path("caustic.gltf"), 64, 64);
    CandidateKernel k(ls, "mlt_manifold_ratio", 2, 4);
    size_t moves = 0, built_back = 0, far = 0, through = 0;
    std::vector<double> errs;
    double worst_d = 0;
    for (unsigned seed = 1; seed <= 8; ++seed) {
        std::vector<float> r = k.run(seed);
        for (size_t p = 0; p < CandidateKernel::kNpix; ++p) {
            const float* o = &r[4 * p];
            if (o[3] < 0) continue;
            ++moves;
            if (((int)o[3] & 15) > 0) ++through;
            ASSERT_TRUE(std::isfinite(o[0]) && o[0] > 0 && std::isfinite(o[1])) << "candidate " << p;
            if (!(o[1] > 0)) continue;
            ++built_back;
            errs.push_back(std::fabs(std::log((double)o[0] * o[1])));
            worst_d = std::max(worst_d, (double)o[2]);
            if (o[2] > 1e-3) ++far;
        }
    }
    std::sort(errs.begin(), errs.end());
    double med = errs.empty() ? 0 : errs[errs.size() / 2], worst = errs.empty() ? 0 : errs.back();
    std::printf("caustic: %zu manifold proposals (%zu seen through glass), %zu reverse proposals built; |ln(a a')| "
                "median %.2e, worst %.2e; %zu return farther than 1e-3 (worst %.2e of the radius)\n",
                moves, through, built_back, med, worst, far, worst_d);
    EXPECT_GT(moves, 100u);
    EXPECT_GE(built_back, moves * 95 / 100);
    EXPECT_LT(med, 3e-3);
    EXPECT_LT(worst, 0.2);
    EXPECT_EQ(far, 0u);
}

TEST(Mlt, MultiChainRatioIsTheRatioOfF) {
    mlt_test::ensure_tmp_dir();
    // the caustic with its floor rough metal
    std::ifstream in(mlt_test::scene_path("caustic.gltf"));
    nlohmann::json cj = nlohmann::json::parse(in);
    cj["materials"].push_back({{"name", "rough_metal"},
                               {"pbrMetallicRoughness",
                                {{"baseColorFactor", {0.9, 0.9, 0.9, 1.0}}, {"metallicFactor", 1.0}, {"roughnessFactor", 0.3}}}});
    cj["meshes"][0]["primitives"][0]["material"] = (int)cj["materials"].size() - 1;
    ASSERT_EQ(cj["meshes"][0]["name"], "floor");
    std::string caustic_path = mlt_test::tmp_path("mlt_mchain_rough_caustic.gltf");
    std::ofstream(caustic_path) << cj.dump();
    std::string spot_path = mlt_test::tmp_path("mlt_mchain_mirror_spot.gltf");
    {
        // a diffuse floor under a mirror ceiling, a spot between them pointing down (outer cone 1 rad, inner 0.5)
        MiniGltf g;
        int white = g.add_material("[0.7,0.7,0.7,1]", "0", "1");
        int mirror = g.add_material("[0.9,0.9,0.9,1]", "1", "0");
        g.add_quad({-2, 0, -2}, {-2, 0, 2}, {2, 0, 2}, {2, 0, -2}, {0, 1, 0}, white);
        g.add_quad({-2, 2.2f, -2}, {2, 2.2f, -2}, {2, 2.2f, 2}, {-2, 2.2f, 2}, {0, -1, 0}, mirror);
        g.set_camera({0, 1, 4}, 0.9f);
        const float s = 0.7071068f;
        g.set_punctual_light({0, 1.6f, -0.5f}, {-s, 0, 0, s}, 20, 1.0f);
        std::ofstream(spot_path) << g.json();
    }
    for (const std::string& path : {spot_path, caustic_path}) {
        auto ls = mlt_test::load(path, 64, 64);
        CandidateKernel k(ls, "mlt_mchain_ratio", 1, 4);
        size_t moves = 0, off = 0, with_suffix = 0;
        double worst = 0;
        for (unsigned seed = 1; seed <= 8; ++seed) {
            std::vector<float> r = k.run(seed);
            for (size_t p = 0; p < CandidateKernel::kNpix; ++p) {
                const float* o = &r[4 * p];
                if (o[3] < 0) continue;
                ++moves;
                if (o[2] < o[3]) ++with_suffix;
                ASSERT_TRUE(std::isfinite(o[0]) && o[0] > 0 && std::isfinite(o[1]) && o[1] >= 0)
                    << path << " candidate " << p << ": " << o[0] << " " << o[1];
                // a proposal the kernel accepts whose f is 0 (y's X outside the spot's cone): infinitely off
                double e = o[1] > 0 ? std::fabs(std::log((double)o[0] / o[1])) : INFINITY;
                worst = std::max(worst, e);
                if (e > 1e-4) ++off;
            }
        }
        std::printf("%s: %zu multi-chain proposals (%zu with vertices after X), %zu off (worst |ln(a / a')| %.2e)\n",
                    path.c_str(), moves, with_suffix, off, worst);
        EXPECT_GT(with_suffix, 100u) << path;
        EXPECT_EQ(off, 0u) << path;
    }
}

// A chain replays its seed from the seed's numbers (mlt.cl: mlt_seed keeps
// only the energy, film point and colour): for every candidate with energy,
// the replay (mv_seed_into) builds a path, at the recorded film point
// (exactly: the same arithmetic), whose colour (mv_colour, over its largest
// channel) is the recorded one's within 1e-4. A chain that cannot replay
// deposits the recorded energy there in that colour (mlt.cl); this checks
// that it is the rare case. Cornell, caustic, door and load_named's scenes
// with light ends at infinity, at 64 x 64, 2 seeds each.
TEST(Mlt, SeedsReplayAsRecorded) {
    for (const char* name : {"cornell", "caustic", "door", "caustic+sky", "sun_glossy", "sun_mirror"}) {
        auto ls = load_named(name);
        CandidateKernel k(ls, "mlt_replay_check", 1, 4);
        size_t seeds = 0, lost = 0, moved = 0, recoloured = 0;
        double worst = 0;
        for (unsigned seed = 1; seed <= 2; ++seed) {
            std::vector<float> r = k.run(seed);
            for (size_t p = 0; p < CandidateKernel::kNpix; ++p) {
                const float* o = &r[4 * p];
                if (!(o[0] > 0)) continue;
                ++seeds;
                if (o[1] < 1) { ++lost; continue; }
                if (o[2] != 0) ++moved;
                worst = std::max(worst, (double)o[3]);
                if (o[3] > 1e-4) ++recoloured;
            }
        }
        std::printf("%s: %zu seeds with energy, %zu not replayed, %zu at another film point, %zu of another colour "
                    "(worst %.2e)\n", name, seeds, lost, moved, recoloured, worst);
        EXPECT_GT(seeds, 50u) << name;
        EXPECT_EQ(lost, 0u) << name;
        EXPECT_EQ(moved, 0u) << name;
        EXPECT_EQ(recoloured, 0u) << name;
    }
}

// The door (light through a gap) at 64x64: chains move under both kinds
// (acceptance above 0 and below 1 each, jumps of a pixel or more) and the
// image is finite; its mean against the reference: Converges (integrators_test.cpp).
TEST(Mlt, DoorChainsMove) {
    auto ls = mlt_test::load(mlt_test::scene_path("door.gltf"), 64, 64);
    RenderSettings st;
    st.integrator = "mlt";
    st.spp = 256;
    RenderStats rs;
    auto img = mlt_test::render_image(ls, st, &rs);
    ASSERT_TRUE(mlt_test::all_finite(img));
    const std::string& j = rs.extra_json;
    double chains = std::atof(j.c_str() + j.find(':', j.find("\"chains_started\"")) + 1);
    std::printf("door mlt: mean %.5f, %.0f chains; %s\n", mlt_test::mean_luminance(img), chains,
                j.substr(j.find("\"kinds\""), j.find("]", j.find("\"kinds\"")) - j.find("\"kinds\"") + 1).c_str());
    EXPECT_GT(chains, 50);
    size_t at = j.find("\"kinds\"");
    for (int k = 0; k < 2; ++k) {
        at = j.find("\"acceptance\"", at + 1);
        double acc = std::atof(j.c_str() + j.find(':', at) + 1);
        double jump = std::atof(j.c_str() + j.find(':', j.find("\"mean_jump_px\"", at)) + 1);
        EXPECT_GT(acc, 0.02) << "kind " << k;
        EXPECT_LT(acc, 0.99) << "kind " << k;
        EXPECT_GT(jump, 0.5) << "kind " << k;
    }
}

// PMC-ERPT's adaptation over the lens perturbation's three sizes (lens.h,
// energy_chains.cpp; Lai et al. 2007), for erpt and mlt in the furnace: the weights
// are recorded per generation, each set sums to 1 with the floor (0.02)
// held, they move away from the uniform start, and the image keeps the
// furnace value (2; 2%: a 24x24 image at 512 evaluations per pixel spreads by
// about 0.5%).
TEST(Mlt, AdaptedLensSizesKeepTheFurnace) {
    auto ls = mlt_test::load(mlt_test::scene_path("furnace.gltf"), 24, 24);
    for (const char* integ : {"erpt", "mlt"}) {
        RenderSettings st;
        st.integrator = integ;
        st.spp = 512;
        st.max_depth = 64;
        st.adapt_rate = 0.5;
        RenderStats rs;
        auto img = mlt_test::render_image(ls, st, &rs);
        ASSERT_TRUE(mlt_test::all_finite(img));
        const double mean = mlt_test::mean_value(img);
        const std::string& j = rs.extra_json;
        size_t at = j.find("\"lens_weights_per_generation\"");
        ASSERT_NE(at, std::string::npos);
        std::vector<std::vector<double>> gens;
        for (size_t p = j.find("[[", at); p != std::string::npos && p < j.find("]]", at) + 1;) {
            p = j.find('[', p + 1);
            if (p == std::string::npos || p > j.find("]]", at)) break;
            std::vector<double> w(3);
            std::sscanf(j.c_str() + p, "[%lf, %lf, %lf]", &w[0], &w[1], &w[2]);
            gens.push_back(w);
        }
        std::printf("%s: mean %.4f, %zu generations, weights first %.3f/%.3f/%.3f last %.3f/%.3f/%.3f\n", integ, mean,
                    gens.size(), gens.front()[0], gens.front()[1], gens.front()[2], gens.back()[0], gens.back()[1],
                    gens.back()[2]);
        EXPECT_NEAR(mean, 2.0, 0.04) << integ;
        ASSERT_GE(gens.size(), 2u) << integ;
        double moved = 0;
        for (const auto& w : gens) {
            EXPECT_NEAR(w[0] + w[1] + w[2], 1.0, 1e-4) << integ;
            for (double x : w) EXPECT_GE(x, 0.02 - 1e-5) << integ;
            for (int k = 0; k < 3; ++k) moved = std::max(moved, std::fabs(w[k] - 1 / 3.0));
        }
        EXPECT_GT(moved, 0.05) << integ;
    }
}

// Paths through a point light and a spot (a light end of no area the camera
// side can never hit: only splits that sample the light reach it) over a
// diffuse floor and a metal wall: with a glossy wall (roughness 0.3) mlt's
// mean is the path tracer's within 5% (b from seeds: observed within 2%);
// with a mirror wall light from the delta light off the delta mirror onto
// the floor is a path only light tracing samples, and mlt must agree with
// bdpt within 5% (the path tracer misses it: bdpt_test.cpp).
TEST(Mlt, PointAndSpotLights) {
    mlt_test::ensure_tmp_dir();
    for (int mirror_wall = 0; mirror_wall < 2; ++mirror_wall)
        for (int kind = 0; kind < 2; ++kind) {
            MiniGltf g = punctual_light_scene(mirror_wall, kind);
            std::string path = mlt_test::tmp_path("mlt_punctual_" + std::to_string(mirror_wall) + std::to_string(kind) + ".gltf");
            std::ofstream(path) << g.json();
            auto ls = mlt_test::load(path, 24, 24);
            RenderSettings st;
            st.max_depth = 6;
            st.spp = 2048;
            st.integrator = mirror_wall ? "bdpt" : "pt";
            double ref = mlt_test::mean_luminance(mlt_test::render_image(ls, st));
            ASSERT_GT(ref, 0);
            st.integrator = "mlt";
            st.spp = 4096;
            auto img = mlt_test::render_image(ls, st);
            ASSERT_TRUE(mlt_test::all_finite(img));
            double lum = mlt_test::mean_luminance(img);
            std::printf("[%s wall, light kind %d] mlt %.5f vs %s %.5f (%+.2f%%)\n", mirror_wall ? "mirror" : "glossy",
                        kind, lum, mirror_wall ? "bdpt" : "pt", ref, 100 * (lum / ref - 1));
            EXPECT_NEAR(lum / ref, 1.0, 0.05) << "light kind " << kind << (mirror_wall ? ", mirror" : ", glossy");
        }
}

// Light ends at infinity on real files (issue 25 item 1): sample models with
// no lights under the CLI's studio light (a sun and a sky map: a delta end
// and one sampled by the map's importance) and LightsDirectional's own
// distant lights, 32x32, max depth 8. mlt's image mean (2048 mutations per
// pixel) within 3% of pt's (1024 spp), and each quadrant's within 6%: pt's
// noise there is below 0.5%, mlt's chains spread more (LightsDirectional,
// seeds 1-4 at 2048-4096 per pixel: quadrants -1.7% to +3.2%, the sign by
// seed; 4.3% in one quadrant here).
TEST(Mlt, SampleModelsUnderTheSkyAndTheSun) {
    const std::string samples = std::string(MLT_SOURCE_DIR) + "/../shared/gltf-samples/";
    int tried = 0;
    for (const char* name : {"BoxTextured.gltf", "SimpleMeshes.gltf", "lights_reconstructed_bin/LightsDirectional.gltf"}) {
        if (!std::ifstream(samples + name)) continue;
        ++tried;
        LoadOptions lo;
        lo.width = lo.height = 32;
        mlt_test::LoadedScene ls{load_gltf(samples + name, lo), {}};
        light_scene(ls.scene, EnvSpec());
        ls.bvh = build_bvh(ls.scene);
        bool infinite = false;
        for (const Light& l : ls.scene.lights) infinite |= l.type == LIGHT_ENV || l.type == LIGHT_DIRECTIONAL;
        ASSERT_TRUE(infinite) << name;
        RenderSettings st;
        st.max_depth = 8;
        st.spp = 1024;
        st.integrator = "pt";
        auto ref = mlt_test::render_image(ls, st);
        st.integrator = "mlt";
        st.spp = 2048;
        auto img = mlt_test::render_image(ls, st);
        ASSERT_TRUE(mlt_test::all_finite(img)) << name;
        // the mean luminance of each quadrant, then of the whole image
        auto quads = [](const std::vector<float>& v) {
            std::vector<double> q(5, 0.0);
            for (int y = 0; y < 32; ++y)
                for (int x = 0; x < 32; ++x) {
                    const float* c = &v[3 * (y * 32 + x)];
                    double l = 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
                    q[(y / 16) * 2 + x / 16] += l / 256;
                    q[4] += l / 1024;
                }
            return q;
        };
        std::vector<double> a = quads(img), r = quads(ref);
        std::printf("%s: mlt/pt mean %.4f, quadrants %.4f %.4f %.4f %.4f\n", name, a[4] / r[4], a[0] / r[0],
                    a[1] / r[1], a[2] / r[2], a[3] / r[3]);
        EXPECT_NEAR(a[4] / r[4], 1.0, 0.03) << name;
        for (int k = 0; k < 4; ++k) EXPECT_NEAR(a[k] / r[k], 1.0, 0.06) << name << " quadrant " << k;
    }
    if (tried == 0) GTEST_SKIP() << "no sample models at " << samples;
}

// The seed candidates and the chains run in batches that bound their memory
// (energy_chains.cpp; MLT_BATCH_BYTES sets the bound): batches of 6 seed
// candidates and 6 chains give the image of one batch each, up to the order
// of the film's atomic float additions (the numbers of a chain follow its
// index in the generation, not its batch): every pixel within 1e-4 of the
// largest, on the door at 24x24 (about 36 chains a generation).
TEST(Mlt, BatchesGiveTheSameImage) {
    auto ls = mlt_test::load(mlt_test::scene_path("door.gltf"), 24, 24);
    RenderSettings st;
    st.integrator = "mlt";
    st.spp = 64;
    st.max_depth = 16;
    auto whole = mlt_test::render_image(ls, st);
    const MltLayout m = mlt_layout(16);
    const std::string bytes = std::to_string(6 * m.chain * sizeof(LightVertex));  // 6 chains, 6 seeds (m.seed < m.chain)
    setenv("MLT_BATCH_BYTES", bytes.c_str(), 1);
    auto batched = mlt_test::render_image(ls, st);
    unsetenv("MLT_BATCH_BYTES");
    ASSERT_EQ(whole.size(), batched.size());
    double peak = 0, worst = 0;
    for (float v : whole) peak = std::max(peak, (double)v);
    for (size_t i = 0; i < whole.size(); ++i) worst = std::max(worst, std::fabs((double)whole[i] - batched[i]));
    std::printf("door 24x24: largest pixel %.4f, largest difference batched - whole %.3g\n", peak, worst);
    ASSERT_GT(peak, 0);
    EXPECT_LT(worst, 1e-4 * peak);
}

// Paths longer than 65 vertices (issue 25 item 2: a path, a seed's walks
// and mv_ratio's factors in global memory sized to the depth): a furnace of
// albedo 0.98 and emission 0.02 (L = 1 without truncation) at max depth 128
// reads its truncated value 1 - 0.98^129 = 0.926, where depth 64 would stop
// at 0.731; 12x12, 1024 mutations per pixel, within 6% (the image mean's
// spread over seeds, from the seeds' energies: 2.2% there, seeds 1-5 0.904 -
// 0.955). pmc's mlt chains at 256 per pixel within 30% (its mean spreads by
// 10% at 512: it runs, finite, and is not truncated wildly).
TEST(Mlt, DeepPathsInAFurnace) {
    const double rho = 0.98, le = 0.02;
    auto ls = mlt_test::load(mlt_test::furnace_scene(rho, le), 12, 12);
    for (bool pmc : {false, true}) {
        RenderSettings st;
        st.integrator = pmc ? "pmc" : "mlt";
        st.pmc_paths = pmc ? "mlt" : "none";
        st.spp = pmc ? 256 : 1024;
        st.max_depth = 128;
        RenderStats rs;
        auto img = mlt_test::render_image(ls, st, &rs);
        ASSERT_TRUE(mlt_test::all_finite(img));
        const double mean = mlt_test::mean_value(img);
        const double expected = le * (1 - std::pow(rho, 129)) / (1 - rho), at64 = le * (1 - std::pow(rho, 65)) / (1 - rho);
        std::printf("%s at max depth 128: mean %.4f, expected %.4f (depth 64: %.4f); %s\n", st.integrator.c_str(), mean,
                    expected, at64, rs.extra_text.c_str());
        EXPECT_NEAR(mean, expected, (pmc ? 0.3 : 0.06) * expected) << st.integrator;
    }
}

}  // namespace
