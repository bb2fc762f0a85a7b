// energy_chains.h: the energy-chain driver of path-space chains (energy_chains.cpp):
// erpt and mlt run on it alone, pmc runs its generations among those of its
// primary-sample chains (--pmc-paths, pmc.cpp). One generation: seeds, then chains started in
// proportion to the seeds' energies (docs/erpt.md, docs/mlt.md).
#pragma once
#include <random>
#include <string>
#include <vector>

#include "chain_render.h"
#include "gpu_scene.h"

namespace mlt {

// A perturbation's three sizes as D-kernels (kernels/integrators/lens.h): the
// lens offset's outer radius or the caustic angle's bound. Weights adapted per
// generation by pmc's rule when --adapt-rate > 0 (Lai et al. 2007), else the
// middle size alone; counters at `at` in the chain kernels' stats.
struct SizeFamily {
    const char* name;
    int at;
    std::vector<double> start;
    KindTotals total[3];
    std::vector<std::vector<double>> history;  // the first device's weights per generation

    SizeFamily(const char* n, int a, bool adapt);
    static cl_float4 cdf(const std::vector<double>& w);
    // One generation's counters: next weights (w unchanged unless adapting).
    void update(const cl_uint* cs, unsigned L, bool record, const RenderSettings& st, std::vector<double>& w);
    void json(std::ostream& o, const double sizes[3]) const;
    std::string text(const char* what) const;
};

// What differs between the integrators on this driver.
// Mutation kinds the energy-chain kernels count at most (mlt: bidirectional, lens, caustic, multi-chain, manifold).
constexpr int kMaxEnergyKinds = 5;

struct EnergyChains {
    const char* name;
    const char* program;
    const char* seed_kernel;
    const char* chain_kernel;
    unsigned default_length;
    size_t default_spc;
    bool replay;             // mlt: seeds give energies only; chains replay them into slots of their own
    size_t state_bytes;      // per pixel (erpt) or per chain (mlt: its path slot and scratch)
    size_t seed_bytes;       // mlt: a seed candidate's scratch (its walks), 0 for erpt
    const char* kinds[kMaxEnergyKinds];  // the mutation kinds of the stats (their first words name them in the JSON; null: none)
};
EnergyChains erpt_chains_config();
EnergyChains mlt_chains_config(const RenderContext& ctx);

// mlt's buffers per work item in LightVertex (128 bytes), as the kernels lay
// them out (kernels/integrators/mlt_path.h mv_slot, mv_ratio_lv, mv_chain_lv,
// mv_seed_lv): a path slot (header + max depth + 1 vertices), mv_ratio's
// factors, a chain (slot, the seed's light walk, the factors) and a seed
// candidate (two walks, the factors).
struct MltLayout {
    size_t slot, ratio, chain, seed;
};
MltLayout mlt_layout(int max_depth);

// What one generation on one device gave.
struct EnergyGeneration {
    std::vector<float> film;     // its deposits: an unbiased image
    cl_uint cs[40] = {0};        // the chain kernels' counters (kind k's accepted, proposed, jump at
                                 // {0,5,8,11,32}, {1,6,9,12,33}, {3,7,10,13,34}; [2] unevaluable; [4] longest
                                 // run; lens sizes from 14, angle sizes from 23; mlt's manifold walks and
                                 // their Newton steps at 35, 36, the walks that converged at 37)
    size_t chains = 0;
    unsigned long long proposed = 0;
    cl_uint rays = 0;
    double energy = 0;           // the seeds' total energy
    double ed = 0;               // the energy each chain deposits
};

// One device's kernels, seed energies and chain slots.
class EnergyChainDevice {
public:
    EnergyChainDevice(RenderContext& ctx, Device& dev, int di, const EnergyChains& cfg, BuildStats* build);
    unsigned chain_length() const { return L_; }
    // Generation g: one seed per pixel, then the chains (their film is an unbiased image).
    void run(unsigned long long g, const std::vector<double>& lens_w, const std::vector<double>& angle_w,
             EnergyGeneration& out);

private:
    Device& dev_;
    const EnergyChains cfg_;
    const RenderSettings& st_;
    size_t npix_, spc_, starts_cap_, seeds_cap_, seed_batch_ = 0, chain_batch_ = 0;
    unsigned L_;
    GpuScene gs_;
    cl_kernel ks_, kc_;
    Buffer film_, energy_, rays_, stats_, starts_, seeds_, seed_info_, seed_scratch_;
    cl_uint chain_seed_, seed_seed_;
    std::mt19937 rng_;
    std::vector<float> e_;
    std::vector<double> ed_in_;
};

// Totals over a render, all devices (callers hold the render's lock).
struct EnergyChainTotals {
    const EnergyChains cfg;
    int nkinds = 0;
    struct Kind {
        double proposed = 0, accepted = 0, jump = 0;
        double acceptance() const { return proposed > 0 ? accepted / proposed : 0.0; }
        double mean_jump() const { return accepted > 0 ? jump / accepted : 0.0; }  // pixels, of the accepted moves
    } kinds[kMaxEnergyKinds];
    unsigned long long immobile = 0;
    double manifold_walks = 0, manifold_steps = 0, manifold_converged = 0;
    std::vector<long long> chains_history;  // the first device's
    SizeFamily lens_f, angle_f;
    double generations = 0;

    EnergyChainTotals(const EnergyChains& c, const RenderSettings& st);
    // Adds a generation and adapts the device's size weights (recorded if `first_device`).
    void add(const EnergyGeneration& g, unsigned L, bool first_device, const RenderSettings& st,
             std::vector<double>& lens_w, std::vector<double>& angle_w);
    // The "kinds" array and the per-size tables (JSON members, no trailing comma) and a text summary.
    std::string json(const Scene& scene) const;
    std::string text() const;
};

}  // namespace mlt
