// Degenerate input (issue: numerical stability): zero-area and sliver
// triangles, duplicate vertices, coplanar overlapping faces, NaN/Inf in
// positions, normals, UVs and material factors, zero-length normals, 1x1 and
// 16k x 16k textures. The loader keeps what it can (warnings name the rest) and
// every integrator renders a finite image.
#include <OpenImageIO/imageio.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "common.h"
#include "gltf_internal.h"
#include "gltf_writer.h"

using namespace mlt;

namespace {

TEST(Degenerate, GeometryAndFactorsRenderFinite) {
    mlt_test::ensure_tmp_dir();
    const float nan = NAN, inf = INFINITY;
    MiniGltf g;
    // A lit floor quad and an emissive quad above it (the sane part).
    g.add_quad({-1, 0, -1}, {1, 0, -1}, {1, 0, 1}, {-1, 0, 1}, {0, 1, 0}, g.add_material("[0.7,0.7,0.7,1]", "0", "1"));
    int light = g.add_material("[0,0,0,1]", "0", "1", "[1,1,1]", 20);
    g.add_quad({-0.2f, 1.5f, -0.2f}, {-0.2f, 1.5f, 0.2f}, {0.2f, 1.5f, 0.2f}, {0.2f, 1.5f, -0.2f}, {0, -1, 0}, light);
    // Out-of-range material factors (JSON cannot spell NaN or Inf; the loader
    // also guards those, for other front ends): clamped to their valid ranges.
    int bad_mat = g.add_material("[5,0.5,-1,1]", "7", "-3");
    // Zero-area triangle, sliver (width 1e-7 over length 1), duplicate vertices,
    // coplanar overlapping copies of the floor, NaN/Inf positions, NaN and
    // zero-length normals, NaN UVs.
    g.add_triangle({0, 0.5f, 0}, {0, 0.5f, 0}, {0, 0.5f, 0}, {0, 1, 0}, bad_mat);
    g.add_triangle({-0.5f, 0.3f, 0}, {0.5f, 0.3f, 0}, {0.5f, 0.3f, 1e-7f}, {0, 1, 0}, bad_mat);
    g.add_triangle({0.1f, 0.2f, 0.1f}, {0.1f, 0.2f, 0.1f}, {0.3f, 0.2f, 0.1f}, {0, 1, 0}, bad_mat);
    g.add_quad({-1, 0, -1}, {1, 0, -1}, {1, 0, 1}, {-1, 0, 1}, {0, 1, 0}, bad_mat);
    g.add_triangle({nan, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 1, 0}, bad_mat);
    g.add_triangle({inf, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 1, 0}, bad_mat);
    g.add_triangle({-0.5f, 0.1f, 0.5f}, {0.5f, 0.1f, 0.5f}, {0, 0.1f, -0.5f}, {nan, nan, nan}, bad_mat, true);
    g.add_triangle({-0.5f, 0.05f, 0.5f}, {0.5f, 0.05f, 0.5f}, {0, 0.05f, -0.5f}, {0, 0, 0}, bad_mat, true);
    g.set_camera({0, 1, 3}, 0.9f);
    std::string path = mlt_test::tmp_path("degenerate.gltf");
    std::ofstream(path) << g.json();
    auto ls = mlt_test::load(path, 24, 24);
    std::string all;
    for (const auto& w : ls.scene.warnings) all += w + "\n";
    EXPECT_NE(all.find("NaN/Inf positions dropped"), std::string::npos) << all;
    EXPECT_NE(all.find("zero-area triangles dropped"), std::string::npos) << all;
    EXPECT_NE(all.find("zero-length or non-finite normals"), std::string::npos) << all;
    for (const auto& m : ls.scene.materials) {
        for (float v : {m.base_color.x, m.base_color.y, m.base_color.z, m.metallic, m.roughness}) {
            EXPECT_GE(v, 0.0f);
            EXPECT_LE(v, 1.0f);
        }
    }
    for (const char* integ : {"pt", "bdpt", "pssmlt", "mmlt", "pmc"}) {
        RenderSettings st;
        st.integrator = integ;
        st.spp = 32;
        auto img = mlt_test::render_image(ls, st);
        EXPECT_TRUE(mlt_test::all_finite(img)) << integ;
        EXPECT_GT(mlt_test::mean_luminance(img), 0.0) << integ;
    }
}

// A size x size PNG of one 8-bit grey level, written a row at a time (a
// 16384^2 image as floats is 3.2 GB) at the fastest deflate level, once: a
// file already there with these dimensions is kept.
void constant_png(const std::string& path, int size, unsigned char level) {
    if (auto in = OIIO::ImageInput::open(path)) {
        const OIIO::ImageSpec& sp = in->spec();
        bool same = sp.width == size && sp.height == size && sp.nchannels == 3;
        in->close();
        if (same) return;
    }
    std::string tmp = mlt_test::unique_tmp(path);
    auto out = OIIO::ImageOutput::create(tmp);
    ASSERT_TRUE(out) << tmp;
    OIIO::ImageSpec spec(size, size, 3, OIIO::TypeDesc::UINT8);
    spec.attribute("png:compressionLevel", 1);
    ASSERT_TRUE(out->open(tmp, spec));
    std::vector<unsigned char> row((size_t)size * 3, level);
    for (int y = 0; y < size; ++y) ASSERT_TRUE(out->write_scanline(y, 0, OIIO::TypeDesc::UINT8, row.data()));
    out->close();
    std::filesystem::rename(tmp, path);
}

TEST(Degenerate, TinyAndHugeTextures) {
    mlt_test::ensure_tmp_dir();
    for (int size : {1, 16384}) {
        std::string png = mlt_test::tmp_path("tex_" + std::to_string(size) + ".png");
        constant_png(png, size, 188);  // sRGB 188: linear 0.503
        MiniGltf g;
        int mat = g.add_material("[1,1,1,1]", "0", "1", "[1,1,1]", 1, png.substr(png.rfind('/') + 1));
        g.add_quad({-1, -1, -2}, {1, -1, -2}, {1, 1, -2}, {-1, 1, -2}, {0, 0, 1}, mat);
        g.set_camera({0, 0, 0}, 0.5f);
        std::string path = mlt_test::tmp_path("tex_" + std::to_string(size) + ".gltf");
        std::ofstream(path) << g.json();
        auto ls = mlt_test::load(path, 8, 8);
        ASSERT_EQ(ls.scene.textures.size(), 1u);
        EXPECT_EQ(ls.scene.textures[0].width, size);
        RenderSettings st;
        st.spp = 2;
        auto img = mlt_test::render_image(ls, st);
        ASSERT_TRUE(mlt_test::all_finite(img));
        // The camera sees only the emissive quad: emission 1 x the texel, sRGB
        // 8-bit 188 decoded (0.503).
        EXPECT_NEAR(img[3 * (4 * 8 + 4)], 0.503f, 0.01f) << size;
        // The chains on the same texture: finite, and their image mean (b for
        // PSSMLT, the seeds' for PMC) equal to the texel's value within 2%, plus
        // PMC's energy-quantum noise (observed +4.3% with ~1000 chains).
        for (const char* integ : {"pssmlt", "pmc"}) {
            st.integrator = integ;
            st.spp = 64;
            RenderStats rs;
            auto ci = mlt_test::render_image(ls, st, &rs);
            EXPECT_TRUE(mlt_test::all_finite(ci)) << integ;
            EXPECT_NEAR(mlt_test::mean_luminance(ci), 0.503, 0.01 + mlt_test::pmc_mean_tolerance(rs, 0.503))
                << integ << " " << size;
        }
    }
}

}  // namespace

namespace {

// A tiny, very bright light (area 1e-8, radiance 1e8) and a huge, dim one
// (area 1e4 far overhead, radiance 1e-4) in one scene: radiances 1e12 apart.
// Every integrator gives a finite image whose mean agrees with the path
// tracer's at a larger budget within 5% (observed: pt +0.9%, pssmlt -0.1%,
// pmc +2.1% at 512 evaluations per pixel; erpt +1.1%; mlt -0.7% at 4096).
TEST(Degenerate, TinyBrightAndHugeDimLights) {
    mlt_test::ensure_tmp_dir();
    MiniGltf g;
    int white = g.add_material("[0.7,0.7,0.7,1]", "0", "1");
    g.add_quad({-2, 0, -2}, {-2, 0, 2}, {2, 0, 2}, {2, 0, -2}, {0, 1, 0}, white);           // floor
    g.add_quad({-2, 0, -2}, {2, 0, -2}, {2, 3, -2}, {-2, 3, -2}, {0, 0, 1}, white);         // back wall
    int tiny = g.add_material("[0,0,0,1]", "0", "1", "[1,1,1]", 1e8);
    const float h = 0.5e-4f;  // half-size: area (1e-4)^2 = 1e-8
    g.add_quad({-h, 1, -h}, {h, 1, -h}, {h, 1, h}, {-h, 1, h}, {0, -1, 0}, tiny);
    int dim = g.add_material("[0,0,0,1]", "0", "1", "[1,1,1]", 1e-4);
    g.add_quad({-50, 20, -50}, {50, 20, -50}, {50, 20, 50}, {-50, 20, 50}, {0, -1, 0}, dim);
    g.set_camera({0, 1, 4}, 0.9f);
    std::string path = mlt_test::tmp_path("tiny_huge_lights.gltf");
    std::ofstream(path) << g.json();
    auto ls = mlt_test::load(path, 24, 24);
    RenderSettings st;
    st.spp = 2048;
    st.seed = 11;
    auto ref = mlt_test::render_image(ls, st);
    ASSERT_TRUE(mlt_test::all_finite(ref));
    double ref_lum = mlt_test::mean_luminance(ref);
    ASSERT_GT(ref_lum, 0);
    for (const char* integ : {"pt", "bdpt", "pssmlt", "mmlt", "pmc", "erpt", "mlt"}) {
        st.integrator = integ;
        // mlt's b comes from its seeds alone (one bidirectional candidate per pixel per 16 mutations): at 512
        // its mean spreads by about 5% here (seed 3: -6.0%); at 4096, seeds 3-6: -0.7%, -0.1%, -0.5%, +0.5%.
        st.spp = std::string(integ) == "mlt" ? 4096 : 512;
        st.seed = 3;
        auto img = mlt_test::render_image(ls, st);
        EXPECT_TRUE(mlt_test::all_finite(img)) << integ;
        double lum = mlt_test::mean_luminance(img);
        std::printf("[tiny+huge lights %s] mean luminance %.5f vs pt reference %.5f (%+.2f%%)\n", integ, lum, ref_lum,
                    100 * (lum / ref_lum - 1));
        EXPECT_NEAR(lum / ref_lum, 1.0, 0.05) << integ;
    }
}

}  // namespace

namespace {

// Near-specular surfaces in a scene, for every integrator: a metal floor of
// roughness 0.01 (GGX alpha 1e-4, the sharpest non-delta lobe), 0.001 and 0
// (both exact mirrors) seen at grazing angles, reflecting a wall and a light.
// Finite images whose mean agrees with the path tracer at 4x the budget within
// 5% (observed: within 0.7% for every integrator and roughness).
TEST(Degenerate, NearSpecularFloorEveryIntegrator) {
    mlt_test::ensure_tmp_dir();
    for (const char* rough : {"0.01", "0.001", "0"}) {
        MiniGltf g;
        int metal = g.add_material("[0.9,0.9,0.9,1]", "1", rough);
        int white = g.add_material("[0.7,0.7,0.7,1]", "0", "1");
        int light = g.add_material("[0,0,0,1]", "0", "1", "[1,1,1]", 30);
        g.add_quad({-3, 0, -3}, {-3, 0, 3}, {3, 0, 3}, {3, 0, -3}, {0, 1, 0}, metal);
        g.add_quad({-3, 0, -3}, {3, 0, -3}, {3, 3, -3}, {-3, 3, -3}, {0, 0, 1}, white);
        g.add_quad({-0.5f, 1.5f, -2.9f}, {0.5f, 1.5f, -2.9f}, {0.5f, 2.5f, -2.9f}, {-0.5f, 2.5f, -2.9f}, {0, 0, 1}, light);
        g.set_camera({0, 0.3f, 3}, 0.7f);  // looks along the floor: grazing reflections
        std::string path = mlt_test::tmp_path(std::string("specular_floor_") + rough + ".gltf");
        std::ofstream(path) << g.json();
        auto ls = mlt_test::load(path, 24, 24);
        RenderSettings st;
        st.spp = 2048;
        st.seed = 5;
        auto ref = mlt_test::render_image(ls, st);
        ASSERT_TRUE(mlt_test::all_finite(ref)) << rough;
        double ref_lum = mlt_test::mean_luminance(ref);
        for (const char* integ : {"pt", "bdpt", "pssmlt", "mmlt", "pmc", "erpt", "mlt"}) {
            st.integrator = integ;
            st.spp = 512;
            st.seed = 9;
            auto img = mlt_test::render_image(ls, st);
            EXPECT_TRUE(mlt_test::all_finite(img)) << integ << " roughness " << rough;
            double lum = mlt_test::mean_luminance(img);
            std::printf("[specular floor roughness %s, %s] mean luminance %.5f vs %.5f (%+.2f%%)\n", rough, integ, lum,
                        ref_lum, 100 * (lum / ref_lum - 1));
            EXPECT_NEAR(lum / ref_lum, 1.0, 0.05) << integ << " roughness " << rough;
        }
    }
}

}  // namespace

namespace {

// NaN and Inf material factors cannot be spelled in JSON, but other front ends
// (or a future binary path) can produce them: the material loader replaces them
// with the glTF defaults and names them in a warning.
TEST(Degenerate, NonFiniteMaterialFactorsAreReplaced) {
    tinygltf::Model m;
    tinygltf::Material g;
    g.name = "broken";
    g.pbrMetallicRoughness.baseColorFactor = {NAN, 0.5, INFINITY, 1};
    g.pbrMetallicRoughness.metallicFactor = NAN;
    g.pbrMetallicRoughness.roughnessFactor = -INFINITY;
    g.emissiveFactor = {NAN, 1, 1};
    m.materials.push_back(g);
    Scene s;
    load_materials(m, "test.gltf", s);
    ASSERT_GE(s.materials.size(), 1u);
    const Material& mt = s.materials[0];
    for (float v : {mt.base_color.x, mt.base_color.y, mt.base_color.z, mt.metallic, mt.roughness, mt.emission.x}) {
        EXPECT_TRUE(std::isfinite(v));
        EXPECT_GE(v, 0.0f);
    }
    int named = 0;
    for (const auto& w : s.warnings) named += w.find("not finite") != std::string::npos;
    EXPECT_GE(named, 4) << "each non-finite factor is named";
}

}  // namespace
