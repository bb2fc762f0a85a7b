/* scene.h: device view of the scene (buffers bundled in one struct), camera
 * rays, surface interactions, textures, light sampling and ray offsets. */
#ifndef MLT_SCENE_H
#define MLT_SCENE_H
#include "shared/types.h"
#include "shared/sampling.h"
#include "shared/bsdf.h"
#include "shared/camera.h"
#include "shared/env.h"
#include "shared/texture.h"
#include "bvh.h"

#define SCENE_PARAMS                                                                     \
    const __global SceneInfo *info, const __global BvhNode *nodes,                       \
        const __global TriGeom *tris, const __global TriShade *shade,                    \
        const __global Material *materials, const __global Light *lights,                \
        const __global float *light_cdf, const __global Texture *textures,               \
        const __global uint *texels, const __global float *env
#define SCENE_ARGS info, nodes, tris, shade, materials, lights, light_cdf, textures, texels, env

typedef struct {
    const __global SceneInfo* info;
    const __global BvhNode* nodes;
    const __global TriGeom* tris;
    const __global TriShade* shade;
    const __global Material* materials;
    const __global Light* lights;
    const __global float* light_cdf;
    const __global Texture* textures;
    const __global uint* texels;
    const __global float* env;      /* environment map and its distribution (env.h) */
} Scene;

static inline Scene make_scene(SCENE_PARAMS) {
    Scene s;
    s.info = info; s.nodes = nodes; s.tris = tris; s.shade = shade; s.materials = materials;
    s.lights = lights; s.light_cdf = light_cdf; s.textures = textures; s.texels = texels;
    s.env = env;
    return s;
}

/* Ray origin offset along the geometric normal in integer ulps (Wächter and
 * Binder, "A Fast and Robust Method for Avoiding Self-Intersection", Ray
 * Tracing Gems ch. 6). Their constants assume a scene of unit size; here the
 * near-origin threshold and its absolute offset scale with the scene radius
 * (a 1e-4-unit closed box leaked 2% of its light with the unit constants), and
 * the ulp offset is 32 instead of 256 (256 ulps at 1e6 is 16 units, enough to
 * step through the corner of a 200-unit box). */
static inline float3 offset_ray_origin(float3 p, float3 n, float scene_radius) {
    const float origin = scene_radius * (1.0f / 32.0f), float_scale = scene_radius * (1.0f / 65536.0f);
    const float int_scale = 32.0f;
    int3 of = convert_int3(n * int_scale);
    float3 pi = (float3)(as_float(as_int(p.x) + (p.x < 0.0f ? -of.x : of.x)),
                         as_float(as_int(p.y) + (p.y < 0.0f ? -of.y : of.y)),
                         as_float(as_int(p.z) + (p.z < 0.0f ? -of.z : of.z)));
    return (float3)(fabs(p.x) < origin ? p.x + float_scale * n.x : pi.x,
                    fabs(p.y) < origin ? p.y + float_scale * n.y : pi.y,
                    fabs(p.z) < origin ? p.z + float_scale * n.z : pi.z);
}

static inline int scene_intersect(const Scene* s, float3 o, float3 d, float tmax, Hit* hit) {
    Ray r = make_ray(o, d, tmax);
    return bvh_traverse(s->nodes, s->tris, &r, hit, 0, (const void*)s);
}
static inline int scene_occluded(const Scene* s, float3 o, float3 d, float tmax) {
    Ray r = make_ray(o, d, tmax);
    Hit h;
    return bvh_traverse(s->nodes, s->tris, &r, &h, 1, (const void*)s);
}


#ifdef HAS_TEXTURES
static inline float4 fetch_texel(const Scene* s, const __global Texture* t, int x, int y) {
    uint v = s->texels[t->offset + y * t->width + x];
    float4 c = (float4)((float)(v & 255u), (float)((v >> 8) & 255u), (float)((v >> 16) & 255u),
                        (float)(v >> 24)) * (1.0f / 255.0f);
    if (t->srgb) c = (float4)(srgb_to_linear(c.x), srgb_to_linear(c.y), srgb_to_linear(c.z), c.w);
    return c;
}
/* Bilinear, repeat wrap, at the texture's own coordinates: its set (uv0 or
 * uv1) through its transform. */
static inline float4 sample_texture(const Scene* s, int index, float2 uv0, float2 uv1) {
    const __global Texture* t = s->textures + index;
    float2 uv = texture_coords(*t, uv0, uv1);
    float x = (uv.x - floor(uv.x)) * (float)t->width - 0.5f;
    float y = (uv.y - floor(uv.y)) * (float)t->height - 0.5f;
    float fx = floor(x), fy = floor(y);
    float ax = x - fx, ay = y - fy;
    int x0 = ((int)fx + t->width) % t->width, y0 = ((int)fy + t->height) % t->height;
    int x1 = (x0 + 1) % t->width, y1 = (y0 + 1) % t->height;
    float4 c00 = fetch_texel(s, t, x0, y0), c10 = fetch_texel(s, t, x1, y0);
    float4 c01 = fetch_texel(s, t, x0, y1), c11 = fetch_texel(s, t, x1, y1);
    return mix(mix(c00, c10, ax), mix(c01, c11, ax), ay);
}
#endif

#ifdef HAS_ALPHA
static inline uint alpha_hash(uint h) {
    h ^= h >> 16; h *= 0x7feb352du; h ^= h >> 15; h *= 0x846ca68bu; h ^= h >> 16;
    return h;
}
/* bvh.h's hook. Alpha is the base colour's (factor x texture; glTF 2.0
 * §3.9.4). MASK cuts at alpha_cutoff. BLEND is stochastic transparency: the
 * surface is there with probability alpha, decided by a hash of the ray and
 * the triangle, so the same path always makes the same choice (the Markov
 * chains need C(u) to be a function) and different rays choose independently. */
static inline int alpha_rejects(const void* scene, const Ray* r, const Hit* h) {
    const Scene* s = (const Scene*)scene;
    const __global TriShade* sh = s->shade + h->prim;
    const __global Material* m = s->materials + sh->material;
    uint mode = m->flags & (MATF_ALPHA_MASK | MATF_ALPHA_BLEND);
    if (!mode) return 0;
    float a = m->base_color.w;
#ifdef HAS_TEXTURES
    if (m->base_color_tex >= 0) {
        float b0 = 1.0f - h->b1 - h->b2;
        a *= sample_texture(s, m->base_color_tex, triangle_uv(sh->uv, b0, h->b1, h->b2),
                            triangle_uv(sh->uv1, b0, h->b1, h->b2)).w;
    }
#endif
    if (mode & MATF_ALPHA_MASK) return a < m->alpha_cutoff;
    uint x = alpha_hash((uint)h->prim * 0x9e3779b9u ^ as_uint(r->o.x));
    x = alpha_hash(x ^ as_uint(r->o.y));
    x = alpha_hash(x ^ as_uint(r->o.z));
    x = alpha_hash(x ^ as_uint(r->d.x));
    x = alpha_hash(x ^ as_uint(r->d.y));
    x = alpha_hash(x ^ as_uint(r->d.z));
    return (float)(x >> 8) * (1.0f / 16777216.0f) >= a;
}
#endif

typedef struct {
    float3 p, ng, ns;          /* position, geometric and shading normal (same side) */
    float2 uv, uv1;            /* texture coordinate sets 0 and 1 */
    int material;
    int emitter;
#ifdef HAS_VERTEX_COLORS
    float3 color;              /* interpolated COLOR_0 (multiplies the base colour) */
#endif
} Surface;

static inline Surface surface_at(const Scene* s, const Hit* h, float3 o, float3 d) {
    Surface sf;
    const __global TriGeom* g = s->tris + h->prim;
    const __global TriShade* sh = s->shade + h->prim;
    float b0 = 1.0f - h->b1 - h->b2;
    sf.p = g->p0.xyz * b0 + g->p1.xyz * h->b1 + g->p2.xyz * h->b2;
    float3 ng = cross(g->p1.xyz - g->p0.xyz, g->p2.xyz - g->p0.xyz);
    float len = length(ng);
    sf.ng = len > 0.0f ? ng / len : -d;
    float3 ns = sh->n0.xyz * b0 + sh->n1.xyz * h->b1 + sh->n2.xyz * h->b2;
    float nl = length(ns);
    ns = (nl > 0.0f && isfinite(nl)) ? ns / nl : sf.ng;
    /* The geometric normal follows the stored normals (glTF outward side). */
    if (dot(ns, sf.ng) < 0.0f) sf.ng = -sf.ng;
    sf.ns = ns;
    sf.uv = triangle_uv(sh->uv, b0, h->b1, h->b2);
#ifdef HAS_TEXTURES
    sf.uv1 = triangle_uv(sh->uv1, b0, h->b1, h->b2);
#else
    sf.uv1 = sf.uv;
#endif
    sf.material = sh->material;
    sf.emitter = sh->emitter;
#ifdef HAS_NORMAL_MAPS
    /* Tangent-space normal map (glTF 2.0 §3.9.3): n = T x + B y + N z with
     * (x, y) scaled by normalTexture.scale, T made orthogonal to the
     * interpolated normal, B = cross(N, T) x sign. Shading normal only. */
    const __global Material* mm = s->materials + sf.material;
    if (mm->normal_tex >= 0) {
        float3 t = sh->tangent.xyz;
        t = t - sf.ns * dot(sf.ns, t);
        float tl = length(t);
        if (tl > 1e-6f) {
            t /= tl;
            float3 b = cross(sf.ns, t) * sh->tangent.w;
            float4 c = sample_texture(s, mm->normal_tex, sf.uv, sf.uv1);
            float3 nt = (float3)((2.0f * c.x - 1.0f) * mm->normal_scale, (2.0f * c.y - 1.0f) * mm->normal_scale, 2.0f * c.z - 1.0f);
            float3 n = t * nt.x + b * nt.y + sf.ns * nt.z;
            float nl = length(n);
            /* Keep the mapped normal on the geometric side. */
            if (nl > 0.0f && isfinite(nl) && dot(n, sf.ng) > 0.0f) sf.ns = n / nl;
        }
    }
#endif
#ifdef HAS_VERTEX_COLORS
    uint c0 = as_uint(sh->n0.w), c1 = as_uint(sh->n1.w), c2 = as_uint(sh->n2.w);
    float3 k0 = (float3)((float)(c0 & 1023u), (float)((c0 >> 10) & 1023u), (float)((c0 >> 20) & 1023u));
    float3 k1 = (float3)((float)(c1 & 1023u), (float)((c1 >> 10) & 1023u), (float)((c1 >> 20) & 1023u));
    float3 k2 = (float3)((float)(c2 & 1023u), (float)((c2 >> 10) & 1023u), (float)((c2 >> 20) & 1023u));
    sf.color = (k0 * b0 + k1 * h->b1 + k2 * h->b2) * (1.0f / 1023.0f);
#endif
    return sf;
}

static inline BsdfParams material_params(const Scene* s, const Surface* sf) {
    const __global Material* m = s->materials + sf->material;
    BsdfParams p;
    p.base = m->base_color.xyz;
#ifdef HAS_VERTEX_COLORS
    p.base *= sf->color;
#endif
    p.metallic = m->metallic;
    float rough = m->roughness;
#ifdef HAS_TEXTURES
    if (m->base_color_tex >= 0) p.base *= sample_texture(s, m->base_color_tex, sf->uv, sf->uv1).xyz;
    if (m->metal_rough_tex >= 0) {
        float4 mr = sample_texture(s, m->metal_rough_tex, sf->uv, sf->uv1);
        rough *= mr.y;
        p.metallic *= mr.z;
    }
#endif
    p.alpha = fmax(rough * rough, MLT_MIN_ALPHA);
    p.delta = rough < MLT_DELTA_ROUGHNESS;
    p.spec_color = m->specular_color.xyz;
    p.specular = m->specular_color.w;
    p.ior = m->ior;
    p.transmission = m->transmission;
    p.thin = (m->flags & MATF_THIN) != 0u;
    return p;
}

static inline float3 material_emission(const Scene* s, const Surface* sf) {
    const __global Material* m = s->materials + sf->material;
    float3 e = m->emission.xyz;
#ifdef HAS_TEXTURES
    if (m->emission_tex >= 0) e *= sample_texture(s, m->emission_tex, sf->uv, sf->uv1).xyz;
#endif
    return e;
}

typedef struct {
    float3 wi;        /* unit direction from the shading point to the light */
    float dist;       /* INFINITY for directional lights */
    float3 L;         /* radiance (area) or radiance-equivalent contribution divided by pdf below */
    float pdf;        /* solid-angle pdf including the pick probability; 0 for delta lights means "delta" */
    int is_delta;
    float3 lp, ln;    /* sampled light point and normal (area lights); point and spot: the position, ln = 0 */
    int at_infinity;  /* directional and environment lights: the shadow ray has no end point */
    int light;        /* index of the light picked */
} LightSample;

/* Pick a light by power from the CDF (binary search). */
static inline int pick_light(const Scene* s, float u) {
    int lo = 0, hi = s->info->num_lights - 1;
    while (lo < hi) {
        int mid = (lo + hi) >> 1;
        if (s->light_cdf[mid] <= u) lo = mid + 1; else hi = mid;
    }
    return lo;
}

/* Emitted radiance of area light l at barycentrics b of its triangle: a
 * textured emitter's texture there, as a hit at that point would see it
 * (Light.p0..p2 keep the triangle's vertex order). */
static inline float3 area_light_radiance(const Scene* s, const __global Light* l, float2 b) {
    float3 L = l->radiance.xyz;
#ifdef HAS_TEXTURES
    if (l->tri >= 0) {
        const __global TriShade* sh = s->shade + l->tri;
        const __global Material* m = s->materials + sh->material;
        if (m->emission_tex >= 0) {
            float b0 = 1.0f - b.x - b.y;
            L *= sample_texture(s, m->emission_tex, triangle_uv(sh->uv, b0, b.x, b.y), triangle_uv(sh->uv1, b0, b.x, b.y)).xyz;
        }
    }
#endif
    return L;
}

/* KHR_lights_punctual spot falloff at cosine cd from the spot's axis. */
static inline float spot_falloff(const __global Light* l, float cd) {
    float scale = 1.0f / fmax(0.001f, l->cos_inner - l->cos_outer);
    float a = clamp((cd - l->cos_outer) * scale, 0.0f, 1.0f);
    return a * a;
}

/* Sample incident light at p (n: the shading frame's normal, which a uniform
 * environment samples about): L is the radiance arriving along wi for area
 * lights (pdf in solid angle) or the intensity-derived radiance for delta lights. */
static inline int sample_light(const Scene* s, float3 p, float3 n, float u_pick, float u1, float u2, LightSample* ls) {
    if (s->info->num_lights == 0) return 0;
    int li = pick_light(s, u_pick);
    const __global Light* l = s->lights + li;
    ls->light = li;
    ls->is_delta = l->type != LIGHT_AREA && l->type != LIGHT_ENV;
    ls->at_infinity = 0;
#ifdef HAS_ENV_LIGHT
    if (l->type == LIGHT_ENV) {
        float pdf = env_sample(l, s->env, n, u1, u2, &ls->wi);
        ls->pdf = l->pmf * pdf;
        ls->dist = INFINITY;
        ls->at_infinity = 1;
        if (!(ls->pdf > 0.0f) || !isfinite(ls->pdf)) return 0;
        ls->L = env_radiance(l, s->env, ls->wi);
        return ls->L.x > 0.0f || ls->L.y > 0.0f || ls->L.z > 0.0f;
    }
#endif
    if (l->type == LIGHT_AREA) {
        float2 b = sample_triangle(u1, u2);
        float3 q = l->p0.xyz * (1.0f - b.x - b.y) + l->p1.xyz * b.x + l->p2.xyz * b.y;
        float3 n = l->axis.xyz;
        float3 v = q - p;
        float d2 = dot(v, v);
        if (!(d2 > 0.0f)) return 0;
        float d = sqrt(d2);
        ls->wi = v / d;
        ls->dist = d;
        float c = -dot(n, ls->wi);
        if (c <= 0.0f) return 0;  /* behind the one-sided emitter */
        ls->pdf = l->pmf * d2 / (c * l->area);
        ls->L = area_light_radiance(s, l, b);
        ls->lp = q;
        ls->ln = n;
        return ls->pdf > 0.0f && isfinite(ls->pdf);
    }
#ifdef HAS_PUNCTUAL_LIGHTS
    if (l->type == LIGHT_DIRECTIONAL) {
        ls->wi = -l->p0.xyz;
        ls->dist = INFINITY;
        ls->at_infinity = 1;
        ls->L = l->radiance.xyz;
        ls->pdf = l->pmf;
        return 1;
    }
    float3 v = l->p0.xyz - p;
    float d2 = dot(v, v);
    if (!(d2 > 0.0f)) return 0;
    float d = sqrt(d2);
    ls->wi = v / d;
    ls->dist = d;
    float att = l->type == LIGHT_SPOT ? spot_falloff(l, dot(l->axis.xyz, -ls->wi)) : 1.0f;
    ls->L = l->radiance.xyz * (att / d2);
    ls->pdf = l->pmf;
    ls->lp = l->p0.xyz;
    ls->ln = (float3)(0.0f);
    return att > 0.0f;
#else
    return 0;
#endif
}

#ifdef HAS_ENV_LIGHT
/* The environment light, if the scene has one (always the last light). */
static inline const __global Light* scene_env(const Scene* s) {
    int n = s->info->num_lights;
    return n > 0 && s->lights[n - 1].type == LIGHT_ENV ? s->lights + n - 1 : 0;
}
#endif

/* Solid-angle pdf that sample_light would pick point q on emitter `emitter`, seen from p. */
static inline float light_pdf_area(const Scene* s, int emitter, float3 p, float3 q) {
    const __global Light* l = s->lights + emitter;
    float3 v = q - p;
    float d2 = dot(v, v);
    float c = -dot(l->axis.xyz, v) / sqrt(d2);
    return c > 0.0f ? l->pmf * d2 / (c * l->area) : 0.0f;
}

#endif
