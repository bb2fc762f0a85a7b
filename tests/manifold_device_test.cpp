// Manifold walks on the device over the caustic scene's triangles
// (kernels/tests/manifold_test.cl, integrators/manifold_scene.h): camera
// rays seen through the glass sphere (48 x 24 facets, interpolated normals:
// curved for the walk) to the floor or the wall behind, x_b walked to a
// random target and back. Checks: no position ever NaN; a successful walk
// ends within its tolerance (1e-5 of the scene radius); walking back
// returns the specular vertices to their start (1e-4 of the radius: float
// positions through two refractions); a failed walk is only a rejection.
// dw/dA through the chain against central differences of walks (step 1e-3
// of the radius), where the four walks of a difference stay on the
// chain's triangles: median within 1e-3 and 97% of them (measured: median
// 5e-5, 98% within 1e-3, 99th percentile 1.4e-3: float walks stop at 1e-6 of
// the radius, a 5e-4 error in a difference over 2e-3). Where they cross a
// facet edge (a quarter of them), the normal's derivative jumps and the
// difference reads a mean of two facets': those are counted apart.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "common.h"
#include "gpu_scene.h"

using namespace mlt;

namespace {

TEST(ManifoldDevice, WalksThroughTheGlassSphere) {
    Device& dev = mlt_test::device();
    auto ls = mlt_test::load(mlt_test::scene_path("caustic.gltf"), 64, 64);
    SceneInfo si = make_scene_info(ls.scene, ls.bvh, 64, 3, make_filter("box"));
    GpuScene gs(dev, ls.scene, ls.bvh, si);
    Program& prog = dev.program("tests/manifold_test.cl", program_defines(ls.scene, false));
    cl_kernel k = prog.kernel("manifold_walks");
    const int n = 1 << 16;
    Buffer out = dev.alloc((size_t)n * 12 * sizeof(float), nullptr, "manifold walks");
    struct Radius {
        float r;
        int chains = 0, ok = 0, back = 0, steps = 0, fd = 0, fd_close = 0, worst_back_over = 0, crossed = 0;
        double worst_err = 0, worst_back = 0;
        std::vector<double> rel;
    };
    std::vector<Radius> radii = {{0.002f}, {0.02f}, {0.1f}};
    const float sr = si.scene_center.w;
    for (Radius& R : radii) {
        cl_uint i = gs.bind(k, 0);
        set_arg(k, i++, out);
        set_arg(k, i++, (cl_uint)11);
        set_arg(k, i++, R.r);
        set_arg(k, i++, 1e-3f);
        set_arg(k, i++, (cl_int)n);
        dev.run(k, n);
        std::vector<float> r((size_t)n * 12);
        dev.read(out, r.data(), r.size() * sizeof(float));
        for (int w = 0; w < n; ++w) {
            const float* o = &r[(size_t)12 * w];
            if (o[0] == 0) continue;
            ++R.chains;
            ASSERT_EQ(o[8], 1.0f) << "a walk made a position NaN or infinite (chain " << w << ")";
            if (o[1] == 0) continue;
            ++R.ok;
            R.steps += (int)o[2];
            R.worst_err = std::max(R.worst_err, (double)o[3]);
            bool crossed = o[5] < 0;
            double ret = crossed ? -o[5] - 1 : o[5];
            if (o[4] != 0) {
                ++R.back;
                R.worst_back = std::max(R.worst_back, ret);
                if (ret > 1e-4 * sr) ++R.worst_back_over;
            }
            if (o[7] > 0 && crossed) ++R.crossed;
            if (o[7] > 0 && !crossed) {
                ++R.fd;
                double rel = std::fabs(o[6] / o[7] - 1);
                R.rel.push_back(rel);
                if (rel <= 1e-3) ++R.fd_close;
            }
        }
        std::sort(R.rel.begin(), R.rel.end());
        auto pct = [&](double q) { return R.rel.empty() ? 0.0 : R.rel[(size_t)(q * (R.rel.size() - 1))]; };
        double med = pct(0.5);
        std::printf("  rel percentiles 80 %.2g 90 %.2g 95 %.2g 99 %.2g max %.2g\n", pct(0.8), pct(0.9), pct(0.95), pct(0.99), pct(1.0));
        std::printf("radius %.3g of the scene: %d chains through glass, %d walks succeeded (%.1f%%, mean %.2f steps), "
                    "worst end error %.2g; %d walked back (worst return %.2g, %d beyond 1e-4); dw/dA against differences: "
                    "%d compared (%d more crossed a facet edge), median rel %.2g, %.1f%% within 1e-3\n",
                    R.r, R.chains, R.ok, 100.0 * R.ok / std::max(1, R.chains), (double)R.steps / std::max(1, R.ok),
                    R.worst_err, R.back, R.worst_back, R.worst_back_over, R.fd, R.crossed, med,
                    100.0 * R.fd_close / std::max(1, R.fd));
        EXPECT_GT(R.chains, 2000) << "camera rays through the sphere";
        EXPECT_LE(R.worst_err, 1.01e-5 * sr);
        EXPECT_LE(R.worst_back_over, R.back / 1000);
        EXPECT_LT(med, 1e-3);
        EXPECT_GE(R.fd_close, R.fd * 97 / 100);  // measured 97.9-98.3%; 99th percentile 1.4e-3
    }
    // small moves nearly always succeed and come back
    EXPECT_GT(radii[0].ok, radii[0].chains * 95 / 100);
    EXPECT_GT(radii[0].back, radii[0].ok * 99 / 100);
}

}  // namespace
