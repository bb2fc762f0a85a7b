/* probe.cl: reports the device's sizeof/offsetof of the shared structs.
 * writes: out[PROBE_COUNT]; the host compares with its own (tests/layout_test.cpp). */
#include "shared/types.h"

#define OFF(T, f) ((int)(size_t)&(((T*)0)->f))
__kernel void probe(__global int* out) {
    if (get_global_id(0) != 0) return;
    int k = 0;
    out[k++] = sizeof(BvhNode);  out[k++] = OFF(BvhNode, child); out[k++] = OFF(BvhNode, hi_x); out[k++] = OFF(BvhNode, count);
    out[k++] = sizeof(TriGeom);  out[k++] = OFF(TriGeom, p2);
    out[k++] = sizeof(TriShade); out[k++] = OFF(TriShade, uv);    out[k++] = OFF(TriShade, material); out[k++] = OFF(TriShade, emitter);
    out[k++] = sizeof(Material); out[k++] = OFF(Material, metallic); out[k++] = OFF(Material, base_color_tex); out[k++] = OFF(Material, flags);
    out[k++] = sizeof(Texture);
    out[k++] = sizeof(Light);    out[k++] = OFF(Light, type);     out[k++] = OFF(Light, cos_inner);
    out[k++] = sizeof(Camera);   out[k++] = OFF(Camera, tan_half_fov_y); out[k++] = OFF(Camera, height);
    out[k++] = sizeof(SceneInfo); out[k++] = OFF(SceneInfo, num_lights); out[k++] = OFF(SceneInfo, filter_norm);
    out[k++] = sizeof(MutationParams); out[k++] = OFF(MutationParams, num_kinds); out[k++] = OFF(MutationParams, key0);
    out[k++] = sizeof(ChainState); out[k++] = OFF(ChainState, clock_lo); out[k++] = sizeof(Proposal); out[k++] = sizeof(SplatRecord); out[k++] = sizeof(KindStats);
    out[k++] = OFF(ChainState, depth); out[k++] = sizeof(LightVertex); out[k++] = OFF(LightVertex, flags);
}
