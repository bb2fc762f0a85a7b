/* mlt_test.cl: the bidirectional mutation's bookkeeping (tests/mlt_test.cpp).
 * Work item = candidate: its seed path x, then bidirectional proposals until
 * one builds a path y (at most 16 tries); the ratio of x -> y and the ratio
 * of y -> x computed as a proposal from y (x's deleted vertices as the new
 * ones) must multiply to 1.
 * writes: out[4 id ..]: forward ratio, reverse ratio, K of x, K of y (-1: no
 * proposal built). slots: two path slots per work item (x, then y). */
#include "integrators/mlt.h"

__kernel void mlt_reciprocity(SCENE_PARAMS, __global LightVertex* slots, __global float* out, uint seed, float lens_p) {
    int id = get_global_id(0);
    Scene s = make_scene(SCENE_ARGS);
    int npix = info->camera.width * info->camera.height;
    if (id >= npix) return;
    int S = mv_slot(&s);
    __global LightVertex* xv = slots + (size_t)id * 2 * S + 1;
    __global LightVertex* yv = xv + S;
    __global float* o = out + 4 * id;
    o[0] = o[1] = 0.0f;
    o[2] = o[3] = -1.0f;
    BdVertex z[MV_MAX_VERTS];
    uint rays = 0;
    float2 ux;
    MvRng rs = {seed, 0u, (uint)id, 0u, 0u, 0x6d6c7473u};
    int K = mv_seed_into(&s, id, &rs, z, xv, &ux, &rays);
    if (K == 0) return;
    for (uint t = 0; t < 16; ++t) {
        MvRng r = {seed, 1u, (uint)id, 1u + t, 0u, 0x6d6c7463u};
        PathView y;
        float2 uy;
        float3 cy;
        int l, m;
        float a = mv_bidir(&s, xv, K, ux, lens_p, &r, z, &y, &uy, &cy, &l, &m, &rays);
        if (!(a > 0.0f)) continue;
        PathView xs = mv_self(xv, K);
        float fwd = mv_bidir_ratio(&s, &xs, &y, l, m, lens_p, &cy);
        /* y into its own slot */
        for (int i = 0; i < K; ++i) yv[i] = xv[i];
        mv_commit(yv, K, &y);
        int Ky = y.K, na = y.na, nd = m - l - 1;
        /* x as a proposal from y: y's l+1 .. l+na replaced by x's deleted vertices */
        BdVertex back[MV_NA_MAX + 1];
        for (int i = 0; i < nd; ++i) back[i] = mv_unpack(xv[l + i]);
        PathView xb;
        xb.x = yv; xb.z = back; xb.l = l; xb.na = nd; xb.m = l + na + 1; xb.K = K;
        xb.fl_l = l >= 1 ? xv[l - 1].pad0 : 0;
        xb.fl_r = m <= K ? xv[m - 1].pad0 : 0;
        PathView ys = mv_self(yv, Ky);
        float3 cx;
        float rev = mv_bidir_ratio(&s, &ys, &xb, l, l + na + 1, lens_p, &cx);
        o[0] = fwd;
        o[1] = rev;
        o[2] = (float)K;
        o[3] = (float)Ky;
        return;
    }
}

/* mlt_caustic_self: for each candidate whose seed path is E D S+ L, the
 * caustic perturbation's evaluation along the path's own light direction
 * retraces it: out[8 id ..]: landing point's distance to y1, film position
 * less the seed's (x, y), the light-tracing weight's colour over its largest
 * channel (rgb) and f's the same way (rgb)... packed as: [0] distance, [1] dx,
 * [2] dy, [3..5] weight colour, [6] m (-1: not such a path), [7] the largest
 * difference of the two colours (each over its largest channel). */
__kernel void mlt_caustic_self(SCENE_PARAMS, __global LightVertex* slots, __global float* out, uint seed) {
    int id = get_global_id(0);
    Scene s = make_scene(SCENE_ARGS);
    int npix = info->camera.width * info->camera.height;
    if (id >= npix) return;
    __global LightVertex* xv = slots + (size_t)id * mv_slot(&s) + 1;
    __global float* o = out + 8 * id;
    for (int i = 0; i < 8; ++i) o[i] = 0.0f;
    o[6] = -1.0f;
    BdVertex z[MV_MAX_VERTS];
    uint rays = 0;
    float2 ux;
    MvRng rs = {seed, 0u, (uint)id, 0u, 0u, 0x6d6c7473u};
    int K = mv_seed_into(&s, id, &rs, z, xv, &ux, &rays);
    if (K == 0) return;
    PathView xs = mv_self(xv, K);
    int m = mv_caustic_m(&xs);
    if (m < 0) return;
    float3 lp = pv_get(&xs, K).p, wdir = normalize(pv_get(&xs, K - 1).p - lp);
    float2 u;
    float3 W = mv_caustic_eval(&s, &xs, m, wdir, z, &u, &rays);
    float Lx;
    float3 f = mv_colour(&s, &xs, &Lx);
    o[0] = length(z[0].p - pv_get(&xs, 1).p);
    o[1] = u.x - ux.x;
    o[2] = u.y - ux.y;
    float mw = max3(W), mf = max3(f);
    float3 cw = mw > 0.0f ? W / mw : (float3)(0.0f), cf = mf > 0.0f ? f / mf : (float3)(0.0f);
    o[3] = cw.x; o[4] = cw.y; o[5] = cw.z;
    o[6] = (float)m;
    o[7] = (mw > 0.0f && mf > 0.0f) ? max3(fabs(cw - cf)) : 1.0f;
}
