/* camera.h: camera rays, shared by the kernels and the host (bench rays). */
#ifndef MLT_CAMERA_H
#define MLT_CAMERA_H
#include "compat.h"
#include "types.h"
MLT_BEGIN

/* The camera ray through continuous film position (fx, fy) in pixels, y
 * down: returns its unit direction and sets *origin. Perspective rays leave
 * the camera's position; orthographic ones leave the image plane through it,
 * all along forward (glTF 2.0 §3.10). */
MLT_FN float3 camera_ray(Camera c, float fx, float fy, float3* origin) {
    float sx = (2.0f * fx / (float)c.width - 1.0f) * c.tan_half_fov_y * c.aspect;
    float sy = (1.0f - 2.0f * fy / (float)c.height) * c.tan_half_fov_y;
    float3 p = make_float3(c.position.x, c.position.y, c.position.z);
    float3 f = make_float3(c.forward.x, c.forward.y, c.forward.z);
    float3 r = make_float3(c.right.x, c.right.y, c.right.z);
    float3 u = make_float3(c.up.x, c.up.y, c.up.z);
    if (c.orthographic) {
        *origin = p + r * sx + u * sy;
        return f;
    }
    *origin = p;
    return normalize(f + r * sx + u * sy);
}

MLT_END
#endif
