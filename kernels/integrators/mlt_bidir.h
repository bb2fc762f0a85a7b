/* mlt_bidir.h: Veach's bidirectional mutation (mlt.h states its density
 * and acceptance): where to delete, how many vertices to add, building y
 * and the ratio. */
#ifndef MLT_MLT_BIDIR_H
#define MLT_MLT_BIDIR_H
#include "mlt_path.h"

/* ---- Probabilities of the bidirectional mutation ---- */

static inline float mv_ne_weight(int ne) { return ne == 2 ? 0.5f : (ne == 1 ? 0.25f : exp2(1.0f - (float)ne)); }

/* Places of a deletion of ne edges: l in [0, K + 1 - ne], but l < K (the
 * light end stays an end: it has no BSDF when it was sampled on a light). */
static inline int mv_places(int K, int ne) { return min(K, K + 2 - ne); }

/* P_d(l, m | K) and its draw. */
static inline float mv_pd(int K, int l, int m) {
    int top = min(K + 1, MV_NE_MAX), ne = m - l;
    if (ne < 1 || ne > top || l >= K) return 0.0f;
    float W = 0.0f;
    for (int n = 1; n <= top; ++n) W += mv_ne_weight(n);
    return mv_ne_weight(ne) / (W * (float)mv_places(K, ne));
}
static inline void mv_draw_delete(int K, float u1, float u2, int* l, int* m) {
    int top = min(K + 1, MV_NE_MAX);
    float W = 0.0f;
    for (int n = 1; n <= top; ++n) W += mv_ne_weight(n);
    float t = u1 * W;
    int ne = top;
    for (int n = 1; n <= top; ++n) {
        t -= mv_ne_weight(n);
        if (t < 0.0f) { ne = n; break; }
    }
    int places = mv_places(K, ne);
    *l = min((int)(u2 * (float)places), places - 1);
    *m = *l + ne;
}
/* P_a(na | nd) for a deletion (l, m) of a K-vertex path, new length at most maxv. */
static inline int mv_na_range(int K, int l, int m, int maxv, int* lo, int* hi) {
    int nd = m - l - 1;
    *lo = (m == K + 1 || nd == 0) ? 1 : 0;
    *hi = min(MV_NA_MAX, maxv - (K - nd));
    return *hi >= *lo;
}
static inline float mv_pa(int K, int l, int m, int maxv, int na) {
    int lo, hi, nd = m - l - 1;
    if (!mv_na_range(K, l, m, maxv, &lo, &hi) || na < lo || na > hi) return 0.0f;
    float W = 0.0f;
    for (int n = lo; n <= hi; ++n) W += exp2(-(float)abs(n - nd));
    return exp2(-(float)abs(na - nd)) / W;
}
static inline int mv_draw_na(int K, int l, int m, int maxv, float u) {
    int lo, hi, nd = m - l - 1;
    if (!mv_na_range(K, l, m, maxv, &lo, &hi)) return -1;
    float W = 0.0f;
    for (int n = lo; n <= hi; ++n) W += exp2(-(float)abs(n - nd));
    float t = u * W;
    for (int n = lo; n <= hi; ++n) {
        t -= exp2(-(float)abs(n - nd));
        if (t < 0.0f) return n;
    }
    return hi;
}

/* Builds y from x (K vertices at xv) by deleting l+1 .. m-1 and adding na
 * vertices, j from the camera side: *y views it, new vertices in z; a new
 * film point (l = 0) is uniform over the box (bx, by, bw, bh). 0 if the
 * sampling fails or the connection is blocked. */
static inline int mv_build(const Scene* s, const __global LightVertex* xv, int K, int l, int m, int na, int j,
                           float4 box, MvRng* r, BdVertex* z, PathView* y, float2* u, uint* rays) {
    y->x = xv; y->z = z; y->w = 0; y->l = l; y->na = na; y->m = m;
    y->K = K - (m - l - 1) + na;
    y->fl_l = l >= 1 ? xv[l - 1].pad0 : 0;
    y->fl_r = m <= K ? xv[m - 1].pad0 : 0;
    int light_new = m == K + 1, Ky = y->K;
    /* camera side: y_{l+1} .. y_{l+j} (a ray that leaves the scene ends on the sky only as the new light end) */
    for (int t = 0; t < j; ++t) {
        int i = l + t, end = light_new && j == na && t == j - 1;  /* the sampling vertex; y_{i+1} is the end */
        if (i == 0) {
            float4 q = mv_rand(r);
            *u = (float2)(box.x + q.x * box.z, box.y + q.y * box.w);
            float3 o, d = camera_ray(s->info->camera, u->x, u->y, &o);
            Hit h;
            ++*rays;
            if (!scene_intersect(s, o, d, INFINITY, &h)) {
                if (!(end && mv_escape(s, d, &z[0]))) return 0;
            } else {
                z[0] = mv_hit(s, &h, o, d);
            }
            continue;
        }
        BdVertex v = pv_get(y, i);
        float3 wo = normalize(pv_pos(s, y, i - 1) - v.p);
        if (!mv_scatter(s, &v, wo, r, &z[t], end, rays)) return 0;
        pv_set_flags(y, z, i, v.flags);
    }
    /* light side: y_{l+na} down to y_{l+j+1} */
    int nl = na - j, t0 = 0;
    if (nl > 0 && light_new) {
        if (!mv_light_point(s, r, &z[na - 1])) return 0;
        t0 = 1;
    }
    for (int t = t0; t < nl; ++t) {
        int i = l + na + 1 - t;  /* the sampling vertex */
        BdVertex v = pv_get(y, i), out;
        if (i == Ky) {
            if (!mv_light_step(s, &v, r, &out, rays)) return 0;
        } else {
            BdVertex after = pv_get(y, i + 1);
            if (!mv_scatter(s, &v, mv_dir(&v, &after), r, &out, 0, rays)) return 0;
            pv_set_flags(y, z, i, v.flags);
        }
        z[i - l - 2] = out;
    }
    if (light_new && j == na) {
        /* the camera side ends on an emitter */
        BdVertex e = z[na - 1];
        if (!bd_nonzero(e.le)) return 0;
        z[na - 1].flags |= PV_LIGHT;  /* PV_INFINITE kept from the escape */
        return 1;
    }
    /* the connection y_c -- y_d; both scatter smoothly there (c = 0: the camera sees y1) */
    int c = l + j, d = c + 1;
    if (c == 0) {
        BdVertex b = pv_get(y, 1);
        if (!(mv_camera_jacobian(s, &b, u) > 0.0f)) return 0;
        if (1 < Ky) pv_set_flags(y, z, 1, b.flags & ~(PV_DELTA | PV_TRANSMIT));
        return bd_visible(s, b.p, b.ng, s->info->camera.position.xyz, (float3)(0.0f), rays);
    }
    BdVertex a = pv_get(y, c), b = pv_get(y, d);
    if (c < Ky) pv_set_flags(y, z, c, a.flags & ~(PV_DELTA | PV_TRANSMIT));
    if (d < Ky) pv_set_flags(y, z, d, b.flags & ~(PV_DELTA | PV_TRANSMIT));
    return mv_visible(s, &a, &b, rays);
}

/* The Metropolis-Hastings ratio T(to -> from) f(to) / (T(from -> to) f(from))
 * of a bidirectional mutation from path `from` (a view of it whole) to path
 * `to` (a view over from's vertices with l+1 .. m-1 replaced by to's new
 * ones), before the min(1, .); 0 if the move cannot be undone or builds
 * nothing. *col_to: to's colour up to a scalar. */
static inline float mv_bidir_ratio(const Scene* s, const PathView* from, const PathView* to, int l, int m, float lens_p,
                                   __global float4* rs, float3* col_to) {
    const Camera c = s->info->camera;
    int maxv = mv_maxv(s), K = from->K, Ky = to->K, na = to->na, nd = m - l - 1;
    float fp = 1.0f / ((float)c.width * (float)c.height);
    float Ry = mv_ratio(s, to, l, l + na + 1, fp, rs, col_to);
    if (!(Ry > 0.0f)) return 0.0f;
    float3 cx;
    float Rx = mv_ratio(s, from, l, m, fp, rs, &cx);
    float fwd = Rx * mv_pd(K, l, m) * mv_pa(K, l, m, maxv, na) * (1.0f - mv_pert_sel(from, lens_p));
    float rev = Ry * mv_pd(Ky, l, l + na + 1) * mv_pa(Ky, l, l + na + 1, maxv, nd) * (1.0f - mv_pert_sel(to, lens_p));
    if (!(fwd > 0.0f)) return 0.0f;  /* no split rebuilds from's segment: the move cannot be undone */
    float a = rev / fwd;
    return isfinite(a) ? a : 0.0f;
}

/* The bidirectional mutation of x (K vertices, film point ux): builds y and
 * returns the acceptance (0: rejected outright); *l, *m the deletion. */
static inline float mv_bidir(const Scene* s, const __global LightVertex* xv, int K, float2 ux, float lens_p, MvRng* r,
                             BdVertex* z, __global float4* rs, PathView* y, float2* uy, float3* col_y, int* lo, int* mo,
                             uint* rays) {
    const Camera c = s->info->camera;
    int maxv = mv_maxv(s);
    float4 q = mv_rand(r);
    int l, m;
    mv_draw_delete(K, q.x, q.y, &l, &m);
    *lo = l;
    *mo = m;
    int na = mv_draw_na(K, l, m, maxv, q.z);
    if (na < 0) return 0.0f;
    int j = min((int)(q.w * (float)(na + 1)), na);
    *uy = ux;
    float4 film = (float4)(0.0f, 0.0f, (float)c.width, (float)c.height);
    if (!mv_build(s, xv, K, l, m, na, j, film, r, z, y, uy, rays)) return 0.0f;
    PathView xs = mv_self(xv, K);
    return fmin(1.0f, mv_bidir_ratio(s, &xs, y, l, m, lens_p, rs, col_y));
}

#endif
