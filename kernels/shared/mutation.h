/* mutation.h: the Markov-chain arithmetic shared by kernels and host tests.
 *
 * Primary-sample-space mutations (Kelemen et al. 2002) with lazily drawn
 * coordinates (pbrt-v3's MLTSampler; Mitsuba's PSSMLTSampler): a coordinate is
 * brought up to date only when the path reads it, so a step costs what the path
 * uses, not the maximum depth.
 *
 * Small steps are Gaussian on the torus: every coordinate moves by N(0, s^2)
 * and wraps onto [0,1). The wrapped normal is symmetric, T(u -> v) = T(v -> u),
 * so the acceptance is min(1, F(u')/F(u)). Gaussian steps compose exactly: n
 * pending steps of variances s_1^2..s_n^2 are one step of variance sum s_i^2.
 * A chain keeps a clock, the sum of the variances of its accepted small steps
 * (integer units of 2^-VAR_UNIT_BITS, so differences are exact) plus 1 per
 * accepted large step; a coordinate stores its value and the clock when it
 * was last written. Reading it in a small step of variance s^2 gives
 *   value + N(0, clock - stamp + s^2)            if stamp >= the last large step,
 *   a fresh uniform                               otherwise,
 * which is exactly what an eager chain that moved every coordinate at every
 * accepted step would propose; docs/pmc.md gives the argument. */
#ifndef MLT_MUTATION_H
#define MLT_MUTATION_H
#include "compat.h"
#include "rng.h"
#include "types.h"
MLT_BEGIN

#define VAR_UNIT_BITS 36
#define VAR_UNIT 1.4551915228366852e-11f /* 2^-36 */

/* x wrapped onto [0,1); never 1.0 (a value just below 0 wraps to 0). */
MLT_FN float wrap_unit(float x) {
    float w = x - floor(x);
    return w < 1.0f ? w : 0.0f;
}

/* The value one coordinate takes in this step's proposal.
 *   v, stamp     its stored value and the clock when it was written
 *   clock        the chain's clock now; large_clock: at its last accepted large step
 *   step_units   this step's variance (small steps; 2^-VAR_UNIT_BITS units)
 *   large        1 for a large step (every coordinate fresh)
 *   r            four fresh lanes of this (chain, step, dimension)
 * A coordinate written before the last large step was never drawn by it: its
 * value is an unobserved uniform, and a uniform moved by any independent walk
 * on the torus is uniform, so it is drawn fresh. A wrapped normal of variance
 * >= 1 is uniform to within 2 exp(-2 pi^2) = 5e-9 of its density, below float
 * resolution, so it is drawn fresh too. */
MLT_FN float lazy_propose(float v, ulong stamp, ulong clock, ulong large_clock, uint step_units, int large, Rand4 r) {
    if (large || stamp < large_clock) return uint_to_unit(r.x);
    float var = (float)(clock - stamp + (ulong)step_units) * VAR_UNIT;
    if (var >= 1.0f) return uint_to_unit(r.x);
    return wrap_unit(v + sqrt(var) * gaussian_from(r.y, r.z));
}

/* The clock after accepting a step of the given kind. */
MLT_FN ulong clock_after(ulong clock, int large, uint step_units) { return clock + (large ? 1ul : (ulong)step_units); }

/* Picks the mutation kind from the mixture's CDF. */
MLT_FN int select_kind(const float* cdf, int n, float xi) {
    for (int k = 0; k < n - 1; ++k)
        if (xi < cdf[k]) return k;
    return n - 1;
}

/* Metropolis-Hastings acceptance for symmetric proposals. A current state with
 * F = 0 accepts anything; a proposal with F' not finite or negative counts as 0. */
MLT_FN float mh_acceptance(float f_cur, float f_prop) {
    if (!(f_prop >= 0.0f) || !isfinite(f_prop)) f_prop = 0.0f;
    if (!(f_cur > 0.0f) || !isfinite(f_cur)) return 1.0f;
    return fmin(1.0f, f_prop / f_cur);
}

/* Squared image-plane distance in pixels between two film positions on the
 * torus of the film dimensions (a small step that wraps across an edge moves a
 * few pixels, not across the image). */
MLT_FN float film_jump2(float ax, float ay, float bx, float by, float w, float h) {
    float dx = fabs(ax - bx), dy = fabs(ay - by);
    dx = fmin(dx, w - dx);
    dy = fmin(dy, h - dy);
    return dx * dx + dy * dy;
}

MLT_END
#endif
