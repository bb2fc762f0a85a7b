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
    std::vector<float> map;            // an equirectangular map in memory (linear RGB, map_w x map_h), in place of a file
    int map_w = 0, map_h = 0;
    bool any() const { return !file.empty() || has_color || !map.empty(); }
};

// Texels followed by the sampling distribution, laid out as env.h reads it;
// *mean_luminance is the map's mean over the sphere. Empty if the map is black.
std::vector<float> env_distribution(const std::vector<float>& rgb, int w, int h, double* mean_luminance);

// Makes `e` the scene's environment light (replacing one it had) and
// recomputes the light pick probabilities. Throws InputError naming the file
// or option on bad input.
void add_environment(Scene& s, const EnvSpec& e);

// The light a file with no lights gets (docs/gltf.md "Default light"), as
// viewers give one: a sun over the camera's left shoulder (a directional light
// of irradiance kStudioSun toward the view) and a dim sky: a grey-blue
// gradient above the horizon, a darker ground below (studio_sky_map). A white
// object stands out against it: lit faces read about 1, the background 0.3-0.4.
constexpr float kStudioSun = 2.5f;
EnvSpec studio_sky();
Light studio_sun(const Camera& c);

// What every render does after loading: the environment `e` if one is given;
// otherwise, for a scene with no lights at all, the studio light above and a
// warning saying so.
void light_scene(Scene& s, const EnvSpec& e);

}  // namespace mlt
