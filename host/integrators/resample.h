// resample.h: the host side of population Monte Carlo: choosing chain starts.
#pragma once
#include <cstdint>
#include <random>
#include <vector>

namespace mlt {

// Systematic (stratified) resampling: n indices into f drawn in proportion to
// f with one uniform offset, so index i is chosen floor(n f_i / sum) or one more
// times (Kitagawa 1996). Input order is kept, so seeds stratified over the image
// stay stratified. Returns empty if sum(f) == 0.
std::vector<unsigned> resample_systematic(const std::vector<float>& f, int n, std::mt19937& rng);

// Energy quanta (Cline et al. 2005, ERPT; Lai et al. 2007): seed i with energy
// e_i starts about e_i / e_d chains, E[count_i] = e_i / e_d exactly. One
// systematic offset xi serves all seeds (count_i = floor(E_i / e_d + xi) -
// floor(E_{i-1} / e_d + xi), E_i the running energy), so the total is
// floor(sum e / e_d + xi), not a sum of independent roundings that overshoots
// by ~sqrt(seeds). Returns the seed index once per chain, in seed order.
std::vector<unsigned> chains_from_energy(const std::vector<double>& energy, double e_d, std::mt19937& rng);

}  // namespace mlt
