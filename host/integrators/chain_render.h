// chain_render.h: what the two chain integrators share: per-device threads,
// the host film merge, stop conditions and the statistics they report.
#pragma once
#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <sstream>
#include <mutex>
#include <string>
#include <vector>

#include "chains.h"
#include "render.h"

namespace mlt {

struct ChainRunShared {
    std::mutex mu;
    std::vector<double> film;              // summed device films
    // The error estimate's half-image (EstimateWatch): the film sums of the even chains (pssmlt, mmlt:
    // chains live the whole render, each device's film holds the even and the odd chains' apart) or of
    // every other generation (pmc, erpt, mlt: each generation is an independent unbiased image).
    std::vector<double> half;
    int half_population = 0;               // the even chains, all devices (pssmlt, mmlt)
    EstimateWatch watch;                   // run_on_devices ticks it; its target stops the render
    std::atomic<bool> target_met{false};
    std::vector<KindTotals> kinds;         // summed over the whole render
    std::vector<std::string> kind_names;
    unsigned long long mutations = 0, rays = 0;
    unsigned longest_run = 0;
    long long chains_total = 0;
    int bytes_per_chain = 0, population = 0;
    double build_seconds = 0;
    bool build_cached = true;
    RenderClock clock;                     // started by the first device ready to render
    unsigned long long budget = 0;         // path evaluations allowed (0: until time/interrupt)
    std::atomic<unsigned long long> spent{0};
    double progress = 0;
    std::vector<DeviceTally> tally;        // per device (run_on_devices sizes it)

    double elapsed() const;
    bool out_of_time(const RenderSettings& st) const;
    void merge_kinds(const std::vector<KindTotals>& k);
    // Builds device `di`'s pipeline (no population yet), records its build
    // time and starts the render clock.
    std::unique_ptr<ChainPipeline> open_pipeline(RenderContext& ctx, Device& dev, int di);
    // Allocates the population of a pipeline and records its size.
    void set_population(ChainPipeline& cp, int n);
    // Device di did `work` paths in a launch that began at `start` (plus any
    // injected slowness, which it sleeps here); returns the launch's seconds.
    double launched(int di, double work, std::chrono::steady_clock::time_point start);
    // At a device's end: adds its rays and its longest rejection run.
    void finish_device(ChainPipeline& cp);
    // The estimate's halves from `film` and `half` (for watch.halves): under mu, `weights` gives the full
    // image's scale and the weights of all the work and of the half's (false: no estimate yet); the half's
    // image is scaled by scale x n / n_half, and both images are made outside the lock.
    HalfImages halves(const Film& like, const std::function<bool(double& scale, double& n, double& n_half)>& weights);
    // The common part of the integrators' RenderStats.
    RenderStats stats(const std::string& integrator, const std::string& error) const;
};

// `want` rounded up to whole passes over the pixels (at least one), so seeds
// stratified over the pixels have a uniform film density.
int whole_passes(long long want, size_t npix);

// Runs body(device_index, device) on one thread per device; returns the first
// error. `image` (called under sh.mu) gives the current image for the error log.
std::string run_on_devices(RenderContext& ctx, ChainRunShared& sh, const std::function<void(int, Device&)>& body,
                           const std::function<std::vector<float>()>& image);

// JSON for per-kind totals ("kinds": [...]).
std::string kinds_json(const std::vector<std::string>& names, const std::vector<KindTotals>& k);
std::string kinds_summary(const std::vector<std::string>& names, const std::vector<KindTotals>& k);

// PMC mixture adaptation (exposed for tests).
std::vector<double> adapt_weights(const std::vector<double>& w, const std::vector<KindTotals>& k, double rate,
                                  double floor);

// pmc --pmc-paths: the next probability of a path generation from the families' relMSE x seconds per
// generation: a step of kPathWeightRate toward cost_primary^k / (cost_paths^k + cost_primary^k), k from 1 to
// 4 as `measured` (the generations of the family measured less) goes from 4 to 16, kept within
// [floor, 1 - floor] (--weight-floor) so both stay measured (pmc.cpp; exposed for tests). The probability
// stays at its start until each family has kMeasuredGenerations whole generations.
constexpr double kPathWeightRate = 0.5;
constexpr int kMeasuredGenerations = 4;
double next_path_weight(double w, double cost_paths, double cost_primary, double floor, int measured);

RenderStats render_pssmlt(RenderContext& ctx, Film& film);  // also --integrator mmlt
RenderStats render_pmc(RenderContext& ctx, Film& film);
RenderStats render_erpt(RenderContext& ctx, Film& film);  // path-space ERPT, lens perturbations (energy_chains.cpp)
RenderStats render_mlt(RenderContext& ctx, Film& film);   // Veach MLT: bidirectional mutation, lens perturbation (energy_chains.cpp)

}  // namespace mlt
