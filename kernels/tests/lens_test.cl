/* lens_test.cl: the path-space state of lens.h against pt's own record
 * (tests/erpt_test.cpp). Work item = pixel: one pt sample split by lens_seed;
 * the kept path's f evaluated at its own film point (lens_eval times the
 * suffix) beside the contribution the walk recorded for it.
 * writes: out[10 pixel ..]: recorded contribution (rgb), energy, evaluated f
 * (rgb), kind + 16 m (or -1 when no path was kept), the evaluated film
 * position less the recorded one (x, y). */
#include "integrators/lens.h"

__kernel void lens_check(SCENE_PARAMS, __global float* out, uint seed) {
    int pix = get_global_id(0);
    Scene s = make_scene(SCENE_ARGS);
    int w = info->camera.width, h = info->camera.height;
    if (pix >= w * h) return;
    Sampler smp = sampler_pt(seed, 0x6c636b31u, (uint)pix, 0u);
    float fx = (float)(pix % w) + sampler_get(&smp, 0), fy = (float)(pix / w) + sampler_get(&smp, 1);
    PathState x;
    float e = 0.0f;
    uint rays = 0;
    lens_seed(&s, &smp, fx, fy, &x, &e, &rays);
    float3 c = (float3)(0.0f), f = (float3)(0.0f);
    float code = -1.0f, ex = 0.0f, ey = 0.0f;
    if (e > 0.0f) {
        c = x.f.xyz;
        f = ps_eval_self(&s, &x, &ex, &ey, &rays);
        ex -= x.u.x;
        ey -= x.u.y;
        code = (float)(ps_kind(&x) + 16 * ps_m(&x));
    }
    __global float* o = out + 10 * pix;
    o[0] = c.x; o[1] = c.y; o[2] = c.z; o[3] = e;
    o[4] = f.x; o[5] = f.y; o[6] = f.z; o[7] = code; o[8] = ex; o[9] = ey;
}
