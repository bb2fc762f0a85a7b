/* mlt_test.cl: the bidirectional mutation's bookkeeping (tests/mlt_test.cpp).
 * Work item = candidate: its seed path x, then bidirectional proposals until
 * one builds a path y (at most 16 tries); the ratio of x -> y and the ratio
 * of y -> x computed as a proposal from y (x's deleted vertices as the new
 * ones) must multiply to 1.
 * writes: out[4 id ..]: forward ratio, reverse ratio, K of x, K of y (-1: no
 * proposal built). slots: per work item its path slots (x, then y) and a
 * seed's scratch (test_slot, sized as host/integrators/energy_chains.h
 * mlt_layout). */
#include "integrators/mlt.h"
#include "integrators/mlt_manifold.h"

#define TEST_SEED_STREAM 0x6d6c7473u  /* mlt.cl's MLT_SEED_STREAM */

/* Work item id's part of `slots`: n path slots (mv_slot each), then a seed's
 * scratch (mv_seed_lv: two walks, then mv_ratio's factors). */
static __global LightVertex* test_slot(const Scene* s, __global LightVertex* slots, int id, int n, int k) {
    return slots + (size_t)id * (size_t)(n * mv_slot(s) + mv_seed_lv(s)) + (size_t)k * (size_t)mv_slot(s);
}
static __global LightVertex* test_scratch(const Scene* s, __global LightVertex* slots, int id, int n) {
    return test_slot(s, slots, id, n, n);
}
static __global float4* test_rs(const Scene* s, __global LightVertex* scratch) {
    return (__global float4*)(scratch + 2 * mv_maxv(s));
}

/* Candidate id's seed path for pass `seed` written into slot xv (mv_seed_into,
 * as a chain replays it); returns its length (0: none). */
static int test_seed(const Scene* s, int id, uint seed, __global LightVertex* xv, __global LightVertex* scratch,
                     float2* ux, uint* rays) {
    MvRng r = {seed, 0u, (uint)id, 0u, 0u, TEST_SEED_STREAM};
    return mv_seed_into(s, id, &r, xv, scratch, test_rs(s, scratch), ux, rays);
}

/* The largest difference of two colours each over its largest channel (1 if either is black). */
static float colour_gap(float3 a, float3 b) {
    float ma = max3(a), mb = max3(b);
    return (ma > 0.0f && mb > 0.0f) ? max3(fabs(a / ma - b / mb)) : 1.0f;
}

__kernel void mlt_reciprocity(SCENE_PARAMS, __global LightVertex* slots, __global float* out, uint seed, float lens_p) {
    int id = get_global_id(0);
    Scene s = make_scene(SCENE_ARGS);
    int npix = info->camera.width * info->camera.height;
    if (id >= npix) return;
    __global LightVertex* xv = test_slot(&s, slots, id, 2, 0) + 1;
    __global LightVertex* yv = test_slot(&s, slots, id, 2, 1) + 1;
    __global LightVertex* scratch = test_scratch(&s, slots, id, 2);
    __global float4* rs = test_rs(&s, scratch);
    __global float* o = out + 4 * id;
    o[0] = o[1] = 0.0f;
    o[2] = o[3] = -1.0f;
    BdVertex z[MV_MAX_VERTS];
    uint rays = 0;
    float2 ux;
    int K = test_seed(&s, id, seed, xv, scratch, &ux, &rays);
    if (K == 0) return;
    for (uint t = 0; t < 16; ++t) {
        MvRng r = {seed, 1u, (uint)id, 1u + t, 0u, 0x6d6c7463u};
        PathView y;
        float2 uy;
        float3 cy;
        int l, m;
        float a = mv_bidir(&s, xv, K, ux, lens_p, &r, z, rs, &y, &uy, &cy, &l, &m, &rays);
        if (!(a > 0.0f)) continue;
        PathView xs = mv_self(xv, K);
        float fwd = mv_bidir_ratio(&s, &xs, &y, l, m, lens_p, rs, &cy);
        /* y into its own slot */
        for (int i = 0; i < K; ++i) yv[i] = xv[i];
        mv_commit(yv, K, &y);
        int Ky = y.K, na = y.na, nd = m - l - 1;
        /* x as a proposal from y: y's l+1 .. l+na replaced by x's deleted vertices */
        BdVertex back[MV_NA_MAX + 1];
        for (int i = 0; i < nd; ++i) back[i] = mv_unpack(xv[l + i]);
        PathView xb;
        xb.x = yv; xb.z = back; xb.w = 0; xb.l = l; xb.na = nd; xb.m = l + na + 1; xb.K = K;
        xb.fl_l = l >= 1 ? xv[l - 1].pad0 : 0;
        xb.fl_r = m <= K ? xv[m - 1].pad0 : 0;
        PathView ys = mv_self(yv, Ky);
        float3 cx;
        float rev = mv_bidir_ratio(&s, &ys, &xb, l, l + na + 1, lens_p, rs, &cx);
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
    __global LightVertex* xv = test_slot(&s, slots, id, 1, 0) + 1;
    __global LightVertex* scratch = test_scratch(&s, slots, id, 1);
    __global float* o = out + 8 * id;
    for (int i = 0; i < 8; ++i) o[i] = 0.0f;
    o[6] = -1.0f;
    BdVertex z[MV_MAX_VERTS];
    uint rays = 0;
    float2 ux;
    int K = test_seed(&s, id, seed, xv, scratch, &ux, &rays);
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
    float mw = max3(W);
    float3 cw = mw > 0.0f ? W / mw : (float3)(0.0f);
    o[3] = cw.x; o[4] = cw.y; o[5] = cw.z;
    o[6] = (float)m;
    o[7] = colour_gap(W, f);
}

/* f of an E S^m1 D S^m2 X ... path in the multi-chain perturbation's
 * coordinates recomputed for the path pv alone: y1 .. X by
 * mv_mchain_prefix, everything after X by mv_span on pv itself (so the vertex
 * after X sees pv's X, where mv_mchain shares what follows it), its scale in *ls. */
static float3 mchain_scratch(const Scene* s, const PathView* pv, int m1, int m2, float* ls) {
    int n = m1 + m2 + 2;
    *ls = 0.0f;
    float3 c = mv_mchain_prefix(s, pv, m1, m2);
    return n < pv->K ? c * mv_span(s, pv, n + 1, pv->K, ls) : c;
}

/* mlt_mchain_ratio: for each candidate whose seed path the multi-chain
 * perturbation moves, up to 16 proposals (random film offset, angle and
 * sizes); for the first that builds y: out[4 id ..]: the kernel's ratio
 * F(y)/F(x) (mv_mchain), the same from scratch (mchain_scratch on x and on y),
 * n (X's index), K (-1: no such path or no proposal built). */
__kernel void mlt_mchain_ratio(SCENE_PARAMS, __global LightVertex* slots, __global float* out, uint seed) {
    int id = get_global_id(0);
    Scene s = make_scene(SCENE_ARGS);
    int npix = info->camera.width * info->camera.height;
    if (id >= npix) return;
    __global LightVertex* xv = test_slot(&s, slots, id, 1, 0) + 1;
    __global LightVertex* scratch = test_scratch(&s, slots, id, 1);
    __global float* o = out + 4 * id;
    o[0] = o[1] = o[2] = 0.0f;
    o[3] = -1.0f;
    BdVertex z[MV_MAX_VERTS];
    uint rays = 0;
    float2 ux;
    int K = test_seed(&s, id, seed, xv, scratch, &ux, &rays);
    if (K == 0) return;
    PathView xs = mv_self(xv, K);
    int code;
    if (mv_pert_kind(&xs, &code) != 3) return;
    int m1 = code & 15, m2 = code >> 4;
    for (uint t = 0; t < 16; ++t) {
        MvRng r = {seed, 1u, (uint)id, 1u + t, 0u, 0x6d6c7463u};
        float4 q = mv_rand(&r), q2 = mv_rand(&r);
        int size = min((int)(q2.z * (float)LENS_SIZES), LENS_SIZES - 1);
        int asize = min((int)(q2.w * (float)LENS_SIZES), LENS_SIZES - 1);
        float2 off = lens_offset(LENS_R1, lens_r2_of(&s, size), q.y, q.z), uy;
        PathView y;
        float3 cy;
        float a = mv_mchain(&s, xv, K, code, ux, off, caustic_t2_size(asize), q2.x, q2.y, z, &y, &uy, &cy, &rays);
        if (!(a > 0.0f)) continue;
        float lx, ly;
        float Fx = luminance(mchain_scratch(&s, &xs, m1, m2, &lx));
        float Fy = luminance(mchain_scratch(&s, &y, m1, m2, &ly));
        o[0] = a;
        o[1] = Fy / Fx * exp(ly - lx);
        o[2] = (float)(m1 + m2 + 2);
        o[3] = (float)K;
        return;
    }
}

/* mlt_replay_check: candidate id's seed (mv_seed: energy, film point, the
 * kept split's colour, as mlt_seed records them) and its replay into a slot
 * (mv_seed_into from the same numbers, as mlt_chains does): out[4 id ..]:
 * the energy, the replayed length (0: did not replay), the film point's
 * distance, the largest difference of the two colours over their largest
 * channels (the replayed path's from mv_colour; 1 if either is 0). */
__kernel void mlt_replay_check(SCENE_PARAMS, __global LightVertex* slots, __global float* out, uint seed) {
    int id = get_global_id(0);
    Scene s = make_scene(SCENE_ARGS);
    int npix = info->camera.width * info->camera.height;
    if (id >= npix) return;
    __global LightVertex* xv = test_slot(&s, slots, id, 1, 0) + 1;
    __global LightVertex* scratch = test_scratch(&s, slots, id, 1);
    __global float* o = out + 4 * id;
    PathView a;
    float2 u, ur;
    int K;
    uint rays = 0;
    float3 col = (float3)(0.0f);
    MvRng r = {seed, 3u, (uint)id, 0u, 0u, TEST_SEED_STREAM};
    float e = mv_seed(&s, id, &r, scratch, scratch + mv_maxv(&s), test_rs(&s, scratch), &a, &u, &K, &col, &rays);
    MvRng rr = {seed, 3u, (uint)id, 0u, 0u, TEST_SEED_STREAM};
    int Kr = mv_seed_into(&s, id, &rr, xv, scratch, test_rs(&s, scratch), &ur, &rays);
    o[0] = e;
    o[1] = (float)Kr;
    o[2] = Kr > 0 ? length(ur - u) : 0.0f;
    o[3] = 1.0f;
    if (Kr > 0) {
        PathView xs = mv_self(xv, Kr);
        float L;
        o[3] = colour_gap(mv_colour(&s, &xs, &L), col);
    }
}

/* mlt_manifold_ratio: for each candidate whose seed path is E S* D S+ L on an
 * area light (the caustic perturbation's family, or the multi-chain one's
 * ending on the light), up to 16 manifold proposals (film offsets of random
 * size); for the first that builds y, the reverse proposal from y (offset
 * -off). out[4 id ..]: the ratio x -> y, the ratio y -> x (unclamped; 0 if
 * the reverse builds nothing), the largest distance of the reverse's
 * vertices from x's over the scene radius, m1 + 16 m2 (-1: no proposal
 * built). slots: two path slots per work item (x, then y). */
__kernel void mlt_manifold_ratio(SCENE_PARAMS, __global LightVertex* slots, __global float* out, uint seed) {
    int id = get_global_id(0);
    Scene s = make_scene(SCENE_ARGS);
    int npix = info->camera.width * info->camera.height;
    if (id >= npix) return;
    __global LightVertex* xv = test_slot(&s, slots, id, 2, 0) + 1;
    __global LightVertex* yv = test_slot(&s, slots, id, 2, 1) + 1;
    __global LightVertex* scratch = test_scratch(&s, slots, id, 2);
    __global float* o = out + 4 * id;
    o[0] = o[1] = o[2] = 0.0f;
    o[3] = -1.0f;
    BdVertex z[MV_MAX_VERTS];
    uint rays = 0, walks[2] = {0, 0}, steps = 0;
    float2 ux;
    int K = test_seed(&s, id, seed, xv, scratch, &ux, &rays);
    if (K == 0) return;
    PathView xs = mv_self(xv, K);
    int code, pk = mv_pert_kind(&xs, &code);
    if (pk == 2) code = 16 * code;
    else if (!(pk == 3 && (code & 15) + (code >> 4) + 2 == K)) return;
    float Lx;
    float Fx = luminance(mv_colour(&s, &xs, &Lx));
    if (!(Fx > 0.0f) || !isfinite(Fx)) return;
    for (uint t = 0; t < 16; ++t) {
        MvRng r = {seed, 5u, (uint)id, 1u + t, 0u, 0x6d6c7463u};
        float4 q = mv_rand(&r);
        int size = min((int)(q.w * (float)LENS_SIZES), LENS_SIZES - 1);
        float2 off = lens_offset(LENS_R1, lens_r2_of(&s, size), q.y, q.z), uy;
        PathView y;
        float3 cy;
        float Ly;
        float a = mv_manifold(&s, xv, K, code, ux, Fx, Lx, off, z, &y, &uy, &cy, &Ly, walks, &steps, &rays);
        if (!(a > 0.0f)) continue;
        for (int i = 0; i < K; ++i) yv[i] = xv[i];  /* mv_commit writes in place: the kept vertices first */
        mv_commit(yv, K, &y);
        PathView ys = mv_self(yv, K);
        float Ly2;
        float Fy = luminance(mv_colour(&s, &ys, &Ly2));
        BdVertex z2[MV_MAX_VERTS];
        PathView x2;
        float2 ux2;
        float3 cx2;
        float Lx2;
        float b = mv_manifold(&s, yv, K, code, uy, Fy, Ly2, -off, z2, &x2, &ux2, &cx2, &Lx2, walks, &steps, &rays);
        float worst = 0.0f;
        if (b > 0.0f)
            for (int i = 1; i < K; ++i) worst = fmax(worst, length(pv_get(&x2, i).p - pv_get(&xs, i).p));
        o[0] = a;
        o[1] = b;
        o[2] = worst / info->scene_center.w;
        o[3] = (float)code;
        return;
    }
}
