/* rr_test.cl: one BSDF sample at a glass (or any) vertex followed by pt's
 * Russian roulette (path.h pt_roulette), for the survival-law test
 * (tests/roulette_test.cpp). reads: params (16 floats, as bsdf_test.cl),
 * wo, the walk's throughput and eta scale before the vertex; writes: out[i] =
 * {max3(beta) before the roulette, after it (0: cut), eta_scale, 1 if refracted}. */
#include "integrators/path.h"
#include "tests/bsdf_params.h"

__kernel void rr_sample_test(const __global float* prm, float4 wo, float beta0, float eta0, __global float4* out,
                             uint seed, int n) {
    int i = get_global_id(0);
    if (i >= n) return;
    BsdfParams p = bsdf_params_unpack(prm);
    Rand4 r = rng4(seed, 0u, (uint)i, 0u, 0u, RNG_PT);
    BsdfSample s = bsdf_sample(&p, wo.xyz, uint_to_unit(r.x), uint_to_unit(r.y), uint_to_unit(r.z));
    PtWalk w;
    w.beta = (float3)(beta0);
    w.eta_scale = eta0;
    if (!s.valid) { out[i] = (float4)(0.0f, 0.0f, eta0, -1.0f); return; }
    w.beta *= s.weight;
    w.eta_scale *= s.eta2;
    float before = max3(w.beta);
    float after = pt_roulette(uint_to_unit(r.w), &w) ? max3(w.beta) : 0.0f;
    out[i] = (float4)(before, after, w.eta_scale, s.wi.z * wo.z < 0.0f ? 1.0f : 0.0f);
}
