/* mlt.h: Metropolis light transport over paths (Veach and Guibas 1997;
 * Veach 1997 ch. 11): a chain's state is the whole path y1 .. yK (yK on a
 * light, y0 the pinhole; at most MV_MAX_VERTS vertices), mutated by the
 * bidirectional mutation and the lens, caustic and multi-chain perturbations.
 *
 * Measure and contribution. The film point u replaces y1 (as in lens.h:
 * pt's camera weight is 1 per unit film area), so with s_i = f_s(i)
 * |ns.wl| / |ng.wl| (Veach's shading-normal form: the shading cosine where
 * the BSDF scatters, the geometric one where a segment lands) and
 * e(i, i+1) = |ng_i.w| |ng_{i+1}.w| / d^2 (1 for a point light's cosine),
 *   f(y) = prod_{i<K} s_i e(i, i+1) * Le(yK -> yK-1),
 * a vertex that scatters by a delta lobe contributing its throughput rho
 * instead (its delta collapses the next vertex's area integral).
 *
 * Bidirectional mutation (Veach §11.4.1). Positions 0 .. K+1 (K+1: the open
 * light end). Delete the vertices strictly between l and m (ne = m - l
 * edges, 1 <= ne <= MV_NE_MAX, l < K, the place uniform), add na vertices
 * (two-tailed geometric about the number deleted), j of them sampled from
 * y_l toward the light and na - j from y_m toward the camera (j uniform on
 * [0, na]), and connect the two ends: m = K+1 samples a new light point (or,
 * j = na, the camera side must hit an emitter); l = 0 with j >= 1 a new film
 * point (uniform over the film), with j = 0 the camera sees the new y1
 * wherever it lands (light tracing). The density of the new path is
 * T = P_d P_a sum_j P_s(j) p_j, summed over every split that could have built
 * it. The weight of split j, C_j = f / p_j, is what a bidirectional
 * estimator of that split computes (camera-side steps f |ns.wl| / pdf,
 * light-side steps the adjoint f |ns.wl||ng.wc| / (|ng.wl| pdf_rev), delta
 * steps rho over the lobe probability, the connection s e s, the camera's
 * du/dA for j = 0), exact for delta lobes too, so
 *   f(y) / T(x -> y) = R(y) / (P_d P_a),  R = 1 / sum_j P_s(j) / lum C_j,
 * and the acceptance is min(1, R(y) P_d(y) P_a(y) / (R(x) P_d(x) P_a(x)))
 * in luminance, the reverse factors from y's deletion of the new vertices.
 * Factors of kept vertices are common to x and y (only their products'
 * colours matter, for the luminance).
 *
 * Lens perturbation: as lens.h on the full state (film offset 1/r,
 * y1 .. ym retraced with the same delta lobes, y_{m+1} reconnected to the
 * kept y_{m+2}); symmetric, acceptance min(1, F(y)/F(x)). Caustic
 * perturbation of E D S+ L paths: the light's direction turned by a 1/theta
 * angle, the chain retraced, the camera's view of where it lands;
 * acceptance from the light-tracing weights (lens.h). The mixture picks a
 * perturbation with probability `share` when one can move x (no path suits
 * both), else the bidirectional mutation (the selection probability enters
 * its acceptance as (1 - p_sel(y)) / (1 - p_sel(x))). Multi-chain
 * perturbation of E S* D S+ X paths: a lens perturbation to D, the direction
 * leaving D turned likewise and traced through the next delta chain to X,
 * reconnected to the vertex after it; symmetric in (film point, direction
 * at D, the rest), acceptance from f in those coordinates (mv_mchain_value).
 *
 * Seeds (mv_seed): a BDPT sample of one path length per candidate: every
 * split of one camera and one light walk, balance heuristic over the splits,
 * one path kept by its share, energy the sum of the shares. */
#ifndef MLT_MLT_H
#define MLT_MLT_H
#include "lens.h"

#define MV_NE_MAX 6               /* edges a bidirectional mutation deletes, at most */
#define MV_NA_MAX (MV_NE_MAX - 1) /* vertices it adds, at most (the reverse deletes them) */
#define MV_MAX_VERTS 65           /* a path's vertices, at most (max depth 64); seeds build them all privately */
#define MV_SEED_Q 0.6f            /* seed lengths: P(K) = 0.8 (1-q) q^(K-1) / (1 - q^Kmax) + 0.2 / Kmax */

#define PV_DELTA 1                /* the path scatters here by a delta lobe */
#define PV_TRANSMIT 2             /* ... its transmission lobe */
#define PV_PUNCTUAL 4             /* a point or spot light's position */
#define PV_LIGHT 8                /* the light end yK */

/* Storage: a chain's slot is MV_SLOT(K) LightVertex: [0] the header (p.x, p.y
 * the film point, flags the length K), then y1 .. yK, each bd_pack'ed with
 * beta = its emission (the light end) and pad0 = PV_* flags, pad1 = the
 * light index (-1: none). */
static inline int mv_maxv(const Scene* s) { return min(s->info->max_depth + 1, MV_MAX_VERTS); }
static inline int mv_slot(const Scene* s) { return mv_maxv(s) + 1; }

static inline LightVertex mv_pack(const BdVertex* v) {
    BdVertex c = *v;
    c.beta = v->le;
    LightVertex lv = bd_pack(&c);
    lv.pad0 = v->flags;
    lv.pad1 = v->emitter;
    return lv;
}
static inline BdVertex mv_unpack(LightVertex lv) {
    BdVertex v = bd_unpack(lv);
    v.le = lv.beta.xyz;
    v.flags = lv.pad0;
    v.emitter = lv.pad1;
    return v;
}

/* The path y1 .. yK seen through a mutation: x's y1 .. yl, na new vertices,
 * x's ym .. (x's own path: l = K, na = 0). fl_l, fl_r replace the flags of
 * the two kept vertices next to the new ones (their scattering changed). */
typedef struct {
    const __global LightVertex* x;  /* x's y1 at x[0] */
    const BdVertex* z;
    const BdVertex* w;              /* a seed's view (x unused): y1 .. yl = z[0 .. l-1], then w[K - i] (na = 0) */
    int l, na, m, K;
    int fl_l, fl_r;
} PathView;

static inline BdVertex pv_get(const PathView* v, int i) {
    BdVertex b;
    if (v->w) {
        b = i <= v->l ? v->z[i - 1] : v->w[v->K - i];
    } else {
        if (i > v->l && i <= v->l + v->na) return v->z[i - v->l - 1];
        b = mv_unpack(v->x[i <= v->l ? i - 1 : v->m + (i - v->l - v->na - 1) - 1]);
    }
    if (i == v->l) b.flags = v->fl_l;
    if (i == v->l + v->na + 1) b.flags = v->fl_r;
    return b;
}
static inline float3 pv_pos(const Scene* s, const PathView* v, int i) {
    return i == 0 ? s->info->camera.position.xyz : pv_get(v, i).p;
}

/* |n.w| where a segment meets vertex v (1 at a point light). */
static inline float mv_cos(const BdVertex* v, float3 w) { return (v->flags & PV_PUNCTUAL) ? 1.0f : fabs(dot(v->ng, w)); }
static inline float mv_edge(const BdVertex* a, const BdVertex* b) {
    float3 d = b->p - a->p;
    float d2 = dot(d, d);
    if (!(d2 > 0.0f)) return 0.0f;
    float3 w = d * rsqrt(d2);
    return mv_cos(a, w) * mv_cos(b, w) / d2;
}

/* Emission of the light end v toward w. */
static inline float3 mv_le(const Scene* s, const BdVertex* v, float3 w) {
    if (v->flags & PV_PUNCTUAL) {
        float3 L = v->le;
#ifdef HAS_PUNCTUAL_LIGHTS
        const __global Light* l = s->lights + v->emitter;
        if (l->type == LIGHT_SPOT) L *= spot_falloff(l, dot(l->axis.xyz, w));
#endif
        return L;
    }
    return dot(v->ng, w) > 0.0f ? v->le : (float3)(0.0f);
}
/* Density (solid angle) of the light end v emitting toward w, as mv_light_step samples it. */
static inline float mv_emit_dir_pdf(const Scene* s, const BdVertex* v, float3 w) {
    if (v->flags & PV_PUNCTUAL) {
#ifdef HAS_PUNCTUAL_LIGHTS
        const __global Light* l = s->lights + v->emitter;
        if (l->type == LIGHT_SPOT)
            return dot(l->axis.xyz, w) >= l->cos_outer ? 1.0f / (2.0f * MLT_PI * (1.0f - l->cos_outer)) : 0.0f;
#endif
        return 0.25f * MLT_INV_PI;
    }
    return fmax(0.0f, dot(v->ng, w)) * MLT_INV_PI;
}
/* Area density of a new light point v (pick included; punctual: the pick). */
static inline float mv_light_point_pdf(const Scene* s, const BdVertex* v) {
    if (v->emitter < 0) return 0.0f;
    const __global Light* l = s->lights + v->emitter;
    return (v->flags & PV_PUNCTUAL) ? l->pmf : l->pmf / l->area;
}

/* Probability of the delta lobe (flags) leaving direction wo (world) at v. */
static inline float mv_lobe_prob(const BdVertex* v, float3 wo_l, int flags) {
    float3 wo = wo_l, dummy = wo_l;
    float eta = bsdf_orient(&v->bp, &wo, &dummy);
    float3 pr = bsdf_lobe_probs(&v->bp, wo.z, eta);
    return (flags & PV_TRANSMIT) ? pr.z : pr.y;
}

/* The factors of vertex v (not the light end) between wc (toward y_{i-1})
 * and wl (toward y_{i+1}): fs for a connection (0 for delta scattering),
 * fc a camera-side step (sampling wl from wc), fl a light-side step
 * (sampling wc from wl), phi its factor in f with e(i, i+1) left out. */
static inline void mv_factors(const BdVertex* v, float3 wc, float3 wl, float3* fs, float3* fc, float3* fl, float3* phi) {
    float3 zero = (float3)(0.0f);
    *fs = *fc = *fl = *phi = zero;
    if (v->flags & PV_DELTA) {
        float3 t, b;
        make_frame(v->ns, &t, &b);
        float3 lc = to_local(wc, t, b, v->ns), ll = to_local(wl, t, b, v->ns), wi;
        int tr = (v->flags & PV_TRANSMIT) != 0;
        float3 rho = bsdf_delta(&v->bp, lc, tr, &wi);
        if (!bd_nonzero(rho) || dot(wi, ll) < 0.9999f) return;
        *phi = rho;
        float pc = mv_lobe_prob(v, lc, v->flags);
        if (pc > 0.0f) *fc = rho / pc;
        /* importance through the lobe from wl: no radiance scale, Veach's shading factor (as bd_scatter) */
        float3 rl = bsdf_delta(&v->bp, ll, tr, &wi);
        float pl = mv_lobe_prob(v, ll, v->flags);
        if (bd_nonzero(rl) && pl > 0.0f && fabs(lc.z) > 0.0f) {
            if (tr && bsdf_is_solid(&v->bp)) {
                float eta = ll.z > 0.0f ? v->bp.ior : 1.0f / v->bp.ior;
                rl *= eta * eta;
            }
            BdVertex u = *v;
            u.wo = wl;
            *fl = rl * (bd_light_cos(&u, wc) / (fabs(lc.z) * pl));
        }
        return;
    }
    float pf, pr;
    float3 f = bd_eval(v, wc, wl, &pf, &pr);
    if (!bd_nonzero(f)) return;
    float cs = fabs(dot(v->ns, wl)), gl = fabs(dot(v->ng, wl)), gc = fabs(dot(v->ng, wc));
    if (!(gl > 0.0f)) return;
    *fs = f * (cs / gl);
    *phi = *fs;
    if (pf > 0.0f) *fc = f * (cs / pf);
    if (pr > 0.0f) *fl = f * (cs * gc / (gl * pr));
}

/* Keeps a product of many factors in range: c scaled to a largest channel of
 * 1, the scale's log added to *log_scale (paths of 65 vertices have f far
 * below FLT_MIN in a furnace of albedo 0.9). */
static inline float3 mv_renorm(float3 c, float* log_scale) {
    float m = max3(c);
    if (!(m > 0.0f) || !isfinite(m)) return (float3)(0.0f);
    *log_scale += log(m);
    return c / m;
}

/* f's factors of vertices i0 .. i1-1 of the view (each with the edge to its
 * successor; a delta vertex its throughput alone), times the light end's
 * emission when i1 = K; renormalised as it goes (the scale's log added to
 * *log_scale), without visibility (the path's segments are rays it traced). */
static inline float3 mv_span(const Scene* s, const PathView* pv, int i0, int i1, float* log_scale) {
    float3 c = (float3)(1.0f);
    BdVertex v = pv_get(pv, i0);
    for (int i = i0; i < i1; ++i) {
        BdVertex n = pv_get(pv, i + 1);
        float3 wc = normalize(pv_pos(s, pv, i - 1) - v.p), wl = normalize(n.p - v.p);
        float3 fs, fc, fl, phi;
        mv_factors(&v, wc, wl, &fs, &fc, &fl, &phi);
        c = mv_renorm(c * ((v.flags & PV_DELTA) ? phi : phi * mv_edge(&v, &n)), log_scale);
        if (!bd_nonzero(c)) return c;
        v = n;
    }
    if (i1 == pv->K) c = mv_renorm(c * mv_le(s, &v, normalize(pv_pos(s, pv, pv->K - 1) - v.p)), log_scale);
    return c;
}

/* f(y) of the whole path as a colour of largest channel 1 and the log of its scale. */
static inline float3 mv_colour(const Scene* s, const PathView* pv, float* log_scale) {
    *log_scale = 0.0f;
    return mv_span(s, pv, 1, pv->K, log_scale);
}

/* du/dA at film-side vertex v seen by the pinhole (0 if it is off the film,
 * behind the camera or the camera is orthographic): light tracing's camera
 * factor, so that splits that join the camera (j = 0) measure the film as
 * the others do (bd_to_camera: cam_w |ng.w| / d^2). */
static inline float mv_camera_jacobian(const Scene* s, const BdVertex* v, float2* u) {
    Camera c = s->info->camera;
    float cos_cam;
    float fx, fy;
    if (c.orthographic || (v->flags & PV_PUNCTUAL) || !camera_project(c, v->p, &fx, &fy, &cos_cam)) return 0.0f;
    *u = (float2)(fx, fy);
    float3 d = c.position.xyz - v->p;
    float d2 = dot(d, d);
    if (!(d2 > 0.0f)) return 0.0f;
    return fabs(dot(v->ng, d * rsqrt(d2))) / (camera_pixel_area(c) * cos_cam * cos_cam * cos_cam * d2);
}

/* R = 1 / sum_j P_s(j) / lum C_j for the new vertices l+1 .. b-1 of view pv
 * (b = K+1: the light end is new); film_pdf: the density of a new film
 * point (j >= 1; j = 0 joins y1 to the camera, and film_pdf * W * H such
 * proposals are made for one of the others). *col: the colour of f(y) up
 * to a scalar (0 if no split builds y). */
static inline float mv_ratio(const Scene* s, const PathView* pv, int l, int b, float film_pdf, float3* col) {
    float3 zero = (float3)(0.0f);
    *col = zero;
    int K = pv->K, na = b - l - 1, light_new = b == K + 1;
    /* Kept products: y1 .. y_{l-1} (with e up to y_l), and from y_b on. Only
     * their colours matter (their scale is common to x and y, and a seed
     * has none): renormalised as they go. */
    float ls = 0.0f;
    float3 pre = l > 1 ? mv_span(s, pv, 1, l, &ls) : (float3)(1.0f), suf = (float3)(1.0f);
    if (b < K) {
        BdVertex v = pv_get(pv, b), n = pv_get(pv, b + 1);
        suf = mv_edge(&v, &n) * mv_span(s, pv, b + 1, K, &ls);
    }
    if (!bd_nonzero(pre) || !bd_nonzero(suf)) return 0.0f;
    /* Factors of y_l .. y_min(b, K): fc, fl, fs; the light end's emission,
     * its step factor Le |n.w| / pdf_dir and 1 / its point density if new. */
    float3 FC[MV_MAX_VERTS + 2], FL[MV_MAX_VERTS + 2], FS[MV_MAX_VERTS + 2];
    float EDGE[MV_MAX_VERTS + 2];   /* e(i, i+1) */
    int top = min(b, K), lo = max(l, 1);
    float3 le_end = zero, lstep = zero;
    float pa = 1.0f;
    int end_hit_ok = 0, end_sample_ok = 0;
    for (int i = lo; i <= top; ++i) {
        int k = i - l;
        BdVertex v = pv_get(pv, i);
        float3 wc = normalize(pv_pos(s, pv, i - 1) - v.p);
        if (i < K) {
            BdVertex n = pv_get(pv, i + 1);
            float3 wl = normalize(n.p - v.p), phi;
            mv_factors(&v, wc, wl, &FS[k], &FC[k], &FL[k], &phi);
            EDGE[k] = mv_edge(&v, &n);
        } else {
            le_end = mv_le(s, &v, wc);
            float pd = mv_emit_dir_pdf(s, &v, wc);
            lstep = pd > 0.0f ? le_end * (mv_cos(&v, wc) / pd) : zero;
            FS[k] = le_end;
            FC[k] = FL[k] = zero;
            EDGE[k] = 0.0f;
            if (light_new) {
                pa = mv_light_point_pdf(s, &v);
                end_sample_ok = pa > 0.0f;
                end_hit_ok = !(v.flags & PV_PUNCTUAL);
            }
        }
    }
    float cam = 0.0f;
    if (l == 0) {
        FC[0] = (float3)(1.0f / film_pdf);
        BdVertex v1 = pv_get(pv, 1);
        float2 u;
        float npix = (float)(s->info->camera.width * s->info->camera.height);
        cam = mv_camera_jacobian(s, &v1, &u) / (film_pdf * npix);
    }
    float ps = 1.0f / (float)(na + 1), sum = 0.0f;
    for (int j = 0; j <= na; ++j) {
        int c = l + j, d = c + 1;
        float3 C = pre * suf;
        for (int i = l; i < c; ++i) C *= FC[i - l];
        if (c == 0) {
            /* light tracing: y1 seen by the camera */
            if (!(cam > 0.0f)) continue;
            C *= cam * FS[1];
            for (int i = 2; i <= top; ++i) C *= i == K ? lstep : FL[i];
            if (light_new) C /= pa;
        } else if (d > K) {
            /* the camera side hit the light end */
            if (!end_hit_ok) continue;
            C *= le_end;
        } else {
            if (light_new && !end_sample_ok) continue;
            /* the connection y_c -- y_d: s_c e s_d (y_d the light end: its emission) */
            C *= FS[c - l] * EDGE[c - l] * FS[d - l];
            for (int i = d + 1; i <= top; ++i) C *= i == K ? lstep : FL[i - l];
            if (light_new) C /= pa;
        }
        float lc = luminance(C);
        if (!(lc > 0.0f) || !isfinite(lc)) continue;
        sum += ps / lc;
        *col = C;
    }
    return sum > 0.0f ? 1.0f / sum : 0.0f;
}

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

/* ---- Sampling the new vertices ---- */

typedef struct { uint k0, k1, a, b, n, stream; } MvRng;
static inline float4 mv_rand(MvRng* r) {
    Rand4 q = rng4(r->k0, r->k1, r->a, r->b + (r->n++ << 16), 0u, r->stream);
    return (float4)(uint_to_unit(q.x), uint_to_unit(q.y), uint_to_unit(q.z), uint_to_unit(q.w));
}

/* The surface vertex a ray hit (emission toward the ray's origin kept for a light end). */
static inline BdVertex mv_hit(const Scene* s, const Hit* h, float3 o, float3 d) {
    BdVertex v = bd_vertex(s, h, o, d);
    v.flags = 0;
    return v;
}

/* From vertex v (a surface, wo toward the side it was reached from), sample
 * a direction by its BSDF (adjoint = 0 or 1 only changes nothing: BSDF
 * sampling is the same both ways) and trace it; sets v's flags to the lobe
 * taken and *out to the vertex hit. */
static inline int mv_scatter(const Scene* s, BdVertex* v, float3 wo, MvRng* r, BdVertex* out, uint* rays) {
    float4 q = mv_rand(r);
    float3 t, b;
    make_frame(v->ns, &t, &b);
    float3 lo = to_local(wo, t, b, v->ns);
    BsdfSample bs = bsdf_sample_bidir(&v->bp, lo, q.x, q.y, q.z);
    if (!bs.valid) return 0;
    float3 wi = from_local(bs.wi, t, b, v->ns);
    int reflect = bs.wi.z * lo.z > 0.0f;
    float side = dot(wi, v->ng) * dot(wo, v->ng);
    if (reflect ? side <= 0.0f : side >= 0.0f) return 0;
    v->flags = (v->flags & (PV_PUNCTUAL | PV_LIGHT)) | (bs.is_delta ? (PV_DELTA | (reflect ? 0 : PV_TRANSMIT)) : 0);
    float3 o = offset_ray_origin(v->p, dot(wi, v->ng) > 0.0f ? v->ng : -v->ng, s->info->scene_center.w);
    Hit h;
    ++*rays;
    if (!scene_intersect(s, o, wi, INFINITY, &h)) return 0;
    *out = mv_hit(s, &h, o, wi);
    return 1;
}

/* From the light end v, sample an emission direction and trace it. */
static inline int mv_light_step(const Scene* s, const BdVertex* v, MvRng* r, BdVertex* out, uint* rays) {
    float4 q = mv_rand(r);
    float3 d;
    if (v->flags & PV_PUNCTUAL) {
#ifdef HAS_PUNCTUAL_LIGHTS
        const __global Light* l = s->lights + v->emitter;
        if (l->type == LIGHT_SPOT) {
            float ct = 1.0f - q.x * (1.0f - l->cos_outer), st = safe_sqrt(1.0f - ct * ct), phi = 2.0f * MLT_PI * q.y;
            float3 t, bt;
            make_frame(l->axis.xyz, &t, &bt);
            d = from_local((float3)(st * cos(phi), st * sin(phi), ct), t, bt, l->axis.xyz);
        } else
#endif
            d = bd_uniform_sphere(q.x, q.y);
    } else {
        float3 t, bt;
        make_frame(v->ng, &t, &bt);
        float3 c = sample_cosine_hemisphere(q.x, q.y);
        if (!(c.z > 0.0f)) return 0;
        d = from_local(c, t, bt, v->ng);
    }
    float3 o = (v->flags & PV_PUNCTUAL) ? v->p : offset_ray_origin(v->p, v->ng, s->info->scene_center.w);
    Hit h;
    ++*rays;
    if (!scene_intersect(s, o, d, INFINITY, &h)) return 0;
    *out = mv_hit(s, &h, o, d);
    return 1;
}

/* A new light end: a light picked by power, a point on it. */
static inline int mv_light_point(const Scene* s, MvRng* r, BdVertex* out) {
    if (s->info->num_lights == 0) return 0;
    float4 q = mv_rand(r);
    int li = pick_light(s, q.x);
    const __global Light* l = s->lights + li;
    BdVertex v;
    v.emitter = li;
    v.flags = PV_LIGHT;
    v.dvcm = v.dvc = 0.0f;
    v.spec = 0;
    v.beta = (float3)(0.0f);
    v.wo = (float3)(0.0f);
    BsdfParams none = {(float3)(0.0f), (float3)(0.0f), 0.0f, 1.0f, 0.0f, 1.5f, 0.0f, 0, 0};
    v.bp = none;
    if (l->type == LIGHT_AREA) {
        float2 b = sample_triangle(q.y, q.z);
        v.p = l->p0.xyz * (1.0f - b.x - b.y) + l->p1.xyz * b.x + l->p2.xyz * b.y;
        v.ng = v.ns = l->axis.xyz;
        v.le = area_light_radiance(s, l, b);
        *out = v;
        return bd_nonzero(v.le);  /* no BSDF: a light end never becomes a scattering vertex (mv_places) */
    }
#ifdef HAS_PUNCTUAL_LIGHTS
    if (l->type == LIGHT_POINT || l->type == LIGHT_SPOT) {
        v.p = l->p0.xyz;
        v.ng = v.ns = (float3)(0.0f);
        v.le = l->radiance.xyz;
        v.flags |= PV_PUNCTUAL;
        *out = v;
        return 1;
    }
#endif
    return 0;  /* distant lights and the sky: not in mlt's path space (the host refuses such scenes) */
}


/* ---- Building a proposal ---- */

/* Leading delta vertices of the path, if the lens perturbation can move it
 * (at most PS_MAX_SPEC of them, then a non-delta vertex or a light end the
 * camera can hit, then the light end or a non-delta vertex); else -1. */
static inline int mv_lens_m(const PathView* pv) {
    int K = pv->K, m = 0;
    while (m < K && (pv_get(pv, m + 1).flags & PV_DELTA)) ++m;
    if (m > PS_MAX_SPEC || m + 1 > K) return -1;
    if (m + 1 == K) return (pv_get(pv, K).flags & PV_PUNCTUAL) ? -1 : m;
    if (m + 2 < K && (pv_get(pv, m + 2).flags & PV_DELTA)) return -1;
    return m;
}
/* Caustic perturbation (Veach §11.4.3) on the full state: paths E D S^m L,
 * 1 <= m <= PS_MAX_SPEC, L on an area light; returns m or -1. */
static inline int mv_caustic_m(const PathView* pv) {
    int K = pv->K, m = K - 2;
    if (m < 1 || m > PS_MAX_SPEC) return -1;
    if ((pv_get(pv, K).flags & PV_PUNCTUAL) || (pv_get(pv, 1).flags & PV_DELTA)) return -1;
    for (int i = 2; i < K; ++i)
        if (!(pv_get(pv, i).flags & PV_DELTA)) return -1;
    return m;
}

/* Multi-chain perturbation (Veach §11.4.4) of paths E S^m1 D S^m2 X, 1 <= m2,
 * m1, m2 <= PS_MAX_SPEC, that neither other perturbation moves: X the light
 * end (an area light), or a non-delta vertex followed by the light end or
 * another non-delta vertex. Returns m1 + 16 m2, or -1. */
static inline int mv_mchain_m(const PathView* pv) {
    int K = pv->K, m1 = 0, m2 = 0;
    while (m1 < K && (pv_get(pv, m1 + 1).flags & PV_DELTA)) ++m1;
    if (m1 > PS_MAX_SPEC || m1 + 2 > K) return -1;
    while (m1 + 2 + m2 <= K && (pv_get(pv, m1 + 2 + m2).flags & PV_DELTA)) ++m2;
    int n = m1 + m2 + 2;  /* X's index */
    if (m2 < 1 || m2 > PS_MAX_SPEC || n > K) return -1;
    if (n == K) return (pv_get(pv, K).flags & PV_PUNCTUAL) ? -1 : m1 + 16 * m2;
    if (n + 1 < K && (pv_get(pv, n + 1).flags & PV_DELTA)) return -1;
    return m1 + 16 * m2;
}

/* The perturbation that moves path pv (no path suits two): 1 lens, 2
 * caustic, 3 multi-chain, 0 none; *code its parameter. */
static inline int mv_pert_kind(const PathView* pv, int* code) {
    if ((*code = mv_lens_m(pv)) >= 0) return 1;
    if ((*code = mv_caustic_m(pv)) >= 0) return 2;
    if ((*code = mv_mchain_m(pv)) >= 0) return 3;
    return 0;
}

/* The mixture's probability of a perturbation at path pv, the rest going to
 * the bidirectional mutation. */
static inline float mv_pert_sel(const PathView* pv, float share) {
    int code;
    return mv_pert_kind(pv, &code) ? share : 0.0f;
}

/* The whole path as a view. */
static inline PathView mv_self(const __global LightVertex* xv, int K) {
    PathView v;
    v.x = xv; v.z = 0; v.w = 0; v.l = K; v.na = 0; v.m = K + 1; v.K = K;
    v.fl_l = K >= 1 ? xv[K - 1].pad0 : 0;
    v.fl_r = 0;
    return v;
}

/* Sets the flags of view vertex i (a kept boundary vertex or a new one). */
static inline void pv_set_flags(PathView* pv, BdVertex* z, int i, int flags) {
    if (i == pv->l) pv->fl_l = flags;
    else if (i == pv->l + pv->na + 1) pv->fl_r = flags;
    else z[i - pv->l - 1].flags = flags;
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
    /* camera side: y_{l+1} .. y_{l+j} */
    for (int t = 0; t < j; ++t) {
        int i = l + t;  /* the sampling vertex */
        if (i == 0) {
            float4 q = mv_rand(r);
            *u = (float2)(box.x + q.x * box.z, box.y + q.y * box.w);
            float3 o, d = camera_ray(s->info->camera, u->x, u->y, &o);
            Hit h;
            ++*rays;
            if (!scene_intersect(s, o, d, INFINITY, &h)) return 0;
            z[0] = mv_hit(s, &h, o, d);
            continue;
        }
        BdVertex v = pv_get(y, i);
        float3 wo = normalize(pv_pos(s, y, i - 1) - v.p);
        if (!mv_scatter(s, &v, wo, r, &z[t], rays)) return 0;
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
            float3 wo = normalize(pv_pos(s, y, i + 1) - v.p);
            if (!mv_scatter(s, &v, wo, r, &out, rays)) return 0;
            pv_set_flags(y, z, i, v.flags);
        }
        z[i - l - 2] = out;
    }
    if (light_new && j == na) {
        /* the camera side ends on an emitter */
        BdVertex e = z[na - 1];
        if (!bd_nonzero(e.le)) return 0;
        z[na - 1].flags = PV_LIGHT;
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
    return bd_visible(s, a.p, a.ng, b.p, (b.flags & PV_PUNCTUAL) ? (float3)(0.0f) : b.ng, rays);
}

/* The Metropolis-Hastings ratio T(to -> from) f(to) / (T(from -> to) f(from))
 * of a bidirectional mutation from path `from` (a view of it whole) to path
 * `to` (a view over from's vertices with l+1 .. m-1 replaced by to's new
 * ones), before the min(1, .); 0 if the move cannot be undone or builds
 * nothing. *col_to: to's colour up to a scalar. */
static inline float mv_bidir_ratio(const Scene* s, const PathView* from, const PathView* to, int l, int m, float lens_p,
                                   float3* col_to) {
    const Camera c = s->info->camera;
    int maxv = mv_maxv(s), K = from->K, Ky = to->K, na = to->na, nd = m - l - 1;
    float fp = 1.0f / ((float)c.width * (float)c.height);
    float Ry = mv_ratio(s, to, l, l + na + 1, fp, col_to);
    if (!(Ry > 0.0f)) return 0.0f;
    float3 cx;
    float Rx = mv_ratio(s, from, l, m, fp, &cx);
    float fwd = Rx * mv_pd(K, l, m) * mv_pa(K, l, m, maxv, na) * (1.0f - mv_pert_sel(from, lens_p));
    float rev = Ry * mv_pd(Ky, l, l + na + 1) * mv_pa(Ky, l, l + na + 1, maxv, nd) * (1.0f - mv_pert_sel(to, lens_p));
    if (!(fwd > 0.0f)) return 0.0f;  /* no split rebuilds from's segment: the move cannot be undone */
    float a = rev / fwd;
    return isfinite(a) ? a : 0.0f;
}

/* The bidirectional mutation of x (K vertices, film point ux): builds y and
 * returns the acceptance (0: rejected outright); *l, *m the deletion. */
static inline float mv_bidir(const Scene* s, const __global LightVertex* xv, int K, float2 ux, float lens_p, MvRng* r,
                             BdVertex* z, PathView* y, float2* uy, float3* col_y, int* lo, int* mo, uint* rays) {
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
    return fmin(1.0f, mv_bidir_ratio(s, &xs, y, l, m, lens_p, col_y));
}

/* The camera ray through film point v retraced through x's first m delta
 * lobes (x's flags) into z[0 .. m]; z[m] is where it lands (its flags left
 * to the caller). 0 if a ray misses or a lobe does not scatter. */
static inline int mv_camera_retrace(const Scene* s, const __global LightVertex* xv, int m, float2 v, BdVertex* z,
                                    uint* rays) {
    float3 o, d = camera_ray(s->info->camera, v.x, v.y, &o);
    for (int i = 0; i <= m; ++i) {
        Hit h;
        ++*rays;
        if (!scene_intersect(s, o, d, INFINITY, &h)) return 0;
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
    if (!mv_camera_retrace(s, xv, m, v, z, rays)) return 0.0f;
    if (m + 1 == K) {
        if (!bd_nonzero(z[m].le)) return 0.0f;
        z[m].flags = PV_LIGHT;
    } else {
        BdVertex b = pv_get(y, m + 2);
        if (!bd_visible(s, z[m].p, z[m].ng, b.p, (b.flags & PV_PUNCTUAL) ? (float3)(0.0f) : b.ng, rays)) return 0.0f;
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
        float3 wl = normalize(nx.p - v.p);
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
    mv_factors(&y, wx, normalize(pv_pos(s, pv, n + 2) - y.p), &fs, &fc, &fl, &phi);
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
        if (!bd_visible(s, z[n - 1].p, z[n - 1].ng, b.p, (b.flags & PV_PUNCTUAL) ? (float3)(0.0f) : b.ng, rays))
            return 0.0f;
    }
    *col_y = mv_mchain_value(s, y, m1, m2, rest);
    float Fy = luminance(*col_y), a = Fy / Fx;
    return (Fy > 0.0f && isfinite(a)) ? a : 0.0f;
}

/* Writes y (viewed over x's vertices) into x's slot. */
static inline void mv_commit(__global LightVertex* xv, int K, const PathView* y) {
    int shift = (y->l + y->na + 1) - y->m, n = K - y->m + 1;
    if (shift > 0)
        for (int t = n - 1; t >= 0; --t) xv[y->m - 1 + t + shift] = xv[y->m - 1 + t];
    else if (shift < 0)
        for (int t = 0; t < n; ++t) xv[y->m - 1 + t + shift] = xv[y->m - 1 + t];
    for (int i = 0; i < y->na; ++i) xv[y->l + i] = mv_pack(&y->z[i]);
    if (y->l >= 1) xv[y->l - 1].pad0 = y->fl_l;
    if (y->m <= K) xv[y->l + y->na].pad0 = y->fl_r;
}

/* Seed candidate `pix` of a generation: a length K (P(K)), one camera walk
 * z1 .. zK from a film point in the pixel and one light walk w0 .. w_{K-1}
 * from a light point, and every split j of them: camera prefix z1 .. zj,
 * connected to w_{K-j-1} .. w0 (j = K: zK is on an emitter; j = 0: the
 * camera sees w_{K-1}, wherever on the film). Split j builds
 * path x_j with balance weight p_j / sum p, so its share of the estimate is
 * R(x_j) / n (mv_ratio, P_s = 1/n); the energy is the sum over the splits
 * over P(K), and one x_j is kept in a (ordered y1 .. yK), picked with
 * probability proportional to its share. Film density 1 in its pixel. 0 if
 * none. Deterministic in r, so a chain can replay it. The kept path is a
 * view over the two walks (no third copy: private memory is scarce on GPUs). */
static inline int mv_assemble(const Scene* s, const BdVertex* z, int nz, const BdVertex* w, int nw, int K, int j,
                              PathView* a, float2* u, uint* rays) {
    int ns = K - j;
    if (j > nz || ns > nw) return 0;
    a->x = 0; a->z = z; a->w = w;  /* y_i = w[K - i] for i > j: the light walk reversed */
    a->l = j; a->na = 0; a->m = j + 1; a->K = K;
    a->fl_l = j >= 1 ? z[j - 1].flags : 0;
    a->fl_r = ns >= 1 ? w[ns - 1].flags : 0;
    if (j == 0) {
        /* light tracing: the camera sees y1 */
        if (K > 1) a->fl_r = 0;
        BdVertex b = pv_get(a, 1);
        if (!(mv_camera_jacobian(s, &b, u) > 0.0f)) return 0;
        return bd_visible(s, b.p, b.ng, s->info->camera.position.xyz, (float3)(0.0f), rays);
    }
    if (ns == 0) {
        if (!bd_nonzero(z[K - 1].le)) return 0;
        a->fl_l = PV_LIGHT;
        return 1;
    }
    /* the connection y_j -- y_{j+1}: both scatter smoothly there */
    a->fl_l = 0;
    if (j < K - 1) a->fl_r = 0;
    BdVertex c = pv_get(a, j), b = pv_get(a, j + 1);
    return bd_visible(s, c.p, c.ng, b.p, (b.flags & PV_PUNCTUAL) ? (float3)(0.0f) : b.ng, rays);
}

static inline float mv_seed(const Scene* s, int pix, MvRng* r, BdVertex* z, BdVertex* w, PathView* a, float2* u,
                            int* Kout, float3* col_pick, uint* rays) {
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
        if (scene_intersect(s, o, d, INFINITY, &h)) {
            z[0] = mv_hit(s, &h, o, d);
            nz = 1;
            while (nz < K) {
                float3 wo = normalize((nz >= 2 ? z[nz - 2].p : c.position.xyz) - z[nz - 1].p);
                if (!mv_scatter(s, &z[nz - 1], wo, r, &z[nz], rays)) break;
                ++nz;
            }
        }
    }
    /* the light walk (K vertices serve the split j = 0) */
    if (mv_light_point(s, r, &w[0])) {
        nw = 1;
        while (nw < K) {
            int ok;
            if (nw == 1) ok = mv_light_step(s, &w[0], r, &w[1], rays);
            else ok = mv_scatter(s, &w[nw - 1], normalize(w[nw - 2].p - w[nw - 1].p), r, &w[nw], rays);
            if (!ok) break;
            ++nw;
        }
    }
    float sum = 0.0f, n = (float)(K + 1);
    int pick = -1;
    float4 g = mv_rand(r);
    float2 uc = *u;  /* the camera walk's film point (splits j >= 1) */
    for (int j = 0; j <= K; ++j) {
        float2 uj = uc;
        if (!mv_assemble(s, z, nz, w, nw, K, j, a, &uj, rays)) continue;
        float3 col;
        float e = mv_ratio(s, a, 0, K + 1, 1.0f, &col) / (n * prob);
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
 * slot's vertices xv; returns its length K (0: no seed path). */
static inline int mv_seed_into(const Scene* s, int pix, MvRng* r, BdVertex* z, __global LightVertex* xv, float2* u,
                               uint* rays) {
    BdVertex w[MV_MAX_VERTS];
    PathView a;
    int K = 0;
    float3 col;
    if (!(mv_seed(s, pix, r, z, w, &a, u, &K, &col, rays) > 0.0f)) return 0;
    for (int i = 1; i <= K; ++i) {
        BdVertex v = pv_get(&a, i);
        xv[i - 1] = mv_pack(&v);
    }
    return K;
}

#endif
