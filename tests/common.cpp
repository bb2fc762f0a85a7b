#include "common.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <unistd.h>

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

LoadedScene load(const std::string& path, int width, int height, const mlt::EnvSpec& env) {
    mlt::LoadOptions lo;
    lo.width = width;
    lo.height = height;
    LoadedScene ls{mlt::load_gltf(path, lo), {}};
    // A file with no lights: the uniform white sky of radiance 1 the analytic answers assume, not the
    // CLI's studio light (its own tests: EnvCli).
    mlt::EnvSpec white;
    white.has_color = true;
    mlt::light_scene(ls.scene, env.any() || !ls.scene.lights.empty() ? env : white);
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

double mean_value(const std::vector<float>& v) {
    double sum = 0;
    for (float x : v) sum += x;
    return v.empty() ? 0.0 : sum / v.size();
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
    std::string out = mlt_test::tmp_path(name), tmp = unique_tmp(out);
    // Tests in other processes may ask for the same furnace at once: each writes its own file and
    // renames it over the shared name (atomic), so none reads a half-written one.
    std::string cmd = "python3 " + std::string(MLT_SOURCE_DIR) + "/tools/make_scenes.py --furnace-albedo " +
                      std::to_string(albedo) + " --furnace-emission " + std::to_string(emission) + " --furnace-scale " +
                      std::to_string(scale) + " --furnace-offset " + std::to_string(offset) + " --out " + tmp +
                      " > /dev/null";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
    std::filesystem::rename(tmp, out);
    return out;
}

std::string unique_tmp(const std::string& path) {
    static int calls = 0;
    size_t slash = path.rfind('/'), dot = path.rfind('.');
    std::string tag = ".tmp" + std::to_string(::getpid()) + "_" + std::to_string(calls++);
    if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return path + tag;
    return path.substr(0, dot) + tag + path.substr(dot);
}

void write_image_shared(const std::string& path, int w, int h, const std::vector<float>& rgb) {
    std::string tmp = unique_tmp(path);
    mlt::write_image(tmp, w, h, rgb);
    std::filesystem::rename(tmp, path);
}

void check_furnace(const std::string& path, double expected, int spp, int max_depth, const std::string& integrator,
                   double max_rel_sd, const mlt::RenderSettings& base, double precision, int res) {
    SCOPED_TRACE(integrator + " " + path);
    auto ls = load(path, res, res, base.env);
    mlt::RenderSettings st = base;
    st.integrator = integrator;
    st.spp = spp;
    st.max_depth = max_depth;
    mlt::RenderStats rs;
    auto img = render_image(ls, st, &rs);
    ASSERT_TRUE(all_finite(img));
    double mean = mean_value(img), var = 0, worst = 0;
    size_t n = img.size();
    for (float v : img) { var += (v - mean) * (v - mean); worst = std::max(worst, std::fabs(v - expected)); }
    double sd = std::sqrt(var / (n - 1));
    // Truncation at max_depth leaves rho^(D+1) of the answer: below 1e-6 here.
    std::printf("[%s furnace %s] expected %.4f, mean %.5f, pixel sd %.4f, worst pixel error %.4f\n", integrator.c_str(),
                path.substr(path.rfind('/') + 1).c_str(), expected, mean, sd, worst);
    // The image mean is an average of n/3 independent pixels: 5 standard errors.
    double tol = 5.0 * sd / std::sqrt(n / 3.0) + 1e-4 * expected;
    // Measured for PMC: 2.004, 1.995, 1.996 with 117k chains at 8192 spp; ~2.03
    // with ~3.5k chains at 256 spp.
    tol += pmc_mean_tolerance(rs, expected) + precision;
    EXPECT_NEAR(mean, expected, tol);
    // Each pixel within 6 pixel standard deviations (pt), and the spread itself small.
    // Chains splat in correlated runs, so their pixel errors are heavier-tailed
    // than a path tracer's: 8 deviations for them.
    EXPECT_LT(worst, (integrator == "pt" ? 6.0 : 8.0) * sd + 1e-4 * expected);
    // Chains revisit pixels in correlated runs, so their pixel spread is larger
    // than the path tracer's at equal samples; bound it loosely for them.
    if (max_rel_sd <= 0) max_rel_sd = integrator == "pt" ? 0.1 : 0.3;
    EXPECT_LT(sd, max_rel_sd * expected) << "much noisier than expected at this budget";
}


double chi2_pvalue(double x, int k) {
    double z = (std::cbrt(x / k) - (1.0 - 2.0 / (9.0 * k))) / std::sqrt(2.0 / (9.0 * k));
    return 0.5 * std::erfc(z / std::sqrt(2.0));
}

double pmc_mean_tolerance(const mlt::RenderStats& rs, double value) {
    if (rs.integrator != "pmc") return 0.0;
    auto pos = rs.extra_json.find("\"chains_started\": ");
    double chains = pos == std::string::npos ? 1.0 : std::atof(rs.extra_json.c_str() + pos + 18);
    return 5.0 * value / std::sqrt(std::max(1.0, chains));
}

std::string run_mlt(const std::string& args, int* rc, const std::string& env) {
    ensure_tmp_dir();
    static int calls = 0;
    std::string out = tmp_path("run_mlt_" + std::to_string(::getpid()) + "_" + std::to_string(calls++) + ".txt");
    std::string cmd = env + " MLT_CACHE_DIR=" + MLT_BINARY_DIR + "/cl-cache POCL_CACHE_DIR=" + MLT_BINARY_DIR +
                      "/pocl-cache timeout 300 " + MLT_BINARY_DIR + "/mlt " + args + " > " + out + " 2>&1";
    *rc = std::system(cmd.c_str());
    std::ifstream f(out);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
}

int error_lines(const std::string& out) {
    int n = 0;
    std::istringstream in(out);
    for (std::string line; std::getline(in, line);) n += line.rfind("mlt: ", 0) == 0;
    return n;
}

}  // namespace mlt_test
