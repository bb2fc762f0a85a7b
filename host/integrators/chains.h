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
    unsigned var_units = 0;      // path coordinates: Gaussian variance in 2^-VAR_UNIT_BITS units (0: large step or film step)
    unsigned cam_var_units = 0;  // camera coordinates: the same
    double sigma() const;        // the path coordinates' standard deviation on [0,1)
    double cam_sigma() const;    // the camera coordinates'
};
// A small step: every coordinate moves by N(0, sigma^2) (rounded to whole variance units).
MutationKind small_step_kind(double sigma);
// A film step: the camera coordinates move by N(0, sigma^2), everything else stays.
MutationKind film_step_kind(double sigma, const std::string& label);

// The mixture: kind 0 is the large step, then the small-step sizes.
struct MutationMixture {
    std::vector<MutationKind> kinds;
    std::vector<double> weights;   // sum to 1
    float jump_cap = 16;           // pixels; caps the squared-jump statistic
    // The device's copy; the pipeline fills in its stride, film size and key.
    MutationParams params() const;
};
// Parses settings.small_steps (standard deviations "s,s,..."; each a number or
// 1/N) and settings.film_steps (film-step standard deviations in pixels of the
// image width); large step weight large_step, the other kinds share the rest
// equally. Throws InputError on a bad list.
MutationMixture default_mixture(const RenderSettings& st, int image_width);

// Host copy of one batch's per-kind statistics, in double.
struct KindTotals {
    double proposed = 0, accepted = 0, sum_accept = 0, sum_jump2 = 0, sum_jump = 0, sum_f = 0, zero_f = 0;
    void add(const KindStats& s);
    void add(const KindTotals& o);
};

// Random-number key of one device's chain population and seeds (rng.h): the
// render seed and a salt naming the device, so no two devices share numbers.
struct RngKey {
    unsigned k0 = 0, k1 = 0;
};
RngKey chain_rng_key(unsigned seed, int device_index);

class ChainPipeline {
public:
    // Builds the program and uploads the scene; dims from max_depth. The
    // population is set afterwards (set_population), so it can be sized from
    // what the bootstrap measured.
    ChainPipeline(Device& dev, const Scene& scene, const FlatBvh& bvh, const RenderSettings& st, RngKey key,
                  BuildStats* build);
    // Allocates n_chains chains (once).
    void set_population(int n_chains);
    static size_t bytes_per_chain(int dims);

    int chains() const { return n_; }
    // Work-group size of the chain kernels on this device.
    size_t work_group();
    int dims() const { return dims_; }

    // F of seed samples [first, first + n) of generation gen (film stratified);
    // with depth >= 0 (MMLT), of samples first .. first + n - 1 of that depth,
    // seed indices depth + depths() x k. Adds to rays().
    std::vector<float> bootstrap(unsigned gen, unsigned first, int n, int depth = -1);
    // Starts chain i at seed sample seed_index[i] of generation gen (i < n <= chains()).
    void seed(const std::vector<unsigned>& seed_index, unsigned gen);
    void set_mixture(const MutationMixture& m);
    // `steps` mutations of the first n chains in one launch (chain_steps),
    // splatting with `scale`.
    void run(int n, int steps, float scale);
    // One mutation of the first n chains through the four stage kernels
    // (mutate, evaluate, accept, splat: 2n records). With `times`, each stage
    // is timed by OpenCL profiling events (waits). Same numbers as run().
    void step(int n, float scale, double* times = nullptr);
    // Adds the device film into `film` (then zeroes it), and the even chains' part of it into `even`
    // when given (the error estimate's half), and returns the batch's per-kind statistics (then zeroes them).
    std::vector<KindTotals> flush(std::vector<double>& film, std::vector<double>* even = nullptr);
    unsigned long long rays() const { return rays_; }
    unsigned longest_rejection_run();
    size_t device_bytes() const { return bytes_; }
    // Host copies of the device state (tests).
    std::vector<ChainState> states();
    std::vector<float> values();   // the primary sample rows, dimension-major

    // MMLT (st.integrator == "mmlt"): the program is built with -DMMLT, rows
    // hold bidirectional samples (bd_dims), seed sample j has depth
    // j mod (max depth + 1), and chain i of depth d splats with weight[(i & 1) * depths + d].
    bool mmlt() const { return mmlt_; }
    int depths() const { return depths_; }
    void set_depth_weights(const std::vector<float>& w);
    // Adds the large steps' F sums and counts per depth since the last call (then zeroes them).
    void flush_depths(std::vector<double>& sum_f, std::vector<double>& count);

private:
    Device& dev_;
    GpuScene gs_;
    Program& prog_;
    int n_ = 0, dims_, width_, height_;
    size_t npix_;
    RngKey key_;
    size_t bytes_ = 0;
    unsigned long long rays_ = 0;
    Buffer u_, stamp_, bu_, bstamp_, states_, proposals_, records_, stats_, params_, film_, ray_count_, f_out_, seed_idx_;
    int f_out_cap_ = 0;
    bool mmlt_ = false;
    int depths_ = 0;
    Buffer depth_weight_, depth_f_, depth_n_;
    int num_kinds_ = 1;
    void read_rays();
    cl_uint bind_rows(cl_kernel k, cl_uint i);
};

}  // namespace mlt
