/* bdpt_test.cl: one bidirectional strategy alone, for the strategy tests
 * (tests/bdpt_test.cpp). Work item = pixel; each of spp samples evaluates
 * strategy (s, t) (mis: weighted, else unweighted) or, with s < 0, every
 * strategy of depth t summed with their weights; camera strategies add at
 * the pixel's film position, t = 1 splats where it lands.
 * reads: scene; writes: film, ray_count. */
#include "integrators/bdpt.h"

__kernel void bd_strategy_image(SCENE_PARAMS, __global float* film, __global uint* ray_count, uint seed, int s, int t,
                                int mis, uint first, uint spp) {
    int pix = get_global_id(0);
    Scene sc = make_scene(SCENE_ARGS);
    int w = info->camera.width, h = info->camera.height;
    if (pix >= w * h) return;
    uint rays = 0;
    for (uint k = 0; k < spp; ++k) {
        Sampler smp = sampler_pt(seed, 0x73747274u, (uint)pix, first + k);
        float px = (float)(pix % w) + sampler_get(&smp, 0), py = (float)(pix / w) + sampler_get(&smp, 1);
        int lo = s, hi = s;
        int tt = t;
        if (s < 0) { lo = 0; hi = t + 1; }  /* t is the depth: s + t' = depth + 2 */
        for (int ss = lo; ss <= hi; ++ss) {
            if (s < 0) {
                tt = t + 2 - ss;
                if (t == 0 && ss != 0) continue;  /* depth 0: s = 0 only */
            }
            float fx = px, fy = py;
            float3 c = bd_strategy(&sc, &smp, ss, tt, mis, &fx, &fy, &rays);
            if (bd_nonzero(c) && isfinite(c.x + c.y + c.z)) film_splat(film, info, fx, fy, c);
        }
    }
    atomic_add(ray_count, rays);
}

/* ---- The MIS weights of one path sum to 1 ----
 * Work item i samples one path of depth `depth` by a random strategy (s, t)
 * through bd_strategy and takes its production weight as the ratio of the
 * weighted to the unweighted contribution. Then it retraces the same
 * subpaths (the same numbers), keeps the path's vertices x0 (light) .. xk
 * (camera), and computes the power-heuristic weight of (s, t) from scratch:
 * p_i, the area density of the whole path under strategy i (i light
 * vertices), as the product of the densities of each vertex sampled from
 * its own side (Veach 1997 §10.2), then w_s = p_s^2 / sum_i p_i^2. The
 * explicit weights of one path sum to 1 by construction; matching them
 * strategy by strategy shows the production weights do too. Non-delta
 * surfaces and area lights only (the statistical strategy tests cover the
 * delta cases). out[4i ..]: production weight (-1: no contribution),
 * explicit weight, s, 0. */
typedef struct {
    float3 p, ng, ns;
    BsdfParams bp;
} MisVertex;

static inline MisVertex mis_vertex(const BdVertex* v) {
    MisVertex m;
    m.p = v->p; m.ng = v->ng; m.ns = v->ns; m.bp = v->bp;
    return m;
}

/* Solid-angle pdf at x of sampling the direction toward b, arriving from a. */
static inline float mis_dir_pdf(const MisVertex* x, float3 a, float3 b) {
    float3 t, bt;
    make_frame(x->ns, &t, &bt);
    float3 wo = to_local(normalize(a - x->p), t, bt, x->ns), wi = to_local(normalize(b - x->p), t, bt, x->ns);
    return bsdf_pdf(&x->bp, wo, wi);
}

/* Solid angle to area at y for a direction from x. */
static inline float mis_to_area(const MisVertex* x, const MisVertex* y) {
    float3 v = y->p - x->p;
    float d2 = dot(v, v);
    return fabs(dot(y->ng, v)) * rsqrt(d2) / d2;
}

#define MIS_MAX 8

__kernel void bd_mis_check(SCENE_PARAMS, __global float* out, uint seed, int depth) {
    int id = get_global_id(0);
    Scene sc = make_scene(SCENE_ARGS);
    Camera c = info->camera;
    __global float* o = out + 4 * id;
    Sampler smp = sampler_pt(seed, 0x6d697363u, (uint)id, 0u);
    int k = depth + 1;  /* x0 .. xk */
    int n = depth + 2;
    int s = min((int)(sampler_get(&smp, BD_DIM_STRATEGY) * (float)n), n - 1), t = n - s;
    float fx = sampler_get(&smp, 0) * (float)c.width, fy = sampler_get(&smp, 1) * (float)c.height;
    float fx1 = fx, fy1 = fy, fx0 = fx, fy0 = fy;
    uint rays = 0;
    float3 cw = bd_strategy(&sc, &smp, s, t, 1, &fx1, &fy1, &rays);
    float3 cu = bd_strategy(&sc, &smp, s, t, 0, &fx0, &fy0, &rays);
    o[0] = -1.0f; o[1] = 0.0f; o[2] = (float)s; o[3] = 0.0f;
    if (!(luminance(cu) > 0.0f)) return;
    o[0] = luminance(cw) / luminance(cu);

    /* Retrace: the camera subpath fills xk-1 down to xs, the light subpath x0 .. xs-1. */
    MisVertex x[MIS_MAX + 2];
    int light = -1;
    x[k].p = c.position.xyz;
    if (t >= 2) {
        BdWalk w = bd_camera_start(&sc, fx, fy);
        BdVertex z;
        for (int i = 1; i < t; ++i) {
            Hit hit;
            if (!scene_intersect(&sc, w.o, w.d, INFINITY, &hit)) return;
            z = bd_vertex(&sc, &hit, w.o, w.d);
            bd_arrive(&w, &z, hit.t);
            x[k - i] = mis_vertex(&z);
            if (i == t - 1) break;
            if (!bd_scatter(&sc, &smp, BD_BOUNCE_DIMS * (i - 1), &z, 0, &w)) return;
        }
        if (s == 0) light = z.emitter;
        if (s == 1) {
            LightSample ls;
            if (!sample_light(&sc, z.p, bd_frame_normal(&z, z.wo), sampler_get(&smp, bd_dim(BD_CONNECT, 0)),
                              sampler_get(&smp, bd_dim(BD_CONNECT, 1)), sampler_get(&smp, bd_dim(BD_CONNECT, 2)), &ls))
                return;
            light = ls.light;
            x[0].p = ls.lp;
            x[0].ng = ls.ln;
        }
    }
    if (s >= 2 || t == 1) {
        light = pick_light(&sc, sampler_get(&smp, bd_dim(BD_LIGHT, 0)));
        const __global Light* l = sc.lights + light;
        float2 b = sample_triangle(sampler_get(&smp, bd_dim(BD_LIGHT, 1)), sampler_get(&smp, bd_dim(BD_LIGHT, 2)));
        x[0].p = l->p0.xyz * (1.0f - b.x - b.y) + l->p1.xyz * b.x + l->p2.xyz * b.y;
        x[0].ng = l->axis.xyz;
        BdWalk w;
        if (!bd_light_start(&sc, &smp, &w)) return;
        for (int j = 1; j < s; ++j) {
            Hit hit;
            if (!scene_intersect(&sc, w.o, w.d, INFINITY, &hit)) return;
            BdVertex y = bd_vertex(&sc, &hit, w.o, w.d);
            bd_arrive(&w, &y, hit.t);
            x[j] = mis_vertex(&y);
            if (j == s - 1) break;
            if (!bd_scatter(&sc, &smp, BD_EMIT_DIMS + BD_BOUNCE_DIMS * (j - 1), &y, 1, &w)) return;
        }
    }
    if (light < 0) return;
    const __global Light* l = sc.lights + light;

    /* Densities of each vertex from the light side (pl) and the camera side (pe), in log. */
    float pl[MIS_MAX + 2], pe[MIS_MAX + 2];
    pl[0] = log(l->pmf / l->area);
    if (k >= 2) {
        float3 d01 = normalize(x[1].p - x[0].p);
        pl[1] = log(fabs(dot(l->axis.xyz, d01)) * MLT_INV_PI * mis_to_area(&x[0], &x[1]));
    }
    for (int j = 1; j + 1 <= k - 1; ++j) pl[j + 1] = log(mis_dir_pdf(&x[j], x[j - 1].p, x[j + 1].p) * mis_to_area(&x[j], &x[j + 1]));
    {
        float3 v = x[k - 1].p - c.position.xyz;
        float d2 = dot(v, v), cz = dot(v, c.forward.xyz) * rsqrt(d2);
        float film_area = (float)(c.width * c.height) * camera_pixel_area(c);
        pe[k - 1] = log(fabs(dot(x[k - 1].ng, v)) * rsqrt(d2) / d2 / (film_area * cz * cz * cz));
    }
    for (int j = k - 1; j >= 1; --j) pe[j - 1] = log(mis_dir_pdf(&x[j], x[j + 1].p, x[j - 1].p) * mis_to_area(&x[j], &x[j - 1]));
    /* log p_i = sum_{j < i} pl[j] + sum_{i <= j < k} pe[j]; strategies 0 .. k, not s = t = 1 (depth 0 only s = 0). */
    float lp[MIS_MAX + 2];
    for (int i = 0; i <= k; ++i) {
        float a = 0.0f;
        for (int j = 0; j < i; ++j) a += pl[j];
        for (int j = i; j < k; ++j) a += pe[j];
        lp[i] = a;
    }
    float sum = 0.0f;
    for (int i = 0; i <= k; ++i) {
        if (i == k && k == 1) continue;
        sum += exp(2.0f * (lp[i] - lp[s]));
    }
    o[1] = 1.0f / sum;
    /* The path's clearance: the least height of a segment's end over the
     * other end's surface. Where it is near the rays' origin offsets (a
     * path through a corner), the vertices' positions, from which the
     * explicit weight is computed, and the ray distances and directions the
     * walk used differ. */
    float clearance = INFINITY;
    for (int j = 0; j < k; ++j) {
        float3 v = x[j + 1].p - x[j].p;
        clearance = fmin(clearance, fabs(dot(v, x[j].ng)));
        if (j + 1 < k) clearance = fmin(clearance, fabs(dot(v, x[j + 1].ng)));
    }
    o[3] = clearance;
}
