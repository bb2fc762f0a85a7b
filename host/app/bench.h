// bench.h: `mlt bench`: device throughput against Embree on the same rays,
// path samples/s, chain-pipeline stage times, program build times.
#pragma once
#include <string>
#include <vector>

namespace mlt {

struct BenchSettings {
    std::vector<std::string> scenes;   // default: the four test scenes
    std::string devices = "all";
    std::string json;                  // write results here
    int width = 256, height = 256;
    double seconds = 2.0;              // per throughput measurement
    int max_depth = 8;
    bool rays_only = false;            // only the traversal figures (rays/s against Embree)
};

int run_bench(const BenchSettings& b);

}  // namespace mlt
