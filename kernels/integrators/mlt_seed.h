/* mlt_seed.h: the seeds of mlt's chains, BDPT samples replayed into a
 * chain's slot (mlt.h). */
#ifndef MLT_MLT_SEED_H
#define MLT_MLT_SEED_H
#include "mlt_path.h"

/* Seed candidate `pix` of a generation: a length K (P(K)), one camera walk
 * z1 .. zK from a film point in the pixel and one light walk w0 .. w_{K-1}
 * from a light point, and every split j of them: camera prefix z1 .. zj,
 * connected to w_{K-j-1} .. w0 (j = K: zK is on an emitter; j = 0: the
 * camera sees w_{K-1}, wherever on the film). Split j builds
 * path x_j with balance weight p_j / sum p, so its share of the estimate is
 * R(x_j) / n (mv_ratio, P_s = 1/n); the energy is the sum over the splits
 * over P(K), and one x_j is kept in a (ordered y1 .. yK), picked with
 * probability proportional to its share. Film density 1 in its pixel. 0 if
 * none. Deterministic in r, so a chain can replay it. The walks are in
 * global memory sized to the depth (z, w: maxv vertices each, packed; rs:
 * mv_ratio's scratch); the kept path is a view over them. */
static inline int mv_assemble(const Scene* s, const __global LightVertex* z, int nz, const __global LightVertex* w, int nw,
                              int K, int j, PathView* a, float2* u, uint* rays) {
    int ns = K - j;
    if (j > nz || ns > nw) return 0;
    a->x = z; a->z = 0; a->w = w;  /* y_i = z[i - 1] for i <= j, w[K - i] for i > j: the light walk reversed */
    a->l = j; a->na = 0; a->m = j + 1; a->K = K;
    a->fl_l = j >= 1 ? z[j - 1].pad0 : 0;
    a->fl_r = ns >= 1 ? w[ns - 1].pad0 : 0;
    if (j == 0) {
        /* light tracing: the camera sees y1 */
        if (K > 1) a->fl_r = 0;
        BdVertex b = pv_get(a, 1);
        if (!(mv_camera_jacobian(s, &b, u) > 0.0f)) return 0;
        return bd_visible(s, b.p, b.ng, s->info->camera.position.xyz, (float3)(0.0f), rays);
    }
    if (ns == 0) {
        if (!bd_nonzero(z[K - 1].beta.xyz)) return 0;  /* its emission (mv_pack) */
        a->fl_l = PV_LIGHT | (z[K - 1].pad0 & PV_INFINITE);
        return 1;
    }
    /* the connection y_j -- y_{j+1}: both scatter smoothly there */
    a->fl_l = 0;
    if (j < K - 1) a->fl_r = 0;
    BdVertex c = pv_get(a, j), b = pv_get(a, j + 1);
    return mv_visible(s, &c, &b, rays);
}

static inline float mv_seed(const Scene* s, int pix, MvRng* r, __global LightVertex* z, __global LightVertex* w,
                            __global float4* rs, PathView* a, float2* u, int* Kout, float3* col_pick, uint* rays) {
    Camera c = s->info->camera;
    int kmax = mv_maxv(s);
    float4 q = mv_rand(r);
    /* K: geometric (short paths carry most light) mixed with uniform (so long ones are seeded too) */
    float Q = MV_SEED_Q, norm = (1.0f - pow(Q, (float)kmax)) / (1.0f - Q);
    int K = 1;
    float pk = 1.0f;
    if (q.z < 0.8f) {
        float t = q.x * norm;
        while (K < kmax && t >= pk) { t -= pk; pk *= Q; ++K; }
    } else {
        K = 1 + min((int)(q.x * (float)kmax), kmax - 1);
        pk = pow(Q, (float)(K - 1));
    }
    float prob = 0.8f * pk / norm + 0.2f / (float)kmax;
    *Kout = K;
    /* the camera walk */
    float4 f = mv_rand(r);
    *u = (float2)((float)(pix % c.width) + f.x, (float)(pix / c.width) + f.y);
    int nz = 0, nw = 0;
    {
        float3 o, d = camera_ray(c, u->x, u->y, &o);
        Hit h;
        ++*rays;
        /* a ray that leaves the scene ends on the sky only as zK (the split j = K); each vertex is
         * stored once its lobe is chosen (mv_scatter sets its flags) */
        BdVertex cur, next;
        if (scene_intersect(s, o, d, INFINITY, &h)) {
            cur = mv_hit(s, &h, o, d);
            nz = 1;
            float3 prev = c.position.xyz;
            while (nz < K) {
                int ok = mv_scatter(s, &cur, normalize(prev - cur.p), r, &next, nz == K - 1, rays);
                if (!ok) break;
                z[nz - 1] = mv_pack(&cur);
                prev = cur.p;
                cur = next;
                ++nz;
            }
            z[nz - 1] = mv_pack(&cur);
        } else if (K == 1 && mv_escape(s, d, &cur)) {
            z[0] = mv_pack(&cur);
            nz = 1;
        }
    }
    /* the light walk (K vertices serve the split j = 0) */
    BdVertex cur, prev, next;
    if (mv_light_point(s, r, &cur)) {
        nw = 1;
        prev = cur;
        while (nw < K) {
            int ok;
            if (nw == 1) ok = mv_light_step(s, &cur, r, &next, rays);
            else ok = mv_scatter(s, &cur, mv_dir(&cur, &prev), r, &next, 0, rays);
            if (!ok) break;
            w[nw - 1] = mv_pack(&cur);
            prev = cur;
            cur = next;
            ++nw;
        }
        w[nw - 1] = mv_pack(&cur);
    }
    float sum = 0.0f, n = (float)(K + 1);
    int pick = -1;
    float4 g = mv_rand(r);
    float2 uc = *u;  /* the camera walk's film point (splits j >= 1) */
    for (int j = 0; j <= K; ++j) {
        float2 uj = uc;
        if (!mv_assemble(s, z, nz, w, nw, K, j, a, &uj, rays)) continue;
        float3 col;
        float e = mv_ratio(s, a, 0, K + 1, 1.0f, rs, &col) / (n * prob);
        if (!(e > 0.0f) || !isfinite(e)) continue;
        sum += e;
        if (g.x * sum < e) {
            pick = j;
            *col_pick = col;
        }
    }
    if (pick < 0) return 0.0f;
    /* the kept split again, viewed by a */
    *u = uc;
    mv_assemble(s, z, nz, w, nw, K, pick, a, u, rays);
    return sum;
}

/* Candidate pix's seed (mv_seed, from the same numbers r) written into a
 * slot's vertices xv, which hold its camera walk meanwhile (w: scratch for
 * the light walk, rs mv_ratio's); returns its length K (0: no seed path). */
static inline int mv_seed_into(const Scene* s, int pix, MvRng* r, __global LightVertex* xv, __global LightVertex* w,
                               __global float4* rs, float2* u, uint* rays) {
    PathView a;
    int K = 0;
    float3 col;
    if (!(mv_seed(s, pix, r, xv, w, rs, &a, u, &K, &col, rays) > 0.0f)) return 0;
    /* in place: y_i for i <= j is xv[i - 1] itself (its flags set again), the rest comes from w */
    for (int i = 1; i <= K; ++i) {
        BdVertex v = pv_get(&a, i);
        xv[i - 1] = mv_pack(&v);
    }
    return K;
}

#endif
