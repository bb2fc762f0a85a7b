// gltf_materials.cpp: glTF metallic-roughness materials and their extensions,
// and textures (RGBA8, sRGB for colour, linear for data).
#include <cmath>
#include <cstdio>
#include <map>

#include "error.h"
#include "gltf_internal.h"
#include "shared/bsdf.h"

namespace mlt {

namespace {

float finite_or(double v, float fallback, const std::string& what, Scene& s) {
    if (std::isfinite(v)) return (float)v;
    s.warnings.push_back(what + " is not finite; using " + std::to_string(fallback));
    return fallback;
}

struct TextureTable {
    std::map<std::pair<int, bool>, Texture> decoded;   // (glTF texture, srgb) -> its texels
    std::map<std::string, int> index;                  // (texture, srgb, set, transform) -> Texture slot
};

// The Texture slot for one of a material's textureInfo: the image decoded once
// per colour space, the coordinate set and KHR_texture_transform per use.
int add_texture(const tinygltf::Model& m, int tex, int texcoord, const tinygltf::ExtensionMap& ext, bool srgb,
                const std::string& where, Scene& s, TextureTable& tt) {
    if (tex < 0) return -1;
    if (tex >= (int)m.textures.size()) throw InputError(where + ": texture " + std::to_string(tex) + " does not exist");
    // KHR_texture_transform: uv' = T(offset) R(rotation) S(scale) uv; its texCoord overrides.
    double off[2] = {0, 0}, sc[2] = {1, 1}, rot = 0;
    if (auto it = ext.find("KHR_texture_transform"); it != ext.end()) {
        const auto& v = it->second;
        auto pair = [&](const char* key, double* out) {
            if (!v.Has(key)) return;
            const auto& a = v.Get(key);
            for (int k = 0; k < 2 && k < (int)a.ArrayLen(); ++k) {
                double x = a.Get(k).GetNumberAsDouble();
                if (std::isfinite(x)) out[k] = x;
            }
        };
        pair("offset", off);
        pair("scale", sc);
        double r = value_number(v, "rotation", 0.0);
        rot = std::isfinite(r) ? r : 0.0;
        if (v.Has("texCoord")) texcoord = (int)value_number(v, "texCoord", texcoord);
    }
    if (texcoord != 0 && texcoord != 1) {
        s.warnings.push_back(where + ": texture coordinate set " + std::to_string(texcoord) + " is not supported; set 0 used");
        texcoord = 0;
    }
    double c = std::cos(rot), sn = std::sin(rot);
    float4 xu = make_float4((float)(c * sc[0]), (float)(sn * sc[1]), (float)off[0], (float)texcoord);
    float4 xv = make_float4((float)(-sn * sc[0]), (float)(c * sc[1]), (float)off[1], 0);
    char key[256];
    std::snprintf(key, sizeof key, "%d %d %.9g %.9g %.9g %.9g %.9g %.9g %.9g", tex, srgb ? 1 : 0, xu.x, xu.y, xu.z, xu.w, xv.x,
                  xv.y, xv.z);
    if (auto it = tt.index.find(key); it != tt.index.end()) return it->second;

    auto dkey = std::make_pair(tex, srgb);
    auto dit = tt.decoded.find(dkey);
    if (dit == tt.decoded.end()) {
        int src = m.textures[tex].source;
        if (src >= (int)m.images.size())
            throw InputError(where + ": texture " + std::to_string(tex) + " uses image " + std::to_string(src) + ", which does not exist");
        if (src < 0) {
            s.warnings.push_back(where + ": texture " + std::to_string(tex) + " has no image (maybe an unsupported extension); ignored");
            return -1;
        }
        const auto& img = m.images[src];
        if (img.width <= 0 || img.height <= 0 || img.image.empty()) {
            s.warnings.push_back(where + ": image " + std::to_string(src) + " could not be decoded; ignored");
            return -1;
        }
        if (img.bits != 8) s.warnings.push_back(where + ": image " + std::to_string(src) + " has " + std::to_string(img.bits) + "-bit channels; reduced to 8 bits");
        Texture t{};
        t.width = img.width;
        t.height = img.height;
        t.offset = (int)s.texels.size();
        t.srgb = srgb ? 1 : 0;
        size_t n = (size_t)img.width * img.height;
        int comp = img.component, bytes = img.bits / 8;
        if (comp < 1 || comp > 4 || bytes < 1 || img.image.size() < n * comp * bytes)
            throw InputError(where + ": image " + std::to_string(src) + " has an inconsistent size");
        s.texels.reserve(s.texels.size() + n);
        for (size_t i = 0; i < n; ++i) {
            uint32_t ch[4] = {0, 0, 0, 255};
            for (int k = 0; k < comp; ++k) {
                // most significant byte of each channel (little-endian 16-bit)
                ch[k] = img.image[(i * comp + k) * bytes + (bytes - 1)];
            }
            if (comp <= 2) { ch[3] = comp == 2 ? ch[1] : 255; ch[1] = ch[2] = ch[0]; }
            s.texels.push_back(ch[0] | (ch[1] << 8) | (ch[2] << 16) | (ch[3] << 24));
        }
        dit = tt.decoded.emplace(dkey, t).first;
    }
    Texture t = dit->second;
    t.xf_u = xu;
    t.xf_v = xv;
    int slot = (int)s.textures.size();
    s.textures.push_back(t);
    tt.index[key] = slot;
    return slot;
}

int add_texture(const tinygltf::Model& m, const tinygltf::TextureInfo& ti, bool srgb, const std::string& where, Scene& s,
                TextureTable& tt) {
    return add_texture(m, ti.index, ti.texCoord, ti.extensions, srgb, where, s, tt);
}

}  // namespace

void load_materials(const tinygltf::Model& m, const std::string& file, Scene& s) {
    TextureTable tt;
    for (size_t i = 0; i <= m.materials.size(); ++i) {
        Material mt{};
        mt.base_color = make_float4(1, 1, 1, 1);
        mt.specular_color = make_float4(1, 1, 1, 1);
        mt.metallic = 1.0f;   // glTF defaults
        mt.roughness = 1.0f;
        mt.ior = 1.5f;
        mt.base_color_tex = mt.metal_rough_tex = mt.emission_tex = mt.normal_tex = -1;
        mt.normal_scale = 1.0f;
        if (i == m.materials.size()) {  // default material for primitives without one
            mt.metallic = 0.0f;
            s.materials.push_back(mt);
            s.material_names.push_back("(default)");
            break;
        }
        const auto& g = m.materials[i];
        std::string where = file + ", material " + std::to_string(i) + (g.name.empty() ? "" : " '" + g.name + "'");
        const auto& pbr = g.pbrMetallicRoughness;
        float bc[4];
        for (int k = 0; k < 4; ++k)
            bc[k] = std::clamp(finite_or(k < (int)pbr.baseColorFactor.size() ? pbr.baseColorFactor[k] : 1.0, 1.0f, where + " baseColorFactor", s), 0.0f, 1.0f);
        mt.base_color = make_float4(bc[0], bc[1], bc[2], bc[3]);
        mt.metallic = std::clamp(finite_or(pbr.metallicFactor, 1.0f, where + " metallicFactor", s), 0.0f, 1.0f);
        mt.roughness = std::clamp(finite_or(pbr.roughnessFactor, 1.0f, where + " roughnessFactor", s), 0.0f, 1.0f);
        mt.base_color_tex = add_texture(m, pbr.baseColorTexture, true, where, s, tt);
        mt.metal_rough_tex = add_texture(m, pbr.metallicRoughnessTexture, false, where, s, tt);
        float strength = 1.0f;
        if (auto it = g.extensions.find("KHR_materials_emissive_strength"); it != g.extensions.end())
            strength = std::max(0.0f, finite_or(value_number(it->second, "emissiveStrength", 1.0), 1.0f, where + " emissiveStrength", s));
        float e[3];
        for (int k = 0; k < 3; ++k)
            e[k] = std::max(0.0f, finite_or(k < (int)g.emissiveFactor.size() ? g.emissiveFactor[k] : 0.0, 0.0f, where + " emissiveFactor", s)) * strength;
        mt.emission = make_float4(e[0], e[1], e[2], 0);
        mt.emission_tex = add_texture(m, g.emissiveTexture, true, where, s, tt);

        if (auto it = g.extensions.find("KHR_materials_specular"); it != g.extensions.end()) {
            float sf = std::clamp(finite_or(value_number(it->second, "specularFactor", 1.0), 1.0f, where + " specularFactor", s), 0.0f, 1.0f);
            float sc[3] = {1, 1, 1};
            if (it->second.Has("specularColorFactor")) {
                const auto& a = it->second.Get("specularColorFactor");
                for (int k = 0; k < 3 && k < (int)a.ArrayLen(); ++k)
                    sc[k] = std::max(0.0f, finite_or(a.Get(k).GetNumberAsDouble(), 1.0f, where + " specularColorFactor", s));
            }
            if (it->second.Has("specularTexture") || it->second.Has("specularColorTexture"))
                s.warnings.push_back(where + ": KHR_materials_specular textures are not supported; factors used");
            mt.specular_color = make_float4(sc[0], sc[1], sc[2], sf);
        }
        if (auto it = g.extensions.find("KHR_materials_ior"); it != g.extensions.end()) {
            float ior = finite_or(value_number(it->second, "ior", 1.5), 1.5f, where + " ior", s);
            if (ior == 0.0f) ior = 1e6f;  // spec: ior 0 means an infinitely dense medium (full Fresnel)
            mt.ior = std::max(1.0f, ior);
        }
        bool thin = true;
        if (auto it = g.extensions.find("KHR_materials_transmission"); it != g.extensions.end()) {
            mt.transmission = std::clamp(finite_or(value_number(it->second, "transmissionFactor", 0.0), 0.0f, where + " transmissionFactor", s), 0.0f, 1.0f);
            if (it->second.Has("transmissionTexture"))
                s.warnings.push_back(where + ": transmissionTexture is not supported; factor used");
        }
        if (auto it = g.extensions.find("KHR_materials_volume"); it != g.extensions.end()) {
            thin = !(value_number(it->second, "thicknessFactor", 0.0) > 0.0);
            if (it->second.Has("attenuationDistance") || it->second.Has("attenuationColor"))
                s.warnings.push_back(where + ": volume attenuation is not supported; the medium is clear");
        }
        mt.flags = (thin ? MATF_THIN : 0u) | (mt.roughness < MLT_DELTA_ROUGHNESS ? MATF_DELTA : 0u);
        mt.normal_tex = add_texture(m, g.normalTexture.index, g.normalTexture.texCoord, g.normalTexture.extensions, false,
                                    where, s, tt);
        mt.normal_scale = finite_or(g.normalTexture.scale, 1.0f, where + " normalTexture.scale", s);
        if (g.alphaMode == "MASK") {
            mt.flags |= MATF_ALPHA_MASK;
            mt.alpha_cutoff = std::max(0.0f, finite_or(g.alphaCutoff, 0.5f, where + " alphaCutoff", s));
        } else if (g.alphaMode == "BLEND") {
            mt.flags |= MATF_ALPHA_BLEND;  // stochastic transparency (scene.h, alpha_rejects)
        } else if (!g.alphaMode.empty() && g.alphaMode != "OPAQUE") {
            s.warnings.push_back(where + ": alphaMode '" + g.alphaMode + "' is not a glTF mode; rendered opaque");
        }
        if (g.occlusionTexture.index >= 0)
            s.warnings.push_back(where + ": occlusionTexture is ignored (a path tracer computes occlusion)");
        for (const auto& e : g.extensions) {
            static const char* known[] = {"KHR_materials_emissive_strength", "KHR_materials_specular", "KHR_materials_ior",
                                          "KHR_materials_transmission", "KHR_materials_volume"};
            bool ok = false;
            for (const char* k : known) ok |= e.first == k;
            if (!ok) s.warnings.push_back(where + ": extension " + e.first + " is not supported; ignored");
        }
        s.materials.push_back(mt);
        s.material_names.push_back(g.name);
    }
}

}  // namespace mlt
