// environment.cpp: the environment light (kernels/shared/env.h): a uniform
// colour or an equirectangular map read through OpenImageIO, with the
// piecewise-constant distribution its sampling uses.
#include <algorithm>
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
    if (!e.file.empty() || !e.map.empty()) {
        int w = e.map_w, h = e.map_h;
        std::vector<float> rgb = e.map.empty() ? read_image(e.file, &w, &h) : e.map;
        if (w < 1 || h < 1 || rgb.size() != (size_t)w * h * 3) throw InputError(e.file + ": the environment map is empty");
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

EnvSpec studio_sky() {
    // 64 x 32 texels, rows from the zenith (v = 0) to the nadir: the sky from (0.20, 0.23, 0.28) at the
    // zenith to (0.36, 0.37, 0.38) at the horizon, the ground 0.10 (slightly warm) below it.
    EnvSpec e;
    e.map_w = 64;
    e.map_h = 32;
    e.map.resize((size_t)e.map_w * e.map_h * 3);
    const float zenith[3] = {0.20f, 0.23f, 0.28f}, horizon[3] = {0.36f, 0.37f, 0.38f}, ground[3] = {0.11f, 0.10f, 0.09f};
    for (int y = 0; y < e.map_h; ++y) {
        const float v = (y + 0.5f) / e.map_h;  // theta / pi
        const float t = std::min(1.0f, v * 2.0f);  // 0 at the zenith, 1 at the horizon
        for (int x = 0; x < e.map_w; ++x)
            for (int c = 0; c < 3; ++c)
                e.map[3 * ((size_t)y * e.map_w + x) + c] = v < 0.5f ? zenith[c] + (horizon[c] - zenith[c]) * t * t : ground[c];
    }
    return e;
}

Light studio_sun(const Camera& c) {
    // It travels from above, behind and left of the camera toward what it sees.
    const float4 f = c.forward, u = c.up, r = c.right;
    float d[3] = {0.55f * f.x - 0.65f * u.x + 0.45f * r.x, 0.55f * f.y - 0.65f * u.y + 0.45f * r.y,
                  0.55f * f.z - 0.65f * u.z + 0.45f * r.z};
    const float n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    Light l{};
    l.type = LIGHT_DIRECTIONAL;
    l.tri = -1;
    l.p0 = make_float4(d[0] / n, d[1] / n, d[2] / n, 0);
    l.radiance = make_float4(kStudioSun, kStudioSun * 0.97f, kStudioSun * 0.92f, 0);
    return l;
}

void light_scene(Scene& s, const EnvSpec& e) {
    if (e.any()) {
        add_environment(s, e);
        return;
    }
    if (!s.lights.empty()) return;
    // --env-intensity and --env-rotate (without --env or --env-color) apply to the studio light too
    Light sun = studio_sun(s.camera);
    sun.radiance = make_float4(sun.radiance.x * e.intensity, sun.radiance.y * e.intensity, sun.radiance.z * e.intensity, 0);
    s.lights.push_back(sun);
    EnvSpec sky = studio_sky();
    sky.intensity = e.intensity;
    sky.rotate_deg = e.rotate_deg;
    add_environment(s, sky);  // (recomputes the pick probabilities of both)
    s.warnings.push_back(s.source + ": the scene has no lights; lit by the default studio light: a sun over the "
                         "camera's left shoulder and a dim grey sky over a darker ground (--env-color 1,1,1 for a "
                         "uniform white sky, --env FILE for a map)");
}

}  // namespace mlt
