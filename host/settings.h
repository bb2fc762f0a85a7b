// settings.h: plain settings structs with defaults; parsed in cli.cpp only.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "display.h"
#include "environment.h"

namespace mlt {

struct RenderSettings {
    std::string scene;                 // glTF path
    std::vector<std::string> args;     // the render's arguments as run, the scene's path absolute (provenance.h)
    std::string output = "out.png";
    std::string integrator = "pt";     // pt | bdpt | pssmlt | mmlt | pmc
    std::string devices = "0";         // indices or "all"
    int threads = 0;                   // CPU devices: compute units to use (0: all)
    std::string filter = "box";        // box | gaussian
    std::string camera;                // glTF camera or node name
    std::string stats_json;            // write statistics here
    std::string features;              // "" (from the scene) or "generic"
    int spp = 0;                       // samples per pixel (0: time or default)
    double time_limit = 0;             // seconds (0: none)
    double target_error = 0;           // stop when the estimated relMSE reaches it (0: none; not mmlt --hybrid)
    int max_depth = 64;                // bounces (docs/design.md: the door needs 32+)
    int rr_depth = 3;                  // Russian roulette from this bounce on
    std::string sampler;               // pt, bdpt: "sobol" (default when empty) or "independent"
    int mnee = -1;                     // pt, bdpt: manifold next-event estimation (kernels/integrators/mnee.h):
                                       // 1 on, 0 off, -1 by integrator (measured: bdpt on, pt off; docs/manifold.md)
    bool mnee_for(const std::string& in) const { return mnee == 1 || (mnee < 0 && in == "bdpt"); }
    uint32_t seed = 1;
    int width = 0, height = 0;
    bool progress = true;
    std::string reference;             // image to log the error against
    double log_every = 1.0;            // seconds between error-log rows
    double save_every = 0;             // seconds between writes of the image so far to `output` (0: at the end only)
    std::string log_csv;               // error-log CSV file
    int reference_parts = 2;           // mlt reference: independent parts
    std::string variance_out;          // mlt reference: per-pixel variance image
    EnvSpec env;                       // --env, --env-color, --env-rotate, --env-intensity
    DisplayTransform display;          // --exposure, --tonemap (8-bit outputs only)

    // Markov chains (pssmlt, pmc). Measured defaults (docs/pmc.md, "Defaults"):
    // PSSMLT keeps Kelemen et al. 2002's large-step probability 0.3; both add
    // film steps of 2 and 8 pixels, which move the image point and keep the
    // path's local directions; PMC-ERPT runs few, long chains (256 mutations,
    // one per 256 seeds) with large steps at 0.1 and fixed weights.
    int chains = 0;                    // population size (0: population.h's rule)
    int bootstrap = 0;                 // bootstrap samples (0: 100 per chain, at least one pixel pass)
    double large_step = -1;            // PSSMLT large-step probability; PMC large-step weight (<0: 0.3 / 0.1)
    std::string small_steps;           // Gaussian small-step standard deviations ("": 1/1024,1/128,1/16 / 1/1024,1/128)
    std::string film_steps;            // film-step standard deviations in pixels ("": 2,8, each at most
                                       // an eighth of the image width; "none": no film steps)
    int chain_length = 0;              // pmc, erpt, mlt: mutations per chain (L; 0: pmc 256, erpt 64, mlt 256)
    int seeds_per_chain = 0;           // pmc, erpt, mlt: seed paths per generation per chain started (0: 256, 4, 16)
    int manifold = 0;                  // mlt (and pmc's mlt chains): the manifold perturbation for E S+ D S+ L paths
                                       // (1, in place of the multi-chain one), also for E D S+ L (2, in place of
                                       // the caustic one); 0 none
    double perturb_share = 0.5;        // mlt: probability of a perturbation (lens or caustic) for a path one can
                                       // move (the rest: bidirectional mutations; 1: perturbations alone)
    double energy_quantum = 0;         // PMC: e_d (0: total seed energy / chains per generation)
    double weight_floor = 0.02;        // PMC: least weight of any mutation kind
    std::string pmc_paths = "none";    // pmc: path-space chains beside the primary-sample ones: none | erpt | mlt
    double path_weight = -1;           // pmc --pmc-paths: probability of a path-chain generation (<0: adapted)
    double adapt_rate = 0;             // PMC: blend of old and new weights per generation (0: fixed weights)
    double jump_cap = 16;              // PMC: image-plane jump (pixels) credited at most
    bool depth_sort = true;            // MMLT: chains sorted by depth (a work-group walks one path length)
    double hybrid = 0;                 // MMLT: share of the time for bdpt on the paths without delta scattering,
                                       // the chains taking the rest (0: off; render.cpp render_hybrid)
    int path_class = 0;                // bdpt, mmlt: 0 all paths, 1 without delta scattering, 2 with (the hybrid's halves)

    bool is_pmc() const { return integrator == "pmc"; }
    double large_step_or_default() const { return large_step >= 0 ? large_step : (is_pmc() ? 0.1 : 0.3); }
    std::string small_steps_or_default() const {
        return !small_steps.empty() ? small_steps : (is_pmc() ? "1/1024,1/128" : "1/1024,1/128,1/16");
    }
};

}  // namespace mlt
