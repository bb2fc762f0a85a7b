// Textures end to end: a glTF with an sRGB emissive texture and a base-colour
// texture is loaded (RGBA8, sRGB flag) and sampled by the device program built
// with -DHAS_TEXTURES: a camera looking straight at an emissive quad whose
// texture is red on the left and green on the right sees exactly that.
#include <OpenImageIO/imageio.h>

#include <array>
#include <cmath>
#include <fstream>
#include <sstream>

#include "common.h"
#include "gltf_writer.h"

using namespace mlt;

namespace {

TEST(Texture, EmissiveTextureIsSampledOnTheDevice) {
    mlt_test::ensure_tmp_dir();
    // 4x1 texture: two red texels, then two green (sRGB 255 -> linear 1).
    std::string png = mlt_test::tmp_path("red_green.png");
    write_image(png, 4, 1, {1, 0, 0, 1, 0, 0, 0, 1, 0, 0, 1, 0});
    // A quad at z = -2 facing the camera at the origin, u = 0 at x = -1.
    MiniGltf g;
    int mat = g.add_material("[0,0,0,1]", "0", "1", "[1,1,1]", 1, "red_green.png");
    g.add_quad({-1, -1, -2}, {1, -1, -2}, {1, 1, -2}, {-1, 1, -2}, {0, 0, 1}, mat);
    g.set_camera({0, 0, 0}, 0.5f);
    std::string path = mlt_test::tmp_path("textured.gltf");
    std::ofstream(path) << g.json();
    auto ls = mlt_test::load(path, 16, 16);
    ASSERT_EQ(ls.scene.textures.size(), 1u);
    EXPECT_EQ(ls.scene.textures[0].width, 4);
    EXPECT_EQ(ls.scene.textures[0].srgb, 1);
    EXPECT_TRUE(ls.scene.features().textures);
    RenderSettings st;
    st.spp = 4;
    auto img = mlt_test::render_image(ls, st);
    // Camera at the origin looking down -z; the quad fills the view (u in about
    // [0.25, 0.75]). Pixels 2 and 13 see u = 0.33 and 0.67: bilinear lookups
    // there blend two red or two green texels only.
    auto px = [&](int x, int y) { return &img[3 * (y * 16 + x)]; };
    const float* left = px(2, 8);
    const float* right = px(13, 8);
    EXPECT_NEAR(left[0], 1.0f, 0.02f);
    EXPECT_NEAR(left[1], 0.0f, 0.02f);
    EXPECT_NEAR(right[0], 0.0f, 0.02f);
    EXPECT_NEAR(right[1], 1.0f, 0.02f);
    EXPECT_NEAR(left[2] + right[2], 0.0f, 0.02f);
}

}  // namespace

// ---------------------------------------------------------------- alpha

namespace {

// An RGBA PNG (write_image has RGB only).
void write_rgba_png(const std::string& path, int w, int h, const std::vector<uint8_t>& rgba) {
    auto out = OIIO::ImageOutput::create(path);
    ASSERT_TRUE(out) << path;
    OIIO::ImageSpec spec(w, h, 4, OIIO::TypeDesc::UINT8);
    ASSERT_TRUE(out->open(path, spec));
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, rgba.data()));
    out->close();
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
