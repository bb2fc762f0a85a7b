// gltf_internal.h: pieces of the glTF loader shared by its files (geometry,
// materials, lights); not part of the public API.
#pragma once
#include <tiny_gltf.h>

#include <array>
#include <string>

#include "scene.h"

namespace mlt {

using Mat4 = std::array<double, 16>;  // column-major, as glTF

Mat4 mat_identity();
Mat4 mat_mul(const Mat4& a, const Mat4& b);
Mat4 node_local_matrix(const tinygltf::Node& n);
void mat_point(const Mat4& m, const double p[3], float out[3]);
void mat_vector(const Mat4& m, const double v[3], double out[3]);

// Appends the scene's materials (index i of the glTF = index i here) plus a
// default material at the end; fills textures/texels.
void load_materials(const tinygltf::Model& model, const std::string& where, Scene& s);

// Adds a punctual light from node `node` (KHR_lights_punctual) transformed by m.
void add_punctual_light(const tinygltf::Model& model, int light, const Mat4& m, const std::string& where, Scene& s);

// Number read from a tinygltf Value, or fallback.
double value_number(const tinygltf::Value& v, const char* key, double fallback);

}  // namespace mlt
