/* mh_test.cl: the chain stages (mutate, accept) with a 1-D Gaussian target in
 * place of the path generator, for tests/chains_test.cpp.
 * evaluate_gaussian reads: u_prop; writes: proposals (F = N(u'_0; mu, sigma)). */
#include "mutate.cl"
#include "accept.cl"

__kernel void evaluate_gaussian(const __global float* u_prop, int dims, float mu, float sigma,
                                __global Proposal* proposals, int n) {
    int i = get_global_id(0);
    if (i >= n) return;
    float x = u_prop[(size_t)i * dims];
    float f = exp(-0.5f * (x - mu) * (x - mu) / (sigma * sigma));
    Proposal p;
    p.contrib = (float4)(f, f, f, f);
    p.fx = x;
    p.fy = 0.0f;
    p.rays = 0u;
    p.pad0 = 0;
    proposals[i] = p;
}
