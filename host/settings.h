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
    int max_depth = 8;                 // bounces
    int rr_depth = 3;                  // Russian roulette from this bounce on
    uint32_t seed = 1;
    int width = 0, height = 0;
    bool progress = true;
};

}  // namespace mlt
