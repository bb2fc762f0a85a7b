#include "block_stats.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <utility>

namespace mlt_test {

std::vector<double> block_means(const std::vector<float>& rgb, int w, int h, int block) {
    int cw = w / block, ch = h / block;
    double n = (double)block * block;
    std::vector<double> out((size_t)cw * ch, 0.0);
    for (int y = 0; y < ch * block; ++y)
        for (int x = 0; x < cw * block; ++x) {
            const float* p = &rgb[3 * ((size_t)y * w + x)];
            out[(size_t)(y / block) * cw + x / block] += (0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]) / n;
        }
    return out;
}

BlockRuns block_runs(const std::vector<std::vector<double>>& images) {
    BlockRuns r;
    r.runs = (int)images.size();
    size_t n = images.empty() ? 0 : images[0].size();
    r.mean.assign(n, 0.0);
    r.var.assign(n, 0.0);
    for (size_t c = 0; c < n; ++c) {
        for (const auto& im : images) r.mean[c] += im[c] / r.runs;
        for (const auto& im : images) r.var[c] += (im[c] - r.mean[c]) * (im[c] - r.mean[c]) / (r.runs - 1);
    }
    return r;
}

namespace {

// Sorted simulated sums of t^2 and maxima of |t| over `blocks` Student-t draws.
struct NullTable {
    std::vector<double> sum, max;
};

const NullTable& null_table(int dof, int blocks) {
    static std::map<std::pair<int, int>, NullTable> tables;
    auto key = std::make_pair(dof, blocks);
    auto it = tables.find(key);
    if (it != tables.end()) return it->second;
    const int sims = 200000;
    NullTable t;
    t.sum.resize(sims);
    t.max.resize(sims);
    std::mt19937 rng(12345);
    std::student_t_distribution<double> T(dof);
    for (int s = 0; s < sims; ++s) {
        double s2 = 0, mx = 0;
        for (int c = 0; c < blocks; ++c) {
            double z = T(rng);
            s2 += z * z;
            mx = std::max(mx, std::fabs(z));
        }
        t.sum[s] = s2;
        t.max[s] = mx;
    }
    std::sort(t.sum.begin(), t.sum.end());
    std::sort(t.max.begin(), t.max.end());
    return tables.emplace(key, std::move(t)).first->second;
}

// (simulations >= x, plus one) / (simulations, plus one).
double upper_p(const std::vector<double>& sorted, double x) {
    size_t ge = sorted.end() - std::lower_bound(sorted.begin(), sorted.end(), x);
    return (ge + 1.0) / (sorted.size() + 1.0);
}

}  // namespace

BlockVerdict judge_t(const std::vector<double>& t, int dof) {
    BlockVerdict v;
    v.blocks = (int)t.size();
    if (t.empty()) return v;
    for (double z : t) {
        v.sum_t2 += z * z;
        v.max_t = std::max(v.max_t, std::fabs(z));
    }
    const NullTable& nt = null_table(dof, v.blocks);
    v.p_sum = upper_p(nt.sum, v.sum_t2);
    v.p_max = upper_p(nt.max, v.max_t);
    return v;
}

}  // namespace mlt_test
