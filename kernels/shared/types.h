/* types.h: every struct that crosses the host/device line, defined once.
 * Only 4-byte scalars and float4; explicit padding; the host static_asserts the
 * layout (tests/layout_test.cpp) and a probe kernel (kernels/tests/probe.cl) reports the
 * device's view so a test can compare both. */
#ifndef MLT_TYPES_H
#define MLT_TYPES_H
#include "compat.h"
MLT_BEGIN

/* BVH node of BVH_WIDTH children holding their boxes in SoA (element i of
 * each bound array is child i), so a ray tests all of them with one vector
 * operation per bound (float4 or float8 in the kernel).
 * count[i] > 0: child i is a leaf = triangles [child[i], child[i] + count[i]).
 * count[i] == 0: child[i] is an inner node index.
 * count[i] < 0: empty slot. See docs/bvh.md. */
#ifndef BVH_WIDTH
#define BVH_WIDTH 8
#endif
/* The builder's depth limit; the kernel's stack holds BVH_WIDTH - 1 entries per level. */
#define BVH_MAX_DEPTH (BVH_WIDTH == 8 ? 16 : 30)
typedef struct MLT_ALIGN16 {
    float lo_x[BVH_WIDTH], hi_x[BVH_WIDTH], lo_y[BVH_WIDTH], hi_y[BVH_WIDTH], lo_z[BVH_WIDTH], hi_z[BVH_WIDTH];
    int child[BVH_WIDTH];
    int count[BVH_WIDTH];
} BvhNode;

/* Triangle vertices in BVH leaf order (w unused). */
typedef struct MLT_ALIGN16 {
    float4 p0, p1, p2;
} TriGeom;

/* Per-triangle shading data, same order as TriGeom. */
typedef struct MLT_ALIGN16 {
    float4 n0, n1, n2;          /* world-space vertex normals; w: the vertex's COLOR_0 as 10-10-10 linear
                                   unorm bits (vertex_color_bits; all ones = white) */
    float uv[6];                /* texcoord 0 of the three vertices */
    int material;
    int emitter;                /* index into lights[] or -1 */
    float uv1[6];               /* texcoord 1 (glTF TEXCOORD_1; 0 when absent) */
    int pad0, pad1;
    float4 tangent;             /* world tangent (direction of increasing u), w = bitangent sign
                                   (glTF TANGENT averaged over the triangle, or from its uv) */
} TriShade;

/* COLOR_0 of a vertex packed into a float's bits: r | g << 10 | b << 20, each
 * round(c x 1023) of the linear colour clamped to [0, 1]. */
MLT_FN uint vertex_color_bits(float r, float g, float b) {
    uint R = (uint)(fmin(fmax(r, 0.0f), 1.0f) * 1023.0f + 0.5f);
    uint G = (uint)(fmin(fmax(g, 0.0f), 1.0f) * 1023.0f + 0.5f);
    uint B = (uint)(fmin(fmax(b, 0.0f), 1.0f) * 1023.0f + 0.5f);
    return R | (G << 10) | (B << 20);
}
#define VERTEX_WHITE 0x3fffffffu

#define MATF_THIN 1u            /* thin-walled transmission (no refraction) */
#define MATF_DELTA 2u           /* roughness below MLT_DELTA_ROUGHNESS: exact delta lobes */
#define MATF_ALPHA_MASK 4u      /* glTF alphaMode MASK: hits with alpha < alpha_cutoff are ignored */
#define MATF_ALPHA_BLEND 8u     /* glTF alphaMode BLEND: a hit is ignored with probability 1 - alpha */

typedef struct MLT_ALIGN16 {
    float4 base_color;          /* linear rgb, a */
    float4 emission;            /* linear rgb radiance (factor * strength) */
    float4 specular_color;      /* KHR_materials_specular colour; w = specular factor */
    float metallic, roughness, ior, transmission;
    int base_color_tex, metal_rough_tex, emission_tex, flags;
    float alpha_cutoff;         /* MATF_ALPHA_MASK */
    int normal_tex;             /* tangent-space normal map, or -1 */
    float normal_scale;         /* glTF normalTexture.scale: scales the map's x and y */
    int pad0;
} Material;

/* Texture: RGBA8 texels packed in one uint buffer; srgb != 0 decodes to linear.
 * One per (image, colour space, texture coordinate set, transform) a material
 * uses; slots of one image share its texels. The lookup coordinate is
 * (dot(xf_u.xyz, (s, t, 1)), dot(xf_v.xyz, (s, t, 1))) of the set's (s, t):
 * KHR_texture_transform's offset x rotation x scale (identity without it). */
typedef struct MLT_ALIGN16 {
    int width, height, offset, srgb;
    float4 xf_u;                /* w: texture coordinate set, 0 or 1 */
    float4 xf_v;
} Texture;

#define LIGHT_AREA 0
#define LIGHT_POINT 1
#define LIGHT_SPOT 2
#define LIGHT_DIRECTIONAL 3
#define LIGHT_ENV 4             /* environment at infinity (env.h); at most one, always last */

typedef struct MLT_ALIGN16 {
    float4 p0, p1, p2;          /* area: triangle; point/spot: p0 = position; directional: p0 = direction of travel;
                                   env: p0 = (cos, sin) of its rotation about +Y */
    float4 radiance;            /* area: radiance; point/spot: intensity (W/sr); directional: irradiance;
                                   env: scale of the map (or the uniform radiance) */
    float4 axis;                /* spot: direction of travel; area: unit normal of the emitting side */
    int type;
    float area;                 /* area light: triangle area */
    float pmf;                  /* probability of picking this light */
    float cos_outer;            /* spot cone, glTF KHR_lights_punctual */
    float cos_inner;
    int env_width, env_height;  /* env: map size in texels; 0 x 0 for a uniform colour */
    int tri;                    /* area: its triangle in BVH order (shade[]), set on upload; -1 elsewhere */
} Light;

typedef struct MLT_ALIGN16 {
    float4 position;            /* world */
    float4 right, up, forward;  /* world-from-camera basis, unit vectors */
    float tan_half_fov_y;       /* orthographic: the half-height of the view (glTF ymag) */
    float aspect;
    int width, height;
    int orthographic;           /* 1: parallel rays along forward from the image plane through position */
    int pad0, pad1, pad2;
} Camera;

/* Scene-wide constants in one small buffer. */
typedef struct MLT_ALIGN16 {
    Camera camera;
    float4 scene_center;        /* w = bounding radius */
    int num_lights, num_triangles, num_nodes, max_depth;
    int rr_depth;               /* Russian roulette starts after this many bounces */
    float filter_radius;        /* pixels; <= 0.5 means box */
    float filter_alpha;         /* Gaussian falloff */
    float filter_norm;          /* 1 / integral of the truncated filter */
} SceneInfo;

/* Primary-sample dimensions: CAMERA_DIMS for the camera (film x, y; two kept
 * for a lens), then PATH_DIMS per bounce, in two groups of four that are read
 * together (light sample, then BSDF sample and roulette): one Philox call
 * (four lanes, rng.h) serves a group when the numbers are independent. */
/* Where a path's numbers come from (integrators/sampler.h); pt and bdpt
 * take SAMPLER_PT or SAMPLER_SOBOL as a kernel argument. */
#define SAMPLER_PT 0
#define SAMPLER_SEED 1
#define SAMPLER_CHAIN 2
#define SAMPLER_SOBOL 3

#define CAMERA_DIMS 4
#define PATH_DIMS 8
#define DIM_LIGHT_PICK 0
#define DIM_LIGHT_U 1
#define DIM_LIGHT_V 2
#define DIM_LOBE 4
#define DIM_BSDF_U 5
#define DIM_BSDF_V 6
#define DIM_RR 7

/* Bidirectional paths (kernels/integrators/bdpt.h): a light subpath's
 * surface vertex as the BDPT kernel keeps it in global memory until the
 * camera subpath connects to it. dvcm and dvc are the recursive MIS
 * quantities of Georgiev's "Implementing Vertex Connection and Merging"
 * (2012) without merging. */
#define LV_THIN 1
#define LV_DELTA 2
#define LV_ENV_FIRST 4          /* first vertex of a path from the environment: dvcm still lacks NEE's pdf */
#define LV_SPEC 8               /* a delta lobe was sampled on the subpath before this vertex */
typedef struct MLT_ALIGN16 {
    float4 p;                   /* w: dvcm */
    float4 ng;                  /* w: dvc */
    float4 ns;                  /* w: metallic */
    float4 wo;                  /* unit, toward the previous light vertex; w: GGX alpha */
    float4 beta;                /* throughput; w: specular factor */
    float4 base;                /* w: ior */
    float4 spec;                /* w: transmission */
    int flags;                  /* LV_* */
    int pad0, pad1, pad2;
} LightVertex;

/* Path-space state of an ERPT chain under lens perturbations (kernels/
 * integrators/lens.h): the path x1 .. xk split at its first non-specular
 * vertex x_{m+1}. The camera side (the film point u and the lobes of the m
 * leading specular vertices) is what a perturbation retraces; the rest is
 * fixed: the next vertex x_{m+2} (`anchor`, a surface or the light's point or
 * direction) and the factor `suffix` of everything after it (rgb, up to a
 * scalar, which cancels in acceptance and in f/F). */
#define PS_EMITTER 0            /* x_{m+1} is on an emitter: the path ends there */
#define PS_LIGHT 1              /* x_{m+2} is a light point (area, point, spot) or a direction (distant, sky) */
#define PS_ANCHOR 2             /* x_{m+2} is a surface vertex; more follow */
#define PS_CAUSTIC 3            /* E D S^m L (caustic perturbation): x1 not specular, x2 .. x_{m+1} specular,
                                   x_{m+2} on an area light: anchor.p, .ng its point and normal, anchor.wo the
                                   direction from it toward x_{m+1}; le its emission; lobes in camera order */
#define PS_MAX_SPEC 8           /* leading specular vertices a perturbation retraces */
typedef struct MLT_ALIGN16 {
    float4 u;                   /* film position; z: F = luminance of f; w: as int, kind | m << 4 | lobes << 8 */
    float4 f;                   /* rgb: f(x) in film measure (times the suffix's scale); w: as int, light index */
    float4 suffix;              /* rgb; w: 1 if the light end is at infinity */
    float4 lp;                  /* PS_LIGHT: the light point, or the direction toward a light at infinity */
    float4 ln;                  /* PS_LIGHT: the area light's normal (0 for punctual lights) */
    float4 le;                  /* PS_LIGHT: emitted radiance (area, at lp; sky, distant) or intensity (point, spot) */
    LightVertex anchor;         /* PS_ANCHOR: x_{m+2}; its wo is the direction toward x_{m+3} */
} PathState;

/* Primary-sample layout of a bidirectional sample (bdpt and mmlt): dims 0, 1
 * film, 2 the MMLT strategy, then three streams interleaved (as pbrt-v3's
 * MLT sampler) in blocks of four: numbers 4j .. 4j + 3 of stream k at
 * CAMERA_DIMS + 12 j + 4 k, so the length of one subpath never moves
 * another's numbers, a short path reads few dimensions, and the four numbers
 * of a bounce are one Philox block (independent samples compute one block
 * per bounce, not one per number: 9% of bdpt's time went to the sampler).
 * Camera stream: 4 per bounce (lobe, u, v, roulette). Light stream: 8 for
 * the emission (pick, position u, v, direction u, v, three spare, so the
 * bounces stay aligned), then 4 per bounce. Connection stream: NEE's pick,
 * u, v. */
#define BD_DIM_STRATEGY 2
#define BD_CAMERA 0
#define BD_LIGHT 1
#define BD_CONNECT 2
#define BD_BOUNCE_DIMS 4
#define BD_EMIT_DIMS 8
MLT_FN int bd_dim(int stream, int i) { return CAMERA_DIMS + 12 * (i >> 2) + 4 * stream + (i & 3); }
MLT_FN int bd_dims(int max_depth) { return bd_dim(BD_LIGHT, BD_EMIT_DIMS + BD_BOUNCE_DIMS * max_depth); }

/* ---- Markov chains (kernels/integrators/: mutate.cl, evaluate.cl, accept.cl, splat.cl) ---- */

#define MAX_KINDS 8
#define KIND_LARGE 0            /* kind 0 is always the large step (fresh uniform u) */

/* Mixture of mutation kinds for one generation: the same for every chain, so
 * each mutation is a valid Metropolis-Hastings kernel. Kind k > 0 is a small
 * step: every coordinate the path reads moves by a Gaussian, wrapped onto
 * [0,1) (mutation.h), of variance cam_var_units[k] for the camera's
 * coordinates and var_units[k] for the others, in units of 2^-VAR_UNIT_BITS.
 * A film step has var_units 0: it moves the image point and keeps every
 * later number, so the path keeps its local directions (a lens perturbation
 * in primary sample space). */
typedef struct MLT_ALIGN16 {
    float cdf[MAX_KINDS];       /* cumulative selection probabilities */
    uint var_units[MAX_KINDS];  /* path coordinates' step variance (0 for the large step) */
    uint cam_var_units[MAX_KINDS]; /* camera coordinates' step variance */
    int num_kinds;
    int dims;                   /* primary-sample dimensions a chain can hold (2 + 7 max depth) */
    int stride;                 /* chains in the population: sample rows are dimension-major */
    float jump_cap2;            /* squared image-plane jump credited at most (statistics) */
    int width, height;          /* film size, for the image-plane jump on the torus */
    uint key0, key1;            /* Philox key of this population's random numbers (rng.h) */
} MutationParams;

/* Per-chain state that stays on the device. The primary sample vector itself
 * lives in dimension-major rows beside it (value, and the clock when it was
 * last written), drawn lazily: see mutation.h. */
typedef struct MLT_ALIGN16 {
    float4 contrib;             /* C(u) rgb, w = F(u) */
    float fx, fy;               /* film position of u */
    uint iter;                  /* steps made: the chain's counter in RNG_CHAIN */
    int kind;                   /* kind of the pending proposal */
    uint accepted, rejected;
    uint run;                   /* current run of rejections */
    uint longest_run;
    uint clock_lo, clock_hi;    /* lazy clock of the path coordinates: accepted small-step variance
                                   (2^-VAR_UNIT_BITS units), +1 per accepted large step */
    uint large_lo, large_hi;    /* that clock at the last accepted large step or seeding */
    uint cam_lo, cam_hi;        /* the same two clocks for the camera coordinates */
    uint cam_large_lo, cam_large_hi;
    int depth;                  /* MMLT: the path depth (bounces) this chain samples; 0 elsewhere */
    int pad0, pad1, pad2;
} ChainState;

/* The evaluated proposal of one chain. */
typedef struct MLT_ALIGN16 {
    float4 contrib;             /* C(u') rgb, w = F(u') */
    float fx, fy;
    uint rays;
    int n_read;                 /* 1 + the highest dimension the proposal's path read */
} Proposal;

/* Two per chain per step (proposal with a, current with 1 - a): rgb already C/F * weight. */
typedef struct MLT_ALIGN16 {
    float4 rgb;
    float fx, fy;
    int pad0, pad1;
} SplatRecord;

/* Per-kind statistics of one batch, accumulated with atomics, read by the host. */
typedef struct MLT_ALIGN16 {
    uint proposed, accepted;
    float sum_accept;           /* sum of acceptance probabilities a */
    float sum_jump2;            /* sum of a * min(|film jump|^2, cap^2), pixels^2 (expected squared jump) */
    float sum_f_proposed;       /* sum of F(u') (large steps: estimates b) */
    float sum_jump;             /* sum of a * |film jump| in pixels (mean image-plane jump) */
    uint zero_f;                /* proposals with F(u') = 0 or not finite */
    uint pad0;
} KindStats;

/* Layout probe: what the device reports for sizeof/offsetof. */
#define PROBE_COUNT 35

MLT_END
#endif
