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

/* Area of one pixel on the image plane at unit distance in front of the
 * camera (perspective): uniform film samples have density 1 / (this x cos^3)
 * per steradian around a ray leaving at cosine cos to forward. */
MLT_FN float camera_pixel_area(Camera c) {
    float t = c.tan_half_fov_y;
    return (2.0f * t * c.aspect / (float)c.width) * (2.0f * t / (float)c.height);
}

/* Film position of world point q seen by a perspective camera: returns 0 if
 * q is behind it or off the film; else the film position and the cosine of
 * the ray to q with forward (the inverse of camera_ray). */
MLT_FN int camera_project(Camera c, float3 q, float* fx, float* fy, float* cos_cam) {
    float3 v = q - make_float3(c.position.x, c.position.y, c.position.z);
    float z = dot(v, make_float3(c.forward.x, c.forward.y, c.forward.z));
    if (!(z > 0.0f)) return 0;
    float sx = dot(v, make_float3(c.right.x, c.right.y, c.right.z)) / z;
    float sy = dot(v, make_float3(c.up.x, c.up.y, c.up.z)) / z;
    float x = (sx / (c.tan_half_fov_y * c.aspect) + 1.0f) * 0.5f * (float)c.width;
    float y = (1.0f - sy / c.tan_half_fov_y) * 0.5f * (float)c.height;
    if (!(x >= 0.0f && x < (float)c.width && y >= 0.0f && y < (float)c.height)) return 0;
    *fx = x;
    *fy = y;
    *cos_cam = z / length(v);
    return 1;
}

MLT_END
#endif
