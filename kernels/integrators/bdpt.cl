/* bdpt.cl: spp bidirectional samples per work item (bdpt.h), each a light
 * subpath kept in global memory (max_depth LightVertex slots per work item,
 * reused by the next sample), then the camera subpath through pixel
 * first_pixel + id connecting to it.
 * reads: scene; writes: film (light tracing splats anywhere, atomically; the
 * camera estimates summed per work item under the box filter, else splatted
 * one by one), lverts (scratch), ray_count. Samples are of stream `stream` (pt.cl). */
#include "bdpt.h"

__kernel void bdpt(SCENE_PARAMS, __global float* film, __global LightVertex* lverts, __global uint* ray_count,
                   uint seed, int sampler, uint stream, uint first_pixel, uint count, uint first_sample, uint spp) {
    uint id = get_global_id(0);
    if (id >= count) return;
    Scene s = make_scene(SCENE_ARGS);
    int w = info->camera.width;
    uint pix = first_pixel + id;
    float px = (float)(pix % (uint)w), py = (float)(pix / (uint)w);
    int box = info->filter_radius <= 0.5f;
    uint rays[3] = {0u, 0u, 0u};  /* rays cast; with BD_MNEE the connections tried and found (mnee.h) */
    float3 sum = (float3)(0.0f);
    __global LightVertex* lv = lverts + (size_t)id * (size_t)max(1, info->max_depth);
    for (uint k = 0; k < spp; ++k) {
        Sampler smp = sampler_pixel(seed, 0x62647074u + stream, pix, first_sample + k, sampler);
        int nl = bd_light_walk(&s, &smp, lv, film, rays);
        float fx = px + sampler_get(&smp, 0), fy = py + sampler_get(&smp, 1);
        float3 c = bd_camera_walk(&s, &smp, fx, fy, lv, nl, rays);
        if (!(c.x >= 0.0f && c.y >= 0.0f && c.z >= 0.0f) || !isfinite(c.x + c.y + c.z)) continue;
        if (box) sum += c;
        else if (bd_nonzero(c)) film_splat(film, info, fx, fy, c);
    }
    if (box && bd_nonzero(sum)) film_splat(film, info, px + 0.5f, py + 0.5f, sum);
    atomic_add(ray_count, rays[0]);
#ifdef BD_MNEE
    atomic_add(ray_count + 1, rays[1]);
    atomic_add(ray_count + 2, rays[2]);
#endif
}
