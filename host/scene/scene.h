// scene.h: the host scene in flat arrays that mirror the device buffers.
#pragma once
#include <string>
#include <vector>

#include "shared/types.h"

namespace mlt {

using namespace mlt_cl;

struct Aabb {
    float lo[3] = {1e30f, 1e30f, 1e30f};
    float hi[3] = {-1e30f, -1e30f, -1e30f};
    void grow(const float p[3]) {
        for (int k = 0; k < 3; ++k) { lo[k] = std::min(lo[k], p[k]); hi[k] = std::max(hi[k], p[k]); }
    }
    bool empty() const { return lo[0] > hi[0]; }
};

// What the scene uses: decides the program's -D defines and which buffers exist.
struct Features {
    bool textures = false;
    bool transmission = false;
    bool area_lights = false;
    bool punctual_lights = false;
    bool env_light = false;
    bool vertex_colors = false;
    bool alpha = false;                // alphaMode MASK or BLEND somewhere
    bool normal_maps = false;
    std::string defines() const;       // e.g. "-DHAS_AREA_LIGHTS -DHAS_TEXTURES"
    static Features all();             // the generic program (bench --features generic)
};

struct Scene {
    std::vector<TriGeom> tris;         // world space, load order (BVH reorders its copy)
    std::vector<TriShade> shade;
    std::vector<Material> materials;
    std::vector<std::string> material_names;
    std::vector<Texture> textures;
    std::vector<uint32_t> texels;
    std::vector<Light> lights;         // area lights from emissive triangles, then punctual, then the environment
    std::vector<float> light_cdf;
    std::vector<float> env;            // environment map and distribution (environment.h); empty: none or uniform
    bool vertex_colors = false;        // some vertex has a COLOR_0 other than white
    Camera camera{};
    bool has_camera = false;           // false: the default framing camera was used
    Aabb bounds;
    std::vector<std::string> warnings;
    std::string source;                // file it came from

    Features features() const;
    float radius() const;
    void center(float c[3]) const;
};

struct LoadOptions {
    std::string camera_name;           // empty: the first camera in the scene
    int width = 0, height = 0;         // 0: derived (512 wide, camera aspect)
};

// Loads .gltf or .glb (by content); throws InputError naming file and element.
Scene load_gltf(const std::string& path, const LoadOptions& opt);
// The same from bytes in memory (.gltf text or .glb); base_dir resolves
// relative URIs, `name` is used in messages.
Scene load_gltf_memory(const std::string& data, const std::string& base_dir, const std::string& name,
                       const LoadOptions& opt);

// Builds lights[] from emissive triangles and the punctual lights already in
// lights[], with pick probabilities by power; fills shade[].emitter.
void finalize_lights(Scene& s);

// A camera framing the bounds from an elevated three-quarter view (above, in
// front and to the right, looking at the centre), for scenes without one.
Camera default_camera(const Aabb& b, float aspect);
void set_camera_resolution(Camera& c, int width, int height);

}  // namespace mlt
