/* camera.h: camera rays, shared by the kernels and the host (bench rays). */
#ifndef MLT_CAMERA_H
#define MLT_CAMERA_H
#include "compat.h"
#include "types.h"
MLT_BEGIN

/* Direction of the camera ray through continuous film position (fx, fy) in pixels, y down. */
MLT_FN float3 camera_direction(Camera c, float fx, float fy) {
    float sx = (2.0f * fx / (float)c.width - 1.0f) * c.tan_half_fov_y * c.aspect;
    float sy = (1.0f - 2.0f * fy / (float)c.height) * c.tan_half_fov_y;
    float3 f = make_float3(c.forward.x, c.forward.y, c.forward.z);
    float3 r = make_float3(c.right.x, c.right.y, c.right.z);
    float3 u = make_float3(c.up.x, c.up.y, c.up.z);
    return normalize(f + r * sx + u * sy);
}

MLT_END
#endif
