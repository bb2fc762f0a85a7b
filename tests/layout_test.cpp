// Host struct layouts equal the device's, read back from the probe kernel.
#include <cstddef>

#include "common.h"

using namespace mlt;

// The host's own view, checked at compile time (STYLE.md 1).
static_assert(sizeof(BvhNode) == 32 * BVH_WIDTH, "BvhNode");
static_assert(sizeof(TriGeom) == 48, "TriGeom");
static_assert(sizeof(TriShade) == 128, "TriShade");
static_assert(sizeof(Material) == 96, "Material");
static_assert(sizeof(Texture) == 48, "Texture");
static_assert(sizeof(Light) == 112, "Light");
static_assert(sizeof(Camera) == 96, "Camera");
static_assert(sizeof(SceneInfo) == 144, "SceneInfo");
static_assert(offsetof(TriShade, material) == 72, "TriShade.material");
static_assert(offsetof(Light, type) == 80, "Light.type");
static_assert(sizeof(MutationParams) == 128, "MutationParams");
static_assert(sizeof(ChainState) == 96, "ChainState");
static_assert(offsetof(ChainState, depth) == 80, "ChainState.depth");
static_assert(sizeof(LightVertex) == 128, "LightVertex");
static_assert(offsetof(ChainState, clock_lo) == 48, "ChainState.clock_lo");
static_assert(offsetof(MutationParams, key0) == 120, "MutationParams.key0");
static_assert(sizeof(Proposal) == 32, "Proposal");
static_assert(sizeof(SplatRecord) == 32, "SplatRecord");
static_assert(sizeof(KindStats) == 32, "KindStats");

TEST(Layout, HostMatchesDevice) {
    Device& dev = mlt_test::device();
    Program& p = dev.program("tests/probe.cl", "");
    cl_kernel k = p.kernel("probe");
    Buffer out = dev.alloc(PROBE_COUNT * sizeof(int), nullptr, "probe");
    set_arg(k, 0, out);
    dev.run(k, 1);
    std::vector<int> d(PROBE_COUNT);
    dev.read(out, d.data(), d.size() * sizeof(int));
    std::vector<int> h = {
        (int)sizeof(BvhNode), (int)offsetof(BvhNode, child), (int)offsetof(BvhNode, hi_x), (int)offsetof(BvhNode, count),
        (int)sizeof(TriGeom), (int)offsetof(TriGeom, p2),
        (int)sizeof(TriShade), (int)offsetof(TriShade, uv), (int)offsetof(TriShade, material), (int)offsetof(TriShade, emitter),
        (int)sizeof(Material), (int)offsetof(Material, metallic), (int)offsetof(Material, base_color_tex), (int)offsetof(Material, flags),
        (int)sizeof(Texture),
        (int)sizeof(Light), (int)offsetof(Light, type), (int)offsetof(Light, cos_inner),
        (int)sizeof(Camera), (int)offsetof(Camera, tan_half_fov_y), (int)offsetof(Camera, height),
        (int)sizeof(SceneInfo), (int)offsetof(SceneInfo, num_lights), (int)offsetof(SceneInfo, filter_norm),
        (int)sizeof(MutationParams), (int)offsetof(MutationParams, num_kinds), (int)offsetof(MutationParams, key0),
        (int)sizeof(ChainState), (int)offsetof(ChainState, clock_lo), (int)sizeof(Proposal), (int)sizeof(SplatRecord), (int)sizeof(KindStats),
        (int)offsetof(ChainState, depth), (int)sizeof(LightVertex), (int)offsetof(LightVertex, flags)};
    ASSERT_EQ(h.size(), (size_t)PROBE_COUNT);
    for (int i = 0; i < PROBE_COUNT; ++i) EXPECT_EQ(h[i], d[i]) << "probe entry " << i;
}
