#include "common.h"

#include <cstdio>
#include <cstdlib>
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

// Generates a furnace variant with the project's scene generator.
std::string furnace_scene(double albedo, double emission, double scale, double offset) {
    mlt_test::ensure_tmp_dir();
    char name[64];
    std::snprintf(name, sizeof name, "furnace_%g_%g_%g_%g.gltf", albedo, emission, scale, offset);
    std::string out = mlt_test::tmp_path(name);
    std::string cmd = "python3 " + std::string(MLT_SOURCE_DIR) + "/tools/make_scenes.py --furnace-albedo " +
                      std::to_string(albedo) + " --furnace-emission " + std::to_string(emission) + " --furnace-scale " +
                      std::to_string(scale) + " --furnace-offset " + std::to_string(offset) + " --out " + out +
                      " > /dev/null";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
    return out;
}

void check_furnace(const std::string& path, double expected, int spp, int max_depth, const std::string& integrator) {
    SCOPED_TRACE(integrator + " " + path);
    auto ls = load(path, 24, 24);
    mlt::RenderSettings st;
    st.integrator = integrator;
    st.spp = spp;
    st.max_depth = max_depth;
    mlt::RenderStats rs;
    auto img = render_image(ls, st, &rs);
    ASSERT_TRUE(all_finite(img));
    double mean = 0, var = 0, worst = 0;
    size_t n = img.size();
    for (float v : img) mean += v;
    mean /= n;
    for (float v : img) { var += (v - mean) * (v - mean); worst = std::max(worst, std::fabs(v - expected)); }
    double sd = std::sqrt(var / (n - 1));
    // Truncation at max_depth leaves rho^(D+1) of the answer: below 1e-6 here.
    std::printf("[%s furnace %s] expected %.4f, mean %.5f, pixel sd %.4f, worst pixel error %.4f\n", integrator.c_str(),
                path.substr(path.rfind('/') + 1).c_str(), expected, mean, sd, worst);
    // The image mean is an average of n/3 independent pixels: 5 standard errors.
    EXPECT_NEAR(mean, expected, 5.0 * sd / std::sqrt(n / 3.0) + 1e-4 * expected);
    // Each pixel within 6 pixel standard deviations, and the spread itself small.
    EXPECT_LT(worst, 6.0 * sd + 1e-4 * expected);
    // Chains revisit pixels in correlated runs, so their pixel spread is larger
    // than the path tracer's at equal samples; bound it loosely for them.
    EXPECT_LT(sd, (integrator == "pt" ? 0.1 : 0.3) * expected) << "much noisier than expected at this budget";
}


}  // namespace mlt_test
