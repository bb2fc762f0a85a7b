/* bdpt.h: bidirectional path tracing as a function of primary samples
 * (Veach 1997 ch. 10), shared by the bdpt kernel (every strategy of one
 * camera and one light subpath) and MMLT (one strategy (s, t) of one depth,
 * Hachisuka et al. 2014). s counts light-subpath vertices, t camera-subpath
 * vertices (the camera is z0, the light point y0); a path of depth d
 * (bounces) has s + t = d + 2. Strategies: s = 0 (the camera path hits an
 * emitter or leaves to the environment), s = 1 (next-event estimation),
 * t = 1 (a light vertex seen by the camera: a splat wherever it lands), and
 * s, t >= 2 (a connection). s = t = 1 (the camera sees the light point
 * directly by light tracing) is left out: s = 0 samples it.
 *
 * MIS: the power heuristic through the recursive quantities dvcm and dvc of
 * Georgiev, "Implementing Vertex Connection and Merging" (2012), without the
 * merging terms: each subpath carries two numbers, so neither subpath is
 * stored for the weights. Delta lobes enter the recursion as pdf ratios of 1
 * (dvcm = 0 after them), delta lights with dvc = 0, so no ratio divides by
 * zero. Pdfs are converted to area with the geometric normal; the shading
 * normal enters only the contribution. Russian roulette (bdpt only; MMLT
 * walks a fixed depth) is compensated in the throughput and left out of the
 * pdfs: every strategy computes the same pdfs for the same path, so the
 * weights still sum to one.
 *
 * Light subpaths carry importance: the adjoint BSDF, f*(wo, wi) = f(wi, wo),
 * which for solid refraction drops pt's 1/eta^2 radiance scale, and Veach's
 * shading-normal correction |ns.wo||ng.wi| / (|ng.wo||ns.wi|) (Veach 1997
 * §5.3). Light tracing splats carry 1/N_L with N_L = W x H light paths per
 * pass of one camera path per pixel, so the film's normalisation by samples
 * per pixel serves both (camera_pdf: film density 1 per pixel).
 *
 * Light emission (the light subpath's y0): area lights by area and cosine,
 * point lights uniform over the sphere, spots uniform over their cone,
 * directional lights and the environment from a disk of the scene's bounding
 * radius facing the light's direction. */
#ifndef MLT_BDPT_H
#define MLT_BDPT_H
#include "film.h"
#include "sampler.h"
#include "scene.h"
/* (included whatever BD_MNEE says: the host's include resolver inlines each file once, ignoring #if) */
#include "mnee.h"

/* Which paths this program estimates (a partition of path space, so two
 * programs can share an image: mmlt --hybrid): 0 all; 1 only paths with no
 * delta (smooth specular) scattering; 2 only paths with at least one. */
#ifndef PATH_CLASS
#define PATH_CLASS 0
#endif
static inline int bd_keep(int spec) { return PATH_CLASS == 0 || (PATH_CLASS == 1 ? !spec : spec); }
#if defined(BD_MNEE) && PATH_CLASS != 0
#error "BD_MNEE estimates paths with delta scattering for every class: build it with PATH_CLASS 0"
#endif

static inline float bd_mis(float x) { return x * x; }

/* A vertex of either subpath. */
typedef struct {
    float3 p, ng, ns;          /* ng on ns's side (surface_at) */
    float3 wo;                 /* unit, toward the previous vertex of its subpath */
    float3 beta;               /* subpath throughput arriving here */
    float dvcm, dvc;
    BsdfParams bp;
    int flags;                 /* LV_ENV_FIRST */
    float3 le;                 /* camera vertices: emission toward wo (0 if none) */
    int emitter;               /* camera vertices: light index of the emitter hit, or -1 */
    int spec;                  /* a delta lobe was sampled on its subpath before it */
    int material;              /* the surface's material (-1 once packed: the camera walk uses it, connections do not) */
} BdVertex;

/* pt's frame normal at v seen from direction w (opaque and thin surfaces face w). */
static inline float3 bd_frame_normal(const BdVertex* v, float3 w) {
    if (bsdf_is_solid(&v->bp)) return v->ns;
    return dot(w, v->ng) < 0.0f ? -v->ns : v->ns;
}

/* f(wo, wi) at v in world directions (wo the camera side), with the pdfs of
 * sampling wi from wo (fwd) and wo from wi (rev). 0 for shading-normal leaks:
 * wi must be on the geometric side its lobe claims, as in pt. */
static inline float3 bd_eval(const BdVertex* v, float3 wo, float3 wi, float* fwd, float* rev) {
    *fwd = *rev = 0.0f;
    float3 t, b;
    make_frame(v->ns, &t, &b);
    float3 lo = to_local(wo, t, b, v->ns), li = to_local(wi, t, b, v->ns);
    float side = dot(wi, v->ng) * dot(wo, v->ng);
    int ok = li.z * lo.z > 0.0f ? side > 0.0f : side < 0.0f;
    if (!ok) return (float3)(0.0f);
    return bsdf_eval_pdfs(&v->bp, lo, li, fwd, rev);
}

/* Veach's shading-normal factor of an importance-carrying vertex with the
 * cosine toward w folded in: |ns.wo||ng.w| / |ng.wo|. */
static inline float bd_light_cos(const BdVertex* v, float3 w) {
    float g = fabs(dot(v->wo, v->ng));
    return g > 0.0f ? fabs(dot(v->wo, v->ns)) * fabs(dot(w, v->ng)) / g : 0.0f;
}

static inline int bd_nonzero(float3 c) { return c.x > 0.0f || c.y > 0.0f || c.z > 0.0f; }

#ifdef HAS_ENV_LIGHT
/* Direction density of a light path leaving the environment toward -d. */
static inline float bd_env_emit_pdf(const __global Light* l, const __global float* data, float3 d) {
    return l->env_width == 0 ? 0.25f * MLT_INV_PI : env_pdf(l, data, d, d);
}
#endif

/* dvcm of light vertex v for a connection or continuation toward w: the
 * first vertex of an environment path gets NEE's pdf of its direction here,
 * where the side its frame faces is known. */
static inline float bd_light_dvcm(const Scene* s, const BdVertex* v, float3 w) {
#ifdef HAS_ENV_LIGHT
    if (v->flags & LV_ENV_FIRST) {
        const __global Light* l = scene_env(s);
        return v->dvcm * bd_mis(env_pdf(l, s->env, v->wo, bd_frame_normal(v, w)));
    }
#endif
    return v->dvcm;
}

/* Shadow ray between a surface point a (normal na) and point b (normal nb;
 * nb = 0: an exact end such as the camera), both ends offset off their surfaces. */
static inline int bd_visible(const Scene* s, float3 a, float3 na, float3 b, float3 nb, uint* rays) {
    float r = s->info->scene_center.w;
    float3 d0 = b - a;
    float3 pa = offset_ray_origin(a, dot(d0, na) > 0.0f ? na : -na, r);
    float3 pb = (nb.x != 0.0f || nb.y != 0.0f || nb.z != 0.0f) ? offset_ray_origin(b, dot(d0, nb) < 0.0f ? nb : -nb, r) : b;
    float3 v = pb - pa;
    float len = length(v);
    if (!(len > 0.0f)) return 0;
    ++*rays;
    return !scene_occluded(s, pa, v / len, len);
}
static inline int bd_visible_inf(const Scene* s, float3 a, float3 na, float3 d, uint* rays) {
    float3 pa = offset_ray_origin(a, dot(d, na) > 0.0f ? na : -na, s->info->scene_center.w);
    ++*rays;
    return !scene_occluded(s, pa, d, INFINITY);
}

/* The vertex a ray hit, with its emission toward the ray's origin. */
static inline BdVertex bd_vertex(const Scene* s, const Hit* h, float3 o, float3 d) {
    Surface sf = surface_at(s, h, o, d);
    BdVertex v;
    v.p = sf.p; v.ng = sf.ng; v.ns = sf.ns;
    v.wo = -d;
    v.bp = material_params(s, &sf);
    v.flags = 0;
    v.spec = 0;
    v.emitter = sf.emitter;
    v.material = sf.material;
    float3 le = material_emission(s, &sf);
    v.le = dot(v.wo, sf.ng) > 0.0f ? le : (float3)(0.0f);  /* one-sided emitters, as pt */
    return v;
}

/* The walk's state between vertices. */
typedef struct {
    float3 o, d, beta;
    float eta_scale;           /* camera walks: eta^2 of the refractions so far (rr_survival); light walks: 1 */
    float dvcm, dvc;
    int finite;                /* the ray left a point (dvcm takes the distance at the hit) */
    int env_first;             /* it left the environment */
    int spec;                  /* a delta lobe was sampled on the walk so far */
} BdWalk;

/* Folds the hit at distance dist into the MIS state and the vertex. */
static inline void bd_arrive(BdWalk* w, BdVertex* v, float dist) {
    float c = fabs(dot(v->ng, v->wo));
    if (w->finite) w->dvcm *= bd_mis(dist * dist);
    float m = bd_mis(c);
    v->dvcm = m > 0.0f ? w->dvcm / m : 0.0f;
    v->dvc = m > 0.0f ? w->dvc / m : 0.0f;
    v->beta = w->beta;
    v->spec = w->spec;
    if (w->env_first) v->flags |= LV_ENV_FIRST;
}

/* Samples the walk's continuation at v from numbers i .. i + 2 of its
 * stream (lobe, u, v); light: the adjoint. Sets w's ray, throughput and MIS
 * state; returns 0 if the walk ends. */
static inline int bd_scatter(const Scene* s, Sampler* smp, int i, const BdVertex* v, int light, BdWalk* w) {
    int stream = light ? BD_LIGHT : BD_CAMERA;
    float3 t, b;
    make_frame(v->ns, &t, &b);
    float3 wo = to_local(v->wo, t, b, v->ns);
    BsdfSample bs = bsdf_sample_bidir(&v->bp, wo, sampler_get(smp, bd_dim(stream, i)),
                                      sampler_get(smp, bd_dim(stream, i + 1)), sampler_get(smp, bd_dim(stream, i + 2)));
    if (!bs.valid) return 0;
    float3 wi = from_local(bs.wi, t, b, v->ns);
    int reflect = bs.wi.z * wo.z > 0.0f;
    float side = dot(wi, v->ng) * dot(v->wo, v->ng);
    if (reflect ? side <= 0.0f : side >= 0.0f) return 0;
    float3 weight = bs.weight;
    float dvcm = light ? bd_light_dvcm(s, v, wi) : v->dvcm;
    if (light) {
        if (!reflect && bsdf_is_solid(&v->bp)) {  /* f*(wo, wi) = f(wi, wo): no radiance scale */
            float eta = wo.z > 0.0f ? v->bp.ior : 1.0f / v->bp.ior;
            weight *= eta * eta;
        }
        float cs = fabs(bs.wi.z);
        weight *= cs > 0.0f ? bd_light_cos(v, wi) / cs : 0.0f;
    }
    float cos_out = fabs(dot(wi, v->ng));
    if (bs.is_delta) {
        w->dvcm = 0.0f;
        w->dvc = v->dvc * bd_mis(cos_out);
    } else {
        float rev = bs.pdf_rev;
        w->dvc = bd_mis(cos_out / bs.pdf) * (v->dvc * bd_mis(rev) + dvcm);
        w->dvcm = bd_mis(1.0f / bs.pdf);
    }
    w->beta = v->beta * weight;
    if (!light) w->eta_scale *= bs.eta2;  /* the adjoint undid the radiance scale above */
    w->spec = v->spec | bs.is_delta;
    if (!(max3(w->beta) > 0.0f) || !isfinite(max3(w->beta))) return 0;
    w->o = offset_ray_origin(v->p, dot(wi, v->ng) > 0.0f ? v->ng : -v->ng, s->info->scene_center.w);
    w->d = wi;
    w->finite = 1;
    w->env_first = 0;
    return 1;
}

/* The camera's ray through film position (fx, fy): the walk from z0. */
static inline BdWalk bd_camera_start(const Scene* s, float fx, float fy) {
    Camera c = s->info->camera;
    BdWalk w;
    w.d = camera_ray(c, fx, fy, &w.o);
    w.beta = (float3)(1.0f);
    w.eta_scale = 1.0f;
    w.dvc = 0.0f;
    /* Light tracing cannot reach an orthographic camera (its directions are a delta). */
    float cz = dot(w.d, c.forward.xyz);
    float npix = (float)(c.width * c.height);
    w.dvcm = c.orthographic ? 0.0f : bd_mis(npix * camera_pixel_area(c) * cz * cz * cz);
    w.finite = 1;
    w.env_first = 0;
    w.spec = 0;
    return w;
}

static inline float3 bd_uniform_sphere(float u1, float u2) {
    float z = 1.0f - 2.0f * u1, r = safe_sqrt(1.0f - z * z), phi = 2.0f * MLT_PI * u2;
    return (float3)(r * cos(phi), r * sin(phi), z);
}

/* A point on the disk of the scene's bounding radius that faces direction
 * `toward` (unit), offset back along it by the radius: infinite lights' ray origins. */
static inline float3 bd_disk_origin(const Scene* s, float3 toward, float u1, float u2) {
    float r = s->info->scene_center.w;
    float3 t, b;
    make_frame(toward, &t, &b);
    float2 q = concentric_disk(u1, u2);
    return s->info->scene_center.xyz - toward * r + (t * q.x + b * q.y) * r;
}

/* Solid-angle density (position x direction, no pick) with which a light
 * subpath leaves light l toward -wi, wi pointing from the scene to the
 * light; cos_l: area lights' cosine there. */
static inline float bd_emit_pdf(const Scene* s, const __global Light* l, float3 wi, float cos_l) {
    float r = s->info->scene_center.w;
    if (l->type == LIGHT_AREA) return cos_l * MLT_INV_PI / l->area;
#ifdef HAS_ENV_LIGHT
    if (l->type == LIGHT_ENV) return bd_env_emit_pdf(l, s->env, wi) / (MLT_PI * r * r);
#endif
    if (l->type == LIGHT_DIRECTIONAL) return 1.0f / (MLT_PI * r * r);
    if (l->type == LIGHT_SPOT) return 1.0f / (2.0f * MLT_PI * (1.0f - l->cos_outer));
    return 0.25f * MLT_INV_PI;
}

/* y0 and the first ray of a light subpath from the light stream's first 5 numbers. */
static inline int bd_light_start(const Scene* s, Sampler* smp, BdWalk* w) {
    if (s->info->num_lights == 0) return 0;
    w->eta_scale = 1.0f;
    const __global Light* l = s->lights + pick_light(s, sampler_get(smp, bd_dim(BD_LIGHT, 0)));
    float u1 = sampler_get(smp, bd_dim(BD_LIGHT, 1)), u2 = sampler_get(smp, bd_dim(BD_LIGHT, 2));
    float u3 = sampler_get(smp, bd_dim(BD_LIGHT, 3)), u4 = sampler_get(smp, bd_dim(BD_LIGHT, 4));
    float pick = l->pmf;
    float emit, direct, cos_l = 1.0f;  /* emission pdf (position x direction), NEE's pdf of y0 */
    float3 le;
    int delta = 0;
    w->finite = 1;
    w->env_first = 0;
    w->spec = 0;
    if (l->type == LIGHT_AREA) {
        float2 b = sample_triangle(u1, u2);
        float3 q = l->p0.xyz * (1.0f - b.x - b.y) + l->p1.xyz * b.x + l->p2.xyz * b.y;
        float3 n = l->axis.xyz, t, bt;
        make_frame(n, &t, &bt);
        float3 c = sample_cosine_hemisphere(u3, u4);
        cos_l = c.z;
        if (!(cos_l > 0.0f)) return 0;
        w->d = from_local(c, t, bt, n);
        w->o = offset_ray_origin(q, n, s->info->scene_center.w);
        emit = cos_l * MLT_INV_PI / l->area;
        direct = 1.0f / l->area;

        le = area_light_radiance(s, l, b);
    }
#ifdef HAS_ENV_LIGHT
    else if (l->type == LIGHT_ENV) {
        float3 d;
        float pd;
        if (l->env_width == 0) { d = bd_uniform_sphere(u1, u2); pd = 0.25f * MLT_INV_PI; }
        else pd = env_sample(l, s->env, (float3)(0.0f, 1.0f, 0.0f), u1, u2, &d);
        if (!(pd > 0.0f)) return 0;
        float r = s->info->scene_center.w;
        w->o = bd_disk_origin(s, -d, u3, u4);
        w->d = -d;
        emit = pd / (MLT_PI * r * r);
        direct = 1.0f;  /* NEE's pdf (pick cancels) comes at the first vertex (bd_light_dvcm) */
        le = env_radiance(l, s->env, d);
        w->finite = 0;
        w->env_first = 1;
    }
#endif
#ifdef HAS_PUNCTUAL_LIGHTS
    else if (l->type == LIGHT_DIRECTIONAL) {
        w->d = l->p0.xyz;
        w->o = bd_disk_origin(s, l->p0.xyz, u3, u4);
        emit = bd_emit_pdf(s, l, -w->d, 1.0f);
        direct = 1.0f;
        le = l->radiance.xyz;
        delta = 1;
        w->finite = 0;
    } else {
        float3 d;
        if (l->type == LIGHT_SPOT) {
            /* Uniform over the cone of cos_outer about the spot's axis. */
            float ct = 1.0f - u3 * (1.0f - l->cos_outer), st = safe_sqrt(1.0f - ct * ct), phi = 2.0f * MLT_PI * u4;
            float3 t, bt;
            make_frame(l->axis.xyz, &t, &bt);
            d = from_local((float3)(st * cos(phi), st * sin(phi), ct), t, bt, l->axis.xyz);
            le = l->radiance.xyz * spot_falloff(l, ct);
        } else {
            d = bd_uniform_sphere(u3, u4);
            le = l->radiance.xyz;
        }
        emit = bd_emit_pdf(s, l, -d, 1.0f);
        w->d = d;
        w->o = l->p0.xyz;
        direct = 1.0f;
        delta = 1;
    }
#else
    else return 0;
#endif
    if (!(emit > 0.0f) || !bd_nonzero(le)) return 0;
    w->beta = le * (cos_l / (pick * emit));
    w->dvcm = bd_mis(direct / emit);
    w->dvc = delta ? 0.0f : bd_mis(cos_l / (pick * emit));
    return 1;
}

/* s = 0: the camera walk's vertex z is on an emitter (first: z = z1, no other strategy). */
static inline float3 bd_emitter_hit(const Scene* s, const BdVertex* z, int first, int mis) {
    if (!bd_nonzero(z->le) || !bd_keep(z->spec)) return (float3)(0.0f);
    float3 c = z->beta * z->le;
    if (first || !mis) return c;
#ifdef HAS_AREA_LIGHTS
    if (z->emitter < 0) return c;  /* an emitter no light samples: only this strategy finds it */
    const __global Light* l = s->lights + z->emitter;
    float direct = l->pmf / l->area, emit = l->pmf * bd_emit_pdf(s, l, -z->wo, fabs(dot(l->axis.xyz, z->wo)));
    return c / (1.0f + bd_mis(direct) * z->dvcm + bd_mis(emit) * z->dvc);
#else
    return c;
#endif
}

/* s = 0 at the environment: the walk w left camera vertex z (null: the camera itself) to infinity. */
static inline float3 bd_env_hit(const Scene* s, const BdVertex* z, const BdWalk* w, int mis) {
#ifdef HAS_ENV_LIGHT
    const __global Light* l = scene_env(s);
    if (!l || !bd_keep(w->spec)) return (float3)(0.0f);
    float3 c = w->beta * env_radiance(l, s->env, w->d);
    if (!z || !mis) return c;
    float direct = l->pmf * env_pdf(l, s->env, w->d, bd_frame_normal(z, z->wo));
    float emit = l->pmf * bd_emit_pdf(s, l, w->d, 1.0f);
    return c / (1.0f + bd_mis(direct) * w->dvcm + bd_mis(emit) * w->dvc);
#else
    return (float3)(0.0f);
#endif
}

/* s = 1: next-event estimation at camera vertex z from the connection
 * stream (pick, u, v), by pt's sample_light. */
static inline float3 bd_nee(const Scene* s, Sampler* smp, const BdVertex* z, int mis, uint* rays) {
    if (!bd_keep(z->spec)) return (float3)(0.0f);
    LightSample ls;
    if (!sample_light(s, z->p, bd_frame_normal(z, z->wo), sampler_get(smp, bd_dim(BD_CONNECT, 0)),
                      sampler_get(smp, bd_dim(BD_CONNECT, 1)), sampler_get(smp, bd_dim(BD_CONNECT, 2)), &ls))
        return (float3)(0.0f);
    float fwd, rev;
    float3 f = bd_eval(z, z->wo, ls.wi, &fwd, &rev);
    if (!bd_nonzero(f)) return (float3)(0.0f);
    float3 c = z->beta * f * ls.L * (fabs(dot(z->ns, ls.wi)) / ls.pdf);
    if (mis) {
        /* NEE's solid-angle pdf without the pick (delta lights: the d^2, or 1
         * at infinity, that sample_light divided their intensity by), the
         * light's cosine and the emission pdf of the same light point. */
        const __global Light* l = s->lights + ls.light;
        float direct = ls.is_delta ? (ls.at_infinity ? 1.0f : ls.dist * ls.dist) : ls.pdf / l->pmf;
        float cos_l = l->type == LIGHT_AREA ? -dot(ls.ln, ls.wi) : 1.0f;
        float emit = bd_emit_pdf(s, l, ls.wi, cos_l);
        float wl = ls.is_delta ? 0.0f : bd_mis(fwd / ls.pdf);
        float wc = bd_mis(emit * fabs(dot(z->ng, ls.wi)) / (direct * cos_l)) * (z->dvcm + z->dvc * bd_mis(rev));
        c /= wl + 1.0f + wc;
    }
    if (ls.at_infinity) return bd_visible_inf(s, z->p, z->ng, ls.wi, rays) ? c : (float3)(0.0f);
    return bd_visible(s, z->p, z->ng, ls.lp, ls.ln, rays) ? c : (float3)(0.0f);
}

#ifdef BD_MNEE
/* Manifold next-event estimation at camera vertex z_i (mnee.h) from NEE's numbers, for the paths
 * x S+ L whose camera prefix starts with a delta vertex (z_1) and has no two non-delta vertices
 * in a row (E S+ D S+ L, E S D S D S S L, ...). Of bdpt's strategies only s = 0 builds those: a
 * connection needs two adjacent non-delta vertices, light tracing a non-delta z_1, NEE a
 * non-delta vertex before the light. So the partition of mnee.h is between the two: s = 0 weighs
 * MNEE's own paths 0 (bd_camera_walk) and MNEE takes no MIS weight. Paths with another strategy
 * (E x S+ L, a caustic seen directly) stay with bdpt's MIS, which finds them far better.
 * rays: three counters (mnee.h). */
static inline float3 bd_mnee(const Scene* s, Sampler* smp, const BdVertex* z, int i, uint* rays) {
    float3 zero = (float3)(0.0f), c, d;
    float pdf_a, pl_dwda;
    int D = s->info->max_depth;
    if (z->bp.delta || i + 1 > D) return zero;
    int k = mnee_connect(s, z->p, z->ng, sampler_get(smp, bd_dim(BD_CONNECT, 0)), sampler_get(smp, bd_dim(BD_CONNECT, 1)),
                         sampler_get(smp, bd_dim(BD_CONNECT, 2)), &c, &d, &pdf_a, &pl_dwda, rays);
    if (k < 1 || i + k > D) return zero;
    float fwd, rev;
    float3 f = bd_eval(z, z->wo, d, &fwd, &rev);
    return z->beta * f * c * (fabs(dot(z->ns, d)) * mnee_mis(pdf_a, fwd, pl_dwda));
}
/* s = 0's weight of emission at camera vertex z reached through the chain mt tracks from x (the
 * vertex mz): 1 - mnee_mis if MNEE owns the path (bd_mnee), else 1. */
static inline float bd_mnee_s0_weight(const Scene* s, const MneeTrack* mt, const BdVertex* mz, const BdVertex* z, uint* rays) {
    float3 d;
    float pdf_a, pl_dwda, fwd, rev;
    if (z->emitter < 0 || !mnee_owns(s, mt, z->emitter, z->p, &d, &pdf_a, &pl_dwda, rays)) return 1.0f;
    bd_eval(mz, mz->wo, d, &fwd, &rev);
    return 1.0f - mnee_mis(pdf_a, fwd, pl_dwda);
}
#endif

/* s, t >= 2: connects camera vertex z with light vertex y (visibility included). */
static inline float3 bd_connect(const Scene* s, const BdVertex* z, const BdVertex* y, int mis, uint* rays) {
    if (!bd_keep(z->spec | y->spec)) return (float3)(0.0f);
    float3 v = y->p - z->p;
    float d2 = dot(v, v);
    if (!(d2 > 0.0f)) return (float3)(0.0f);
    float3 d = v * rsqrt(d2);
    float cf, cr, lr, lf;
    float3 fc = bd_eval(z, z->wo, d, &cf, &cr);
    if (!bd_nonzero(fc)) return (float3)(0.0f);
    float3 fl = bd_eval(y, -d, y->wo, &lr, &lf);  /* f*(y.wo, -d) = f(-d, y.wo) */
    if (!bd_nonzero(fl)) return (float3)(0.0f);
    float3 c = z->beta * fc * y->beta * fl * (fabs(dot(z->ns, d)) * bd_light_cos(y, -d) / d2);
    if (!bd_nonzero(c)) return (float3)(0.0f);
    if (mis) {
        float cam_a = cf * fabs(dot(y->ng, d)) / d2, light_a = lf * fabs(dot(z->ng, d)) / d2;
        float wl = bd_mis(cam_a) * (bd_light_dvcm(s, y, -d) + y->dvc * bd_mis(lr));
        float wc = bd_mis(light_a) * (z->dvcm + z->dvc * bd_mis(cr));
        c /= wl + 1.0f + wc;
    }
    return bd_visible(s, z->p, z->ng, y->p, y->ng, rays) ? c : (float3)(0.0f);
}

/* t = 1: light vertex y seen by the camera; the splat's value and its film position. */
static inline float3 bd_to_camera(const Scene* s, const BdVertex* y, int mis, float* fx, float* fy, uint* rays) {
    Camera c = s->info->camera;
    float cos_cam;
    if (!bd_keep(y->spec) || c.orthographic || !camera_project(c, y->p, fx, fy, &cos_cam)) return (float3)(0.0f);
    float3 v = c.position.xyz - y->p;
    float d2 = dot(v, v);
    if (!(d2 > 0.0f)) return (float3)(0.0f);
    float3 d = v * rsqrt(d2);
    float rev, fwd;
    float3 f = bd_eval(y, d, y->wo, &rev, &fwd);
    if (!bd_nonzero(f)) return (float3)(0.0f);
    float npix = (float)(c.width * c.height);
    float cam_w = 1.0f / (camera_pixel_area(c) * cos_cam * cos_cam * cos_cam);  /* film density 1 per pixel */
    float3 val = y->beta * f * (bd_light_cos(y, d) * cam_w / (d2 * npix));
    if (mis) {
        float cam_a = cam_w * fabs(dot(y->ng, d)) / d2;
        val /= 1.0f + bd_mis(cam_a / npix) * (bd_light_dvcm(s, y, d) + y->dvc * bd_mis(rev));
    }
    return bd_visible(s, y->p, y->ng, c.position.xyz, (float3)(0.0f), rays) ? val : (float3)(0.0f);
}

/* Russian roulette on a throughput ratio (bdpt only; pt's law, rr_survival,
 * with the camera walk's eta^2 divided out). Returns 0 to stop. */
static inline int bd_roulette(const Scene* s, Sampler* smp, int dim, int bounce, float ratio, BdWalk* w) {
    /* dim: the bounce's fourth number */
    if (bounce + 1 < s->info->rr_depth) return 1;
    float p = rr_survival(ratio, w->eta_scale);
    if (!(p < 1.0f)) return 1;
    if (sampler_get(smp, dim) >= p) return 0;
    w->beta /= p;
    return 1;
}

/* A vertex packed into the LightVertex layout and back (global memory keeps them so). */
static inline LightVertex bd_pack(const BdVertex* v) {
    LightVertex lv;
    lv.p = (float4)(v->p, v->dvcm);
    lv.ng = (float4)(v->ng, v->dvc);
    lv.ns = (float4)(v->ns, v->bp.metallic);
    lv.wo = (float4)(v->wo, v->bp.alpha);
    lv.beta = (float4)(v->beta, v->bp.specular);
    lv.base = (float4)(v->bp.base, v->bp.ior);
    lv.spec = (float4)(v->bp.spec_color, v->bp.transmission);
    lv.flags = (v->bp.thin ? LV_THIN : 0) | (v->bp.delta ? LV_DELTA : 0) | (v->flags & LV_ENV_FIRST) | (v->spec ? LV_SPEC : 0);
    lv.pad0 = lv.pad1 = lv.pad2 = 0;
    return lv;
}
static inline BdVertex bd_unpack(LightVertex lv) {
    BdVertex v;
    v.p = lv.p.xyz; v.dvcm = lv.p.w;
    v.ng = lv.ng.xyz; v.dvc = lv.ng.w;
    v.ns = lv.ns.xyz; v.bp.metallic = lv.ns.w;
    v.wo = lv.wo.xyz; v.bp.alpha = lv.wo.w;
    v.beta = lv.beta.xyz; v.bp.specular = lv.beta.w;
    v.bp.base = lv.base.xyz; v.bp.ior = lv.base.w;
    v.bp.spec_color = lv.spec.xyz; v.bp.transmission = lv.spec.w;
    v.bp.thin = (lv.flags & LV_THIN) != 0;
    v.bp.delta = (lv.flags & LV_DELTA) != 0;
    v.flags = lv.flags & LV_ENV_FIRST;
    v.spec = (lv.flags & LV_SPEC) != 0;
    v.le = (float3)(0.0f);
    v.emitter = -1;
    v.material = -1;
    return v;
}
static inline void bd_store(__global LightVertex* out, const BdVertex* v) { *out = bd_pack(v); }
static inline BdVertex bd_load(const __global LightVertex* in) { return bd_unpack(*in); }

/* ---- Every strategy of one sample (the bdpt kernel) ---- */

/* Traces the light subpath, splatting t = 1 into the film (scaled by
 * `splat`) and keeping its vertices y1 .. in lv (at most max_depth - 1 are
 * needed: a connection adds two vertices); returns how many were kept. */
static inline int bd_light_walk(const Scene* s, Sampler* smp, __global LightVertex* lv, __global float* film,
                                uint* rays) {
    int D = s->info->max_depth;
    BdWalk w;
    if (D < 1 || !bd_light_start(s, smp, &w)) return 0;
    float b0 = max3(w.beta);
    int kept = 0;
    for (int j = 1; j <= D; ++j) {
        Hit hit;
        ++*rays;
        if (!scene_intersect(s, w.o, w.d, INFINITY, &hit)) break;
        BdVertex y = bd_vertex(s, &hit, w.o, w.d);
        bd_arrive(&w, &y, hit.t);

        /* y_j with the camera: s = j + 1, t = 1, depth j. */
        float fx, fy;
        float3 c = bd_to_camera(s, &y, 1, &fx, &fy, rays);
        if (bd_nonzero(c)) film_splat(film, s->info, fx, fy, c);
        if (j < D) bd_store(lv + kept++, &y);
        if (j >= D) break;
        int i = BD_EMIT_DIMS + BD_BOUNCE_DIMS * (j - 1);
        if (!bd_scatter(s, smp, i, &y, 1, &w)) break;

        if (!bd_roulette(s, smp, bd_dim(BD_LIGHT, i + 3), j - 1, max3(w.beta) / b0, &w)) break;
    }
    return kept;
}

/* Traces the camera subpath from film position (fx, fy) and gathers s = 0,
 * s = 1 and the connections to the nl stored light vertices. */
static inline float3 bd_camera_walk(const Scene* s, Sampler* smp, float fx, float fy, const __global LightVertex* lv,
                                    int nl, uint* rays) {
    int D = s->info->max_depth;
    BdWalk w = bd_camera_start(s, fx, fy);
    float3 L = (float3)(0.0f);
    BdVertex z;
#ifdef BD_MNEE
    MneeTrack mt;  /* the last non-delta vertex and the refractions since, while only s = 0 builds the path */
    BdVertex mz;   /* the vertex mt's x is */
    mnee_track_start(&mt);
    int lonely = 1, prev_nd = 0;  /* no two non-delta vertices in a row so far, z_1 delta; z_{i-1} non-delta */
#endif
    for (int i = 1;; ++i) {
        Hit hit;
        ++*rays;
        if (!scene_intersect(s, w.o, w.d, INFINITY, &hit)) {
            L += bd_env_hit(s, i == 1 ? 0 : &z, &w, 1);
            break;
        }
        z = bd_vertex(s, &hit, w.o, w.d);
        bd_arrive(&w, &z, hit.t);
        /* z_i: t = i + 1. s = 0 has depth i - 1, s = 1 depth i, y_j depth i + j. */
        float3 e = bd_emitter_hit(s, &z, i == 1, 1);
#ifdef BD_MNEE
        if (bd_nonzero(e) && mt.open && mt.k >= 1) e *= bd_mnee_s0_weight(s, &mt, &mz, &z, rays);
#endif
        L += e;
        if (i > D) break;
        L += bd_nee(s, smp, &z, 1, rays);
#ifdef BD_MNEE
        if (!z.bp.delta && (i == 1 || prev_nd)) lonely = 0;
        prev_nd = !z.bp.delta;
        if (!z.bp.delta) {
            if (lonely) {
                mnee_track_x(&mt, z.p, z.ng);
                mz = z;
                L += bd_mnee(s, smp, &z, i, rays);
            } else {
                mnee_track_start(&mt);
            }
        }
#endif
        for (int j = 0; j < nl && i + j + 1 <= D; ++j) {
            BdVertex y = bd_load(lv + j);
            L += bd_connect(s, &z, &y, 1, rays);
        }
        int k = BD_BOUNCE_DIMS * (i - 1);
        if (!bd_scatter(s, smp, k, &z, 0, &w)) break;
#ifdef BD_MNEE
        if (z.bp.delta) mnee_track_delta(s, &mt, z.material, z.p, dot(w.d, z.ng) * dot(z.wo, z.ng) < 0.0f);
#endif
        if (!bd_roulette(s, smp, bd_dim(BD_CAMERA, k + 3), i - 1, max3(w.beta), &w)) break;
    }
    return L;
}

/* ---- One strategy of one depth (MMLT, and the strategy tests) ---- */

/* The contribution of strategy (s, t), MIS-weighted or not, from the sample's
 * streams; t = 1 sets the film position, otherwise it is (fx, fy) as given. */
static inline float3 bd_strategy(const Scene* sc, Sampler* smp, int s, int t, int mis, float* fx, float* fy,
                                 uint* rays) {
    float3 zero = (float3)(0.0f);
    BdVertex z, y;
    /* The camera subpath: z1 .. z_{t-1}. */
    if (t >= 2) {
        BdWalk w = bd_camera_start(sc, *fx, *fy);
        for (int i = 1; i < t; ++i) {
            Hit hit;
            ++*rays;
            if (!scene_intersect(sc, w.o, w.d, INFINITY, &hit))
                return (s == 0 && i == t - 1) ? bd_env_hit(sc, i == 1 ? 0 : &z, &w, mis) : zero;
            z = bd_vertex(sc, &hit, w.o, w.d);
            bd_arrive(&w, &z, hit.t);
            if (i == t - 1) break;
            if (!bd_scatter(sc, smp, BD_BOUNCE_DIMS * (i - 1), &z, 0, &w)) return zero;
        }
        if (s == 0) return bd_emitter_hit(sc, &z, t == 2, mis);
        if (s == 1) return bd_nee(sc, smp, &z, mis, rays);
    }
    /* The light subpath: y1 .. y_{s-1}. */
    BdWalk w;
    if (!bd_light_start(sc, smp, &w)) return zero;
    for (int j = 1; j < s; ++j) {
        Hit hit;
        ++*rays;
        if (!scene_intersect(sc, w.o, w.d, INFINITY, &hit)) return zero;
        y = bd_vertex(sc, &hit, w.o, w.d);
        bd_arrive(&w, &y, hit.t);
        if (j == s - 1) break;
        if (!bd_scatter(sc, smp, BD_EMIT_DIMS + BD_BOUNCE_DIMS * (j - 1), &y, 1, &w)) return zero;
    }
    if (t == 1) return bd_to_camera(sc, &y, mis, fx, fy, rays);
    return bd_connect(sc, &z, &y, mis, rays);
}

/* MMLT's C(u) for a chain of depth `depth` (pbrt-v3 MLTIntegrator::L): the
 * strategy is one number, and the contribution is scaled by the number of
 * strategies it was picked from. */
static inline float3 mmlt_path(const Scene* sc, Sampler* smp, int depth, float* fx, float* fy, uint* rays) {
    int n = depth == 0 ? 1 : depth + 2;
    int s = depth == 0 ? 0 : min((int)(sampler_get(smp, BD_DIM_STRATEGY) * (float)n), n - 1);
    float3 c = bd_strategy(sc, smp, s, depth + 2 - s, 1, fx, fy, rays);
    return c * (float)n;
}

#endif
