/* manifold.h: the specular manifold of a path segment and the walk on it
 * (Jakob and Marschner 2012, "Manifold Exploration", §4-5), shared by the
 * device and the host tests (compat.h).
 *
 * A chain is v[0] .. v[k+1]: v[0] = x_a fixed, v[1 .. k] smooth specular
 * vertices (mirror reflection or a solid dielectric's refraction), v[k+1] =
 * x_b. Each vertex carries an orthonormal parameterisation of its surface
 * (dpdu, dpdv: unit and orthogonal, in the surface's tangent plane: a
 * triangle's facet, or a sphere's tangent plane) and the derivatives of its
 * unit shading normal along them (dndu, dndv: interpolated normals make a flat
 * facet curved for the constraint).
 *
 * The constraint at a specular vertex i (wi toward v[i-1], wo toward v[i+1],
 * unit): H = eta_i wi + eta_o wo (the generalised half vector unnormalised,
 * eta the index on each direction's side; 1, 1 for a mirror) must be parallel
 * to the shading normal n: c_i = (s . (n x H), t . (n x H)) = 0 with (s, t)
 * an orthonormal basis of n's tangent plane held fixed while differentiating
 * (a row scaling of c changes neither its zeros nor the tangent map T below).
 * Its derivatives in the positions of v[i-1], v[i], v[i+1] are 2x2 blocks, so
 * the constraint Jacobian is block tridiagonal; with x_a fixed, the tangent
 * map T_j = dx_j / dx_b (x_j's surface coordinates per x_b's) solves
 * A T = -B, B = dc_k / dx_b, by block LU (the block Thomas algorithm).
 *
 * Generalised geometric term (Jakob and Marschner eq. 11's role): the
 * solid angle at x_a per area at x_b through the chain is
 * |ng_1 . w| / d^2 |det T_1| (w from x_a to v[1], d its length: the area at
 * v[1] per area at x_b, then the usual solid angle of v[1]'s area), and
 * G(x_a <-> x_b) = |cos at x_a| times that (for k = 0, |cos_a cos_b| / d^2). */
#ifndef MLT_MANIFOLD_H
#define MLT_MANIFOLD_H
#include "compat.h"

MLT_BEGIN

#define MF_MAX_SPEC 8      /* specular vertices in a chain, at most */
#define MF_MAX_ITER 40     /* Newton steps of one walk, at most */
#define MF_MIN_STEP 1e-4f  /* a walk whose step halves below this fails */
#define MF_POLISH 2        /* full Newton steps after the tolerance is met, while they halve the error */

typedef struct MfVertex {
    float3 p, n, ng;       /* position, unit shading normal, unit geometric normal (on n's side) */
    float3 dpdu, dpdv;     /* orthonormal tangents of the surface at p */
    float3 dndu, dndv;     /* derivatives of n along them */
    float ior;             /* index of refraction on -ng's side (the outside's is 1) */
    int refract;           /* the chain passes through here (else it reflects) */
    int id;                /* the surface it lies on (a walk keeps each vertex on its own) */
    int prim;              /* the primitive (triangle) under it: a walk may cross to a neighbour */
} MfVertex;

/* 2x2 matrices as float4 (x y; z w). */
MLT_FN float4 mf_mul(float4 a, float4 b) {
    return make_float4(a.x * b.x + a.y * b.z, a.x * b.y + a.y * b.w, a.z * b.x + a.w * b.z, a.z * b.y + a.w * b.w);
}
MLT_FN float4 mf_sub(float4 a, float4 b) { return make_float4(a.x - b.x, a.y - b.y, a.z - b.z, a.w - b.w); }
MLT_FN float mf_det(float4 a) { return a.x * a.w - a.y * a.z; }
/* Inverse; 0 (and *ok = 0) when singular. */
MLT_FN float4 mf_inv(float4 a, int* ok) {
    float d = mf_det(a);
    if (!(fabs(d) > 1e-20f) || !isfinite(d)) { *ok = 0; return make_float4(0.0f, 0.0f, 0.0f, 0.0f); }
    float r = 1.0f / d;
    return make_float4(a.w * r, -a.y * r, -a.z * r, a.x * r);
}
MLT_FN float2 mf_apply(float4 a, float2 v) { return make_float2(a.x * v.x + a.y * v.y, a.z * v.x + a.w * v.y); }

/* Indices on the two sides of specular vertex v for the direction wi (unit, away from v). */
MLT_FN void mf_etas(const MfVertex* v, float3 wi, float* eta_i, float* eta_o) {
    *eta_i = *eta_o = 1.0f;
    if (!v->refract) return;
    if (dot(wi, v->ng) > 0.0f) *eta_o = v->ior;
    else *eta_i = v->ior;
}

/* The tangent basis (s, t) of n the constraint is written in. */
MLT_FN void mf_basis(const MfVertex* v, float3* s, float3* t) {
    float3 a = v->dpdu - v->n * dot(v->n, v->dpdu);
    float l = length(a);
    if (!(l > 1e-6f)) {
        a = v->dpdv - v->n * dot(v->n, v->dpdv);
        l = length(a);
    }
    *s = a * (1.0f / l);
    *t = cross(v->n, *s);
}

/* One column of a constraint block: the change of c for a change dn of n and dh of H. */
MLT_FN float2 mf_dc(float3 s, float3 t, float3 n, float3 h, float3 dn, float3 dh) {
    float3 g = cross(dn, h) + cross(n, dh);
    return make_float2(dot(s, g), dot(t, g));
}
/* d(unit (q - p)) for a move e of q, with w = unit (q - p) and l = |q - p|. */
MLT_FN float3 mf_dunit(float3 w, float l, float3 e) { return (e - w * dot(w, e)) * (1.0f / l); }
MLT_FN float4 mf_cols(float2 a, float2 b) { return make_float4(a.x, b.x, a.y, b.y); }

/* The constraint at v[i] (1 <= i <= k) and its blocks in v[i-1], v[i], v[i+1]. */
MLT_FN float2 mf_constraint(const MfVertex* v, int i, float4* dprev, float4* dself, float4* dnext) {
    const MfVertex* a = v + i - 1;
    const MfVertex* x = v + i;
    const MfVertex* b = v + i + 1;
    float3 di = a->p - x->p, dout = b->p - x->p;
    float li = length(di), lo = length(dout);
    float3 wi = di * (1.0f / li), wo = dout * (1.0f / lo);
    float ei, eo;
    mf_etas(x, wi, &ei, &eo);
    float3 h = wi * ei + wo * eo;
    float3 s, t;
    mf_basis(x, &s, &t);
    float3 z = make_float3(0.0f, 0.0f, 0.0f);
    *dprev = mf_cols(mf_dc(s, t, x->n, h, z, mf_dunit(wi, li, a->dpdu) * ei),
                     mf_dc(s, t, x->n, h, z, mf_dunit(wi, li, a->dpdv) * ei));
    *dnext = mf_cols(mf_dc(s, t, x->n, h, z, mf_dunit(wo, lo, b->dpdu) * eo),
                     mf_dc(s, t, x->n, h, z, mf_dunit(wo, lo, b->dpdv) * eo));
    float3 hu = (mf_dunit(wi, li, x->dpdu) * ei + mf_dunit(wo, lo, x->dpdu) * eo) * -1.0f;
    float3 hv = (mf_dunit(wi, li, x->dpdv) * ei + mf_dunit(wo, lo, x->dpdv) * eo) * -1.0f;
    *dself = mf_cols(mf_dc(s, t, x->n, h, x->dndu, hu), mf_dc(s, t, x->n, h, x->dndv, hv));
    float3 g = cross(x->n, h);
    return make_float2(dot(s, g), dot(t, g));
}

/* The tangent map's first block T_1 = dx_1 / dx_b of the chain v[0 .. k+1]
 * (k >= 1), by block LU of A T = -B. Returns 0 where a pivot is singular. */
MLT_FN int mf_tangent_map(const MfVertex* v, int k, float4* t1) {
    if (k < 1 || k > MF_MAX_SPEC) return 0;
    float4 L[MF_MAX_SPEC], D[MF_MAX_SPEC], U[MF_MAX_SPEC], R[MF_MAX_SPEC];
    for (int i = 1; i <= k; ++i) {
        mf_constraint(v, i, &L[i - 1], &D[i - 1], &U[i - 1]);
        R[i - 1] = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
    }
    /* the last row's "next" block is B (x_b's coordinates): it moves to the right-hand side */
    R[k - 1] = make_float4(-U[k - 1].x, -U[k - 1].y, -U[k - 1].z, -U[k - 1].w);
    int ok = 1;
    /* forward elimination: D'_i = D_i - L_i D'_{i-1}^-1 U_{i-1}, R'_i = R_i - L_i D'_{i-1}^-1 R'_{i-1} */
    for (int i = 1; i < k; ++i) {
        float4 m = mf_mul(L[i], mf_inv(D[i - 1], &ok));
        D[i] = mf_sub(D[i], mf_mul(m, U[i - 1]));
        R[i] = mf_sub(R[i], mf_mul(m, R[i - 1]));
    }
    /* back substitution: X_k = D'_k^-1 R'_k, X_i = D'_i^-1 (R'_i - U_i X_{i+1}) */
    float4 x = mf_mul(mf_inv(D[k - 1], &ok), R[k - 1]);
    for (int i = k - 2; i >= 0; --i) x = mf_mul(mf_inv(D[i], &ok), mf_sub(R[i], mf_mul(U[i], x)));
    *t1 = x;
    return ok && isfinite(x.x) && isfinite(x.y) && isfinite(x.z) && isfinite(x.w);
}

/* Solid angle at v[0] per unit area at v[k+1] through the chain (k >= 0). 0 if singular. */
MLT_FN float mf_dw_da(const MfVertex* v, int k) {
    float3 d = v[1].p - v[0].p;
    float d2 = dot(d, d);
    if (!(d2 > 0.0f)) return 0.0f;
    float c1 = fabs(dot(v[1].ng, d)) / sqrt(d2);
    if (k == 0) return c1 / d2;
    float4 t;
    if (!mf_tangent_map(v, k, &t)) return 0.0f;
    return c1 / d2 * fabs(mf_det(t));
}
/* The generalised geometric term G(x_a <-> x_b); cos_a: |cos| at x_a (1 at a pinhole or point). */
MLT_FN float mf_geometry(const MfVertex* v, int k, float cos_a) { return cos_a * mf_dw_da(v, k); }

/* The direction leaving specular vertex v for a ray arriving with direction d
 * (unit, travelling toward v): the mirror direction about n, or Snell's with
 * the indices mf_etas gives. Returns 0 on total internal reflection. */
MLT_FN int mf_scatter(const MfVertex* v, float3 d, float3* out) {
    float3 wi = d * -1.0f;
    float c = dot(wi, v->n);
    if (!v->refract) {
        *out = v->n * (2.0f * c) - wi;
        return 1;
    }
    float ei, eo;
    mf_etas(v, wi, &ei, &eo);
    float3 n = c < 0.0f ? v->n * -1.0f : v->n;
    c = fabs(c);
    float inv = ei / eo;
    float sin2t = inv * inv * fmax(0.0f, 1.0f - c * c);
    if (sin2t >= 1.0f) return 0;
    float ct = sqrt(1.0f - sin2t);
    *out = wi * (-inv) + n * (inv * c - ct);
    return 1;
}

/* The Newton step's new position for v[1]: the move of x_b toward `target`
 * in its tangent plane, carried to v[1] by T_1, times `beta` (k = 0: x_b's own move). */
MLT_FN int mf_step(const MfVertex* v, int k, float3 target, float beta, float3* q) {
    if (k == 0) {  /* no chain: x_b is v[1] itself */
        *q = v[1].p + (target - v[1].p) * beta;
        return 1;
    }
    float4 t;
    if (!mf_tangent_map(v, k, &t)) return 0;
    const MfVertex* b = v + k + 1;
    float3 e = target - b->p;
    float2 du = mf_apply(t, make_float2(dot(e, b->dpdu), dot(e, b->dpdv)));
    *q = v[1].p + (v[1].dpdu * du.x + v[1].dpdv * du.y) * beta;
    return isfinite(q->x) && isfinite(q->y) && isfinite(q->z);
}

#ifdef MF_TRACE
/* The walk needs the includer's tracer: MF_TRACE(scene, o, d, from, &vertex)
 * intersects the ray o + t d (t > 0; `from` the vertex it leaves, or 0 at
 * x_a, for the origin offset) and fills the vertex's geometry (p, n, ng,
 * dpdu .. dndv, ior, refract as the surface's kind, id); 0 on a miss. MF_SCENE
 * is its scene type. */

/* Traces v[0] through v[1 .. k] from v[0] toward q into w (w[0] = v[0]); each
 * specular vertex must land on the surface its predecessor in v lay on, with
 * the same kind of scattering; x_b too unless loose_end (then any surface). */
MLT_FN int mf_retrace(const MF_SCENE* s, const MfVertex* v, int k, float3 q, int loose_end, MfVertex* w) {
    w[0] = v[0];
    float3 d = normalize(q - v[0].p);
    for (int i = 1; i <= k + 1; ++i) {
        if (!MF_TRACE(s, w[i - 1].p, d, i == 1 ? 0 : &w[i - 1], &w[i])) return 0;
        if (w[i].id != v[i].id && !(loose_end && i == k + 1)) return 0;
        w[i].refract = v[i].refract;
        if (i <= k && !mf_scatter(&w[i], d, &d)) return 0;
    }
    return 1;
}

/* The manifold walk (Jakob and Marschner §5): moves x_b = v[k+1] to `target`
 * (a point of a surface) keeping v[1 .. k] specular, v[0] fixed: Newton
 * steps through T_1, each projected back onto the scene by tracing from v[0];
 * a step that fails to trace or does not bring x_b closer is halved, a
 * success doubles the next (up to 1). Done when x_b is within tol of the
 * target (then polished); fails (returns 0, v unchanged) after MF_MAX_ITER steps or when the
 * step falls below MF_MIN_STEP. end_id < 0: x_b stays on its surface
 * throughout; end_id >= 0: x_b may land on any surface on the way (a small
 * light seen through glass is missed by the first guesses) and must end on
 * surface end_id. *iters: the steps taken. */
MLT_FN int mf_walk(const MF_SCENE* s, MfVertex* v, int k, float3 target, float tol, int end_id, int* iters) {
    MfVertex cur[MF_MAX_SPEC + 2], next[MF_MAX_SPEC + 2];
    for (int i = 0; i <= k + 1; ++i) cur[i] = v[i];
    float err = length(cur[k + 1].p - target), beta = 1.0f;
    int it = 0;
    while (err > tol) {
        if (it >= MF_MAX_ITER || beta < MF_MIN_STEP) { *iters = it; return 0; }
        ++it;
        float3 q;
        if (!mf_step(cur, k, target, beta, &q)) { *iters = it; return 0; }
        if (mf_retrace(s, cur, k, q, end_id >= 0, next)) {
            float e = length(next[k + 1].p - target);
            if (e < err) {
                for (int i = 0; i <= k + 1; ++i) cur[i] = next[i];
                err = e;
                beta = fmin(1.0f, 2.0f * beta);
                continue;
            }
        }
        beta *= 0.5f;
    }
    /* polish: Newton converges quadratically, so up to MF_POLISH more full steps
     * take the end to the rounding floor, which makes two walks onto one root
     * (a move and its reverse) agree far below tol where the chain magnifies */
    for (int p = 0; p < MF_POLISH && err > 0.0f; ++p) {
        float3 q;
        ++it;
        if (!mf_step(cur, k, target, 1.0f, &q) || !mf_retrace(s, cur, k, q, end_id >= 0, next)) break;
        float e = length(next[k + 1].p - target);
        if (!(e < 0.5f * err) || (end_id >= 0 && next[k + 1].id != end_id)) break;
        for (int i = 0; i <= k + 1; ++i) cur[i] = next[i];
        err = e;
    }
    *iters = it;
    if (end_id >= 0 && cur[k + 1].id != end_id) return 0;
    for (int i = 0; i <= k + 1; ++i) v[i] = cur[i];
    return 1;
}
#endif

MLT_END

#endif
