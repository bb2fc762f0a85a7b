#include "common.h"

#include <filesystem>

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

double rel_mse(const std::vector<float>& x, const std::vector<float>& r) {
    double e = 0;
    for (size_t i = 0; i < x.size(); ++i) {
        double d = (double)x[i] - r[i];
        e += d * d / ((double)r[i] * r[i] + 0.01);
    }
    return x.empty() ? 0.0 : e / x.size();
}

double mean_luminance(const std::vector<float>& rgb) {
    double l = 0;
    for (size_t i = 0; i + 2 < rgb.size(); i += 3) l += 0.2126 * rgb[i] + 0.7152 * rgb[i + 1] + 0.0722 * rgb[i + 2];
    return rgb.empty() ? 0.0 : l / (rgb.size() / 3);
}

bool all_finite(const std::vector<float>& v) {
    for (float x : v)
        if (!std::isfinite(x)) return false;
    return true;
}

}  // namespace mlt_test
