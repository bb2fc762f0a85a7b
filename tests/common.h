// common.h: shared fixtures for the test binary: one OpenCL device per process
// (programs are built once and cached on disk), scene paths, image statistics.
#pragma once
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "bvh.h"
#include "device.h"
#include "environment.h"
#include "film.h"
#include "render.h"
#include "scene.h"

namespace mlt_test {

inline std::string scene_path(const std::string& name) { return std::string(MLT_SOURCE_DIR) + "/scenes/" + name; }
inline std::string tmp_path(const std::string& name) { return std::string(MLT_BINARY_DIR) + "/test-tmp/" + name; }
void ensure_tmp_dir();

// The first OpenCL device (PoCL in CI), created once per process.
mlt::Device& device();

// Loads a scene, lights it (light_scene with `env`; a file with no lights and
// no `env` gets the uniform white sky of radiance 1, not the CLI's studio
// light) and builds its BVH at a given resolution.
struct LoadedScene {
    mlt::Scene scene;
    mlt::FlatBvh bvh;
};
LoadedScene load(const std::string& path, int width, int height, const mlt::EnvSpec& env = mlt::EnvSpec());

// Renders with the given settings on device() and returns the linear image.
std::vector<float> render_image(const LoadedScene& s, mlt::RenderSettings st, mlt::RenderStats* stats = nullptr);

// Mean of (x - r)^2 / (r^2 + 0.01) over pixels and channels (DESIGN.md relMSE).
double rel_mse(const std::vector<float>& x, const std::vector<float>& r);
double mean_luminance(const std::vector<float>& rgb);
// Mean of every value (pixels and channels; 0 if empty): a grey image's level.
double mean_value(const std::vector<float>& v);
bool all_finite(const std::vector<float>& v);
// Upper tail of chi-square with k degrees of freedom (Wilson-Hilferty approximation).
double chi2_pvalue(double x, int k);

// Runs the built `mlt` with `args` (caches in the build folder, a 300 s
// timeout); returns stdout and stderr together and sets *rc to the exit status.
std::string run_mlt(const std::string& args, int* rc, const std::string& env = "");
// Lines of `out` that start with "mlt: " (one-line errors; "pssmlt: ..." is not one).
int error_lines(const std::string& out);

// PMC-ERPT's image mean carries the energy-quantum rounding noise, common to all
// pixels: about value / sqrt(chains started). Returns 5 of those (0 if not pmc).
double pmc_mean_tolerance(const mlt::RenderStats& rs, double value);

// `path` with a tag unique to this process and call before its extension.
std::string unique_tmp(const std::string& path);
// write_image to a file that other test processes may write at the same time
// (the same content): written under unique_tmp(path), then renamed over path.
void write_image_shared(const std::string& path, int w, int h, const std::vector<float>& rgb);

// A furnace variant from tools/make_scenes.py (cube of half-size `scale` centred at `offset`).
std::string furnace_scene(double albedo, double emission, double scale = 1.0, double offset = 0.0);
// Renders a furnace at res x res (24) and checks the image mean against `expected` (5
// standard errors) and every pixel against 6 pixel standard deviations.
// max_rel_sd bounds the pixel spread (default: 0.1 of the answer for pt, 0.3 for chains);
// other settings come from base.
// precision: an allowance added to the mean's tolerance (a scene far from the origin).
void check_furnace(const std::string& path, double expected, int spp, int max_depth, const std::string& integrator,
                   double max_rel_sd = 0, const mlt::RenderSettings& base = mlt::RenderSettings(), double precision = 0,
                   int res = 24);

}  // namespace mlt_test
