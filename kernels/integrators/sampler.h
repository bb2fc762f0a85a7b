/* sampler.h: where the path generator's primary sample numbers come from.
 * trace_path (path.h) reads dimension d through sampler_get and nothing else:
 *   SAMPLER_PT     independent numbers of (pixel, sample): the path tracer
 *                  (--sampler independent), and tests
 *   SAMPLER_SOBOL  (pixel, sample)'s scrambled Sobol' points: pt and bdpt by default
 *   SAMPLER_SEED   independent numbers of seed sample j of generation g, film
 *                  dimensions stratified over the pixels unless width is 0
 *                  (bootstrap, PMC seeds);
 *                  with rows set, each number is also stored as the chain's state
 *   SAMPLER_CHAIN  a Metropolis proposal drawn lazily (mutation.h): the chain's
 *                  row is updated in place and the old value kept for accept.cl
 *                  to restore on rejection */
#ifndef MLT_SAMPLER_H
#define MLT_SAMPLER_H
#include "shared/mutation.h"
#include "shared/rng.h"
#include "shared/sampling.h"
#include "shared/types.h"


/* A population's primary-sample rows, dimension-major: dimension d of chain i
 * is at d * stride + i. b* hold the values a pending proposal replaced. */
typedef struct {
    __global float* u;
    __global ulong* stamp;
    __global float* bu;
    __global ulong* bstamp;
} ChainRows;

typedef struct {
    int mode;
    uint k0, k1, a, b;          /* Philox key and the counter's first two words */
    int width, height;          /* SAMPLER_SEED: film stratification */
    ChainRows rows;             /* SAMPLER_CHAIN, or SAMPLER_SEED recording a chain start (rows.u != 0) */
    uint chain, stride;
    /* Lazy clocks (mutation.h), [0] path coordinates, [1] camera coordinates. */
    ulong clock[2], clock_new[2], large_clock[2];
    uint step_units[2];
    int large;
    int n_read;                 /* 1 + the highest dimension read */
    uint block;                 /* independent modes: dims 4 block .. 4 block + 3 are in `lanes` */
    Rand4 lanes;
    uint qmc_pair;              /* SAMPLER_SOBOL: the pair whose two numbers are in qmc_x, qmc_y */
    uint qmc_x, qmc_y;
} Sampler;

/* Independent number of dimension d: lane d mod 4 of the Philox call for
 * block d / 4, kept while the path reads the rest of the block. */
static inline float independent_u(Sampler* s, int dim, uint stream) {
    uint blk = (uint)dim >> 2;
    if (blk != s->block) {
        s->lanes = rng4(s->k0, s->k1, s->a, s->b, blk, stream);
        s->block = blk;
    }
    int lane = dim & 3;
    return uint_to_unit(lane == 0 ? s->lanes.x : lane == 1 ? s->lanes.y : lane == 2 ? s->lanes.z : s->lanes.w);
}

/* Owen-scrambled Sobol' points for pt and bdpt (SAMPLER_SOBOL), padded
 * (Burley 2020, "Practical Hash-based Owen Scrambling", JCGT 9(4)): the
 * film point and the first SOBOL_BOUNCES bounces' light and BSDF pairs
 * (numbers 1, 2 of every four after the camera's) are the first two Sobol'
 * dimensions, a (0,2) sequence, under a nested uniform scramble of their own,
 * each pair's sample index shuffled by its own scramble too (which keeps
 * every aligned power-of-two run of samples a stratified net and makes the
 * pairs independent of each other). The single numbers (light pick, lobe,
 * roulette) and deeper bounces, where stratification buys little, stay
 * independent (the Philox stream of SAMPLER_PT). Every number is uniform on
 * [0,1), so the estimator stays unbiased. */
#define SOBOL_BOUNCES 3
#define SOBOL_DIMS (CAMERA_DIMS + SOBOL_BOUNCES * PATH_DIMS)
static inline uint qmc_reverse_bits(uint x) {
    x = ((x >> 1) & 0x55555555u) | ((x & 0x55555555u) << 1);
    x = ((x >> 2) & 0x33333333u) | ((x & 0x33333333u) << 2);
    x = ((x >> 4) & 0x0f0f0f0fu) | ((x & 0x0f0f0f0fu) << 4);
    x = ((x >> 8) & 0x00ff00ffu) | ((x & 0x00ff00ffu) << 8);
    return (x >> 16) | (x << 16);
}
/* Laine and Karras' permutation (as improved by Burley 2020): bit k of the
 * result depends on bits k and below of x only. A nested uniform (Owen)
 * scramble of a binary fraction x is reverse(lk(reverse(x))): each digit
 * flipped by a hash of the digits above it. */
static inline uint qmc_lk_permute(uint x, uint seed) {
    x += seed;
    x ^= x * 0x6c50b47cu;
    x ^= x * 0xb82f1e52u;
    x ^= x * 0xc7afe638u;
    x ^= x * 0x8d22f6e6u;
    return x;
}
/* Sobol's second dimension of index i, bit-reversed. Its direction numbers
 * v_1 = 2^31, v_{j+1} = v_j ^ (v_j >> 1) read backwards are w_k = (1 + z)^k
 * over GF(2) (bit p is z^p), so bit p of the result is the parity of the
 * binomials C(k, p) over the index bits k, 1 iff p's bits are a subset of
 * k's (Lucas): a superset sum, five shift-and-mask steps instead of a loop
 * over the 32 bits a shuffled index has. */
static inline uint qmc_sobol1_reversed(uint i) {
    i ^= (i >> 1) & 0x55555555u;
    i ^= (i >> 2) & 0x33333333u;
    i ^= (i >> 4) & 0x0f0f0f0fu;
    i ^= (i >> 8) & 0x00ff00ffu;
    i ^= (i >> 16) & 0x0000ffffu;
    return i;
}
/* The scrambled pair (x, y) of sample b under the pair's keys k (one Philox
 * call of (key, pixel, pair): independent for every seed, device, pixel and
 * pair). With i the shuffled index, x = van der Corput(i) = reverse(i), so
 * its scramble reverse(lk(reverse(x))) is reverse(lk(i)); y's is
 * reverse(lk(reverse(sobol1(i)))). */
static inline void sobol_pair(Sampler* s, uint pair) {
    Rand4 k = rng4(s->k0, s->k1, s->a, 0u, pair, RNG_SOBOL);
    uint i = qmc_reverse_bits(qmc_lk_permute(qmc_reverse_bits(s->b), k.x));
    s->qmc_x = qmc_reverse_bits(qmc_lk_permute(i, k.y));
    s->qmc_y = qmc_reverse_bits(qmc_lk_permute(qmc_sobol1_reversed(i), k.z));
    s->qmc_pair = pair;
}
static inline float sobol_u(Sampler* s, int dim) {
    int pair, comp;
    if (dim < CAMERA_DIMS) { pair = dim & ~1; comp = dim & 1; }
    else {
        int r = dim & 3;  /* CAMERA_DIMS is a multiple of four */
        if (dim >= SOBOL_DIMS || r == 0 || r == 3) return independent_u(s, dim, RNG_PT);
        pair = dim - r + 1;
        comp = r - 1;
    }
    if ((uint)pair != s->qmc_pair) sobol_pair(s, (uint)pair);  /* the path reads a pair's numbers together */
    return uint_to_unit(comp ? s->qmc_y : s->qmc_x);
}

/* Seed/bootstrap sample j: film coordinates stratified over the pixels
 * (j mod W*H), every other dimension independent. Callers draw a whole
 * multiple of W*H samples, so every pixel gets the same number and the film
 * density stays uniform. */
static inline float seed_u(Sampler* s, int d) {
    float r = independent_u(s, d, RNG_SEED);
    if (s->width == 0) return r;  /* not stratified (MMLT: one depth of several per sample index) */
    uint pix = s->a % (uint)(s->width * s->height);
    if (d == 0) return ((float)(pix % (uint)s->width) + r) / (float)s->width * ONE_MINUS_EPS;
    if (d == 1) return ((float)(pix / (uint)s->width) + r) / (float)s->height * ONE_MINUS_EPS;
    return r;
}

static inline Sampler sampler_pt(uint k0, uint k1, uint pixel, uint sample) {
    Sampler s;
    s.mode = SAMPLER_PT;
    s.k0 = k0; s.k1 = k1; s.a = pixel; s.b = sample;
    s.rows.u = 0;
    s.n_read = 0;
    s.block = 0xffffffffu;
    s.qmc_pair = 0xffffffffu;
    return s;
}

/* Sample `sample` of a pixel for pt and bdpt: independent numbers
 * (SAMPLER_PT) or the pixel's scrambled Sobol' points (SAMPLER_SOBOL). */
static inline Sampler sampler_pixel(uint k0, uint k1, uint pixel, uint sample, int mode) {
    Sampler s = sampler_pt(k0, k1, pixel, sample);
    if (mode == SAMPLER_SOBOL) s.mode = SAMPLER_SOBOL;
    return s;
}

static inline Sampler sampler_seed(uint k0, uint k1, uint j, uint g, int w, int h) {
    Sampler s = sampler_pt(k0, k1, j, g);
    s.mode = SAMPLER_SEED;
    s.width = w; s.height = h;
    return s;
}

static inline float sampler_get(Sampler* s, int dim) {
    if (dim >= s->n_read) s->n_read = dim + 1;
    if (s->mode == SAMPLER_PT) return independent_u(s, dim, RNG_PT);
    if (s->mode == SAMPLER_SOBOL) return sobol_u(s, dim);
    if (s->mode == SAMPLER_SEED) {
        float v = seed_u(s, dim);
        if (s->rows.u) {
            size_t at = (size_t)dim * s->stride + s->chain;
            s->rows.u[at] = v;
            s->rows.stamp[at] = s->clock_new[dim < CAMERA_DIMS];
        }
        return v;
    }
    int c = dim < CAMERA_DIMS;
    size_t at = (size_t)dim * s->stride + s->chain;
    float v = s->rows.u[at];
    ulong st = s->rows.stamp[at];
    if (st > s->clock[c]) return v;  /* already drawn in this step */
    s->rows.bu[at] = v;
    s->rows.bstamp[at] = st;
    Rand4 r = rng4(s->k0, s->k1, s->chain, s->b, (uint)dim, RNG_CHAIN);
    float nv = lazy_propose(v, st, s->clock[c], s->large_clock[c], s->step_units[c], s->large, r);
    s->rows.u[at] = nv;
    s->rows.stamp[at] = s->clock_new[c];
    return nv;
}

/* A chain's lazy clocks: cam 0 for the path coordinates, 1 for the camera's. */
static inline ulong chain_clock(const ChainState* st, int cam) {
    return cam ? ((ulong)st->cam_hi << 32) | st->cam_lo : ((ulong)st->clock_hi << 32) | st->clock_lo;
}
static inline ulong chain_large_clock(const ChainState* st, int cam) {
    return cam ? ((ulong)st->cam_large_hi << 32) | st->cam_large_lo : ((ulong)st->large_hi << 32) | st->large_lo;
}
static inline void set_chain_clock(ChainState* st, int cam, ulong c) {
    if (cam) { st->cam_lo = (uint)c; st->cam_hi = (uint)(c >> 32); }
    else { st->clock_lo = (uint)c; st->clock_hi = (uint)(c >> 32); }
}
static inline void set_chain_large_clock(ChainState* st, int cam, ulong c) {
    if (cam) { st->cam_large_lo = (uint)c; st->cam_large_hi = (uint)(c >> 32); }
    else { st->large_lo = (uint)c; st->large_hi = (uint)(c >> 32); }
}
/* Seeding is an accepted large step of both clocks (seed.cl, and the tests'
 * seeding); returns the new clocks' values in c[0], c[1]. */
static inline void seed_chain_clocks(ChainState* st, ulong* c) {
    for (int k = 0; k < 2; ++k) {
        c[k] = chain_clock(st, k) + 1ul;
        set_chain_clock(st, k, c[k]);
        set_chain_large_clock(st, k, c[k]);
    }
}

/* The sampler of chain i's pending proposal (its kind set by mutate.cl). */
static inline Sampler sampler_chain(const __global MutationParams* p, const ChainState* st, ChainRows rows, uint chain) {
    Sampler s;
    s.mode = SAMPLER_CHAIN;
    s.k0 = p->key0; s.k1 = p->key1; s.a = chain; s.b = st->iter;
    s.rows = rows;
    s.chain = chain;
    s.stride = (uint)p->stride;
    s.large = st->kind == KIND_LARGE;
    s.step_units[0] = s.large ? 0u : p->var_units[st->kind];
    s.step_units[1] = s.large ? 0u : p->cam_var_units[st->kind];
    for (int c = 0; c < 2; ++c) {
        s.clock[c] = chain_clock(st, c);
        s.large_clock[c] = chain_large_clock(st, c);
        s.clock_new[c] = clock_after(s.clock[c], s.large, s.step_units[c]);
    }
    s.n_read = 0;
    return s;
}

#endif
