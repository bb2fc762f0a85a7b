#include "bvh.h"

#include <chrono>
#include <cmath>
#include <mutex>

#include "error.h"

namespace mlt {

RTCDevice embree_device() {
    static RTCDevice dev = [] {
        RTCDevice d = rtcNewDevice("verbose=0");
        if (!d) throw InputError("Embree: rtcNewDevice failed (error " + std::to_string(rtcGetDeviceError(nullptr)) + ")");
        return d;
    }();
    return dev;
}

namespace {

struct Node {
    bool leaf;
};
struct Inner : Node {
    unsigned n;
    RTCBounds bounds[BVH_WIDTH];
    Node* child[BVH_WIDTH];
};
struct Leaf : Node {
    int count;
    unsigned* prims;  // thread-local allocated
};

void* create_node(RTCThreadLocalAllocator alloc, unsigned int nchild, void*) {
    MLT_CHECK(nchild >= 1 && nchild <= BVH_WIDTH, "BVH arity above BVH_WIDTH");
    void* mem = rtcThreadLocalAlloc(alloc, sizeof(Inner), 16);
    Inner* n = new (mem) Inner;
    n->leaf = false;
    n->n = nchild;
    for (auto& c : n->child) c = nullptr;
    return n;
}
void set_children(void* node, void** children, unsigned int n, void*) {
    for (unsigned i = 0; i < n; ++i) static_cast<Inner*>(node)->child[i] = static_cast<Node*>(children[i]);
    static_cast<Inner*>(node)->n = n;
}
void set_bounds(void* node, const RTCBounds** b, unsigned int n, void*) {
    for (unsigned i = 0; i < n; ++i) static_cast<Inner*>(node)->bounds[i] = *b[i];
}
void* create_leaf(RTCThreadLocalAllocator alloc, const RTCBuildPrimitive* prims, size_t n, void*) {
    void* mem = rtcThreadLocalAlloc(alloc, sizeof(Leaf), 16);
    Leaf* l = new (mem) Leaf;
    l->leaf = true;
    l->count = (int)n;
    l->prims = static_cast<unsigned*>(rtcThreadLocalAlloc(alloc, sizeof(unsigned) * (n ? n : 1), 16));
    for (size_t i = 0; i < n; ++i) l->prims[i] = prims[i].primID;
    return l;
}

BvhNode empty_node() {
    BvhNode n{};
    for (int i = 0; i < BVH_WIDTH; ++i) { n.child[i] = -1; n.count[i] = -1; }
    return n;
}

struct Flattener {
    const Scene& s;
    FlatBvh& out;
    void emit_child(int node, int slot, const Node* c, const RTCBounds& b, int depth) {
        {
            BvhNode& n = out.nodes[node];
            n.lo_x[slot] = b.lower_x; n.lo_y[slot] = b.lower_y; n.lo_z[slot] = b.lower_z;
            n.hi_x[slot] = b.upper_x; n.hi_y[slot] = b.upper_y; n.hi_z[slot] = b.upper_z;
        }
        int child, count;
        if (c->leaf) {
            const Leaf* l = static_cast<const Leaf*>(c);
            child = (int)out.tris.size();
            count = l->count;
            for (int i = 0; i < l->count; ++i) {
                out.order.push_back((int)l->prims[i]);
                out.tris.push_back(s.tris[l->prims[i]]);
                out.shade.push_back(s.shade[l->prims[i]]);
            }
            if (count == 0) count = -1;  // an empty leaf is an empty slot
        } else {
            count = 0;
            child = flatten(static_cast<const Inner*>(c), depth + 1);
        }
        BvhNode& m = out.nodes[node];  // re-fetch: flatten() may have grown the vector
        m.child[slot] = child;
        m.count[slot] = count;
    }
    int flatten(const Inner* in, int depth) {
        out.depth = std::max(out.depth, depth);
        int idx = (int)out.nodes.size();
        out.nodes.push_back(empty_node());
        for (unsigned i = 0; i < in->n; ++i) emit_child(idx, (int)i, in->child[i], in->bounds[i], depth);
        return idx;
    }
};

}  // namespace

FlatBvh build_bvh(const Scene& s, const BvhOptions& opt) {
    auto t0 = std::chrono::steady_clock::now();
    FlatBvh out;
    std::vector<RTCBuildPrimitive> prims(s.tris.size());
    for (size_t i = 0; i < s.tris.size(); ++i) {
        const TriGeom& g = s.tris[i];
        RTCBuildPrimitive& p = prims[i];
        p.lower_x = std::min({g.p0.x, g.p1.x, g.p2.x});
        p.lower_y = std::min({g.p0.y, g.p1.y, g.p2.y});
        p.lower_z = std::min({g.p0.z, g.p1.z, g.p2.z});
        p.upper_x = std::max({g.p0.x, g.p1.x, g.p2.x});
        p.upper_y = std::max({g.p0.y, g.p1.y, g.p2.y});
        p.upper_z = std::max({g.p0.z, g.p1.z, g.p2.z});
        p.geomID = 0;
        p.primID = (unsigned)i;
    }
    RTCBVH bvh = rtcNewBVH(embree_device());
    RTCBuildArguments args = rtcDefaultBuildArguments();
    args.byteSize = sizeof(args);
    args.buildQuality = RTC_BUILD_QUALITY_MEDIUM;
    args.buildFlags = RTC_BUILD_FLAG_NONE;
    args.maxBranchingFactor = BVH_WIDTH;
    args.maxDepth = BVH_MAX_DEPTH;  // the kernel's stack holds BVH_WIDTH - 1 per level
    args.sahBlockSize = 1;
    args.minLeafSize = 1;
    args.maxLeafSize = (unsigned)opt.max_leaf;
    args.traversalCost = opt.traversal_cost;
    args.intersectionCost = 1.0f;
    args.bvh = bvh;
    args.primitives = prims.data();
    args.primitiveCount = prims.size();
    args.primitiveArrayCapacity = prims.size();
    args.createNode = create_node;
    args.setNodeChildren = set_children;
    args.setNodeBounds = set_bounds;
    args.createLeaf = create_leaf;
    args.splitPrimitive = nullptr;
    Node* root = static_cast<Node*>(rtcBuildBVH(&args));
    if (!root) {
        rtcReleaseBVH(bvh);
        throw InputError("Embree BVH build failed (error " + std::to_string(rtcGetDeviceError(embree_device())) + ")");
    }
    out.nodes.reserve(s.tris.size() / std::max(1, opt.max_leaf) + 2);
    Flattener f{s, out};
    if (root->leaf) {
        // A one-leaf tree: a root whose other slots are empty.
        out.nodes.push_back(empty_node());
        RTCBounds b{};
        Aabb a;
        for (const auto& g : s.tris) { a.grow(&g.p0.x); a.grow(&g.p1.x); a.grow(&g.p2.x); }
        b.lower_x = a.lo[0]; b.lower_y = a.lo[1]; b.lower_z = a.lo[2];
        b.upper_x = a.hi[0]; b.upper_y = a.hi[1]; b.upper_z = a.hi[2];
        f.emit_child(0, 0, root, b, 0);
    } else {
        f.flatten(static_cast<Inner*>(root), 0);
    }
    rtcReleaseBVH(bvh);
    MLT_CHECK(out.tris.size() == s.tris.size(), "every triangle lands in exactly one leaf");
    MLT_CHECK(out.depth <= BVH_MAX_DEPTH, "BVH deeper than the traversal stack allows");
    out.build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return out;
}

EmbreeScene::EmbreeScene(const std::vector<TriGeom>& tris) {
    device_ = embree_device();
    scene_ = rtcNewScene(device_);
    rtcSetSceneBuildQuality(scene_, RTC_BUILD_QUALITY_HIGH);
    RTCGeometry g = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
    float* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                           3 * sizeof(float), 3 * tris.size()));
    unsigned* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                   3 * sizeof(unsigned), tris.size()));
    MLT_CHECK(v && idx, "Embree geometry buffers");
    for (size_t i = 0; i < tris.size(); ++i) {
        const float4* p[3] = {&tris[i].p0, &tris[i].p1, &tris[i].p2};
        for (int k = 0; k < 3; ++k) {
            v[9 * i + 3 * k] = p[k]->x; v[9 * i + 3 * k + 1] = p[k]->y; v[9 * i + 3 * k + 2] = p[k]->z;
            idx[3 * i + k] = (unsigned)(3 * i + k);
        }
    }
    rtcCommitGeometry(g);
    rtcAttachGeometry(scene_, g);
    rtcReleaseGeometry(g);
    rtcCommitScene(scene_);
}

EmbreeScene::~EmbreeScene() {
    if (scene_) rtcReleaseScene(scene_);
}

void EmbreeScene::intersect(const float o[3], const float d[3], float tmax, float* t, int* prim, float* u, float* v) const {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRayHit rh{};
    rh.ray.org_x = o[0]; rh.ray.org_y = o[1]; rh.ray.org_z = o[2];
    rh.ray.dir_x = d[0]; rh.ray.dir_y = d[1]; rh.ray.dir_z = d[2];
    rh.ray.tnear = 0.0f;
    rh.ray.tfar = tmax;
    rh.ray.mask = 0xffffffffu;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(scene_, &ctx, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) { *t = INFINITY; *prim = -1; *u = *v = 0; return; }
    *t = rh.ray.tfar; *prim = (int)rh.hit.primID; *u = rh.hit.u; *v = rh.hit.v;
}

bool EmbreeScene::occluded(const float o[3], const float d[3], float tmax) const {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRay r{};
    r.org_x = o[0]; r.org_y = o[1]; r.org_z = o[2];
    r.dir_x = d[0]; r.dir_y = d[1]; r.dir_z = d[2];
    r.tnear = 0.0f;
    r.tfar = tmax;
    r.mask = 0xffffffffu;
    rtcOccluded1(scene_, &ctx, &r);
    return r.tfar < 0.0f;
}

}  // namespace mlt
