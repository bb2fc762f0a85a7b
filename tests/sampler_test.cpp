// The pixel sampler of pt and bdpt (kernels/integrators/sampler.h,
// SAMPLER_SOBOL), on the device through kernels/tests/sampler_test.cl:
// every power-of-two run of a pixel's samples is stratified in each pair the
// path reads together (the film point, the light and BSDF numbers of the first
// SOBOL_BOUNCES bounces: each number alone one sample in each of the 2^m
// intervals, the pair a (0,m,2)-net, one sample in each elementary interval of
// area 2^-m), the other numbers are the independent stream's, the numbers are
// uniform over pixels, and different pairs, pixels and seeds are independent
// (so estimates from other seeds, parts or ranks can be averaged and their
// spread read as variance).
#include <cmath>

#include "common.h"
#include "shared/rng.h"
#include "shared/types.h"

using namespace mlt;

namespace {

const int kDims = CAMERA_DIMS + 2 * PATH_DIMS;  // the camera's and two bounces'

std::vector<float> numbers(unsigned seed, unsigned pixel, bool per_pixel, int mode, int n) {
    Device& dev = mlt_test::device();
    Program& prog = dev.program("tests/sampler_test.cl", "");
    cl_kernel k = prog.kernel("sampler_numbers");
    Buffer ob = dev.alloc((size_t)n * kDims * sizeof(float), nullptr, "numbers");
    set_arg(k, 0, ob);
    set_arg(k, 1, (cl_uint)seed);
    set_arg(k, 2, (cl_uint)pixel);
    set_arg(k, 3, (cl_int)(per_pixel ? 1 : 0));
    set_arg(k, 4, (cl_int)kDims);
    set_arg(k, 5, (cl_int)mode);
    set_arg(k, 6, (cl_int)n);
    dev.run(k, n);
    std::vector<float> out((size_t)n * kDims);
    dev.read(ob, out.data(), out.size() * sizeof(float));
    return out;
}

// Is dimension d the first of a pair the sampler stratifies together?
bool pair_start(int d) { return d < CAMERA_DIMS ? d % 2 == 0 : d % 4 == 1; }

TEST(Sampler, SobolRunsOfAPixelAreStratified) {
    const int n = 1024;
    for (unsigned pixel : {0u, 77u, 65535u}) {
        auto u = numbers(3, pixel, true, SAMPLER_SOBOL, n);
        for (int m = 2; m <= 10; m += 2) {
            int len = 1 << m;
            for (int start = 0; start + len <= n; start += len) {
                for (int d = 0; d < kDims; ++d) {  // each number of a pair: one sample per 1/len interval
                    if (!pair_start(d) && !(d > 0 && pair_start(d - 1))) continue;
                    std::vector<int> hit(len, 0);
                    for (int i = start; i < start + len; ++i) ++hit[std::min(len - 1, (int)(u[(size_t)i * kDims + d] * len))];
                    for (int h : hit) ASSERT_EQ(h, 1) << "pixel " << pixel << " dim " << d << " run " << start << "+" << len;
                }
                for (int d = 0; d + 1 < kDims; ++d) {  // pairs: every elementary interval 2^-a x 2^-(m-a) once
                    if (!pair_start(d)) continue;
                    for (int a = 0; a <= m; ++a) {
                        int nx = 1 << a, ny = 1 << (m - a);
                        std::vector<int> hit(len, 0);
                        for (int i = start; i < start + len; ++i) {
                            int x = std::min(nx - 1, (int)(u[(size_t)i * kDims + d] * nx));
                            int y = std::min(ny - 1, (int)(u[(size_t)i * kDims + d + 1] * ny));
                            ++hit[x * ny + y];
                        }
                        for (int h : hit) ASSERT_EQ(h, 1) << "pair " << d << " run " << start << "+" << len << " a " << a;
                    }
                }
            }
        }
    }
}

// Across pixels (sample 5 of pixels 0..n-1) every number is uniform (chi-square
// over 64 bins, p > 1e-4), and numbers of different pairs, of the same pair under
// two seeds, and of neighbouring pixels are uncorrelated (|r| < 5 / sqrt(n)).
TEST(Sampler, SobolIsUniformAndIndependentAcrossPixelsAndSeeds) {
    const int n = 1 << 16;
    auto a = numbers(1, 5, false, SAMPLER_SOBOL, n), b = numbers(2, 5, false, SAMPLER_SOBOL, n);
    auto corr = [&](const std::vector<float>& x, int dx, const std::vector<float>& y, int dy, int shift) {
        double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
        int m = n - shift;
        for (int i = 0; i < m; ++i) {
            double p = x[(size_t)i * kDims + dx], q = y[(size_t)(i + shift) * kDims + dy];
            sx += p; sy += q; sxx += p * p; syy += q * q; sxy += p * q;
        }
        double cov = sxy / m - sx / m * sy / m;
        return cov / std::sqrt((sxx / m - sx * sx / m / m) * (syy / m - sy * sy / m / m));
    };
    const double bound = 5.0 / std::sqrt((double)n);
    for (int d = 0; d < kDims; ++d) {
        std::vector<double> bins(64, 0);
        for (int i = 0; i < n; ++i) bins[std::min(63, (int)(a[(size_t)i * kDims + d] * 64))] += 1;
        double chi2 = 0, e = n / 64.0;
        for (double o : bins) chi2 += (o - e) * (o - e) / e;
        EXPECT_GT(mlt_test::chi2_pvalue(chi2, 63), 1e-4) << "dim " << d << " chi2 " << chi2;
        EXPECT_LT(std::fabs(corr(a, d, b, d, 0)), bound) << "dim " << d << ": seeds 1 and 2";
        EXPECT_LT(std::fabs(corr(a, d, a, d, 1)), bound) << "dim " << d << ": neighbouring pixels";
        for (int e2 = d + 1; e2 < kDims; ++e2) {
            bool same_pair = pair_start(d) && e2 == d + 1;
            if (!same_pair) EXPECT_LT(std::fabs(corr(a, d, a, e2, 0)), bound) << "dims " << d << ", " << e2;
        }
    }
}

// The independent mode is the Philox stream pt used before (unchanged numbers),
// and the Sobol' mode's single numbers are that stream's too.
TEST(Sampler, IndependentModeIsThePhiloxStream) {
    auto u = numbers(9, 12, true, SAMPLER_PT, 8), q = numbers(9, 12, true, SAMPLER_SOBOL, 8);
    for (int i = 0; i < 8; ++i)
        for (int d = 0; d < kDims; ++d) {
            bool single = !pair_start(d) && !(d > 0 && pair_start(d - 1));
            if (single) ASSERT_EQ(q[(size_t)i * kDims + d], u[(size_t)i * kDims + d]) << "sample " << i << " dim " << d;
            Rand4 r = rng4(9, 0, 12, (uint)i, (uint)(d >> 2), RNG_PT);
            uint lane = (d & 3) == 0 ? r.x : (d & 3) == 1 ? r.y : (d & 3) == 2 ? r.z : r.w;
            ASSERT_EQ(u[(size_t)i * kDims + d], uint_to_unit(lane)) << "sample " << i << " dim " << d;
        }
}

}  // namespace

namespace {

// pt on the Cornell box (48x48, depth 8 as tests/data's reference): four seeds
// of 16 spp each under both samplers. The Sobol' images' spread across seeds
// is well under the independent ones' (measured 0.10x: 82.6 against 827.5;
// the bound is 0.7x), and both means agree with the reference's
// within 1% (4 x 16 x 48^2 samples: ~0.2% noise).
TEST(Sampler, SobolLowersPtVarianceOnTheCornellBox) {
    auto ls = mlt_test::load(mlt_test::scene_path("cornell.gltf"), 48, 48);
    int w = 0, h = 0;
    auto ref = read_image(std::string(MLT_SOURCE_DIR) + "/tests/data/ref_cornell_48.exr", &w, &h);
    ASSERT_EQ(w, 48);
    double spread[2] = {0, 0};
    for (int mode = 0; mode < 2; ++mode) {
        RenderSettings st;
        st.max_depth = 8;
        st.spp = 16;
        st.sampler = mode ? "sobol" : "independent";
        std::vector<std::vector<float>> runs;
        for (unsigned seed = 1; seed <= 4; ++seed) {
            st.seed = seed;
            runs.push_back(mlt_test::render_image(ls, st));
        }
        std::vector<float> mean(runs[0].size(), 0.0f);
        for (auto& r : runs)
            for (size_t i = 0; i < r.size(); ++i) mean[i] += r[i] / 4.0f;
        for (auto& r : runs)
            for (size_t i = 0; i < r.size(); ++i) spread[mode] += (r[i] - mean[i]) * (r[i] - mean[i]);
        double m = mlt_test::mean_luminance(mean), mr = mlt_test::mean_luminance(ref);
        std::printf("%s: mean %.5f (reference %.5f), spread %.4g\n", st.sampler.c_str(), m, mr, spread[mode]);
        EXPECT_NEAR(m / mr, 1.0, 0.01) << st.sampler;
    }
    EXPECT_LT(spread[1], 0.7 * spread[0]) << "Sobol' against independent numbers";
}

}  // namespace
