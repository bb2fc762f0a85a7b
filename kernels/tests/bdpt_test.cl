/* bdpt_test.cl: one bidirectional strategy alone, for the strategy tests
 * (tests/bdpt_test.cpp). Work item = pixel; each of spp samples evaluates
 * strategy (s, t) (mis: weighted, else unweighted) or, with s < 0, every
 * strategy of depth t summed with their weights; camera strategies add at
 * the pixel's film position, t = 1 splats where it lands.
 * reads: scene; writes: film, ray_count. */
#include "integrators/bdpt.h"

__kernel void bd_strategy_image(SCENE_PARAMS, __global float* film, __global uint* ray_count, uint seed, int s, int t,
                                int mis, uint first, uint spp) {
    int pix = get_global_id(0);
    Scene sc = make_scene(SCENE_ARGS);
    int w = info->camera.width, h = info->camera.height;
    if (pix >= w * h) return;
    uint rays = 0;
    for (uint k = 0; k < spp; ++k) {
        Sampler smp = sampler_pt(seed, 0x73747274u, (uint)pix, first + k);
        float px = (float)(pix % w) + sampler_get(&smp, 0), py = (float)(pix / w) + sampler_get(&smp, 1);
        int lo = s, hi = s;
        int tt = t;
        if (s < 0) { lo = 0; hi = t + 1; }  /* t is the depth: s + t' = depth + 2 */
        for (int ss = lo; ss <= hi; ++ss) {
            if (s < 0) {
                tt = t + 2 - ss;
                if (t == 0 && ss != 0) continue;  /* depth 0: s = 0 only */
            }
            float fx = px, fy = py;
            float3 c = bd_strategy(&sc, &smp, ss, tt, mis, &fx, &fy, &rays);
            if (bd_nonzero(c) && isfinite(c.x + c.y + c.z)) film_splat(film, info, fx, fy, c);
        }
    }
    atomic_add(ray_count, rays);
}
