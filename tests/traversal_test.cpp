// Our BVH traversal kernel against Embree's rtcIntersect1/rtcOccluded1 on the
// same 100k random rays per scene.
#include <chrono>
#include <cstdio>
#include <random>

#include "common.h"

using namespace mlt;

namespace {

// Origins uniform in the scene bounds grown by 10%, directions uniform on the
// sphere; tmax infinite or uniform in [0, scene diameter].
std::vector<float4> random_rays(const Scene& s, size_t n, unsigned seed, bool finite_tmax) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> U(0.0f, 1.0f);
    std::vector<float4> rays(2 * n);
    for (size_t i = 0; i < n; ++i) {
        float o[3];
        for (int k = 0; k < 3; ++k) {
            float ext = s.bounds.hi[k] - s.bounds.lo[k];
            o[k] = s.bounds.lo[k] - 0.1f * ext + 1.2f * ext * U(rng);
        }
        float z = 1.0f - 2.0f * U(rng), phi = 6.2831853f * U(rng), rr = std::sqrt(std::max(0.0f, 1.0f - z * z));
        float tmax = finite_tmax ? s.radius() * 2.0f * U(rng) : INFINITY;
        rays[2 * i] = make_float4(o[0], o[1], o[2], tmax);
        rays[2 * i + 1] = make_float4(rr * std::cos(phi), rr * std::sin(phi), z, 0.0f);
    }
    return rays;
}

std::vector<float4> trace_on_device(const FlatBvh& bvh, const std::vector<float4>& rays, bool any_hit, double* secs) {
    Device& dev = mlt_test::device();
    Program& p = dev.program("tests/trace.cl", "");
    cl_kernel k = p.kernel("trace");
    int n = (int)rays.size() / 2;
    Buffer nodes = dev.alloc(bvh.nodes.size() * sizeof(BvhNode), bvh.nodes.data(), "nodes", CL_MEM_READ_ONLY);
    Buffer tris = dev.alloc(bvh.tris.size() * sizeof(TriGeom), bvh.tris.data(), "tris", CL_MEM_READ_ONLY);
    Buffer rb = dev.alloc(rays.size() * sizeof(float4), rays.data(), "rays", CL_MEM_READ_ONLY);
    Buffer hb = dev.alloc(n * sizeof(float4), nullptr, "hits");
    set_arg(k, 0, nodes);
    set_arg(k, 1, tris);
    set_arg(k, 2, rb);
    set_arg(k, 3, hb);
    set_arg(k, 4, (cl_int)n);
    set_arg(k, 5, (cl_int)(any_hit ? 1 : 0));
    dev.run(k, n);  // warm-up (PoCL specialises the kernel on first launch)
    *secs = dev.run(k, n, true);
    std::vector<float4> hits(n);
    dev.read(hb, hits.data(), hits.size() * sizeof(float4));
    return hits;
}

class Traversal : public ::testing::TestWithParam<const char*> {};

TEST_P(Traversal, AgreesWithEmbree) {
    auto ls = mlt_test::load(mlt_test::scene_path(GetParam()), 16, 16);
    const size_t n = 100000;
    EmbreeScene ref(ls.bvh.tris);

    // Closest hit.
    auto rays = random_rays(ls.scene, n, 7, false);
    double dev_secs = 0;
    auto hits = trace_on_device(ls.bvh, rays, false, &dev_secs);
    size_t hitmiss = 0, prim = 0, tdiff = 0, nhit = 0;
    auto t0 = std::chrono::steady_clock::now();
    std::vector<float> et(n);
    std::vector<int> ep(n);
    for (size_t i = 0; i < n; ++i) {
        float u, v;
        ref.intersect(&rays[2 * i].x, &rays[2 * i + 1].x, rays[2 * i].w, &et[i], &ep[i], &u, &v);
    }
    double emb_secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    for (size_t i = 0; i < n; ++i) {
        int our = as_int(hits[i].w);
        bool h1 = our >= 0, h2 = ep[i] >= 0;
        nhit += h2;
        if (h1 != h2) { ++hitmiss; continue; }
        if (!h1) continue;
        if (our != ep[i]) ++prim;
        if (std::fabs(hits[i].x - et[i]) > 1e-4f * std::max(1.0f, et[i])) ++tdiff;
    }
    // Shadow (any-hit) queries with finite tmax.
    auto srays = random_rays(ls.scene, n, 11, true);
    double dev_shadow = 0;
    auto shits = trace_on_device(ls.bvh, srays, true, &dev_shadow);
    size_t occ_diff = 0;
    for (size_t i = 0; i < n; ++i) {
        bool ours = as_int(shits[i].w) >= 0;
        bool theirs = ref.occluded(&srays[2 * i].x, &srays[2 * i + 1].x, srays[2 * i].w);
        occ_diff += ours != theirs;
    }
    std::printf("[%s] %zu rays, %zu hits: hit/miss disagree %.5f%%, primitive %.5f%%, t %.5f%%, occlusion %.5f%%\n",
                GetParam(), n, nhit, 100.0 * hitmiss / n, 100.0 * prim / n, 100.0 * tdiff / n, 100.0 * occ_diff / n);
    std::printf("[%s] closest-hit: ours %.3g rays/s (kernel time), Embree rtcIntersect1 %.3g rays/s (1 thread)\n",
                GetParam(), n / dev_secs, n / emb_secs);
    EXPECT_GT(nhit, n / 20) << "the rays should hit the scene often enough to test anything";
    // Both are watertight-ish float tests; they may differ only on rays grazing
    // an edge or a vertex exactly. Bound: one in 10^4 for each kind.
    EXPECT_LE(hitmiss, n / 10000);
    EXPECT_LE(prim, n / 10000);
    EXPECT_LE(tdiff, n / 10000);
    EXPECT_LE(occ_diff, n / 10000);
}

INSTANTIATE_TEST_SUITE_P(Scenes, Traversal,
                         ::testing::Values("cornell.gltf", "caustic.gltf", "door.gltf", "furnace.gltf"),
                         [](const auto& info) {
                             std::string s = info.param;
                             return s.substr(0, s.find('.'));
                         });

// Closed box: rays from inside must always hit (no leaks through edges or corners).
TEST(Traversal, ClosedBoxIsWatertight) {
    auto ls = mlt_test::load(mlt_test::scene_path("furnace.gltf"), 16, 16);
    const size_t n = 100000;
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> U(-0.999f, 0.999f);
    std::vector<float4> rays(2 * n);
    for (size_t i = 0; i < n; ++i) {
        // Aim at corners and edges of the [-1,1]^3 cube: the hard cases.
        float target[3] = {U(rng) > 0 ? 1.0f : -1.0f, U(rng) > 0 ? 1.0f : -1.0f, U(rng)};
        float o[3] = {U(rng) * 0.5f, U(rng) * 0.5f, U(rng) * 0.5f};
        float d[3], l = 0;
        for (int k = 0; k < 3; ++k) { d[k] = target[(k + i) % 3] - o[k]; l += d[k] * d[k]; }
        l = std::sqrt(l);
        rays[2 * i] = make_float4(o[0], o[1], o[2], INFINITY);
        rays[2 * i + 1] = make_float4(d[0] / l, d[1] / l, d[2] / l, 0);
    }
    double secs = 0;
    auto hits = trace_on_device(ls.bvh, rays, false, &secs);
    size_t miss = 0, embree_miss = 0;
    EmbreeScene ref(ls.bvh.tris);
    for (size_t i = 0; i < n; ++i) {
        float t, u, v;
        int p;
        ref.intersect(&rays[2 * i].x, &rays[2 * i + 1].x, INFINITY, &t, &p, &u, &v);
        embree_miss += p < 0;
        miss += as_int(hits[i].w) < 0;
    }
    // Embree's default (non-robust) build is not watertight; printed for comparison only.
    std::printf("closed box: %zu of %zu rays escaped (Embree rtcIntersect1: %zu)\n", miss, n, embree_miss);
    EXPECT_EQ(miss, 0u) << "rays escaped a closed box through its edges";
}

}  // namespace
