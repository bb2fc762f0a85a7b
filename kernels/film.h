/* film.h: splatting radiance into the film with the pixel filter. The film is
 * W*H*3 floats holding sum(h(p - c_j) * C); the host divides by the sample count
 * (the filter integrates to one, so PT and the Markov chains share the estimator). */
#ifndef MLT_FILM_H
#define MLT_FILM_H
#include "shared/types.h"

static inline void atomic_add_float(volatile __global float* p, float v) {
    volatile __global uint* q = (volatile __global uint*)p;
    uint old = *q, assumed;
    do {
        assumed = old;
        old = atomic_cmpxchg(q, assumed, as_uint(as_float(assumed) + v));
    } while (old != assumed);
}

/* Where chain c's half of a two-image film starts (chains.cl): the even chains' image, then the odd's. */
#define FILM_HALF(info, c) ((size_t)((c) & 1) * 3 * (size_t)(info)->camera.width * (size_t)(info)->camera.height)

static inline float filter_1d(const __global SceneInfo* info, float x) {
    float r = info->filter_radius;
    return fmax(0.0f, exp(-info->filter_alpha * x * x) - exp(-info->filter_alpha * r * r));
}

/* Adds c at continuous film position (fx, fy), atomically. */
static inline void film_splat(__global float* film, const __global SceneInfo* info, float fx, float fy, float3 c) {
    int w = info->camera.width, h = info->camera.height;
    if (!(c.x >= 0.0f && c.y >= 0.0f && c.z >= 0.0f) || !isfinite(c.x + c.y + c.z)) return;
    float r = info->filter_radius;
    if (r <= 0.5f) {
        int x = clamp((int)fx, 0, w - 1), y = clamp((int)fy, 0, h - 1);
        int i = 3 * (y * w + x);
        atomic_add_float(film + i, c.x);
        atomic_add_float(film + i + 1, c.y);
        atomic_add_float(film + i + 2, c.z);
        return;
    }
    int x0 = max(0, (int)ceil(fx - 0.5f - r)), x1 = min(w - 1, (int)floor(fx - 0.5f + r));
    int y0 = max(0, (int)ceil(fy - 0.5f - r)), y1 = min(h - 1, (int)floor(fy - 0.5f + r));
    for (int y = y0; y <= y1; ++y) {
        float wy = filter_1d(info, (float)y + 0.5f - fy);
        for (int x = x0; x <= x1; ++x) {
            float wgt = wy * filter_1d(info, (float)x + 0.5f - fx) * info->filter_norm;
            if (wgt <= 0.0f) continue;
            int i = 3 * (y * w + x);
            atomic_add_float(film + i, c.x * wgt);
            atomic_add_float(film + i + 1, c.y * wgt);
            atomic_add_float(film + i + 2, c.z * wgt);
        }
    }
}
#endif
