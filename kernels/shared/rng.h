/* rng.h: counter-based random numbers, shared by host and device.
 * Philox4x32-10 (Salmon, Moraes, Dror, Shaw 2011, "Parallel random numbers: as
 * easy as 1, 2, 3"): a keyed bijection of a 128-bit counter, so a number is a
 * pure function of (key, counter). Nothing is stored between draws and no two
 * counters share a stream: every chain, sample, device and generation names
 * its own numbers, and a step's numbers depend on the step, not on how many
 * were drawn before it.
 *
 * Counter layout used by the renderer: (a, b, dim, stream)
 *   stream RNG_PT:    a = pixel,        b = sample index       (path tracer)
 *   stream RNG_SEED:  a = seed sample,  b = generation         (bootstrap, PMC seeds)
 *   stream RNG_CHAIN: a = chain slot,   b = chain iteration    (mutations, acceptance)
 *   stream RNG_SOBOL: a = pixel,        b = 0, dim = pair      (scramble seeds of the Sobol sampler)
 * and key = (render seed, device salt). Each call gives four 32-bit lanes. */
#ifndef MLT_RNG_H
#define MLT_RNG_H
#include "compat.h"
MLT_BEGIN

#define RNG_PT 0x50540000u
#define RNG_SEED 0x53454544u
#define RNG_CHAIN 0x4348414eu
#define RNG_SOBOL 0x534f424cu  /* a = pixel, b = 0, dim = the pair: scramble seeds (integrators/sampler.h) */
/* Dimensions of a chain step outside the primary sample vector. */
#define DIM_KIND 0xfffffff0u
#define DIM_ACCEPT 0xfffffff1u

typedef struct {
    uint x, y, z, w;
} Rand4;

MLT_FN Rand4 philox4x32_10(uint c0, uint c1, uint c2, uint c3, uint k0, uint k1) {
    for (int r = 0; r < 10; ++r) {
        ulong p0 = (ulong)0xD2511F53u * c0, p1 = (ulong)0xCD9E8D57u * c2;
        uint lo0 = (uint)p0, hi0 = (uint)(p0 >> 32);
        uint lo1 = (uint)p1, hi1 = (uint)(p1 >> 32);
        uint n0 = hi1 ^ c1 ^ k0, n2 = hi0 ^ c3 ^ k1;
        c0 = n0; c1 = lo1; c2 = n2; c3 = lo0;
        k0 += 0x9E3779B9u;
        k1 += 0xBB67AE85u;
    }
    Rand4 out;
    out.x = c0; out.y = c1; out.z = c2; out.w = c3;
    return out;
}

/* 24 random bits to a float in [0,1): never returns 1.0. */
MLT_FN float uint_to_unit(uint x) { return (float)(x >> 8) * (1.0f / 16777216.0f); }

/* The four lanes of counter (a, b, dim, stream) under key (k0, k1). */
MLT_FN Rand4 rng4(uint k0, uint k1, uint a, uint b, uint dim, uint stream) {
    return philox4x32_10(a, b, dim, stream, k0, k1);
}
MLT_FN float rng_u01(uint k0, uint k1, uint a, uint b, uint dim, uint stream) {
    return uint_to_unit(rng4(k0, k1, a, b, dim, stream).x);
}

/* Standard normal from two lanes (Box-Muller); the radius uses 1 - u in (0, 1]. */
MLT_FN float gaussian_from(uint a, uint b) {
    float u1 = 1.0f - uint_to_unit(a), u2 = uint_to_unit(b);
    return sqrt(-2.0f * log(u1)) * cos(6.28318530717958647692f * u2);
}

MLT_END
#endif
