/* mutate.cl: starts a step: picks every chain's mutation kind from the
 * generation's mixture. The proposal itself is drawn lazily, one coordinate at
 * a time as the path reads it (sampler.h, mutation.h).
 * reads: params, chains (iter); writes: chains (kind). */
#include "chain_common.h"

static inline int mutate_chain(const __global MutationParams* p, uint chain, uint iter) {
    float cdf[MAX_KINDS];
    for (int k = 0; k < MAX_KINDS; ++k) cdf[k] = p->cdf[k];
    return select_kind(cdf, p->num_kinds, rng_u01(p->key0, p->key1, chain, iter, DIM_KIND, RNG_CHAIN));
}

__kernel void mutate(const __global MutationParams* params, __global ChainState* chains, int n) {
    int i = get_global_id(0);
    if (i >= n) return;
    chains[i].kind = mutate_chain(params, (uint)i, chains[i].iter);
}
