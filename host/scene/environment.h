// environment.h: the environment light of a scene (kernels/shared/env.h has
// its mapping, sampling and pdf; docs/design.md "Environment light").
#pragma once
#include <string>
#include <vector>

#include "scene.h"
#include "shared/env.h"

namespace mlt {

struct EnvSpec {
    std::string file;                  // equirectangular map (.exr, .hdr, anything OIIO reads), linear RGB
    float color[3] = {1, 1, 1};        // uniform radiance (when no file), or a tint of the map
    bool has_color = false;
    double rotate_deg = 0;             // about +Y
    float intensity = 1;               // scale of the map or colour
    bool any() const { return !file.empty() || has_color; }
};

// Texels followed by the sampling distribution, laid out as env.h reads it;
// *mean_luminance is the map's mean over the sphere. Empty if the map is black.
std::vector<float> env_distribution(const std::vector<float>& rgb, int w, int h, double* mean_luminance);

// Makes `e` the scene's environment light (replacing one it had) and
// recomputes the light pick probabilities. Throws InputError naming the file
// or option on bad input.
void add_environment(Scene& s, const EnvSpec& e);

// What every render does after loading: the environment `e` if one is given;
// otherwise, for a scene with no lights at all, a uniform white environment
// of radiance 1 and a warning saying so (glTF viewers light such files the
// same way).
void light_scene(Scene& s, const EnvSpec& e);

}  // namespace mlt
