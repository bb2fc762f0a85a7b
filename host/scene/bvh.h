// bvh.h: BVH built by Embree's builder API (SAH) and flattened for the kernels;
// plus an Embree scene of the same triangles as the traversal reference.
#pragma once
#include <embree3/rtcore.h>

#include <vector>

#include "scene.h"

namespace mlt {

struct FlatBvh {
    std::vector<BvhNode> nodes;     // nodes[0] is the root
    std::vector<TriGeom> tris;      // triangles in leaf order
    std::vector<TriShade> shade;    // same order
    std::vector<int> order;         // order[i] = index in the scene of tris[i]
    int depth = 0;
    double build_seconds = 0;
};

struct BvhOptions {
    int max_leaf = 4;               // triangles per leaf
    float traversal_cost = 1.0f;    // SAH cost of a node relative to a triangle test
};

// Builds with rtcBuildBVH (RTC_BUILD_QUALITY_MEDIUM, eight-wide nodes) and
// flattens depth-first: the first child of an inner node follows it; see docs/bvh.md.
FlatBvh build_bvh(const Scene& s, const BvhOptions& opt = {});

// Embree's own scene over the same triangles (in FlatBvh order so primitive ids agree).
class EmbreeScene {
public:
    explicit EmbreeScene(const std::vector<TriGeom>& tris);
    ~EmbreeScene();
    EmbreeScene(const EmbreeScene&) = delete;
    EmbreeScene& operator=(const EmbreeScene&) = delete;
    RTCScene scene() const { return scene_; }
    // Closest hit: t (inf on miss), primitive (-1 on miss), barycentrics.
    void intersect(const float o[3], const float d[3], float tmax, float* t, int* prim, float* u, float* v) const;
    bool occluded(const float o[3], const float d[3], float tmax) const;

private:
    RTCDevice device_ = nullptr;
    RTCScene scene_ = nullptr;
};

RTCDevice embree_device();  // process-wide device (created once)

}  // namespace mlt
