/* mlt_manifold.h: the manifold perturbation of mlt's paths (Jakob and
 * Marschner 2012 §5-6, "Manifold Exploration"), for the paths
 * E S^m1 D S^m2 L (L on an area light, 1 <= m2 <= MF_MAX_SPEC): light seen
 * through glass or in a mirror after a diffuse bounce, which the lens
 * perturbation cannot reconnect (D's next vertex is specular) and the
 * multi-chain perturbation reaches only by hitting the light by chance.
 *
 * The move: the film point moved by a symmetric offset (as the lens
 * perturbation), the camera retraced through the same m1 delta lobes to D',
 * then the specular chain L S^m2 D walked on its manifold (manifold.h) with L
 * fixed until it ends at D'. The path is a function of (film point, L);
 * mlt's measure has the film point and the first specular vertex S after D
 * free (D's delta-free successor), so in (film point, L) the target density
 * is F |dA_S / dA_L| with D fixed = F |det T|, T the tangent map of the
 * chain D S^m2 L from D (its x_a) to L (its x_b). The move is symmetric in
 * those coordinates, so its acceptance is
 *   min(1, F(y) |det T(y)| / (F(x) |det T(x)|)),
 * provided the move is one-to-one: the walk back from y to x's D must land
 * on x's specular vertices, or the proposal is rejected (a chain through a
 * sphere near its focus has several roots). */
#ifndef MLT_MLT_MANIFOLD_H
#define MLT_MLT_MANIFOLD_H
#include "mlt.h"
#include "manifold_scene.h"

/* x's chain L S^m2 D as manifold vertices, retraced from L toward x's own
 * vertices (they must be where x holds them: 1e-3 of the scene radius). */
static inline int mvm_light_chain(const Scene* s, const PathView* x, int m2, MfVertex* c, uint* rays) {
    int K = x->K;
    BdVertex L = pv_get(x, K);
    c[0].p = L.p;
    c[0].n = c[0].ng = L.ng;
    c[0].dpdu = c[0].dpdv = c[0].dndu = c[0].dndv = (float3)(0.0f);
    c[0].id = -1;
    c[0].prim = -1;
    c[0].refract = 0;
    c[0].ior = 1.0f;
    float tol = 1e-3f * s->info->scene_center.w;
    float3 d = normalize(pv_get(x, K - 1).p - L.p);
    for (int i = 1; i <= m2 + 1; ++i) {
        ++*rays;
        if (!mf_trace_scene(s, c[i - 1].p, d, &c[i - 1], &c[i])) return 0;
        BdVertex b = pv_get(x, K - i);
        if (length(c[i].p - b.p) > tol) return 0;
        if (i <= m2) {
            c[i].refract = (b.flags & PV_TRANSMIT) != 0;
            if (!mf_scatter(&c[i], d, &d)) return 0;
        }
    }
    return 1;
}

/* |det T| of the chain D S^m2 L from D (c: the chain from L, reversed here),
 * L's tangents any orthonormal pair on its plane. 0 if singular. */
static inline float mvm_det(const MfVertex* c, int m2) {
    MfVertex r[MF_MAX_SPEC + 2];
    for (int i = 0; i <= m2 + 1; ++i) r[i] = c[m2 + 1 - i];
    make_frame(r[m2 + 1].ng, &r[m2 + 1].dpdu, &r[m2 + 1].dpdv);
    r[0].dpdu = r[0].dpdv = (float3)(0.0f);  /* x_a is fixed: its blocks are not used */
    float4 t;
    if (!mf_tangent_map(r, m2, &t)) return 0.0f;
    float d = fabs(mf_det(t));
    return isfinite(d) ? d : 0.0f;
}

/* The manifold perturbation of x (code m1 + 16 m2, x's K = m1 + m2 + 2) by
 * film offset off. Returns the acceptance (0: no proposal); *walks, *steps:
 * the walks made and their Newton steps. */
static inline float mv_manifold(const Scene* s, const __global LightVertex* xv, int K, int code, float2 ux, float Fx,
                                float Lx, float2 off, BdVertex* z, PathView* y, float2* uy, float3* col_y, float* Ly,
                                uint* walks, uint* steps, uint* rays) {
    Camera cam = s->info->camera;
    int m1 = code & 15, m2 = code >> 4;
    float2 v = ux + off;
    *uy = v;
    if (m2 < 1 || m2 > MF_MAX_SPEC || m1 + m2 + 2 != K) return 0.0f;
    if (!(v.x >= 0.0f && v.x < (float)cam.width && v.y >= 0.0f && v.y < (float)cam.height)) return 0.0f;
    PathView xs = mv_self(xv, K);
    MfVertex cx[MF_MAX_SPEC + 2], cy[MF_MAX_SPEC + 2];
    if (!mvm_light_chain(s, &xs, m2, cx, rays)) return 0.0f;
    float tx = mvm_det(cx, m2);
    if (!(tx > 0.0f)) return 0.0f;
    /* the camera retraced through x's m1 delta lobes to D' */
    float3 o, d = camera_ray(cam, v.x, v.y, &o);
    for (int i = 0; i <= m1; ++i) {
        Hit h;
        ++*rays;
        if (!scene_intersect(s, o, d, INFINITY, &h)) return 0.0f;
        z[i] = mv_hit(s, &h, o, d);
        if (i == m1) break;
        int fl = xv[i].pad0;
        z[i].flags = fl;
        float3 wo, wi;
        if (!bd_nonzero(ps_specular_step(s, &z[i], (fl & PV_TRANSMIT) != 0, &o, &d, &wo, &wi))) return 0.0f;
    }
    z[m1].flags = 0;
    /* the light's chain walked to D', and back to D */
    float sr = s->info->scene_center.w, tol = 1e-5f * sr;
    for (int i = 0; i <= m2 + 1; ++i) cy[i] = cx[i];
    int it = 0;
    ++*walks;
    int ok = mf_walk(s, cy, m2, z[m1].p, tol, &it);
    *steps += (uint)it;
    *rays += (uint)it * (uint)(m2 + 1);
    if (!ok) return 0.0f;
    {
        MfVertex back[MF_MAX_SPEC + 2];
        for (int i = 0; i <= m2 + 1; ++i) back[i] = cy[i];
        ++*walks;
        int ob = mf_walk(s, back, m2, cx[m2 + 1].p, tol, &it);
        *steps += (uint)it;
        *rays += (uint)it * (uint)(m2 + 1);
        if (!ob) return 0.0f;
        for (int i = 1; i <= m2; ++i)
            if (length(back[i].p - cx[i].p) > 1e-4f * sr) return 0.0f;  /* another root: not one-to-one */
    }
    float ty = mvm_det(cy, m2);
    if (!(ty > 0.0f)) return 0.0f;
    /* y's specular vertices after D as the scene's vertices, traced from L through the walked chain */
    {
        BdVertex L = pv_get(&xs, K);
        float3 lo = offset_ray_origin(L.p, L.ng, sr), ld = normalize(cy[1].p - L.p);
        for (int i = 1; i <= m2; ++i) {
            Hit h;
            ++*rays;
            if (!scene_intersect(s, lo, ld, INFINITY, &h)) return 0.0f;
            BdVertex b = mv_hit(s, &h, lo, ld);
            int fl = xv[K - 1 - i].pad0;
            b.flags = fl;
            z[K - 1 - i] = b;
            if (length(b.p - cy[i].p) > 1e-4f * sr) return 0.0f;
            float3 wo, wi;
            if (!bd_nonzero(ps_specular_step(s, &b, (fl & PV_TRANSMIT) != 0, &lo, &ld, &wo, &wi))) return 0.0f;
        }
    }
    y->x = xv; y->z = z; y->w = 0; y->l = 0; y->na = K - 1; y->m = K; y->K = K;
    y->fl_l = 0;
    y->fl_r = xv[K - 1].pad0;
    *col_y = mv_colour(s, y, Ly);
    float Fy = luminance(*col_y);
    if (!(Fy > 0.0f) || !isfinite(Fy)) return 0.0f;
    float a = Fy / Fx * exp(*Ly - Lx) * (ty / tx);
    return isfinite(a) ? fmin(1.0f, a) : 0.0f;
}

#endif
