// env_test.cpp: the environment light (kernels/shared/env.h, host/scene/environment.cpp).
//
// Host, through the same code the kernels run: the map coordinates round-trip,
// the map's solid-angle pdf integrates to 1, and sampling follows it
// (chi-square) and reports the pdf env_pdf gives for its direction.
//
// Device, against analytic answers that depend on none of our references:
// under a uniform environment of radiance 1 and no other light (what a scene
// with no lights gets), a mirror sphere and a solid glass sphere leave every
// pixel at 1 (every path escapes with weight 1) and a Lambertian sphere of
// albedo rho is rho (a convex surface sees the whole sky); a Lambertian quad
// under an equirectangular map with one bright patch equals rho/pi times the
// map's cosine-weighted integral, computed here by quadrature over the texels.
// The patch carries 94% of the quad's irradiance, so a wrong NEE pdf or a wrong MIS
// weight on BSDF rays that reach the sky shows as a biased mean.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include "common.h"
#include "environment.h"
#include "gltf_writer.h"

using namespace mlt;

namespace {

// 64 x 32 grey map, radiance 0.2, with a patch of 300 over 4 x 2 texels at
// u in [0.875, 0.9375), v in [0.375, 0.4375) (phi about 0.8 pi: toward +Z).
const int MAP_W = 64, MAP_H = 32;
std::vector<float> patch_map() {
    std::vector<float> rgb(3 * MAP_W * MAP_H, 0.2f);
    for (int y = 12; y < 14; ++y)
        for (int x = 56; x < 60; ++x)
            for (int c = 0; c < 3; ++c) rgb[3 * (y * MAP_W + x) + c] = 300.0f;
    return rgb;
}

struct MapLight {
    Light light{};
    std::vector<float> data;
};
MapLight make_map_light(double rotate_deg) {
    MapLight m;
    double mean = 0;
    m.data = env_distribution(patch_map(), MAP_W, MAP_H, &mean);
    m.light.type = LIGHT_ENV;
    m.light.radiance = make_float4(1, 1, 1, 0);
    double r = rotate_deg * M_PI / 180;
    m.light.p0 = make_float4((float)std::cos(r), (float)std::sin(r), 0, 0);
    m.light.env_width = MAP_W;
    m.light.env_height = MAP_H;
    return m;
}

// Sum of f(direction, texel x, texel y) x dω over S x S points per texel of
// the map's (u, v) grid, dω = 2 pi^2 sin(theta) du dv.
template <typename F>
double sphere_quadrature(const MapLight& m, int S, F f) {
    double sum = 0;
    for (int y = 0; y < MAP_H * S; ++y)
        for (int x = 0; x < MAP_W * S; ++x) {
            double u = (x + 0.5) / (MAP_W * S), v = (y + 0.5) / (MAP_H * S);
            float3 d = env_direction((float)u, (float)v, m.light.p0.x, m.light.p0.y);
            sum += f(d, x / S, y / S) * 2 * M_PI * M_PI * std::sin(M_PI * v) / ((double)MAP_W * S * MAP_H * S);
        }
    return sum;
}

}  // namespace

TEST(Env, MappingRoundTrips) {
    // The documented axes: the map's centre toward -Z, u = 0.75 toward +X, v = 0 up.
    float3 d = env_direction(0.5f, 0.5f, 1, 0);
    EXPECT_NEAR(d.z, -1, 1e-6); EXPECT_NEAR(d.x, 0, 1e-6);
    d = env_direction(0.75f, 0.5f, 1, 0);
    EXPECT_NEAR(d.x, 1, 1e-6);
    d = env_direction(0.3f, 0.0f, 1, 0);
    EXPECT_NEAR(d.y, 1, 1e-6);
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> U(0.001f, 0.999f);
    for (int i = 0; i < 10000; ++i) {
        float u = U(rng), v = U(rng), a = 6.2831853f * U(rng);
        float2 uv = env_coords(env_direction(u, v, std::cos(a), std::sin(a)), std::cos(a), std::sin(a));
        float du = std::fabs(uv.x - u);
        EXPECT_LT(std::min(du, 1 - du), 2e-5) << u << " " << v << " " << a;
        EXPECT_NEAR(uv.y, v, 2e-5);
    }
}

TEST(Env, PdfIntegratesToOne) {
    for (double rot : {0.0, 30.0}) {
        MapLight m = make_map_light(rot);
        // 8 x 8 points per texel: dω = 2 pi^2 sin(theta) du dv cancels the
        // pdf's 1 / sin(theta), so the sum is exact up to rounding.
        double sum = sphere_quadrature(m, 8, [&](float3 d, int, int) { return env_pdf(&m.light, m.data.data(), d, make_float3(0, 1, 0)); });
        EXPECT_NEAR(sum, 1.0, 1e-4) << "rotation " << rot;
    }
    // A uniform environment: the cosine about the normal, nothing below it; its
    // samples report that pdf.
    Light u{};
    u.type = LIGHT_ENV;
    float3 n = normalize(make_float3(0.3f, 0.8f, -0.5f));
    EXPECT_FLOAT_EQ(env_pdf(&u, nullptr, n, n), 1.0f / (float)M_PI);
    EXPECT_EQ(env_pdf(&u, nullptr, -n, n), 0.0f);
    double cos_sum = 0;
    for (int i = 0; i < 1000; ++i) {
        float3 d;
        float pdf = env_sample(&u, nullptr, n, (i + 0.5f) / 1000, std::fmod(i * 0.618034f, 1.0f), &d);
        ASSERT_NEAR(pdf, env_pdf(&u, nullptr, d, n), 1e-5f);
        cos_sum += dot(d, n);
    }
    EXPECT_NEAR(cos_sum / 1000, 2.0 / 3.0, 0.01) << "E[cos] of the cosine distribution";
}

TEST(Env, SamplingFollowsThePdf) {
    MapLight m = make_map_light(30);
    const int N = 400000;
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> U(0, 1);
    std::vector<double> count(MAP_W * MAP_H, 0.0);
    int pdf_mismatch = 0;
    for (int i = 0; i < N; ++i) {
        float3 d;
        float pdf = env_sample(&m.light, m.data.data(), make_float3(0, 1, 0), U(rng), U(rng), &d);
        ASSERT_GT(pdf, 0.0f);
        float2 uv = env_coords(d, m.light.p0.x, m.light.p0.y);
        int x = std::min(MAP_W - 1, (int)(uv.x * MAP_W)), y = std::min(MAP_H - 1, (int)(uv.y * MAP_H));
        count[y * MAP_W + x] += 1;
        // The reported pdf is env_pdf's (a direction on a texel edge may round into its neighbour).
        if (std::fabs(env_pdf(&m.light, m.data.data(), d, make_float3(0, 1, 0)) / pdf - 1) > 1e-3) ++pdf_mismatch;
    }
    EXPECT_LT(pdf_mismatch, N / 1000);
    // Chi-square over texels, those expecting fewer than 5 pooled.
    const float* mg = &m.data[env_marginal_offset(MAP_W, MAP_H)];
    double chi2 = 0, pool_obs = 0, pool_exp = 0;
    int bins = 0;
    for (int y = 0; y < MAP_H; ++y) {
        const float* c = &m.data[env_conditional_offset(MAP_W, MAP_H, y)];
        for (int x = 0; x < MAP_W; ++x) {
            double e = N * (double)(mg[y + 1] - mg[y]) * (c[x + 1] - c[x]);
            double o = count[y * MAP_W + x];
            if (e < 5) { pool_obs += o; pool_exp += e; continue; }
            chi2 += (o - e) * (o - e) / e;
            ++bins;
        }
    }
    if (pool_exp > 0) { chi2 += (pool_obs - pool_exp) * (pool_obs - pool_exp) / pool_exp; ++bins; }
    double p = mlt_test::chi2_pvalue(chi2, bins - 1);
    EXPECT_GT(p, 1e-4) << "chi2 " << chi2 << " over " << bins << " bins";
    // The patch: 8 of 2048 texels hold 0.897 of luminance x sin(theta)
    // (2280 against the rest's 0.2 x 2040 x 0.64 = 261).
    double patch = 0;
    for (int y = 12; y < 14; ++y)
        for (int x = 56; x < 60; ++x) patch += count[y * MAP_W + x];
    EXPECT_NEAR(patch / N, 0.897, 0.005);
}

namespace {

// Flat-shaded sphere (octahedron subdivided 3 times: 512 triangles), convex.
void add_sphere(MiniGltf& g, int material) {
    using V3 = MiniGltf::V3;
    auto norm = [](V3 a) {
        float l = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        return V3{a[0] / l, a[1] / l, a[2] / l};
    };
    auto mid = [&](V3 a, V3 b) { return norm({a[0] + b[0], a[1] + b[1], a[2] + b[2]}); };
    std::vector<std::array<V3, 3>> tris;
    V3 px{1, 0, 0}, nx{-1, 0, 0}, py{0, 1, 0}, ny{0, -1, 0}, pz{0, 0, 1}, nz{0, 0, -1};
    for (V3 a : {px, nx})
        for (V3 b : {py, ny})
            for (V3 c : {pz, nz}) tris.push_back({a, b, c});
    for (int level = 0; level < 3; ++level) {
        std::vector<std::array<V3, 3>> next;
        for (auto& t : tris) {
            V3 ab = mid(t[0], t[1]), bc = mid(t[1], t[2]), ca = mid(t[2], t[0]);
            next.push_back({t[0], ab, ca});
            next.push_back({ab, t[1], bc});
            next.push_back({ca, bc, t[2]});
            next.push_back({ab, bc, ca});
        }
        tris = next;
    }
    for (auto& t : tris) {
        V3 e1{t[1][0] - t[0][0], t[1][1] - t[0][1], t[1][2] - t[0][2]};
        V3 e2{t[2][0] - t[0][0], t[2][1] - t[0][1], t[2][2] - t[0][2]};
        V3 n = norm({e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]});
        // Outward, counter-clockwise seen from outside.
        if (n[0] * t[0][0] + n[1] * t[0][1] + n[2] * t[0][2] < 0) {
            std::swap(t[1], t[2]);
            n = V3{-n[0], -n[1], -n[2]};
        }
        g.add_triangle(t[0], t[1], t[2], n, material);
    }
}

// A Lambertian of albedo `grey` (no specular layer).
std::string lambert(const char* grey) {
    return std::string(R"({"pbrMetallicRoughness":{"baseColorFactor":[)") + grey + "," + grey + "," + grey +
           R"(,1],"metallicFactor":0,"roughnessFactor":1},"extensions":{"KHR_materials_specular":{"specularFactor":0}}})";
}
const std::string kLambert = lambert("0.5");
const char* kMirror = R"({"pbrMetallicRoughness":{"baseColorFactor":[1,1,1,1],"metallicFactor":1,"roughnessFactor":0}})";
const char* kGlass = R"({"pbrMetallicRoughness":{"baseColorFactor":[1,1,1,1],"metallicFactor":0,"roughnessFactor":0},
    "extensions":{"KHR_materials_transmission":{"transmissionFactor":1},"KHR_materials_ior":{"ior":1.5},
    "KHR_materials_volume":{"thicknessFactor":1}}})";

// A unit sphere filling the whole view (camera 1.5 away, 0.5 rad field of
// view: the sphere spans 42 degrees from the axis, the view's corners 20).
std::string sphere_scene(const std::string& name, const std::string& material) {
    MiniGltf g;
    add_sphere(g, g.add_material_json(material));
    g.set_camera({0, 0, 1.5f}, 0.5f);
    mlt_test::ensure_tmp_dir();
    std::string path = mlt_test::tmp_path("env_" + name + ".gltf");
    std::ofstream(path) << g.json();
    return path;
}

// A Lambertian quad (albedo 0.5, facing +Z) filling the view.
std::string quad_scene() {
    MiniGltf g;
    int m = g.add_material_json(kLambert);
    g.add_quad({-2, -2, 0}, {2, -2, 0}, {2, 2, 0}, {-2, 2, 0}, {0, 0, 1}, m);
    g.set_camera({0, 0, 1.5f}, 0.8f);
    mlt_test::ensure_tmp_dir();
    std::string path = mlt_test::tmp_path("env_quad.gltf");
    std::ofstream(path) << g.json();
    return path;
}

RenderSettings env_base(const std::string& integrator) {
    RenderSettings st;
    if (integrator == "pmc") { st.seeds_per_chain = 8; st.chain_length = 32; }
    return st;
}

}  // namespace

class EnvAnalytic : public ::testing::TestWithParam<std::string> {};

// No lights in the file: light_scene's uniform white environment, radiance 1.
TEST_P(EnvAnalytic, UniformSkySpheres) {
    const std::string integ = GetParam();
    int spp = integ == "pt" ? 64 : 256;
    RenderSettings st = env_base(integ);
    mlt_test::check_furnace(sphere_scene("mirror", kMirror), 1.0, spp, 64, integ, 0, st);
    mlt_test::check_furnace(sphere_scene("glass", kGlass), 1.0, spp, 64, integ, 0, st);
    mlt_test::check_furnace(sphere_scene("lambert", kLambert), 0.5, spp, 64, integ, 0, st);
}

TEST_P(EnvAnalytic, MapWithABrightPatch) {
    const std::string integ = GetParam();
    std::string map = mlt_test::tmp_path("env_patch_" + integ + ".exr");  // one per test: they run at once
    write_image(map, MAP_W, MAP_H, patch_map());
    RenderSettings st = env_base(integ);
    st.env.file = map;
    st.env.rotate_deg = 30;
    st.env.intensity = 0.5f;
    // rho / pi x the integral of L cos over the quad's hemisphere (z > 0), by
    // quadrature: 16 x 16 points per texel.
    MapLight m = make_map_light(30);
    const std::vector<float> rgb = patch_map();
    double e = sphere_quadrature(m, 16, [&](float3 d, int x, int y) {
        return d.z > 0 ? rgb[3 * (y * MAP_W + x)] * d.z : 0.0;
    });
    double expected = 0.5 / M_PI * e * st.env.intensity;
    std::printf("[env patch] expected %.5f\n", expected);
    mlt_test::check_furnace(quad_scene(), expected, integ == "pt" ? 64 : 256, 8, integ, 0, st);
}

INSTANTIATE_TEST_SUITE_P(Integrators, EnvAnalytic, ::testing::Values("pt", "bdpt", "pssmlt", "mmlt", "pmc", "erpt", "mlt"));

// The CLI: a file with no lights renders (exit 0) under the default studio
// light with one warning saying so, and under --env-color 1,1,1 as the
// analytic white sky (albedo 0.5 under radiance 1: 0.5); a missing or broken
// map is a one-line error naming it.
TEST(EnvCli, NoLightsMeansTheStudioLightAndBadMapsAreErrors) {
    std::string scene = quad_scene(), out_img = mlt_test::tmp_path("env_nolights.exr");
    int rc = 0;
    std::string out = mlt_test::run_mlt("render " + scene + " --width 8 --height 8 --spp 4 --quiet -o " + out_img, &rc);
    EXPECT_EQ(rc, 0) << out;
    EXPECT_NE(out.find("default studio light"), std::string::npos) << out;
    out = mlt_test::run_mlt("render " + scene + " --width 8 --height 8 --spp 64 --quiet --env-color 1,1,1 -o " + out_img, &rc);
    EXPECT_EQ(rc, 0) << out;
    EXPECT_EQ(out.find("no lights"), std::string::npos) << "a light was asked for: " << out;
    int w = 0, h = 0;
    auto img = read_image(out_img, &w, &h);
    EXPECT_NEAR(mlt_test::mean_luminance(img), 0.5, 0.02);  // albedo 0.5 under radiance 1
    for (const std::string& bad : {std::string("no_such_map.exr"), scene}) {
        out = mlt_test::run_mlt("render " + scene + " --width 8 --height 8 --spp 4 --quiet --env " + bad + " -o " + out_img, &rc);
        EXPECT_NE(rc, 0) << out;
        EXPECT_NE(out.find(bad), std::string::npos) << out;
        EXPECT_EQ(mlt_test::error_lines(out), 1) << out;
    }
    out = mlt_test::run_mlt("render " + scene + " --width 8 --height 8 --spp 4 --quiet --env-color 1,2 -o " + out_img, &rc);
    EXPECT_NE(rc, 0) << out;
    EXPECT_EQ(mlt_test::error_lines(out), 1) << out;
}

// The default light shows shape (issue 25 item 6): under the uniform white
// sky a white diffuse object is exactly as bright as the background; under
// the studio light its pixels differ from the background's by at least 20%
// in mean luminance. Object and background pixels come from a mask: the
// same view at --max-depth 0 under a white sky (1 where the sky is seen, 0
// on the object; pixels in between left out). On a white Lambertian square
// in the middle of the view, and on every sample model of
// ../shared/gltf-samples that has no lights, when that folder is there.
TEST(EnvCli, DefaultLightShowsTheObjectAgainstTheBackground) {
    MiniGltf g;
    int m = g.add_material_json(lambert("1"));
    g.add_quad({-0.5f, -0.5f, 0}, {0.5f, -0.5f, 0}, {0.5f, 0.5f, 0}, {-0.5f, 0.5f, 0}, {0, 0, 1}, m);
    g.set_camera({0, 0, 3}, 0.8f);
    std::vector<std::string> scenes = {mlt_test::tmp_path("env_white_square.gltf")};
    std::ofstream(scenes[0]) << g.json();
    const std::string samples = std::string(MLT_SOURCE_DIR) + "/../shared/gltf-samples";
    for (const char* name : {"AnimatedTriangle", "Box", "BoxAnimated", "BoxTextured", "BoxVertexColors", "Cameras",
                             "SimpleMeshes", "SimpleSkin", "SimpleSparseAccessor"})
        if (std::ifstream(samples + "/" + name + ".gltf")) scenes.push_back(samples + "/" + name + ".gltf");
    for (const std::string& scene : scenes) {
        const std::string mask = mlt_test::unique_tmp(mlt_test::tmp_path("env_mask.exr"));
        const std::string img = mlt_test::unique_tmp(mlt_test::tmp_path("env_studio.exr"));
        int rc = 0;
        std::string out = mlt_test::run_mlt("render " + scene + " --width 48 --height 48 --spp 4 --max-depth 0 --env-color 1,1,1 --quiet -o " + mask, &rc);
        ASSERT_EQ(rc, 0) << out;
        out = mlt_test::run_mlt("render " + scene + " --width 48 --height 48 --spp 16 --quiet -o " + img, &rc);
        ASSERT_EQ(rc, 0) << out;
        EXPECT_NE(out.find("default studio light"), std::string::npos) << scene << ": " << out;
        int w = 0, h = 0;
        auto mk = read_image(mask, &w, &h), px = read_image(img, &w, &h);
        double obj = 0, bg = 0;
        int n_obj = 0, n_bg = 0;
        for (size_t p = 0; p < px.size() / 3; ++p) {
            const double l = mlt_test::mean_luminance(std::vector<float>(px.begin() + 3 * p, px.begin() + 3 * p + 3));
            if (mk[3 * p + 1] < 0.01f) { obj += l; ++n_obj; }
            else if (mk[3 * p + 1] > 0.99f) { bg += l; ++n_bg; }
        }
        ASSERT_GT(n_obj, 10) << scene;
        ASSERT_GT(n_bg, 10) << scene;
        obj /= n_obj;
        bg /= n_bg;
        std::printf("%s: object %.3f (%d px), background %.3f (%d px), ratio %.2f\n",
                    scene.substr(scene.rfind('/') + 1).c_str(), obj, n_obj, bg, n_bg, obj / bg);
        EXPECT_GT(std::fabs(obj / bg - 1.0), 0.2) << scene;
        std::remove(mask.c_str());
        std::remove(img.c_str());
    }
}

// COLOR_0 on the device: a Lambertian quad of base colour 0.8 whose vertices
// are all (1, 0.5, 0.25), under the white sky, is 0.8 x that colour.
TEST(EnvAnalyticColor, VertexColorMultipliesBaseColor) {
    MiniGltf g;
    int m = g.add_material_json(lambert("0.8"));
    g.add_quad({-2, -2, 0}, {2, -2, 0}, {2, 2, 0}, {-2, 2, 0}, {0, 0, 1}, m);
    g.set_camera({0, 0, 1.5f}, 0.8f);
    g.set_vertex_colors({1.0f, 0.5f, 0.25f});
    std::string path = mlt_test::tmp_path("env_colored_quad.gltf");
    std::ofstream(path) << g.json();
    auto ls = mlt_test::load(path, 16, 16);
    ASSERT_TRUE(ls.scene.vertex_colors);
    RenderSettings st;
    st.spp = 64;
    auto img = mlt_test::render_image(ls, st);
    double mean[3] = {0, 0, 0};
    for (size_t i = 0; i < img.size(); ++i) mean[i % 3] += img[i] / (img.size() / 3);
    // 10-bit storage: 0.25 and 0.5 are within 1/2046 of a stored level; the
    // render's own noise is below 0.3% at 64 spp (a Lambertian under a uniform sky).
    const double want[3] = {0.8, 0.4, 0.2};
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(mean[c], want[c], 0.01 * want[c] + 1e-3) << "channel " << c;
}

// An orthographic camera on the device: a 1 x 1 Lambertian quad (0.5 under
// the white sky) in a 2 x 2 view covers exactly a quarter of the pixels, its
// edges on pixel boundaries, at any distance (a perspective view would shrink it).
TEST(EnvAnalyticCamera, OrthographicViewIsParallel) {
    for (float z : {1.5f, 6.0f}) {
        MiniGltf g;
        int m = g.add_material_json(kLambert);
        g.add_quad({-0.5f, -0.5f, 0}, {0.5f, -0.5f, 0}, {0.5f, 0.5f, 0}, {-0.5f, 0.5f, 0}, {0, 0, 1}, m);
        g.set_orthographic({0, 0, z}, 1.0f);
        std::string path = mlt_test::tmp_path("env_ortho.gltf");
        std::ofstream(path) << g.json();
        auto ls = mlt_test::load(path, 16, 16);
        ASSERT_EQ(ls.scene.camera.orthographic, 1);
        RenderSettings st;
        st.spp = 16;
        auto img = mlt_test::render_image(ls, st);
        int on_quad = 0, in_between = 0;
        for (size_t p = 0; p < img.size() / 3; ++p) {
            double v = img[3 * p + 1];
            on_quad += v < 0.6;
            in_between += v >= 0.6 && v < 0.95;
        }
        EXPECT_EQ(on_quad, 64) << "camera at z = " << z;
        EXPECT_EQ(in_between, 0) << "camera at z = " << z;
    }
}
