// environment.cpp: the environment light (kernels/shared/env.h): a uniform
// colour or an equirectangular map read through OpenImageIO, with the
// piecewise-constant distribution its sampling uses.
#include <cmath>

#include "environment.h"
#include "error.h"
#include "film.h"

namespace mlt {

static double lum3(const float* c) { return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]; }

std::vector<float> env_distribution(const std::vector<float>& rgb, int w, int h, double* mean_luminance) {
    std::vector<float> data(env_data_size(w, h));
    std::copy(rgb.begin(), rgb.end(), data.begin());
    // f(x, y) = luminance x sin(theta at the row's centre): the map's density
    // per unit (u, v) turned into one per unit solid angle (pbrt-v3 §14.2.4).
    std::vector<double> row_sum(h, 0.0);
    double total = 0, weight = 0;
    for (int y = 0; y < h; ++y) {
        double st = std::sin(M_PI * (y + 0.5) / h);
        float* c = &data[env_conditional_offset(w, h, y)];
        double acc = 0;
        std::vector<double> cum(w + 1, 0.0);
        for (int x = 0; x < w; ++x) {
            double f = lum3(&rgb[3 * ((size_t)y * w + x)]) * st;
            acc += f;
            cum[x + 1] = acc;
        }
        row_sum[y] = acc;
        total += acc;
        weight += st * w;
        // An all-black row gets a uniform conditional (never picked: its marginal mass is 0).
        for (int x = 0; x <= w; ++x) c[x] = acc > 0 ? (float)(cum[x] / acc) : (float)x / w;
        c[w] = 1.0f;
    }
    if (!(total > 0)) return {};
    float* m = &data[env_marginal_offset(w, h)];
    double acc = 0;
    m[0] = 0;
    for (int y = 0; y < h; ++y) {
        acc += row_sum[y];
        m[y + 1] = (float)(acc / total);
    }
    m[h] = 1.0f;
    *mean_luminance = total / weight;
    return data;
}

void add_environment(Scene& s, const EnvSpec& e) {
    Light l{};
    l.type = LIGHT_ENV;
    double rot = e.rotate_deg * M_PI / 180.0;
    l.p0 = make_float4((float)std::cos(rot), (float)std::sin(rot), 0, 0);
    float c[3] = {1, 1, 1};
    if (e.has_color)
        for (int k = 0; k < 3; ++k) c[k] = e.color[k];
    for (int k = 0; k < 3; ++k)
        if (!std::isfinite(c[k]) || c[k] < 0) throw InputError("--env-color: expected three finite, non-negative numbers");
    if (!std::isfinite(e.intensity) || e.intensity < 0) throw InputError("--env-intensity: expected a finite, non-negative number");
    l.radiance = make_float4(c[0] * e.intensity, c[1] * e.intensity, c[2] * e.intensity, 0);
    double mean = 1;
    s.env.clear();
    if (!e.file.empty()) {
        int w = 0, h = 0;
        std::vector<float> rgb = read_image(e.file, &w, &h);
        if (w < 1 || h < 1) throw InputError(e.file + ": the environment map is empty");
        for (float& v : rgb) {
            if (std::isnan(v) || std::isinf(v)) throw InputError(e.file + ": the environment map has non-finite texels");
            v = std::max(v, 0.0f);
        }
        s.env = env_distribution(rgb, w, h, &mean);
        if (s.env.empty()) throw InputError(e.file + ": the environment map is black everywhere");
        l.env_width = w;
        l.env_height = h;
    }
    l.p1 = make_float4((float)mean, 0, 0, 0);
    // At most one environment, always the last light (env.h, scene_env).
    std::vector<Light> keep;
    for (const Light& x : s.lights)
        if (x.type != LIGHT_ENV) keep.push_back(x);
    keep.push_back(l);
    s.lights = keep;
    finalize_lights(s);
}

void light_scene(Scene& s, const EnvSpec& e) {
    if (e.any()) {
        add_environment(s, e);
        return;
    }
    if (!s.lights.empty()) return;
    add_environment(s, EnvSpec{});
    s.warnings.push_back(s.source + ": the scene has no lights; lit by a uniform white environment of radiance 1 "
                         "(--env FILE or --env-color R,G,B to choose another)");
}

}  // namespace mlt
