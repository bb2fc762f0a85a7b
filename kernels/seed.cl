/* seed.cl: bootstrap samples and chain seeding.
 * bootstrap reads: scene; writes: f_out[i] = F(u_j) for j = first + i.
 * seed_chains reads: scene, seed_index; writes: u, chains (C, F, film position, rng). */
#include "path.h"
#include "chain_common.h"

/* Sampler over a seed sample's hashed vector (stratified film dims). */
static inline float3 eval_seed(const Scene* s, uint key, uint j, uint* rays, float* fx, float* fy) {
    int w = s->info->camera.width, h = s->info->camera.height;
    *fx = seed_u(key, j, 0, w, h) * (float)w;
    *fy = seed_u(key, j, 1, w, h) * (float)h;
    Sampler smp;
    smp.u = 0;
    smp.key = key;
    smp.index = j;
    return trace_path(s, &smp, *fx, *fy, rays);
}

__kernel void bootstrap(SCENE_PARAMS, uint key, uint first, int n, __global float* f_out,
                        __global uint* ray_count) {
    __local uint scratch;
    int i = get_global_id(0);
    Scene s = make_scene(SCENE_ARGS);
    uint rays = 0;
    if (i < n) {
        float fx, fy;
        float3 c = eval_seed(&s, key, first + (uint)i, &rays, &fx, &fy);
        float f = luminance(c);
        f_out[i] = (f >= 0.0f && isfinite(f)) ? f : 0.0f;
    }
    group_add_uint(&scratch, rays, ray_count);
}

__kernel void seed_chains(SCENE_PARAMS, const __global uint* seed_index, int n, uint key, int dims, uint rng_seed,
                          __global float* u, __global ChainState* chains) {
    int i = get_global_id(0);
    if (i >= n) return;
    Scene s = make_scene(SCENE_ARGS);
    int w = info->camera.width, h = info->camera.height;
    uint j = seed_index[i];
    __global float* ui = u + (size_t)i * dims;
    for (int d = 0; d < dims; ++d) ui[d] = seed_u(key, j, d, w, h);
    Sampler smp;
    smp.u = ui;
    uint rays = 0;
    float fx = ui[0] * (float)w, fy = ui[1] * (float)h;
    float3 c = trace_path(&s, &smp, fx, fy, &rays);
    float f = luminance(c);
    if (!(f >= 0.0f) || !isfinite(f)) { f = 0.0f; c = (float3)(0.0f); }
    ChainState st;
    st.contrib = (float4)(c, f);
    st.fx = fx;
    st.fy = fy;
    st.rng = pcg_hash(rng_seed ^ pcg_hash((uint)i)) | 1u;
    st.kind = 0;
    st.accepted = st.rejected = st.run = st.longest_run = 0u;
    chains[i] = st;
}
