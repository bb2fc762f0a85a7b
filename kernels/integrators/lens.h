/* lens.h: energy redistribution (Cline, Talbot and Egbert 2005, ERPT) over
 * Veach's lens perturbation (Veach 1997 §11.4.2), in path space.
 *
 * Measure. A path x1 .. xk is parameterised by its film point u instead of
 * x1 (the pinhole's importance times G(x0, x1) over |du/dA(x1)| is the
 * constant our film normalisation divides by, as in pt), and a specular
 * vertex's delta collapses the area integral of the vertex after it, leaving
 * its throughput. With x_{m+1} the first non-specular vertex, the
 * coordinates are (u, x_{m+2}, ..., xk) and
 *   f(x) = prod_{i<=m} rho_i * f_s(x_{m+1}) |ns.w| |ng_{m+2}.w| / d^2 * f_s(x_{m+2}) * suffix
 * (cosines as pt weighs them: the shading cosine where the BSDF scatters,
 * the geometric one where the segment lands), the suffix being everything
 * after x_{m+2}, fixed under the perturbation.
 *
 * The perturbation moves u by an offset of density 1/r on [r1, r2] pixels
 * (symmetric), retraces the m specular vertices with the same lobes
 * (bsdf_delta), requires x_{m+1} to land on a non-specular surface, and
 * reconnects it to x_{m+2}. The map is a translation in these coordinates and
 * its own inverse under the negated offset, so T(x->y) = T(y->x) and the
 * acceptance is min(1, F(y)/F(x)), F the luminance of f. Paths whose
 * x_{m+2} scatters by a delta lobe cannot be perturbed (no other y reaches
 * it) and neither can paths with more than PS_MAX_SPEC leading specular
 * vertices: their seeds are deposited as they are.
 *
 * Seeds: pt's estimator (NEE and BSDF-sampled emission, MIS) split into its
 * paths; each path that can be perturbed is a candidate with energy the
 * luminance of its weighted contribution, one of them is kept by weighted
 * reservoir sampling with the sum of their energies (so the energy density
 * placed on paths is F, as ERPT needs), the others are deposited directly. */
#ifndef MLT_LENS_H
#define MLT_LENS_H
#include "bdpt.h"
#include "path.h"

#define LENS_R1 0.1f  /* pixels: Veach's lower bound */

/* The lens perturbation as D-kernels of three sizes (sampling.h
 * lens_r2_size), picked per step by the generation's weights (cdf: their
 * running sums); the host adapts the weights between generations. Each size
 * is symmetric and the pick does not depend on the path, so the mixture keeps
 * F invariant. */
#define LENS_SIZES 3
static inline float lens_r2_of(const Scene* s, int k) {
    return lens_r2_size(s->info->camera.width, s->info->camera.height, k);
}
static inline int lens_pick(float4 cdf, float u) { return u < cdf.x ? 0 : (u < cdf.y ? 1 : 2); }

/* Statistics of lens size k for the adaptation, at stats[base + 3k ..]:
 * proposed, accepted (counted by the caller), and the per-chain sum of
 * a min(jump, cap)^2 over the chain's steps (x 64, summed over chains). */
#define LENS_STATS 14
static inline void lens_credit(float* jump2, int k, float a, float jump, float cap) {
    float j = fmin(jump, cap);
    jump2[k] += a * j * j;
}

static inline int ps_kind(const PathState* x) { return as_int(x->u.w) & 15; }
static inline int ps_m(const PathState* x) { return (as_int(x->u.w) >> 4) & 15; }
static inline int ps_lobes(const PathState* x) { return as_int(x->u.w) >> 8; }

/* One retraced specular vertex v (the same delta lobe as the recorded path's,
 * bsdf_delta): its throughput in the radiance convention, the ray leaving
 * it, and the local directions for callers that transport importance;
 * 0 if v has no such lobe or the lobe leaves on the wrong geometric side. */
static inline float3 ps_specular_step(const Scene* s, const BdVertex* v, int transmit, float3* o, float3* d,
                                      float3* wo_local, float3* wi_local) {
    float3 zero = (float3)(0.0f);
    if (!v->bp.delta) return zero;
    float3 t, b;
    make_frame(v->ns, &t, &b);
    float3 wo = to_local(v->wo, t, b, v->ns), wi;
    float3 rho = bsdf_delta(&v->bp, wo, transmit, &wi);
    if (!bd_nonzero(rho)) return zero;
    float3 wiw = from_local(wi, t, b, v->ns);
    int reflect = wi.z * wo.z > 0.0f;
    float side = dot(wiw, v->ng) * dot(v->wo, v->ng);
    if (reflect ? side <= 0.0f : side >= 0.0f) return zero;
    *o = offset_ray_origin(v->p, dot(wiw, v->ng) > 0.0f ? v->ng : -v->ng, s->info->scene_center.w);
    *d = wiw;
    *wo_local = wo;
    *wi_local = wi;
    return rho;
}

/* f of the path through film point (fx, fy) with x's camera-side structure
 * (kind, specular lobes, anchor or light end), the suffix left out; 0 if
 * that path does not exist (leaves the film, misses, meets another kind of
 * surface, is occluded). */
static inline float3 lens_eval(const Scene* s, const PathState* x, float fx, float fy, uint* rays) {
    float3 zero = (float3)(0.0f);
    Camera c = s->info->camera;
    if (!(fx >= 0.0f && fx < (float)c.width && fy >= 0.0f && fy < (float)c.height)) return zero;
    int kind = ps_kind(x), m = ps_m(x), lobes = ps_lobes(x);
    float3 o;
    float3 d = camera_ray(c, fx, fy, &o);
    float3 thr = (float3)(1.0f);
    for (int i = 0;; ++i) {
        Hit hit;
        ++*rays;
        if (!scene_intersect(s, o, d, INFINITY, &hit)) {
#ifdef HAS_ENV_LIGHT
            const __global Light* env = scene_env(s);
            if (i == m && kind == PS_EMITTER && x->suffix.w != 0.0f && env) return thr * env_radiance(env, s->env, d);
#endif
            return zero;
        }
        BdVertex v = bd_vertex(s, &hit, o, d);
        if (i == m) {
            if (kind == PS_EMITTER) return x->suffix.w != 0.0f ? zero : thr * v.le;
            float3 w;
            float d2 = 1.0f;
            float3 end;      /* the fixed vertex's factor: light emission and cosine, or f_s(x_{m+2}) and cosine */
            float3 q, qn;    /* the fixed vertex and its normal, for the shadow ray (unused at infinity) */
            int at_inf = kind == PS_LIGHT && x->suffix.w != 0.0f;
            if (kind == PS_LIGHT) {
                q = x->lp.xyz;
                qn = x->ln.xyz;
                const __global Light* l = s->lights + as_int(x->f.w);
                if (at_inf) {
                    w = x->lp.xyz;
                    end = x->le.xyz;
                } else {
                    float3 v2 = x->lp.xyz - v.p;
                    d2 = dot(v2, v2);
                    if (!(d2 > 0.0f)) return zero;
                    w = v2 * rsqrt(d2);
                    float3 ln = x->ln.xyz;
                    if (ln.x != 0.0f || ln.y != 0.0f || ln.z != 0.0f) {
                        float cl = -dot(ln, w);
                        if (!(cl > 0.0f)) return zero;  /* one-sided emitter */
                        end = x->le.xyz * cl;
                    } else {
                        float att = 1.0f;
#ifdef HAS_PUNCTUAL_LIGHTS
                        if (l->type == LIGHT_SPOT) att = spot_falloff(l, dot(l->axis.xyz, -w));
#endif
                        end = x->le.xyz * att;
                    }
                }
            } else {
                BdVertex a = bd_unpack(x->anchor);
                q = a.p;
                qn = a.ng;
                float3 v2 = a.p - v.p;
                d2 = dot(v2, v2);
                if (!(d2 > 0.0f)) return zero;
                w = v2 * rsqrt(d2);
                float af, ar;
                end = bd_eval(&a, -w, a.wo, &af, &ar) * fabs(dot(a.ng, w));
            }
            if (!bd_nonzero(end)) return zero;
            float pf, pr;
            float3 fy = bd_eval(&v, v.wo, w, &pf, &pr);
            if (!bd_nonzero(fy)) return zero;
            float3 val = thr * fy * end * (fabs(dot(v.ns, w)) / d2);
            int vis = at_inf ? bd_visible_inf(s, v.p, v.ng, w, rays) : bd_visible(s, v.p, v.ng, q, qn, rays);
            return vis ? val : zero;
        }
        /* A leading specular vertex: the same delta lobe as x's. */
        float3 wo, wi;
        float3 rho = ps_specular_step(s, &v, (lobes >> i) & 1, &o, &d, &wo, &wi);
        if (!bd_nonzero(rho)) return zero;
        thr *= rho;
    }
}

/* Caustic perturbation (Veach 1997 §11.4.3) of E D S^m L paths: the
 * direction w leaving the light point z toward x_{m+1} turns by an angle of
 * density 1/theta on [CAUSTIC_T1, CAUSTIC_T2] (radians, about a uniform
 * azimuth: symmetric in w and w'), the m specular vertices are retraced from
 * the light with the same lobes, and the non-specular vertex it lands on is
 * seen by the camera, wherever on the film that is. The path's f over the
 * proposal's density is then, up to the density (which cancels) and a
 * constant, what light tracing weighs such a path with (t = 1 in bdpt.h:
 * importance transport, the adjoint BSDF, Veach's shading-normal factor), so
 * the acceptance is min(1, F(y) / F(x)) of that weight. */
/* CAUSTIC_T1, CAUSTIC_T2 and the angle bound's three D-kernel sizes
 * (caustic_t2_size): sampling.h; picked and adapted as the lens sizes are
 * (ANGLE_STATS: their counters). */
#define ANGLE_STATS 23

static inline float3 caustic_dir(float3 w, float t2, float u1, float u2) {
    float th = t2 * exp(-log(t2 / CAUSTIC_T1) * u1);
    float c, sn = mlt_sincos(6.28318530717958647692f * u2, &c);
    float3 t, b;
    make_frame(w, &t, &b);
    float ct, st = mlt_sincos(th, &ct);
    return normalize(w * ct + (t * c + b * sn) * st);
}

/* The caustic path of x leaving its light point along w: its light-tracing
 * weight (0 if it leaves x's family) and its film position. */
static inline float3 caustic_eval(const Scene* s, const PathState* x, float3 w, float* fx, float* fy, uint* rays) {
    float3 zero = (float3)(0.0f);
    int m = ps_m(x), lobes = ps_lobes(x);
    BdVertex z = bd_unpack(x->anchor);
    float cz = dot(z.ng, w);
    if (!(cz > 0.0f)) return zero;  /* one-sided emitter */
    float r = s->info->scene_center.w;
    float3 thr = x->le.xyz * cz;
    float3 o = offset_ray_origin(z.p, z.ng, r), d = w;
    for (int i = 0; i <= m; ++i) {
        Hit hit;
        ++*rays;
        if (!scene_intersect(s, o, d, INFINITY, &hit)) return zero;
        BdVertex v = bd_vertex(s, &hit, o, d);
        if (i == m) {
            v.beta = thr;
            return bd_to_camera(s, &v, 0, fx, fy, rays);
        }
        /* From the light the last specular vertex comes first; lobes are in camera order. */
        float3 wo, wi;
        float3 rho = ps_specular_step(s, &v, (lobes >> (m - 1 - i)) & 1, &o, &d, &wo, &wi);
        if (!bd_nonzero(rho)) return zero;
        if (wi.z * wo.z <= 0.0f && bsdf_is_solid(&v.bp)) {  /* importance: no radiance scale (as bd_scatter) */
            float eta = wo.z > 0.0f ? v.bp.ior : 1.0f / v.bp.ior;
            rho *= eta * eta;
        }
        float cs = fabs(wi.z);
        rho *= cs > 0.0f ? bd_light_cos(&v, d) / cs : 0.0f;
        thr *= rho;
    }
    return zero;
}

/* f of x's own path (either family) and its film position. */
static inline float3 ps_eval_self(const Scene* s, const PathState* x, float* fx, float* fy, uint* rays) {
    if (ps_kind(x) == PS_CAUSTIC) return caustic_eval(s, x, x->anchor.wo.xyz, fx, fy, rays);
    *fx = x->u.x;
    *fy = x->u.y;
    return lens_eval(s, x, x->u.x, x->u.y, rays) * x->suffix.xyz;
}

/* The fixed vertex of a path as the state keeps it: surface point p with its
 * normals and BSDF, wo its direction toward the next vertex (light side). */
static inline LightVertex ps_anchor(float3 p, float3 ng, float3 ns, float3 wo, const BsdfParams* bp) {
    BdVertex a;
    a.p = p; a.ng = ng; a.ns = ns; a.wo = wo; a.beta = (float3)(0.0f);
    a.dvcm = a.dvc = 0.0f; a.bp = *bp; a.flags = 0; a.spec = 0;
    return bd_pack(&a);
}

/* Weighted reservoir of one candidate path (energy e): kept with probability e / (sum so far). */
static inline int ps_reservoir(float* sum, float e, float u) {
    if (!(e > 0.0f) || !isfinite(e)) return 0;
    *sum += e;
    return u * *sum < e;
}

/* A pt sample through (fx, fy) split into its paths (see the top): the
 * unperturbable ones' contributions are returned (to be deposited as they
 * are), one perturbable path is kept in *x with *energy the sum of the
 * perturbable ones' energies (0 if none). x->f holds its contribution's
 * colour until the chain evaluates it. */
static inline float3 lens_seed(const Scene* s, Sampler* smp, float fx, float fy, PathState* x, float* energy,
                               uint* rays) {
    const __global SceneInfo* info = s->info;
    PtWalk w = pt_start(s, fx, fy);
    float3 direct = (float3)(0.0f);
    float sum = 0.0f;
    int lead = 0, lobes = 0;     /* leading delta bounces (while all bounces so far were delta) and their lobes */
    int post = 0, plobes = 0;    /* delta bounces right after a non-specular x1 (caustic paths E D S+ L) */
    int caustic = 1;             /* every bounce after x1 so far was delta (with lead == 0) */
    int all_delta = 1;
    int movable = 1;             /* the path so far can be perturbed (anchor non-delta, lead <= PS_MAX_SPEC) */
    float3 suf = (float3)(1.0f); /* product past the anchor (colour only: scalars cancel) */
    LightVertex anchor;
    int have_anchor = 0;
    int cand = 0;                /* candidates so far, for the reservoir's numbers */
    int rbase = path_dims(info->max_depth);
    *energy = 0.0f;
    for (int depth = 0;; ++depth) {
        Hit hit;
        ++*rays;
        /* z_{depth+1}: index i = depth + 1; x_{m+1} is z_{lead+1} once a non-delta bounce happened. */
        int i = depth + 1;
        if (!scene_intersect(s, w.o, w.d, INFINITY, &hit)) {
#ifdef HAS_ENV_LIGHT
            const __global Light* env = scene_env(s);
            if (env) {
                float3 le = env_radiance(env, s->env, w.d);
                float3 c = w.beta * le * pt_env_weight(s, env, w.d, w.prev_delta, w.prev_pdf, w.prev_n);
                /* The sky as the end: reached from x_{m+1} (a light at infinity) or past the anchor. */
                int ok = movable && (all_delta ? lead <= PS_MAX_SPEC : 1);
                if (ok && bd_nonzero(c)) {
                    PathState y;
                    int kind = all_delta ? PS_EMITTER : (have_anchor ? PS_ANCHOR : PS_LIGHT);
                    y.u = (float4)(fx, fy, 0.0f, as_float(kind | lead << 4 | lobes << 8));
                    y.f = (float4)(c, as_float((int)(env - s->lights)));
                    y.suffix = (float4)(have_anchor ? suf * le : (float3)(1.0f), 1.0f);
                    y.lp = (float4)(w.d, 0.0f);
                    y.ln = (float4)(0.0f);
                    y.le = (float4)(le, 0.0f);
                    if (have_anchor) y.anchor = anchor;
                    if (kind == PS_ANCHOR) y.suffix.w = 0.0f;
                    if (ps_reservoir(&sum, luminance(c), sampler_get(smp, rbase + cand++))) *x = y;
                } else {
                    direct += c;
                }
            }
#endif
            break;
        }
        Surface sf = surface_at(s, &hit, w.o, w.d);
        int base = CAMERA_DIMS + depth * PATH_DIMS;
        float3 wo_w = -w.d;

        float3 le = material_emission(s, &sf);
        if ((le.x > 0.0f || le.y > 0.0f || le.z > 0.0f) && dot(wo_w, sf.ng) > 0.0f) {
            float3 c = w.beta * le * pt_emission_weight(s, &sf, w.prev_delta, w.prev_pdf, w.prev_p);
            /* Kinds: all bounces delta -> the emitter is x_{m+1}; the emitter is
             * x_{m+2} (lead + 2 == i) -> a light point; further -> past the anchor. */
            int kind = all_delta ? PS_EMITTER : (lead + 2 == i ? PS_LIGHT : PS_ANCHOR);
            int ok = all_delta ? lead <= PS_MAX_SPEC : movable;
#ifdef HAS_AREA_LIGHTS
            /* E D S^post L on an area light: the caustic perturbation's family. */
            if (!all_delta && lead == 0 && caustic && post >= 1 && post + 2 == i && post <= PS_MAX_SPEC &&
                sf.emitter >= 0) {
                PathState y;
                y.u = (float4)(fx, fy, 0.0f, as_float(PS_CAUSTIC | post << 4 | plobes << 8));
                y.f = (float4)(c, as_float(sf.emitter));
                y.suffix = (float4)((float3)(1.0f), 0.0f);
                y.lp = (float4)(sf.p, 0.0f);
                y.ln = (float4)(sf.ng, 0.0f);
                y.le = (float4)(le, 0.0f);
                /* The light point keeps only its place, normal and the direction w (no BSDF). */
                BsdfParams none = {(float3)(0.0f), (float3)(0.0f), 0.0f, 1.0f, 0.0f, 1.5f, 0.0f, 0, 0};
                y.anchor = ps_anchor(sf.p, sf.ng, sf.ns, wo_w, &none);
                if (ps_reservoir(&sum, luminance(c), sampler_get(smp, rbase + cand++))) *x = y;
                ok = -1;
            }
#endif
            if (ok < 0) {
            } else if (ok) {
                PathState y;
                y.u = (float4)(fx, fy, 0.0f, as_float(kind | lead << 4 | lobes << 8));
                y.f = (float4)(c, as_float(0));
                y.suffix = (float4)(kind == PS_ANCHOR ? suf * le : (float3)(1.0f), 0.0f);
                y.lp = (float4)(sf.p, 0.0f);
                y.ln = (float4)(sf.ng, 0.0f);
                y.le = (float4)(le, 0.0f);
                if (kind == PS_ANCHOR) y.anchor = anchor;
                if (ps_reservoir(&sum, luminance(c), sampler_get(smp, rbase + cand++))) *x = y;
            } else {
                direct += c;
            }
        }
        if (depth >= info->max_depth) break;

        PtVertex pv = pt_vertex(s, &sf, wo_w);
        LightSample ls;
        float3 f;
        float3 cn = pt_nee(s, smp, base, sf.p, &pv, &ls, &f, rays);
        if (bd_nonzero(cn)) {
            float3 c = w.beta * cn;
            /* This vertex is x_{m+1} (all delta so far: the light is x_{m+2}), the
             * anchor (lead + 2 == i: the light is past it), or past the anchor. */
            int kind = all_delta ? PS_LIGHT : PS_ANCHOR;
            int mv = all_delta ? lead <= PS_MAX_SPEC : movable;
            if (mv) {
                PathState y;
                y.u = (float4)(fx, fy, 0.0f, as_float(kind | lead << 4 | lobes << 8));
                y.f = (float4)(c, as_float(ls.light));
                y.lp = (float4)(ls.at_infinity ? ls.wi : ls.lp, 0.0f);
                y.ln = (float4)(ls.is_delta || ls.at_infinity ? (float3)(0.0f) : ls.ln, 0.0f);
                /* emission (area, distant, sky) or intensity (point, spot: the falloff is re-evaluated) */
                const __global Light* l = s->lights + ls.light;
                float3 em = ls.L;
                if (ls.is_delta && !ls.at_infinity) em = l->radiance.xyz;
                y.le = (float4)(em, 0.0f);
                if (kind == PS_LIGHT) {
                    y.suffix = (float4)((float3)(1.0f), ls.at_infinity ? 1.0f : 0.0f);
                } else if (lead + 2 == i) {
                    /* NEE from the anchor itself: it is this vertex, its next vertex the light point */
                    y.anchor = ps_anchor(sf.p, sf.ng, sf.ns, ls.wi, &pv.bp);
                    y.suffix = (float4)(ls.L, 0.0f);
                } else {
                    y.anchor = anchor;
                    y.suffix = (float4)(suf * f * ls.L, 0.0f);
                }
                if (ps_reservoir(&sum, luminance(c), sampler_get(smp, rbase + cand++))) *x = y;
            } else {
                direct += c;
            }
        }

        BsdfSample bs;
        if (!pt_continue(s, smp, base, depth, sf.p, &pv, &w, &bs)) break;
        float3 wi_w = w.d;
        int reflect = bs.wi.z * pv.wo.z > 0.0f;
        /* Path structure: leading delta bounces, the anchor (the vertex after x_{m+1}), the suffix. */
        if (!all_delta) {
            /* After x1: the delta run of a caustic path E D S+ */
            if (bs.is_delta && caustic) {
                if (post < 24) plobes |= (reflect ? 0 : 1) << post;
                ++post;
            } else {
                caustic = 0;
            }
        }
        if (all_delta) {
            if (bs.is_delta) {
                if (lead < 24) lobes |= (reflect ? 0 : 1) << lead;
                ++lead;
            } else {
                all_delta = 0;  /* this vertex is x_{m+1} */
            }
        } else if (!have_anchor) {
            /* this vertex is x_{m+2}: the anchor, facing its next vertex */
            anchor = ps_anchor(sf.p, sf.ng, sf.ns, wi_w, &pv.bp);
            have_anchor = 1;
            if (bs.is_delta) movable = 0;
        } else {
            suf *= bs.weight;
        }
        if (all_delta && lead > PS_MAX_SPEC) movable = 0;
    }
    *energy = sum;
    return direct;
}

#endif
