// gpu_scene.h: the scene's buffers on one device and its specialised program.
#pragma once
#include <string>

#include "bvh.h"
#include "device.h"
#include "film.h"
#include "scene.h"

namespace mlt {

SceneInfo make_scene_info(const Scene& s, const FlatBvh& bvh, int max_depth, int rr_depth, const FilterSpec& f);

struct GpuScene {
    Buffer info, nodes, tris, shade, materials, lights, light_cdf, textures, texels, env;
    size_t bytes = 0;
    GpuScene(Device& dev, const Scene& s, const FlatBvh& bvh, const SceneInfo& si);
    // Sets the ten SCENE_PARAMS arguments starting at index `first`; returns the next index.
    cl_uint bind(cl_kernel k, cl_uint first = 0) const;
};

// -D defines for a program serving this scene (or every feature if generic).
std::string program_defines(const Scene& s, bool generic);

}  // namespace mlt
