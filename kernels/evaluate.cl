/* evaluate.cl: C(u'), F(u') of every chain's proposal with the shared path generator.
 * reads: scene, u_prop; writes: proposals, ray_count. */
#include "path.h"
#include "chain_common.h"

__kernel void evaluate(SCENE_PARAMS, const __global float* u_prop, int dims, __global Proposal* proposals, int n,
                       __global uint* ray_count) {
    __local uint scratch;
    int i = get_global_id(0);
    uint rays = 0;
    if (i < n) {
        Scene s = make_scene(SCENE_ARGS);
        Sampler smp;
        smp.u = u_prop + (size_t)i * dims;
        float fx = smp.u[0] * (float)info->camera.width, fy = smp.u[1] * (float)info->camera.height;
        float3 c = trace_path(&s, &smp, fx, fy, &rays);
        float f = luminance(c);
        Proposal p;
        p.contrib = (float4)(c, f);
        p.fx = fx;
        p.fy = fy;
        p.rays = rays;
        p.pad0 = 0;
        proposals[i] = p;
    }
    group_add_uint(&scratch, rays, ray_count);
}
