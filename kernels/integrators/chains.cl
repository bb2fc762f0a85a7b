/* chains.cl: the Markov-chain program (PSSMLT and PMC; MMLT with -DMMLT), one stage per file, and chain_steps,
 * which runs the four stages back to back for `steps` mutations in one launch
 * (the same stage functions; it saves three launches and the records buffer
 * per step, which dominate on CPU devices with small populations).
 * chain_steps reads: scene, params, rows, chains; writes: rows, chains, film, stats, ray_count.
 * The film is two images, the even chains' and the odd chains' (FILM_HALF: the host's error estimate
 * from two independent halves). */
#include "seed.cl"
#include "mutate.cl"
#include "evaluate.cl"
#include "accept.cl"
#include "splat.cl"

#ifdef MMLT
/* MMLT: chains splat with their depth's weight b_d / (chains at depth d), and
 * every large step's F adds to its depth's estimate of b_d (depth_f, depth_n;
 * a large step is a uniform sample). The max depth + 1 depths are a run-time
 * count, so one program serves every --max-depth: a work-group sums into
 * local arrays the host sizes (nloc = depths), or, where they would not fit
 * the device's local memory (nloc = 0), straight into the global sums.
 * depth_weight is [half][depth] (ndepths each): the even and the odd chains each
 * weigh a depth so that their half-image is the same image (pssmlt.cpp). */
#define CHAIN_EXTRA_PARAMS , const __global float *depth_weight, __global float *depth_f, __global uint *depth_n, \
    __local float *lf, __local uint *ln, int nloc, int ndepths
#else
#define CHAIN_EXTRA_PARAMS
#endif

__kernel void chain_steps(SCENE_PARAMS, const __global MutationParams* params, ROWS_PARAMS,
                          __global ChainState* chains, __global KindStats* stats, __global float* film,
                          __global uint* ray_count, int n, int steps, float scale CHAIN_EXTRA_PARAMS) {
    __local LocalStats ls;
    __local uint scratch;
    int i = get_global_id(0);
    local_stats_clear(&ls);
#ifdef MMLT
    for (int d = get_local_id(0); d < nloc; d += (int)get_local_size(0)) { lf[d] = 0.0f; ln[d] = 0u; }
#endif
    barrier(CLK_LOCAL_MEM_FENCE);
    uint rays = 0;
    if (i < n) {
        Scene s = make_scene(SCENE_ARGS);
        ChainRows rows = ROWS_ARGS;
        ChainState st = chains[i];
        __global float* my_film = film + FILM_HALF(info, i);  /* this chain's half */
        float sc = scale;
#ifdef MMLT
        sc *= depth_weight[st.depth + (i & 1) * ndepths];
#endif
        for (int k = 0; k < steps; ++k) {
            st.kind = mutate_chain(params, (uint)i, st.iter);
            Proposal p = evaluate_chain(&s, params, &st, rows, (uint)i, &rays);
#ifdef MMLT
            if (st.kind == KIND_LARGE) {
                float fp = p.contrib.w;
                int ok = fp > 0.0f && isfinite(fp);
                if (nloc > 0) {
                    if (ok) local_add_float(&lf[st.depth], fp);
                    atomic_inc(&ln[st.depth]);
                } else {
                    if (ok) atomic_add_float(&depth_f[st.depth], fp);
                    atomic_inc(&depth_n[st.depth]);
                }
            }
#endif
            SplatRecord rp, rc;
            accept_chain(params, &st, &p, rows, (uint)i, &rp, &rc, &ls);
            splat_record(my_film, info, &rp, sc);
            splat_record(my_film, info, &rc, sc);
        }
        chains[i] = st;
    }
    barrier(CLK_LOCAL_MEM_FENCE);
    local_stats_flush(&ls, stats);
#ifdef MMLT
    for (int d = get_local_id(0); d < nloc; d += (int)get_local_size(0)) {
        if (ln[d]) atomic_add(&depth_n[d], ln[d]);
        if (lf[d] > 0.0f) atomic_add_float(&depth_f[d], lf[d]);
    }
#endif
    group_add_uint(&scratch, rays, ray_count);
}
