/* accept.cl: Metropolis-Hastings acceptance with expected-value splat records
 * (Veach 1997, section 11.3): the proposal gets weight a, the current state 1 - a,
 * each as C/F. A rejected proposal's coordinates are restored from the values
 * evaluate.cl kept. reads: params, chains, proposals, rows;
 * writes: chains, rows (restored), records, stats. */
#include "chain_common.h"
#include "film.h"

/* Decides chain `chain`'s pending proposal; fills the two splat records and
 * the step's statistics. Returns 1 if accepted. */
static inline int accept_chain(const __global MutationParams* p, ChainState* st, const Proposal* pr, ChainRows rows,
                               uint chain, SplatRecord* rp, SplatRecord* rc, __local LocalStats* ls) {
    float f = st->contrib.w, fp = pr->contrib.w;
    int fp_ok = fp > 0.0f && isfinite(fp) && isfinite(pr->contrib.x + pr->contrib.y + pr->contrib.z);
    float a = mh_acceptance(f, fp_ok ? fp : 0.0f);
    rp->rgb = fp_ok ? (float4)(pr->contrib.xyz * (a / fp), 0.0f) : (float4)(0.0f);
    rp->fx = pr->fx; rp->fy = pr->fy; rp->pad0 = rp->pad1 = 0;
    rc->rgb = f > 0.0f ? (float4)(st->contrib.xyz * ((1.0f - a) / f), 0.0f) : (float4)(0.0f);
    rc->fx = st->fx; rc->fy = st->fy; rc->pad0 = rc->pad1 = 0;
    float j2 = film_jump2(pr->fx, pr->fy, st->fx, st->fy, (float)p->width, (float)p->height);
    int accepted = rng_u01(p->key0, p->key1, chain, st->iter, DIM_ACCEPT, RNG_CHAIN) < a;
    int large = st->kind == KIND_LARGE;
    ulong clock[2] = {chain_clock(st, 0), chain_clock(st, 1)};
    if (accepted) {
        for (int c = 0; c < 2; ++c) {
            ulong now = clock_after(clock[c], large, large ? 0u : (c ? p->cam_var_units : p->var_units)[st->kind]);
            set_chain_clock(st, c, now);
            if (large) set_chain_large_clock(st, c, now);
        }
        st->contrib = fp_ok ? pr->contrib : (float4)(0.0f);
        st->fx = pr->fx;
        st->fy = pr->fy;
        st->accepted++;
        st->run = 0u;
    } else {
        /* Coordinates written in this step carry a stamp past their clock. */
        for (int d = 0; d < pr->n_read; ++d) {
            size_t at = (size_t)d * (uint)p->stride + chain;
            if (rows.stamp[at] > clock[d < CAMERA_DIMS]) {
                rows.u[at] = rows.bu[at];
                rows.stamp[at] = rows.bstamp[at];
            }
        }
        st->rejected++;
        st->run++;
        st->longest_run = max(st->longest_run, st->run);
    }
    st->iter++;
    local_stats_add(ls, st->kind, accepted, fp_ok, a, j2, p->jump_cap2, fp);
    return accepted;
}

__kernel void accept(const __global MutationParams* params, ROWS_PARAMS, __global ChainState* chains,
                     const __global Proposal* proposals, __global SplatRecord* records, __global KindStats* stats, int n) {
    __local LocalStats ls;
    int i = get_global_id(0);
    local_stats_clear(&ls);
    barrier(CLK_LOCAL_MEM_FENCE);
    if (i < n) {
        ChainState st = chains[i];
        Proposal p = proposals[i];
        SplatRecord rp, rc;
        accept_chain(params, &st, &p, ROWS_ARGS, (uint)i, &rp, &rc, &ls);
        records[2 * i] = rp;
        records[2 * i + 1] = rc;
        chains[i] = st;
    }
    barrier(CLK_LOCAL_MEM_FENCE);
    local_stats_flush(&ls, stats);
}
