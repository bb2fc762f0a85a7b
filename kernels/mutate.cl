/* mutate.cl: propose u' from u (Kelemen small steps of several sizes, or a large step).
 * reads: params, u, chains (rng); writes: u_prop, chains (rng, kind). */
#include "chain_common.h"

__kernel void mutate(const __global MutationParams* params, const __global float* u, __global float* u_prop,
                     __global ChainState* chains, int n) {
    int i = get_global_id(0);
    if (i >= n) return;
    int dims = params->dims;
    uint rng = chains[i].rng;
    float cdf[MAX_KINDS];
    for (int k = 0; k < MAX_KINDS; ++k) cdf[k] = params->cdf[k];
    int kind = select_kind(cdf, params->num_kinds, rng_next(&rng));
    const __global float* ui = u + (size_t)i * dims;
    __global float* up = u_prop + (size_t)i * dims;
    if (kind == KIND_LARGE) {
        for (int d = 0; d < dims; ++d) up[d] = rng_next(&rng);
    } else {
        float lo = params->lo[kind], hi = params->hi[kind];
        for (int d = 0; d < dims; ++d) {
            float a = rng_next(&rng), b = rng_next(&rng);
            up[d] = kelemen_perturb(ui[d], lo, hi, a, b);
        }
    }
    chains[i].rng = rng;
    chains[i].kind = kind;
}
