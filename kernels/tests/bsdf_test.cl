/* bsdf_test.cl: draws BSDF samples on the device for the host's chi-square and
 * consistency tests. reads: params (16 floats, see tests/bsdf_test.cpp), wo;
 * writes: out[i] = {wi.xyz, pdf}, {weight.rgb, is_delta + 2*valid}. */
#include "tests/bsdf_params.h"

__kernel void bsdf_sample_test(const __global float* prm, float4 wo, __global float4* out, uint seed, int n) {
    int i = get_global_id(0);
    if (i >= n) return;
    BsdfParams p = bsdf_params_unpack(prm);
    Rand4 r = rng4(seed, 0u, (uint)i, 0u, 0u, RNG_PT);
    BsdfSample s = bsdf_sample(&p, wo.xyz, uint_to_unit(r.x), uint_to_unit(r.y), uint_to_unit(r.z));
    out[2 * i] = (float4)(s.wi, s.pdf);
    out[2 * i + 1] = (float4)(s.weight, (float)(s.is_delta + 2 * s.valid));
}
