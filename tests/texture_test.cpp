// Textures end to end: a glTF with an sRGB emissive texture and a base-colour
// texture is loaded (RGBA8, sRGB flag) and sampled by the device program built
// with -DHAS_TEXTURES: a camera looking straight at an emissive quad whose
// texture is red on the left and green on the right sees exactly that.
#include <fstream>
#include <sstream>

#include "common.h"

using namespace mlt;

namespace {

std::string b64(const std::string& in) {
    static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    size_t i = 0;
    for (; i + 2 < in.size(); i += 3) {
        unsigned v = ((unsigned char)in[i] << 16) | ((unsigned char)in[i + 1] << 8) | (unsigned char)in[i + 2];
        out += t[v >> 18]; out += t[(v >> 12) & 63]; out += t[(v >> 6) & 63]; out += t[v & 63];
    }
    if (i + 1 == in.size()) {
        unsigned v = (unsigned char)in[i] << 16;
        out += t[v >> 18]; out += t[(v >> 12) & 63]; out += "==";
    } else if (i + 2 == in.size()) {
        unsigned v = ((unsigned char)in[i] << 16) | ((unsigned char)in[i + 1] << 8);
        out += t[v >> 18]; out += t[(v >> 12) & 63]; out += t[(v >> 6) & 63]; out += '=';
    }
    return out;
}

template <typename T>
std::string bytes(const std::vector<T>& v) { return std::string((const char*)v.data(), v.size() * sizeof(T)); }

// A unit quad at z = -2 facing +z (toward a camera at the origin), uv u = 0 at x = -1.
std::string textured_quad_gltf(const std::string& png_path) {
    std::vector<float> pos = {-1, -1, -2, 1, -1, -2, 1, 1, -2, -1, 1, -2};
    std::vector<float> nrm = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
    std::vector<float> uv = {0, 1, 1, 1, 1, 0, 0, 0};
    std::vector<uint32_t> idx = {0, 1, 2, 0, 2, 3};
    std::string buf = bytes(pos) + bytes(nrm) + bytes(uv) + bytes(idx);
    std::ostringstream j;
    j << R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0,1]}],)"
      << R"("nodes":[{"mesh":0},{"camera":0}],"cameras":[{"type":"perspective","perspective":{"yfov":0.5,"znear":0.01}}],)"
      << R"("meshes":[{"primitives":[{"attributes":{"POSITION":0,"NORMAL":1,"TEXCOORD_0":2},"indices":3,"material":0}]}],)"
      << R"("materials":[{"pbrMetallicRoughness":{"baseColorFactor":[0,0,0,1],"baseColorTexture":{"index":0},"metallicFactor":0},)"
      << R"("emissiveFactor":[1,1,1],"emissiveTexture":{"index":0}}],)"
      << R"("textures":[{"source":0}],"images":[{"uri":")" << png_path << R"("}],)"
      << R"("buffers":[{"byteLength":)" << buf.size() << R"(,"uri":"data:application/octet-stream;base64,)" << b64(buf) << R"("}],)"
      << R"("bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":48},{"buffer":0,"byteOffset":48,"byteLength":48},)"
      << R"({"buffer":0,"byteOffset":96,"byteLength":32},{"buffer":0,"byteOffset":128,"byteLength":24}],)"
      << R"("accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[-1,-1,-2],"max":[1,1,-2]},)"
      << R"({"bufferView":1,"componentType":5126,"count":4,"type":"VEC3"},{"bufferView":2,"componentType":5126,"count":4,"type":"VEC2"},)"
      << R"({"bufferView":3,"componentType":5125,"count":6,"type":"SCALAR"}]})";
    return j.str();
}

TEST(Texture, EmissiveTextureIsSampledOnTheDevice) {
    mlt_test::ensure_tmp_dir();
    // 4x1 texture: two red texels, then two green (sRGB 255 -> linear 1).
    std::string png = mlt_test::tmp_path("red_green.png");
    write_image(png, 4, 1, {1, 0, 0, 1, 0, 0, 0, 1, 0, 0, 1, 0});
    std::string path = mlt_test::tmp_path("textured.gltf");
    std::ofstream(path) << textured_quad_gltf("red_green.png");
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
