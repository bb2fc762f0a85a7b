/* bvh.h: closest-hit and any-hit traversal of the flattened two-wide BVH
 * (layout in kernels/shared/types.h, docs/bvh.md) with the watertight
 * ray/triangle test of Woop, Benthin and Wald 2013 (JCGT 2(1)). */
#ifndef MLT_BVH_H
#define MLT_BVH_H
#include "shared/types.h"

/* The edge functions must be exactly antisymmetric between triangles sharing an
 * edge; a fused multiply-add would break that, so no contraction here. */
#pragma OPENCL FP_CONTRACT OFF

#define BVH_STACK 64

typedef struct {
    float3 o, d, inv_d;
    float tmax;
    /* watertight shear constants */
    int kx, ky, kz;
    float sx, sy, sz;
} Ray;

typedef struct {
    float t, b1, b2;     /* barycentrics of p1 and p2 (Embree's u, v) */
    int prim;
} Hit;

static inline float comp3(float3 v, int k) { return k == 0 ? v.x : (k == 1 ? v.y : v.z); }

static inline Ray make_ray(float3 o, float3 d, float tmax) {
    Ray r;
    r.o = o;
    r.d = d;
    r.inv_d = (float3)(1.0f / d.x, 1.0f / d.y, 1.0f / d.z);
    r.tmax = tmax;
    float3 ad = fabs(d);
    int kz = (ad.x > ad.y) ? (ad.x > ad.z ? 0 : 2) : (ad.y > ad.z ? 1 : 2);
    int kx = kz == 2 ? 0 : kz + 1;
    int ky = kx == 2 ? 0 : kx + 1;
    if (comp3(d, kz) < 0.0f) { int tmp = kx; kx = ky; ky = tmp; }
    r.kx = kx; r.ky = ky; r.kz = kz;
    float dz = comp3(d, kz);
    r.sx = comp3(d, kx) / dz;
    r.sy = comp3(d, ky) / dz;
    r.sz = 1.0f / dz;
    return r;
}

/* Returns 1 and updates *hit if the triangle is hit in (0, tmax). */
static inline int intersect_triangle(const Ray* r, const __global TriGeom* tri, float tmax, Hit* hit, int prim) {
    float3 a = tri->p0.xyz - r->o, b = tri->p1.xyz - r->o, c = tri->p2.xyz - r->o;
    float az = comp3(a, r->kz), bz = comp3(b, r->kz), cz = comp3(c, r->kz);
    float ax = comp3(a, r->kx) - r->sx * az, ay = comp3(a, r->ky) - r->sy * az;
    float bx = comp3(b, r->kx) - r->sx * bz, by = comp3(b, r->ky) - r->sy * bz;
    float cx = comp3(c, r->kx) - r->sx * cz, cy = comp3(c, r->ky) - r->sy * cz;
    float u = cx * by - cy * bx;
    float v = ax * cy - ay * cx;
    float w = bx * ay - by * ax;
    if ((u < 0.0f || v < 0.0f || w < 0.0f) && (u > 0.0f || v > 0.0f || w > 0.0f)) return 0;
    float det = u + v + w;
    if (det == 0.0f) return 0;
    float t_scaled = u * (r->sz * az) + v * (r->sz * bz) + w * (r->sz * cz);
    if (det < 0.0f) { t_scaled = -t_scaled; det = -det; u = -u; v = -v; w = -w; }
    if (t_scaled <= 0.0f || t_scaled >= tmax * det) return 0;
    float inv = 1.0f / det;
    hit->t = t_scaled * inv;
    hit->b1 = v * inv;
    hit->b2 = w * inv;
    hit->prim = prim;
    return 1;
}

/* Slab test; returns entry distance or INFINITY. */
static inline float box_entry(const Ray* r, const float* lo, const float* hi, float tmax) {
    float tx0 = (lo[0] - r->o.x) * r->inv_d.x, tx1 = (hi[0] - r->o.x) * r->inv_d.x;
    float ty0 = (lo[1] - r->o.y) * r->inv_d.y, ty1 = (hi[1] - r->o.y) * r->inv_d.y;
    float tz0 = (lo[2] - r->o.z) * r->inv_d.z, tz1 = (hi[2] - r->o.z) * r->inv_d.z;
    float tn = fmax(fmax(fmin(tx0, tx1), fmin(ty0, ty1)), fmax(fmin(tz0, tz1), 0.0f));
    float tf = fmin(fmin(fmax(tx0, tx1), fmax(ty0, ty1)), fmin(fmax(tz0, tz1), tmax));
    /* Conservative far distance, 1 + 2*gamma(3) (Ize 2013, "Robust BVH Ray
     * Traversal", JCGT 2(2)), so rays through shared edges and flat boxes are kept. */
    return tn <= tf * 1.0000008f ? tn : INFINITY;
}

#ifdef HAS_ALPHA
/* Alpha-tested geometry (glTF alphaMode MASK and BLEND): nonzero to ignore a
 * candidate hit; `scene` is the caller's Scene (scene.h defines it). */
static inline int alpha_rejects(const void* scene, const Ray* r, const Hit* h);
#endif

/* any_hit != 0: stop at the first hit (shadow rays). Returns 1 if something
 * was hit. `scene` serves the alpha test (may be 0 without HAS_ALPHA). */
static inline int bvh_traverse(const __global BvhNode* nodes, const __global TriGeom* tris,
                               const Ray* r, Hit* hit, int any_hit, const void* scene) {
#ifdef HAS_ALPHA
    /* A candidate goes to `cand` first, so a rejected one keeps the best hit. */
    Hit cand;
#define BVH_HIT(i) (intersect_triangle(r, tris + (i), tmax, &cand, (i)) && !alpha_rejects(scene, r, &cand) && (*hit = cand, 1))
#else
#define BVH_HIT(i) intersect_triangle(r, tris + (i), tmax, hit, (i))
#endif
    int stack[BVH_STACK];
    int sp = 0;
    int node = 0;
    float tmax = r->tmax;
    int found = 0;
    while (1) {
        const __global BvhNode* n = nodes + node;
        float lo0[3] = {n->lo0[0], n->lo0[1], n->lo0[2]}, hi0[3] = {n->hi0[0], n->hi0[1], n->hi0[2]};
        float lo1[3] = {n->lo1[0], n->lo1[1], n->lo1[2]}, hi1[3] = {n->hi1[0], n->hi1[1], n->hi1[2]};
        int c0 = n->child0, c1 = n->child1, k0 = n->count0, k1 = n->count1;
        float t0 = c0 >= 0 ? box_entry(r, lo0, hi0, tmax) : INFINITY;
        float t1 = c1 >= 0 ? box_entry(r, lo1, hi1, tmax) : INFINITY;
        /* Leaves are intersected at once; inner children are visited near-first. */
        if (t0 < INFINITY && k0 > 0) {
            for (int i = c0; i < c0 + k0; ++i)
                if (BVH_HIT(i)) {
                    found = 1; tmax = hit->t;
                    if (any_hit) return 1;
                }
            t0 = INFINITY;
        }
        if (t1 < INFINITY && k1 > 0) {
            for (int i = c1; i < c1 + k1; ++i)
                if (BVH_HIT(i)) {
                    found = 1; tmax = hit->t;
                    if (any_hit) return 1;
                }
            t1 = INFINITY;
        }
        int go0 = t0 < tmax, go1 = t1 < tmax;
        if (go0 && go1) {
            int near = t0 <= t1 ? c0 : c1, far = t0 <= t1 ? c1 : c0;
            if (sp < BVH_STACK) stack[sp++] = far;
            node = near;
        } else if (go0) {
            node = c0;
        } else if (go1) {
            node = c1;
        } else {
            if (sp == 0) break;
            node = stack[--sp];
        }
    }
#undef BVH_HIT
    return found;
}

#endif
