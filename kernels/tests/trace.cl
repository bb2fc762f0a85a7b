/* trace.cl: batch ray queries for traversal tests and benchmarks.
 * reads: nodes, tris, rays (origin+tmax, direction); writes: hits (t, b1, b2, prim as float bits). */
#include "bvh.h"

__kernel void trace(const __global BvhNode* nodes, const __global TriGeom* tris,
                    const __global float4* rays, __global float4* hits, int n, int any_hit) {
    int i = get_global_id(0);
    if (i >= n) return;
    float4 o = rays[2 * i], d = rays[2 * i + 1];
    Ray r = make_ray(o.xyz, d.xyz, o.w);
    Hit h;
    h.t = INFINITY; h.b1 = 0.0f; h.b2 = 0.0f; h.prim = -1;
    int found = bvh_traverse(nodes, tris, &r, &h, any_hit, 0);
    hits[i] = found ? (float4)(h.t, h.b1, h.b2, as_float(h.prim)) : (float4)(INFINITY, 0.0f, 0.0f, as_float(-1));
}
