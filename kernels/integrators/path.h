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

/* Radiance estimate C(u) for the camera ray through film position (fx, fy);
 * adds the number of rays cast to *rays. */
static inline float3 trace_path(const Scene* s, Sampler* smp, float fx, float fy, uint* rays) {
    const __global SceneInfo* info = s->info;
    float3 o;
    float3 d = camera_ray(info->camera, fx, fy, &o);
    float3 L = (float3)(0.0f);
    float3 beta = (float3)(1.0f);
    float prev_pdf = 0.0f;
    int prev_delta = 1;
    float3 prev_p = o;
    float3 prev_n = (float3)(0.0f, 0.0f, 1.0f);  /* frame normal at prev_p (read only after a surface) */
    for (int depth = 0;; ++depth) {
        Hit hit;
        ++*rays;
        if (!scene_intersect(s, o, d, INFINITY, &hit)) {
#ifdef HAS_ENV_LIGHT
            /* The ray leaves the scene: the environment, weighted against NEE's
             * pick of the same direction unless the ray came from a delta lobe. */
            const __global Light* env = scene_env(s);
            if (env) {
                float w = prev_delta ? 1.0f : power_heuristic(prev_pdf, env->pmf * env_pdf(env, s->env, d, prev_n));
                L += beta * env_radiance(env, s->env, d) * w;
            }
#endif
            break;
        }
        Surface sf = surface_at(s, &hit, o, d);
        int base = CAMERA_DIMS + depth * PATH_DIMS;
        float3 wo_w = -d;

        /* Emission found by the BSDF-sampled ray; emitters are one-sided (the
         * side their normals face), matching sample_light. */
        float3 le = material_emission(s, &sf);
        if ((le.x > 0.0f || le.y > 0.0f || le.z > 0.0f) && dot(wo_w, sf.ng) > 0.0f) {
            float w = 1.0f;
#ifdef HAS_AREA_LIGHTS
            if (!prev_delta && sf.emitter >= 0) {
                float pl = light_pdf_area(s, sf.emitter, prev_p, sf.p);
                w = power_heuristic(prev_pdf, pl);
            }
#endif
            L += beta * le * w;
        }
        if (depth >= info->max_depth) break;

        BsdfParams bp = material_params(s, &sf);
        /* Opaque and thin surfaces are two-sided: face the frame toward wo. */
        float3 n = sf.ns, ng = sf.ng;
        if (!bsdf_is_solid(&bp) && dot(wo_w, ng) < 0.0f) { n = -n; ng = -ng; }
        float3 t, b;
        make_frame(n, &t, &b);
        float3 wo = to_local(wo_w, t, b, n);

        /* Next-event estimation. */
        LightSample ls;
        if (sample_light(s, sf.p, n, sampler_get(smp, base + DIM_LIGHT_PICK), sampler_get(smp, base + DIM_LIGHT_U),
                         sampler_get(smp, base + DIM_LIGHT_V), &ls)) {
            float3 wi = to_local(ls.wi, t, b, n);
            float3 f = bsdf_eval(&bp, wo, wi);
            /* Reject shading-normal leaks: wi must be on the side the lobe claims. */
            float side = dot(ls.wi, ng) * dot(wo_w, ng);
            int ok = wi.z * wo.z > 0.0f ? side > 0.0f : side < 0.0f;
            if ((f.x > 0.0f || f.y > 0.0f || f.z > 0.0f) && ok) {
                float3 po = offset_ray_origin(sf.p, dot(ls.wi, ng) > 0.0f ? ng : -ng, info->scene_center.w);
                float tmax = ls.dist;
                float3 dir = ls.wi;
                if (!ls.is_delta && !ls.at_infinity) {  /* an area light: offset its end too */
                    /* Both ends offset off their surfaces; the light point toward its emitting side. */
                    float3 v = offset_ray_origin(ls.lp, ls.ln, info->scene_center.w) - po;
                    tmax = length(v);
                    dir = v / tmax;
                }
                ++*rays;
                if (!scene_occluded(s, po, dir, tmax)) {
                    float w = ls.is_delta ? 1.0f : power_heuristic(ls.pdf, bsdf_pdf(&bp, wo, wi));
                    L += beta * f * ls.L * (fabs(wi.z) * w / ls.pdf);
                }
            }
        }

        /* BSDF sampling. */
        BsdfSample bs = bsdf_sample(&bp, wo, sampler_get(smp, base + DIM_LOBE), sampler_get(smp, base + DIM_BSDF_U),
                                    sampler_get(smp, base + DIM_BSDF_V));
        if (!bs.valid) break;
        float3 wi_w = from_local(bs.wi, t, b, n);
        /* Reflection must leave on wo's geometric side, transmission on the other. */
        int reflect = bs.wi.z * wo.z > 0.0f;
        float side = dot(wi_w, ng) * dot(wo_w, ng);
        if (reflect ? side <= 0.0f : side >= 0.0f) break;
        beta *= bs.weight;
        if (!(max3(beta) > 0.0f) || !isfinite(max3(beta))) break;
        prev_pdf = bs.pdf;
        prev_delta = bs.is_delta;
        prev_p = sf.p;
        prev_n = n;

        /* Russian roulette on the throughput, only while it is below one (pbrt-v3
         * §14.5.1): rouletting a throughput of one or more with the 5% floor would
         * let the compensated weights grow geometrically on high-albedo paths
         * (unbiased, but so heavy-tailed that an albedo-0.99 furnace came out 15%
         * low at 16k samples). */
        float bmax = max3(beta);
        if (depth + 1 >= info->rr_depth && bmax < 1.0f) {
            float q = fmax(0.05f, 1.0f - bmax);
            if (sampler_get(smp, base + DIM_RR) < q) break;
            beta /= 1.0f - q;
        }
        o = offset_ray_origin(sf.p, dot(wi_w, ng) > 0.0f ? ng : -ng, info->scene_center.w);
        d = wi_w;
    }
    return L;
}

/* Number of primary-sample dimensions a path of max_depth bounces can read. */
static inline int path_dims(int max_depth) { return CAMERA_DIMS + max_depth * PATH_DIMS; }

#endif
