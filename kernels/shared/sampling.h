/* sampling.h: warps from [0,1)^2 and small helpers, shared by host and device
 * (random numbers: rng.h). */
#ifndef MLT_SAMPLING_H
#define MLT_SAMPLING_H
#include "compat.h"
#include "rng.h"
MLT_BEGIN

#define MLT_PI 3.14159265358979323846f
#define MLT_INV_PI 0.31830988618379067154f
#define ONE_MINUS_EPS 0x1.fffffep-1f

MLT_FN float max3(float3 v) { return fmax(v.x, fmax(v.y, v.z)); }
MLT_FN float luminance(float3 c) { return 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z; }
MLT_FN float safe_sqrt(float x) { return sqrt(fmax(x, 0.0f)); }

/* Russian roulette's survival probability for a path of throughput maximum
 * bmax whose refractions scaled its radiance by 1/eta_scale (the product of
 * their eta^2): pbrt-v3 §14.5.1 with its etaScale. Paths are cut only while
 * bmax * eta_scale < 1 (rouletting throughputs of one or more lets the
 * compensated weights grow geometrically on high-albedo paths: an
 * albedo-0.99 furnace came out 15% low at 16k samples), and survive with
 * at most 0.95. A path entering glass of eta 1.5 keeps its chance instead of
 * dropping to 1/2.25 of it and leaving with 2.25x the weight. */
MLT_FN float rr_survival(float bmax, float eta_scale) {
    float r = bmax * eta_scale;
    return r < 1.0f ? fmin(0.95f, r) : 1.0f;
}

/* Orthonormal basis from a unit normal (Duff et al. 2017, JCGT 6(1)). */
MLT_FN void make_frame(float3 n, float3* t, float3* b) {
    float sign = n.z >= 0.0f ? 1.0f : -1.0f;
    float a = -1.0f / (sign + n.z);
    float c = n.x * n.y * a;
    *t = make_float3(1.0f + sign * n.x * n.x * a, sign * c, -sign * n.x);
    *b = make_float3(c, sign + n.y * n.y * a, -n.y);
}
MLT_FN float3 to_local(float3 v, float3 t, float3 b, float3 n) {
    return make_float3(dot(v, t), dot(v, b), dot(v, n));
}
MLT_FN float3 from_local(float3 v, float3 t, float3 b, float3 n) {
    return t * v.x + b * v.y + n * v.z;
}

/* Shirley-Chiu concentric square-to-disk map. */
MLT_FN float2 concentric_disk(float u1, float u2) {
    float a = 2.0f * u1 - 1.0f, b = 2.0f * u2 - 1.0f;
    if (a == 0.0f && b == 0.0f) return make_float2(0.0f, 0.0f);
    float r, phi;
    if (fabs(a) > fabs(b)) { r = a; phi = (MLT_PI / 4.0f) * (b / a); }
    else { r = b; phi = (MLT_PI / 2.0f) - (MLT_PI / 4.0f) * (a / b); }
    float c, sn = mlt_sincos(phi, &c);
    return make_float2(r * c, r * sn);
}

/* Cosine-weighted hemisphere around +z (Malley's method); pdf = cos / pi. */
MLT_FN float3 sample_cosine_hemisphere(float u1, float u2) {
    float2 d = concentric_disk(u1, u2);
    float z = safe_sqrt(1.0f - d.x * d.x - d.y * d.y);
    return make_float3(d.x, d.y, z);
}

/* Uniform point on a triangle: barycentrics (b1, b2) of p1, p2 (square-root
 * parameterisation, Shirley 1992). */
MLT_FN float2 sample_triangle(float u1, float u2) {
    float s = sqrt(u1);
    return make_float2(s * (1.0f - u2), s * u2);
}

/* Veach's power heuristic, beta = 2. */
/* Film offset of a lens perturbation (Veach 1997 §11.4.2): radius with
 * density proportional to 1/r on [r1, r2] pixels, angle uniform; symmetric
 * (an offset and its negative have the same density, lens_offset_pdf). */
MLT_FN float2 lens_offset(float r1, float r2, float u1, float u2) {
    float r = r2 * exp(-log(r2 / r1) * u1);
    float c, sn = mlt_sincos(6.28318530717958647692f * u2, &c);
    return make_float2(r * c, r * sn);
}
/* Its density per unit film area at radius r. */
MLT_FN float lens_offset_pdf(float r1, float r2, float r) {
    return (r >= r1 && r <= r2) ? 1.0f / (6.28318530717958647692f * r * r * log(r2 / r1)) : 0.0f;
}

/* The perturbations' three sizes as D-kernels (PMC-ERPT, Lai et al. 2007),
 * shared by the kernels (lens.h) and the host's statistics: the lens
 * offset's outer radius, 1/4, 1 and 4 times 5% of the larger image side (at
 * least 1, 2 and 4 pixels), and the caustic angle's bound, 1/4, 1 and 4 times
 * CAUSTIC_T2 (radians; the angle's density is 1/theta from CAUSTIC_T1). */
#define CAUSTIC_T1 1e-4f
#define CAUSTIC_T2 0.1f
MLT_FN float lens_r2_size(int width, int height, int k) {
    float m = (float)(width > height ? width : height);
    return k == 0 ? fmax(1.0f, 0.0125f * m) : (k == 1 ? fmax(2.0f, 0.05f * m) : fmax(4.0f, 0.2f * m));
}
MLT_FN float caustic_t2_size(int k) { return k == 0 ? 0.25f * CAUSTIC_T2 : (k == 1 ? CAUSTIC_T2 : 4.0f * CAUSTIC_T2); }

MLT_FN float power_heuristic(float pa, float pb) {
    float a = pa * pa, b = pb * pb;
    return (a + b) > 0.0f ? a / (a + b) : 0.0f;
}

MLT_END
#endif
