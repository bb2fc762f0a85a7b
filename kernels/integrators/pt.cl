/* pt.cl: one path-tracing pass, one work item per pixel (sampler: SAMPLER_PT or SAMPLER_SOBOL);
 * samples first_sample .. + spp - 1 of stream `stream` (the host's two half-images: independent
 * numbers and independent Sobol' scrambles, so the halves are independent estimates).
 * reads: scene buffers; writes: film (adds spp filtered samples per pixel), ray_count (rays cast;
 * with PT_MNEE also [1] MNEE connections tried, [2] found). */
#include "path.h"
#include "film.h"

__kernel void pt(SCENE_PARAMS, __global float* film, __global uint* ray_count, uint seed, int sampler,
                 uint stream, uint first_sample, uint spp) {
    int pix = get_global_id(0);
    Scene s = make_scene(SCENE_ARGS);
    int w = info->camera.width, h = info->camera.height;
    if (pix >= w * h) return;
    int px = pix % w, py = pix / w;
    float3 sum = (float3)(0.0f);
    uint rays[3] = {0u, 0u, 0u};  /* trace_path's counters (path.h) */
    for (uint k = 0; k < spp; ++k) {
        Sampler smp = sampler_pixel(seed, stream, (uint)pix, first_sample + k, sampler);
        float fx = (float)px + sampler_get(&smp, 0), fy = (float)py + sampler_get(&smp, 1);
        float3 c = trace_path(&s, &smp, fx, fy, rays);
        if (!(c.x >= 0.0f && c.y >= 0.0f && c.z >= 0.0f) || !isfinite(c.x + c.y + c.z)) continue;
        if (info->filter_radius <= 0.5f) sum += c;
        else film_splat(film, info, fx, fy, c);
    }
    atomic_add(ray_count, rays[0]);
#ifdef PT_MNEE
    atomic_add(ray_count + 1, rays[1]);
    atomic_add(ray_count + 2, rays[2]);
#endif
    if (info->filter_radius <= 0.5f) {
        film[3 * pix] += sum.x;
        film[3 * pix + 1] += sum.y;
        film[3 * pix + 2] += sum.z;
    }
}
