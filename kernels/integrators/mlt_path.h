/* mlt_path.h: the state of mlt's chains (mlt.h) and what every mutation
 * family shares: the path's storage and views, its contribution and the
 * bidirectional weight R (mv_ratio), sampling new vertices, which
 * perturbation can move a path, and writing the accepted path back. */
#ifndef MLT_MLT_PATH_H
#define MLT_MLT_PATH_H
#include "lens.h"

#define MV_NE_MAX 6               /* edges a bidirectional mutation deletes, at most */
#define MV_NA_MAX (MV_NE_MAX - 1) /* vertices it adds, at most (the reverse deletes them) */
#define MV_MAX_VERTS 65           /* private scratch: a proposal's new vertices, at most (a path itself may be as
                                     long as the depth: its vertices, a seed's walks and mv_ratio's factors
                                     live in global memory sized to it) */
#define MV_SEED_Q 0.6f            /* seed lengths: P(K) = 0.8 (1-q) q^(K-1) / (1 - q^Kmax) + 0.2 / Kmax */

#define PV_DELTA 1                /* the path scatters here by a delta lobe */
#define PV_TRANSMIT 2             /* ... its transmission lobe */
#define PV_PUNCTUAL 4             /* a point or spot light's position */
#define PV_LIGHT 8                /* the light end yK */
#define PV_INFINITE 16            /* ... at infinity (the sky, a map, a distant light): ng = ns = w, the unit
                                     direction from the scene toward it; p a point far along w (nothing measures
                                     from it) */

/* Storage: a chain's slot is mv_slot LightVertex: [0] the header (p.x, p.y
 * the film point, flags the length K), then y1 .. yK, each bd_pack'ed with
 * beta = its emission (the light end) and pad0 = PV_* flags, pad1 = the
 * light index (-1: none). Scratch in global memory, per work item: mv_ratio's
 * factors (mv_ratio_lv LightVertex: three arrays of maxv + 2 float4), and for
 * a seed the light walk (maxv; the camera walk goes in the slot) or, in the
 * seed kernel, both walks. A chain's stride is mv_chain_lv; a seed candidate's
 * mv_seed_lv. The host sizes its buffers by the same formulas
 * (energy_chains.cpp mlt_layout). */
static inline int mv_maxv(const Scene* s) { return s->info->max_depth + 1; }
static inline int mv_slot(const Scene* s) { return mv_maxv(s) + 1; }
static inline int mv_ratio_lv(const Scene* s) { return (3 * (mv_maxv(s) + 2) + 7) / 8; }
static inline int mv_chain_lv(const Scene* s) { return mv_slot(s) + mv_maxv(s) + mv_ratio_lv(s); }
static inline int mv_seed_lv(const Scene* s) { return 2 * mv_maxv(s) + mv_ratio_lv(s); }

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
    const __global LightVertex* w;  /* a seed's view (z unused): y1 .. yl = x[0 .. l-1] (the camera walk), then
                                       w[K - i] (the light walk reversed; na = 0) */
    int l, na, m, K;
    int fl_l, fl_r;
} PathView;

static inline BdVertex pv_get(const PathView* v, int i) {
    BdVertex b;
    if (v->w) {
        b = mv_unpack(i <= v->l ? v->x[i - 1] : v->w[v->K - i]);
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

/* |n.w| where a segment meets vertex v (1 at a point light and at infinity). */
static inline float mv_cos(const BdVertex* v, float3 w) {
    return (v->flags & (PV_PUNCTUAL | PV_INFINITE)) ? 1.0f : fabs(dot(v->ng, w));
}
/* The unit direction from vertex a toward vertex b (b at infinity: its direction). */
static inline float3 mv_dir(const BdVertex* a, const BdVertex* b) {
    return (b->flags & PV_INFINITE) ? b->ng : normalize(b->p - a->p);
}
/* e(a, b); toward an end at infinity the path's measure there is solid angle: |ng_a.w| alone. */
static inline float mv_edge(const BdVertex* a, const BdVertex* b) {
    if (b->flags & PV_INFINITE) return fabs(dot(a->ng, b->ng));
    float3 d = b->p - a->p;
    float d2 = dot(d, d);
    if (!(d2 > 0.0f)) return 0.0f;
    float3 w = d * rsqrt(d2);
    return mv_cos(a, w) * mv_cos(b, w) / d2;
}

/* Emission of the light end v toward w. */
static inline float3 mv_le(const Scene* s, const BdVertex* v, float3 w) {
    if (v->flags & PV_INFINITE) return v->le;  /* the radiance along its direction, or a distant light's irradiance */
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
/* Density (solid angle) of the light end v emitting toward w, as mv_light_step samples it; at infinity
 * the density of the ray's origin on the disk of the scene's bounding radius facing it (projected area). */
static inline float mv_emit_dir_pdf(const Scene* s, const BdVertex* v, float3 w) {
    if (v->flags & PV_INFINITE) {
        float r = s->info->scene_center.w;
        return 1.0f / (MLT_PI * r * r);
    }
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
/* Area density of a new light point v (pick included; punctual and distant: the pick; the sky and maps:
 * the pick times the solid-angle density of its direction, bd_env_emit_pdf). */
static inline float mv_light_point_pdf(const Scene* s, const BdVertex* v) {
    if (v->emitter < 0) return 0.0f;
    const __global Light* l = s->lights + v->emitter;
    if (v->flags & PV_PUNCTUAL) return l->pmf;
#ifdef HAS_ENV_LIGHT
    if (v->flags & PV_INFINITE) return l->pmf * bd_env_emit_pdf(l, s->env, v->ng);
#endif
    return l->pmf / l->area;
}

/* Shadow ray between path vertices a (a surface) and b (a surface, a punctual light or at infinity). */
static inline int mv_visible(const Scene* s, const BdVertex* a, const BdVertex* b, uint* rays) {
    if (b->flags & PV_INFINITE) return bd_visible_inf(s, a->p, a->ng, b->ng, rays);
    return bd_visible(s, a->p, a->ng, b->p, (b->flags & PV_PUNCTUAL) ? (float3)(0.0f) : b->ng, rays);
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
        float3 wc = normalize(pv_pos(s, pv, i - 1) - v.p), wl = mv_dir(&v, &n);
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
    if (c.orthographic || (v->flags & (PV_PUNCTUAL | PV_INFINITE)) || !camera_project(c, v->p, &fx, &fy, &cos_cam)) return 0.0f;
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
static inline float mv_ratio(const Scene* s, const PathView* pv, int l, int b, float film_pdf, __global float4* rs,
                             float3* col) {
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
    /* Factors of y_l .. y_min(b, K): fc, fl, fs (in global scratch rs: a seed's
     * run over the whole path); the light end's emission, its step factor
     * Le |n.w| / pdf_dir and 1 / its point density if new. */
    int nf = mv_maxv(s) + 2;
    __global float4* FC = rs;
    __global float4* FL = rs + nf;
    __global float4* FS = rs + 2 * nf;  /* w: e(i, i+1) */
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
            float3 wl = mv_dir(&v, &n), phi, fs, fc, fl;
            mv_factors(&v, wc, wl, &fs, &fc, &fl, &phi);
            FS[k] = (float4)(fs, mv_edge(&v, &n));
            FC[k] = (float4)(fc, 0.0f);
            FL[k] = (float4)(fl, 0.0f);
        } else {
            le_end = mv_le(s, &v, wc);
            float pd = mv_emit_dir_pdf(s, &v, wc);
            lstep = pd > 0.0f ? le_end * (mv_cos(&v, wc) / pd) : zero;
            FS[k] = (float4)(le_end, 0.0f);
            FC[k] = FL[k] = (float4)(0.0f);
            if (light_new) {
                pa = mv_light_point_pdf(s, &v);
                end_sample_ok = pa > 0.0f;
                end_hit_ok = !(v.flags & PV_PUNCTUAL);
            }
        }
    }
    float cam = 0.0f;
    if (l == 0) {
        FC[0] = (float4)(1.0f / film_pdf);
        BdVertex v1 = pv_get(pv, 1);
        float2 u;
        float npix = (float)(s->info->camera.width * s->info->camera.height);
        cam = mv_camera_jacobian(s, &v1, &u) / (film_pdf * npix);
    }
    float ps = 1.0f / (float)(na + 1), sum = 0.0f;
    for (int j = 0; j <= na; ++j) {
        int c = l + j, d = c + 1;
        float3 C = pre * suf;
        for (int i = l; i < c; ++i) C *= FC[i - l].xyz;
        if (c == 0) {
            /* light tracing: y1 seen by the camera */
            if (!(cam > 0.0f)) continue;
            C *= cam * FS[1].xyz;
            for (int i = 2; i <= top; ++i) C *= i == K ? lstep : FL[i].xyz;
            if (light_new) C /= pa;
        } else if (d > K) {
            /* the camera side hit the light end */
            if (!end_hit_ok) continue;
            C *= le_end;
        } else {
            if (light_new && !end_sample_ok) continue;
            /* the connection y_c -- y_d: s_c e s_d (y_d the light end: its emission) */
            C *= FS[c - l].xyz * FS[c - l].w * FS[d - l].xyz;
            for (int i = d + 1; i <= top; ++i) C *= i == K ? lstep : FL[i - l].xyz;
            if (light_new) C /= pa;
        }
        float lc = luminance(C);
        if (!(lc > 0.0f) || !isfinite(lc)) continue;
        sum += ps / lc;
        *col = C;
    }
    return sum > 0.0f ? 1.0f / sum : 0.0f;
}

/* ---- Sampling the new vertices ---- */

typedef struct { uint k0, k1, a, b, n, stream; } MvRng;
static inline float4 mv_rand(MvRng* r) {
    /* n's high half in the dim word: a seed of K vertices draws about 2K + 4 numbers, past 65535 at depth 32765 */
    uint n = r->n++;
    Rand4 q = rng4(r->k0, r->k1, r->a, r->b + (n << 16), n >> 16, r->stream);
    return (float4)(uint_to_unit(q.x), uint_to_unit(q.y), uint_to_unit(q.z), uint_to_unit(q.w));
}

/* The surface vertex a ray hit (emission toward the ray's origin kept for a light end). */
static inline BdVertex mv_hit(const Scene* s, const Hit* h, float3 o, float3 d) {
    BdVertex v = bd_vertex(s, h, o, d);
    v.flags = 0;
    return v;
}

/* A light end vertex with no position, BSDF or emission yet: light li. */
static inline BdVertex mv_light_blank(int li) {
    BdVertex v;
    v.emitter = li;
    v.material = -1;
    v.flags = PV_LIGHT;
    v.dvcm = v.dvc = 0.0f;
    v.spec = 0;
    v.beta = v.wo = v.le = (float3)(0.0f);
    BsdfParams none = {(float3)(0.0f), (float3)(0.0f), 0.0f, 1.0f, 0.0f, 1.5f, 0.0f, 0, 0};
    v.bp = none;
    return v;
}
/* The end at infinity along unit direction w of light li with emission le. */
static inline BdVertex mv_infinite_end(const Scene* s, int li, float3 w, float3 le, int delta) {
    BdVertex v = mv_light_blank(li);
    v.flags |= PV_INFINITE | (delta ? PV_PUNCTUAL : 0);
    v.ng = v.ns = w;
    v.p = s->info->scene_center.xyz + w * (2.0f * s->info->scene_center.w);
    v.le = le;
    return v;
}
/* A ray along d that left the scene, as the path's light end: the sky or map along d (0 if none or black). */
static inline int mv_escape(const Scene* s, float3 d, BdVertex* out) {
#ifdef HAS_ENV_LIGHT
    const __global Light* l = scene_env(s);
    if (!l) return 0;
    *out = mv_infinite_end(s, s->info->num_lights - 1, d, env_radiance(l, s->env, d), 0);
    return bd_nonzero(out->le);
#else
    return 0;
#endif
}

/* From vertex v (a surface, wo toward the side it was reached from), sample
 * a direction by its BSDF (adjoint = 0 or 1 only changes nothing: BSDF
 * sampling is the same both ways) and trace it; sets v's flags to the lobe
 * taken and *out to the vertex hit (end = 1: the new vertex is the path's
 * light end, and a ray that leaves the scene ends on the sky). */
static inline int mv_scatter(const Scene* s, BdVertex* v, float3 wo, MvRng* r, BdVertex* out, int end, uint* rays) {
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
    if (!scene_intersect(s, o, wi, INFINITY, &h)) return end && mv_escape(s, wi, out);
    *out = mv_hit(s, &h, o, wi);
    return 1;
}

/* From the light end v, sample an emission direction and trace it. */
static inline int mv_light_step(const Scene* s, const BdVertex* v, MvRng* r, BdVertex* out, uint* rays) {
    float4 q = mv_rand(r);
    float3 d, o;
    if (v->flags & PV_INFINITE) {
        /* toward -w from a point of the disk that faces it (bd_light_start's way) */
        d = -v->ng;
        o = bd_disk_origin(s, d, q.x, q.y);
    } else if (v->flags & PV_PUNCTUAL) {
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
        o = v->p;
    } else {
        float3 t, bt;
        make_frame(v->ng, &t, &bt);
        float3 c = sample_cosine_hemisphere(q.x, q.y);
        if (!(c.z > 0.0f)) return 0;
        d = from_local(c, t, bt, v->ng);
        o = offset_ray_origin(v->p, v->ng, s->info->scene_center.w);
    }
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
    BdVertex v = mv_light_blank(li);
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
    if (l->type == LIGHT_DIRECTIONAL) {
        /* p0: the direction the light travels */
        *out = mv_infinite_end(s, li, -l->p0.xyz, l->radiance.xyz, 1);
        return bd_nonzero(out->le);
    }
#endif
#ifdef HAS_ENV_LIGHT
    if (l->type == LIGHT_ENV) {
        /* a direction by the map's importance (uniform for a uniform sky): mv_light_point_pdf */
        float3 d = bd_uniform_sphere(q.y, q.z);
        float pd = l->env_width == 0 ? 0.25f * MLT_INV_PI : env_sample(l, s->env, (float3)(0.0f, 1.0f, 0.0f), q.y, q.z, &d);
        if (!(pd > 0.0f)) return 0;
        *out = mv_infinite_end(s, li, d, env_radiance(l, s->env, d), 0);
        return bd_nonzero(out->le);
    }
#endif
    return 0;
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
    /* not from a light at infinity: turning its direction would move the whole beam, not one path */
    if ((pv_get(pv, K).flags & (PV_PUNCTUAL | PV_INFINITE)) || (pv_get(pv, 1).flags & PV_DELTA)) return -1;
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
    if (n == K) return (pv_get(pv, K).flags & (PV_PUNCTUAL | PV_INFINITE)) ? -1 : m1 + 16 * m2;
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

#endif
