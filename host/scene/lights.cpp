// lights.cpp: KHR_lights_punctual, area lights from emissive triangles, and the
// power-proportional pick distribution used by next-event estimation (the
// environment light is made in environment.cpp and kept last).
#include <cmath>

#include "error.h"
#include "gltf_internal.h"
#include "shared/texture.h"

namespace mlt {

void add_punctual_light(const tinygltf::Model& m, int li, const Mat4& xf, const std::string& where, Scene& s) {
    if (li < 0 || li >= (int)m.lights.size()) throw InputError(where + ": KHR_lights_punctual light " + std::to_string(li) + " does not exist");
    const auto& g = m.lights[li];
    Light l{};
    double c[3] = {1, 1, 1};
    for (int k = 0; k < 3 && k < (int)g.color.size(); ++k) c[k] = g.color[k];
    double I = g.intensity;
    if (!std::isfinite(I) || I < 0 || !std::isfinite(c[0] + c[1] + c[2])) {
        s.warnings.push_back(where + ": light " + std::to_string(li) + " has a non-finite or negative intensity; skipped");
        return;
    }
    // Photometric units (cd, lux) are taken as radiometric (W/sr, W/m^2) 1:1.
    l.radiance = make_float4((float)(c[0] * I), (float)(c[1] * I), (float)(c[2] * I), 0);
    double o[3] = {0, 0, 0}, z[3] = {0, 0, -1}, d[3];
    float p[3];
    mat_point(xf, o, p);
    mat_vector(xf, z, d);
    double ld = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    if (!(ld > 0)) { s.warnings.push_back(where + ": light transform is degenerate; skipped"); return; }
    for (double& x : d) x /= ld;
    if (g.range > 0) s.warnings.push_back(where + ": light range is not supported; inverse-square falloff used");
    if (g.type == "point") {
        l.type = LIGHT_POINT;
        l.p0 = make_float4(p[0], p[1], p[2], 0);
    } else if (g.type == "spot") {
        l.type = LIGHT_SPOT;
        l.p0 = make_float4(p[0], p[1], p[2], 0);
        l.axis = make_float4((float)d[0], (float)d[1], (float)d[2], 0);
        l.cos_inner = (float)std::cos(g.spot.innerConeAngle);
        l.cos_outer = (float)std::cos(g.spot.outerConeAngle);
    } else if (g.type == "directional") {
        l.type = LIGHT_DIRECTIONAL;
        l.p0 = make_float4((float)d[0], (float)d[1], (float)d[2], 0);
    } else {
        s.warnings.push_back(where + ": light type '" + g.type + "' is not supported; skipped");
        return;
    }
    s.lights.push_back(l);
}

static float lum(const float4& c) { return 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z; }

// Mean luminance of texture slot `tex` over triangle `sh` (nearest texels at
// 15 points): the weight of a textured emitter's pick probability. NEE uses
// this probability exactly, so an estimate is enough.
static double texture_mean_luminance(const Scene& s, int tex, const TriShade& sh) {
    const Texture& t = s.textures[tex];
    auto decode = [&](uint32_t v, int shift) {
        float c = ((v >> shift) & 255u) / 255.0f;
        return t.srgb ? srgb_to_linear(c) : c;
    };
    const int n = 5;
    double sum = 0;
    int count = 0;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n - i; ++j) {
            float b1 = (i + 1.0f / 3) / n, b2 = (j + 1.0f / 3) / n, b0 = 1 - b1 - b2;
            float2 uv = texture_coords(t, triangle_uv(sh.uv, b0, b1, b2), triangle_uv(sh.uv1, b0, b1, b2));
            int x = (int)std::floor((uv.x - std::floor(uv.x)) * t.width), y = (int)std::floor((uv.y - std::floor(uv.y)) * t.height);
            x = std::min(std::max(x, 0), t.width - 1);
            y = std::min(std::max(y, 0), t.height - 1);
            uint32_t px = s.texels[(size_t)t.offset + (size_t)y * t.width + x];
            sum += 0.2126 * decode(px, 0) + 0.7152 * decode(px, 8) + 0.0722 * decode(px, 16);
            ++count;
        }
    return sum / count;
}

void finalize_lights(Scene& s) {
    std::vector<Light> punctual;
    for (const auto& l : s.lights)
        if (l.type != LIGHT_AREA) punctual.push_back(l);
    s.lights.clear();
    std::vector<double> power;
    for (size_t i = 0; i < s.tris.size(); ++i) {
        s.shade[i].emitter = -1;
        const Material& m = s.materials[s.shade[i].material];
        if (!(m.emission.x > 0 || m.emission.y > 0 || m.emission.z > 0)) continue;
        const TriGeom& g = s.tris[i];
        double e1[3] = {g.p1.x - g.p0.x, g.p1.y - g.p0.y, g.p1.z - g.p0.z};
        double e2[3] = {g.p2.x - g.p0.x, g.p2.y - g.p0.y, g.p2.z - g.p0.z};
        double cr[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
        double area = 0.5 * std::sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]);
        Light l{};
        l.type = LIGHT_AREA;
        l.p0 = g.p0; l.p1 = g.p1; l.p2 = g.p2;
        // Emitters are one-sided: light leaves the side the stored normals face.
        const TriShade& sh = s.shade[i];
        double ns[3] = {sh.n0.x + sh.n1.x + sh.n2.x, sh.n0.y + sh.n1.y + sh.n2.y, sh.n0.z + sh.n1.z + sh.n2.z};
        double sign = cr[0] * ns[0] + cr[1] * ns[1] + cr[2] * ns[2] < 0 ? -1.0 : 1.0;
        double cl = 2.0 * area * sign;
        l.axis = make_float4((float)(cr[0] / cl), (float)(cr[1] / cl), (float)(cr[2] / cl), 0);
        l.radiance = m.emission;
        l.area = (float)area;
        l.tri = -1;
        s.shade[i].emitter = (int)s.lights.size();
        s.lights.push_back(l);
        double p = M_PI * area * lum(m.emission);  // one-sided Lambertian emitter
        if (m.emission_tex >= 0 && m.emission_tex < (int)s.textures.size()) p *= texture_mean_luminance(s, m.emission_tex, sh);
        power.push_back(p);
    }
    float r = s.radius();
    for (auto& l : punctual) {
        double p = lum(l.radiance);
        if (l.type == LIGHT_POINT) p *= 4.0 * M_PI;
        else if (l.type == LIGHT_SPOT) p *= 2.0 * M_PI * (1.0 - 0.5 * (l.cos_inner + l.cos_outer));
        else if (l.type == LIGHT_ENV) p *= M_PI * r * r * l.p1.x;  // pbrt-v3's InfiniteAreaLight::Power: pi r^2 x mean radiance
        else p *= M_PI * r * r;
        s.lights.push_back(l);
        power.push_back(p);
    }
    double total = 0;
    for (double p : power) total += p;
    s.light_cdf.assign(s.lights.size(), 1.0f);
    double acc = 0;
    for (size_t i = 0; i < s.lights.size(); ++i) {
        double pmf = total > 0 ? power[i] / total : 1.0 / s.lights.size();
        s.lights[i].pmf = (float)pmf;
        acc += pmf;
        s.light_cdf[i] = (float)acc;
    }
    if (!s.light_cdf.empty()) s.light_cdf.back() = 1.0f;
}

float Scene::radius() const {
    if (bounds.empty()) return 1.0f;
    float r = 0;
    for (int k = 0; k < 3; ++k) r += (bounds.hi[k] - bounds.lo[k]) * (bounds.hi[k] - bounds.lo[k]);
    return 0.5f * std::sqrt(r);
}

void Scene::center(float c[3]) const {
    for (int k = 0; k < 3; ++k) c[k] = bounds.empty() ? 0.0f : 0.5f * (bounds.lo[k] + bounds.hi[k]);
}

Features Scene::features() const {
    Features f;
    f.vertex_colors = vertex_colors;
    for (const auto& m : materials) {
        f.textures |= m.base_color_tex >= 0 || m.metal_rough_tex >= 0 || m.emission_tex >= 0 || m.normal_tex >= 0;
        f.normal_maps |= m.normal_tex >= 0;
        f.transmission |= m.transmission > 0 && m.metallic < 1;
        f.alpha |= (m.flags & (MATF_ALPHA_MASK | MATF_ALPHA_BLEND)) != 0;
    }
    for (const auto& l : lights) {
        f.area_lights |= l.type == LIGHT_AREA;
        f.punctual_lights |= l.type != LIGHT_AREA && l.type != LIGHT_ENV;
        f.env_light |= l.type == LIGHT_ENV;
    }
    return f;
}

std::string Features::defines() const {
    std::string d;
    if (textures) d += " -DHAS_TEXTURES";
    if (transmission) d += " -DHAS_TRANSMISSION";
    if (area_lights) d += " -DHAS_AREA_LIGHTS";
    if (punctual_lights) d += " -DHAS_PUNCTUAL_LIGHTS";
    if (env_light) d += " -DHAS_ENV_LIGHT";
    if (vertex_colors) d += " -DHAS_VERTEX_COLORS";
    if (alpha) d += " -DHAS_ALPHA";
    if (normal_maps) d += " -DHAS_NORMAL_MAPS";
    return d;
}

Features Features::all() { return Features{true, true, true, true, true, true, true, true}; }

}  // namespace mlt
