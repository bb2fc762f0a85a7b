/* chain_common.h: helpers shared by the chain stages. */
#ifndef MLT_CHAIN_COMMON_H
#define MLT_CHAIN_COMMON_H
#include "film.h"
#include "sampler.h"
#include "shared/mutation.h"
#include "shared/sampling.h"
#include "shared/types.h"

/* A population's sample rows as kernel parameters (sampler.h ChainRows). */
#define ROWS_PARAMS __global float *rows_u, __global ulong *rows_stamp, __global float *rows_bu, __global ulong *rows_bstamp
static inline ChainRows make_rows(__global float* u, __global ulong* stamp, __global float* bu, __global ulong* bstamp) {
    ChainRows r;
    r.u = u; r.stamp = stamp; r.bu = bu; r.bstamp = bstamp;
    return r;
}
#define ROWS_ARGS make_rows(rows_u, rows_stamp, rows_bu, rows_bstamp)

/* Work-group sum of a uint into *global_sum with one global atomic per group. */
static inline void group_add_uint(volatile __local uint* scratch, uint v, volatile __global uint* global_sum) {
    if (get_local_id(0) == 0) *scratch = 0u;
    barrier(CLK_LOCAL_MEM_FENCE);
    if (v) atomic_add(scratch, v);
    barrier(CLK_LOCAL_MEM_FENCE);
    if (get_local_id(0) == 0 && *scratch) atomic_add(global_sum, *scratch);
}

static inline void local_add_float(volatile __local float* p, float v) {
    volatile __local uint* q = (volatile __local uint*)p;
    uint old = *q, assumed;
    do {
        assumed = old;
        old = atomic_cmpxchg(q, assumed, as_uint(as_float(assumed) + v));
    } while (old != assumed);
}

/* Per-kind statistics of a work-group, reduced in local memory and added to
 * the global KindStats once per group. */
typedef struct {
    uint prop[MAX_KINDS], acc[MAX_KINDS], zero[MAX_KINDS];
    float a[MAX_KINDS], j2[MAX_KINDS], f[MAX_KINDS], j[MAX_KINDS];
} LocalStats;

/* Every work-item of the group calls it, then a barrier. */
static inline void local_stats_clear(__local LocalStats* ls) {
    for (int k = get_local_id(0); k < MAX_KINDS; k += (int)get_local_size(0)) {  /* any work-group size */
        ls->prop[k] = ls->acc[k] = ls->zero[k] = 0u;
        ls->a[k] = ls->j2[k] = ls->f[k] = ls->j[k] = 0.0f;
    }
}

/* One step's outcome: acceptance probability a, squared film jump j2 (capped
 * at cap2 for the adaptation's statistic), F' (0 if not finite). */
static inline void local_stats_add(__local LocalStats* ls, int k, int accepted, int fp_ok, float a, float j2, float cap2,
                                   float fp) {
    atomic_inc(&ls->prop[k]);
    if (accepted) atomic_inc(&ls->acc[k]);
    if (!fp_ok) atomic_inc(&ls->zero[k]);
    local_add_float(&ls->a[k], a);
    local_add_float(&ls->j2[k], a * fmin(j2, cap2));
    local_add_float(&ls->j[k], a * sqrt(j2));
    local_add_float(&ls->f[k], fp_ok ? fp : 0.0f);
}

/* After a barrier: adds the group's statistics to the global ones. */
static inline void local_stats_flush(__local LocalStats* ls, __global KindStats* stats) {
    for (int k = get_local_id(0); k < MAX_KINDS; k += (int)get_local_size(0)) {
        if (!ls->prop[k]) continue;
        __global KindStats* ks = stats + k;
        atomic_add(&ks->proposed, ls->prop[k]);
        atomic_add(&ks->accepted, ls->acc[k]);
        atomic_add(&ks->zero_f, ls->zero[k]);
        atomic_add_float(&ks->sum_accept, ls->a[k]);
        atomic_add_float(&ks->sum_jump2, ls->j2[k]);
        atomic_add_float(&ks->sum_jump, ls->j[k]);
        atomic_add_float(&ks->sum_f_proposed, ls->f[k]);
    }
}

#endif
