/* mlt.cl: Metropolis light transport over whole paths (mlt.h).
 * mlt_seed: one bidirectional seed per pixel (candidate: every split of a
 *   camera and a light walk of one length, mv_seed) for the pixels first ..
 *   first + count - 1 (the host runs them in batches: each work item has
 *   mv_seed_lv vertices of scratch); writes its energy and,
 *   in seed_info[2 pix], [2 pix + 1], its film point and the kept split's
 *   colour. reads: scene; writes: energy, seed_info, ray_count, scratch.
 * mlt_chains: chain id (first + the work item: the host runs the chains
 *   in batches) replays candidate starts[id] into its slot (slots + item *
 *   mv_chain_lv: the path, then the seed's light walk and mv_ratio's
 *   scratch) and makes `steps` mutations (bidirectional, or with
 *   probability `share` a perturbation for a path one can move: lens,
 *   caustic for E D S+ L, multi-chain for E S* D S+ ...; with `manifold` 1
 *   the manifold perturbation (mlt_manifold.h) for E S+ D S+ L instead of the
 *   multi-chain one, with 2 for E D S+ L too instead of the caustic one; share = 1: the
 *   others stay), depositing ed / steps
 *   after each
 *   (expected values). reads: scene, starts; writes: slots, film, ray_count,
 *   stats ([0, 1, 3] bidirectional accepted, proposed, summed per-chain mean
 *   film jump x 1024; [5, 6, 7] the same for lens perturbations, [8, 9, 10]
 *   for caustic perturbations, [11, 12, 13] for multi-chain ones, [32, 33, 34]
 *   for manifold ones and [35, 36, 37] their walks, Newton steps and walks that converged; [2] chains whose seed did not replay (they
 *   deposit their energy at the seed's film point, in its colour, from seed_info); [4] the
 *   longest run of rejections; from LENS_STATS, per lens size: proposed,
 *   accepted, sum of a jump^2; from ANGLE_STATS the same for the angle sizes
 *   of the caustic and multi-chain perturbations). Film offsets draw their
 *   size per step from lens_cdf, angles from angle_cdf (lens.h). */
#include "mlt.h"
#include "mlt_manifold.h"

#define MLT_SEED_STREAM 0x6d6c7473u
#define MLT_CHAIN_STREAM 0x6d6c7463u

__kernel void mlt_seed(SCENE_PARAMS, __global float* energy, __global float4* seed_info, __global uint* ray_count,
                       __global LightVertex* scratch, uint first, uint count, uint seed, uint gen) {
    if (get_global_id(0) >= count) return;  /* (the range is rounded up to the work-group size) */
    int pix = first + get_global_id(0);
    Scene s = make_scene(SCENE_ARGS);
    int npix = info->camera.width * info->camera.height;
    if (pix >= npix) return;
    MvRng r = {seed, gen, (uint)pix, 0u, 0u, MLT_SEED_STREAM};
    /* this work item's walks and mv_ratio's factors (mlt_path.h mv_seed_lv) */
    __global LightVertex* z = scratch + (size_t)get_global_id(0) * (size_t)mv_seed_lv(&s);
    __global LightVertex* w = z + mv_maxv(&s);
    PathView a;
    float2 u;
    int K;
    uint rays = 0;
    float3 col = (float3)(0.0f);
    energy[pix] = mv_seed(&s, pix, &r, z, w, (__global float4*)(w + mv_maxv(&s)), &a, &u, &K, &col, &rays);
    seed_info[2 * pix] = (float4)(u, 0.0f, 0.0f);
    seed_info[2 * pix + 1] = (float4)(col, 0.0f);
    atomic_add(ray_count, rays);
}

__kernel void mlt_chains(SCENE_PARAMS, __global float* film, __global LightVertex* slots, const __global uint* starts,
                         const __global float4* seed_info, __global uint* ray_count, __global uint* stats, uint count,
                         uint steps, float ed, uint seed, uint gen, float share, float4 lens_cdf, float4 angle_cdf, float jump_cap,
                         int manifold, uint first) {
    /* chains first .. first + count - 1 of the generation, in this batch's slots (the host bounds their memory) */
    uint gid = get_global_id(0);
    if (gid >= count) return;
    uint id = first + gid;
    Scene s = make_scene(SCENE_ARGS);
    __global LightVertex* slot = slots + (size_t)gid * (size_t)mv_chain_lv(&s);
    __global LightVertex* xv = slot + 1;
    __global LightVertex* wseed = slot + mv_slot(&s);  /* the seed's light walk */
    __global float4* rs = (__global float4*)(wseed + mv_maxv(&s));
    BdVertex z[MV_MAX_VERTS];  /* a proposal's new vertices */
    PathView y;
    uint rays = 0;
    /* The seed, replayed from its numbers (its camera walk in the slot itself). */
    MvRng rng_seed = {seed, gen, starts[id], 0u, 0u, MLT_SEED_STREAM};
    float2 ux;
    float3 cx;      /* x's colour (largest channel 1) and the log of its scale */
    float Lx = 0.0f;
    int K = mv_seed_into(&s, (int)starts[id], &rng_seed, xv, wseed, rs, &ux, &rays);
    if (K > 0) {
        PathView xs = mv_self(xv, K);
        cx = mv_colour(&s, &xs, &Lx);
    }
    float Fx = K > 0 ? luminance(cx) : 0.0f;
    if (!(Fx > 0.0f) || !isfinite(Fx)) {
        /* The seed did not replay into a path that evaluates (a shading-normal case
         * the seed's splits let through): its energy goes where the seed put it,
         * with the colour it recorded, as erpt keeps a seed it cannot move. */
        float4 at = seed_info[2 * starts[id]], c = seed_info[2 * starts[id] + 1];
        float lc = luminance(c.xyz);
        if (lc > 0.0f && isfinite(lc)) film_splat(film, info, at.x, at.y, c.xyz * (ed / lc));
        atomic_add(ray_count, rays);
        atomic_inc(stats + 2);
        return;
    }
    float dep = ed / (float)steps;
    uint lprop[LENS_SIZES] = {0, 0, 0}, lacc[LENS_SIZES] = {0, 0, 0};
    float ljump2[LENS_SIZES] = {0.0f, 0.0f, 0.0f};
    uint aprop[LENS_SIZES] = {0, 0, 0}, aacc[LENS_SIZES] = {0, 0, 0};
    float ajump2[LENS_SIZES] = {0.0f, 0.0f, 0.0f};
    uint acc[5] = {0, 0, 0, 0, 0}, prop[5] = {0, 0, 0, 0, 0}, run = 0, longest = 0, walks[2] = {0, 0}, wsteps = 0;
    float jump[5] = {0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
    for (uint l = 0; l < steps; ++l) {
        MvRng r = {seed, gen, id, 1u + l, 0u, MLT_CHAIN_STREAM};
        PathView xs = mv_self(xv, K);
        int code, pk = mv_pert_kind(&xs, &code);
        /* The manifold perturbation's paths (the selection stays x's family's: share): manifold 1,
         * E S+ D S+ L (multi-chain paths ending on the light); 2, also E D S+ L (caustic paths) */
        if (manifold >= 2 && pk == 2) { pk = 4; code = 16 * code; }
        if (manifold >= 1 && pk == 3 && (code & 15) + (code >> 4) + 2 == K) pk = 4;
        float sel = pk ? share : 0.0f;
        float4 q = mv_rand(&r);
        int kind = q.x < sel ? pk : 0;  /* 0 bidirectional, 1 lens, 2 caustic, 3 multi-chain, 4 manifold */
        if (!kind && share >= 1.0f) {
            /* lens perturbations alone: a path they cannot move stays */
            film_splat(film, info, ux.x, ux.y, cx * (dep / Fx));
            continue;
        }
        float2 uy;
        float3 cy = (float3)(0.0f);
        float a, Ly;
        int size = -1, asize = -1;
        if (kind == 1) {
            float4 q2 = mv_rand(&r);
            size = lens_pick(lens_cdf, q2.z);
            float2 off = lens_offset(LENS_R1, lens_r2_of(&s, size), q.y, q.z);
            a = mv_lens(&s, xv, K, code, ux, Fx, Lx, off, z, &y, &uy, &cy, &Ly, &rays);
        } else if (kind == 2) {
            asize = lens_pick(angle_cdf, q.w);
            float4 q2 = mv_rand(&r);
            a = mv_caustic(&s, xv, K, code, ux, caustic_t2_size(asize), q.y, q.z, z, &y, &uy, &cy, &rays);
            q.w = q2.x;  /* the acceptance's number (q.w picked the size) */
        } else if (kind == 3) {
            float4 q2 = mv_rand(&r);
            size = lens_pick(lens_cdf, q2.z);
            asize = lens_pick(angle_cdf, q2.w);
            float2 off = lens_offset(LENS_R1, lens_r2_of(&s, size), q.y, q.z);
            a = fmin(1.0f, mv_mchain(&s, xv, K, code, ux, off, caustic_t2_size(asize), q2.x, q2.y, z, &y, &uy, &cy, &rays));
        } else if (kind == 4) {
            float4 q2 = mv_rand(&r);
            size = lens_pick(lens_cdf, q2.z);
            float2 off = lens_offset(LENS_R1, lens_r2_of(&s, size), q.y, q.z);
            a = fmin(1.0f, mv_manifold(&s, xv, K, code, ux, Fx, Lx, off, z, &y, &uy, &cy, &Ly, walks, &wsteps, &rays));
        } else {
            int dl, dm;
            a = mv_bidir(&s, xv, K, ux, share, &r, z, rs, &y, &uy, &cy, &dl, &dm, &rays);
        }
        float Fy = luminance(cy);
        if (!(Fy > 0.0f) || !isfinite(Fy)) a = 0.0f;
        ++prop[kind];
        if (size >= 0) {
            ++lprop[size];
            lens_credit(ljump2, size, a, length(uy - ux), jump_cap);
        }
        if (asize >= 0) {
            ++aprop[asize];
            lens_credit(ajump2, asize, a, length(uy - ux), jump_cap);
        }
        if (a > 0.0f) film_splat(film, info, uy.x, uy.y, cy * (dep * a / Fy));
        if (a < 1.0f) film_splat(film, info, ux.x, ux.y, cx * (dep * (1.0f - a) / Fx));
        if (a > 0.0f && q.w < a) {
            jump[kind] += length(uy - ux);
            if (size >= 0) ++lacc[size];
            if (asize >= 0) ++aacc[asize];
            mv_commit(xv, K, &y);
            K = y.K;
            ux = uy;
            PathView nx = mv_self(xv, K);
            cx = mv_colour(&s, &nx, &Lx);
            Fx = luminance(cx);
            ++acc[kind];
            run = 0;
            if (!(Fx > 0.0f) || !isfinite(Fx)) {
                /* cannot happen for a path a mutation accepted; stop rather than splat NaN */
                atomic_inc(stats + 2);
                break;
            }
        } else {
            longest = max(longest, ++run);
        }
    }
    slot[0].p = (float4)(ux, 0.0f, 0.0f);
    slot[0].flags = K;
    atomic_add(ray_count, rays);
    const int at_acc[5] = {0, 5, 8, 11, 32}, at_prop[5] = {1, 6, 9, 12, 33}, at_jump[5] = {3, 7, 10, 13, 34};
    atomic_add(stats + 35, walks[0]);
    atomic_add(stats + 37, walks[1]);
    atomic_add(stats + 36, wsteps);
    for (int k = 0; k < 5; ++k) {
        atomic_add(stats + at_acc[k], acc[k]);
        atomic_add(stats + at_prop[k], prop[k]);
        atomic_add(stats + at_jump[k], (uint)(jump[k] * 1024.0f / (float)steps));
    }
    atomic_max(stats + 4, longest);
    for (int k = 0; k < LENS_SIZES; ++k) {
        atomic_add(stats + LENS_STATS + 3 * k, lprop[k]);
        atomic_add(stats + LENS_STATS + 3 * k + 1, lacc[k]);
        atomic_add(stats + LENS_STATS + 3 * k + 2, (uint)(ljump2[k] * 64.0f / (float)steps));
        atomic_add(stats + ANGLE_STATS + 3 * k, aprop[k]);
        atomic_add(stats + ANGLE_STATS + 3 * k + 1, aacc[k]);
        atomic_add(stats + ANGLE_STATS + 3 * k + 2, (uint)(ajump2[k] * 64.0f / (float)steps));
    }
}
