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
 * provided the move is an involution: the whole reverse move (from y by the
 * opposite offset) is made with the forward one, and y is rejected unless it
 * builds and returns to x (a chain through a sphere near its focus has
 * several roots; the reverse's own one-to-one check can fail where the
 * forward's passed). What is left is rounding: the reverse from y returns to
 * x within the walk's precision times the chain's magnification, not to x,
 * and from there its own check fails for about 2% of the caustic's moves
 * (Mlt.ManifoldRatioIsReciprocal, docs/manifold.md). */
#ifndef MLT_MLT_MANIFOLD_H
#define MLT_MLT_MANIFOLD_H
#include "mlt.h"
#include "manifold_scene.h"

/* x_a of a chain: D (position p, normal ng), fixed (its blocks are unused). */
static inline void mvm_start(float3 p, float3 ng, MfVertex* c) {
    c->p = p;
    c->n = c->ng = ng;
    c->dpdu = c->dpdv = c->dndu = c->dndv = (float3)(0.0f);
    c->id = -1;
    c->prim = -1;
    c->refract = 0;
    c->ior = 1.0f;
}

/* A chain D S^m2 X as manifold vertices: traced from D toward `aim` through
 * m2 specular vertices scattering as X's do (X's vertices m1 + 2 ..), ending
 * wherever the last ray lands: where a walk starts. */
static inline int mvm_chain(const Scene* s, float3 p, float3 ng, float3 aim, const PathView* X, int m1, int m2,
                            MfVertex* c, uint* rays) {
    mvm_start(p, ng, c);
    float3 d = normalize(aim - p);
    for (int i = 1; i <= m2 + 1; ++i) {
        ++*rays;
        if (!mf_trace_scene(s, c[i - 1].p, d, &c[i - 1], &c[i])) return 0;
        if (i <= m2) {
            c[i].refract = (pv_get(X, m1 + 1 + i).flags & PV_TRANSMIT) != 0;
            if (!mf_scatter(&c[i], d, &d)) return 0;
        }
    }
    return 1;
}

/* X's own chain D S^m2 L as manifold vertices, each segment aimed at X's next
 * vertex (not scattered from the previous one: near a caustic's focus the
 * light end moves by thousands of times a direction's rounding, so a chain
 * traced by scattering need not end where X does, though X is a path). Each
 * hit must be X's vertex (tol: the scene radius times 1e-4). */
static inline int mvm_own(const Scene* s, const PathView* X, int m1, int m2, MfVertex* c, uint* rays) {
    float sr = s->info->scene_center.w;
    BdVertex D = pv_get(X, m1 + 1);
    mvm_start(D.p, D.ng, c);
    for (int i = 1; i <= m2 + 1; ++i) {
        float3 q = pv_get(X, m1 + 1 + i).p;
        ++*rays;
        if (!mf_trace_scene(s, c[i - 1].p, normalize(q - c[i - 1].p), &c[i - 1], &c[i])) return 0;
        if (length(c[i].p - q) > 1e-4f * sr) return 0;
        if (i <= m2) c[i].refract = (pv_get(X, m1 + 1 + i).flags & PV_TRANSMIT) != 0;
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

/* mf_walk of chain c onto `target` (ending on surface light_id), counted:
 * walks[0] made, walks[1] converged, *steps their Newton steps, and the rays
 * each step traced (m2 + 1). */
static inline int mvm_walk(const Scene* s, MfVertex* c, int m2, float3 target, float tol, int light_id, uint* walks,
                           uint* steps, uint* rays) {
    int it = 0;
    ++walks[0];
    int ok = mf_walk(s, c, m2, target, tol, light_id, &it);
    *steps += (uint)it;
    *rays += (uint)it * (uint)(m2 + 1);
    walks[1] += ok ? 1u : 0u;
    return ok;
}

/* One manifold move of the path X (length K = m1 + m2 + 2; flags of its
 * camera vertices in xv, which x and its proposals share) to film point v:
 * X's own chain (mvm_own; *tx its |det T|), the camera retraced through X's
 * m1 delta lobes to D', the chain from D' walked (D' fixed) until it ends on
 * X's light point L, the chain from X's D walked from the new specular
 * vertices back onto L (it must give X's: another root means the move is not
 * one-to-one; roots apart are far apart, a root's position is known to the
 * walk's tolerance times |T|, so 1e-3 of the scene radius tells them), and
 * the new specular vertices found in the scene by rays aimed at the walk's
 * (z[m1 + 1 ..]). Walking from D toward the light goes the well-conditioned
 * way: from a fixed light through glass the map onto the floor compresses
 * near the focus, where the caustic is, and folds. z[0 .. K-2]: the new
 * y1 .. y(K-1). 1 if it built. */
static inline int mvm_move(const Scene* s, const __global LightVertex* xv, const PathView* X, int m1, int m2, float2 v,
                           BdVertex* z, float* tx, uint* walks, uint* steps, uint* rays) {
    Camera cam = s->info->camera;
    int K = m1 + m2 + 2;
    if (!(v.x >= 0.0f && v.x < (float)cam.width && v.y >= 0.0f && v.y < (float)cam.height)) return 0;
    float sr = s->info->scene_center.w, tol = 1e-5f * sr;
    BdVertex D = pv_get(X, m1 + 1), L = pv_get(X, K);
    MfVertex cx[MF_MAX_SPEC + 2], cy[MF_MAX_SPEC + 2];
    if (!mvm_own(s, X, m1, m2, cx, rays)) return 0;
    int light_id = cx[m2 + 1].id;
    *tx = mvm_det(cx, m2);
    if (!(*tx > 0.0f)) return 0;
    if (!mv_camera_retrace(s, xv, m1, 0, v, z, rays)) return 0;
    z[m1].flags = 0;
    /* from D' toward X's first specular vertex, walked onto L */
    if (!mvm_chain(s, z[m1].p, z[m1].ng, cx[1].p, X, m1, m2, cy, rays)) return 0;
    if (!mvm_walk(s, cy, m2, L.p, tol, light_id, walks, steps, rays)) return 0;
    if (!(mvm_det(cy, m2) > 0.0f)) return 0;
    /* from X's D toward the new first specular vertex, onto L: X's vertices again */
    MfVertex cb[MF_MAX_SPEC + 2];
    if (!mvm_chain(s, D.p, D.ng, cy[1].p, X, m1, m2, cb, rays)) return 0;
    if (!mvm_walk(s, cb, m2, L.p, tol, light_id, walks, steps, rays)) return 0;
    for (int i = 1; i <= m2; ++i)
        if (length(cb[i].p - cx[i].p) > 1e-3f * sr) return 0;
    /* the new specular vertices as the scene's */
    for (int i = 1; i <= m2; ++i) {
        BdVertex* a = &z[m1 + i - 1];
        float3 ld = normalize(cy[i].p - a->p);
        float3 lo = offset_ray_origin(a->p, dot(ld, a->ng) > 0.0f ? a->ng : -a->ng, sr);
        Hit h;
        ++*rays;
        if (!scene_intersect(s, lo, ld, INFINITY, &h)) return 0;
        BdVertex b = mv_hit(s, &h, lo, ld);
        int fl = pv_get(X, m1 + 1 + i).flags;
        b.flags = fl;
        z[m1 + i] = b;
        if (length(b.p - cy[i].p) > 1e-4f * sr) return 0;
        float3 o2, d2, wo, wi;
        if (!bd_nonzero(ps_specular_step(s, &b, (fl & PV_TRANSMIT) != 0, &o2, &d2, &wo, &wi))) return 0;
    }
    return 1;
}

/* The manifold perturbation of x (code m1 + 16 m2, x's K = m1 + m2 + 2) by
 * film offset off: y = mvm_move(x, ux + off). The move is an involution in
 * (film point, L) only where the reverse move, mvm_move(y, uy - off), builds
 * and gives x back; where it does not, the reverse density is 0 and so must
 * the forward acceptance be (detailed balance), so the whole reverse move is
 * made here and y rejected unless it returns to x. Both need K - 1 vertices
 * of z: manifold paths are at most MV_MAX_VERTS / 2 + 1 long. Returns the ratio
 * F(y)|det T(y)| / (F(x)|det T(x)|), unclamped (the acceptance is min(1, .);
 * 0: no proposal), with each |det T| the one computed from the path's own
 * chain (mvm_own), as the move from it computes it, so the two directions'
 * ratios are reciprocal; walks[0], walks[1]: the walks made and those that
 * converged; *steps: their Newton steps. */
static inline float mv_manifold(const Scene* s, const __global LightVertex* xv, int K, int code, float2 ux, float Fx,
                                float Lx, float2 off, BdVertex* z, PathView* y, float2* uy, float3* col_y, float* Ly,
                                uint* walks, uint* steps, uint* rays) {
    int m1 = code & 15, m2 = code >> 4;
    float2 v = ux + off;
    *uy = v;
    if (m2 < 1 || m2 > MF_MAX_SPEC || m1 + m2 + 2 != K || 2 * (K - 1) > MV_MAX_VERTS) return 0.0f;
    PathView xs = mv_self(xv, K);
    float tx, ty;
    if (!mvm_move(s, xv, &xs, m1, m2, v, z, &tx, walks, steps, rays)) return 0.0f;
    y->x = xv; y->z = z; y->w = 0; y->l = 0; y->na = K - 1; y->m = K; y->K = K;
    y->fl_l = 0;
    y->fl_r = xv[K - 1].pad0;
    *col_y = mv_colour(s, y, Ly);
    float Fy = luminance(*col_y);
    if (!(Fy > 0.0f) || !isfinite(Fy)) return 0.0f;
    /* the reverse move, into z's second half */
    BdVertex* zb = z + (K - 1);
    if (!mvm_move(s, xv, y, m1, m2, v - off, zb, &ty, walks, steps, rays)) return 0.0f;
    float sr = s->info->scene_center.w;
    for (int i = 1; i < K; ++i)
        if (length(zb[i - 1].p - pv_get(&xs, i).p) > 1e-3f * sr) return 0.0f;
    PathView xb = *y;  /* x as the reverse move rebuilt it */
    xb.z = zb;
    float Lb, Fb = luminance(mv_colour(s, &xb, &Lb));
    if (!(Fb > 0.0f) || !isfinite(Fb)) return 0.0f;
    float a = Fy / Fx * exp(*Ly - Lx) * (ty / tx);
    return isfinite(a) ? a : 0.0f;
}

#endif
