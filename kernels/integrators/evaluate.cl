/* evaluate.cl: C(u'), F(u') of every chain's proposal with the shared path
 * generator; the proposal's coordinates are drawn as the path reads them.
 * reads: scene, params, chains, rows; writes: rows (proposal, old values kept), proposals, ray_count. */
#include "path.h"
#include "chain_common.h"
#ifdef MMLT
#include "bdpt.h"
#endif

static inline Proposal evaluate_chain(const Scene* s, const __global MutationParams* p, const ChainState* st,
                                      ChainRows rows, uint chain, uint* rays) {
    Sampler smp = sampler_chain(p, st, rows, chain);
    float fx = sampler_get(&smp, 0) * (float)p->width, fy = sampler_get(&smp, 1) * (float)p->height;
#ifdef MMLT
    float3 c = mmlt_path(s, &smp, st->depth, &fx, &fy, rays);
#else
    float3 c = trace_path(s, &smp, fx, fy, rays);
#endif
    Proposal pr;
    pr.contrib = (float4)(c, luminance(c));
    pr.fx = fx;
    pr.fy = fy;
    pr.rays = 0u;
    pr.n_read = smp.n_read;
    return pr;
}

__kernel void evaluate(SCENE_PARAMS, const __global MutationParams* params, ROWS_PARAMS,
                       const __global ChainState* chains, __global Proposal* proposals, int n, __global uint* ray_count) {
    __local uint scratch;
    int i = get_global_id(0);
    uint rays = 0;
    if (i < n) {
        Scene s = make_scene(SCENE_ARGS);
        ChainState st = chains[i];
        Proposal p = evaluate_chain(&s, params, &st, ROWS_ARGS, (uint)i, &rays);
        p.rays = rays;
        proposals[i] = p;
    }
    group_add_uint(&scratch, rays, ray_count);
}
