// Textures end to end: a glTF with an sRGB emissive texture and a base-colour
// texture is loaded (RGBA8, sRGB flag) and sampled by the device program built
// with -DHAS_TEXTURES: a camera looking straight at an emissive quad whose
// texture is red on the left and green on the right sees exactly that.
#include <OpenImageIO/imageio.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "common.h"
#include "gltf_writer.h"

using namespace mlt;

namespace {

// The 4x1 texture "red_green.png": two red texels, then two green (sRGB 255 -> linear 1).
void write_red_green_png() {
    mlt_test::ensure_tmp_dir();
    mlt_test::write_image_shared(mlt_test::tmp_path("red_green.png"), 4, 1, {1, 0, 0, 1, 0, 0, 0, 1, 0, 0, 1, 0});
}

// A quad at z = -2 facing a camera at the origin (u = 0 at x = -1), written to `name`.
std::string facing_quad_scene(MiniGltf& g, int mat, const std::string& name) {
    g.add_quad({-1, -1, -2}, {1, -1, -2}, {1, 1, -2}, {-1, 1, -2}, {0, 0, 1}, mat);
    g.set_camera({0, 0, 0}, 0.5f);
    std::string path = mlt_test::tmp_path(name);
    std::ofstream(path) << g.json();
    return path;
}

// Renders the 16x16 facing-quad scene and checks pixels 2 and 13 of row 8
// (u = 0.33 and 0.67: bilinear lookups there blend two red or two green
// texels only) against the red and green expected on each side.
void expect_sides(const mlt_test::LoadedScene& ls, float left_red, float right_red, const std::string& what) {
    RenderSettings st;
    st.spp = 4;
    auto img = mlt_test::render_image(ls, st);
    const float* left = &img[3 * (8 * 16 + 2)];
    const float* right = &img[3 * (8 * 16 + 13)];
    EXPECT_NEAR(left[0], left_red, 0.02f) << what << ": left red";
    EXPECT_NEAR(left[1], 1 - left_red, 0.02f) << what << ": left green";
    EXPECT_NEAR(right[0], right_red, 0.02f) << what << ": right red";
    EXPECT_NEAR(right[1], 1 - right_red, 0.02f) << what << ": right green";
    EXPECT_NEAR(left[2] + right[2], 0.0f, 0.02f) << what << ": blue";
}

TEST(Texture, EmissiveTextureIsSampledOnTheDevice) {
    write_red_green_png();
    MiniGltf g;
    int mat = g.add_material("[0,0,0,1]", "0", "1", "[1,1,1]", 1, "red_green.png");
    std::string path = facing_quad_scene(g, mat, "textured.gltf");
    auto ls = mlt_test::load(path, 16, 16);
    ASSERT_EQ(ls.scene.textures.size(), 1u);
    EXPECT_EQ(ls.scene.textures[0].width, 4);
    EXPECT_EQ(ls.scene.textures[0].srgb, 1);
    EXPECT_TRUE(ls.scene.features().textures);
    // Camera at the origin looking down -z; the quad fills the view (u in about [0.25, 0.75]).
    expect_sides(ls, 1, 0, "red | green");
}

}  // namespace

// ---------------------------------------------------------------- alpha

namespace {

// An RGBA PNG (write_image has RGB only).
// Written under a name of this process's, then renamed over `path` (tests in
// other processes write the same file at once).
void write_rgba_png(const std::string& path, int w, int h, const std::vector<uint8_t>& rgba) {
    std::string tmp = mlt_test::unique_tmp(path);
    auto out = OIIO::ImageOutput::create(tmp);
    ASSERT_TRUE(out) << tmp;
    OIIO::ImageSpec spec(w, h, 4, OIIO::TypeDesc::UINT8);
    ASSERT_TRUE(out->open(tmp, spec));
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, rgba.data()));
    out->close();
    std::filesystem::rename(tmp, path);
}

// A black, non-reflecting material with the 2 x 1 texture "hole_left.png"
// (alpha 0 on the left texel, 1 on the right): bilinear alpha crosses 0.5 at u = 0.5.
std::string black_alpha_material(MiniGltf& g, const std::string& mode, double base_alpha = 1) {
    std::string png = mlt_test::tmp_path("hole_left.png");
    write_rgba_png(png, 2, 1, {0, 0, 0, 0, 0, 0, 0, 255});
    std::ostringstream m;
    m << R"({"pbrMetallicRoughness":{"baseColorFactor":[0,0,0,)" << base_alpha << R"(],"metallicFactor":0,"roughnessFactor":1)";
    if (mode == "MASK") m << R"(,"baseColorTexture":{"index":)" << g.texture("hole_left.png") << "}";
    m << R"(},"alphaMode":")" << mode << R"(","extensions":{"KHR_materials_specular":{"specularFactor":0}}})";
    return m.str();
}

const char* kFloor = R"({"pbrMetallicRoughness":{"baseColorFactor":[0.5,0.5,0.5,1],"metallicFactor":0,"roughnessFactor":1},
    "extensions":{"KHR_materials_specular":{"specularFactor":0}}})";
const std::array<float, 4> kLookDown = {-0.70710678f, 0, 0, 0.70710678f};  // -z turned to -y

}  // namespace

// Camera rays: a masked black quad filling an orthographic view over the
// white sky shows the sky (1) through its hole on the left and black on the right.
TEST(Alpha, MaskedHoleShowsTheSkyToCameraRays) {
    mlt_test::ensure_tmp_dir();
    MiniGltf g;
    int m = g.add_material_json(black_alpha_material(g, "MASK"));
    g.add_quad({-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}, {0, 0, 1}, m);
    g.set_orthographic({0, 0, 2}, 1.0f);
    std::string path = mlt_test::tmp_path("alpha_camera.gltf");
    std::ofstream(path) << g.json();
    auto ls = mlt_test::load(path, 16, 16);
    EXPECT_TRUE(ls.scene.features().alpha);
    RenderSettings st;
    st.spp = 4;
    auto img = mlt_test::render_image(ls, st);
    for (int y = 0; y < 16; ++y)
        for (int x = 0; x < 16; ++x) ASSERT_NEAR(img[3 * (16 * y + x)], x < 8 ? 1.0f : 0.0f, 1e-4) << x << "," << y;
}

// Shadow rays: a floor (albedo 0.5) under a directional light straight down
// (E = 1) and a masked black occluder above the camera: the floor under the
// hole is 0.5 / pi, under the opaque half 0, exactly (the only light is a
// delta light and nothing reflects between floor and occluder). BLEND with
// alpha 0.25 lets 0.75 of the light through on average.
TEST(Alpha, MaskedHoleLetsShadowRaysThroughAndBlendIsStochastic) {
    mlt_test::ensure_tmp_dir();
    for (const char* mode : {"MASK", "BLEND"}) {
        MiniGltf g;
        int floor = g.add_material_json(kFloor);
        int occ = g.add_material_json(black_alpha_material(g, mode, std::string(mode) == "BLEND" ? 0.25 : 1.0));
        g.add_quad({-1, 0, 1}, {1, 0, 1}, {1, 0, -1}, {-1, 0, -1}, {0, 1, 0}, floor);
        g.add_quad({-2, 2, 2}, {2, 2, 2}, {2, 2, -2}, {-2, 2, -2}, {0, 1, 0}, occ);
        g.set_orthographic({0, 1, 0}, 1.0f);
        g.set_camera_rotation(kLookDown);
        g.set_directional_light(kLookDown, 1.0f);
        std::string path = mlt_test::tmp_path(std::string("alpha_shadow_") + mode + ".gltf");
        std::ofstream(path) << g.json();
        auto ls = mlt_test::load(path, 16, 16);
        RenderSettings st;
        st.spp = 64;
        auto img = mlt_test::render_image(ls, st);
        const float lit = 0.5f / (float)M_PI;
        if (std::string(mode) == "MASK") {
            for (int y = 0; y < 16; ++y)
                for (int x = 0; x < 16; ++x) ASSERT_NEAR(img[3 * (16 * y + x)], x < 8 ? lit : 0.0f, 1e-4) << x << "," << y;
        } else {
            // 16384 shadow rays, each through with probability 0.75: 0.34% standard error.
            double mean = 0;
            for (size_t i = 0; i < img.size(); i += 3) mean += img[i] / (img.size() / 3);
            EXPECT_NEAR(mean / lit, 0.75, 0.02);
        }
    }
}

// ---------------------------------------------------------------- transforms and sets

// KHR_texture_transform and texCoord 1 on the device: the red | green
// emissive quad of the first test, seen through offset u + 0.5 (green |
// red), and through TEXCOORD_1 = (1 - u, v) (also green | red); the slot
// holds the transform offset x rotation x scale.
TEST(Texture, TransformAndSecondCoordinateSet) {
    write_red_green_png();
    for (int variant = 0; variant < 2; ++variant) {
        MiniGltf g;
        int tex = g.texture("red_green.png");
        std::string info = variant == 0 ? "{\"index\":" + std::to_string(tex) +
                                              ",\"extensions\":{\"KHR_texture_transform\":{\"offset\":[0.5,0]}}}"
                                        : "{\"index\":" + std::to_string(tex) + ",\"texCoord\":1}";
        int mat = g.add_material_json(R"({"pbrMetallicRoughness":{"baseColorFactor":[0,0,0,1],"metallicFactor":0},"emissiveFactor":[1,1,1],"emissiveTexture":)" +
                                      info + "}");
        if (variant == 1) g.set_mirrored_uv1();
        std::string path = facing_quad_scene(g, mat, "textured_xf.gltf");
        auto ls = mlt_test::load(path, 16, 16);
        ASSERT_EQ(ls.scene.textures.size(), 1u);
        const Texture& t = ls.scene.textures[0];
        if (variant == 0) {
            EXPECT_FLOAT_EQ(t.xf_u.x, 1); EXPECT_FLOAT_EQ(t.xf_u.y, 0); EXPECT_FLOAT_EQ(t.xf_u.z, 0.5f);
            EXPECT_FLOAT_EQ(t.xf_v.x, 0); EXPECT_FLOAT_EQ(t.xf_v.y, 1); EXPECT_FLOAT_EQ(t.xf_v.z, 0);
            EXPECT_EQ(t.xf_u.w, 0.0f);
        } else {
            EXPECT_EQ(t.xf_u.w, 1.0f) << "texCoord 1";
            EXPECT_FLOAT_EQ(ls.scene.shade[0].uv1[0], 1.0f - ls.scene.shade[0].uv[0]);
        }
        expect_sides(ls, 0, 1, "variant " + std::to_string(variant) + ": green | red");
    }
}

// The transform's matrix: offset x rotation x scale (KHR_texture_transform).
TEST(Texture, TransformMatrixOrder) {
    write_red_green_png();
    MiniGltf g;
    int tex = g.texture("red_green.png");
    int mat = g.add_material_json(R"({"pbrMetallicRoughness":{"baseColorTexture":{"index":)" + std::to_string(tex) +
                                  R"(,"extensions":{"KHR_texture_transform":{"offset":[0.1,0.2],"rotation":1.5707963267948966,"scale":[2,3]}}}}})");
    std::string path = facing_quad_scene(g, mat, "textured_matrix.gltf");
    auto ls = mlt_test::load(path, 8, 8);
    ASSERT_EQ(ls.scene.textures.size(), 1u);
    const Texture& t = ls.scene.textures[0];
    // u' = cos sx u + sin sy v + ox; v' = -sin sx u + cos sy v + oy with rotation pi/2.
    EXPECT_NEAR(t.xf_u.x, 0, 1e-6); EXPECT_NEAR(t.xf_u.y, 3, 1e-6); EXPECT_NEAR(t.xf_u.z, 0.1, 1e-6);
    EXPECT_NEAR(t.xf_v.x, -2, 1e-6); EXPECT_NEAR(t.xf_v.y, 0, 1e-6); EXPECT_NEAR(t.xf_v.z, 0.2, 1e-6);
}

// ---------------------------------------------------------------- normal maps

// A Lambertian plane (albedo 0.5) facing +z under a directional light (E = 1)
// tilted 45 degrees toward +x or +y, with a constant tangent-space normal map
// tilted 30 degrees the same way: the radiance is 0.5 / pi x (n . l) with n
// the map's normal (its 8-bit texel, x and y times normalTexture.scale) in
// the frame T = +x (increasing u), B = +y (decreasing v), N = +z; a wrong
// bitangent sign would give the 75-degree answer.
TEST(Texture, NormalMapTiltsTheShadingNormal) {
    mlt_test::ensure_tmp_dir();
    struct Case { const char* axis; double scale; };
    for (Case c : {Case{"x", 1.0}, Case{"y", 1.0}, Case{"x", 0.5}}) {
        bool x = std::string(c.axis) == "x";
        uint8_t t[4] = {128, 128, 238, 255};
        t[x ? 0 : 1] = 191;  // (1 + sin 30) / 2
        std::string png = mlt_test::tmp_path(std::string("normal_") + c.axis + ".png");
        write_rgba_png(png, 1, 1, {t[0], t[1], t[2], t[3]});
        MiniGltf g;
        int tex = g.texture(std::string("normal_") + c.axis + ".png");
        std::ostringstream m;
        m << R"({"pbrMetallicRoughness":{"baseColorFactor":[0.5,0.5,0.5,1],"metallicFactor":0,"roughnessFactor":1},)"
          << R"("normalTexture":{"index":)" << tex << R"(,"scale":)" << c.scale << "},"
          << R"("extensions":{"KHR_materials_specular":{"specularFactor":0}}})";
        int mat = g.add_material_json(m.str());
        g.add_quad({-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}, {0, 0, 1}, mat);
        g.set_orthographic({0, 0, 2}, 1.0f);
        const float h = 0.38268343f, w = 0.92387953f;  // sin, cos of 22.5 degrees
        // The light travels along -l: turned about y (toward +x) or about x (toward +y).
        g.set_directional_light(x ? std::array<float, 4>{0, h, 0, w} : std::array<float, 4>{-h, 0, 0, w}, 1.0f);
        std::string path = mlt_test::tmp_path(std::string("normal_mapped_") + c.axis + ".gltf");
        std::ofstream(path) << g.json();
        auto ls = mlt_test::load(path, 8, 8);
        EXPECT_TRUE(ls.scene.features().normal_maps);
        for (const TriShade& sh : ls.scene.shade) {
            EXPECT_NEAR(sh.tangent.x, 1, 1e-6) << "T = dp/du = +x";
            EXPECT_EQ(sh.tangent.w, 1.0f) << "B = cross(N, T) = +y, toward decreasing v";
        }
        RenderSettings st;
        st.spp = 16;
        auto img = mlt_test::render_image(ls, st);
        double n[3] = {(2 * t[0] / 255.0 - 1) * c.scale, (2 * t[1] / 255.0 - 1) * c.scale, 2 * t[2] / 255.0 - 1};
        double nl = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        double l[3] = {x ? std::sqrt(0.5) : 0, x ? 0 : std::sqrt(0.5), std::sqrt(0.5)};
        double expected = 0.5 / M_PI * (n[0] * l[0] + n[1] * l[1] + n[2] * l[2]) / nl;
        for (size_t i = 0; i < img.size(); i += 3)
            ASSERT_NEAR(img[i], expected, 2e-3 * expected) << c.axis << " scale " << c.scale << " pixel " << i / 3;
    }
}

// ---------------------------------------------------------------- textured emitters

// NEE samples a textured emitter with its texture: a 2 x 2 quad light at z = 1
// facing down, textured red | red | green | green (4 x 1, sRGB 255 -> 1),
// lights a small Lambertian patch (albedo 0.5) at (-0.5, 0, 0) under its red
// half. The patch's radiance is 0.5 / pi x the irradiance, integrated here
// over the emitter with the kernels' bilinear, repeat-wrapped lookup. The
// constant factor alone (what NEE used before) would light blue too.
TEST(Texture, TexturedEmitterIsSampledWithItsTexture) {
    write_red_green_png();
    MiniGltf g;
    int light = g.add_material("[0,0,0,1]", "0", "1", "[1,1,1]", 1, "red_green.png");
    int patch = g.add_material_json(R"({"pbrMetallicRoughness":{"baseColorFactor":[0.5,0.5,0.5,1],"metallicFactor":0,"roughnessFactor":1},
        "extensions":{"KHR_materials_specular":{"specularFactor":0}}})");
    g.add_quad({-1, -1, 1}, {1, -1, 1}, {1, 1, 1}, {-1, 1, 1}, {0, 0, -1}, light);
    const float r = 0.05f, cx = -0.5f;
    g.add_quad({cx - r, -r, 0}, {cx + r, -r, 0}, {cx + r, r, 0}, {cx - r, r, 0}, {0, 0, 1}, patch);
    g.set_orthographic({cx, 0, 0.5f}, r);
    std::string path = mlt_test::tmp_path("textured_emitter.gltf");
    std::ofstream(path) << g.json();
    auto ls = mlt_test::load(path, 8, 8);
    for (const auto& w : ls.scene.warnings) EXPECT_EQ(w.find("constant factor"), std::string::npos) << w;
    // The two triangles of the light split red and green unequally: their pick
    // probabilities follow their mean emission.
    ASSERT_GE(ls.scene.lights.size(), 2u);
    EXPECT_NE(ls.scene.lights[0].pmf, ls.scene.lights[1].pmf);
    RenderSettings st;
    st.spp = 256;
    auto img = mlt_test::render_image(ls, st);
    double mean[3] = {0, 0, 0};
    for (size_t i = 0; i < img.size(); ++i) mean[i % 3] += img[i] / (img.size() / 3);
    // Expected: irradiance at 5 x 5 points of the patch from a 400 x 400 grid on the light.
    auto texel = [](int i) { i = (i % 4 + 4) % 4; return i < 2 ? std::array<double, 2>{1, 0} : std::array<double, 2>{0, 1}; };
    double E[2] = {0, 0};
    const int N = 400, P = 5;
    for (int py = 0; py < P; ++py)
        for (int px = 0; px < P; ++px) {
            double qx = cx - r + 2 * r * (px + 0.5) / P, qy = -r + 2 * r * (py + 0.5) / P;
            for (int j = 0; j < N; ++j)
                for (int i = 0; i < N; ++i) {
                    double x = -1 + 2.0 * (i + 0.5) / N, y = -1 + 2.0 * (j + 0.5) / N;
                    double u = (x + 1) / 2, fx = u * 4 - 0.5, f0 = std::floor(fx), a = fx - f0;
                    auto c0 = texel((int)f0), c1 = texel((int)f0 + 1);
                    double dx = x - qx, dy = y - qy, d2 = dx * dx + dy * dy + 1.0;
                    double g2 = 1.0 / (d2 * d2) * (4.0 / (N * N));  // cos cos / r^2 dA with cos = 1 / r
                    for (int c = 0; c < 2; ++c) E[c] += ((1 - a) * c0[c] + a * c1[c]) * g2 / (P * P);
                }
        }
    for (int c = 0; c < 2; ++c) EXPECT_NEAR(mean[c], 0.5 / M_PI * E[c], 0.02 * 0.5 / M_PI * E[c]) << "channel " << c;
    EXPECT_NEAR(mean[2], 0.0, 1e-6) << "blue";
    EXPECT_GT(E[0], 1.5 * E[1]) << "the patch is under the red half";
}
