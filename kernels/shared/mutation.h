/* mutation.h: the Markov-chain arithmetic shared by kernels and host tests.
 * Kelemen et al. 2002, "A Simple and Robust Mutation Strategy for the
 * Metropolis Light Transport Algorithm", section 4: each coordinate moves by
 * +-hi*exp(-log(hi/lo)*xi), wrapped onto [0,1); the move is symmetric, so the
 * Metropolis-Hastings acceptance is min(1, F(u')/F(u)). */
#ifndef MLT_MUTATION_H
#define MLT_MUTATION_H
#include "compat.h"
#include "types.h"
MLT_BEGIN

/* Perturbs v in [0,1) with the Kelemen kernel; xi_sign, xi_size uniform in [0,1).
 * The result is in [0,1): never 1.0, even when v + delta rounds up to it. */
MLT_FN float kelemen_perturb(float v, float lo, float hi, float xi_sign, float xi_size) {
    float delta = hi * exp(-log(hi / lo) * xi_size);
    float w = xi_sign < 0.5f ? v + delta : v - delta;
    if (w >= 1.0f) w -= 1.0f;
    if (w < 0.0f) w += 1.0f;
    return w < 1.0f ? w : 0.0f;
}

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

/* Wrapped film-plane distance in pixels between two film positions. */
MLT_FN float film_jump2(float ax, float ay, float bx, float by) {
    float dx = ax - bx, dy = ay - by;
    return dx * dx + dy * dy;
}

MLT_END
#endif
