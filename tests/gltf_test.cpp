// glTF loader: small documents written by the test (base64 data: buffers and
// GLB containers), loaded with mlt::load_gltf and checked exactly.
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <string>
#include <vector>

#include "common.h"
#include "error.h"
#include "shared/camera.h"

using namespace mlt;

namespace {

const float kTol = 1e-5f;

// ---------------------------------------------------------------- document builder

std::string base64(const std::string& in) {
    static const char* tab = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    size_t i = 0;
    for (; i + 2 < in.size(); i += 3) {
        uint32_t v = (uint8_t)in[i] << 16 | (uint8_t)in[i + 1] << 8 | (uint8_t)in[i + 2];
        for (int k = 3; k >= 0; --k) out += tab[(v >> (6 * k)) & 63];
    }
    if (i + 1 == in.size()) {
        uint32_t v = (uint8_t)in[i] << 16;
        out += tab[(v >> 18) & 63];
        out += tab[(v >> 12) & 63];
        out += "==";
    } else if (i + 2 == in.size()) {
        uint32_t v = (uint8_t)in[i] << 16 | (uint8_t)in[i + 1] << 8;
        out += tab[(v >> 18) & 63];
        out += tab[(v >> 12) & 63];
        out += tab[(v >> 6) & 63];
        out += '=';
    }
    return out;
}

std::string num(double x) {
    char b[64];
    std::snprintf(b, sizeof b, "%.17g", x);
    return b;
}

// One buffer (bytes in `bin`), its bufferViews and accessors; tests may edit the
// fields before serialising to produce broken files.
struct Doc {
    struct View { int buffer = 0; size_t offset = 0, length = 0; };
    struct Accessor { int view = 0; size_t offset = 0; int ctype = 5126; size_t count = 0; std::string type; std::string minmax; };
    std::string bin;
    std::vector<View> views;
    std::vector<Accessor> acc;

    int add_view(const void* data, size_t n) {
        while (bin.size() % 4) bin += '\0';
        View v;
        v.offset = bin.size();
        v.length = n;
        bin.append((const char*)data, n);
        views.push_back(v);
        return (int)views.size() - 1;
    }
    int add_accessor(int view, int ctype, size_t count, const std::string& type, const std::string& minmax = "") {
        acc.push_back({view, 0, ctype, count, type, minmax});
        return (int)acc.size() - 1;
    }
    // VEC3 (or VEC2/SCALAR by ncomp) floats; POSITION-style min/max when all finite.
    int floats(const std::vector<float>& v, int ncomp = 3) {
        const char* types[] = {"", "SCALAR", "VEC2", "VEC3", "VEC4"};
        std::string mm;
        bool finite = true;
        for (float x : v) finite &= std::isfinite(x);
        if (ncomp == 3 && finite && !v.empty()) {
            double lo[3] = {1e30, 1e30, 1e30}, hi[3] = {-1e30, -1e30, -1e30};
            for (size_t i = 0; i < v.size(); ++i) { lo[i % 3] = std::min(lo[i % 3], (double)v[i]); hi[i % 3] = std::max(hi[i % 3], (double)v[i]); }
            mm = ",\"min\":[" + num(lo[0]) + "," + num(lo[1]) + "," + num(lo[2]) + "],\"max\":[" + num(hi[0]) + "," + num(hi[1]) + "," + num(hi[2]) + "]";
        }
        return add_accessor(add_view(v.data(), v.size() * 4), 5126, v.size() / ncomp, types[ncomp], mm);
    }
    int u32(const std::vector<uint32_t>& v) { return add_accessor(add_view(v.data(), v.size() * 4), 5125, v.size(), "SCALAR"); }
    int u16(const std::vector<uint16_t>& v) { return add_accessor(add_view(v.data(), v.size() * 2), 5123, v.size(), "SCALAR"); }

    // The JSON text; `body` holds the remaining top-level members (scenes, nodes, meshes, ...).
    std::string json(const std::string& body, bool data_uri) const {
        std::string padded = bin;
        while (padded.size() % 4) padded += '\0';
        std::string j = "{\"asset\":{\"version\":\"2.0\"}";
        if (!padded.empty()) {
            j += ",\"buffers\":[{\"byteLength\":" + std::to_string(padded.size());
            if (data_uri) j += ",\"uri\":\"data:application/octet-stream;base64," + base64(padded) + "\"";
            j += "}]";
        }
        if (!views.empty()) {
            j += ",\"bufferViews\":[";
            for (size_t i = 0; i < views.size(); ++i)
                j += std::string(i ? "," : "") + "{\"buffer\":" + std::to_string(views[i].buffer) + ",\"byteOffset\":" +
                     std::to_string(views[i].offset) + ",\"byteLength\":" + std::to_string(views[i].length) + "}";
            j += "]";
        }
        if (!acc.empty()) {
            j += ",\"accessors\":[";
            for (size_t i = 0; i < acc.size(); ++i)
                j += std::string(i ? "," : "") + "{\"bufferView\":" + std::to_string(acc[i].view) + ",\"byteOffset\":" +
                     std::to_string(acc[i].offset) + ",\"componentType\":" + std::to_string(acc[i].ctype) + ",\"count\":" +
                     std::to_string(acc[i].count) + ",\"type\":\"" + acc[i].type + "\"" + acc[i].minmax + "}";
            j += "]";
        }
        if (!body.empty()) j += "," + body;
        return j + "}";
    }

    std::string glb(const std::string& body) const {
        std::string js = json(body, false);
        while (js.size() % 4) js += ' ';
        std::string b = bin;
        while (b.size() % 4) b += '\0';
        auto u32le = [](uint32_t x) { std::string s(4, '\0'); for (int k = 0; k < 4; ++k) s[k] = (char)((x >> (8 * k)) & 255); return s; };
        uint32_t total = 12 + 8 + (uint32_t)js.size() + (b.empty() ? 0 : 8 + (uint32_t)b.size());
        std::string out = "glTF" + u32le(2) + u32le(total);
        out += u32le((uint32_t)js.size()) + u32le(0x4E4F534Au) + js;
        if (!b.empty()) out += u32le((uint32_t)b.size()) + u32le(0x004E4942u) + b;
        return out;
    }
};

// A triangles primitive: {"attributes":{...},"indices":..,"material":..,"mode":..}.
std::string prim(int pos, int nrm = -1, int idx = -1, int mat = -1, int mode = -1) {
    std::string p = "{\"attributes\":{\"POSITION\":" + std::to_string(pos);
    if (nrm >= 0) p += ",\"NORMAL\":" + std::to_string(nrm);
    p += "}";
    if (idx >= 0) p += ",\"indices\":" + std::to_string(idx);
    if (mat >= 0) p += ",\"material\":" + std::to_string(mat);
    if (mode >= 0) p += ",\"mode\":" + std::to_string(mode);
    return p + "}";
}

std::string write_file(const std::string& name, const std::string& content) {
    mlt_test::ensure_tmp_dir();
    std::string path = mlt_test::tmp_path(name);
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f << content;
    EXPECT_TRUE(f.good()) << path;
    return path;
}

Scene load(const std::string& path, const std::string& camera = "", int w = 0, int h = 0) {
    LoadOptions lo;
    lo.camera_name = camera;
    lo.width = w;
    lo.height = h;
    return load_gltf(path, lo);
}

// Loads and expects InputError whose message names the file and holds every `parts` string.
void expect_input_error(const std::string& path, std::initializer_list<const char*> parts, const std::string& camera = "") {
    try {
        load(path, camera);
        ADD_FAILURE() << path << ": loaded without an InputError";
    } catch (const InputError& e) {
        std::string m = e.what();
        EXPECT_NE(m.find(path), std::string::npos) << "message does not name the file: " << m;
        for (const char* p : parts) EXPECT_NE(m.find(p), std::string::npos) << "message lacks '" << p << "': " << m;
        EXPECT_EQ(m.find('\n'), std::string::npos) << "message is not one line: " << m;
    } catch (const std::exception& e) {
        ADD_FAILURE() << path << ": threw something other than InputError: " << e.what();
    }
}

bool has_warning(const Scene& s, const std::string& part) {
    for (const auto& w : s.warnings)
        if (w.find(part) != std::string::npos) return true;
    return false;
}

// Warnings other than the expected "no camera" one for camera-less test scenes.
std::vector<std::string> other_warnings(const Scene& s) {
    std::vector<std::string> r;
    for (const auto& w : s.warnings)
        if (w.find("no camera; using a default camera") == std::string::npos) r.push_back(w);
    return r;
}

std::string all_warnings(const Scene& s) {
    std::string r;
    for (const auto& w : s.warnings) r += "\n  " + w;
    return r;
}

void expect_vec(const float4& v, double x, double y, double z, const char* what, double tol = kTol) {
    EXPECT_NEAR(v.x, x, tol) << what;
    EXPECT_NEAR(v.y, y, tol) << what;
    EXPECT_NEAR(v.z, z, tol) << what;
}

float4 sub(const float4& a, const float4& b) { return make_float4(a.x - b.x, a.y - b.y, a.z - b.z, 0); }
float4 cross(const float4& a, const float4& b) {
    return make_float4(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x, 0);
}
float dot(const float4& a, const float4& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
float4 geometric_normal(const TriGeom& g) {
    float4 c = cross(sub(g.p1, g.p0), sub(g.p2, g.p0));
    float l = std::sqrt(dot(c, c));
    return make_float4(c.x / l, c.y / l, c.z / l, 0);
}

// A scene whose only purpose is to have one triangle and a light (for tests about other things).
const char* kLightMaterial = "\"materials\":[{\"emissiveFactor\":[1,1,1]}]";

const std::vector<float> kTri = {1, 0, 0, 0, 1, 0, 0, 0, 1};

}  // namespace

// ---------------------------------------------------------------- geometry

// Parent: T (1,2,3), R = 90 deg about +z, S (2,3,4). Child: matrix = translate (0.5,0,0) * rot 90 deg about +x.
// World vertices and normals are worked out by hand in the comments.
TEST(GltfGeometry, NodeHierarchyTrsAndMatrix) {
    Doc d;
    int pos = d.floats(kTri);
    const float r = (float)(1.0 / std::sqrt(2.0));
    int nrm = d.floats({1, 0, 0, r, r, 0, 0, 0, 1});
    const double s45 = std::sqrt(0.5);
    std::string body =
        "\"scene\":0,\"scenes\":[{\"nodes\":[0]}],"
        "\"nodes\":[{\"translation\":[1,2,3],\"rotation\":[0,0," + num(s45) + "," + num(s45) + "],\"scale\":[2,3,4],\"children\":[1]},"
        "{\"matrix\":[1,0,0,0, 0,0,1,0, 0,-1,0,0, 0.5,0,0,1],\"mesh\":0}],"
        "\"meshes\":[{\"primitives\":[" + prim(pos, nrm, -1, 0) + "]}]," + kLightMaterial;
    Scene s = load(write_file("hier.gltf", d.json(body, true)));
    ASSERT_EQ(s.tris.size(), 1u);
    ASSERT_EQ(s.shade.size(), 1u);
    // p = T + Rz(S (C p + (0.5,0,0))), C: (x,y,z) -> (x,-z,y), Rz: (x,y,z) -> (-y,x,z)
    expect_vec(s.tris[0].p0, 1, 5, 3, "p0");  // (1,0,0) -> (1.5,0,0) -> (3,0,0) -> (0,3,0)
    expect_vec(s.tris[0].p1, 1, 3, 7, "p1");  // (0,1,0) -> (0.5,0,1) -> (1,0,4) -> (0,1,4)
    expect_vec(s.tris[0].p2, 4, 3, 3, "p2");  // (0,0,1) -> (0.5,-1,0) -> (1,-3,0) -> (3,1,0)
    // n = normalise(Rz S^-1 C n): inverse transpose, not the plain linear part
    expect_vec(s.shade[0].n0, 0, 1, 0, "n0");
    const double q = 1.0 / std::sqrt(5.0);
    expect_vec(s.shade[0].n1, 0, 2 * q, q, "n1");  // (r,r,0) -> (r,0,r) -> (r/2,0,r/4) -> (0,r/2,r/4); plain L gives (0,1,2)/sqrt5
    expect_vec(s.shade[0].n2, 1, 0, 0, "n2");
    for (const float4* n : {&s.shade[0].n0, &s.shade[0].n1, &s.shade[0].n2}) EXPECT_NEAR(dot(*n, *n), 1.0, kTol);
    // the geometric normal (8,12,6)/sqrt(244) is the inverse-transpose image of the local (1,1,1)
    const double g = 1.0 / std::sqrt(244.0);
    expect_vec(geometric_normal(s.tris[0]), 8 * g, 12 * g, 6 * g, "geometric normal");
    EXPECT_TRUE(other_warnings(s).empty()) << all_warnings(s);
    // bounds cover the world vertices
    EXPECT_NEAR(s.bounds.lo[0], 1, kTol); EXPECT_NEAR(s.bounds.hi[0], 4, kTol);
    EXPECT_NEAR(s.bounds.lo[1], 3, kTol); EXPECT_NEAR(s.bounds.hi[1], 5, kTol);
    EXPECT_NEAR(s.bounds.lo[2], 3, kTol); EXPECT_NEAR(s.bounds.hi[2], 7, kTol);
}

TEST(GltfGeometry, MissingNormalGetsFaceNormal) {
    Doc d;
    int pos = d.floats(kTri);
    const double s45 = std::sqrt(0.5);
    std::string body =
        "\"nodes\":[{\"translation\":[1,2,3],\"rotation\":[0,0," + num(s45) + "," + num(s45) + "],\"scale\":[2,3,4],\"children\":[1]},"
        "{\"matrix\":[1,0,0,0, 0,0,1,0, 0,-1,0,0, 0.5,0,0,1],\"mesh\":0}],"
        "\"scenes\":[{\"nodes\":[0]}],\"meshes\":[{\"primitives\":[" + prim(pos, -1, -1, 0) + "]}]," + kLightMaterial;
    Scene s = load(write_file("nonormal.gltf", d.json(body, true)));
    ASSERT_EQ(s.tris.size(), 1u);
    const double g = 1.0 / std::sqrt(244.0);
    for (const float4* n : {&s.shade[0].n0, &s.shade[0].n1, &s.shade[0].n2}) expect_vec(*n, 8 * g, 12 * g, 6 * g, "face normal");
    EXPECT_TRUE(other_warnings(s).empty()) << all_warnings(s);
}

// Negative scale mirrors: winding must flip so cross(p1-p0, p2-p0) stays on the shading normal's side,
// and each vertex keeps its own normal.
TEST(GltfGeometry, MirroredNodeFlipsWinding) {
    Doc d;
    int pos = d.floats({0, 0, 0, 1, 0, 0, 0, 1, 0});
    const float a = 0.6f, b = 0.8f;  // unit normals tilted differently per vertex
    int nrm = d.floats({0, 0, 1, a, 0, b, 0, a, b});
    std::string body =
        "\"nodes\":[{\"scale\":[-1,1,1],\"mesh\":0},{\"translation\":[0,0,5],\"mesh\":0}],"
        "\"scenes\":[{\"nodes\":[0,1]}],\"meshes\":[{\"primitives\":[" + prim(pos, nrm, -1, 0) + "]}]," + kLightMaterial;
    Scene s = load(write_file("mirror.gltf", d.json(body, true)));
    ASSERT_EQ(s.tris.size(), 2u);
    for (int t = 0; t < 2; ++t) {
        const TriGeom& g = s.tris[t];
        const TriShade& sh = s.shade[t];
        float4 ng = geometric_normal(g);
        float4 ns = make_float4(sh.n0.x + sh.n1.x + sh.n2.x, sh.n0.y + sh.n1.y + sh.n2.y, sh.n0.z + sh.n1.z + sh.n2.z, 0);
        EXPECT_GT(dot(ng, ns), 0.0f) << "triangle " << t << ": geometric normal opposite the shading normal";
        EXPECT_GT(ng.z, 0.99f) << "triangle " << t;
        // every (position, normal) pair must be a mirrored/translated source pair
        const float4* P[3] = {&g.p0, &g.p1, &g.p2};
        const float4* N[3] = {&sh.n0, &sh.n1, &sh.n2};
        float sx = t == 0 ? -1.0f : 1.0f, tz = t == 0 ? 0.0f : 5.0f;
        const float src_p[3][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
        const float src_n[3][3] = {{0, 0, 1}, {a, 0, b}, {0, a, b}};
        int seen = 0;
        for (int k = 0; k < 3; ++k) {
            int match = -1;
            for (int j = 0; j < 3; ++j)
                if (std::fabs(P[k]->x - sx * src_p[j][0]) < kTol && std::fabs(P[k]->y - src_p[j][1]) < kTol && std::fabs(P[k]->z - tz - src_p[j][2]) < kTol) match = j;
            ASSERT_GE(match, 0) << "triangle " << t << " vertex " << k << " is not a source vertex";
            seen |= 1 << match;
            // the inverse transpose of diag(-1,1,1) is itself
            expect_vec(*N[k], sx * src_n[match][0], src_n[match][1], src_n[match][2], "normal follows its vertex");
        }
        EXPECT_EQ(seen, 7) << "triangle " << t << " does not use all three vertices";
    }
    // the mirrored triangle is the one whose order changed: (0,0,0), (0,1,0), (-1,0,0)
    expect_vec(s.tris[0].p1, 0, 1, 0, "mirrored p1");
    expect_vec(s.tris[0].p2, -1, 0, 0, "mirrored p2");
    expect_vec(s.tris[1].p1, 1, 0, 5, "unmirrored p1");
}

TEST(GltfGeometry, IndexedUint16Uint32AndNonIndexed) {
    Doc d;
    // a unit quad in z = 0 (4 vertices) and the same quad as 6 unshared vertices
    int quad = d.floats({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0});
    int qn = d.floats({0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1});
    int i16 = d.u16({0, 1, 2, 0, 2, 3});
    int i32 = d.u32({3, 0, 2, 2, 0, 1});
    int flat = d.floats({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 0, 0, 1, 1, 0, 0, 1, 0});
    std::string body =
        "\"nodes\":[{\"mesh\":0},{\"mesh\":1,\"translation\":[0,0,1]},{\"mesh\":2,\"translation\":[0,0,2]}],"
        "\"scenes\":[{\"nodes\":[0,1,2]}],\"meshes\":[{\"primitives\":[" + prim(quad, qn, i16, 0) + "]},{\"primitives\":[" +
        prim(quad, qn, i32, 0) + "]},{\"primitives\":[" + prim(flat, -1, -1, 0) + "]}]," + kLightMaterial;
    Scene s = load(write_file("indexed.gltf", d.json(body, true)));
    ASSERT_EQ(s.tris.size(), 6u);
    const float V[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
    const int expect_idx[3][6] = {{0, 1, 2, 0, 2, 3}, {3, 0, 2, 2, 0, 1}, {0, 1, 2, 0, 2, 3}};
    for (int m = 0; m < 3; ++m)
        for (int t = 0; t < 2; ++t) {
            const TriGeom& g = s.tris[2 * m + t];
            const float4* P[3] = {&g.p0, &g.p1, &g.p2};
            for (int k = 0; k < 3; ++k) {
                const float* v = V[expect_idx[m][3 * t + k]];
                std::string what = "mesh " + std::to_string(m) + " tri " + std::to_string(t) + " vertex " + std::to_string(k);
                expect_vec(*P[k], v[0], v[1], v[2] + m, what.c_str());
            }
            const TriShade& sh = s.shade[2 * m + t];
            for (const float4* n : {&sh.n0, &sh.n1, &sh.n2}) expect_vec(*n, 0, 0, 1, "normal");
            EXPECT_EQ(sh.material, 0);
        }
    EXPECT_TRUE(other_warnings(s).empty()) << all_warnings(s);
}

// Sparse accessors (glTF 2.0 §3.6.2.3): the listed elements of the base
// replace; without a bufferView the base is zeros.
TEST(GltfGeometry, SparseAccessorsReplaceListedElements) {
    Doc d;
    int base = d.floats({0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0});
    std::vector<uint16_t> which = {1, 3};
    std::vector<float> values = {2, 0, 5, 3, 3, 7};
    int vi = d.add_view(which.data(), which.size() * 2), vv = d.add_view(values.data(), values.size() * 4);
    std::string sparse = ",\"sparse\":{\"count\":2,\"indices\":{\"bufferView\":" + std::to_string(vi) +
                         ",\"componentType\":5123},\"values\":{\"bufferView\":" + std::to_string(vv) + "}}";
    d.acc[base].minmax += sparse;
    int idx = d.u32({0, 1, 2, 1, 3, 2});
    // The same edits on an accessor with no bufferView: zeros, then the values.
    std::vector<float> zvals = {1, 0, 0, 0, 0, 1};
    std::vector<uint8_t> zwhich = {1, 2};
    int zvi = d.add_view(zwhich.data(), 2), zvv = d.add_view(zvals.data(), zvals.size() * 4);
    d.acc.push_back({-1, 0, 5126, 3, "VEC3", ",\"sparse\":{\"count\":2,\"indices\":{\"bufferView\":" + std::to_string(zvi) +
                     ",\"componentType\":5121},\"values\":{\"bufferView\":" + std::to_string(zvv) + "}}"});
    int zero_base = (int)d.acc.size() - 1;
    std::string body = "\"nodes\":[{\"mesh\":0}],\"scenes\":[{\"nodes\":[0]}],\"meshes\":[{\"primitives\":[" +
                       prim(base, -1, idx, 0) + "," + prim(zero_base, -1, -1, 0) + "]}]," + kLightMaterial;
    std::string json = d.json(body, true);
    // Doc writes "bufferView":-1 for the zero base; the spec spells it by omission.
    for (size_t at; (at = json.find("\"bufferView\":-1,")) != std::string::npos;) json.erase(at, 16);
    Scene s = load(write_file("sparse.gltf", json));
    ASSERT_EQ(s.tris.size(), 3u);
    expect_vec(s.tris[0].p0, 0, 0, 0, "kept");
    expect_vec(s.tris[0].p1, 2, 0, 5, "replaced element 1");
    expect_vec(s.tris[1].p1, 3, 3, 7, "replaced element 3");
    expect_vec(s.tris[1].p2, 0, 1, 0, "kept element 2");
    expect_vec(s.tris[2].p0, 0, 0, 0, "zero base");
    expect_vec(s.tris[2].p1, 1, 0, 0, "zero base, replaced");
    expect_vec(s.tris[2].p2, 0, 0, 1, "zero base, replaced");
    // A sparse index past the accessor's count is an error naming it.
    which[1] = 9;
    Doc bad = d;
    std::memcpy(&bad.bin[bad.views[vi].offset], which.data(), 4);
    std::string bj = bad.json(body, true);
    for (size_t at; (at = bj.find("\"bufferView\":-1,")) != std::string::npos;) bj.erase(at, 16);
    expect_input_error(write_file("sparse_bad.gltf", bj), {"sparse", "index 9"});
}

// COLOR_0 multiplies the base colour: stored per vertex (10 bits per channel,
// linear), RGB or RGBA, floats or normalised integers.
TEST(GltfGeometry, VertexColorsAreKept) {
    Doc d;
    int pos = d.floats({0, 0, 0, 1, 0, 0, 0, 1, 0});
    int colf = d.floats({1, 0, 0, 1, 0, 0.5f, 0, 1, 0, 0, 1, 0.25f}, 4);
    std::vector<uint8_t> c8 = {255, 0, 0, 0, 255, 0, 51, 102, 255};
    int v8 = d.add_view(c8.data(), c8.size());
    d.acc.push_back({v8, 0, 5121, 3, "VEC3", ",\"normalized\":true"});
    int colb = (int)d.acc.size() - 1;
    auto prim_c = [&](int c) {
        return "{\"attributes\":{\"POSITION\":" + std::to_string(pos) + ",\"COLOR_0\":" + std::to_string(c) + "},\"material\":0}";
    };
    std::string body = "\"nodes\":[{\"mesh\":0}],\"scenes\":[{\"nodes\":[0]}],\"meshes\":[{\"primitives\":[" + prim_c(colf) +
                       "," + prim_c(colb) + "]}]," + kLightMaterial;
    Scene s = load(write_file("colors.gltf", d.json(body, true)));
    ASSERT_EQ(s.tris.size(), 2u);
    EXPECT_TRUE(s.vertex_colors);
    EXPECT_NE(s.features().defines().find("HAS_VERTEX_COLORS"), std::string::npos);
    auto rgb = [](float w) {
        uint32_t b = as_uint(w);
        return std::array<double, 3>{(b & 1023) / 1023.0, ((b >> 10) & 1023) / 1023.0, ((b >> 20) & 1023) / 1023.0};
    };
    const double want[2][3][3] = {{{1, 0, 0}, {0, 0.5, 0}, {0, 0, 1}}, {{1, 0, 0}, {0, 1, 0}, {0.2, 0.4, 1}}};
    for (int t = 0; t < 2; ++t) {
        const float ws[3] = {s.shade[t].n0.w, s.shade[t].n1.w, s.shade[t].n2.w};
        for (int k = 0; k < 3; ++k)
            for (int c = 0; c < 3; ++c) EXPECT_NEAR(rgb(ws[k])[c], want[t][k][c], 0.6 / 1023) << "tri " << t << " vertex " << k;
    }
    // Without COLOR_0 every vertex is white and the program leaves colours out.
    Doc plain;
    int p2 = plain.floats({0, 0, 0, 1, 0, 0, 0, 1, 0});
    Scene w = load(write_file("nocolors.gltf", plain.json("\"nodes\":[{\"mesh\":0}],\"scenes\":[{\"nodes\":[0]}],\"meshes\":[{\"primitives\":[" +
                                                          prim(p2, -1, -1, 0) + "]}]," + kLightMaterial, true)));
    EXPECT_FALSE(w.vertex_colors);
    EXPECT_EQ(as_uint(w.shade[0].n1.w), VERTEX_WHITE);
}

// ---------------------------------------------------------------- materials

TEST(GltfMaterials, FactorsAndExtensions) {
    Doc d;
    int pos = d.floats(kTri);
    std::string mats =
        "\"materials\":["
        // 0: base colour, metallic/roughness, emissive x strength
        "{\"name\":\"glow\",\"pbrMetallicRoughness\":{\"baseColorFactor\":[0.1,0.2,0.3,0.4],\"metallicFactor\":0.25,\"roughnessFactor\":0.5},"
        "\"emissiveFactor\":[1,0.5,0.25],\"extensions\":{\"KHR_materials_emissive_strength\":{\"emissiveStrength\":4}}},"
        // 1: specular, transmission + ior, volume with thickness, roughness 0
        "{\"name\":\"glass\",\"pbrMetallicRoughness\":{\"metallicFactor\":0,\"roughnessFactor\":0},"
        "\"extensions\":{\"KHR_materials_specular\":{\"specularFactor\":0.3,\"specularColorFactor\":[0.9,0.8,0.7]},"
        "\"KHR_materials_transmission\":{\"transmissionFactor\":0.75},\"KHR_materials_ior\":{\"ior\":1.33},"
        "\"KHR_materials_volume\":{\"thicknessFactor\":0.5}}},"
        // 2: transmission without volume (thin), glTF defaults otherwise
        "{\"name\":\"film\",\"extensions\":{\"KHR_materials_transmission\":{\"transmissionFactor\":1}}},"
        // 3: volume with thickness 0 is still thin
        "{\"name\":\"zero\",\"extensions\":{\"KHR_materials_volume\":{\"thicknessFactor\":0}}}"
        "]";
    std::string body =
        "\"extensionsUsed\":[\"KHR_materials_emissive_strength\",\"KHR_materials_specular\",\"KHR_materials_transmission\","
        "\"KHR_materials_ior\",\"KHR_materials_volume\"],"
        "\"nodes\":[{\"mesh\":0}],\"scenes\":[{\"nodes\":[0]}],\"meshes\":[{\"primitives\":[" + prim(pos, -1, -1, 0) + "," +
        prim(pos, -1, -1, 1) + "," + prim(pos, -1, -1, 2) + "," + prim(pos, -1, -1, 3) + "," + prim(pos) + "]}]," + mats;
    Scene s = load(write_file("materials.gltf", d.json(body, true)));
    EXPECT_TRUE(other_warnings(s).empty()) << all_warnings(s);
    ASSERT_EQ(s.materials.size(), 5u);  // four + the default
    ASSERT_EQ(s.material_names.size(), 5u);
    EXPECT_EQ(s.material_names[0], "glow");
    EXPECT_EQ(s.material_names[1], "glass");

    const Material& m0 = s.materials[0];
    EXPECT_NEAR(m0.base_color.x, 0.1, kTol); EXPECT_NEAR(m0.base_color.y, 0.2, kTol);
    EXPECT_NEAR(m0.base_color.z, 0.3, kTol); EXPECT_NEAR(m0.base_color.w, 0.4, kTol);
    EXPECT_NEAR(m0.metallic, 0.25, kTol);
    EXPECT_NEAR(m0.roughness, 0.5, kTol);
    expect_vec(m0.emission, 4, 2, 1, "emission = factor * strength");
    expect_vec(m0.specular_color, 1, 1, 1, "default specular colour");
    EXPECT_NEAR(m0.specular_color.w, 1, kTol);
    EXPECT_NEAR(m0.transmission, 0, kTol);
    EXPECT_NEAR(m0.ior, 1.5, kTol);
    EXPECT_FALSE(m0.flags & MATF_DELTA);
    EXPECT_TRUE(m0.flags & MATF_THIN);
    EXPECT_EQ(m0.base_color_tex, -1);

    const Material& m1 = s.materials[1];
    expect_vec(m1.specular_color, 0.9, 0.8, 0.7, "specularColorFactor");
    EXPECT_NEAR(m1.specular_color.w, 0.3, kTol);
    EXPECT_NEAR(m1.transmission, 0.75, kTol);
    EXPECT_NEAR(m1.ior, 1.33, kTol);
    EXPECT_NEAR(m1.metallic, 0, kTol);
    EXPECT_NEAR(m1.roughness, 0, kTol);
    EXPECT_FALSE(m1.flags & MATF_THIN) << "thicknessFactor > 0 means a volume";
    EXPECT_TRUE(m1.flags & MATF_DELTA) << "roughness 0 is a delta lobe";
    expect_vec(m1.emission, 0, 0, 0, "no emission");
    expect_vec(m1.base_color, 1, 1, 1, "default base colour");

    const Material& m2 = s.materials[2];
    EXPECT_NEAR(m2.transmission, 1, kTol);
    EXPECT_TRUE(m2.flags & MATF_THIN) << "no KHR_materials_volume: thin-walled";
    EXPECT_FALSE(m2.flags & MATF_DELTA);
    EXPECT_NEAR(m2.metallic, 1, kTol);   // glTF defaults
    EXPECT_NEAR(m2.roughness, 1, kTol);
    EXPECT_TRUE(s.materials[3].flags & MATF_THIN) << "thicknessFactor 0 is thin";

    // primitive without a material -> the default at the end
    ASSERT_EQ(s.shade.size(), 5u);
    for (int i = 0; i < 4; ++i) EXPECT_EQ(s.shade[i].material, i);
    EXPECT_EQ(s.shade[4].material, 4);
    EXPECT_EQ(s.material_names[4], "(default)");
    // emissive strength reaches the area light
    ASSERT_GE(s.shade[0].emitter, 0);
    expect_vec(s.lights[s.shade[0].emitter].radiance, 4, 2, 1, "area light radiance");
}

// ---------------------------------------------------------------- lights

TEST(GltfLights, PunctualOnTransformedNodes) {
    Doc d;
    int pos = d.floats(kTri);
    const double s45 = std::sqrt(0.5);
    std::string body =
        "\"extensionsUsed\":[\"KHR_lights_punctual\"],"
        "\"extensions\":{\"KHR_lights_punctual\":{\"lights\":["
        "{\"type\":\"point\",\"color\":[1,0.5,0.25],\"intensity\":8},"
        "{\"type\":\"spot\",\"intensity\":3,\"spot\":{\"innerConeAngle\":0.3,\"outerConeAngle\":0.6}},"
        "{\"type\":\"directional\",\"color\":[0.5,0.5,1],\"intensity\":2},"
        "{\"type\":\"spot\",\"spot\":{}}]}},"
        "\"nodes\":["
        "{\"mesh\":0},"
        // 1: point at parent (1,0,0) + child (0,5,0)
        "{\"translation\":[1,0,0],\"children\":[2]},{\"translation\":[0,5,0],\"extensions\":{\"KHR_lights_punctual\":{\"light\":0}}},"
        // 3: spot, parent T(0,2,0) Rx(90) S(1,1,3), child T(1,0,0): position (1,2,0), -z -> +y
        "{\"translation\":[0,2,0],\"rotation\":[" + num(s45) + ",0,0," + num(s45) + "],\"scale\":[1,1,3],\"children\":[4]},"
        "{\"translation\":[1,0,0],\"extensions\":{\"KHR_lights_punctual\":{\"light\":1}}},"
        // 5: directional, Ry(90): -z -> -x
        "{\"rotation\":[0," + num(s45) + ",0," + num(s45) + "],\"extensions\":{\"KHR_lights_punctual\":{\"light\":2}}},"
        // 6: spot with the default cone, untransformed
        "{\"extensions\":{\"KHR_lights_punctual\":{\"light\":3}}}],"
        "\"scenes\":[{\"nodes\":[0,1,3,5,6]}],\"meshes\":[{\"primitives\":[" + prim(pos) + "]}]";
    Scene s = load(write_file("punctual.gltf", d.json(body, true)));
    EXPECT_TRUE(other_warnings(s).empty()) << all_warnings(s);
    ASSERT_EQ(s.lights.size(), 4u);
    const Light& pt = s.lights[0];
    EXPECT_EQ(pt.type, LIGHT_POINT);
    expect_vec(pt.p0, 1, 5, 0, "point position");
    expect_vec(pt.radiance, 8, 4, 2, "point intensity");

    const Light& sp = s.lights[1];
    EXPECT_EQ(sp.type, LIGHT_SPOT);
    expect_vec(sp.p0, 1, 2, 0, "spot position");
    expect_vec(sp.axis, 0, 1, 0, "spot direction of travel (node -z, normalised)");
    EXPECT_NEAR(sp.cos_inner, std::cos(0.3), kTol);
    EXPECT_NEAR(sp.cos_outer, std::cos(0.6), kTol);
    expect_vec(sp.radiance, 3, 3, 3, "spot intensity");

    const Light& dl = s.lights[2];
    EXPECT_EQ(dl.type, LIGHT_DIRECTIONAL);
    expect_vec(dl.p0, -1, 0, 0, "directional direction of travel");
    expect_vec(dl.radiance, 1, 1, 2, "directional irradiance");

    const Light& sd = s.lights[3];
    EXPECT_EQ(sd.type, LIGHT_SPOT);
    expect_vec(sd.axis, 0, 0, -1, "untransformed spot points down -z");
    EXPECT_NEAR(sd.cos_inner, 1.0, kTol);
    EXPECT_NEAR(sd.cos_outer, std::cos(M_PI / 4), kTol);
    for (const auto& sh : s.shade) EXPECT_EQ(sh.emitter, -1);
}

TEST(GltfLights, EmissiveTrianglesBecomeAreaLights) {
    Doc d;
    // triangle 0: area 0.5 in z=0 facing +z; triangle 1: area 2 in z=1 facing -z (normals say so);
    // triangle 2: not emissive
    int p0 = d.floats({0, 0, 0, 1, 0, 0, 0, 1, 0});
    int p1 = d.floats({0, 0, 1, 2, 0, 1, 0, 2, 1});
    int n1 = d.floats({0, 0, -1, 0, 0, -1, 0, 0, -1});
    std::string body =
        "\"nodes\":[{\"mesh\":0}],\"scenes\":[{\"nodes\":[0]}],\"meshes\":[{\"primitives\":[" + prim(p0, -1, -1, 0) + "," +
        prim(p1, n1, -1, 1) + "," + prim(p0, -1, -1, 2) + "]}],"
        "\"materials\":[{\"emissiveFactor\":[1,1,1]},{\"emissiveFactor\":[0.5,0.25,1]},{\"emissiveFactor\":[0,0,0]}]";
    Scene s = load(write_file("area.gltf", d.json(body, true)));
    EXPECT_TRUE(other_warnings(s).empty()) << all_warnings(s);
    ASSERT_EQ(s.tris.size(), 3u);
    ASSERT_EQ(s.lights.size(), 2u);
    EXPECT_EQ(s.shade[2].emitter, -1);
    const double expect_area[2] = {0.5, 2.0};
    const double expect_nz[2] = {1, -1};
    const double expect_le[2][3] = {{1, 1, 1}, {0.5, 0.25, 1}};
    for (int t = 0; t < 2; ++t) {
        int e = s.shade[t].emitter;
        ASSERT_GE(e, 0) << "triangle " << t;
        ASSERT_LT(e, (int)s.lights.size());
        const Light& l = s.lights[e];
        EXPECT_EQ(l.type, LIGHT_AREA);
        expect_vec(l.p0, s.tris[t].p0.x, s.tris[t].p0.y, s.tris[t].p0.z, "area p0");
        expect_vec(l.p1, s.tris[t].p1.x, s.tris[t].p1.y, s.tris[t].p1.z, "area p1");
        expect_vec(l.p2, s.tris[t].p2.x, s.tris[t].p2.y, s.tris[t].p2.z, "area p2");
        EXPECT_NEAR(l.area, expect_area[t], kTol);
        expect_vec(l.axis, 0, 0, expect_nz[t], "emitting side follows the normals");
        expect_vec(l.radiance, expect_le[t][0], expect_le[t][1], expect_le[t][2], "radiance");
    }
    EXPECT_NE(s.shade[0].emitter, s.shade[1].emitter);
    // pick probability proportional to power = area * luminance(radiance)
    auto lum = [](double r, double g, double b) { return 0.2126 * r + 0.7152 * g + 0.0722 * b; };
    double w0 = 0.5 * lum(1, 1, 1), w1 = 2.0 * lum(0.5, 0.25, 1);
    EXPECT_NEAR(s.lights[s.shade[0].emitter].pmf, w0 / (w0 + w1), kTol);
    EXPECT_NEAR(s.lights[s.shade[1].emitter].pmf, w1 / (w0 + w1), kTol);
}

TEST(GltfLights, PickProbabilitiesSumToOne) {
    Doc d;
    int pos = d.floats(kTri);
    std::string body =
        "\"extensions\":{\"KHR_lights_punctual\":{\"lights\":[{\"type\":\"point\",\"intensity\":1},{\"type\":\"point\",\"intensity\":3},"
        "{\"type\":\"spot\",\"intensity\":5,\"spot\":{}},{\"type\":\"directional\",\"intensity\":0.5}]}},"
        "\"nodes\":[{\"mesh\":0},{\"mesh\":0,\"translation\":[0,0,3],\"scale\":[2,2,2]},"
        "{\"extensions\":{\"KHR_lights_punctual\":{\"light\":0}}},{\"extensions\":{\"KHR_lights_punctual\":{\"light\":1}}},"
        "{\"extensions\":{\"KHR_lights_punctual\":{\"light\":2}}},{\"extensions\":{\"KHR_lights_punctual\":{\"light\":3}}}],"
        "\"scenes\":[{\"nodes\":[0,1,2,3,4,5]}],\"meshes\":[{\"primitives\":[" + prim(pos, -1, -1, 0) + "]}]," + kLightMaterial;
    Scene s = load(write_file("pmf.gltf", d.json(body, true)));
    ASSERT_EQ(s.lights.size(), 6u);  // 2 area + 4 punctual
    ASSERT_EQ(s.light_cdf.size(), s.lights.size());
    EXPECT_EQ(s.lights[0].type, LIGHT_AREA);
    EXPECT_EQ(s.lights[1].type, LIGHT_AREA);
    EXPECT_EQ(s.lights[2].type, LIGHT_POINT);
    EXPECT_EQ(s.lights[5].type, LIGHT_DIRECTIONAL);
    double sum = 0;
    for (size_t i = 0; i < s.lights.size(); ++i) {
        EXPECT_GT(s.lights[i].pmf, 0.0f) << "light " << i;
        sum += s.lights[i].pmf;
        EXPECT_NEAR(s.light_cdf[i], sum, kTol) << "cdf " << i;
        if (i) EXPECT_GE(s.light_cdf[i], s.light_cdf[i - 1]);
    }
    EXPECT_NEAR(sum, 1.0, kTol);
    EXPECT_EQ(s.light_cdf.back(), 1.0f);
    // same-kind lights: probability proportional to power (area x4, intensity x3)
    EXPECT_NEAR(s.lights[1].pmf / s.lights[0].pmf, 4.0, 1e-4);
    EXPECT_NEAR(s.lights[3].pmf / s.lights[2].pmf, 3.0, 1e-4);
}

// ---------------------------------------------------------------- camera

namespace {
// Two perspective cameras (nodes camA/camB, cameras lensA/lensB), optionally an orthographic one first.
std::string camera_doc(bool ortho_first) {
    Doc d;
    int pos = d.floats(kTri);
    const double s45 = std::sqrt(0.5);
    std::string body =
        "\"cameras\":[{\"name\":\"lensA\",\"type\":\"perspective\",\"perspective\":{\"yfov\":0.8,\"znear\":0.1,\"aspectRatio\":2}},"
        "{\"name\":\"lensB\",\"type\":\"perspective\",\"perspective\":{\"yfov\":1.2,\"znear\":0.1}},"
        "{\"name\":\"flat\",\"type\":\"orthographic\",\"orthographic\":{\"xmag\":1,\"ymag\":1,\"znear\":0.1,\"zfar\":10}}],"
        "\"nodes\":[{\"mesh\":0},"
        // 1 -> 2: parent T(0,1,5) Ry(90), child T(0,0,2): position (2,1,5), forward -x
        "{\"translation\":[0,1,5],\"rotation\":[0," + num(s45) + ",0," + num(s45) + "],\"children\":[2]},"
        "{\"name\":\"camA\",\"camera\":0,\"translation\":[0,0,2]},"
        "{\"name\":\"camB\",\"camera\":1,\"translation\":[0,0,9]},"
        "{\"name\":\"ortho\",\"camera\":2}],"
        "\"scenes\":[{\"nodes\":[" + std::string(ortho_first ? "4," : "") + "0,1,3]}],"
        "\"meshes\":[{\"primitives\":[" + prim(pos, -1, -1, 0) + "]}]," + kLightMaterial;
    return d.json(body, true);
}
}  // namespace

TEST(GltfCamera, FirstPerspectiveCamera) {
    Scene s = load(write_file("camera.gltf", camera_doc(false)));
    EXPECT_TRUE(s.has_camera);
    EXPECT_TRUE(s.warnings.empty()) << all_warnings(s);
    const Camera& c = s.camera;
    expect_vec(c.position, 2, 1, 5, "camera position");
    expect_vec(c.forward, -1, 0, 0, "camera forward = node -z");
    expect_vec(c.up, 0, 1, 0, "camera up");
    EXPECT_NEAR(std::fabs(dot(c.right, c.forward)) + std::fabs(dot(c.right, c.up)), 0, kTol);
    expect_vec(c.right, 0, 0, -1, "camera right = forward x up");
    EXPECT_NEAR(c.tan_half_fov_y, std::tan(0.4), kTol);
    // aspectRatio 2 with no size given: 512 x 256
    EXPECT_EQ(c.width, 512);
    EXPECT_EQ(c.height, 256);
    EXPECT_NEAR(c.aspect, 2.0, kTol);
    Scene s2 = load(write_file("camera.gltf", camera_doc(false)), "", 100, 0);
    EXPECT_EQ(s2.camera.width, 100);
    EXPECT_EQ(s2.camera.height, 50);
}

TEST(GltfCamera, OrthographicCameraIsUsed) {
    Scene s = load(write_file("camera_ortho.gltf", camera_doc(true)));
    EXPECT_TRUE(s.has_camera);
    EXPECT_TRUE(s.warnings.empty()) << all_warnings(s);
    EXPECT_EQ(s.camera.orthographic, 1);
    EXPECT_NEAR(s.camera.tan_half_fov_y, 1.0, kTol) << "ymag";
    expect_vec(s.camera.position, 0, 0, 0, "the ortho node");
    EXPECT_EQ(s.camera.width, 512);
    EXPECT_EQ(s.camera.height, 512) << "xmag / ymag = 1";
    // Parallel rays: every film position gives the forward direction, from
    // origins spread over the 2 x 2 view.
    float3 o0, o1;
    float3 d0 = camera_ray(s.camera, 0, 0, &o0), d1 = camera_ray(s.camera, 512, 512, &o1);
    EXPECT_NEAR(d0.z, -1, kTol); EXPECT_NEAR(d1.z, -1, kTol);
    EXPECT_NEAR(o0.x, -1, 1e-4); EXPECT_NEAR(o0.y, 1, 1e-4);
    EXPECT_NEAR(o1.x, 1, 1e-4); EXPECT_NEAR(o1.y, -1, 1e-4);
}

TEST(GltfCamera, SelectByNodeOrCameraName) {
    std::string path = write_file("camera_named.gltf", camera_doc(false));
    for (const char* name : {"camB", "lensB"}) {
        Scene s = load(path, name);
        EXPECT_TRUE(s.has_camera) << name;
        expect_vec(s.camera.position, 0, 0, 9, name);
        expect_vec(s.camera.forward, 0, 0, -1, name);
        EXPECT_NEAR(s.camera.tan_half_fov_y, std::tan(0.6), kTol) << name;
    }
    Scene a = load(path, "camA");
    expect_vec(a.camera.position, 2, 1, 5, "camA");
    // By index in the file's cameras: 1 is lensB, 0 lensA.
    Scene b = load(path, "1");
    expect_vec(b.camera.position, 0, 0, 9, "camera 1");
    Scene z = load(path, "0");
    expect_vec(z.camera.position, 2, 1, 5, "camera 0");
}

TEST(GltfCamera, MissingNamedCameraThrows) {
    std::string path = write_file("camera_missing.gltf", camera_doc(false));
    expect_input_error(path, {"'nope'", "camera"}, "nope");
    // a camera on a node outside the scene cannot be selected, by name or index
    expect_input_error(path, {"'ortho'"}, "ortho");
    expect_input_error(path, {"'2'"}, "2");
}

TEST(GltfCamera, NoCameraUsesDefaultAndWarns) {
    Doc d;
    int pos = d.floats({-1, -1, 0, 1, -1, 0, 1, 1, 0});
    std::string body = "\"nodes\":[{\"mesh\":0}],\"scenes\":[{\"nodes\":[0]}],\"meshes\":[{\"primitives\":[" + prim(pos, -1, -1, 0) + "]}]," + kLightMaterial;
    Scene s = load(write_file("nocamera.gltf", d.json(body, true)), "", 64, 32);
    EXPECT_FALSE(s.has_camera);
    EXPECT_TRUE(has_warning(s, "no camera")) << all_warnings(s);
    EXPECT_EQ(s.warnings.size(), 1u) << all_warnings(s);
    // Elevated three-quarter view: above, in front (+z) and to the right (+x)
    // of the centre, looking at it, with every corner of the bounds in view.
    EXPECT_GT(s.camera.position.x, 0.5f);
    EXPECT_GT(s.camera.position.y, 0.5f);
    EXPECT_GT(s.camera.position.z, 1.0f);
    const Camera& c = s.camera;
    float to_centre[3] = {-c.position.x, -c.position.y, -c.position.z};
    float lc = std::sqrt(to_centre[0] * to_centre[0] + to_centre[1] * to_centre[1] + to_centre[2] * to_centre[2]);
    expect_vec(c.forward, to_centre[0] / lc, to_centre[1] / lc, to_centre[2] / lc, "looks at the centre");
    EXPECT_NEAR(c.right.y, 0, kTol) << "level horizon";
    for (float x : {-1.0f, 1.0f})
        for (float y : {-1.0f, 1.0f}) {
            float v[3] = {x - c.position.x, y - c.position.y, -c.position.z};
            float z = v[0] * c.forward.x + v[1] * c.forward.y + v[2] * c.forward.z;
            float sx = (v[0] * c.right.x + v[1] * c.right.y + v[2] * c.right.z) / z;
            float sy = (v[0] * c.up.x + v[1] * c.up.y + v[2] * c.up.z) / z;
            EXPECT_LT(std::fabs(sx), c.tan_half_fov_y * 2.0f) << "corner " << x << "," << y << " in view (aspect 2)";
            EXPECT_LT(std::fabs(sy), c.tan_half_fov_y) << "corner " << x << "," << y << " in view";
        }
    EXPECT_EQ(s.camera.width, 64);
    EXPECT_EQ(s.camera.height, 32);
    EXPECT_NEAR(s.camera.aspect, 2.0, kTol);
}

// ---------------------------------------------------------------- GLB

TEST(GltfGlb, SameGeometryAsGltf) {
    Doc d;
    int pos = d.floats({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0});
    int nrm = d.floats({0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1});
    int idx = d.u16({0, 1, 2, 0, 2, 3, 0, 1, 2});  // 18 bytes: the BIN chunk needs padding
    d.acc[idx].count = 6;
    std::string body = "\"nodes\":[{\"mesh\":0,\"translation\":[1,2,3]}],\"scenes\":[{\"nodes\":[0]}],"
                       "\"meshes\":[{\"primitives\":[" + prim(pos, nrm, idx, 0) + "]}]," + kLightMaterial;
    ASSERT_NE(d.bin.size() % 4, 0u) << "the test wants an unpadded buffer";
    Scene a = load(write_file("same.gltf", d.json(body, true)));
    std::string glb = d.glb(body);
    ASSERT_EQ(glb.size() % 4, 0u);
    for (const char* name : {"same.glb", "glb_named.gltf"}) {  // detected by content, not extension
        Scene b = load(write_file(name, glb));
        ASSERT_EQ(b.tris.size(), a.tris.size()) << name;
        ASSERT_EQ(a.tris.size(), 2u);
        EXPECT_EQ(0, std::memcmp(a.tris.data(), b.tris.data(), a.tris.size() * sizeof(TriGeom))) << name;
        for (size_t i = 0; i < a.shade.size(); ++i) {
            expect_vec(b.shade[i].n0, a.shade[i].n0.x, a.shade[i].n0.y, a.shade[i].n0.z, name);
            EXPECT_EQ(b.shade[i].material, a.shade[i].material);
            EXPECT_EQ(b.shade[i].emitter, a.shade[i].emitter);
        }
        EXPECT_EQ(b.lights.size(), a.lights.size()) << name;
        EXPECT_TRUE(other_warnings(b).empty()) << name << all_warnings(b);
    }
    expect_vec(a.tris[1].p2, 1, 3, 3, "translated vertex 3");
}

// ---------------------------------------------------------------- bad input

TEST(GltfErrors, MissingFile) {
    std::string path = mlt_test::tmp_path("does_not_exist.gltf");
    std::remove(path.c_str());
    expect_input_error(path, {"cannot open"});
}

TEST(GltfErrors, MalformedJson) {
    expect_input_error(write_file("malformed.gltf", "{\"asset\":{\"version\":\"2.0\"},\"nodes\":[{\"mesh\":0,]"), {"not a valid glTF"});
    expect_input_error(write_file("empty.gltf", ""), {"not a valid glTF"});
}

TEST(GltfErrors, BufferViewToMissingBuffer) {
    Doc d;
    int pos = d.floats(kTri);
    d.views[d.acc[pos].view].buffer = 5;
    std::string body = "\"nodes\":[{\"mesh\":0}],\"scenes\":[{\"nodes\":[0]}],\"meshes\":[{\"primitives\":[" + prim(pos) + "]}]";
    expect_input_error(write_file("badbuffer.gltf", d.json(body, true)), {"buffer 5", "does not exist", "POSITION"});
}

TEST(GltfErrors, AccessorPastBufferView) {
    Doc d;
    int pos = d.floats(kTri);
    d.acc[pos].count = 4;  // the view holds 3 vertices
    d.acc[pos].minmax.clear();
    std::string body = "\"nodes\":[{\"mesh\":0}],\"scenes\":[{\"nodes\":[0]}],\"meshes\":[{\"primitives\":[" + prim(pos) + "]}]";
    expect_input_error(write_file("pastview.gltf", d.json(body, true)), {"accessor 0", "reads bytes up to"});
    // within the buffer but past the view: the view covers only the first two vertices
    Doc e;
    int p2 = e.floats(kTri);
    e.views[e.acc[p2].view].length = 24;
    std::string body2 = "\"nodes\":[{\"mesh\":0}],\"scenes\":[{\"nodes\":[0]}],\"meshes\":[{\"primitives\":[" + prim(p2) + "]}]";
    expect_input_error(write_file("pastview2.gltf", e.json(body2, true)), {"accessor 0", "reads bytes up to"});
    // a byteOffset into the view that pushes the end past it
    Doc f;
    int p3 = f.floats(kTri);
    f.acc[p3].offset = 4;
    std::string body3 = "\"nodes\":[{\"mesh\":0}],\"scenes\":[{\"nodes\":[0]}],\"meshes\":[{\"primitives\":[" + prim(p3) + "]}]";
    expect_input_error(write_file("pastview3.gltf", f.json(body3, true)), {"accessor 0", "reads bytes up to"});
}

// A count so large that allocating for it first would fail (or exhaust memory) must still be an InputError.
TEST(GltfErrors, HugeAccessorCount) {
    for (const char* count : {"1000000000000", "6148914691236517206"}) {  // 1e12; (2^64 + 2) / 3
        Doc d;
        int pos = d.floats(kTri);
        d.acc[pos].minmax.clear();
        std::string body = "\"nodes\":[{\"mesh\":0}],\"scenes\":[{\"nodes\":[0]}],\"meshes\":[{\"primitives\":[" + prim(pos) + "]}]";
        std::string j = d.json(body, true);
        size_t at = j.find("\"count\":3");
        ASSERT_NE(at, std::string::npos);
        j.replace(at, 9, std::string("\"count\":") + count);
        expect_input_error(write_file("hugecount.gltf", j), {"accessor 0"});
    }
}

// Indices that point at nothing are errors naming the index (glTF validator).
TEST(GltfErrors, DanglingIndicesAreErrors) {
    Doc d;
    int pos = d.floats(kTri);
    auto doc = [&](const std::string& mesh_prim, const std::string& extra) {
        return d.json("\"nodes\":[{\"mesh\":0}" + extra + "],\"scenes\":[{\"nodes\":[0" +
                          std::string(extra.empty() ? "" : ",1") + "]}],\"meshes\":[{\"primitives\":[" + mesh_prim + "]}]," +
                          kLightMaterial,
                      true);
    };
    expect_input_error(write_file("dangling_material.gltf", doc(prim(pos, -1, -1, 7), "")), {"material 7", "does not exist"});
    expect_input_error(write_file("dangling_accessor.gltf", doc(prim(41), "")), {"accessor 41", "does not exist"});
    expect_input_error(write_file("dangling_node.gltf", doc(prim(pos, -1, -1, 0), ",{\"children\":[9]}")), {"node 9", "does not exist"});
    expect_input_error(write_file("dangling_camera.gltf", doc(prim(pos, -1, -1, 0), ",{\"camera\":3}")), {"camera 3", "does not exist"});
}

TEST(GltfErrors, IndexOutOfRange) {
    Doc d;
    int pos = d.floats(kTri);
    int idx = d.u32({0, 1, 3});
    std::string body = "\"nodes\":[{\"mesh\":0}],\"scenes\":[{\"nodes\":[0]}],\"meshes\":[{\"primitives\":[" + prim(pos, -1, idx) + "]}]";
    expect_input_error(write_file("badindex.gltf", d.json(body, true)), {"index 3 out of range", "3 vertices"});
}

TEST(GltfErrors, NoTriangles) {
    Doc d;
    std::string body = "\"nodes\":[{\"name\":\"empty\"}],\"scenes\":[{\"nodes\":[0]}]";
    expect_input_error(write_file("notris.gltf", d.json(body, true)), {"no triangles"});
}

TEST(GltfErrors, PointsPrimitiveSkippedWithWarning) {
    Doc d;
    int pos = d.floats(kTri);
    std::string body = "\"nodes\":[{\"mesh\":0}],\"scenes\":[{\"nodes\":[0]}],\"meshes\":[{\"primitives\":[" + prim(pos, -1, -1, 0, 0) +
                       "," + prim(pos, -1, -1, 0, 4) + "]}]," + kLightMaterial;
    Scene s = load(write_file("points.gltf", d.json(body, true)));
    EXPECT_EQ(s.tris.size(), 1u);
    EXPECT_TRUE(has_warning(s, "POINTS")) << all_warnings(s);
    EXPECT_TRUE(has_warning(s, "primitive 0")) << all_warnings(s);
    EXPECT_EQ(other_warnings(s).size(), 1u) << all_warnings(s);
    // only POINTS: nothing left to render
    Doc e;
    int p = e.floats(kTri);
    std::string body2 = "\"nodes\":[{\"mesh\":0}],\"scenes\":[{\"nodes\":[0]}],\"meshes\":[{\"primitives\":[" + prim(p, -1, -1, -1, 0) + "]}]";
    expect_input_error(write_file("onlypoints.gltf", e.json(body2, true)), {"no triangles"});
}

TEST(GltfErrors, NanPositionsDropped) {
    Doc d;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    int pos = d.floats({0, 0, 0, 1, 0, 0, 0, 1, 0, nan, 0, 0, 1, 0, 0, 0, 1, 0});
    std::string body = "\"nodes\":[{\"mesh\":0}],\"scenes\":[{\"nodes\":[0]}],\"meshes\":[{\"primitives\":[" + prim(pos, -1, -1, 0) + "]}]," + kLightMaterial;
    Scene s = load(write_file("nan.gltf", d.json(body, true)));
    ASSERT_EQ(s.tris.size(), 1u);
    EXPECT_EQ(s.shade.size(), 1u);
    expect_vec(s.tris[0].p1, 1, 0, 0, "the finite triangle kept");
    EXPECT_TRUE(has_warning(s, "1 triangles with NaN/Inf positions dropped")) << all_warnings(s);
    EXPECT_TRUE(std::isfinite(s.bounds.lo[0]) && std::isfinite(s.bounds.hi[0]));
    EXPECT_EQ(s.lights.size(), 1u);
    // all NaN: no triangles
    Doc e;
    int p = e.floats({nan, 0, 0, 1, 0, 0, 0, 1, 0});
    std::string body2 = "\"nodes\":[{\"mesh\":0}],\"scenes\":[{\"nodes\":[0]}],\"meshes\":[{\"primitives\":[" + prim(p) + "]}]";
    expect_input_error(write_file("allnan.gltf", e.json(body2, true)), {"no triangles"});
}

// ---------------------------------------------------------------- committed scenes

TEST(GltfScenes, CommittedScenesLoadCleanly) {
    for (const char* name : {"cornell.gltf", "caustic.gltf", "door.gltf", "furnace.gltf"}) {
        Scene s = load(mlt_test::scene_path(name));
        EXPECT_GT(s.tris.size(), 0u) << name;
        EXPECT_EQ(s.tris.size(), s.shade.size()) << name;
        EXPECT_GT(s.lights.size(), 0u) << name;
        EXPECT_TRUE(s.warnings.empty()) << name << all_warnings(s);
        EXPECT_TRUE(s.has_camera) << name;
        double sum = 0;
        for (const auto& l : s.lights) sum += l.pmf;
        EXPECT_NEAR(sum, 1.0, 1e-5) << name;
        ASSERT_FALSE(s.light_cdf.empty());
        EXPECT_EQ(s.light_cdf.back(), 1.0f) << name;
        for (const auto& sh : s.shade) {
            EXPECT_GE(sh.material, 0);
            EXPECT_LT(sh.material, (int)s.materials.size());
        }
    }
}
