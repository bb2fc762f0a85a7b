// The specular manifold walk and its geometric term (kernels/shared/manifold.h,
// Jakob and Marschner 2012), on the host over analytic planes and spheres:
// the code the kernels will run, with a tracer of exact surfaces, so that the
// answers are closed forms (the reflection point of a plane mirror) or roots
// found by bisection of one angle with a refraction written independently
// (by angles, in the plane of the path) instead of the walk's vector form.
//
// Tolerances: positions within 1e-5 of the scene's scale (about 3 units
// here; float positions carry ~3e-7 there and the walk stops at 1e-6 from
// its target), the geometric term within 1e-3 of central differences of
// walks (step 1e-3: truncation ~1e-6, float round-off ~1e-4 relative).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <random>
#include <vector>

#include "shared/compat.h"

namespace mlt_cl {
struct MfPrim;
struct MfVertex;
struct MfScene {
    const std::vector<MfPrim>* prims;
};
int mf_trace_host(const MfScene* s, float3 o, float3 d, const MfVertex* from, MfVertex* out);
}  // namespace mlt_cl
#define MF_SCENE MfScene
#define MF_TRACE mf_trace_host
#include "shared/manifold.h"

namespace mlt_cl {

// A plane (point p, unit normal n) or a sphere (centre p, radius r), of one surface id.
struct MfPrim {
    bool sphere;
    float3 p, n;
    float r;
    int id, refract;
    float ior;
};

// An orthonormal pair orthogonal to unit n (Duff et al. 2017).
void frame_of(float3 n, float3* a, float3* b) {
    float sign = std::copysign(1.0f, n.z);
    float c = -1.0f / (sign + n.z), d = n.x * n.y * c;
    *a = make_float3(1.0f + sign * n.x * n.x * c, sign * d, -sign * n.x);
    *b = make_float3(d, sign + n.y * n.y * c, -n.y);
}

int mf_trace_host(const MfScene* s, float3 o, float3 d, const MfVertex* from, MfVertex* out) {
    (void)from;
    float best = INFINITY;
    const MfPrim* hit = nullptr;
    for (const MfPrim& q : *s->prims) {
        float t = INFINITY;
        if (!q.sphere) {
            float dn = dot(d, q.n);
            if (std::fabs(dn) > 1e-12f) t = dot(q.p - o, q.n) / dn;
        } else {
            float3 oc = o - q.p;
            float b = dot(oc, d), c = dot(oc, oc) - q.r * q.r, disc = b * b - c;
            if (disc >= 0) {
                float sq = std::sqrt(disc);
                float t0 = -b - sq, t1 = -b + sq;
                t = t0 > 1e-4f ? t0 : t1;
            }
        }
        if (t > 1e-4f && t < best) { best = t; hit = &q; }
    }
    if (!hit) return 0;
    MfVertex v{};
    v.p = o + d * best;
    if (hit->sphere) {
        v.n = normalize(v.p - hit->p);
        v.p = hit->p + v.n * hit->r;  // on the sphere to float precision
    } else {
        v.n = hit->n;
    }
    v.ng = v.n;
    frame_of(v.n, &v.dpdu, &v.dpdv);
    float k = hit->sphere ? 1.0f / hit->r : 0.0f;  // n = (p - c) / r: dn = dp / r
    v.dndu = v.dpdu * k;
    v.dndv = v.dpdv * k;
    v.ior = hit->ior;
    v.refract = hit->refract;
    v.id = hit->id;
    v.prim = (int)(hit - s->prims->data());
    *out = v;
    return 1;
}

}  // namespace mlt_cl

namespace {

using namespace mlt_cl;

// The test scenes: a surface of id 1 (the specular one) and the receiver of id 2.
// A plane mirror z = 0 and a wall x = 2.
std::vector<MfPrim> plane_mirror() {
    return {{false, make_float3(0, 0, 0), make_float3(0, 0, 1), 0, 1, 0, 1.0f},
            {false, make_float3(2, 0, 0), make_float3(-1, 0, 0), 0, 2, 0, 1.0f}};
}
// Glass (ior 1.5) below z = 0 and a floor inside it at z = -1.
std::vector<MfPrim> planar_glass() {
    return {{false, make_float3(0, 0, 0), make_float3(0, 0, 1), 0, 1, 1, 1.5f},
            {false, make_float3(0, 0, -1), make_float3(0, 0, 1), 0, 2, 0, 1.0f}};
}
// A mirror unit sphere at the origin over a floor at z = -2.
std::vector<MfPrim> mirror_sphere() {
    return {{true, make_float3(0, 0, 0), make_float3(0, 0, 0), 1.0f, 1, 0, 1.0f},
            {false, make_float3(0, 0, -2), make_float3(0, 0, 1), 0, 2, 0, 1.0f}};
}
// A glass unit sphere (ior 1.5) over a floor at z = -4, beyond its focus.
std::vector<MfPrim> glass_sphere() {
    return {{true, make_float3(0, 0, 0), make_float3(0, 0, 0), 1.0f, 1, 1, 1.5f},
            {false, make_float3(0, 0, -4), make_float3(0, 0, 1), 0, 2, 0, 1.0f}};
}

const float kScale = 3.0f, kTol = 1e-5f;

struct Chain {
    std::vector<MfVertex> v;  // v[0] = x_a .. v[k+1] = x_b
    int k() const { return (int)v.size() - 2; }
};

MfVertex point_at(float3 p) {
    MfVertex v{};
    v.p = p;
    v.id = -1;
    return v;
}

// The chain from a toward q through k specular vertices (the walk's own
// retrace, with the surfaces' kinds as the tracer reports them).
bool trace_chain(const MfScene& s, float3 a, float3 q, int k, Chain* c) {
    c->v.assign(k + 2, MfVertex{});
    c->v[0] = point_at(a);
    float3 d = normalize(q - a);
    for (int i = 1; i <= k + 1; ++i) {
        if (!mf_trace_host(&s, c->v[i - 1].p, d, nullptr, &c->v[i])) return false;
        if (i <= k && !mf_scatter(&c->v[i], d, &d)) return false;
    }
    return true;
}

float dist(float3 a, float3 b) { return length(a - b); }

// Bisection of f on [lo, hi] (f(lo), f(hi) of opposite signs), in double.
double bisect(const std::function<double(double)>& f, double lo, double hi) {
    double flo = f(lo);
    EXPECT_LT(flo * f(hi), 0.0) << "no sign change to bisect";
    for (int i = 0; i < 200; ++i) {
        double mid = 0.5 * (lo + hi), fm = f(mid);
        if ((fm < 0) == (flo < 0)) { lo = mid; flo = fm; } else hi = mid;
    }
    return 0.5 * (lo + hi);
}

struct D3 {
    double x, y, z;
};
D3 d3(float3 a) { return {a.x, a.y, a.z}; }
D3 operator-(D3 a, D3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
D3 operator+(D3 a, D3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
D3 operator*(D3 a, double s) { return {a.x * s, a.y * s, a.z * s}; }
double dotd(D3 a, D3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
D3 unitd(D3 a) { return a * (1.0 / std::sqrt(dotd(a, a))); }
double distd(D3 a, float3 b) {
    D3 d = a - d3(b);
    return std::sqrt(dotd(d, d));
}

// Walks c's x_b to target; expects success within the cap.
void walk_to(const MfScene& s, Chain* c, float3 target, int* iters) {
    ASSERT_TRUE(mf_walk(&s, c->v.data(), c->k(), target, kTol, -1, iters)) << "the walk failed after " << *iters << " steps";
    EXPECT_LE(*iters, MF_MAX_ITER);
    EXPECT_LT(dist(c->v.back().p, target), kTol * 1.01f);
}

// A point seen in a plane mirror: the reflection point is where the segment
// from x_a to x_b's mirror image crosses the mirror.
TEST(Manifold, PlaneMirrorFindsTheReflectionPoint) {
    std::vector<MfPrim> prims = plane_mirror();
    MfScene s{&prims};
    float3 a = make_float3(-1, 0.2f, 1), b = make_float3(2, 0.5f, 0.8f);
    Chain c;
    ASSERT_TRUE(trace_chain(s, a, make_float3(0.3f, -0.2f, 0), 1, &c));
    ASSERT_EQ(c.v[2].id, 2);
    int it = 0;
    walk_to(s, &c, b, &it);
    D3 bm = {b.x, b.y, -b.z}, ad = d3(a);
    D3 r = ad + (bm - ad) * (a.z / (a.z + b.z));
    EXPECT_LT(distd(r, c.v[1].p), 1e-5 * kScale) << it << " steps";
}

// Through a planar glass interface (ior 1.5) to a point below it: the
// refraction point on the line between the two feet, where
// sin(theta_air) = 1.5 sin(theta_glass), by bisection of its distance.
TEST(Manifold, PlanarInterfaceFindsSnellsPoint) {
    std::vector<MfPrim> prims = planar_glass();
    MfScene s{&prims};
    float3 a = make_float3(0, 0, 1), b = make_float3(1, 0.3f, -1);
    Chain c;
    ASSERT_TRUE(trace_chain(s, a, make_float3(-0.2f, 0.4f, 0), 1, &c));
    int it = 0;
    walk_to(s, &c, b, &it);
    double D = std::hypot(1.0, 0.3);
    double x = bisect(
        [&](double r) {
            double s1 = r / std::hypot(r, 1.0), s2 = (D - r) / std::hypot(D - r, 1.0);
            return s1 - 1.5 * s2;
        },
        0.0, D);
    D3 r = {x / D * 1.0, x / D * 0.3, 0.0};
    EXPECT_LT(distd(r, c.v[1].p), 1e-5 * kScale) << it << " steps";
}

// The plane of a, b and the centre: e1 toward a, e2 completing it toward b.
void plane_of(D3 c, D3 a, D3 b, D3* e1, D3* e2) {
    *e1 = unitd(a - c);
    D3 w = b - c;
    *e2 = unitd(w - *e1 * dotd(w, *e1));
}

// Off a mirror sphere (curved: n = (p - c) / r) onto the floor: the
// reflection point on the great circle through a and b where the two unit
// directions' components along the circle's tangent cancel, by bisection.
TEST(Manifold, MirrorSphereFindsTheReflectionPoint) {
    std::vector<MfPrim> prims = mirror_sphere();
    MfScene s{&prims};
    float3 a = make_float3(2.5f, 0.3f, 0.5f), b = make_float3(1.6f, -0.7f, -2);
    Chain c;
    ASSERT_TRUE(trace_chain(s, a, make_float3(0.8f, 0.1f, -0.3f), 1, &c));
    ASSERT_EQ(c.v[2].id, 2);
    int it = 0;
    walk_to(s, &c, b, &it);
    D3 C = {0, 0, 0}, e1, e2;
    plane_of(C, d3(a), d3(b), &e1, &e2);
    auto P = [&](double th) { return e1 * std::cos(th) + e2 * std::sin(th); };
    double thb = std::atan2(dotd(d3(b), e2), dotd(d3(b), e1));
    double th = bisect(
        [&](double t) {
            D3 p = P(t), tau = e1 * -std::sin(t) + e2 * std::cos(t);
            return dotd(tau, unitd(d3(a) - p)) + dotd(tau, unitd(d3(b) - p));
        },
        0.0, thb);
    EXPECT_LT(distd(P(th), c.v[1].p), 1e-5 * kScale) << it << " steps";
}

// 2D refraction by angles: the direction leaving an interface of normal
// angle phi (outward) for an arriving direction angle alpha, from index n1 to n2.
double refract_angle(double alpha, double phi, double n1, double n2, bool* ok) {
    // incidence angle against the normal facing the arriving ray
    double into = phi + M_PI;  // the normal pointing against the outward side
    double rel = std::remainder(alpha - phi, 2 * M_PI);
    double nrm = std::fabs(rel) > M_PI / 2 ? into : phi;  // the normal on the side the ray goes to
    double ti = std::remainder(alpha - nrm, 2 * M_PI);
    double st = n1 / n2 * std::sin(ti);
    *ok = std::fabs(st) < 1;
    return nrm + std::asin(std::max(-1.0, std::min(1.0, st)));
}

// Through a glass sphere (two refractions) onto the floor beyond its focus
// (1.5 radii from the centre; near the focus the map from the first vertex to
// the floor folds, and a walk there may end on another root): the path lies in
// the plane of a, b and the centre; the direction leaving a is found by
// bisection so that the ray, refracted by angles at both crossings, lands on b.
TEST(Manifold, GlassSphereFindsBothRefractionPoints) {
    std::vector<MfPrim> prims = glass_sphere();
    MfScene s{&prims};
    float3 a = make_float3(0.4f, 0.1f, 3), b = make_float3(0.5f, 0.45f, -4);
    Chain c;
    ASSERT_TRUE(trace_chain(s, a, make_float3(0.1f, -0.1f, 1), 2, &c));
    ASSERT_EQ(c.v[3].id, 2);
    int it = 0;
    walk_to(s, &c, b, &it);
    // in-plane coordinates: origin at the centre, axes e1 (toward a) and e2 (toward b)
    D3 C = {0, 0, 0}, e1, e2;
    plane_of(C, d3(a), d3(b), &e1, &e2);
    double ax = dotd(d3(a), e1), ay = dotd(d3(a), e2), bx = dotd(d3(b), e1), by = dotd(d3(b), e2);
    // the floor z = -4 in the plane: the line of points whose 3D z is -4
    auto z_of = [&](double x, double y) { return (e1 * x + e2 * y).z; };
    D3 p1, p2;
    auto landing_error = [&](double alpha, bool* ok) {
        double dx = std::cos(alpha), dy = std::sin(alpha);
        // enter the unit circle
        double bq = ax * dx + ay * dy, cq = ax * ax + ay * ay - 1, disc = bq * bq - cq;
        if (disc < 0) { *ok = false; return 0.0; }
        double t = -bq - std::sqrt(disc);
        double x1 = ax + t * dx, y1 = ay + t * dy;
        double a2 = refract_angle(alpha, std::atan2(y1, x1), 1.0, 1.5, ok);
        if (!*ok) return 0.0;
        double ex = std::cos(a2), ey = std::sin(a2);
        double t2 = -2 * (x1 * ex + y1 * ey);  // the chord
        double x2 = x1 + t2 * ex, y2 = y1 + t2 * ey;
        double a3 = refract_angle(a2, std::atan2(y2, x2), 1.5, 1.0, ok);
        if (!*ok) return 0.0;
        double fx = std::cos(a3), fy = std::sin(a3);
        // where the ray's 3D z reaches the floor's -4
        double z2 = z_of(x2, y2), dz = z_of(fx, fy);
        double t3 = (-4 - z2) / dz;
        double lx = x2 + t3 * fx, ly = y2 + t3 * fy;
        p1 = e1 * x1 + e2 * y1;
        p2 = e1 * x2 + e2 * y2;
        // the signed offset from b along the floor's line in the plane (z constant along it)
        double ux = e2.z, uy = -e1.z;
        return (lx - bx) * ux + (ly - by) * uy;
    };
    // bracket around the walk's own first direction (a root of the landing error)
    D3 dw = unitd(d3(c.v[1].p) - d3(a));
    double aw = std::atan2(dotd(dw, e2), dotd(dw, e1));
    bool ok = true;
    double lo = aw - 0.05, hi = aw + 0.05;
    double root = bisect([&](double al) { bool o = true; double e = landing_error(al, &o); ok = ok && o; return e; }, lo, hi);
    landing_error(root, &ok);
    ASSERT_TRUE(ok);
    EXPECT_LT(distd(p1, c.v[1].p), 1e-5 * kScale) << it << " steps";
    EXPECT_LT(distd(p2, c.v[2].p), 1e-5 * kScale) << it << " steps";
}

// dw/dA at x_a through the chain against central differences of walks: the
// direction leaving x_a for targets b +- h dpdu and b +- h dpdv on the floor.
double fd_dw_da(const MfScene& s, const Chain& c, float h) {
    float3 b = c.v.back().p, du = c.v.back().dpdu, dv = c.v.back().dpdv;
    auto dir = [&](float3 target, D3* w) {
        Chain x = c;
        int it = 0;
        if (!mf_walk(&s, x.v.data(), x.k(), target, 5e-6f, -1, &it)) return false;
        *w = unitd(d3(x.v[1].p) - d3(x.v[0].p));
        return true;
    };
    D3 up, um, vp, vm;
    bool ok = dir(b + du * h, &up) && dir(b - du * h, &um) && dir(b + dv * h, &vp) && dir(b - dv * h, &vm);
    EXPECT_TRUE(ok) << "a walk of the finite differences failed";
    D3 ju = (up - um) * (1.0 / (2 * h)), jv = (vp - vm) * (1.0 / (2 * h));
    D3 cr = {ju.y * jv.z - ju.z * jv.y, ju.z * jv.x - ju.x * jv.z, ju.x * jv.y - ju.y * jv.x};
    return std::sqrt(dotd(cr, cr));
}

TEST(Manifold, GeometricTermMatchesFiniteDifferences) {
    struct Case {
        const char* name;
        std::vector<MfPrim> prims;
        float3 a, aim, b;
        int k;
    };
    std::vector<Case> cases = {
        {"direct", {{false, make_float3(0, 0, -1), make_float3(0, 0, 1), 0, 2, 0, 1.0f}},
         make_float3(0, 0, 1), make_float3(0.2f, 0.1f, -1), make_float3(0.5f, 0.3f, -1), 0},
        {"plane mirror",
         plane_mirror(),
         make_float3(-1, 0.2f, 1), make_float3(0.3f, -0.2f, 0), make_float3(2, 0.5f, 0.8f), 1},
        {"planar glass",
         planar_glass(),
         make_float3(0, 0, 1), make_float3(-0.2f, 0.4f, 0), make_float3(1, 0.3f, -1), 1},
        {"mirror sphere",
         mirror_sphere(),
         make_float3(2.5f, 0.3f, 0.5f), make_float3(0.8f, 0.1f, -0.3f), make_float3(1.6f, -0.7f, -2), 1},
        {"glass sphere",
         glass_sphere(),
         make_float3(0.4f, 0.1f, 3), make_float3(0.1f, -0.1f, 1), make_float3(0.5f, 0.45f, -4), 2},
    };
    for (const Case& cs : cases) {
        MfScene s{&cs.prims};
        Chain c;
        ASSERT_TRUE(trace_chain(s, cs.a, cs.aim, cs.k, &c)) << cs.name;
        int it = 0;
        if (cs.k > 0) walk_to(s, &c, cs.b, &it);
        double an = mf_dw_da(c.v.data(), c.k());
        double fd = fd_dw_da(s, c, 5e-3f);
        std::printf("[%s] dw/dA %.6g, finite differences %.6g (rel %.2e)\n", cs.name, an, fd, std::fabs(an / fd - 1));
        EXPECT_NEAR(an / fd, 1.0, 1e-3) << cs.name;
        if (cs.k == 0) {  // the plain segment: cos_b / d^2
            float3 d = c.v[1].p - c.v[0].p;
            EXPECT_NEAR(an, std::fabs(d.z) / std::sqrt(dot(d, d)) / dot(d, d), 1e-6) << cs.name;
        }
    }
}

// Walks are reversible (walk x_b to y and back: the specular vertices
// return), and walks to random targets either succeed within tolerance or
// fail cleanly: no NaN, no vertex off its surface, a failed walk leaves the
// chain as it was, over 20000 targets on the floor under the glass sphere
// (half within 0.25 of x_b, half within 2.5; those the sphere cannot send light
// to fail). With the floor at z = -2, near the focus, 89% of these walks failed
// and some walked back to another root: a mutation must check the reverse walk.
TEST(Manifold, WalksAreReversibleAndFailCleanly) {
    std::vector<MfPrim> prims = glass_sphere();
    MfScene s{&prims};
    float3 a = make_float3(0.4f, 0.1f, 3);
    Chain x;
    ASSERT_TRUE(trace_chain(s, a, make_float3(0.1f, -0.1f, 1), 2, &x));
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(-2.5f, 2.5f);
    int ok = 0, failed = 0, back = 0;
    long iters = 0;
    for (int n = 0; n < 20000; ++n) {
        Chain y = x;
        float3 target = x.v.back().p + make_float3(u(rng), u(rng), 0) * (n < 10000 ? 0.1f : 1.0f);
        int it = 0;
        int r = mf_walk(&s, y.v.data(), y.k(), target, kTol, -1, &it);
        for (const MfVertex& v : y.v) ASSERT_TRUE(std::isfinite(v.p.x) && std::isfinite(v.p.y) && std::isfinite(v.p.z));
        if (!r) {
            ++failed;
            for (size_t i = 0; i < y.v.size(); ++i) ASSERT_EQ(dist(y.v[i].p, x.v[i].p), 0.0f) << "a failed walk moved the chain";
            continue;
        }
        ++ok;
        iters += it;
        ASSERT_LT(dist(y.v.back().p, target), kTol * 1.01f);
        EXPECT_NEAR(length(y.v[1].p), 1.0f, 1e-5f);
        EXPECT_NEAR(length(y.v[2].p), 1.0f, 1e-5f);
        // and back to x's end point
        Chain z = y;
        if (mf_walk(&s, z.v.data(), z.k(), x.v.back().p, kTol, -1, &it)) {
            ++back;
            EXPECT_LT(dist(z.v[1].p, x.v[1].p), 1e-5f * kScale);
            EXPECT_LT(dist(z.v[2].p, x.v[2].p), 1e-5f * kScale);
        }
    }
    std::printf("walks: %d succeeded (mean %.2f steps), %d failed; %d of the successes walked back\n", ok,
                ok ? (double)iters / ok : 0.0, failed, back);
    EXPECT_GT(ok, 19000);  // measured 19666
    EXPECT_EQ(back, ok);
}

}  // namespace
