/* bvh.h: closest-hit and any-hit traversal of the flattened four-wide BVH
 * (layout in kernels/shared/types.h, docs/bvh.md) with the watertight
 * ray/triangle test of Woop, Benthin and Wald 2013 (JCGT 2(1)). */
#ifndef MLT_BVH_H
#define MLT_BVH_H
#include "shared/types.h"

/* The edge functions must be exactly antisymmetric between triangles sharing an
 * edge; a fused multiply-add would break that, so no contraction here. */
#pragma OPENCL FP_CONTRACT OFF

#define BVH_STACK ((BVH_WIDTH - 1) * BVH_MAX_DEPTH)  /* pushes per level x the builder's depth limit */
#if BVH_WIDTH == 8
typedef float8 bvh_floatw;
typedef int8 bvh_intw;
#define bvh_loadw vload8
#define bvh_storew vstore8
#else
typedef float4 bvh_floatw;
typedef int4 bvh_intw;
#define bvh_loadw vload4
#define bvh_storew vstore4
#endif

typedef struct {
    float3 o, d, inv_d;
    float tmax;
    /* watertight shear constants; perm puts axes kx, ky, kz into lanes x, y, z */
    uint4 perm;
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
    r.perm = (uint4)((uint)kx, (uint)ky, (uint)kz, 3u);
    float dz = comp3(d, kz);
    r.sx = comp3(d, kx) / dz;
    r.sy = comp3(d, ky) / dz;
    r.sz = 1.0f / dz;
    return r;
}

/* Returns 1 and updates *hit if the triangle is hit in (0, tmax). The vertices
 * relative to the origin are permuted to (kx, ky, kz) by one shuffle each. */
static inline int intersect_triangle(const Ray* r, const __global TriGeom* tri, float tmax, Hit* hit, int prim) {
    float4 o = (float4)(r->o, 0.0f);
    float4 a = shuffle(tri->p0 - o, r->perm), b = shuffle(tri->p1 - o, r->perm), c = shuffle(tri->p2 - o, r->perm);
    float az = a.z, bz = b.z, cz = c.z;
    float ax = a.x - r->sx * az, ay = a.y - r->sy * az;
    float bx = b.x - r->sx * bz, by = b.y - r->sy * bz;
    float cx = c.x - r->sx * cz, cy = c.y - r->sy * cz;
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

#ifdef HAS_ALPHA
/* Alpha-tested geometry (glTF alphaMode MASK and BLEND): nonzero to ignore a
 * candidate hit; `scene` is the caller's Scene (scene.h defines it). */
static inline int alpha_rejects(const void* scene, const Ray* r, const Hit* h);
#endif

/* any_hit != 0: stop at the first hit (shadow rays). Returns 1 if something
 * was hit. `scene` serves the alpha test (may be 0 without HAS_ALPHA).
 * Four child boxes per node are slab-tested at once (float4); the far
 * distance is scaled by 1 + 2 gamma(3) (Ize 2013, "Robust BVH Ray Traversal",
 * JCGT 2(2)) so rays through shared edges and flat boxes are kept. Leaves are
 * intersected at once; inner children are visited nearest first. */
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
    const bvh_floatw ox = (bvh_floatw)(r->o.x), oy = (bvh_floatw)(r->o.y), oz = (bvh_floatw)(r->o.z);
    const bvh_floatw ix = (bvh_floatw)(r->inv_d.x), iy = (bvh_floatw)(r->inv_d.y), iz = (bvh_floatw)(r->inv_d.z);
    while (1) {
        const __global BvhNode* n = nodes + node;
        bvh_floatw ax = (bvh_loadw(0, n->lo_x) - ox) * ix, bx = (bvh_loadw(0, n->hi_x) - ox) * ix;
        bvh_floatw ay = (bvh_loadw(0, n->lo_y) - oy) * iy, by = (bvh_loadw(0, n->hi_y) - oy) * iy;
        bvh_floatw az = (bvh_loadw(0, n->lo_z) - oz) * iz, bz = (bvh_loadw(0, n->hi_z) - oz) * iz;
        bvh_floatw tn = fmax(fmax(fmin(ax, bx), fmin(ay, by)), fmax(fmin(az, bz), (bvh_floatw)(0.0f)));
        bvh_floatw tf = fmin(fmin(fmax(ax, bx), fmax(ay, by)), fmin(fmax(az, bz), (bvh_floatw)(tmax)));
        bvh_intw cnt = bvh_loadw(0, n->count), ch = bvh_loadw(0, n->child);
        bvh_intw inside = (tn <= tf * 1.0000008f) & (cnt >= 0);
        /* Bit c of `hits`: child c's box is entered before tmax. */
#if BVH_WIDTH == 8
        bvh_intw bits = inside & (int8)(1, 2, 4, 8, 16, 32, 64, 128);
        int hits = bits.s0 | bits.s1 | bits.s2 | bits.s3 | bits.s4 | bits.s5 | bits.s6 | bits.s7;
#else
        bvh_intw bits = inside & (int4)(1, 2, 4, 8);
        int hits = bits.s0 | bits.s1 | bits.s2 | bits.s3;
#endif
        if (!hits) {
            if (sp == 0) break;
            node = stack[--sp];
            continue;
        }
        float tv[BVH_WIDTH];
        int cv[BVH_WIDTH], kv[BVH_WIDTH];
        bvh_storew(tn, 0, tv);
        bvh_storew(ch, 0, cv);
        bvh_storew(cnt, 0, kv);
        /* Leaves first (they may shorten tmax), then the inner children hit
         * before tmax, sorted by entry distance (insertion sort). */
        int inner = 0;
        for (int mk = hits; mk; mk &= mk - 1) {
            int c = 31 - clz(mk & -mk);
            if (kv[c] == 0) { inner |= 1 << c; continue; }
            for (int i = cv[c]; i < cv[c] + kv[c]; ++i)
                if (BVH_HIT(i)) {
                    found = 1; tmax = hit->t;
                    if (any_hit) return 1;
                }
        }
        float qt[BVH_WIDTH];
        int qn[BVH_WIDTH], m = 0;
        for (int mk = inner; mk; mk &= mk - 1) {
            int c = 31 - clz(mk & -mk);
            if (tv[c] < tmax) {
                int j = m++;
                /* Any-hit rays too: nearest first finds an occluder sooner (unsorted
                 * measured 0.59-0.66 of Embree on the caustic's shadow rays, sorted 0.76-0.83). */
                while (j > 0 && qt[j - 1] < tv[c]) { qt[j] = qt[j - 1]; qn[j] = qn[j - 1]; --j; }
                qt[j] = tv[c];
                qn[j] = cv[c];
            }
        }
        /* qt descending: push the far ones, go to the nearest. */
        if (m > 0) {
            for (int j = 0; j < m - 1; ++j)
                if (sp < BVH_STACK) stack[sp++] = qn[j];
            node = qn[m - 1];
        } else {
            if (sp == 0) break;
            node = stack[--sp];
        }
    }
#undef BVH_HIT
    return found;
}

#endif
