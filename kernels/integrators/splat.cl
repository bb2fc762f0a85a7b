/* splat.cl: accumulate the splat records into the film with the pixel filter.
 * reads: records; writes: film (atomic adds of rgb * scale; each chain's into its half, chains.cl). */
#include "film.h"

static inline void splat_record(__global float* film, const __global SceneInfo* info, const SplatRecord* r, float scale) {
    if (r->rgb.x > 0.0f || r->rgb.y > 0.0f || r->rgb.z > 0.0f) film_splat(film, info, r->fx, r->fy, r->rgb.xyz * scale);
}

__kernel void splat(const __global SceneInfo* info, const __global SplatRecord* records, int n, float scale,
                    __global float* film) {
    int i = get_global_id(0);
    if (i >= n) return;
    SplatRecord r = records[i];
    splat_record(film + FILM_HALF(info, i >> 1), info, &r, scale);  /* records 2c, 2c + 1 are chain c's */
}
