// gltf_load.cpp: glTF 2.0 geometry, node hierarchy and camera (tinygltf).
#include <sys/stat.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <set>

#include "error.h"
#include "gltf_internal.h"

namespace mlt {

Mat4 mat_identity() { return {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}; }

Mat4 mat_mul(const Mat4& a, const Mat4& b) {
    Mat4 r{};
    for (int c = 0; c < 4; ++c)
        for (int rr = 0; rr < 4; ++rr) {
            double s = 0;
            for (int k = 0; k < 4; ++k) s += a[k * 4 + rr] * b[c * 4 + k];
            r[c * 4 + rr] = s;
        }
    return r;
}

Mat4 node_local_matrix(const tinygltf::Node& n) {
    if (n.matrix.size() == 16) {
        Mat4 m;
        for (int i = 0; i < 16; ++i) m[i] = n.matrix[i];
        return m;
    }
    Mat4 t = mat_identity(), r = mat_identity(), s = mat_identity();
    if (n.translation.size() == 3) { t[12] = n.translation[0]; t[13] = n.translation[1]; t[14] = n.translation[2]; }
    if (n.rotation.size() == 4) {
        double x = n.rotation[0], y = n.rotation[1], z = n.rotation[2], w = n.rotation[3];
        double l = std::sqrt(x * x + y * y + z * z + w * w);
        if (l > 0) { x /= l; y /= l; z /= l; w /= l; }
        r = {1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w), 0,
             2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w), 0,
             2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y), 0,
             0, 0, 0, 1};
    }
    if (n.scale.size() == 3) { s[0] = n.scale[0]; s[5] = n.scale[1]; s[10] = n.scale[2]; }
    return mat_mul(t, mat_mul(r, s));
}

void mat_point(const Mat4& m, const double p[3], float out[3]) {
    for (int r = 0; r < 3; ++r) out[r] = (float)(m[r] * p[0] + m[4 + r] * p[1] + m[8 + r] * p[2] + m[12 + r]);
}
void mat_vector(const Mat4& m, const double v[3], double out[3]) {
    for (int r = 0; r < 3; ++r) out[r] = m[r] * v[0] + m[4 + r] * v[1] + m[8 + r] * v[2];
}

double value_number(const tinygltf::Value& v, const char* key, double fallback) {
    if (!v.IsObject() || !v.Has(key)) return fallback;
    const auto& x = v.Get(key);
    return x.IsNumber() ? x.GetNumberAsDouble() : fallback;
}

namespace {

// Reads `count` elements of `ncomp` components of type `ctype` from buffer
// view `view` (offset `offset` into it, the view's stride or tightly packed),
// as doubles, checking every range. `aw` names the accessor in messages.
std::vector<double> read_view(const tinygltf::Model& m, int view, size_t offset, size_t count, int ncomp, int ctype,
                              bool normalized, bool strided, const std::string& aw) {
    int csize = tinygltf::GetComponentSizeInBytes(ctype);
    if (csize <= 0) throw InputError(aw + ": bad component type " + std::to_string(ctype));
    if (view < 0 || view >= (int)m.bufferViews.size()) throw InputError(aw + ": bufferView " + std::to_string(view) + " does not exist");
    const auto& bv = m.bufferViews[view];
    if (bv.buffer < 0 || bv.buffer >= (int)m.buffers.size()) throw InputError(aw + ": buffer " + std::to_string(bv.buffer) + " does not exist");
    const auto& buf = m.buffers[bv.buffer].data;
    size_t elem = (size_t)csize * ncomp;
    size_t stride = strided && bv.byteStride ? bv.byteStride : elem;
    size_t start = bv.byteOffset + offset;
    if (count > 0) {
        // Saturating, so a huge count cannot wrap around; checked before allocating.
        auto add = [](size_t x, size_t y) { return x > SIZE_MAX - y ? SIZE_MAX : x + y; };
        auto mul = [](size_t x, size_t y) { return y && x > SIZE_MAX / y ? SIZE_MAX : x * y; };
        size_t in_view = add(add(offset, mul(stride, count - 1)), elem);
        size_t end = add(bv.byteOffset, in_view);
        if (in_view > bv.byteLength || end > buf.size())
            throw InputError(aw + ": reads bytes up to " + std::to_string(end) + " but its buffer view/buffer holds " +
                             std::to_string(std::min(bv.byteOffset + bv.byteLength, buf.size())));
    }
    std::vector<double> out(count * ncomp, 0.0);
    for (size_t i = 0; i < count; ++i) {
        const unsigned char* p = buf.data() + start + i * stride;
        for (int c = 0; c < ncomp; ++c) {
            const unsigned char* q = p + c * csize;
            double v = 0;
            switch (ctype) {
                case TINYGLTF_COMPONENT_TYPE_FLOAT: { float f; std::memcpy(&f, q, 4); v = f; break; }
                case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: { uint32_t u; std::memcpy(&u, q, 4); v = u; break; }
                case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { uint16_t u; std::memcpy(&u, q, 2); v = normalized ? u / 65535.0 : u; break; }
                case TINYGLTF_COMPONENT_TYPE_SHORT: { int16_t u; std::memcpy(&u, q, 2); v = normalized ? std::max(u / 32767.0, -1.0) : u; break; }
                case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: { v = normalized ? *q / 255.0 : *q; break; }
                case TINYGLTF_COMPONENT_TYPE_BYTE: { int8_t u = (int8_t)*q; v = normalized ? std::max(u / 127.0, -1.0) : u; break; }
                default: throw InputError(aw + ": unsupported component type " + std::to_string(ctype));
            }
            out[i * ncomp + c] = v;
        }
    }
    return out;
}

// Reads accessor `index` as `ncomp` doubles per element, checking every range;
// sparse accessors (glTF 2.0 §3.6.2.3) replace the listed elements of the
// base (or of zeros, without a bufferView) by their values.
std::vector<double> read_accessor(const tinygltf::Model& m, int index, int ncomp, const std::string& where) {
    if (index < 0 || index >= (int)m.accessors.size())
        throw InputError(where + ": accessor " + std::to_string(index) + " does not exist");
    const auto& a = m.accessors[index];
    std::string aw = where + ", accessor " + std::to_string(index);
    int comps = tinygltf::GetNumComponentsInType(a.type);
    if (comps != ncomp) throw InputError(aw + ": expected " + std::to_string(ncomp) + " components, got " + std::to_string(comps));
    if (tinygltf::GetComponentSizeInBytes(a.componentType) <= 0)
        throw InputError(aw + ": bad component type " + std::to_string(a.componentType));
    std::vector<double> out = a.bufferView < 0 ? std::vector<double>(a.count * ncomp, 0.0)  // all zeros per spec
                                               : read_view(m, a.bufferView, a.byteOffset, a.count, ncomp, a.componentType,
                                                           a.normalized, true, aw);
    if (a.sparse.isSparse) {
        const auto& sp = a.sparse;
        std::string sw = aw + " (sparse)";
        if (sp.count < 0 || (size_t)sp.count > a.count)
            throw InputError(sw + ": count " + std::to_string(sp.count) + " exceeds the accessor's " + std::to_string(a.count));
        int it = sp.indices.componentType;
        if (it != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && it != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
            it != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
            throw InputError(sw + ": indices must be unsigned bytes, shorts or ints");
        std::vector<double> idx = read_view(m, sp.indices.bufferView, (size_t)std::max(0, sp.indices.byteOffset),
                                            (size_t)sp.count, 1, it, false, false, sw + " indices");
        std::vector<double> val = read_view(m, sp.values.bufferView, (size_t)std::max(0, sp.values.byteOffset),
                                            (size_t)sp.count, ncomp, a.componentType, a.normalized, false, sw + " values");
        for (size_t i = 0; i < idx.size(); ++i) {
            if (idx[i] >= (double)a.count)
                throw InputError(sw + ": index " + std::to_string((long long)idx[i]) + " out of range (" + std::to_string(a.count) + " elements)");
            for (int c = 0; c < ncomp; ++c) out[(size_t)idx[i] * ncomp + c] = val[i * ncomp + c];
        }
    }
    return out;
}

struct Loader {
    const tinygltf::Model& m;
    Scene& s;
    std::string file;
    int default_material;
    int dropped_nonfinite = 0, dropped_degenerate = 0;
    std::set<std::string> warned;

    void warn_once(const std::string& w) {
        if (warned.insert(w).second) s.warnings.push_back(w);
    }

    void add_primitive(const tinygltf::Primitive& prim, const Mat4& xf, const std::string& where) {
        if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != -1) {
            static const char* names[] = {"POINTS", "LINES", "LINE_LOOP", "LINE_STRIP", "TRIANGLES", "TRIANGLE_STRIP", "TRIANGLE_FAN"};
            std::string mode = prim.mode >= 0 && prim.mode <= 6 ? names[prim.mode] : std::to_string(prim.mode);
            warn_once(where + ": primitive mode " + mode + " is not supported (only TRIANGLES); skipped");
            return;
        }
        auto pit = prim.attributes.find("POSITION");
        if (pit == prim.attributes.end()) throw InputError(where + ": primitive has no POSITION attribute");
        std::vector<double> pos = read_accessor(m, pit->second, 3, where + " POSITION");
        size_t nv = pos.size() / 3;
        std::vector<double> nrm, uv, uv1, tan;
        if (auto it = prim.attributes.find("NORMAL"); it != prim.attributes.end()) {
            nrm = read_accessor(m, it->second, 3, where + " NORMAL");
            if (nrm.size() != pos.size()) throw InputError(where + ": NORMAL count differs from POSITION count");
        }
        if (auto it = prim.attributes.find("TEXCOORD_0"); it != prim.attributes.end()) {
            uv = read_accessor(m, it->second, 2, where + " TEXCOORD_0");
            if (uv.size() / 2 != nv) throw InputError(where + ": TEXCOORD_0 count differs from POSITION count");
        }
        if (auto it = prim.attributes.find("TANGENT"); it != prim.attributes.end()) {
            tan = read_accessor(m, it->second, 4, where + " TANGENT");
            if (tan.size() / 4 != nv) throw InputError(where + ": TANGENT count differs from POSITION count");
        }
        if (auto it = prim.attributes.find("TEXCOORD_1"); it != prim.attributes.end()) {
            uv1 = read_accessor(m, it->second, 2, where + " TEXCOORD_1");
            if (uv1.size() / 2 != nv) throw InputError(where + ": TEXCOORD_1 count differs from POSITION count");
        }
        // COLOR_0 (RGB or RGBA, float or normalised integers) multiplies the
        // base colour (glTF 2.0 §3.9.2); its alpha is not used.
        std::vector<double> col;
        int col_comps = 0;
        if (auto it = prim.attributes.find("COLOR_0"); it != prim.attributes.end()) {
            if (it->second < 0 || it->second >= (int)m.accessors.size())
                throw InputError(where + ": COLOR_0 accessor " + std::to_string(it->second) + " does not exist");
            col_comps = tinygltf::GetNumComponentsInType(m.accessors[it->second].type);
            if (col_comps != 3 && col_comps != 4) throw InputError(where + ": COLOR_0 must be VEC3 or VEC4");
            col = read_accessor(m, it->second, col_comps, where + " COLOR_0");
            if (col.size() / col_comps != nv) throw InputError(where + ": COLOR_0 count differs from POSITION count");
        }
        for (const auto& a : prim.attributes)
            if (a.first.rfind("JOINTS_", 0) == 0 || a.first.rfind("WEIGHTS_", 0) == 0)
                warn_once(where + ": skinning (" + a.first + ") is not supported; rendered in bind pose");
        if (!prim.targets.empty()) warn_once(where + ": morph targets are not supported; rendered without them");
        std::vector<uint32_t> idx;
        if (prim.indices >= 0) {
            std::vector<double> raw = read_accessor(m, prim.indices, 1, where + " indices");
            idx.reserve(raw.size());
            for (double v : raw) {
                if (v < 0 || v >= (double)nv)
                    throw InputError(where + ": index " + std::to_string((long long)v) + " out of range (" + std::to_string(nv) + " vertices)");
                idx.push_back((uint32_t)v);
            }
        } else {
            for (size_t i = 0; i < nv; ++i) idx.push_back((uint32_t)i);
        }
        if (idx.size() % 3) warn_once(where + ": index count is not a multiple of 3; trailing indices ignored");
        int mat = prim.material;
        // An index to nothing is an error, as the glTF validator has it.
        if (mat >= default_material) throw InputError(where + ": material " + std::to_string(mat) + " does not exist");
        if (mat < 0) mat = default_material;

        // Normals transform by the inverse transpose; a mirroring transform flips winding.
        double a[9] = {xf[0], xf[1], xf[2], xf[4], xf[5], xf[6], xf[8], xf[9], xf[10]};  // columns
        double det = a[0] * (a[4] * a[8] - a[5] * a[7]) - a[3] * (a[1] * a[8] - a[2] * a[7]) + a[6] * (a[1] * a[5] - a[2] * a[4]);
        Mat4 nm = mat_identity();
        if (det != 0 && std::isfinite(det)) {
            // inverse-transpose of the 3x3 = cofactor matrix / det
            double c[9];
            c[0] = a[4] * a[8] - a[5] * a[7]; c[1] = a[5] * a[6] - a[3] * a[8]; c[2] = a[3] * a[7] - a[4] * a[6];
            c[3] = a[2] * a[7] - a[1] * a[8]; c[4] = a[0] * a[8] - a[2] * a[6]; c[5] = a[1] * a[6] - a[0] * a[7];
            c[6] = a[1] * a[5] - a[2] * a[4]; c[7] = a[2] * a[3] - a[0] * a[5]; c[8] = a[0] * a[4] - a[1] * a[3];
            // c is the cofactor matrix of a, column-major like a: inverse-transpose = c / det
            nm = {c[0] / det, c[1] / det, c[2] / det, 0, c[3] / det, c[4] / det, c[5] / det, 0,
                  c[6] / det, c[7] / det, c[8] / det, 0, 0, 0, 0, 1};
        }
        bool mirror = det < 0;
        for (size_t t = 0; t + 2 < idx.size(); t += 3) {
            uint32_t v[3] = {idx[t], idx[t + 1], idx[t + 2]};
            if (mirror) std::swap(v[1], v[2]);
            TriGeom g{};
            float* P[3] = {&g.p0.x, &g.p1.x, &g.p2.x};
            bool finite = true;
            for (int k = 0; k < 3; ++k) {
                mat_point(xf, &pos[3 * v[k]], P[k]);
                for (int c = 0; c < 3; ++c) finite &= std::isfinite(P[k][c]);
            }
            if (!finite) { ++dropped_nonfinite; continue; }
            double e1[3], e2[3], cr[3];
            for (int c = 0; c < 3; ++c) { e1[c] = (double)P[1][c] - P[0][c]; e2[c] = (double)P[2][c] - P[0][c]; }
            cr[0] = e1[1] * e2[2] - e1[2] * e2[1]; cr[1] = e1[2] * e2[0] - e1[0] * e2[2]; cr[2] = e1[0] * e2[1] - e1[1] * e2[0];
            double area2 = std::sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]);
            if (!(area2 > 0)) { ++dropped_degenerate; continue; }
            TriShade sh{};
            float* N[3] = {&sh.n0.x, &sh.n1.x, &sh.n2.x};
            for (int k = 0; k < 3; ++k) {
                double n[3] = {cr[0] / area2, cr[1] / area2, cr[2] / area2};
                if (!nrm.empty()) {
                    double w[3];
                    mat_vector(nm, &nrm[3 * v[k]], w);
                    double l = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
                    if (l > 0 && std::isfinite(l)) { for (int c = 0; c < 3; ++c) n[c] = w[c] / l; }
                    else warn_once(where + ": zero-length or non-finite normals replaced by the face normal");
                }
                for (int c = 0; c < 3; ++c) N[k][c] = (float)n[c];
                uint32_t bits = VERTEX_WHITE;
                if (!col.empty()) {
                    const double* cv = &col[(size_t)col_comps * v[k]];
                    auto ok = [](double x) { return std::isfinite(x) ? (float)x : 1.0f; };
                    bits = vertex_color_bits(ok(cv[0]), ok(cv[1]), ok(cv[2]));
                    if (bits != VERTEX_WHITE) s.vertex_colors = true;
                }
                (k == 0 ? sh.n0 : k == 1 ? sh.n1 : sh.n2).w = as_float(bits);
                for (int c = 0; c < 2 && !uv.empty(); ++c) {
                    double x = uv[2 * v[k] + c];
                    sh.uv[2 * k + c] = std::isfinite(x) ? (float)x : 0.0f;
                }
                for (int c = 0; c < 2 && !uv1.empty(); ++c) {
                    double x = uv1[2 * v[k] + c];
                    sh.uv1[2 * k + c] = std::isfinite(x) ? (float)x : 0.0f;
                }
            }
            // One tangent per triangle: the file's TANGENTs averaged, or dp/du
            // of its texture coordinates (set 0); the bitangent sign makes
            // cross(N, T) x sign point toward decreasing v (glTF's "up" in
            // the texture, as MikkTSpace gives it).
            {
                double t[3] = {0, 0, 0}, sign = 1;
                double du1 = sh.uv[2] - sh.uv[0], dv1 = sh.uv[3] - sh.uv[1], du2 = sh.uv[4] - sh.uv[0], dv2 = sh.uv[5] - sh.uv[1];
                double det = du1 * dv2 - du2 * dv1;
                if (!tan.empty()) {
                    double sum[3] = {0, 0, 0};
                    for (int k = 0; k < 3; ++k) {
                        double w[3];
                        mat_vector(xf, &tan[4 * v[k]], w);
                        for (int c = 0; c < 3; ++c) sum[c] += std::isfinite(w[c]) ? w[c] : 0.0;
                    }
                    for (int c = 0; c < 3; ++c) t[c] = sum[c];
                    sign = tan[4 * v[0] + 3] < 0 ? -1 : 1;
                } else if (det != 0 && std::isfinite(det)) {
                    double bv[3];
                    for (int c = 0; c < 3; ++c) {
                        t[c] = (e1[c] * dv2 - e2[c] * dv1) / det;
                        bv[c] = (e2[c] * du1 - e1[c] * du2) / det;  // dp/dv
                    }
                    double n[3] = {sh.n0.x + sh.n1.x + sh.n2.x, sh.n0.y + sh.n1.y + sh.n2.y, sh.n0.z + sh.n1.z + sh.n2.z};  // the shading side
                    double nt[3] = {n[1] * t[2] - n[2] * t[1], n[2] * t[0] - n[0] * t[2], n[0] * t[1] - n[1] * t[0]};
                    sign = nt[0] * bv[0] + nt[1] * bv[1] + nt[2] * bv[2] > 0 ? -1 : 1;
                } else {
                    for (int c = 0; c < 3; ++c) t[c] = e1[c];
                }
                double tl = std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
                if (!(tl > 0) || !std::isfinite(tl)) { t[0] = e1[0]; t[1] = e1[1]; t[2] = e1[2]; tl = std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]); }
                sh.tangent = make_float4((float)(t[0] / tl), (float)(t[1] / tl), (float)(t[2] / tl), (float)sign);
            }
            sh.material = mat;
            sh.emitter = -1;
            s.tris.push_back(g);
            s.shade.push_back(sh);
            for (int k = 0; k < 3; ++k) s.bounds.grow(P[k]);
        }
    }

    bool camera_found = false;

    void visit(int node, const Mat4& parent, const std::string& want_camera, int depth) {
        if (node < 0 || node >= (int)m.nodes.size()) throw InputError(file + ": node " + std::to_string(node) + " does not exist");
        if (depth > 256) throw InputError(file + ": node hierarchy deeper than 256 (a cycle?) at node " + std::to_string(node));
        const auto& n = m.nodes[node];
        Mat4 xf = mat_mul(parent, node_local_matrix(n));
        std::string where = file + ", node " + std::to_string(node) + (n.name.empty() ? "" : " '" + n.name + "'");
        if (n.mesh >= 0) {
            if (n.mesh >= (int)m.meshes.size()) throw InputError(where + ": mesh " + std::to_string(n.mesh) + " does not exist");
            const auto& mesh = m.meshes[n.mesh];
            for (size_t p = 0; p < mesh.primitives.size(); ++p)
                add_primitive(mesh.primitives[p], xf, where + ", mesh " + std::to_string(n.mesh) + " primitive " + std::to_string(p));
        }
        if (n.camera >= 0 && !camera_found) {
            if (n.camera >= (int)m.cameras.size()) throw InputError(where + ": camera " + std::to_string(n.camera) + " does not exist");
            const auto& cam = m.cameras[n.camera];
            // --camera: a node or camera name, or the camera's index in the file.
            bool by_index = !want_camera.empty() && want_camera.find_first_not_of("0123456789") == std::string::npos &&
                            want_camera.size() < 10 && std::stoi(want_camera) == n.camera;
            bool match = want_camera.empty() || want_camera == n.name || want_camera == cam.name || by_index;
            if (match && cam.type != "perspective" && cam.type != "orthographic") {
                warn_once(where + ": camera type '" + cam.type + "' is not supported; ignored");
            } else if (match) {
                double o[3] = {0, 0, 0}, fz[3] = {0, 0, -1}, uy[3] = {0, 1, 0}, fw[3], up[3];
                float p[3];
                mat_point(xf, o, p);
                mat_vector(xf, fz, fw);
                mat_vector(xf, uy, up);
                Camera& c = s.camera;
                double lf = std::sqrt(fw[0] * fw[0] + fw[1] * fw[1] + fw[2] * fw[2]);
                double fwn[3] = {fw[0] / lf, fw[1] / lf, fw[2] / lf};
                // right = forward x up, then re-orthogonalise up.
                double r[3] = {fwn[1] * up[2] - fwn[2] * up[1], fwn[2] * up[0] - fwn[0] * up[2], fwn[0] * up[1] - fwn[1] * up[0]};
                double lr = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
                if (!(lf > 0) || !(lr > 0)) throw InputError(where + ": camera transform is degenerate");
                for (double& x : r) x /= lr;
                double u[3] = {r[1] * fwn[2] - r[2] * fwn[1], r[2] * fwn[0] - r[0] * fwn[2], r[0] * fwn[1] - r[1] * fwn[0]};
                c.position = make_float4(p[0], p[1], p[2], 0);
                c.forward = make_float4((float)fwn[0], (float)fwn[1], (float)fwn[2], 0);
                c.right = make_float4((float)r[0], (float)r[1], (float)r[2], 0);
                c.up = make_float4((float)u[0], (float)u[1], (float)u[2], 0);
                if (cam.type == "orthographic") {
                    // The view's half-height is ymag; its width follows the image's aspect
                    // (xmag / ymag when no size is given), so pixels stay square.
                    double xm = std::fabs(cam.orthographic.xmag), ym = std::fabs(cam.orthographic.ymag);
                    if (!(ym > 0 && std::isfinite(ym)) || !(xm > 0 && std::isfinite(xm)))
                        throw InputError(where + ": orthographic camera xmag/ymag must be non-zero and finite");
                    c.orthographic = 1;
                    c.tan_half_fov_y = (float)ym;
                    c.aspect = (float)(xm / ym);
                } else {
                    double yfov = cam.perspective.yfov;
                    if (!(yfov > 0 && yfov < M_PI)) throw InputError(where + ": camera yfov " + std::to_string(yfov) + " is not in (0, pi)");
                    c.orthographic = 0;
                    c.tan_half_fov_y = (float)std::tan(0.5 * yfov);
                    c.aspect = cam.perspective.aspectRatio > 0 ? (float)cam.perspective.aspectRatio : 0.0f;
                }
                camera_found = true;
            }
        }
        if (auto it = n.extensions.find("KHR_lights_punctual"); it != n.extensions.end()) {
            int li = (int)value_number(it->second, "light", -1);
            add_punctual_light(m, li, xf, where, s);
        }
        for (int c : n.children) visit(c, xf, want_camera, depth + 1);
    }
};

}  // namespace

Scene load_gltf(const std::string& path, const LoadOptions& opt) {
    struct stat st {};
    if (stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) throw InputError(path + ": is a folder, not a glTF file");
    std::ifstream f(path, std::ios::binary);
    if (!f) throw InputError(path + ": cannot open file");
    std::string data((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    auto slash = path.rfind('/');
    return load_gltf_memory(data, slash == std::string::npos ? "." : path.substr(0, slash), path, opt);
}

Scene load_gltf_memory(const std::string& data, const std::string& base_dir, const std::string& path,
                       const LoadOptions& opt) {
    tinygltf::TinyGLTF gltf;
    tinygltf::Model model;
    std::string err, warn;
    bool is_glb = data.size() >= 4 && std::memcmp(data.data(), "glTF", 4) == 0;
    const auto* bytes = reinterpret_cast<const unsigned char*>(data.data());
    bool ok = is_glb ? gltf.LoadBinaryFromMemory(&model, &err, &warn, bytes, (unsigned)data.size(), base_dir)
                     : gltf.LoadASCIIFromString(&model, &err, &warn, data.data(), (unsigned)data.size(), base_dir);
    auto one_line = [](std::string x) {
        for (char& c : x) if (c == '\n' || c == '\r') c = ' ';
        while (!x.empty() && x.back() == ' ') x.pop_back();
        return x;
    };
    if (!ok) throw InputError(path + ": not a valid glTF file: " + (err.empty() ? "unknown parse error" : one_line(err)));
    Scene s;
    s.source = path;
    if (!warn.empty()) s.warnings.push_back(path + ": " + one_line(warn));
    static const std::set<std::string> supported = {"KHR_materials_emissive_strength", "KHR_materials_specular",
                                                    "KHR_materials_transmission", "KHR_materials_ior",
                                                    "KHR_materials_volume", "KHR_lights_punctual",
                                                    "KHR_texture_transform"};
    for (const auto& e : model.extensionsRequired)
        if (!supported.count(e)) throw InputError(path + ": required extension " + e + " is not supported");
    for (const auto& e : model.extensionsUsed)
        if (!supported.count(e)) s.warnings.push_back(path + ": extension " + e + " is not supported; ignored");

    if (!model.animations.empty())
        s.warnings.push_back(path + ": " + std::to_string(model.animations.size()) +
                             " animation(s) are not supported; the scene is rendered at rest");
    load_materials(model, path, s);
    Loader L{model, s, path, (int)s.materials.size() - 1, 0, 0, {}};
    int scene = model.defaultScene >= 0 ? model.defaultScene : 0;
    if (!model.scenes.empty()) {
        if (scene >= (int)model.scenes.size()) throw InputError(path + ": default scene " + std::to_string(scene) + " does not exist");
        for (int n : model.scenes[scene].nodes) L.visit(n, mat_identity(), opt.camera_name, 0);
    } else {
        for (size_t n = 0; n < model.nodes.size(); ++n) L.visit((int)n, mat_identity(), opt.camera_name, 0);
    }
    if (L.dropped_nonfinite)
        s.warnings.push_back(path + ": " + std::to_string(L.dropped_nonfinite) + " triangles with NaN/Inf positions dropped");
    if (L.dropped_degenerate)
        s.warnings.push_back(path + ": " + std::to_string(L.dropped_degenerate) + " zero-area triangles dropped");
    if (!opt.camera_name.empty() && !L.camera_found)
        throw InputError(path + ": no camera named or numbered '" + opt.camera_name + "' in the scene");
    if (s.tris.empty()) throw InputError(path + ": the scene has no triangles to render");

    float aspect = L.camera_found && s.camera.aspect > 0 ? s.camera.aspect : 0.0f;
    int w = opt.width, h = opt.height;
    if (w <= 0 && h <= 0) { w = 512; h = aspect > 0 ? std::max(1, (int)std::lround(512 / aspect)) : 512; }
    else if (w <= 0) w = aspect > 0 ? std::max(1, (int)std::lround(h * aspect)) : h;
    else if (h <= 0) h = aspect > 0 ? std::max(1, (int)std::lround(w / aspect)) : w;
    if (!L.camera_found) {
        s.warnings.push_back(path + ": no camera; using a default camera framing the scene");
        s.camera = default_camera(s.bounds, (float)w / h);
    }
    s.has_camera = L.camera_found;
    set_camera_resolution(s.camera, w, h);
    finalize_lights(s);
    return s;
}

Camera default_camera(const Aabb& b, float aspect) {
    // An elevated three-quarter view, as a person framing a model would: from
    // 35 degrees right of +Z and 25 degrees above the horizon (glTF's +Y up),
    // at the distance where the bounding sphere fits the narrower of the two
    // fields of view (vertical 0.8 rad), with a 5% margin.
    Camera c{};
    double ctr[3], r = 0;
    for (int k = 0; k < 3; ++k) { ctr[k] = 0.5 * (b.lo[k] + b.hi[k]); r += (b.hi[k] - b.lo[k]) * (b.hi[k] - b.lo[k]); }
    r = std::max(0.5 * std::sqrt(r), 1e-6 * (1.0 + std::fabs(ctr[0]) + std::fabs(ctr[1]) + std::fabs(ctr[2])));
    const double fov = 0.8, az = 35.0 * M_PI / 180, el = 25.0 * M_PI / 180;
    double th = std::tan(0.5 * fov);
    double half = std::min(0.5 * fov, std::atan(th * (aspect > 0 ? aspect : 1.0)));
    double dist = r / std::sin(half) * 1.05;
    double dir[3] = {std::cos(el) * std::sin(az), std::sin(el), std::cos(el) * std::cos(az)};  // centre to camera
    double f[3] = {-dir[0], -dir[1], -dir[2]};
    double rt[3] = {-f[2], 0, f[0]};  // forward x (0, 1, 0)
    double lr = std::sqrt(rt[0] * rt[0] + rt[2] * rt[2]);
    for (double& x : rt) x /= lr;
    double up[3] = {rt[1] * f[2] - rt[2] * f[1], rt[2] * f[0] - rt[0] * f[2], rt[0] * f[1] - rt[1] * f[0]};
    c.position = make_float4((float)(ctr[0] + dist * dir[0]), (float)(ctr[1] + dist * dir[1]), (float)(ctr[2] + dist * dir[2]), 0);
    c.forward = make_float4((float)f[0], (float)f[1], (float)f[2], 0);
    c.right = make_float4((float)rt[0], (float)rt[1], (float)rt[2], 0);
    c.up = make_float4((float)up[0], (float)up[1], (float)up[2], 0);
    c.tan_half_fov_y = (float)th;
    c.aspect = aspect;
    return c;
}

void set_camera_resolution(Camera& c, int width, int height) {
    c.width = width;
    c.height = height;
    c.aspect = (float)width / (float)height;
}

}  // namespace mlt
