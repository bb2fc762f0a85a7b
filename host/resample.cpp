#include "resample.h"

#include <cmath>

namespace mlt {

std::vector<unsigned> resample_systematic(const std::vector<float>& f, int n, std::mt19937& rng) {
    double sum = 0;
    for (float x : f) sum += x;
    std::vector<unsigned> out;
    if (!(sum > 0) || n <= 0) return out;
    out.reserve(n);
    std::uniform_real_distribution<double> U(0.0, 1.0);
    double step = sum / n, next = U(rng) * step, acc = 0;
    for (size_t i = 0; i < f.size() && (int)out.size() < n; ++i) {
        acc += f[i];
        while (next < acc && (int)out.size() < n) {
            out.push_back((unsigned)i);
            next += step;
        }
    }
    while ((int)out.size() < n) out.push_back(out.empty() ? 0u : out.back());  // rounding at the very end
    return out;
}

std::vector<unsigned> chains_from_energy(const std::vector<double>& energy, double e_d, std::mt19937& rng) {
    std::vector<unsigned> out;
    std::uniform_real_distribution<double> U(0.0, 1.0);
    for (size_t i = 0; i < energy.size(); ++i) {
        if (!(energy[i] > 0)) continue;
        double k = std::floor(energy[i] / e_d + U(rng));
        for (long c = 0; c < (long)k; ++c) out.push_back((unsigned)i);
    }
    return out;
}

}  // namespace mlt
