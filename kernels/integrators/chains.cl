/* chains.cl: the Markov-chain program, one stage per file, and chain_steps,
 * which runs the four stages back to back for `steps` mutations in one launch
 * (the same stage functions; it saves three launches and the records buffer
 * per step, which dominate on CPU devices with small populations).
 * chain_steps reads: scene, params, rows, chains; writes: rows, chains, film, stats, ray_count. */
#include "seed.cl"
#include "mutate.cl"
#include "evaluate.cl"
#include "accept.cl"
#include "splat.cl"

__kernel void chain_steps(SCENE_PARAMS, const __global MutationParams* params, ROWS_PARAMS,
                          __global ChainState* chains, __global KindStats* stats, __global float* film,
                          __global uint* ray_count, int n, int steps, float scale) {
    __local LocalStats ls;
    __local uint scratch;
    int i = get_global_id(0);
    local_stats_clear(&ls);
    barrier(CLK_LOCAL_MEM_FENCE);
    uint rays = 0;
    if (i < n) {
        Scene s = make_scene(SCENE_ARGS);
        ChainRows rows = ROWS_ARGS;
        ChainState st = chains[i];
        for (int k = 0; k < steps; ++k) {
            st.kind = mutate_chain(params, (uint)i, st.iter);
            Proposal p = evaluate_chain(&s, params, &st, rows, (uint)i, &rays);
            SplatRecord rp, rc;
            accept_chain(params, &st, &p, rows, (uint)i, &rp, &rc, &ls);
            splat_record(film, info, &rp, scale);
            splat_record(film, info, &rc, scale);
        }
        chains[i] = st;
    }
    barrier(CLK_LOCAL_MEM_FENCE);
    local_stats_flush(&ls, stats);
    group_add_uint(&scratch, rays, ray_count);
}
