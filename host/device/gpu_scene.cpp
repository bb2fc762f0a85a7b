#include "gpu_scene.h"

namespace mlt {

SceneInfo make_scene_info(const Scene& s, const FlatBvh& bvh, int max_depth, int rr_depth, const FilterSpec& f) {
    SceneInfo si{};
    si.camera = s.camera;
    float c[3];
    s.center(c);
    si.scene_center = make_float4(c[0], c[1], c[2], s.radius());
    si.num_lights = (int)s.lights.size();
    si.num_triangles = (int)bvh.tris.size();
    si.num_nodes = (int)bvh.nodes.size();
    si.max_depth = max_depth;
    si.rr_depth = rr_depth;
    si.filter_radius = f.radius;
    si.filter_alpha = f.alpha;
    si.filter_norm = f.norm;
    return si;
}

template <typename T>
static Buffer upload(Device& dev, const std::vector<T>& v, const char* what, size_t& total) {
    total += v.size() * sizeof(T);
    return dev.alloc(v.size() * sizeof(T), v.data(), what, CL_MEM_READ_ONLY);
}

GpuScene::GpuScene(Device& dev, const Scene& s, const FlatBvh& bvh, const SceneInfo& si) {
    info = dev.alloc(sizeof si, &si, "scene info", CL_MEM_READ_ONLY);
    nodes = upload(dev, bvh.nodes, "BVH nodes", bytes);
    tris = upload(dev, bvh.tris, "triangles", bytes);
    shade = upload(dev, bvh.shade, "triangle shading", bytes);
    materials = upload(dev, s.materials, "materials", bytes);
    // Area lights learn their triangle's place in the BVH order, where the
    // kernels read its texture coordinates and material (textured emitters).
    std::vector<Light> ls = s.lights;
    for (Light& l : ls) l.tri = -1;
    for (size_t i = 0; i < bvh.shade.size(); ++i)
        if (bvh.shade[i].emitter >= 0 && bvh.shade[i].emitter < (int)ls.size()) ls[bvh.shade[i].emitter].tri = (int)i;
    lights = upload(dev, ls, "lights", bytes);
    light_cdf = upload(dev, s.light_cdf, "light CDF", bytes);
    // A scene without textures allocates none (the kernel never reads them).
    textures = upload(dev, s.textures, "textures", bytes);
    texels = upload(dev, s.texels, "texels", bytes);
    env = upload(dev, s.env, "environment map", bytes);
}

cl_uint GpuScene::bind(cl_kernel k, cl_uint i) const {
    for (const Buffer* b : {&info, &nodes, &tris, &shade, &materials, &lights, &light_cdf, &textures, &texels, &env})
        set_arg(k, i++, *b);
    return i;
}

std::string program_defines(const Scene& s, bool generic) {
    return (generic ? Features::all() : s.features()).defines();
}

}  // namespace mlt
