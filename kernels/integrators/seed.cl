/* seed.cl: bootstrap samples and chain seeding.
 * bootstrap reads: scene; writes: f_out[i] = F of seed sample first + i of generation g (MMLT: of one depth), ray_count.
 * seed_chains reads: scene, params, seed_index, chains (clock); writes: rows (the seed's numbers), chains. */
#include "path.h"
#include "chain_common.h"
#include "film.h"
#ifdef MMLT
#include "bdpt.h"
#endif

/* MMLT: seed sample j is a path of depth j mod (max depth + 1) (pbrt-v3's bootstrap). */
static inline int seed_depth(const Scene* sc, uint j) {
#ifdef MMLT
    return (int)(j % (uint)(sc->info->max_depth + 1));
#else
    return 0;
#endif
}

/* The seed sampler of sample j: film stratified over the pixels, except for
 * MMLT, whose consecutive samples have different depths. */
static inline Sampler seed_sampler(const Scene* sc, uint k0, uint k1, uint j, uint gen) {
#ifdef MMLT
    return sampler_seed(k0, k1, j, gen, 0, 0);
#else
    return sampler_seed(k0, k1, j, gen, sc->info->camera.width, sc->info->camera.height);
#endif
}

/* The path of seed sample j of generation g; with rows in s, it is recorded as a chain's state. */
static inline float3 eval_seed(const Scene* sc, Sampler* s, int depth, uint* rays, float* fx, float* fy) {
    *fx = sampler_get(s, 0) * (float)sc->info->camera.width;
    *fy = sampler_get(s, 1) * (float)sc->info->camera.height;
#ifdef MMLT
    return mmlt_path(sc, s, depth, fx, fy, rays);
#else
    return trace_path(sc, s, *fx, *fy, rays);
#endif
}

/* Seed sample first + i, or with depth >= 0 (MMLT) the (first + i)-th sample
 * of that depth, index depth + (max depth + 1) (first + i). */
__kernel void bootstrap(SCENE_PARAMS, uint k0, uint k1, uint gen, uint first, int n, int depth, __global float* f_out,
                        __global uint* ray_count) {
    __local uint scratch;
    int i = get_global_id(0);
    Scene s = make_scene(SCENE_ARGS);
    uint rays = 0;
    if (i < n) {
        float fx, fy;
        uint j = depth < 0 ? first + (uint)i : (uint)depth + (uint)(info->max_depth + 1) * (first + (uint)i);
        Sampler smp = seed_sampler(&s, k0, k1, j, gen);
        float3 c = eval_seed(&s, &smp, seed_depth(&s, j), &rays, &fx, &fy);
        float f = luminance(c);
        f_out[i] = (f >= 0.0f && isfinite(f)) ? f : 0.0f;
    }
    group_add_uint(&scratch, rays, ray_count);
}

/* Chain i starts at seed sample seed_index[i]. Seeding acts as an accepted
 * large step: the clocks advance by one, so every number the slot held before
 * is older than the new large step and is drawn fresh when read (mutation.h);
 * the numbers the seed path read are stored as the chain's state. */
__kernel void seed_chains(SCENE_PARAMS, const __global MutationParams* params, const __global uint* seed_index, int n,
                          uint k0, uint k1, uint gen, ROWS_PARAMS, __global ChainState* chains) {
    int i = get_global_id(0);
    if (i >= n) return;
    Scene s = make_scene(SCENE_ARGS);
    ChainState st = chains[i];
    Sampler smp = seed_sampler(&s, k0, k1, seed_index[i], gen);
    st.depth = seed_depth(&s, seed_index[i]);
    smp.rows = ROWS_ARGS;
    smp.chain = (uint)i;
    smp.stride = (uint)params->stride;
    seed_chain_clocks(&st, smp.clock_new);
    uint rays = 0;
    float fx, fy;
    float3 c = eval_seed(&s, &smp, st.depth, &rays, &fx, &fy);
    float f = luminance(c);
    if (!(f >= 0.0f) || !isfinite(f)) { f = 0.0f; c = (float3)(0.0f); }
    st.contrib = (float4)(c, f);
    st.fx = fx;
    st.fy = fy;
    st.kind = 0;
    st.accepted = st.rejected = st.run = st.longest_run = 0u;
    chains[i] = st;
}
