/* path.h: the path generator, a function of a primary sample vector.
 * The same vector always gives the same path; path tracing feeds it
 * independent numbers, the Markov chains feed it their mutated state (Kelemen et
 * al. 2002). Unidirectional path tracing with next-event estimation, MIS by the
 * power heuristic (Veach 1997 ch. 9) and Russian roulette. Numbers come from
 * the sampler (sampler.h) and are read only when used. Dimensions:
 * the camera's, then PATH_DIMS per bounce (types.h), so a mutation of one
 * bounce's numbers leaves the others' meaning unchanged. */
#ifndef MLT_PATH_H
#define MLT_PATH_H
#include "sampler.h"
#include "scene.h"

/* The steps of pt's walk at one vertex, shared by trace_path and the ERPT
 * seeds (lens.h), which split the same estimator into its paths. */

/* MIS weight of the environment reached by a ray from a vertex of frame normal prev_n. */
#ifdef HAS_ENV_LIGHT
static inline float pt_env_weight(const Scene* s, const __global Light* env, float3 d, int prev_delta, float prev_pdf,
                                  float3 prev_n) {
    return prev_delta ? 1.0f : power_heuristic(prev_pdf, env->pmf * env_pdf(env, s->env, d, prev_n));
}
#endif

/* MIS weight of emission found by the BSDF-sampled ray from prev_p (against NEE's pick of the same point). */
static inline float pt_emission_weight(const Scene* s, const Surface* sf, int prev_delta, float prev_pdf, float3 prev_p) {
#ifdef HAS_AREA_LIGHTS
    if (!prev_delta && sf->emitter >= 0) return power_heuristic(prev_pdf, light_pdf_area(s, sf->emitter, prev_p, sf->p));
#endif
    return 1.0f;
}

/* A vertex's shading frame as pt uses it: opaque and thin surfaces face wo. */
typedef struct {
    BsdfParams bp;
    float3 n, ng, t, b;  /* frame normal, geometric normal on its side, tangents */
    float3 wo, wo_w;     /* toward the previous vertex, local and world */
} PtVertex;

static inline PtVertex pt_vertex(const Scene* s, const Surface* sf, float3 wo_w) {
    PtVertex v;
    v.bp = material_params(s, sf);
    v.n = sf->ns;
    v.ng = sf->ng;
    if (!bsdf_is_solid(&v.bp) && dot(wo_w, v.ng) < 0.0f) { v.n = -v.n; v.ng = -v.ng; }
    make_frame(v.n, &v.t, &v.b);
    v.wo_w = wo_w;
    v.wo = to_local(wo_w, v.t, v.b, v.n);
    return v;
}

/* Next-event estimation at vertex v of surface point p from the bounce's numbers at `base`:
 * the MIS-weighted factor f L |cos| w / pdf the path's throughput multiplies (0 if none),
 * with the light sample and the BSDF value f. */
static inline float3 pt_nee(const Scene* s, Sampler* smp, int base, float3 p, const PtVertex* v, LightSample* ls,
                            float3* f_out, uint* rays) {
    float3 zero = (float3)(0.0f);
    const __global SceneInfo* info = s->info;
    if (!sample_light(s, p, v->n, sampler_get(smp, base + DIM_LIGHT_PICK), sampler_get(smp, base + DIM_LIGHT_U),
                      sampler_get(smp, base + DIM_LIGHT_V), ls))
        return zero;
    float3 wi = to_local(ls->wi, v->t, v->b, v->n);
    float3 f = bsdf_eval(&v->bp, v->wo, wi);
    /* Reject shading-normal leaks: wi must be on the side the lobe claims. */
    float side = dot(ls->wi, v->ng) * dot(v->wo_w, v->ng);
    int ok = wi.z * v->wo.z > 0.0f ? side > 0.0f : side < 0.0f;
    if (!(f.x > 0.0f || f.y > 0.0f || f.z > 0.0f) || !ok) return zero;
    float3 po = offset_ray_origin(p, dot(ls->wi, v->ng) > 0.0f ? v->ng : -v->ng, info->scene_center.w);
    float tmax = ls->dist;
    float3 dir = ls->wi;
    if (!ls->is_delta && !ls->at_infinity) {  /* an area light: offset its end too */
        /* Both ends offset off their surfaces; the light point toward its emitting side. */
        float3 q = offset_ray_origin(ls->lp, ls->ln, info->scene_center.w) - po;
        tmax = length(q);
        dir = q / tmax;
    }
    ++*rays;
    if (scene_occluded(s, po, dir, tmax)) return zero;
    float w = ls->is_delta ? 1.0f : power_heuristic(ls->pdf, bsdf_pdf(&v->bp, v->wo, wi));
    *f_out = f;
    return f * ls->L * (fabs(wi.z) * w / ls->pdf);
}

/* The walk between vertices: the ray, the throughput, and what MIS needs of
 * the vertex the ray left (its BSDF pdf, whether it was a delta lobe, its
 * point and frame normal). */
typedef struct {
    float3 o, d, beta;
    float eta_scale;  /* product of eta^2 over the refractions so far (rr_survival) */
    float prev_pdf;
    int prev_delta;
    float3 prev_p, prev_n;
} PtWalk;

static inline PtWalk pt_start(const Scene* s, float fx, float fy) {
    PtWalk w;
    w.d = camera_ray(s->info->camera, fx, fy, &w.o);
    w.beta = (float3)(1.0f);
    w.eta_scale = 1.0f;
    w.prev_pdf = 0.0f;
    w.prev_delta = 1;
    w.prev_p = w.o;
    w.prev_n = (float3)(0.0f, 0.0f, 1.0f);  /* read only after a surface */
    return w;
}

/* Russian roulette on the walk from the number u (rr_survival): 0 ends the
 * path, else the throughput is divided by the survival probability. */
static inline int pt_roulette(float u, PtWalk* w) {
    float p = rr_survival(max3(w->beta), w->eta_scale);
    if (p >= 1.0f) return 1;
    if (u >= p) return 0;
    w->beta /= p;
    return 1;
}

/* BSDF sampling and Russian roulette at vertex v of surface point p (depth
 * `depth`, numbers at `base`): moves the walk on to the next ray; *bs is the
 * sample. Returns 0 if the path ends here. */
static inline int pt_continue(const Scene* s, Sampler* smp, int base, int depth, float3 p, const PtVertex* v,
                              PtWalk* w, BsdfSample* bs) {
    const __global SceneInfo* info = s->info;
    *bs = bsdf_sample(&v->bp, v->wo, sampler_get(smp, base + DIM_LOBE), sampler_get(smp, base + DIM_BSDF_U),
                      sampler_get(smp, base + DIM_BSDF_V));
    if (!bs->valid) return 0;
    float3 wi_w = from_local(bs->wi, v->t, v->b, v->n);
    /* Reflection must leave on wo's geometric side, transmission on the other. */
    int reflect = bs->wi.z * v->wo.z > 0.0f;
    float side = dot(wi_w, v->ng) * dot(v->wo_w, v->ng);
    if (reflect ? side <= 0.0f : side >= 0.0f) return 0;
    w->beta *= bs->weight;
    w->eta_scale *= bs->eta2;
    if (!(max3(w->beta) > 0.0f) || !isfinite(max3(w->beta))) return 0;
    if (depth + 1 >= info->rr_depth && !pt_roulette(sampler_get(smp, base + DIM_RR), w)) return 0;
    w->o = offset_ray_origin(p, dot(wi_w, v->ng) > 0.0f ? v->ng : -v->ng, info->scene_center.w);
    w->d = wi_w;
    w->prev_pdf = bs->pdf;
    w->prev_delta = bs->is_delta;
    w->prev_p = p;
    w->prev_n = v->n;
    return 1;
}

/* (included whatever PT_MNEE says: the host's include resolver inlines each file once, ignoring #if) */
#include "mnee.h"

#ifdef PT_MNEE
/* MNEE at vertex v (surface point p, depth `depth`) from the bounce's light numbers at `base`
 * (NEE's): the factor the path's throughput multiplies (0 if none, or if the path would pass
 * max_depth). rays: three counters (mnee.h). */
static inline float3 pt_mnee(const Scene* s, Sampler* smp, int base, int depth, float3 p, const PtVertex* v, uint* rays) {
    float3 zero = (float3)(0.0f), c, d;
    float pdf_a, pl_dwda;
    if (v->bp.delta || depth + 2 > s->info->max_depth) return zero;
    int k = mnee_connect(s, p, v->ng, sampler_get(smp, base + DIM_LIGHT_PICK), sampler_get(smp, base + DIM_LIGHT_U),
                         sampler_get(smp, base + DIM_LIGHT_V), &c, &d, &pdf_a, &pl_dwda, rays);
    if (k < 1 || depth + k + 1 > s->info->max_depth) return zero;
    float3 wi = to_local(d, v->t, v->b, v->n);
    float side = dot(d, v->ng) * dot(v->wo_w, v->ng);
    if (!(wi.z * v->wo.z > 0.0f ? side > 0.0f : side < 0.0f)) return zero;
    return bsdf_eval(&v->bp, v->wo, wi) * c * (fabs(wi.z) * mnee_mis(pdf_a, bsdf_pdf(&v->bp, v->wo, wi), pl_dwda));
}
/* BSDF sampling's weight of emission at light point q (light `light`) reached through the chain
 * mt tracks from x (its vertex mx): 1 - mnee_mis if MNEE owns the path, else 1. */
static inline float pt_mnee_bsdf_weight(const Scene* s, const MneeTrack* mt, const PtVertex* mx, int light, float3 q,
                                        uint* rays) {
    float3 d;
    float pdf_a, pl_dwda;
    if (!mnee_owns(s, mt, light, q, &d, &pdf_a, &pl_dwda, rays)) return 1.0f;
    float3 wi = to_local(d, mx->t, mx->b, mx->n);
    return 1.0f - mnee_mis(pdf_a, bsdf_pdf(&mx->bp, mx->wo, wi), pl_dwda);
}
#endif

/* Radiance estimate C(u) for the camera ray through film position (fx, fy);
 * adds the number of rays cast to *rays. With PT_MNEE, manifold next-event
 * estimation beside NEE at every non-delta vertex (mnee.h). */
static inline float3 trace_path(const Scene* s, Sampler* smp, float fx, float fy, uint* rays) {
    const __global SceneInfo* info = s->info;
    PtWalk w = pt_start(s, fx, fy);
    float3 L = (float3)(0.0f);
#ifdef PT_MNEE
    MneeTrack mt;
    PtVertex mx;  /* the vertex mt's x is */
    mnee_track_start(&mt);
#endif
    for (int depth = 0;; ++depth) {
        Hit hit;
        ++*rays;
        if (!scene_intersect(s, w.o, w.d, INFINITY, &hit)) {
#ifdef HAS_ENV_LIGHT
            /* The ray leaves the scene: the environment, weighted against NEE's
             * pick of the same direction unless the ray came from a delta lobe. */
            const __global Light* env = scene_env(s);
            if (env) L += w.beta * env_radiance(env, s->env, w.d) * pt_env_weight(s, env, w.d, w.prev_delta, w.prev_pdf, w.prev_n);
#endif
            break;
        }
        Surface sf = surface_at(s, &hit, w.o, w.d);
        int base = CAMERA_DIMS + depth * PATH_DIMS;
        float3 wo_w = -w.d;
        /* Emission found by the BSDF-sampled ray; emitters are one-sided (the
         * side their normals face), matching sample_light. */
        float3 le = material_emission(s, &sf);
        if ((le.x > 0.0f || le.y > 0.0f || le.z > 0.0f) && dot(wo_w, sf.ng) > 0.0f) {
            float we = pt_emission_weight(s, &sf, w.prev_delta, w.prev_pdf, w.prev_p);
#ifdef PT_MNEE
            if (w.prev_delta && sf.emitter >= 0 && mt.open && mt.k >= 1)
                we *= pt_mnee_bsdf_weight(s, &mt, &mx, sf.emitter, sf.p, rays);
#endif
            L += w.beta * le * we;
        }
        if (depth >= info->max_depth) break;
        PtVertex v = pt_vertex(s, &sf, wo_w);
        LightSample ls;
        float3 f;
        L += w.beta * pt_nee(s, smp, base, sf.p, &v, &ls, &f, rays);
#ifdef PT_MNEE
        if (!v.bp.delta) {
            mnee_track_x(&mt, sf.p, v.ng);
            mx = v;
        }
        L += w.beta * pt_mnee(s, smp, base, depth, sf.p, &v, rays);
#endif
        BsdfSample bs;
        if (!pt_continue(s, smp, base, depth, sf.p, &v, &w, &bs)) break;
#ifdef PT_MNEE
        if (v.bp.delta) mnee_track_delta(s, &mt, sf.material, sf.p, bs.wi.z * v.wo.z < 0.0f);
#endif
    }
    return L;
}

/* Number of primary-sample dimensions a path of max_depth bounces can read. */
static inline int path_dims(int max_depth) { return CAMERA_DIMS + max_depth * PATH_DIMS; }

#endif
