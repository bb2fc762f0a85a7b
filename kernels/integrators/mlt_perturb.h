/* mlt_perturb.h: the lens, caustic and multi-chain perturbations of mlt's
 * paths (mlt.h states their measures and acceptance). */
#ifndef MLT_MLT_PERTURB_H
#define MLT_MLT_PERTURB_H
#include "mlt_path.h"

/* The camera ray through film point v retraced through x's first m delta
 * lobes (x's flags) into z[0 .. m]; z[m] is where it lands (its flags left
 * to the caller; end = 1: z[m] is the light end, the sky where the ray leaves
 * the scene). 0 if a ray misses or a lobe does not scatter. */
static inline int mv_camera_retrace(const Scene* s, const __global LightVertex* xv, int m, int end, float2 v,
                                    BdVertex* z, uint* rays) {
    float3 o, d = camera_ray(s->info->camera, v.x, v.y, &o);
    for (int i = 0; i <= m; ++i) {
        Hit h;
        ++*rays;
        if (!scene_intersect(s, o, d, INFINITY, &h)) return i == m && end && mv_escape(s, d, &z[i]);
        z[i] = mv_hit(s, &h, o, d);
        if (i == m) break;
        int fl = xv[i].pad0;
        z[i].flags = fl;
        float3 wo, wi;
        if (!bd_nonzero(ps_specular_step(s, &z[i], (fl & PV_TRANSMIT) != 0, &o, &d, &wo, &wi))) return 0;
    }
    return 1;
}

/* The lens perturbation of x (m leading delta vertices, F = Fx exp(Lx)) by film offset off. */
static inline float mv_lens(const Scene* s, const __global LightVertex* xv, int K, int m, float2 ux, float Fx, float Lx,
                            float2 off, BdVertex* z, PathView* y, float2* uy, float3* col_y, float* Ly, uint* rays) {
    Camera c = s->info->camera;
    float2 v = ux + off;
    *uy = v;
    if (!(v.x >= 0.0f && v.x < (float)c.width && v.y >= 0.0f && v.y < (float)c.height)) return 0.0f;
    y->x = xv; y->z = z; y->w = 0; y->l = 0; y->na = m + 1; y->m = m + 2; y->K = K;
    y->fl_l = 0;
    y->fl_r = m + 2 <= K ? xv[m + 1].pad0 : 0;
    if (!mv_camera_retrace(s, xv, m, m + 1 == K, v, z, rays)) return 0.0f;
    if (m + 1 == K) {
        /* whatever emitter the camera now sees (an area light or the sky): the state is the film point alone */
        if (!bd_nonzero(z[m].le)) return 0.0f;
        z[m].flags |= PV_LIGHT;
    } else {
        /* a kept end at infinity keeps its direction */
        BdVertex b = pv_get(y, m + 2);
        if (!mv_visible(s, &z[m], &b, rays)) return 0.0f;
    }
    *col_y = mv_colour(s, y, Ly);
    float Fy = luminance(*col_y);
    return (Fy > 0.0f && isfinite(Fy)) ? fmin(1.0f, Fy / Fx * exp(*Ly - Lx)) : 0.0f;
}

/* The caustic path of x (m delta vertices) leaving its light end along w:
 * its light-tracing weight (importance from the light through the same delta
 * lobes to the landing vertex, seen by the camera: the deltas cancel vertex
 * by vertex, lens.h's caustic_eval), its vertices y1 .. yK-1 in z and its
 * film point; 0 if it leaves x's family. */
static inline float3 mv_caustic_eval(const Scene* s, const PathView* x, int m, float3 w, BdVertex* z, float2* u,
                                     uint* rays) {
    float3 zero = (float3)(0.0f);
    BdVertex L = pv_get(x, x->K);
    float cz = dot(L.ng, w);
    if (!(cz > 0.0f)) return zero;  /* one-sided emitter */
    float3 thr = L.le * cz;
    float3 o = offset_ray_origin(L.p, L.ng, s->info->scene_center.w), d = w;
    for (int i = 0; i <= m; ++i) {
        Hit h;
        ++*rays;
        if (!scene_intersect(s, o, d, INFINITY, &h)) return zero;
        BdVertex v = mv_hit(s, &h, o, d);
        int k = m - i;  /* this is y_{k+1} */
        if (i == m) {
            v.beta = thr;
            float fx, fy;
            float3 val = bd_to_camera(s, &v, 0, &fx, &fy, rays);
            z[0] = v;
            *u = (float2)(fx, fy);
            return val;
        }
        int fl = pv_get(x, k + 1).flags;
        v.flags = fl;
        float3 wo, wi;
        float3 rho = ps_specular_step(s, &v, (fl & PV_TRANSMIT) != 0, &o, &d, &wo, &wi);
        if (!bd_nonzero(rho)) return zero;
        if (wi.z * wo.z <= 0.0f && bsdf_is_solid(&v.bp)) {  /* importance: no radiance scale (as bd_scatter) */
            float eta = wo.z > 0.0f ? v.bp.ior : 1.0f / v.bp.ior;
            rho *= eta * eta;
        }
        float cs = fabs(wi.z);
        thr *= rho * (cs > 0.0f ? bd_light_cos(&v, d) / cs : 0.0f);
        z[k] = v;
    }
    return zero;
}

/* The caustic perturbation of x (m delta vertices): the light's direction
 * turned by a 1/theta angle (caustic_dir, symmetric), the chain retraced and
 * the camera's view of where it lands; acceptance min(1, W(y) / W(x)) of the
 * light-tracing weights (lens.h derives it for erpt's state). */
static inline float mv_caustic(const Scene* s, const __global LightVertex* xv, int K, int m, float2 ux, float t2,
                               float u1, float u2, BdVertex* z, PathView* y, float2* uy, float3* col_y, uint* rays) {
    PathView xs = mv_self(xv, K);
    float3 lp = pv_get(&xs, K).p, w = normalize(pv_get(&xs, K - 1).p - lp);
    float2 u0;
    float Wx = luminance(mv_caustic_eval(s, &xs, m, w, z, &u0, rays));
    if (!(Wx > 0.0f) || !isfinite(Wx)) return 0.0f;
    *col_y = mv_caustic_eval(s, &xs, m, caustic_dir(w, t2, u1, u2), z, uy, rays);
    float Wy = luminance(*col_y);
    y->x = xv; y->z = z; y->w = 0; y->l = 0; y->na = K - 1; y->m = K; y->K = K;
    y->fl_l = 0;
    y->fl_r = xv[K - 1].pad0;
    return (Wy > 0.0f && isfinite(Wy)) ? fmin(1.0f, Wy / Wx) : 0.0f;
}

/* f's factors of y1 .. X of an E S^m1 D S^m2 X path in the multi-chain
 * perturbation's coordinates (film point, the direction w leaving D, the
 * vertices after X): the delta throughputs, f_s(D) |ns.w|, and X's emission
 * (X the light end) or s_X e(X, Y). */
static inline float3 mv_mchain_prefix(const Scene* s, const PathView* pv, int m1, int m2) {
    float3 c = (float3)(1.0f);
    int n = m1 + m2 + 2;
    for (int i = 1; i <= n; ++i) {
        BdVertex v = pv_get(pv, i);
        float3 wc = normalize(pv_pos(s, pv, i - 1) - v.p);
        if (i == pv->K) return c * mv_le(s, &v, wc);
        BdVertex nx = pv_get(pv, i + 1);
        float3 wl = mv_dir(&v, &nx);
        float3 fs, fc, fl, phi;
        if (i == m1 + 1) {
            float pf, pr;
            c *= bd_eval(&v, wc, wl, &pf, &pr) * fabs(dot(v.ns, wl));
        } else {
            mv_factors(&v, wc, wl, &fs, &fc, &fl, &phi);
            c *= i == n ? fs * mv_edge(&v, &nx) : phi;
        }
        if (!bd_nonzero(c)) return c;
    }
    return c;
}

/* f of that path in the same coordinates: the prefix times Y's factor toward
 * this path's X (Y the vertex after X: its BSDF, or the light's emission,
 * spot falloff and sidedness included) times rest (the colour from Y's edge
 * on: mv_mchain_rest, common to x and y). */
static inline float3 mv_mchain_value(const Scene* s, const PathView* pv, int m1, int m2, float3 rest) {
    int n = m1 + m2 + 2;
    float3 c = mv_mchain_prefix(s, pv, m1, m2);
    if (n == pv->K || !bd_nonzero(c)) return c;
    /* Y = vertex n + 1, seen from X (mv_mchain_m: Y is not delta) */
    BdVertex y = pv_get(pv, n + 1);
    float3 wx = normalize(pv_pos(s, pv, n) - y.p);
    if (n + 1 == pv->K) return c * mv_le(s, &y, wx) * rest;
    float3 fs, fc, fl, phi;
    BdVertex after = pv_get(pv, n + 2);
    mv_factors(&y, wx, mv_dir(&y, &after), &fs, &fc, &fl, &phi);
    return c * phi * rest;
}

/* The colour of f past the vertex Y after X (n = X's index): Y's edge to its
 * successor and everything from there, which a multi-chain move leaves as
 * it is (renormalised: its scale, common to x and y, is dropped). */
static inline float3 mv_mchain_rest(const Scene* s, const PathView* pv, int n) {
    float ls = 0.0f;
    if (n + 1 >= pv->K) return (float3)(1.0f);
    BdVertex y = pv_get(pv, n + 1), w = pv_get(pv, n + 2);
    return mv_renorm(mv_edge(&y, &w) * mv_span(s, pv, n + 2, pv->K, &ls), &ls);
}

/* The multi-chain perturbation of x (code m1 + 16 m2): a lens perturbation
 * by film offset off through the m1 delta vertices to D, the direction
 * leaving D turned by a 1/theta angle (caustic_dir, symmetric) and traced
 * through the m2 delta vertices with the same lobes to X, X reconnected to
 * the vertex Y after it (or X the light end); Y's own factor is evaluated
 * toward each path's X (it changes with X: a glossy Y's BSDF, a spot's
 * falloff). The move is symmetric in the
 * coordinates of mv_mchain_value: its ratio is F(y)/F(x) in them (returned
 * unclamped, 0 if y is not built; the acceptance is min(1, .)). */
static inline float mv_mchain(const Scene* s, const __global LightVertex* xv, int K, int code, float2 ux, float2 off,
                              float t2, float u1, float u2, BdVertex* z, PathView* y, float2* uy, float3* col_y,
                              uint* rays) {
    Camera c = s->info->camera;
    int m1 = code & 15, m2 = code >> 4, n = m1 + m2 + 2;
    PathView xs = mv_self(xv, K);
    float3 rest = mv_mchain_rest(s, &xs, n);  /* common to x and y */
    float Fx = luminance(mv_mchain_value(s, &xs, m1, m2, rest));
    if (!(Fx > 0.0f) || !isfinite(Fx)) return 0.0f;
    float2 v = ux + off;
    *uy = v;
    if (!(v.x >= 0.0f && v.x < (float)c.width && v.y >= 0.0f && v.y < (float)c.height)) return 0.0f;
    y->x = xv; y->z = z; y->w = 0; y->l = 0; y->na = n < K ? n : K; y->m = y->na + 1; y->K = K;
    y->fl_l = 0;
    y->fl_r = n < K ? xv[n].pad0 : 0;
    float3 o, d = camera_ray(c, v.x, v.y, &o);
    float3 wd = normalize(pv_get(&xs, m1 + 2).p - pv_get(&xs, m1 + 1).p);  /* x's direction leaving D */
    for (int i = 0; i < n; ++i) {
        Hit h;
        ++*rays;
        if (!scene_intersect(s, o, d, INFINITY, &h)) return 0.0f;
        z[i] = mv_hit(s, &h, o, d);
        if (i == n - 1) break;
        if (i == m1) {
            /* D: the turned direction, on the side its lobe allows (bd_eval checks it) */
            z[i].flags = 0;
            d = caustic_dir(wd, t2, u1, u2);
            o = offset_ray_origin(z[i].p, dot(d, z[i].ng) > 0.0f ? z[i].ng : -z[i].ng, s->info->scene_center.w);
            continue;
        }
        int fl = xv[i].pad0;
        z[i].flags = fl;
        float3 wo, wi;
        if (!bd_nonzero(ps_specular_step(s, &z[i], (fl & PV_TRANSMIT) != 0, &o, &d, &wo, &wi))) return 0.0f;
    }
    if (n == K) {
        if (!bd_nonzero(z[n - 1].le)) return 0.0f;
        z[n - 1].flags = PV_LIGHT;
    } else {
        z[n - 1].flags = 0;
        BdVertex b = pv_get(y, n + 1);
        if (!mv_visible(s, &z[n - 1], &b, rays)) return 0.0f;
    }
    *col_y = mv_mchain_value(s, y, m1, m2, rest);
    float Fy = luminance(*col_y), a = Fy / Fx;
    return (Fy > 0.0f && isfinite(a)) ? a : 0.0f;
}

#endif
