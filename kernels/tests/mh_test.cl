/* mh_test.cl: the chain stages (mutate, accept) with analytic targets in place
 * of the path generator, read through the real lazy sampler, for tests/chains_test.cpp.
 * seed_target reads: u0 (dimension-major, dims x n), f0; writes: rows, chains (seeded as a large step).
 * evaluate_target reads: params, chains, rows; writes: rows (the lazy proposal), proposals.
 * rng_lanes writes the Philox lanes of counters (i, b, dim, stream) so the host can compare. */
#include "integrators/mutate.cl"
#include "integrators/accept.cl"

#define TARGET_GAUSSIAN 0   /* N(u0; mu, sigma) */
#define TARGET_SWITCH 1     /* (1 + u0) (0.2 + v^2), v = u_{1+k}, k = floor(3 u0): which dimension is read depends on the state */
#define TARGET_FLAT 2       /* 1; reads dims 0 .. a-1 every step and dim a only when iter % b == 0 */
#define TARGET_ZERO 3       /* 0 for every proposal; reads dims 0 .. a-1 (every proposal rejected) */

__kernel void seed_target(const __global MutationParams* params, const __global float* u0, int dims, float f0,
                          ROWS_PARAMS, __global ChainState* chains, int n) {
    int i = get_global_id(0);
    if (i >= n) return;
    ChainState st = chains[i];
    ulong c[2];
    seed_chain_clocks(&st, c);
    for (int d = 0; d < dims; ++d) {
        size_t at = (size_t)d * (uint)params->stride + (uint)i;
        rows_u[at] = u0[at];
        rows_stamp[at] = c[d < CAMERA_DIMS];
    }
    st.contrib = (float4)(f0, f0, f0, f0);
    st.fx = u0[i];
    st.fy = 0.0f;
    chains[i] = st;
}

__kernel void evaluate_target(const __global MutationParams* params, ROWS_PARAMS, const __global ChainState* chains,
                              __global Proposal* proposals, int n, int target, float a, float b) {
    int i = get_global_id(0);
    if (i >= n) return;
    ChainState st = chains[i];
    Sampler smp = sampler_chain(params, &st, ROWS_ARGS, (uint)i);
    float f = 0.0f, x = sampler_get(&smp, 0);
    if (target == TARGET_GAUSSIAN) {
        f = exp(-0.5f * (x - a) * (x - a) / (b * b));
    } else if (target == TARGET_SWITCH) {
        int k = min(2, (int)(3.0f * x));
        float v = sampler_get(&smp, 1 + k);
        f = (1.0f + x) * (0.2f + v * v);
    } else {
        for (int d = 1; d < (int)a; ++d) sampler_get(&smp, d);
        if (target == TARGET_FLAT && st.iter % (uint)b == 0u) sampler_get(&smp, (int)a);
        f = target == TARGET_FLAT ? 1.0f : 0.0f;
    }
    Proposal p;
    p.contrib = (float4)(f, f, f, f);
    p.fx = x;
    p.fy = 0.0f;
    p.rays = 0u;
    p.n_read = smp.n_read;
    proposals[i] = p;
}

__kernel void rng_lanes(uint k0, uint k1, uint b, uint dim, uint stream, __global uint* out, int n) {
    int i = get_global_id(0);
    if (i >= n) return;
    Rand4 r = rng4(k0, k1, (uint)i, b, dim, stream);
    out[4 * i] = r.x; out[4 * i + 1] = r.y; out[4 * i + 2] = r.z; out[4 * i + 3] = r.w;
}
