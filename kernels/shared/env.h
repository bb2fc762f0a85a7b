/* env.h: the environment light, radiance arriving from infinitely far away:
 * a uniform colour or an equirectangular map, importance sampled by a 2-D
 * piecewise-constant distribution over the map's luminance x sin(theta)
 * (pbrt-v3 §13.6.7 and §14.2.4, InfiniteAreaLight). Shared by the kernels and
 * the host (its tests sample and integrate exactly this code).
 *
 * Directions: glTF's +Y is up. A map coordinate (u, v) in [0,1)^2 has
 * theta = pi v from +Y (v = 0 is the top row) and phi = 2 pi (u - 0.5) about +Y,
 * phi = 0 toward -Z (glTF's default view direction: the map's centre is in
 * front of a camera with no rotation), phi = pi/2 toward +X. --env-rotate
 * turns the map about +Y by `rot` (the Light's p0 = (cos rot, sin rot)).
 *
 * Data (one float buffer, empty for a uniform colour): w x h RGB texels, row
 * major from the top, then the marginal CDF over rows (h + 1 values, 0 .. 1),
 * then one conditional CDF per row (w + 1 values each).
 *
 * A uniform colour is sampled by the cosine about the shading frame's normal
 * n (toward the arriving path on opaque and thin surfaces): for a Lambertian
 * surface under a uniform sky NEE is then exact up to visibility. Maps ignore
 * n. Directions below n have pdf 0 there; BSDF sampling covers them (MIS). */
#ifndef MLT_ENV_H
#define MLT_ENV_H
#include "compat.h"
#include "sampling.h"
#include "types.h"
MLT_BEGIN

MLT_FN int env_marginal_offset(int w, int h) { return 3 * w * h; }
MLT_FN int env_conditional_offset(int w, int h, int row) { return 3 * w * h + (h + 1) + row * (w + 1); }
MLT_FN int env_data_size(int w, int h) { return 3 * w * h + (h + 1) + h * (w + 1); }

/* Largest i in [0, n) with cdf[i] <= x (cdf[0] = 0, cdf[n] = 1). */
MLT_FN int env_find(const MLT_GLOBAL float* cdf, int n, float x) {
    int lo = 0, hi = n - 1;
    while (lo < hi) {
        int mid = (lo + hi + 1) >> 1;
        if (cdf[mid] <= x) lo = mid; else hi = mid - 1;
    }
    return lo;
}

/* World direction from map coordinates, and back (rotation (c, s) about +Y). */
MLT_FN float3 env_direction(float u, float v, float c, float s) {
    float theta = MLT_PI * v, phi = 2.0f * MLT_PI * (u - 0.5f);
    float st = sin(theta);
    float x = st * sin(phi), z = -st * cos(phi);
    return make_float3(c * x + s * z, cos(theta), -s * x + c * z);
}
MLT_FN float2 env_coords(float3 d, float c, float s) {
    float x = c * d.x - s * d.z, z = s * d.x + c * d.z;
    float u = 0.5f + atan2(x, -z) * (0.5f * MLT_INV_PI);
    float v = acos(clamp(d.y, -1.0f, 1.0f)) * MLT_INV_PI;
    u = u - floor(u);
    return make_float2(u >= 1.0f ? 0.0f : u, fmin(v, ONE_MINUS_EPS));
}

/* Radiance arriving along -d (d points from the scene toward the sky). */
MLT_FN float3 env_radiance(const MLT_GLOBAL Light* l, const MLT_GLOBAL float* data, float3 d) {
    float3 scale = make_float3(l->radiance.x, l->radiance.y, l->radiance.z);
    int w = l->env_width, h = l->env_height;
    if (w == 0) return scale;
    float2 uv = env_coords(d, l->p0.x, l->p0.y);
    int x = (int)(uv.x * (float)w), y = (int)(uv.y * (float)h);
    x = x < w ? x : w - 1;
    y = y < h ? y : h - 1;
    const MLT_GLOBAL float* t = data + 3 * (y * w + x);
    return scale * make_float3(t[0], t[1], t[2]);
}

/* Solid-angle density with which env_sample picks direction d at a point of normal n. */
MLT_FN float env_pdf(const MLT_GLOBAL Light* l, const MLT_GLOBAL float* data, float3 d, float3 n) {
    int w = l->env_width, h = l->env_height;
    if (w == 0) return fmax(dot(d, n), 0.0f) * MLT_INV_PI;
    float2 uv = env_coords(d, l->p0.x, l->p0.y);
    int x = (int)(uv.x * (float)w), y = (int)(uv.y * (float)h);
    x = x < w ? x : w - 1;
    y = y < h ? y : h - 1;
    const MLT_GLOBAL float* m = data + env_marginal_offset(w, h);
    const MLT_GLOBAL float* c = data + env_conditional_offset(w, h, y);
    float st = sin(MLT_PI * uv.y);
    if (!(st > 0.0f)) return 0.0f;
    float p_uv = (m[y + 1] - m[y]) * (float)h * (c[x + 1] - c[x]) * (float)w;
    return p_uv / (2.0f * MLT_PI * MLT_PI * st);
}

/* Samples a direction at a point of normal n; returns its solid-angle pdf (0: no sample). */
MLT_FN float env_sample(const MLT_GLOBAL Light* l, const MLT_GLOBAL float* data, float3 n, float u1, float u2, float3* d) {
    int w = l->env_width, h = l->env_height;
    if (w == 0) {
        float3 t, b;
        make_frame(n, &t, &b);
        float3 c = sample_cosine_hemisphere(u1, u2);
        *d = from_local(c, t, b, n);
        return c.z * MLT_INV_PI;
    }
    const MLT_GLOBAL float* m = data + env_marginal_offset(w, h);
    int y = env_find(m, h, u2);
    float pm = m[y + 1] - m[y];
    if (!(pm > 0.0f)) return 0.0f;
    float dv = clamp((u2 - m[y]) / pm, 0.0f, ONE_MINUS_EPS);
    const MLT_GLOBAL float* c = data + env_conditional_offset(w, h, y);
    int x = env_find(c, w, u1);
    float pc = c[x + 1] - c[x];
    if (!(pc > 0.0f)) return 0.0f;
    float du = clamp((u1 - c[x]) / pc, 0.0f, ONE_MINUS_EPS);
    float u = ((float)x + du) / (float)w, v = ((float)y + dv) / (float)h;
    float st = sin(MLT_PI * v);
    if (!(st > 0.0f)) return 0.0f;
    *d = env_direction(u, v, l->p0.x, l->p0.y);
    return pm * (float)h * pc * (float)w / (2.0f * MLT_PI * MLT_PI * st);
}

MLT_END
#endif
