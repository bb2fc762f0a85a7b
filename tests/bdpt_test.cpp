// Bidirectional paths (kernels/integrators/bdpt.h): every strategy alone,
// unweighted, gives the image of its path depth, which the path tracer gives
// as pt(max depth d) - pt(max depth d - 1); their MIS-weighted sum gives it
// too; bdpt and mmlt give pt's image and the furnace value.
#include <cstdio>
#include <fstream>

#include "chains.h"
#include "common.h"
#include "gltf_writer.h"
#include "gpu_scene.h"

using namespace mlt;

namespace {

// Strategy (s, t) alone (s < 0: every strategy of depth t, weighted) with
// spp samples per pixel, through kernels/tests/bdpt_test.cl.
std::vector<float> strategy_image(const mlt_test::LoadedScene& ls, int max_depth, int s, int t, bool mis, int spp,
                                  unsigned seed) {
    Device& dev = mlt_test::device();
    SceneInfo si = make_scene_info(ls.scene, ls.bvh, max_depth, 1000, make_filter("box"));
    GpuScene gs(dev, ls.scene, ls.bvh, si);
    Program& prog = dev.program("tests/bdpt_test.cl", program_defines(ls.scene, false));
    cl_kernel k = prog.kernel("bd_strategy_image");
    size_t npix = (size_t)ls.scene.camera.width * ls.scene.camera.height;
    Buffer film = dev.alloc(npix * 3 * sizeof(float), nullptr, "film");
    Buffer rays = dev.alloc(sizeof(cl_uint), nullptr, "rays");
    dev.fill_zero(film);
    const int pass = 64;
    for (int first = 0; first < spp; first += pass) {
        cl_uint i = gs.bind(k, 0);
        set_arg(k, i++, film);
        set_arg(k, i++, rays);
        set_arg(k, i++, (cl_uint)seed);
        set_arg(k, i++, (cl_int)s);
        set_arg(k, i++, (cl_int)t);
        set_arg(k, i++, (cl_int)(mis ? 1 : 0));
        set_arg(k, i++, (cl_uint)first);
        set_arg(k, i++, (cl_uint)std::min(pass, spp - first));
        dev.run(k, npix);
    }
    std::vector<float> img(npix * 3);
    dev.read(film, img.data(), img.size() * sizeof(float));
    for (float& v : img) v /= (float)spp;
    return img;
}

std::vector<float> pt_image(const mlt_test::LoadedScene& ls, int max_depth, int spp) {
    RenderSettings st;
    st.integrator = "pt";
    st.max_depth = max_depth;
    st.spp = spp;
    st.seed = 5;
    return mlt_test::render_image(ls, st);
}

}  // namespace

// Mean luminance of K independent strategy images and its standard error.
struct MeanSe {
    double mean = 0, se = 0;
};
MeanSe strategy_mean(const mlt_test::LoadedScene& ls, int max_depth, int s, int t, bool mis, int spp) {
    const int K = 4;
    double v[K], m = 0;
    for (int k = 0; k < K; ++k) m += v[k] = mlt_test::mean_luminance(strategy_image(ls, max_depth, s, t, mis, spp, 17 + k));
    m /= K;
    double var = 0;
    for (double x : v) var += (x - m) * (x - m);
    return {m, std::sqrt(var / (K - 1) / K)};
}

// Each strategy (s, t) of depths 1-3 alone and unweighted, and all of a
// depth together with their MIS weights, against the path tracer's slice of
// that depth (pt at max depth d minus pt at d - 1, 4096 spp each). The
// Cornell box (diffuse, area light) has every strategy; the caustic adds a
// smooth glass sphere, where connections are impossible and only strategies
// passing through its delta lobes carry those paths. Tolerance: 5 standard
// errors of the strategy's mean from 4 independent runs, plus the pt slice's
// own 1% and 1% for the heavy tail of unweighted connections (1/d^2 at
// corners) that 4 runs understate (caustic: 5%, see below).
class StrategiesAlone : public ::testing::TestWithParam<const char*> {};
TEST_P(StrategiesAlone, GiveTheirDepthsSlice) {
    auto ls = mlt_test::load(mlt_test::scene_path(GetParam()), 24, 24);
    const bool glass = std::string(GetParam()) == "caustic.gltf";
    // The caustic's slice is the path tracer's heavy tail (light seen through
    // glass, found only by hitting the small light): 4096 spp leave it ~3% low.
    const double slack = glass ? 0.05 : 0.02;
    const int D = 3;
    std::vector<double> pt;
    for (int d = 0; d <= D; ++d) pt.push_back(mlt_test::mean_luminance(pt_image(ls, d, 4096)));
    for (int d = 1; d <= D; ++d) {
        double ref = pt[d] - pt[d - 1];
        MeanSe all = strategy_mean(ls, d, -1, d, true, 256);
        std::printf("[%s depth %d] pt slice %.5f, all strategies weighted %.5f +- %.5f\n", GetParam(), d, ref, all.mean, all.se);
        EXPECT_NEAR(all.mean, ref, 5 * all.se + slack * ref) << "depth " << d << " weighted";
        for (int s = 0; s <= d + 1; ++s) {
            int t = d + 2 - s;
            MeanSe u = strategy_mean(ls, d, s, t, false, 256);
            std::printf("  s=%d t=%d unweighted %.5f +- %.5f\n", s, t, u.mean, u.se);
            // On the caustic only s = 0 (BSDF sampling throughout) can sample
            // every path: the others cannot connect at, or end on, the glass.
            if (glass && s > 0) continue;
            EXPECT_NEAR(u.mean, ref, 5 * u.se + slack * ref) << "s=" << s << " t=" << t;
        }
    }
}
INSTANTIATE_TEST_SUITE_P(Scenes, StrategiesAlone, ::testing::Values("cornell.gltf", "caustic.gltf"),
                         [](const auto& info) { return std::string(info.param).substr(0, std::string(info.param).find('.')); });

// Light tracing alone (t = 1, every depth) gives the path tracer's image on
// the diffuse Cornell box (apart from what t = 1 cannot see: the light itself,
// depth 0), pixel block by pixel block: each 4x4 block within 6 standard
// errors (from 4 runs) plus 3%.
TEST(Bdpt, LightTracingMatchesThePathTracer) {
    auto ls = mlt_test::load(mlt_test::scene_path("cornell.gltf"), 24, 24);
    const int D = 4;
    std::vector<float> ref = pt_image(ls, D, 4096), ref0 = pt_image(ls, 0, 4096);
    const int K = 4;
    std::vector<std::vector<float>> runs;
    for (int k = 0; k < K; ++k) {
        std::vector<float> sum(ref.size(), 0.0f);
        for (int d = 1; d <= D; ++d) {
            auto img = strategy_image(ls, d, d + 1, 1, false, 256, 31 + k);
            for (size_t i = 0; i < sum.size(); ++i) sum[i] += img[i];
        }
        runs.push_back(sum);
    }
    int bad = 0, blocks = 0;
    for (int by = 0; by < 24; by += 4)
        for (int bx = 0; bx < 24; bx += 4) {
            auto block = [&](const std::vector<float>& img) {
                double s = 0;
                for (int y = by; y < by + 4; ++y)
                    for (int x = bx; x < bx + 4; ++x) {
                        const float* p = &img[3 * (y * 24 + x)];
                        s += (0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]) / 16;
                    }
                return s;
            };
            double r = block(ref) - block(ref0), m = 0, v = 0;
            std::vector<double> b;
            for (auto& run : runs) b.push_back(block(run));
            for (double x : b) m += x / K;
            for (double x : b) v += (x - m) * (x - m) / (K - 1);
            ++blocks;
            if (std::fabs(m - r) > 6 * std::sqrt(v / K) + 0.03 * r) ++bad;
        }
    std::printf("light tracing: %d of %d blocks off\n", bad, blocks);
    EXPECT_EQ(bad, 0);
}

// MMLT: a chain seeded from a bootstrap sample of depth d holds that sample's
// F exactly (the seed replays the sample's numbers), and the per-depth b the
// integrator reports agrees with the depth's BDPT slice.
TEST(Mmlt, SeedReplaysItsBootstrapSample) {
    auto ls = mlt_test::load(mlt_test::scene_path("cornell.gltf"), 24, 24);
    RenderSettings st;
    st.integrator = "mmlt";
    st.max_depth = 4;
    Device& dev = mlt_test::device();
    ChainPipeline cp(dev, ls.scene, ls.bvh, st, chain_rng_key(1, 0), nullptr);
    ASSERT_TRUE(cp.mmlt());
    cp.set_population(64);
    for (int d = 0; d <= 4; ++d) {
        std::vector<float> f = cp.bootstrap(0, 0, 2048, d);
        std::vector<unsigned> seeds;
        std::vector<float> want;
        for (unsigned k = 0; k < f.size() && seeds.size() < 64; ++k)
            if (f[k] > 0) { seeds.push_back((unsigned)d + 5u * k); want.push_back(f[k]); }
        ASSERT_FALSE(seeds.empty()) << "depth " << d;
        cp.seed(seeds, 0);
        auto states = cp.states();
        for (size_t i = 0; i < seeds.size(); ++i) {
            EXPECT_EQ(states[i].contrib.w, want[i]) << "depth " << d << " chain " << i;
            EXPECT_EQ(states[i].depth, d);
        }
    }
}

TEST(Mmlt, DepthBMatchesTheBdptSlice) {
    auto ls = mlt_test::load(mlt_test::scene_path("cornell.gltf"), 24, 24);
    RenderSettings st;
    st.integrator = "mmlt";
    st.max_depth = 3;
    st.spp = 1024;
    RenderStats rs;
    mlt_test::render_image(ls, st, &rs);
    const int spp = 512;
    for (int d = 0; d <= 3; ++d) {
        MeanSe bd = strategy_mean(ls, d, -1, d, true, spp);
        auto field = [&](const std::string& name) {
            std::string key = "{\"depth\": " + std::to_string(d) + ", ";
            auto pos = rs.extra_json.find(key);
            EXPECT_NE(pos, std::string::npos) << rs.extra_json;
            pos = rs.extra_json.find("\"" + name + "\": ", pos);
            return std::atof(rs.extra_json.c_str() + pos + name.size() + 4);
        };
        double b = field("b"), n = field("samples");
        // b_d's standard error from its n uniform samples: F >= 0 and at most
        // about Fmax (the brightest pixel of the slice, times the d + 2 the one
        // strategy is scaled by), so Var F <= Fmax b. (The BDPT runs' spread
        // is no measure: their film positions are stratified.)
        double fmax = 0;
        auto img = strategy_image(ls, d, -1, d, true, 64, 99);
        for (size_t i = 0; i < img.size(); i += 3) fmax = std::max(fmax, 0.2126 * img[i] + 0.7152 * img[i + 1] + 0.0722 * img[i + 2]);
        double se = std::sqrt(fmax * (d + 2) * bd.mean / std::max(1.0, n));
        std::printf("depth %d: mmlt b %.5f from %.0f samples (se %.5f), bdpt slice %.5f +- %.5f\n", d, b, n, se, bd.mean,
                    bd.se);
        EXPECT_NEAR(b, bd.mean, 4 * se + 5 * bd.se) << "depth " << d;
    }
}

// Punctual and delta cases: a point light, a spot and a directional light
// over a diffuse floor with a metal wall, finite every time. With a glossy
// wall (roughness 0.3) bdpt and mmlt agree with the path tracer within 3%
// (mmlt 5%: its brightness rests on b_d, here from ~1e5 uniform samples and
// splat weights refreshed as they come; observed within 3%).
// With a perfect mirror they do not have to: light from a delta light off a
// delta mirror onto the floor (measured: +7% for the point light, +14% for
// the directional one) is a path the path tracer cannot sample (its NEE goes
// straight to the light), only light tracing can; there bdpt and mmlt must
// agree with each other within 5%.
TEST(Bdpt, PunctualLightsAndMirror) {
    mlt_test::ensure_tmp_dir();
    for (int mirror_wall = 0; mirror_wall < 2; ++mirror_wall)
        for (int kind = 0; kind < 3; ++kind) {
            MiniGltf g = punctual_light_scene(mirror_wall, kind);
            std::string path = mlt_test::tmp_path("punctual_" + std::to_string(mirror_wall) + std::to_string(kind) + ".gltf");
            std::ofstream(path) << g.json();
            auto ls = mlt_test::load(path, 24, 24);
            RenderSettings st;
            st.max_depth = 6;
            st.spp = 2048;
            double ref = mlt_test::mean_luminance(mlt_test::render_image(ls, st));
            ASSERT_GT(ref, 0);
            double lum[2];
            for (int k = 0; k < 2; ++k) {
                st.integrator = k ? "mmlt" : "bdpt";
                st.spp = k ? 4096 : 1024;
                auto img = mlt_test::render_image(ls, st);
                EXPECT_TRUE(mlt_test::all_finite(img)) << st.integrator;
                lum[k] = mlt_test::mean_luminance(img);
                std::printf("[%s wall, light kind %d, %s] %.5f vs pt %.5f (%+.2f%%)\n", mirror_wall ? "mirror" : "glossy",
                            kind, st.integrator.c_str(), lum[k], ref, 100 * (lum[k] / ref - 1));
                if (!mirror_wall) EXPECT_NEAR(lum[k] / ref, 1.0, k ? 0.05 : 0.03) << st.integrator << " light kind " << kind;
            }
            if (mirror_wall) EXPECT_NEAR(lum[1] / lum[0], 1.0, 0.05) << "light kind " << kind;
        }
}

// The MIS weights of one path sum to 1 (kernels/tests/bdpt_test.cl,
// bd_mis_check): for 2^16 random paths of each depth 1-5, sampled by a random
// strategy, bd_strategy's weight equals the power-heuristic weight computed
// from scratch from the path's vertices, whose weights over all strategies
// sum to 1. A box with a diffuse floor and wall, a glossy metal wall
// (roughness 0.6), a rough glass panel (roughness 0.6, transmission through
// a GGX lobe) and an area light: every vertex non-delta, so every strategy
// is possible. Left out: paths through a corner, where a vertex lies less
// than 0.02 above the previous one's surface (300 times the rays' origin
// offset of 6e-5 here; at most 1 in 8 paths): the hit positions the explicit
// weight uses and the ray directions and distances of the walk differ there
// by offset / height in the pdfs. Tolerance: 2e-3 absolute on the weight
// (observed: within 3e-5 on depth 1, which has no BSDF pdf; elsewhere up to
// 1.1e-3, falling as 1 / height, as the offsets predict). Checked against
// injected faults: dropping the light vertex's dvc term from a connection
// puts 20-40% of paths of depth 3-5 off (by up to 0.95), scaling the dvc
// recursion by 1.2 puts 40-70% of depth 2-5 off (by up to 0.18).
TEST(Bdpt, MisWeightsOfOnePathSumToOne) {
    mlt_test::ensure_tmp_dir();
    MiniGltf g;
    int white = g.add_material("[0.7,0.7,0.7,1]", "0", "1");
    int metal = g.add_material("[0.9,0.8,0.6,1]", "1", "0.6");
    int glass = g.add_material_json(
        "{\"pbrMetallicRoughness\":{\"baseColorFactor\":[1,1,1,1],\"metallicFactor\":0,\"roughnessFactor\":0.6},"
        "\"extensions\":{\"KHR_materials_transmission\":{\"transmissionFactor\":1}}}");
    int light = g.add_material("[0,0,0,1]", "0", "1", "[1,1,1]", 10);
    g.add_quad({-2, 0, -2}, {-2, 0, 2}, {2, 0, 2}, {2, 0, -2}, {0, 1, 0}, white);
    g.add_quad({-2, 0, -2}, {2, 0, -2}, {2, 3, -2}, {-2, 3, -2}, {0, 0, 1}, metal);
    g.add_quad({-2, 0, -2}, {-2, 3, -2}, {-2, 3, 2}, {-2, 0, 2}, {1, 0, 0}, white);
    g.add_quad({0.8f, 0, -1}, {0.8f, 1.6f, -1}, {0.8f, 1.6f, 1}, {0.8f, 0, 1}, {-1, 0, 0}, glass);
    g.add_quad({-0.7f, 2.4f, -0.7f}, {-0.7f, 2.4f, 0.7f}, {0.7f, 2.4f, 0.7f}, {0.7f, 2.4f, -0.7f}, {0, -1, 0}, light);
    g.set_camera({0, 1.2f, 4}, 0.9f);
    std::string path = mlt_test::tmp_path("mis_box.gltf");
    std::ofstream(path) << g.json();
    auto ls = mlt_test::load(path, 32, 32);
    Device& dev = mlt_test::device();
    const size_t n = 1 << 17;
    for (int depth = 1; depth <= 5; ++depth) {
        SceneInfo si = make_scene_info(ls.scene, ls.bvh, depth, 1000, make_filter("box"));
        GpuScene gs(dev, ls.scene, ls.bvh, si);
        Program& prog = dev.program("tests/bdpt_test.cl", program_defines(ls.scene, false));
        cl_kernel k = prog.kernel("bd_mis_check");
        Buffer out = dev.alloc(n * 4 * sizeof(float), nullptr, "mis");
        cl_uint i = gs.bind(k, 0);
        set_arg(k, i++, out);
        set_arg(k, i++, (cl_uint)(7 + depth));
        set_arg(k, i++, (cl_int)depth);
        dev.run(k, n);
        std::vector<float> r(n * 4);
        dev.read(out, r.data(), r.size() * sizeof(float));
        size_t paths = 0, off = 0, worst_at = 0, corner = 0;
        double worst = 0;
        std::vector<size_t> per_s(depth + 2, 0);
        for (size_t j = 0; j < n; ++j) {
            float wp = r[4 * j], we = r[4 * j + 1];
            if (wp < 0) continue;
            if (r[4 * j + 3] < 0.02f) { ++corner; continue; }
            ++paths;
            ++per_s[(int)r[4 * j + 2]];
            ASSERT_TRUE(std::isfinite(wp) && std::isfinite(we)) << "path " << j;
            ASSERT_GE(wp, 0.0f);
            ASSERT_LE(wp, 1.0f + 1e-4f);
            double e = std::fabs((double)wp - we);
            if (e > 2e-3) ++off;
            if (e > worst) { worst = e; worst_at = j; }
        }
        std::printf("depth %d: %zu paths (%zu through corners left out), %zu off by > 2e-3, worst %.2e (s=%d: %.5f vs %.5f); "
                    "per s:", depth, paths, corner, off, worst, (int)r[4 * worst_at + 2], r[4 * worst_at], r[4 * worst_at + 1]);
        for (size_t c : per_s) std::printf(" %zu", c);
        std::printf("\n");
        // s = 0 must hit the light by BSDF sampling: the rarest.
        for (int s = 0; s <= depth + 1; ++s) EXPECT_GT(per_s[s], s == 0 ? 20u : 500u) << "depth " << depth << " s=" << s;
        EXPECT_EQ(off, 0u) << "depth " << depth;
        EXPECT_LT(corner, paths / 8) << "depth " << depth;
    }
}

// The path classes of mmlt --hybrid (bdpt.h, PATH_CLASS) split path space:
// with the same samples, bdpt's image of the paths without delta scattering
// plus its image of those with some is its image of all paths, pixel by
// pixel (every strategy's contribution goes to exactly one class; the walks
// are the same), up to the order of the film's float additions (1e-4).
TEST(Hybrid, PathClassesPartitionThePaths) {
    auto ls = mlt_test::load(mlt_test::scene_path("caustic.gltf"), 24, 24);
    std::vector<float> img[3];
    for (int c = 0; c < 3; ++c) {
        RenderSettings st;
        st.integrator = "bdpt";
        st.max_depth = 16;
        st.spp = 256;
        st.path_class = c;
        st.mnee = 0;  // the classes are plain bdpt's (a class program never runs MNEE)
        img[c] = mlt_test::render_image(ls, st);
    }
    double all = 0, easy = 0, hard = 0;
    int off = 0;
    for (size_t i = 0; i < img[0].size(); ++i) {
        all += img[0][i];
        easy += img[1][i];
        hard += img[2][i];
        double sum = (double)img[1][i] + img[2][i];
        if (std::fabs(sum - img[0][i]) > 1e-4 * std::fabs(img[0][i]) + 1e-6) ++off;
    }
    std::printf("caustic, bdpt: all %.5f = without delta %.5f + with delta %.5f (%d channels off)\n", all / img[0].size(),
                easy / img[0].size(), hard / img[0].size(), off);
    EXPECT_EQ(off, 0);
    EXPECT_GT(hard, 0.05 * all) << "the glass carries part of the light";
    EXPECT_GT(easy, 0.5 * all);
}

// mmlt --hybrid 0.5 (bdpt on the paths without delta scattering, the chains
// on the rest) gives the path tracer's image mean on the caustic (3%: the
// chains' b_d from ~1e5 uniform samples, as in the punctual-light test) and
// the furnace value where no delta scattering exists (the chains find none
// and bdpt renders it all).
TEST(Hybrid, MatchesThePathTracer) {
    auto ls = mlt_test::load(mlt_test::scene_path("caustic.gltf"), 24, 24);
    RenderSettings st;
    st.max_depth = 16;
    st.spp = 4096;
    double ref = mlt_test::mean_luminance(mlt_test::render_image(ls, st));
    st.integrator = "mmlt";
    st.hybrid = 0.5;
    st.spp = 2048;
    RenderStats rs;
    auto img = mlt_test::render_image(ls, st, &rs);
    EXPECT_TRUE(mlt_test::all_finite(img));
    double m = mlt_test::mean_luminance(img);
    std::printf("caustic: mmlt --hybrid 0.5 %.5f vs pt %.5f (%+.2f%%)\n", m, ref, 100 * (m / ref - 1));
    EXPECT_NEAR(m / ref, 1.0, 0.03);
    EXPECT_NE(rs.extra_json.find("\"hybrid\""), std::string::npos);
    auto fl = mlt_test::load(mlt_test::scene_path("furnace.gltf"), 16, 16);
    st.spp = 256;
    double f = mlt_test::mean_luminance(mlt_test::render_image(fl, st, &rs));
    std::printf("furnace: mmlt --hybrid 0.5 %.4f (warning: %s)\n", f, rs.warning.c_str());
    EXPECT_NEAR(f, 2.0, 0.04);
}
