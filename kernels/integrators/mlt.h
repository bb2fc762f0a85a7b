/* mlt.h: Metropolis light transport over paths (Veach and Guibas 1997;
 * Veach 1997 ch. 11): a chain's state is the whole path y1 .. yK (yK on a
 * light or at infinity, y0 the pinhole; at most max depth + 1 vertices), mutated by the
 * bidirectional mutation and the lens, caustic and multi-chain perturbations.
 *
 * Measure and contribution. The film point u replaces y1 (as in lens.h:
 * pt's camera weight is 1 per unit film area), so with s_i = f_s(i)
 * |ns.wl| / |ng.wl| (Veach's shading-normal form: the shading cosine where
 * the BSDF scatters, the geometric one where a segment lands) and
 * e(i, i+1) = |ng_i.w| |ng_{i+1}.w| / d^2 (1 for a point light's cosine),
 *   f(y) = prod_{i<K} s_i e(i, i+1) * Le(yK -> yK-1),
 * a vertex that scatters by a delta lobe contributing its throughput rho
 * instead (its delta collapses the next vertex's area integral).
 *
 * Bidirectional mutation (Veach §11.4.1). Positions 0 .. K+1 (K+1: the open
 * light end). Delete the vertices strictly between l and m (ne = m - l
 * edges, 1 <= ne <= MV_NE_MAX, l < K, the place uniform), add na vertices
 * (two-tailed geometric about the number deleted), j of them sampled from
 * y_l toward the light and na - j from y_m toward the camera (j uniform on
 * [0, na]), and connect the two ends: m = K+1 samples a new light point (or,
 * j = na, the camera side must hit an emitter); l = 0 with j >= 1 a new film
 * point (uniform over the film), with j = 0 the camera sees the new y1
 * wherever it lands (light tracing). The density of the new path is
 * T = P_d P_a sum_j P_s(j) p_j, summed over every split that could have built
 * it. The weight of split j, C_j = f / p_j, is what a bidirectional
 * estimator of that split computes (camera-side steps f |ns.wl| / pdf,
 * light-side steps the adjoint f |ns.wl||ng.wc| / (|ng.wl| pdf_rev), delta
 * steps rho over the lobe probability, the connection s e s, the camera's
 * du/dA for j = 0), exact for delta lobes too, so
 *   f(y) / T(x -> y) = R(y) / (P_d P_a),  R = 1 / sum_j P_s(j) / lum C_j,
 * and the acceptance is min(1, R(y) P_d(y) P_a(y) / (R(x) P_d(x) P_a(x)))
 * in luminance, the reverse factors from y's deletion of the new vertices.
 * Factors of kept vertices are common to x and y (only their products'
 * colours matter, for the luminance).
 *
 * Lens perturbation: as lens.h on the full state (film offset 1/r,
 * y1 .. ym retraced with the same delta lobes, y_{m+1} reconnected to the
 * kept y_{m+2}); symmetric, acceptance min(1, F(y)/F(x)). Caustic
 * perturbation of E D S+ L paths: the light's direction turned by a 1/theta
 * angle, the chain retraced, the camera's view of where it lands;
 * acceptance from the light-tracing weights (lens.h). The mixture picks a
 * perturbation with probability `share` when one can move x (no path suits
 * both), else the bidirectional mutation (the selection probability enters
 * its acceptance as (1 - p_sel(y)) / (1 - p_sel(x))). Multi-chain
 * perturbation of E S* D S+ X paths: a lens perturbation to D, the direction
 * leaving D turned likewise and traced through the next delta chain to X,
 * reconnected to the vertex after it; symmetric in (film point, direction
 * at D, the rest), acceptance from f in those coordinates (mv_mchain_value).
 *
 * Seeds (mv_seed): a BDPT sample of one path length per candidate: every
 * split of one camera and one light walk, balance heuristic over the splits,
 * one path kept by its share, energy the sum of the shares.
 *
 * Files: mlt_path.h (the state, f, R, new vertices, which perturbation can
 * move a path), mlt_bidir.h, mlt_perturb.h (lens, caustic, multi-chain),
 * mlt_seed.h; the manifold perturbation is mlt_manifold.h. */
#ifndef MLT_MLT_H
#define MLT_MLT_H
#include "mlt_path.h"
#include "mlt_bidir.h"
#include "mlt_perturb.h"
#include "mlt_seed.h"
#endif
