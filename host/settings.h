// settings.h: plain settings structs with defaults; parsed in cli.cpp only.
#pragma once
#include <cstdint>
#include <string>

namespace mlt {

struct RenderSettings {
    std::string scene;                 // glTF path
    std::string output = "out.png";
    std::string integrator = "pt";     // pt | pssmlt | pmc
    std::string devices = "0";         // indices or "all"
    std::string filter = "box";        // box | gaussian
    std::string camera;                // glTF camera or node name
    std::string stats_json;            // write statistics here
    std::string features;              // "" (from the scene) or "generic"
    int spp = 0;                       // samples per pixel (0: time or default)
    double time_limit = 0;             // seconds (0: none)
    int max_depth = 64;                // bounces (docs/design.md: the door needs 32+)
    int rr_depth = 3;                  // Russian roulette from this bounce on
    uint32_t seed = 1;
    int width = 0, height = 0;
    bool progress = true;
    std::string reference;             // image to log the error against
    double log_every = 1.0;            // seconds between error-log rows
    std::string log_csv;               // error-log CSV file
    int reference_parts = 2;           // mlt reference: independent parts
    std::string variance_out;          // mlt reference: per-pixel variance image

    // Markov chains (pssmlt, pmc). Defaults from the literature: large-step
    // probability 0.3 and small steps 1/1024..1/64 (Kelemen et al. 2002);
    // ERPT chains of ~100 mutations in Cline et al. 2005; 32 here, with 8 seed
    // paths per chain, so a fifth of the work draws new seeds (the image mean
    // converges like a path tracer's over the seeds).
    int chains = 0;                    // population size (0: from the device)
    int bootstrap = 0;                 // bootstrap samples (0: 4 per chain, at least 2^16)
    double large_step = 0.3;           // PSSMLT large-step probability; PMC initial weight
    std::string small_steps = "1/1024,1/128,1/16";  // Gaussian small-step standard deviations
    int chain_length = 32;             // PMC: mutations per chain (L)
    int seeds_per_chain = 8;           // PMC: seed paths per generation = this x population
    double energy_quantum = 0;         // PMC: e_d (0: chosen so the population fills the device)
    double weight_floor = 0.02;        // PMC: least weight of any mutation kind
    double adapt_rate = 0.5;           // PMC: blend of old and new weights per generation
    double jump_cap = 16;              // PMC: image-plane jump (pixels) credited at most
};

}  // namespace mlt
