/* compat.h: lets the headers in kernels/shared/ compile as OpenCL C and as C++.
 * On the device it only defines MLT_FN; on the host it supplies the subset of
 * OpenCL C's vector types and built-ins that the shared math uses, so host tests
 * call exactly the code the kernels run (the pbrt-v4 PBRT_CPU_GPU habit). */
#ifndef MLT_COMPAT_H
#define MLT_COMPAT_H

#ifdef __OPENCL_VERSION__

#define MLT_FN static inline
#define MLT_ALIGN16 __attribute__((aligned(16)))
#define make_float2(a, b) ((float2)((a), (b)))
#define make_float3(a, b, c) ((float3)((a), (b), (c)))
#define make_float4(a, b, c, d) ((float4)((a), (b), (c), (d)))
#define MLT_GLOBAL __global
#define MLT_BEGIN
#define MLT_END
/* sin and cos of one angle with one argument reduction. */
static inline float mlt_sincos(float x, float* c) { return sincos(x, c); }

#else /* host C++ */

#include <cmath>
#include <cstdint>
#include <cstring>
#include <algorithm>

#define MLT_FN inline
#define MLT_ALIGN16 alignas(16)
#define MLT_GLOBAL
#define MLT_BEGIN namespace mlt_cl {
#define MLT_END }

namespace mlt_cl {

typedef unsigned int uint;
typedef unsigned long ulong;   /* 64-bit on the LP64 hosts we build for (as glibc's ulong) */
static_assert(sizeof(ulong) == 8, "OpenCL's ulong is 64-bit");

struct float2 {
    float x, y;
};
struct float3 {
    float x, y, z;
};
/* OpenCL's float3 is 16 bytes with 16-byte alignment; buffers use float4 only. */
struct alignas(16) float4 {
    float x, y, z, w;
};

inline float2 make_float2(float a, float b) { return {a, b}; }
inline float3 make_float3(float a, float b, float c) { return {a, b, c}; }
inline float4 make_float4(float a, float b, float c, float d) { return {a, b, c, d}; }

inline float3 operator+(float3 a, float3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline float3 operator-(float3 a, float3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline float3 operator-(float3 a) { return {-a.x, -a.y, -a.z}; }
inline float3 operator*(float3 a, float3 b) { return {a.x * b.x, a.y * b.y, a.z * b.z}; }
inline float3 operator/(float3 a, float3 b) { return {a.x / b.x, a.y / b.y, a.z / b.z}; }
inline float3 operator*(float3 a, float s) { return {a.x * s, a.y * s, a.z * s}; }
inline float3 operator*(float s, float3 a) { return {a.x * s, a.y * s, a.z * s}; }
inline float3 operator/(float3 a, float s) { return {a.x / s, a.y / s, a.z / s}; }
inline float3& operator+=(float3& a, float3 b) { a = a + b; return a; }
inline float3& operator*=(float3& a, float3 b) { a = a * b; return a; }
inline float3& operator*=(float3& a, float s) { a = a * s; return a; }

inline float dot(float3 a, float3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline float3 cross(float3 a, float3 b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline float length(float3 a) { return std::sqrt(dot(a, a)); }
inline float3 normalize(float3 a) { return a * (1.0f / length(a)); }
inline float3 fabs(float3 a) { return {std::fabs(a.x), std::fabs(a.y), std::fabs(a.z)}; }
inline float3 fmin(float3 a, float3 b) { return {std::fmin(a.x, b.x), std::fmin(a.y, b.y), std::fmin(a.z, b.z)}; }
inline float3 fmax(float3 a, float3 b) { return {std::fmax(a.x, b.x), std::fmax(a.y, b.y), std::fmax(a.z, b.z)}; }

using std::sqrt; using std::fabs; using std::fmin; using std::fmax; using std::exp;
using std::pow; using std::cos; using std::sin; using std::atan2; using std::acos;
using std::floor; using std::log; using std::isfinite; using std::isnan;

inline float clamp(float x, float lo, float hi) { return std::min(std::max(x, lo), hi); }
inline float mix(float a, float b, float t) { return a + (b - a) * t; }
inline float3 mix(float3 a, float3 b, float t) { return a + (b - a) * t; }
inline float rsqrt(float x) { return 1.0f / std::sqrt(x); }
inline float mlt_sincos(float x, float* c) { *c = std::cos(x); return std::sin(x); }
inline float native_divide(float a, float b) { return a / b; }

inline uint mul_hi(uint a, uint b) { return (uint)(((unsigned long long)a * b) >> 32); }

inline int as_int(float f) { int i; std::memcpy(&i, &f, 4); return i; }
inline uint as_uint(float f) { uint i; std::memcpy(&i, &f, 4); return i; }
inline float as_float(int i) { float f; std::memcpy(&f, &i, 4); return f; }
inline float as_float(uint i) { float f; std::memcpy(&f, &i, 4); return f; }

}  // namespace mlt_cl

#endif
#endif
