// The counter-based generator (kernels/shared/rng.h): Random123's known
// answers, the device computing exactly what the host does, no shared windows
// between chain streams, independence of streams whose seeds differ in one
// bit, and uniformity.
#include <algorithm>
#include <cstdio>
#include <deque>
#include <vector>

#include "common.h"
#include "shared/rng.h"

using namespace mlt;

namespace {

TEST(Rng, PhiloxMatchesRandom123KnownAnswers) {
    // Random123 kat_vectors, philox4x32 with 10 rounds: (ctr, key) -> out.
    struct Kat { uint c[4], k[2], out[4]; };
    const Kat kats[] = {
        {{0, 0, 0, 0}, {0, 0}, {0x6627e8d5, 0xe169c58d, 0xbc57ac4c, 0x9b00dbd8}},
        {{~0u, ~0u, ~0u, ~0u}, {~0u, ~0u}, {0x408f276d, 0x41c83b0e, 0xa20bc7c6, 0x6d5451fd}},
        {{0x243f6a88, 0x85a308d3, 0x13198a2e, 0x03707344}, {0xa4093822, 0x299f31d0},
         {0xd16cfe09, 0x94fdcceb, 0x5001e420, 0x24126ea1}},
    };
    for (const Kat& k : kats) {
        Rand4 r = philox4x32_10(k.c[0], k.c[1], k.c[2], k.c[3], k.k[0], k.k[1]);
        EXPECT_EQ(r.x, k.out[0]);
        EXPECT_EQ(r.y, k.out[1]);
        EXPECT_EQ(r.z, k.out[2]);
        EXPECT_EQ(r.w, k.out[3]);
    }
}

TEST(Rng, DeviceComputesTheHostsNumbers) {
    Device& dev = mlt_test::device();
    Program& prog = dev.program("tests/mh_test.cl", "");
    const int n = 1 << 14;
    Buffer out = dev.alloc((size_t)n * 4 * sizeof(cl_uint), nullptr, "lanes");
    cl_kernel k = prog.kernel("rng_lanes");
    const uint k0 = 0xdeadbeef, k1 = 12345, b = 777, dim = 0xfffffff1u;
    set_arg(k, 0, (cl_uint)k0); set_arg(k, 1, (cl_uint)k1); set_arg(k, 2, (cl_uint)b); set_arg(k, 3, (cl_uint)dim);
    set_arg(k, 4, (cl_uint)RNG_CHAIN); set_arg(k, 5, out); set_arg(k, 6, (cl_int)n);
    dev.run(k, n);
    std::vector<cl_uint> d((size_t)n * 4);
    dev.read(out, d.data(), d.size() * sizeof(cl_uint));
    for (int i = 0; i < n; ++i) {
        Rand4 h = rng4(k0, k1, (uint)i, b, dim, RNG_CHAIN);
        ASSERT_EQ(d[4 * i], h.x) << i;
        ASSERT_EQ(d[4 * i + 1], h.y) << i;
        ASSERT_EQ(d[4 * i + 2], h.z) << i;
        ASSERT_EQ(d[4 * i + 3], h.w) << i;
    }
}

// Number k of chain c's stream, in the order a chain uses them: step k / 256,
// dimension (k / 4) mod 64, lane k mod 4 (rng.h's RNG_CHAIN counter).
uint chain_number(uint key0, uint key1, uint chain, uint k) {
    Rand4 r = rng4(key0, key1, chain, k >> 8, (k >> 2) & 63u, RNG_CHAIN);
    switch (k & 3u) {
        case 0: return r.x;
        case 1: return r.y;
        case 2: return r.z;
        default: return r.w;
    }
}

// Counts pairs of (stream, position) that start a shared window of W equal
// consecutive numbers, among `streams` streams of `len` numbers each, where
// fill(c, x) writes stream c. Equal windows have equal minima at the same
// offset, so every window's minimum (leftmost on ties) is a "minimizer"; only
// positions that are some window's minimizer (about 2/(W+1) of them) are
// indexed by value, and every value that occurs twice is checked by comparing
// the neighbourhoods of both positions directly (at(c, k): number k of stream c).
template <typename Fill, typename At>
size_t shared_windows(uint streams, uint len, uint W, Fill fill, At at, size_t* coincidences) {
    // (value << 32) | (stream << 17 | position): 15 + 17 bits of id.
    std::vector<unsigned long long> mins;
    mins.reserve((size_t)streams * len / 4);
    std::vector<uint> x(len), q(len);
    for (uint c = 0; c < streams; ++c) {
        fill(c, x.data());
        // q[head, tail): positions of non-decreasing values, the sliding window's minimum first
        size_t head = 0, tail = 0;
        uint last = ~0u;
        for (uint k = 0; k < len; ++k) {
            while (tail > head && x[q[tail - 1]] > x[k]) --tail;  // leftmost minimum kept on ties
            q[tail++] = k;
            if (q[head] + W <= k) ++head;
            if (k + 1 >= W && q[head] != last) {
                last = q[head];
                mins.push_back(((unsigned long long)x[last] << 32) | ((unsigned long long)c << 17) | last);
            }
        }
    }
    // Equal values side by side: an LSD radix sort on the value (the high 32 bits), two 16-bit passes
    // (the order within a value does not matter; std::sort took half of the test's 9 s).
    {
        std::vector<unsigned long long> tmp(mins.size());
        for (int shift = 32; shift < 64; shift += 16) {
            std::vector<size_t> count(65537, 0);
            for (unsigned long long m : mins) ++count[((m >> shift) & 0xffffu) + 1];
            for (size_t b = 1; b < count.size(); ++b) count[b] += count[b - 1];
            for (unsigned long long m : mins) tmp[count[(m >> shift) & 0xffffu]++] = m;
            mins.swap(tmp);
        }
    }
    size_t equal = 0, shared = 0;
    for (size_t i = 0; i < mins.size();) {
        size_t j = i + 1;
        while (j < mins.size() && (mins[j] >> 32) == (mins[i] >> 32)) ++j;
        for (size_t a = i; a < j; ++a)
            for (size_t b = a + 1; b < j; ++b) {
                ++equal;
                uint ca = (uint)(mins[a] >> 17) & 0x7fffu, cb = (uint)(mins[b] >> 17) & 0x7fffu;
                int pa = (int)(mins[a] & 0x1ffffu), pb = (int)(mins[b] & 0x1ffffu), run = 1;
                // The run of equal numbers through both positions at the same
                // offset, up to W - 1 each side: W or more is a shared window.
                for (int o = 1; o < (int)W && pa >= o && pb >= o && at(ca, pa - o) == at(cb, pb - o); ++o) ++run;
                for (int o = 1; o < (int)W && pa + o < (int)len && pb + o < (int)len && at(ca, pa + o) == at(cb, pb + o); ++o)
                    ++run;
                if (run >= (int)W) ++shared;
            }
        i = j;
    }
    *coincidences = equal;
    return shared;
}

// 10^4 chains' first 2.5 10^4 numbers (2.5 10^8 in all; a chain of 256
// mutations draws at most a few thousand in a generation) share no window of
// 8 consecutive numbers, at any offsets. The detector itself must find the
// overlaps of the generator this replaced: 32-bit xorshift streams (one cycle
// of 2^32 - 1 that every stream walks at its own offset) overlap by chance.
TEST(Rng, ChainStreamsShareNoEightNumberWindow) {
    const uint chains = 10000, len = 25000, W = 8;
    size_t coincidences = 0;
    size_t shared = shared_windows(chains, len, W, [](uint c, uint* x) {
        for (uint k = 0; k < len; k += 4) {  // one Philox call per four lanes
            Rand4 r = rng4(1, 0x6d6c7400u, c, k >> 8, (k >> 2) & 63u, RNG_CHAIN);
            x[k] = r.x; x[k + 1] = r.y; x[k + 2] = r.z; x[k + 3] = r.w;
        }
    }, [](uint c, int k) { return chain_number(1, 0x6d6c7400u, c, (uint)k); }, &coincidences);
    std::printf("Philox chain streams: %u x %u numbers, %zu equal minimizer values checked, %zu shared windows of %u\n",
                chains, len, coincidences, shared, W);
    EXPECT_EQ(shared, 0u);

    // Control: 1000 xorshift32 streams of 2.5 10^4 from seeds hashed per chain;
    // two streams overlap with probability about 5 10^4 / 2^32, so about 6
    // of the 5 10^5 pairs do, each sharing many windows.
    const uint cn = 1000, clen = len;
    std::vector<uint> xs((size_t)cn * clen);
    for (uint c = 0; c < cn; ++c) {
        uint s = rng4(c, 0, 0, 0, 0, 0).x | 1u;
        for (uint k = 0; k < clen; ++k) {
            s ^= s << 13; s ^= s >> 17; s ^= s << 5;
            xs[(size_t)c * clen + k] = s;
        }
    }
    size_t control = shared_windows(cn, clen, W, [&](uint c, uint* x) { std::copy_n(&xs[(size_t)c * clen], clen, x); },
                                    [&](uint c, int k) { return xs[(size_t)c * clen + k]; }, &coincidences);
    std::printf("control, xorshift32 streams: %zu shared windows of %u\n", control, W);
    EXPECT_GT(control, 0u) << "the detector finds overlapping streams";
}

// Streams whose seeds differ in one bit (render seed or chain id) are
// uncorrelated: Pearson correlation of 2^16 paired uniforms within 5 standard
// errors (5 / sqrt(n) = 0.0195) for each of the 64 bits, and a chi-square test
// of independence on an 8 x 8 joint histogram.
TEST(Rng, SeedsDifferingInOneBitAreUncorrelated) {
    const int n = 1 << 16;
    double worst_r = 0, worst_p = 1;
    for (int which = 0; which < 2; ++which)
        for (int bit = 0; bit < 32; ++bit) {
            uint seed = 0x2545f491u, chain = 0x1234u;
            uint seed2 = which == 0 ? seed ^ (1u << bit) : seed, chain2 = which == 1 ? chain ^ (1u << bit) : chain;
            double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
            std::vector<double> joint(64, 0);
            for (int k = 0; k < n; ++k) {
                double a = uint_to_unit(rng4(seed, 1, chain, (uint)k, 5, RNG_CHAIN).x);
                double b = uint_to_unit(rng4(seed2, 1, chain2, (uint)k, 5, RNG_CHAIN).x);
                sx += a; sy += b; sxx += a * a; syy += b * b; sxy += a * b;
                joint[(int)(a * 8) * 8 + (int)(b * 8)] += 1;
            }
            double cov = sxy / n - sx / n * sy / n;
            double r = cov / std::sqrt((sxx / n - sx / n * sx / n) * (syy / n - sy / n * sy / n));
            double chi2 = 0, e = n / 64.0;
            for (double o : joint) chi2 += (o - e) * (o - e) / e;
            double p = mlt_test::chi2_pvalue(chi2, 63);  // 64 cells of known probability
            worst_r = std::max(worst_r, std::fabs(r));
            worst_p = std::min(worst_p, p);
            EXPECT_LT(std::fabs(r), 5.0 / std::sqrt((double)n)) << (which ? "chain" : "seed") << " bit " << bit;
            EXPECT_GT(p, 1e-5) << (which ? "chain" : "seed") << " bit " << bit;
        }
    std::printf("one-bit seed changes: largest |correlation| %.4f, smallest independence p %.3g (64 pairs)\n", worst_r,
                worst_p);
}

// 2^22 numbers of one chain's stream fall uniformly into 1024 bins; none is 1.0.
TEST(Rng, UniformChiSquare) {
    const int n = 1 << 22, bins = 1024;
    std::vector<double> h(bins, 0);
    for (uint k = 0; k < (uint)n; ++k) {
        float u = uint_to_unit(chain_number(3, 4, 99, k));
        ASSERT_TRUE(u >= 0.0f && u < 1.0f);
        h[(int)(u * bins)] += 1;
    }
    double chi2 = 0, e = (double)n / bins;
    for (double o : h) chi2 += (o - e) * (o - e) / e;
    double p = mlt_test::chi2_pvalue(chi2, bins - 1);
    std::printf("uniformity: chi2 %.1f (%d dof), p %.3g\n", chi2, bins - 1, p);
    EXPECT_GT(p, 1e-4);
}

}  // namespace
