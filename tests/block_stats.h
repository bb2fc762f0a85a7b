// block_stats.h: images judged block by block against an answer, for the
// convergence tests (integrators_test.cpp against the committed references,
// closed_form_test.cpp against closed forms).
//
// K independent renders give each block's mean and the spread of that mean;
// t_b = (mean_b - answer_b) / se_b. Two statistics over the blocks: the sum of
// t_b^2 (a bias spread over a region) and the largest |t_b| (one wrong block).
// Their null distributions come from simulated Student-t draws with K - 1
// degrees of freedom (the blocks' spreads are estimated from K runs), so a
// tolerance is a p-value. The simulated tables are built once per (degrees
// of freedom, block count) in a process.
#pragma once
#include <vector>

namespace mlt_test {

// Mean luminance of each block x block cell of a w x h RGB image.
std::vector<double> block_means(const std::vector<float>& rgb, int w, int h, int block);

// Per block: the mean over runs and the variance of one run about it (K - 1 in the denominator).
struct BlockRuns {
    int runs = 0;
    std::vector<double> mean, var;
};
// images: K runs' per-block values (block_means, or any per-block statistic).
BlockRuns block_runs(const std::vector<std::vector<double>>& images);

// p-values of sum t^2 and max |t| over t (Student-t, dof degrees of freedom, under the null).
struct BlockVerdict {
    double sum_t2 = 0, max_t = 0, p_sum = 1, p_max = 1;
    int blocks = 0;
};
BlockVerdict judge_t(const std::vector<double>& t, int dof);

}  // namespace mlt_test
