/* accept.cl: Metropolis-Hastings acceptance with expected-value splat records
 * (Veach 1997, section 11.3): the proposal gets weight a, the current state 1 - a,
 * each as C/F. reads: params, u_prop, proposals; writes: u, chains, records, stats. */
#include "chain_common.h"
#include "film.h"

__kernel void accept(const __global MutationParams* params, __global float* u, const __global float* u_prop, __global ChainState* chains,
                     const __global Proposal* proposals, __global SplatRecord* records,
                     __global KindStats* stats, int dims, int n) {
    __local uint l_prop[MAX_KINDS], l_acc[MAX_KINDS], l_zero[MAX_KINDS];
    __local float l_a[MAX_KINDS], l_j2[MAX_KINDS], l_f[MAX_KINDS], l_j[MAX_KINDS];
    int i = get_global_id(0), lid = get_local_id(0);
    for (int k = lid; k < MAX_KINDS; k += (int)get_local_size(0)) {  /* any work-group size */
        l_prop[k] = l_acc[k] = l_zero[k] = 0u;
        l_a[k] = l_j2[k] = l_f[k] = l_j[k] = 0.0f;
    }
    barrier(CLK_LOCAL_MEM_FENCE);
    if (i < n) {
        ChainState st = chains[i];
        Proposal p = proposals[i];
        float f = st.contrib.w, fp = p.contrib.w;
        int fp_ok = fp > 0.0f && isfinite(fp) && isfinite(p.contrib.x + p.contrib.y + p.contrib.z);
        float a = mh_acceptance(f, fp_ok ? fp : 0.0f);
        SplatRecord rp, rc;
        rp.rgb = fp_ok ? (float4)(p.contrib.xyz * (a / fp), 0.0f) : (float4)(0.0f);
        rp.fx = p.fx; rp.fy = p.fy; rp.pad0 = rp.pad1 = 0;
        rc.rgb = f > 0.0f ? (float4)(st.contrib.xyz * ((1.0f - a) / f), 0.0f) : (float4)(0.0f);
        rc.fx = st.fx; rc.fy = st.fy; rc.pad0 = rc.pad1 = 0;
        records[2 * i] = rp;
        records[2 * i + 1] = rc;
        float j2 = film_jump2(p.fx, p.fy, st.fx, st.fy);
        int accepted = rng_next(&st.rng) < a;
        if (accepted) {
            __global float* ui = u + (size_t)i * dims;
            const __global float* up = u_prop + (size_t)i * dims;
            for (int d = 0; d < dims; ++d) ui[d] = up[d];
            st.contrib = fp_ok ? p.contrib : (float4)(0.0f);
            st.fx = p.fx;
            st.fy = p.fy;
            st.accepted++;
            st.run = 0u;
        } else {
            st.rejected++;
            st.run++;
            st.longest_run = max(st.longest_run, st.run);
        }
        int k = st.kind;
        chains[i] = st;
        atomic_inc(&l_prop[k]);
        if (accepted) atomic_inc(&l_acc[k]);
        if (!fp_ok) atomic_inc(&l_zero[k]);
        local_add_float(&l_a[k], a);
        local_add_float(&l_j2[k], a * fmin(j2, params->jump_cap2));
        local_add_float(&l_j[k], a * sqrt(j2));
        local_add_float(&l_f[k], fp_ok ? fp : 0.0f);
    }
    barrier(CLK_LOCAL_MEM_FENCE);
    for (int k = lid; k < MAX_KINDS; k += (int)get_local_size(0)) {
        if (!l_prop[k]) continue;
        __global KindStats* ks = stats + k;
        atomic_add(&ks->proposed, l_prop[k]);
        atomic_add(&ks->accepted, l_acc[k]);
        atomic_add(&ks->zero_f, l_zero[k]);
        atomic_add_float(&ks->sum_accept, l_a[k]);
        atomic_add_float(&ks->sum_jump2, l_j2[k]);
        atomic_add_float(&ks->sum_jump, l_j[k]);
        atomic_add_float(&ks->sum_f_proposed, l_f[k]);
    }
}
