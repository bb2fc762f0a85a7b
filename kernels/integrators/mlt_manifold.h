/* mlt_manifold.h: the manifold perturbation of mlt's paths (Jakob and
 * Marschner 2012 §5-6, "Manifold Exploration"), for the paths
 * E S^m1 D S^m2 L (L on an area light, 1 <= m2 <= MF_MAX_SPEC): light seen
 * through glass or in a mirror after a diffuse bounce, which the lens
 * perturbation cannot reconnect (D's next vertex is specular) and the
 * multi-chain perturbation reaches only by hitting the light by chance.
 *
 * The move: the film point moved by a symmetric offset (as the lens
 * perturbation), the camera retraced through the same m1 delta lobes to D',
 * then the specular chain D' S^m2 walked on its manifold (manifold.h) with D'
 * fixed until it ends on x's light point L. The path is a function of (film point, L);
 * mlt's measure has the film point and the first specular vertex S after D
 * free (D's delta-free successor), so in (film point, L) the target density
 * is F |dA_S / dA_L| with D fixed = F |det T|, T the tangent map of the
 * chain D S^m2 L from D (its x_a) to L (its x_b). The move is symmetric in
 * those coordinates, so its acceptance is
 *   min(1, F(y) |det T(y)| / (F(x) |det T(x)|)),
 * provided the move is one-to-one: the reverse move's walk (from x's D,
 * starting at y's specular vertices) must land on x's, or the proposal is
 * rejected (a chain through a sphere near its focus has several roots). */
#ifndef MLT_MLT_MANIFOLD_H
#define MLT_MLT_MANIFOLD_H
#include "mlt.h"
#include "manifold_scene.h"

/* A chain D S^m2 X as manifold vertices: traced from D (position p, normal
 * ng) toward `aim` through m2 specular vertices scattering as x's do (x's
 * vertices m1 + 2 ..), ending wherever the last ray lands. */
static inline int mvm_chain(const Scene* s, float3 p, float3 ng, float3 aim, const PathView* x, int m1, int m2,
                            MfVertex* c, uint* rays) {
    c[0].p = p;
    c[0].n = c[0].ng = ng;
    c[0].dpdu = c[0].dpdv = c[0].dndu = c[0].dndv = (float3)(0.0f);  /* x_a is fixed: its blocks are unused */
    c[0].id = -1;
    c[0].prim = -1;
    c[0].refract = 0;
    c[0].ior = 1.0f;
    float3 d = normalize(aim - p);
    for (int i = 1; i <= m2 + 1; ++i) {
        ++*rays;
        if (!mf_trace_scene(s, c[i - 1].p, d, &c[i - 1], &c[i])) return 0;
        if (i <= m2) {
            c[i].refract = (pv_get(x, m1 + 1 + i).flags & PV_TRANSMIT) != 0;
            if (!mf_scatter(&c[i], d, &d)) return 0;
        }
    }
    return 1;
}

/* |det T| of the chain D S^m2 L (T = dS/dL with D fixed). 0 if singular. */
static inline float mvm_det(const MfVertex* c, int m2) {
    float4 t;
    if (!mf_tangent_map(c, m2, &t)) return 0.0f;
    float d = fabs(mf_det(t));
    return isfinite(d) ? d : 0.0f;
}

/* The manifold perturbation of x (code m1 + 16 m2, x's K = m1 + m2 + 2) by
 * film offset off: the camera retraced to D', then the chain from D' walked
 * (D' fixed) until it ends on x's light point L, and the chain from x's D
 * walked from y's specular vertices back to L (it must give x's: one-to-one).
 * Walking from D toward the light goes the well-conditioned way: from a
 * fixed light through glass the map onto the floor compresses near the
 * focus, where the caustic is, and folds. Returns the ratio
 * F(y)|det T(y)| / (F(x)|det T(x)|), unclamped (the acceptance is min(1, .);
 * 0: no proposal); *walks, *steps: the walks made and their Newton steps. */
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
    float sr = s->info->scene_center.w, tol = 1e-5f * sr;
    BdVertex D = pv_get(&xs, m1 + 1), L = pv_get(&xs, K);
    /* x's chain from D: it must reproduce x's vertices and end on its light point */
    MfVertex cx[MF_MAX_SPEC + 2], cy[MF_MAX_SPEC + 2], cb[MF_MAX_SPEC + 2];
    if (!mvm_chain(s, D.p, D.ng, pv_get(&xs, m1 + 2).p, &xs, m1, m2, cx, rays)) return 0.0f;
    for (int i = 1; i <= m2 + 1; ++i)
        if (length(cx[i].p - pv_get(&xs, m1 + 1 + i).p) > 1e-3f * sr) return 0.0f;
    int light_id = cx[m2 + 1].id;
    float tx = mvm_det(cx, m2);
    if (!(tx > 0.0f)) return 0.0f;
    /* the camera retraced through x's m1 delta lobes to D' */
    if (!mv_camera_retrace(s, xv, m1, v, z, rays)) return 0.0f;
    z[m1].flags = 0;
    /* from D' toward x's first specular vertex, walked onto L */
    if (!mvm_chain(s, z[m1].p, z[m1].ng, cx[1].p, &xs, m1, m2, cy, rays)) return 0.0f;
    int it = 0;
    ++*walks;
    int ok = mf_walk(s, cy, m2, L.p, tol, light_id, &it);
    *steps += (uint)it;
    *rays += (uint)it * (uint)(m2 + 1);
    if (!ok) return 0.0f;
    /* the reverse move's walk: from x's D toward y's first specular vertex, onto L */
    if (!mvm_chain(s, D.p, D.ng, cy[1].p, &xs, m1, m2, cb, rays)) return 0.0f;
    ++*walks;
    int ob = mf_walk(s, cb, m2, L.p, tol, light_id, &it);
    *steps += (uint)it;
    *rays += (uint)it * (uint)(m2 + 1);
    if (!ob) return 0.0f;
    for (int i = 1; i <= m2; ++i)
        if (length(cb[i].p - cx[i].p) > 1e-4f * sr) return 0.0f;  /* another root: not one-to-one */
    float ty = mvm_det(cy, m2);
    if (!(ty > 0.0f)) return 0.0f;
    /* y's specular vertices after D' as the scene's vertices, traced from D' through the walked chain */
    {
        float3 ld = normalize(cy[1].p - z[m1].p);
        float3 lo = offset_ray_origin(z[m1].p, dot(ld, z[m1].ng) > 0.0f ? z[m1].ng : -z[m1].ng, sr);
        for (int i = 1; i <= m2; ++i) {
            Hit h;
            ++*rays;
            if (!scene_intersect(s, lo, ld, INFINITY, &h)) return 0.0f;
            BdVertex b = mv_hit(s, &h, lo, ld);
            int fl = xv[m1 + i].pad0;
            b.flags = fl;
            z[m1 + i] = b;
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
    return isfinite(a) ? a : 0.0f;
}

#endif
