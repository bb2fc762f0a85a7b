/* mnee.h: manifold next-event estimation for pt and bdpt (--mnee on; Hanika, Droske
 * and Fascione 2015, "Manifold Next Event Estimation"). At a non-delta
 * vertex x, the light point y next-event estimation picks (the same three
 * numbers) is also reached through the smooth refractive surfaces the
 * segment x-y crosses: those crossings (the paper's seed) name the chain's
 * surfaces, the chain traced from x toward the first of them is walked on
 * its manifold with x fixed until its last segment meets the light's plane
 * at y (manifold.h's Newton steps through T_1, the end on the plane: a small
 * light seen through glass is missed by most first guesses), then the path
 * is traced from x by the delta lobes and must end on the same light within
 * MNEE_ROOT of y. Its contribution is
 *   f(x) |cos| prod(delta throughputs) Le (dw/dA)(x <- y) / p_A(y),
 * dw/dA the solid angle at x per area at y through the chain (manifold.h
 * mf_dw_da: the generalised geometric term without x's cosine).
 *
 * pt runs it at every non-delta vertex (path.h pt_mnee), bdpt at the camera's
 * first non-delta vertex when delta vertices alone lie before it (bdpt.h
 * bd_mnee: its other strategies build E x S+ L well by light tracing).
 *
 * Unbiased by a partition, and MIS inside it: M(x, y, light) below is deterministic,
 * so every path X = x s_1 .. s_k y is either the one M returns for its own
 * ends (I(X) = 1: MNEE's) or not (I(X) = 0). A BSDF-sampled path reaching a
 * light through refractions from its last non-delta vertex x runs M on its
 * own ends and counts only if M returns another chain or none; so a root M
 * misses (a second solution, a solve that fails) is still found by BSDF
 * sampling, and none is counted twice. On the paths MNEE owns, it and BSDF
 * sampling share by the power heuristic (mnee_mis), which tames MNEE's
 * estimate near a caustic's fold, where dw/dA is unbounded. Chains with a reflection, a mirror or
 * a thin sheet, or a normal-mapped refractor (its derivatives are not the
 * walk's) are never M's: BSDF sampling keeps them all. What is left of bias
 * is M's tolerance: its path ends within MNEE_ROOT of y, not at y, and the
 * BSDF side reruns M from that end, so where M(x, y) and M(x, y') differ (a
 * crossing's silhouette, a fold's basins) a path can be counted by both or
 * neither. Scenes with alpha blending (a stochastic test per ray: M and the
 * BSDF path would see different scenes) do not get MNEE (render.cpp). */
#ifndef MLT_MNEE_H
#define MLT_MNEE_H
#include "manifold_scene.h"

#define MNEE_MAX_SPEC 4     /* refractions between x and the light, at most */
#define MNEE_MAX_ITER 10    /* the walk's steps, at most (fewer than manifold.h's: a walk that has not
                               converged by then rarely does, and every connection pays for it) */
#define MNEE_MIN_STEP (1.0f / 64.0f)  /* a walk whose step halves below this fails */
#define MNEE_TOL 1e-5f      /* the walk ends within this fraction of the scene radius of y */
#define MNEE_ROOT 1e-3f     /* a traced chain ends within this fraction of the scene radius of y; two
                               chains are one root when every vertex is within it */

/* A light point for MNEE: sample_light's pick and triangle point for the same numbers, area lights only
 * (without its one-sided test of the straight segment: the chain's last segment decides). */
static inline int mnee_light_point(const Scene* s, float u_pick, float u1, float u2, int* light, float3* y, float* pdf_a) {
    if (s->info->num_lights == 0) return 0;
    int li = pick_light(s, u_pick);
    const __global Light* l = s->lights + li;
    if (l->type != LIGHT_AREA || !(l->area > 0.0f)) return 0;
    float2 b = sample_triangle(u1, u2);
    *y = l->p0.xyz * (1.0f - b.x - b.y) + l->p1.xyz * b.x + l->p2.xyz * b.y;
    *light = li;
    *pdf_a = l->pmf / l->area;
    return *pdf_a > 0.0f;
}

/* Traces x (c[0]) through c[1 .. k]'s surfaces toward q (manifold.h mf_retrace) into w, the end
 * w[k+1] where the last segment meets the plane of light l (whatever lies between: the walk's end
 * moves on that plane, a light seen through glass being missed by most first guesses). */
static inline int mnee_retrace(const Scene* s, const MfVertex* c, int k, const __global Light* l, float3 q, MfVertex* w) {
    w[0] = c[0];
    float3 d = normalize(q - c[0].p);
    for (int i = 1; i <= k; ++i) {
        if (!mf_trace_scene(s, w[i - 1].p, d, i == 1 ? 0 : &w[i - 1], &w[i]) || w[i].id != c[i].id) return 0;
        w[i].refract = 1;
        if (!mf_scatter(&w[i], d, &d)) return 0;
    }
    float3 n = l->axis.xyz;
    float dn = dot(d, n), t = dot(l->p0.xyz - w[k].p, n) / dn;
    if (!(dn < 0.0f) || !(t > 0.0f) || !isfinite(t)) return 0;  /* toward the emitting side */
    MfVertex* e = w + k + 1;
    float3 e1 = l->p1.xyz - l->p0.xyz, e2 = l->p2.xyz - l->p0.xyz, z = (float3)(0.0f);
    e->p = w[k].p + d * t;
    e->n = e->ng = n;
    e->dpdu = normalize(e1);
    e->dpdv = normalize(e2 - e->dpdu * dot(e2, e->dpdu));
    e->dndu = e->dndv = z;
    e->ior = 1.0f; e->refract = 0; e->id = -2; e->prim = -1;
    return 1;
}
/* The walk of manifold.h mf_walk with mnee_retrace's end: Newton steps of the end toward y through
 * T_1, a step that does not bring it closer halved, a success doubling the next (up to 1), at most
 * MNEE_MAX_ITER, done within tol. */
static inline int mnee_walk(const Scene* s, const MfVertex* c, int k, const __global Light* l, float3 y, float tol,
                            MfVertex* v, int* iters) {
    MfVertex next[MNEE_MAX_SPEC + 2];
    *iters = 0;
    if (!mnee_retrace(s, c, k, l, c[1].p, v)) return 0;
    float err = length(v[k + 1].p - y), beta = 1.0f;
    int it = 0;
    while (err > tol) {
        if (it >= MNEE_MAX_ITER || beta < MNEE_MIN_STEP) break;
        ++it;
        float3 q;
        if (!mf_step(v, k, y, beta, &q)) break;
        if (mnee_retrace(s, v, k, l, q, next)) {
            float e = length(next[k + 1].p - y);
            if (e < err) {
                for (int i = 0; i <= k + 1; ++i) v[i] = next[i];
                err = e;
                beta = fmin(1.0f, 2.0f * beta);
                continue;
            }
        }
        beta *= 0.5f;
    }
    *iters = it + 1;
    return err <= tol;
}

/* M(x, y, light): the specular chain from x (point, geometric normal) to the light point y, traced;
 * w[0 .. k+1] its vertices (w[k+1] on the light), *T the product of the refractions' delta
 * throughputs and the light's emission toward the chain, *dwda its dw/dA at x. Returns k >= 1, or 0
 * if the segment x-y crosses no refractive surface, crosses anything else, needs more than max_spec
 * refractions; -1 if the walk or the trace fails. */
static inline int mnee_path(const Scene* s, float3 x, float3 x_ng, int light, float3 y, int max_spec, MfVertex* w,
                            float3* T, float* dwda, float* plobe, uint* rays) {
    const __global SceneInfo* info = s->info;
    float sr = info->scene_center.w;
    MfVertex c[MNEE_MAX_SPEC + 2];
    float3 z = (float3)(0.0f);
    float3 d = y - x;
    float dist = length(d);
    if (!(dist > 0.0f)) return 0;
    d /= dist;
    /* x off its surface toward y: the chain's first ray leaves from there */
    c[0].p = offset_ray_origin(x, dot(d, x_ng) > 0.0f ? x_ng : -x_ng, sr);
    c[0].ng = x_ng; c[0].n = x_ng;
    c[0].dpdu = c[0].dpdv = c[0].dndu = c[0].dndv = z;
    c[0].ior = 1.0f; c[0].refract = 0; c[0].id = -1; c[0].prim = -1;
    /* the seed: the straight segment's crossings, each a smooth refraction */
    int k = 0;
    for (;;) {
        MfVertex h;
        ++*rays;
        if (!mf_trace_scene(s, c[k].p, d, &c[k], &h)) break;
        if (dot(h.p - x, d) >= dist * (1.0f - 1e-4f)) break;  /* at or past the light point */
        int refract = 0;
        if (!mf_material_specular(s, h.id, &refract) || !refract) return 0;
#ifdef HAS_NORMAL_MAPS
        if (s->materials[h.id].normal_tex >= 0) return 0;  /* not in the walk's derivatives (manifold_scene.h) */
#endif
        if (++k > max_spec) return 0;
        c[k] = h;
    }
    if (k == 0) return 0;
    /* the chain traced from x through the crossings' surfaces toward the first, then walked until
     * its last segment meets the light's plane at y */
    MfVertex v[MNEE_MAX_SPEC + 2];
    const __global Light* l = s->lights + light;
    int it = 0;
    int ok = mnee_walk(s, c, k, l, y, MNEE_TOL * sr, v, &it);
    *rays += (uint)(it * k);
    if (!ok) return -1;
    /* the path itself: from x toward s_1 by the delta lobes */
    float3 thr = (float3)(1.0f);
    float pl = 1.0f;  /* the refraction lobes' probabilities as BSDF sampling picks them */
    w[0] = c[0];
    d = normalize(v[1].p - w[0].p);
    for (int i = 1; i <= k + 1; ++i) {
        float3 o = offset_ray_origin(w[i - 1].p, dot(d, w[i - 1].ng) > 0.0f ? w[i - 1].ng : -w[i - 1].ng, sr);
        Hit hit;
        ++*rays;
        if (!scene_intersect(s, o, d, INFINITY, &hit)) return -1;
        Surface sf = surface_at(s, &hit, o, d);
        mf_vertex_at(s, &hit, o, d, &w[i]);
        if (i == k + 1) {
            if (sf.emitter != light || !(dot(d, sf.ng) < 0.0f) || length(w[i].p - y) > MNEE_ROOT * sr) return -1;
            thr *= material_emission(s, &sf);
            break;
        }
        if (w[i].id != v[i].id) return -1;
        BsdfParams bp = material_params(s, &sf);
        float3 t, b;
        make_frame(sf.ns, &t, &b);
        float3 wi, wo = to_local(-d, t, b, sf.ns), wo_o = wo, dummy = wo;
        float3 rho = bsdf_delta(&bp, wo, 1, &wi);
        if (!(max3(rho) > 0.0f)) return -1;
        float eta = bsdf_orient(&bp, &wo_o, &dummy);
        pl *= bsdf_lobe_probs(&bp, wo_o.z, eta).z;
        float3 dn = normalize(from_local(wi, t, b, sf.ns));
        if (dot(dn, sf.ng) * dot(d, sf.ng) <= 0.0f) return -1;  /* a refraction crosses the surface */
        thr *= rho;
        d = dn;
    }
    float j = mf_dw_da(w, k);
    if (!(j > 0.0f) || !isfinite(j) || !(max3(thr) > 0.0f)) return -1;
    *T = thr;
    *dwda = j;
    *plobe = pl;
    return k;
}

/* MIS between MNEE and BSDF sampling on the paths MNEE owns (power heuristic), both as densities
 * of the light point: MNEE's p_A, BSDF sampling's its solid-angle pdf at x times the refraction
 * lobes' probabilities times dw/dA. Near a caustic's fold dw/dA grows without bound and so does
 * MNEE's estimate; BSDF sampling takes those paths over there. Both sides compute the weight from
 * the connection's own path, so the two weights of a path sum to 1. */
static inline float mnee_mis(float pdf_a, float pdf_w, float pl_dwda) {
    float pb = pdf_w * pl_dwda;
    if (!(pb > 0.0f) || !isfinite(pb)) return 1.0f;
    return 1.0f / (1.0f + (pb / pdf_a) * (pb / pdf_a));
}

/* The connection at x (point, geometric normal; a non-delta vertex) from the three light numbers:
 * *c the factor f(x)-less contribution T Le dw/dA / p_A toward unit direction *d (0 if none),
 * *pdf_a and *pl_dwda for mnee_mis; k the refractions. rays: the ray counter, then the
 * connections tried (the segment crossed refractions only) and found (pt.cl, bdpt.cl). */
static inline int mnee_connect(const Scene* s, float3 x, float3 x_ng, float u_pick, float u1, float u2, float3* c, float3* d,
                               float* pdf_out, float* pl_dwda, uint* rays) {
    int light;
    float3 y;
    float pdf_a;
    if (!mnee_light_point(s, u_pick, u1, u2, &light, &y, &pdf_a)) return 0;
    MfVertex w[MNEE_MAX_SPEC + 2];
    float3 T;
    float j;
    float pl;
    int k = mnee_path(s, x, x_ng, light, y, MNEE_MAX_SPEC, w, &T, &j, &pl, rays);
    if (k == 0) return 0;
    rays[1]++;
    if (k < 0) return 0;
    rays[2]++;
    *d = normalize(w[1].p - x);
    *c = T * (j / pdf_a);
    *pdf_out = pdf_a;
    *pl_dwda = pl * j;
    return k;
}

/* What the other strategies need to tell MNEE's paths from their own: the
 * last non-delta vertex x (where MNEE ran) and the refractions between it and
 * the light. A subpath from the camera adds them in order; one from the
 * light adds them from the light end and names x last. */
typedef struct {
    float3 x, x_ng;
    int open;         /* 1: x is set and every vertex since has been a refraction (at most MNEE_MAX_SPEC) */
    int k;
    float3 s[MNEE_MAX_SPEC];
} MneeTrack;

static inline void mnee_track_start(MneeTrack* m) { m->open = 0; m->k = 0; }
/* A non-delta vertex: x, the chain empty. */
static inline void mnee_track_x(MneeTrack* m, float3 p, float3 ng) {
    m->x = p;
    m->x_ng = ng;
    m->open = 1;
    m->k = 0;
}
/* A delta vertex (point p of `material`) the path crossed (transmit) or reflected off: a smooth
 * solid dielectric's refraction extends the chain; anything else closes it. */
static inline void mnee_track_delta(const Scene* s, MneeTrack* m, int material, float3 p, int transmit) {
    int refract = 0;
    if (!mf_material_specular(s, material, &refract) || !refract || !transmit || m->k >= MNEE_MAX_SPEC) {
        m->open = 0;
        return;
    }
    m->s[m->k++] = p;
}
/* 1 if the path from x through the chain to light point q (light `light`) is MNEE's: the
 * connection, run on the path's own ends, returns this chain (s[0] nearest x). Then *d, *pdf_a
 * and *pl_dwda are the connection's, for mnee_mis: BSDF sampling weighs the path 1 - mnee_mis. */
static inline int mnee_owns(const Scene* s, const MneeTrack* m, int light, float3 q, float3* d, float* pdf_a, float* pl_dwda,
                            uint* rays) {
    if (!m->open || m->k < 1) return 0;
    MfVertex w[MNEE_MAX_SPEC + 2];
    float3 T;
    float j, pl;
    if (mnee_path(s, m->x, m->x_ng, light, q, MNEE_MAX_SPEC, w, &T, &j, &pl, rays) != m->k) return 0;
    float tol = MNEE_ROOT * s->info->scene_center.w;
    for (int i = 0; i < m->k; ++i)
        if (length(w[i + 1].p - m->s[i]) > tol) return 0;
    const __global Light* l = s->lights + light;
    *d = normalize(w[1].p - m->x);
    *pdf_a = l->pmf / l->area;
    *pl_dwda = pl * j;
    return 1;
}

#endif
