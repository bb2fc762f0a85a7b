// gltf_writer.h: a tiny glTF 2.0 writer for tests that need geometry the
// committed scenes do not have (degenerate triangles, NaN attributes,
// textures). Binary data goes into one base64 data: URI, so NaN and Inf can be
// stored in attributes even though JSON cannot spell them.
#pragma once
#include <array>
#include <cstdint>
#include <cstring>
#include <map>
#include <sstream>
#include <string>
#include <vector>


class MiniGltf {
public:
    using V3 = std::array<float, 3>;
    // Factors are JSON text so tests can write out-of-range values (1e999 parses as infinity).
    int add_material(const std::string& base, const std::string& metallic, const std::string& roughness,
                     const std::string& emissive = "[0,0,0]", double strength = 1, const std::string& texture = "") {
        std::ostringstream m;
        m << "{\"pbrMetallicRoughness\":{\"baseColorFactor\":" << base << ",\"metallicFactor\":" << metallic
          << ",\"roughnessFactor\":" << roughness;
        if (!texture.empty()) m << ",\"baseColorTexture\":{\"index\":" << texture_index(texture) << "}";
        m << "},\"emissiveFactor\":" << emissive;
        if (!texture.empty()) m << ",\"emissiveTexture\":{\"index\":" << texture_index(texture) << "}";
        if (strength != 1) m << ",\"extensions\":{\"KHR_materials_emissive_strength\":{\"emissiveStrength\":" << strength << "}}";
        m << "}";
        materials_.push_back(m.str());
        return (int)materials_.size() - 1;
    }
    // A material written as given (extensions the helper above does not spell).
    int add_material_json(const std::string& json) {
        materials_.push_back(json);
        return (int)materials_.size() - 1;
    }
    void add_triangle(V3 a, V3 b, V3 c, V3 n, int material, bool with_nan_uv = false) {
        Prim& p = prims_[material];
        uint32_t base = (uint32_t)p.pos.size() / 3;
        for (const V3* v : {&a, &b, &c}) {
            p.pos.insert(p.pos.end(), v->begin(), v->end());
            p.nrm.insert(p.nrm.end(), n.begin(), n.end());
            float u = with_nan_uv ? std::nanf("") : 0.0f;
            p.uv.push_back(u);
            p.uv.push_back(u);
        }
        for (uint32_t k = 0; k < 3; ++k) p.idx.push_back(base + k);
    }
    // Quad a b c d (counter-clockwise seen from the normal side), uv (0,1) (1,1) (1,0) (0,0).
    void add_quad(V3 a, V3 b, V3 c, V3 d, V3 n, int material) {
        Prim& p = prims_[material];
        uint32_t base = (uint32_t)p.pos.size() / 3;
        const float uvs[8] = {0, 1, 1, 1, 1, 0, 0, 0};
        int k = 0;
        for (const V3* v : {&a, &b, &c, &d}) {
            p.pos.insert(p.pos.end(), v->begin(), v->end());
            p.nrm.insert(p.nrm.end(), n.begin(), n.end());
            p.uv.push_back(uvs[2 * k]);
            p.uv.push_back(uvs[2 * k + 1]);
            ++k;
        }
        for (uint32_t i : {0u, 1u, 2u, 0u, 2u, 3u}) p.idx.push_back(base + i);
    }
    void set_camera(V3 pos, float yfov) { cam_ = pos; yfov_ = yfov; }
    // An orthographic camera at pos looking down -z, view half-height ymag (square).
    void set_orthographic(V3 pos, float ymag) { cam_ = pos; ortho_ = ymag; }
    // Rotation (quaternion x, y, z, w) of the camera node.
    void set_camera_rotation(std::array<float, 4> q) { cam_rot_ = q; }
    // A KHR_lights_punctual directional light of `intensity` travelling along
    // the node's -z turned by quaternion q.
    void set_directional_light(std::array<float, 4> q, float intensity) { light_rot_ = q; light_ = intensity; }
    // A point light, or a spot (outer cone > 0, pointing along the node's -Z turned by q).
    void set_punctual_light(V3 pos, std::array<float, 4> q, float intensity, float spot_outer = 0) {
        light_pos_ = pos; light_rot_ = q; light_ = intensity;
        light_type_ = spot_outer > 0 ? "spot" : "point";
        spot_outer_ = spot_outer;
    }
    // Writes TEXCOORD_1 = (1 - u, v) of TEXCOORD_0 beside it.
    void set_mirrored_uv1() { uv1_ = true; }
    // Index of the texture reading image `uri` (for add_material_json).
    int texture(const std::string& uri) { return texture_index(uri); }
    // Every vertex gets COLOR_0 = c (VEC3 floats).
    void set_vertex_colors(V3 c) { color_ = c; has_color_ = true; }

    std::string json() const {
        std::string buf;
        std::ostringstream views, accs, prims;
        int view = 0;
        auto add_view = [&](const void* data, size_t bytes) {
            size_t off = buf.size();
            buf.append((const char*)data, bytes);
            while (buf.size() % 4) buf.push_back('\0');
            views << (view ? "," : "") << "{\"buffer\":0,\"byteOffset\":" << off << ",\"byteLength\":" << bytes << "}";
            return view++;
        };
        int acc = 0;
        bool first = true;
        for (const auto& [mat, p] : prims_) {
            size_t nv = p.pos.size() / 3;
            int vp = add_view(p.pos.data(), p.pos.size() * 4), vn = add_view(p.nrm.data(), p.nrm.size() * 4);
            int vu = add_view(p.uv.data(), p.uv.size() * 4), vi = add_view(p.idx.data(), p.idx.size() * 4);
            std::vector<float> colors;
            for (size_t k = 0; k < nv; ++k) colors.insert(colors.end(), color_.begin(), color_.end());
            int vc = has_color_ ? add_view(colors.data(), colors.size() * 4) : -1;
            std::vector<float> uv1 = p.uv;
            for (size_t k = 0; k < uv1.size(); k += 2) uv1[k] = 1 - uv1[k];
            int vt1 = uv1_ ? add_view(uv1.data(), uv1.size() * 4) : -1;
            accs << (acc ? "," : "") << "{\"bufferView\":" << vp << ",\"componentType\":5126,\"count\":" << nv
                 << ",\"type\":\"VEC3\",\"min\":[-1e30,-1e30,-1e30],\"max\":[1e30,1e30,1e30]}"
                 << ",{\"bufferView\":" << vn << ",\"componentType\":5126,\"count\":" << nv << ",\"type\":\"VEC3\"}"
                 << ",{\"bufferView\":" << vu << ",\"componentType\":5126,\"count\":" << nv << ",\"type\":\"VEC2\"}"
                 << ",{\"bufferView\":" << vi << ",\"componentType\":5125,\"count\":" << p.idx.size()
                 << ",\"type\":\"SCALAR\"}";
            if (has_color_)
                accs << ",{\"bufferView\":" << vc << ",\"componentType\":5126,\"count\":" << nv << ",\"type\":\"VEC3\"}";
            int acc_uv1 = acc + (has_color_ ? 5 : 4);
            if (uv1_)
                accs << ",{\"bufferView\":" << vt1 << ",\"componentType\":5126,\"count\":" << nv << ",\"type\":\"VEC2\"}";
            prims << (first ? "" : ",") << "{\"attributes\":{\"POSITION\":" << acc << ",\"NORMAL\":" << acc + 1
                  << ",\"TEXCOORD_0\":" << acc + 2;
            if (has_color_) prims << ",\"COLOR_0\":" << acc + 4;
            if (uv1_) prims << ",\"TEXCOORD_1\":" << acc_uv1;
            prims << "},\"indices\":" << acc + 3 << ",\"material\":" << mat << "}";
            acc += (has_color_ ? 5 : 4) + (uv1_ ? 1 : 0);
            first = false;
        }
        std::ostringstream j;
        auto quat = [](const std::array<float, 4>& q) {
            std::ostringstream o;
            o << "\"rotation\":[" << q[0] << "," << q[1] << "," << q[2] << "," << q[3] << "]";
            return o.str();
        };
        j << "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0,1" << (light_ > 0 ? ",2" : "") << "]}],";
        if (light_ > 0)
            j << "\"extensionsUsed\":[\"KHR_lights_punctual\"],\"extensions\":{\"KHR_lights_punctual\":{\"lights\":[{\"type\":"
                 "\"" << light_type_ << "\",\"intensity\":" << light_
              << (light_type_ == "spot" ? ",\"spot\":{\"innerConeAngle\":" + std::to_string(0.5 * spot_outer_) +
                                              ",\"outerConeAngle\":" + std::to_string(spot_outer_) + "}"
                                        : std::string())
              << "}]}},";
        j << "\"nodes\":[{\"mesh\":0},{\"camera\":0," << quat(cam_rot_) << ",\"translation\":[" << cam_[0] << "," << cam_[1]
          << "," << cam_[2] << "]}";
        if (light_ > 0)
            j << ",{" << quat(light_rot_) << ",\"translation\":[" << light_pos_[0] << "," << light_pos_[1] << ","
              << light_pos_[2] << "],\"extensions\":{\"KHR_lights_punctual\":{\"light\":0}}}";
        j << "],\"cameras\":[";
        if (ortho_ > 0)
            j << "{\"type\":\"orthographic\",\"orthographic\":{\"xmag\":" << ortho_ << ",\"ymag\":" << ortho_
              << ",\"znear\":0.01,\"zfar\":100}}],";
        else
            j << "{\"type\":\"perspective\",\"perspective\":{\"yfov\":" << yfov_ << ",\"znear\":0.01}}],";
        j
          << "\"meshes\":[{\"primitives\":[" << prims.str() << "]}],\"materials\":[";
        for (size_t i = 0; i < materials_.size(); ++i) j << (i ? "," : "") << materials_[i];
        j << "]";
        if (!images_.empty()) {
            j << ",\"textures\":[";
            for (size_t i = 0; i < images_.size(); ++i) j << (i ? "," : "") << "{\"source\":" << i << "}";
            j << "],\"images\":[";
            for (size_t i = 0; i < images_.size(); ++i) j << (i ? "," : "") << "{\"uri\":\"" << images_[i] << "\"}";
            j << "]";
        }
        j << ",\"buffers\":[{\"byteLength\":" << buf.size() << ",\"uri\":\"data:application/octet-stream;base64,"
          << base64(buf) << "\"}],\"bufferViews\":[" << views.str() << "],\"accessors\":[" << accs.str() << "]}";
        return j.str();
    }

private:
    struct Prim {
        std::vector<float> pos, nrm, uv;
        std::vector<uint32_t> idx;
    };
    std::map<int, Prim> prims_;
    std::vector<std::string> materials_, images_;
    V3 cam_{0, 0, 3};
    V3 color_{1, 1, 1};
    bool has_color_ = false;
    bool uv1_ = false;
    float yfov_ = 0.8f;
    float ortho_ = 0;
    std::array<float, 4> cam_rot_{0, 0, 0, 1}, light_rot_{0, 0, 0, 1};
    float light_ = 0;
    std::string light_type_ = "directional";
    V3 light_pos_{0, 0, 0};
    float spot_outer_ = 0;

    int texture_index(const std::string& uri) {
        for (size_t i = 0; i < images_.size(); ++i)
            if (images_[i] == uri) return (int)i;
        images_.push_back(uri);
        return (int)images_.size() - 1;
    }
    static std::string base64(const std::string& in) {
        static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        std::string out;
        size_t i = 0;
        for (; i + 2 < in.size(); i += 3) {
            unsigned v = ((unsigned char)in[i] << 16) | ((unsigned char)in[i + 1] << 8) | (unsigned char)in[i + 2];
            out += t[v >> 18]; out += t[(v >> 12) & 63]; out += t[(v >> 6) & 63]; out += t[v & 63];
        }
        if (i + 1 == in.size()) {
            unsigned v = (unsigned char)in[i] << 16;
            out += t[v >> 18]; out += t[(v >> 12) & 63]; out += "==";
        } else if (i + 2 == in.size()) {
            unsigned v = ((unsigned char)in[i] << 16) | ((unsigned char)in[i + 1] << 8);
            out += t[v >> 18]; out += t[(v >> 12) & 63]; out += t[(v >> 6) & 63]; out += '=';
        }
        return out;
    }
};

// The punctual-light scene of Bdpt.PunctualLightsAndMirror and
// Mlt.PointAndSpotLights: a diffuse floor, a metal wall (a mirror, or
// roughness 0.3) and light `kind` 0 a point light, 1 a spot pointing down,
// 2 a directional light.
inline MiniGltf punctual_light_scene(bool mirror_wall, int kind) {
    MiniGltf g;
    int white = g.add_material("[0.7,0.7,0.7,1]", "0", "1");
    int metal = g.add_material("[0.9,0.9,0.9,1]", "1", mirror_wall ? "0" : "0.3");
    g.add_quad({-2, 0, -2}, {-2, 0, 2}, {2, 0, 2}, {2, 0, -2}, {0, 1, 0}, white);
    g.add_quad({-2, 0, -2}, {2, 0, -2}, {2, 3, -2}, {-2, 3, -2}, {0, 0, 1}, metal);
    g.set_camera({0, 1, 4}, 0.9f);
    const float s = 0.7071068f;
    if (kind == 0) g.set_punctual_light({0.5f, 1.5f, 0}, {0, 0, 0, 1}, 20);
    if (kind == 1) g.set_punctual_light({0, 2.5f, 0}, {-s, 0, 0, s}, 40, 0.6f);  // pointing down
    if (kind == 2) g.set_directional_light({-0.5f, 0, 0, 0.8660254f}, 2);
    return g;
}
