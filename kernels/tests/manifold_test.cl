/* manifold_test.cl: manifold walks over the scene's triangles
 * (tests/manifold_test.cpp). Work item i: a camera ray through a random film
 * point, traced through the smooth specular surfaces it meets (refracting
 * through solid dielectrics, reflecting off the rest) to the first other
 * surface, x_b; chains of 1 .. MF_MAX_SPEC specular vertices are walked: x_b
 * to a target offset in its tangent plane by up to `radius` (uniform in a
 * disk), then back to where it was. For successful walks, dw/dA at the
 * camera through the chain against central differences of four walks of
 * step `h`.
 * writes: out[12 i ..]: k (0: no chain), walk ok, steps, |x_b - target|,
 * walk back ok, largest distance of a specular vertex from its start after
 * walking back (-1 - that where a walk of the differences below left a
 * vertex's triangle), dw/dA, its finite differences (0 if a walk of them failed),
 * every position finite (1/0), the chain's first vertex position (x, y, z). */
#include "integrators/manifold_scene.h"
#include "shared/rng.h"

static inline float3 mf_dir_of(const MfVertex* v) { return normalize(v[1].p - v[0].p); }

__kernel void manifold_walks(SCENE_PARAMS, __global float* out, uint seed, float radius, float h, int n) {
    int i = get_global_id(0);
    if (i >= n) return;
    Scene s = make_scene(SCENE_ARGS);
    __global float* o = out + 12 * i;
    for (int j = 0; j < 12; ++j) o[j] = 0.0f;
    Rand4 q4 = rng4(seed, 0x6d666c64u, (uint)i, 0u, 0u, 0u);
    float4 u = (float4)(uint_to_unit(q4.x), uint_to_unit(q4.y), uint_to_unit(q4.z), uint_to_unit(q4.w));
    Camera cam = info->camera;
    float3 origin;
    float3 d = camera_ray(cam, u.x * (float)cam.width, u.y * (float)cam.height, &origin);
    MfVertex v[MF_MAX_SPEC + 2];
    v[0].p = origin;
    v[0].ng = d;
    v[0].id = -1;
    int k = 0, ok = 0;
    for (int b = 0; b <= MF_MAX_SPEC; ++b) {
        if (!mf_trace_scene(&s, v[b].p, d, b == 0 ? 0 : &v[b], &v[b + 1])) break;
        int refract = 0;
        if (!mf_material_specular(&s, v[b + 1].id, &refract)) { k = b; ok = b > 0; break; }
        v[b + 1].refract = refract;
        if (!mf_scatter(&v[b + 1], d, &d)) break;
    }
    if (!ok) return;
    o[0] = (float)k;
    float sr = info->scene_center.w, tol = 1e-5f * sr;
    float rr = radius * sr * sqrt(u.z), phi = 6.2831853f * u.w;
    MfVertex x[MF_MAX_SPEC + 2];
    for (int j = 0; j <= k + 1; ++j) x[j] = v[j];
    float3 start = v[k + 1].p;
    float3 target = start + (v[k + 1].dpdu * cos(phi) + v[k + 1].dpdv * sin(phi)) * rr;
    int steps = 0;
    int w = mf_walk(&s, x, k, target, tol, -1, &steps);
    o[1] = (float)w;
    o[2] = (float)steps;
    o[3] = length(x[k + 1].p - target);
    int finite = 1;
    for (int j = 0; j <= k + 1; ++j) finite &= isfinite(x[j].p.x) && isfinite(x[j].p.y) && isfinite(x[j].p.z);
    if (w) {
        MfVertex y[MF_MAX_SPEC + 2];
        for (int j = 0; j <= k + 1; ++j) y[j] = x[j];
        int back = mf_walk(&s, y, k, start, tol, -1, &steps);
        o[4] = (float)back;
        float worst = 0.0f;
        for (int j = 1; j <= k; ++j) worst = fmax(worst, length(y[j].p - v[j].p));
        o[5] = back ? worst : 0.0f;
        for (int j = 0; j <= k + 1; ++j) finite &= isfinite(y[j].p.x) && isfinite(y[j].p.y) && isfinite(y[j].p.z);
        /* dw/dA at the walked chain against central differences */
        o[6] = mf_dw_da(x, k);
        float3 b = x[k + 1].p, tu = x[k + 1].dpdu, tv = x[k + 1].dpdv, dirs[4];
        int fd = 1, same = 1;
        for (int q = 0; q < 4 && fd; ++q) {
            MfVertex z[MF_MAX_SPEC + 2];
            for (int j = 0; j <= k + 1; ++j) z[j] = x[j];
            float3 t = b + (q < 2 ? tu : tv) * ((q & 1) ? -h * sr : h * sr);
            fd = mf_walk(&s, z, k, t, 1e-6f * sr, -1, &steps);
            dirs[q] = mf_dir_of(z);
            for (int j = 1; j <= k + 1; ++j) same &= z[j].prim == x[j].prim;
        }
        o[5] = same ? o[5] : -o[5] - 1.0f;  /* negative: a difference's walks crossed a facet edge */
        if (fd) {
            float3 ju = (dirs[0] - dirs[1]) / (2.0f * h * sr), jv = (dirs[2] - dirs[3]) / (2.0f * h * sr);
            o[7] = length(cross(ju, jv));
        }
    }
    o[8] = (float)finite;
    o[9] = v[1].p.x;
    o[10] = v[1].p.y;
    o[11] = v[1].p.z;
}
