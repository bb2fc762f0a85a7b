#include "common.h"

#include <filesystem>

#include "metrics.h"

namespace mlt_test {

void ensure_tmp_dir() { std::filesystem::create_directories(std::string(MLT_BINARY_DIR) + "/test-tmp"); }

mlt::Device& device() {
    static std::unique_ptr<mlt::Device> dev = [] {
        auto infos = mlt::list_devices();
        return std::make_unique<mlt::Device>(infos.at(0));
    }();
    return *dev;
}

LoadedScene load(const std::string& path, int width, int height) {
    mlt::LoadOptions lo;
    lo.width = width;
    lo.height = height;
    LoadedScene ls{mlt::load_gltf(path, lo), {}};
    ls.bvh = mlt::build_bvh(ls.scene);
    return ls;
}

std::vector<float> render_image(const LoadedScene& s, mlt::RenderSettings st, mlt::RenderStats* stats) {
    st.progress = false;
    mlt::Film film(s.scene.camera.width, s.scene.camera.height);
    mlt::RenderContext ctx{s.scene, s.bvh, st, {&device()}, {}};
    mlt::RenderStats rs = mlt::render(ctx, film);
    EXPECT_TRUE(rs.error.empty()) << rs.error;
    if (stats) *stats = rs;
    return film.image();
}

double rel_mse(const std::vector<float>& x, const std::vector<float>& r) { return mlt::image_error(x, r).rel_mse; }

double mean_luminance(const std::vector<float>& rgb) { return mlt::mean_luminance(rgb); }

bool all_finite(const std::vector<float>& v) {
    for (float x : v)
        if (!std::isfinite(x)) return false;
    return true;
}

}  // namespace mlt_test
