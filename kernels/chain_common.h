/* chain_common.h: helpers shared by the chain stages. */
#ifndef MLT_CHAIN_COMMON_H
#define MLT_CHAIN_COMMON_H
#include "shared/types.h"
#include "shared/sampling.h"
#include "shared/mutation.h"

/* The primary sample of seed/bootstrap sample j: film coordinates stratified
 * over the pixels (j mod W*H), every other dimension hashed. Callers draw a
 * whole multiple of W*H samples, so every pixel gets the same number and the
 * film density stays uniform. */
static inline float seed_u(uint key, uint j, int d, int w, int h) {
    float r = hash_uniform(key, j, (uint)d);
    uint pix = j % (uint)(w * h);
    if (d == 0) return ((float)(pix % (uint)w) + r) / (float)w * ONE_MINUS_EPS;
    if (d == 1) return ((float)(pix / (uint)w) + r) / (float)h * ONE_MINUS_EPS;
    return r;
}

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

#endif
