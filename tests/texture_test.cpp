// Textures end to end: a glTF with an sRGB emissive texture and a base-colour
// texture is loaded (RGBA8, sRGB flag) and sampled by the device program built
// with -DHAS_TEXTURES: a camera looking straight at an emissive quad whose
// texture is red on the left and green on the right sees exactly that.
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
