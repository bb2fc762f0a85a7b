// chains.h: a population of Markov chains on one device. Owns the chain
// buffers and enqueues the stages (seed, mutate, evaluate, accept, splat); the
// integrators (pssmlt.cpp, pmc.cpp) drive it from the host.
#pragma once
#include <string>
#include <vector>

#include "device.h"
#include "gpu_scene.h"
#include "settings.h"

namespace mlt {

struct MutationKind {
    std::string name;
    float lo = 0, hi = 0;   // Kelemen step range; unused for the large step
};

// The mixture: kind 0 is the large step, then the small-step sizes.
struct MutationMixture {
    std::vector<MutationKind> kinds;
    std::vector<double> weights;   // sum to 1
    float jump_cap = 16;           // pixels; caps the squared-jump statistic
    MutationParams params(int dims) const;
};
// Parses settings.small_steps ("lo:hi,lo:hi"); large step weight large_step,
// the small steps share the rest equally. Throws InputError on a bad list.
MutationMixture default_mixture(const RenderSettings& st);

// Host copy of one batch's per-kind statistics, in double.
struct KindTotals {
    double proposed = 0, accepted = 0, sum_accept = 0, sum_jump2 = 0, sum_jump = 0, sum_f = 0, zero_f = 0;
    void add(const KindStats& s);
    void add(const KindTotals& o);
};

class ChainPipeline {
public:
    // n_chains: population size; dims from max_depth.
    ChainPipeline(Device& dev, const Scene& scene, const FlatBvh& bvh, const RenderSettings& st, int n_chains,
                  BuildStats* build);
    static int default_chains(const DeviceInfo& d, int dims, size_t npix);
    static size_t bytes_per_chain(int dims);

    int chains() const { return n_; }
    int dims() const { return dims_; }

    // F of seed samples [first, first + n) (hashed with key, film stratified). Adds to rays().
    std::vector<float> bootstrap(unsigned key, unsigned first, int n);
    // Starts chain i at seed sample seed_index[i] (i < n <= chains()).
    void seed(const std::vector<unsigned>& seed_index, unsigned key, unsigned rng_seed);
    void set_mixture(const MutationMixture& m);
    // One mutation of the first n chains, splatting 2n records with `scale`.
    // With `times`, each stage is timed by OpenCL profiling events (waits).
    void step(int n, float scale, double* times = nullptr);
    // Adds the device film into `film` (then zeroes it) and returns the batch's
    // per-kind statistics (then zeroes them).
    std::vector<KindTotals> flush(std::vector<double>& film);
    unsigned long long rays() const { return rays_; }
    unsigned longest_rejection_run();
    size_t device_bytes() const { return bytes_; }

private:
    Device& dev_;
    GpuScene gs_;
    Program& prog_;
    int n_, dims_;
    size_t npix_;
    size_t bytes_ = 0;
    unsigned long long rays_ = 0;
    Buffer u_, u_prop_, states_, proposals_, records_, stats_, params_, film_, ray_count_, f_out_, seed_idx_;
    int f_out_cap_ = 0;
    int num_kinds_ = 1;
    void read_rays();
};

}  // namespace mlt
