/* bdpt.cl: one bidirectional sample per work item (bdpt.h): a light subpath
 * kept in global memory (max_depth LightVertex slots per work item), then the
 * camera subpath through pixel first_pixel + id connecting to it.
 * reads: scene; writes: film (camera estimates at their film position, light
 * tracing splats anywhere, both atomically), lverts (scratch), ray_count. */
#include "bdpt.h"

__kernel void bdpt(SCENE_PARAMS, __global float* film, __global LightVertex* lverts, __global uint* ray_count,
                   uint seed, uint first_pixel, uint count, uint sample) {
    uint id = get_global_id(0);
    if (id >= count) return;
    Scene s = make_scene(SCENE_ARGS);
    int w = info->camera.width;
    uint pix = first_pixel + id;
    uint rays = 0;
    Sampler smp = sampler_pt(seed, 0x62647074u, pix, sample);
    __global LightVertex* lv = lverts + (size_t)id * (size_t)max(1, info->max_depth);
    int nl = bd_light_walk(&s, &smp, lv, film, &rays);
    float fx = (float)(pix % (uint)w) + sampler_get(&smp, 0), fy = (float)(pix / (uint)w) + sampler_get(&smp, 1);
    float3 c = bd_camera_walk(&s, &smp, fx, fy, lv, nl, &rays);
    if (bd_nonzero(c)) film_splat(film, info, fx, fy, c);
    atomic_add(ray_count, rays);
}
