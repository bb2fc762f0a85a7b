/* manifold_scene.h: the manifold walk of shared/manifold.h over the scene's
 * triangles. A vertex's surface parameterisation is its triangle's plane
 * (orthonormal tangents from the edges) and its shading normal the
 * interpolated vertex normal, whose derivatives along the tangents follow
 * from the three normals: with N = n0 b0 + n1 b1 + n2 b2 and n = N / |N|,
 * dn/db_j = (I - n n^T)(n_j - n0) / |N|, carried to the orthonormal
 * coordinates by the same change of variables as the positions. Normal maps
 * are not part of it (the walk's constraint is the interpolated normal's).
 * A vertex's surface id is its material. */
#ifndef MLT_MANIFOLD_SCENE_H
#define MLT_MANIFOLD_SCENE_H
#include "scene.h"

struct MfVertex;
static inline int mf_trace_scene(const Scene* s, float3 o, float3 d, const struct MfVertex* from, struct MfVertex* out);
#define MF_SCENE Scene
#define MF_TRACE mf_trace_scene
#include "shared/manifold.h"

/* The smooth specular surfaces a chain may pass: delta lobes (roughness below
 * MLT_DELTA_ROUGHNESS), refracting where the material is a solid dielectric. */
static inline int mf_material_specular(const Scene* s, int material, int* refract) {
    const __global Material* m = s->materials + material;
    *refract = m->transmission > 0.0f && m->metallic < 1.0f && !(m->flags & MATF_THIN);
    return (m->flags & MATF_DELTA) != 0u;
}

/* Fills v from a hit of triangle h on the ray o + t d. */
static inline void mf_vertex_at(const Scene* s, const Hit* h, float3 o, float3 d, MfVertex* v) {
    Surface sf = surface_at(s, h, o, d);
    const __global TriGeom* g = s->tris + h->prim;
    const __global TriShade* sh = s->shade + h->prim;
    float b0 = 1.0f - h->b1 - h->b2;
    float3 N = sh->n0.xyz * b0 + sh->n1.xyz * h->b1 + sh->n2.xyz * h->b2;
    float nl = length(N);
    v->p = sf.p;
    v->ng = sf.ng;
    v->n = sf.ns;
    float3 e1 = g->p1.xyz - g->p0.xyz, e2 = g->p2.xyz - g->p0.xyz;
    float l1 = length(e1);
    float3 u = e1 / l1;
    float c = dot(e2, u);
    float3 e2p = e2 - u * c;
    float l2 = length(e2p);
    v->dpdu = u;
    v->dpdv = e2p / l2;
    float3 dn1 = (float3)(0.0f), dn2 = (float3)(0.0f);
    if (nl > 0.0f && isfinite(nl)) {
        float3 a1 = sh->n1.xyz - sh->n0.xyz, a2 = sh->n2.xyz - sh->n0.xyz;
        dn1 = (a1 - v->n * dot(v->n, a1)) / nl;
        dn2 = (a2 - v->n * dot(v->n, a2)) / nl;
    }
    /* p - p0 = b1 e1 + b2 e2 = a u + w v with a = b1 l1 + b2 c, w = b2 l2 */
    v->dndu = dn1 / l1;
    v->dndv = (dn2 - dn1 * (c / l1)) / l2;
    int refract = 0;
    mf_material_specular(s, sf.material, &refract);
    v->ior = s->materials[sf.material].ior;
    v->refract = refract;
    v->id = sf.material;
    v->prim = h->prim;
}

static inline int mf_trace_scene(const Scene* s, float3 o, float3 d, const MfVertex* from, MfVertex* out) {
    if (from) o = offset_ray_origin(o, dot(d, from->ng) > 0.0f ? from->ng : -from->ng, s->info->scene_center.w);
    Hit h;
    if (!scene_intersect(s, o, d, INFINITY, &h)) return 0;
    mf_vertex_at(s, &h, o, d, out);
    return 1;
}

#endif
