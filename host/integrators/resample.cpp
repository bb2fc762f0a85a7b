#include "resample.h"

#include <cmath>

namespace mlt {

// Systematic resampling (Kitagawa 1996) with quantum q: one uniform offset xi,
// item i is taken floor(W_i / q + xi) - floor(W_{i-1} / q + xi) times, W_i the
// running sum of the weights. For any weight that is E[count_i] = w_i / q
// exactly, and the total is floor(W / q + xi): fixed up to one.
static std::vector<unsigned> systematic(const double* w, const float* wf, size_t count, double quantum, double xi,
                                        size_t limit) {
    std::vector<unsigned> out;
    double acc = 0;
    long long taken = 0;
    for (size_t i = 0; i < count && out.size() < limit; ++i) {
        double x = w ? w[i] : (double)wf[i];
        if (!(x > 0)) continue;
        acc += x;
        long long upto = (long long)std::floor(acc / quantum + xi);
        for (; taken < upto && out.size() < limit; ++taken) out.push_back((unsigned)i);
    }
    return out;
}

std::vector<unsigned> resample_systematic(const std::vector<float>& f, int n, std::mt19937& rng) {
    double sum = 0;
    for (float x : f)
        if (x > 0) sum += x;
    if (!(sum > 0) || n <= 0) return {};
    std::uniform_real_distribution<double> U(0.0, 1.0);
    std::vector<unsigned> out = systematic(nullptr, f.data(), f.size(), sum / n, U(rng), (size_t)n);
    while ((int)out.size() < n) out.push_back(out.empty() ? 0u : out.back());  // rounding at the very end
    return out;
}

std::vector<unsigned> chains_from_energy(const std::vector<double>& energy, double e_d, std::mt19937& rng) {
    std::uniform_real_distribution<double> U(0.0, 1.0);
    return systematic(energy.data(), nullptr, energy.size(), e_d, U(rng), (size_t)-1);
}

}  // namespace mlt
