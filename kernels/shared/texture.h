/* texture.h: the parts of a texture lookup the host needs too (the pick
 * weights of textured emitters, host/scene/lights.cpp): which coordinates a
 * texture slot reads and the sRGB decoding of its texels. */
#ifndef MLT_TEXTURE_H
#define MLT_TEXTURE_H
#include "compat.h"
#include "types.h"
MLT_BEGIN

/* IEC 61966-2-1 sRGB to linear. */
MLT_FN float srgb_to_linear(float c) {
    return c <= 0.04045f ? c * (1.0f / 12.92f) : pow((c + 0.055f) * (1.0f / 1.055f), 2.4f);
}

/* The lookup coordinate of texture slot t at a point with coordinate sets
 * uv0 and uv1: its set through its KHR_texture_transform (types.h, Texture). */
MLT_FN float2 texture_coords(Texture t, float2 uv0, float2 uv1) {
    float2 st = t.xf_u.w > 0.5f ? uv1 : uv0;
    return make_float2(t.xf_u.x * st.x + t.xf_u.y * st.y + t.xf_u.z, t.xf_v.x * st.x + t.xf_v.y * st.y + t.xf_v.z);
}

/* A vertex attribute pair (uv or uv1 of TriShade: three vertices, two floats
 * each) at barycentrics (b0, b1, b2). */
MLT_FN float2 triangle_uv(const MLT_GLOBAL float* uv, float b0, float b1, float b2) {
    return make_float2(uv[0] * b0 + uv[2] * b1 + uv[4] * b2, uv[1] * b0 + uv[3] * b1 + uv[5] * b2);
}

MLT_END
#endif
