#include "bench.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <sstream>
#include <thread>

#include "bvh.h"
#include "chains.h"
#include "device.h"
#include "environment.h"
#include "error.h"
#include "film.h"
#include "gpu_scene.h"
#include "population.h"
#include "render.h"
#include "resample.h"
#include "scene.h"
#include "shared/camera.h"

namespace mlt {

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

struct RayBatch {
    std::string kind;
    std::vector<float4> rays;  // origin+tmax, direction
    bool any_hit = false;
};

// The same three ray sets for our kernel and for Embree.
std::vector<RayBatch> make_rays(const Scene& s, const EmbreeScene& ref, size_t n) {
    std::mt19937 rng(17);
    std::uniform_real_distribution<float> U(0.0f, 1.0f);
    std::vector<RayBatch> out(3);
    out[0].kind = "primary (coherent)";
    out[1].kind = "random (incoherent)";
    out[2].kind = "shadow (any hit)";
    out[2].any_hit = true;
    const Camera& c = s.camera;
    for (size_t i = 0; i < n; ++i) {
        // Primary rays in scanline order over a grid finer than the image when n > W*H.
        size_t pix = i % ((size_t)c.width * c.height);
        float fx = pix % c.width + U(rng), fy = pix / c.width + U(rng);
        float3 po;
        float3 d = camera_ray(c, fx, fy, &po);
        out[0].rays.push_back(make_float4(po.x, po.y, po.z, INFINITY));
        out[0].rays.push_back(make_float4(d.x, d.y, d.z, 0));
        float o[3];
        for (int k = 0; k < 3; ++k) o[k] = s.bounds.lo[k] + (s.bounds.hi[k] - s.bounds.lo[k]) * U(rng);
        float z = 1 - 2 * U(rng), phi = 6.2831853f * U(rng), r = std::sqrt(std::max(0.0f, 1 - z * z));
        out[1].rays.push_back(make_float4(o[0], o[1], o[2], INFINITY));
        out[1].rays.push_back(make_float4(r * std::cos(phi), r * std::sin(phi), z, 0));
    }
    // Shadow rays: from the first hits of the primary rays to random points on random lights.
    for (size_t i = 0; i < n; ++i) {
        const float4& o = out[0].rays[2 * i];
        const float4& d = out[0].rays[2 * i + 1];
        float t, u, v;
        int prim;
        ref.intersect(&o.x, &d.x, INFINITY, &t, &prim, &u, &v);
        float p[3] = {o.x, o.y, o.z};
        if (prim >= 0)
            for (int k = 0; k < 3; ++k) p[k] = (&o.x)[k] + 0.999f * t * (&d.x)[k];
        float q[3];
        if (!s.lights.empty()) {
            const Light& l = s.lights[std::min(s.lights.size() - 1, (size_t)(U(rng) * s.lights.size()))];
            float a = std::sqrt(U(rng)), b = U(rng);
            if (l.type == LIGHT_AREA || l.type == LIGHT_POINT || l.type == LIGHT_SPOT) {
                for (int k = 0; k < 3; ++k)
                    q[k] = l.type == LIGHT_AREA ? (&l.p0.x)[k] * (1 - a) + (&l.p1.x)[k] * a * (1 - b) + (&l.p2.x)[k] * a * b
                                                : (&l.p0.x)[k];
            } else {
                // Lights at infinity (directional, environment): a random direction, one scene diameter long.
                float z = 1 - 2 * U(rng), phi = 6.2831853f * U(rng), r = std::sqrt(std::max(0.0f, 1 - z * z));
                float w[3] = {r * std::cos(phi), r * std::sin(phi), z};
                for (int k = 0; k < 3; ++k) q[k] = p[k] + 2 * s.radius() * w[k];
            }
        } else {
            for (int k = 0; k < 3; ++k) q[k] = s.bounds.lo[k] + (s.bounds.hi[k] - s.bounds.lo[k]) * U(rng);
        }
        float dd[3] = {q[0] - p[0], q[1] - p[1], q[2] - p[2]};
        float len = std::sqrt(dd[0] * dd[0] + dd[1] * dd[1] + dd[2] * dd[2]);
        if (!(len > 0)) { dd[0] = 0; dd[1] = 1; dd[2] = 0; len = 1; }
        out[2].rays.push_back(make_float4(p[0], p[1], p[2], 0.999f * len));
        out[2].rays.push_back(make_float4(dd[0] / len, dd[1] / len, dd[2] / len, 0));
    }
    return out;
}

// Rays/s of our kernel (kernel time from profiling events, best of several launches).
double ours_rays_per_second(Device& dev, Program& prog, const FlatBvh& bvh, const RayBatch& rb, double budget) {
    cl_kernel k = prog.kernel("trace");
    int n = (int)rb.rays.size() / 2;
    Buffer nodes = dev.alloc(bvh.nodes.size() * sizeof(BvhNode), bvh.nodes.data(), "nodes", CL_MEM_READ_ONLY);
    Buffer tris = dev.alloc(bvh.tris.size() * sizeof(TriGeom), bvh.tris.data(), "tris", CL_MEM_READ_ONLY);
    Buffer rays = dev.alloc(rb.rays.size() * sizeof(float4), rb.rays.data(), "rays", CL_MEM_READ_ONLY);
    Buffer hits = dev.alloc((size_t)n * sizeof(float4), nullptr, "hits");
    set_arg(k, 0, nodes);
    set_arg(k, 1, tris);
    set_arg(k, 2, rays);
    set_arg(k, 3, hits);
    set_arg(k, 4, (cl_int)n);
    set_arg(k, 5, (cl_int)(rb.any_hit ? 1 : 0));
    dev.run(k, n, true);  // first launch compiles the work-group function on PoCL
    double best = 1e30;
    auto t0 = Clock::now();
    do best = std::min(best, dev.run(k, n, true));
    while (since(t0) < budget);
    return n / best;
}

// Rays/s of Embree on the same rays: rtcIntersect1/rtcOccluded1 per ray and the
// stream API (rtcIntersect1M/rtcOccluded1M), on all hardware threads.
void embree_rays_per_second(const EmbreeScene& ref, const RayBatch& rb, double budget, double* single, double* stream) {
    int nt = std::max(1u, std::thread::hardware_concurrency());
    size_t n = rb.rays.size() / 2;
    auto parallel = [&](auto fn) {
        double best = 1e30;
        auto t0 = Clock::now();
        do {
            auto s = Clock::now();
            std::vector<std::thread> th;
            for (int t = 0; t < nt; ++t) th.emplace_back([&, t] { fn(n * t / nt, n * (t + 1) / nt); });
            for (auto& x : th) x.join();
            best = std::min(best, since(s));
        } while (since(t0) < budget);
        return n / best;
    };
    RTCScene scene = ref.scene();
    *single = parallel([&](size_t a, size_t b) {
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        for (size_t i = a; i < b; ++i) {
            const float4& o = rb.rays[2 * i];
            const float4& d = rb.rays[2 * i + 1];
            RTCRayHit rh{};
            rh.ray.org_x = o.x; rh.ray.org_y = o.y; rh.ray.org_z = o.z;
            rh.ray.dir_x = d.x; rh.ray.dir_y = d.y; rh.ray.dir_z = d.z;
            rh.ray.tfar = o.w;
            rh.ray.mask = ~0u;
            rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
            if (rb.any_hit) rtcOccluded1(scene, &ctx, &rh.ray);
            else rtcIntersect1(scene, &ctx, &rh);
        }
    });
    *stream = parallel([&](size_t a, size_t b) {
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
        const size_t chunk = 256;
        std::vector<RTCRayHit> rh(chunk);
        for (size_t s = a; s < b; s += chunk) {
            size_t m = std::min(chunk, b - s);
            for (size_t j = 0; j < m; ++j) {
                const float4& o = rb.rays[2 * (s + j)];
                const float4& d = rb.rays[2 * (s + j) + 1];
                rh[j] = RTCRayHit{};
                rh[j].ray.org_x = o.x; rh[j].ray.org_y = o.y; rh[j].ray.org_z = o.z;
                rh[j].ray.dir_x = d.x; rh[j].ray.dir_y = d.y; rh[j].ray.dir_z = d.z;
                rh[j].ray.tfar = o.w;
                rh[j].ray.mask = ~0u;
                rh[j].hit.geomID = RTC_INVALID_GEOMETRY_ID;
            }
            if (rb.any_hit) rtcOccluded1M(scene, &ctx, &rh[0].ray, (unsigned)m, sizeof(RTCRayHit));
            else rtcIntersect1M(scene, &ctx, rh.data(), (unsigned)m, sizeof(RTCRayHit));
        }
    });
}

// Samples/s of an independent-sample integrator (pt or bdpt) for `budget` seconds.
double samples_per_second(Device& dev, const Scene& s, const FlatBvh& bvh, bool generic, double budget, int max_depth,
                          double* build_secs, const std::string& integrator = "pt") {
    RenderSettings st;
    st.integrator = integrator;
    st.time_limit = budget;
    st.max_depth = max_depth;
    st.progress = false;
    st.features = generic ? "generic" : "";
    Film film(s.camera.width, s.camera.height);
    RenderContext ctx{s, bvh, st, {&dev}, {}};
    BuildStats bs;
    dev.program("integrators/" + integrator + ".cl", program_defines(s, generic), &bs);  // built before the clock starts
    *build_secs = bs.seconds;
    // One untimed pass first: PoCL compiles the work-group function at the first launch.
    RenderSettings warm = st;
    warm.time_limit = 0;
    warm.spp = 1;
    RenderContext wctx{s, bvh, warm, {&dev}, {}};
    Film wf(s.camera.width, s.camera.height);
    render(wctx, wf);
    RenderStats rs = render(ctx, film);
    if (!rs.error.empty()) throw DeviceError(rs.error, 0);
    return rs.samples / rs.seconds;
}

// mlt for `budget` seconds at lens share `lens` and --manifold `manifold`:
// mutations/s, the proposals and acceptance of each kind (bidirectional,
// lens, caustic, multi-chain, manifold) and the manifold walks from its stats.
struct MltBench {
    double mps = 0, proposed[5] = {0, 0, 0, 0, 0}, acceptance[5] = {0, 0, 0, 0, 0}, seconds = 0;
    double walks = 0, mean_steps = 0, converged = 0;
    size_t bytes_per_chain = 0;
};
MltBench mlt_bench(Device& dev, const Scene& s, const FlatBvh& bvh, double budget, int max_depth, double lens,
                   int manifold) {
    RenderSettings st;
    st.integrator = "mlt";
    st.max_depth = max_depth;
    st.progress = false;
    st.perturb_share = lens;
    st.manifold = manifold;
    RenderSettings warm = st;
    warm.spp = 1;
    RenderContext wctx{s, bvh, warm, {&dev}, {}};
    Film wf(s.camera.width, s.camera.height);
    render(wctx, wf);  // builds the program and runs PoCL's first-launch compile
    st.time_limit = budget;
    Film film(s.camera.width, s.camera.height);
    RenderContext ctx{s, bvh, st, {&dev}, {}};
    RenderStats rs = render(ctx, film);
    if (!rs.error.empty()) throw DeviceError(rs.error, 0);
    MltBench m;
    const std::string& j = rs.extra_json;
    auto num = [&](size_t from, const char* key) {
        size_t at = j.find(key, from);
        return at == std::string::npos ? 0.0 : std::atof(j.c_str() + j.find(':', at) + 1);
    };
    m.mps = num(0, "\"mutations_per_second\"");
    m.bytes_per_chain = (size_t)num(0, "\"bytes_per_chain\"");
    size_t at = j.find("\"kinds\"");
    for (int k = 0; k < 5 && at != std::string::npos; ++k) {
        at = j.find("{", at + 1);
        m.proposed[k] = num(at, "\"proposed\"");
        m.acceptance[k] = num(at, "\"acceptance\"");
    }
    m.walks = num(0, "\"manifold_walks\"");
    m.mean_steps = num(0, "\"manifold_mean_steps\"");
    m.converged = num(0, "\"manifold_walks_converged\"");
    m.seconds = rs.seconds;
    return m;
}

struct ChainBench {
    int chains = 0;
    size_t bytes_per_chain = 0;
    double fused_mps = 0, staged_mps = 0, stage_ms[4] = {0, 0, 0, 0}, profiled_fraction = 0;
};

// A PSSMLT population as the integrator would run it for 30 s at max depth
// `depth`: seeded from a bootstrap in proportion to F, default mixture.
ChainBench chain_bench(Device& dev, const Scene& s, const FlatBvh& bvh, const BenchSettings& b, int depth,
                       double path_rate, const std::string& integrator = "pssmlt") {
    RenderSettings cs;
    cs.integrator = integrator;
    cs.max_depth = depth;
    BuildStats cb;
    ChainPipeline cp(dev, s, bvh, cs, chain_rng_key(1, 0), &cb);
    ChainBench r;
    r.bytes_per_chain = ChainPipeline::bytes_per_chain(cp.dims());
    PopulationRule rule = population_rule(dev.info(), cp.work_group(), r.bytes_per_chain);
    r.chains = pssmlt_chains(rule, kMutationRateOfPathRate * path_rate * 30.0);
    int n = r.chains;
    cp.set_population(n);
    std::vector<float> f = cp.bootstrap(0, 0, std::max(100 * n, b.width * b.height));
    std::mt19937 rng(3);
    std::vector<unsigned> starts = resample_systematic(f, n, rng);
    starts.resize(n, 0u);  // all at sample 0 if none carries light
    cp.seed(starts, 0);
    cp.set_mixture(default_mixture(cs, s.camera.width));
    cp.run(n, 1, 1.0f);  // PoCL compiles a kernel at its first launch
    cp.step(n, 1.0f);
    dev.finish();
    double t[4] = {0, 0, 0, 0};
    int steps = 0;
    auto t0 = Clock::now();
    do { cp.step(n, 1.0f, t); ++steps; } while (since(t0) < b.seconds / 2);
    double wall = since(t0);
    for (int k = 0; k < 4; ++k) r.stage_ms[k] = 1e3 * t[k] / steps;
    r.profiled_fraction = (t[0] + t[1] + t[2] + t[3]) / wall;
    auto t1 = Clock::now();
    int staged = 0;
    do { cp.step(n, 1.0f); ++staged; if (staged % 4 == 0) dev.finish(); } while (since(t1) < b.seconds / 2);
    dev.finish();
    r.staged_mps = (double)staged * n / since(t1);
    // Fused launches of ~30 ms, as the integrator sizes them.
    int k = std::max(1, (int)(0.03 * kMutationRateOfPathRate * path_rate / n));
    auto t2 = Clock::now();
    long long fused = 0;
    do { cp.run(n, k, 1.0f); dev.finish(); fused += (long long)n * k; } while (since(t2) < b.seconds);
    r.fused_mps = fused / since(t2);
    return r;
}

}  // namespace

int run_bench(const BenchSettings& b) {
    std::vector<std::string> scenes = b.scenes;
    if (scenes.empty())
        for (const char* s : {"cornell", "caustic", "door", "furnace"})
            scenes.push_back(std::string(MLT_SOURCE_DIR_STR) + "/scenes/" + s + ".gltf");
    auto infos = list_devices();
    std::ostringstream js;
    js << "{\n  \"devices\": [";
    bool first_dev = true;
    for (int di : parse_device_list(b.devices, (int)infos.size())) {
        Device dev(infos[di]);
        std::printf("\n== device %d: %s (%s, %u compute units)\n", di, dev.info().name.c_str(), dev.info().version.c_str(),
                    dev.info().compute_units);
        js << (first_dev ? "" : ",") << "\n    {\"name\": \"" << dev.info().name << "\", \"scenes\": [";
        first_dev = false;
        bool first_scene = true;
        for (const auto& path : scenes) {
            LoadOptions lo;
            lo.width = b.width;
            lo.height = b.height;
            auto tl = std::chrono::steady_clock::now();
            Scene s = load_gltf(path, lo);
            light_scene(s, EnvSpec());
            double load_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - tl).count();
            FlatBvh bvh = build_bvh(s);
            EmbreeScene ref(bvh.tris);
            std::string name = path.substr(path.rfind('/') + 1);
            std::printf("\n-- %s: %zu triangles, %dx%d\n", name.c_str(), bvh.tris.size(), b.width, b.height);
            // What the scene costs before any ray: loading, the BVH, device memory.
            size_t scene_bytes = 0;
            {
                GpuScene gs(dev, s, bvh, make_scene_info(s, bvh, b.max_depth, 3, FilterSpec{}));
                scene_bytes = gs.bytes;
            }
            std::printf("load %.2f s; BVH build %.3f s (%zu nodes, depth %d); scene on the device %.1f MB\n", load_s,
                        bvh.build_seconds, bvh.nodes.size(), bvh.depth, scene_bytes / 1048576.0);

            // Program build: cold (a nonce define defeats our cache and PoCL's) and cached.
            char nonce[64];
            std::snprintf(nonce, sizeof nonce, " -DMLT_BENCH_NONCE=%u", (unsigned)std::random_device{}());
            BuildStats cold, cached, gen_cold;
            if (!b.rays_only) {
                Device dev_cold(infos[di]);
                dev_cold.program("integrators/pt.cl", program_defines(s, false) + nonce, &cold);
                Device dev_cached(infos[di]);
                dev_cached.program("integrators/pt.cl", program_defines(s, false) + nonce, &cached);
                Device dev_gen(infos[di]);
                dev_gen.program("integrators/pt.cl", program_defines(s, true) + nonce, &gen_cold);
                std::printf("program pt.cl: cold %.2f s, from cache %.3f s%s; generic (all features) cold %.2f s\n",
                            cold.seconds, cached.seconds,
                            cached.from_cache ? "" : cached.driver_cache ? " (the driver's own cache)" : " (cache unavailable)",
                            gen_cold.seconds);
            }

            const size_t nrays = 1 << 20;
            auto batches = make_rays(s, ref, nrays);
            Program& tp = dev.program("tests/trace.cl", "");
            std::printf("%-22s %14s %14s %14s %8s\n", "rays", "ours", "embree 1", "embree 1M", "ours/1");
            std::ostringstream rj;
            for (size_t i = 0; i < batches.size(); ++i) {
                double ours = ours_rays_per_second(dev, tp, bvh, batches[i], b.seconds / 2);
                double e1 = 0, em = 0;
                embree_rays_per_second(ref, batches[i], b.seconds / 2, &e1, &em);
                std::printf("%-22s %12.3g/s %12.3g/s %12.3g/s %8.2f\n", batches[i].kind.c_str(), ours, e1, em, ours / e1);
                rj << (i ? ", " : "") << "{\"kind\": \"" << batches[i].kind << "\", \"ours\": " << ours
                   << ", \"embree_1\": " << e1 << ", \"embree_1M\": " << em << "}";
            }
            if (b.rays_only) {
                js << (first_scene ? "" : ",") << "\n      {\"scene\": \"" << name << "\", \"triangles\": "
                   << bvh.tris.size() << ", \"bvh_build_s\": " << bvh.build_seconds << ", \"bvh_nodes\": "
                   << bvh.nodes.size() << ", \"rays\": [" << rj.str() << "]}";
                first_scene = false;
                continue;
            }
            double bs_spec = 0, bs_gen = 0;
            double spec = samples_per_second(dev, s, bvh, false, b.seconds, b.max_depth, &bs_spec);
            double gen = samples_per_second(dev, s, bvh, true, b.seconds, b.max_depth, &bs_gen);
            std::printf("path samples/s: specialised %.3g, generic %.3g (specialised/generic %.2f)\n", spec, gen, spec / gen);
            double bs_bd = 0;
            double bdpt = samples_per_second(dev, s, bvh, false, b.seconds, b.max_depth, &bs_bd, "bdpt");
            size_t bd_bytes = (size_t)std::max(1, b.max_depth) * sizeof(LightVertex);
            std::printf("bdpt samples/s: %.3g (%.2f x pt's); light vertices %zu bytes per sample in flight, program %.2f s\n",
                        bdpt, bdpt / spec, bd_bytes, bs_bd);

            // Chain pipeline at the default population for a 30 s render: stage
            // times (profiling events, staged kernels) and mutations/s of the
            // fused launches the integrators use, at max depth 8 and 64.
            ChainBench c8 = chain_bench(dev, s, bvh, b, 8, spec);
            ChainBench c64 = chain_bench(dev, s, bvh, b, 64, spec);
            const ChainBench& cm = b.max_depth == 8 ? c8 : (b.max_depth == 64 ? c64 : chain_bench(dev, s, bvh, b, b.max_depth, spec));
            std::printf("chains at depth %d: %d x %zu bytes, %.3g mutations/s (staged %.3g); per step: mutate %.2f ms, "
                        "evaluate %.2f ms, accept %.2f ms, splat %.2f ms (%.0f%% of profiled wall time)\n",
                        b.max_depth, cm.chains, cm.bytes_per_chain, cm.fused_mps, cm.staged_mps, cm.stage_ms[0],
                        cm.stage_ms[1], cm.stage_ms[2], cm.stage_ms[3], cm.profiled_fraction * 100);
            std::printf("chain mutations/s: depth 8 %.3g, depth 64 %.3g (ratio %.2f); bytes per chain %zu / %zu\n",
                        c8.fused_mps, c64.fused_mps, c8.fused_mps / c64.fused_mps, c8.bytes_per_chain, c64.bytes_per_chain);
            ChainBench mm = chain_bench(dev, s, bvh, b, b.max_depth, spec, "mmlt");
            std::printf("mmlt at depth %d: %d x %zu bytes, %.3g mutations/s (staged %.3g); per step: mutate %.2f ms, "
                        "evaluate %.2f ms, accept %.2f ms, splat %.2f ms\n",
                        b.max_depth, mm.chains, mm.bytes_per_chain, mm.fused_mps, mm.staged_mps, mm.stage_ms[0],
                        mm.stage_ms[1], mm.stage_ms[2], mm.stage_ms[3]);
            double bs_er = 0;
            double erpt = samples_per_second(dev, s, bvh, false, b.seconds, b.max_depth, &bs_er, "erpt");
            std::printf("erpt (lens perturbations) path evaluations/s: %.3g (seeds and perturbations); %zu bytes per chain\n",
                        erpt, sizeof(PathState));
            double mlt_mps = 0, mlt_bidir_mps = 0, mlt_lens_mps = 0, mlt_acc[2] = {0, 0};
            MltBench mf;
            double mf_proposals_s = 0, mf_walks_s = 0;  // the manifold perturbation's rates (mlt --manifold all)
            size_t mlt_bytes = 0;
            {
                MltBench mix = mlt_bench(dev, s, bvh, b.seconds, b.max_depth, 0.5, 1);
                MltBench bid = mlt_bench(dev, s, bvh, b.seconds, b.max_depth, 0.0, 1);
                mlt_mps = mix.mps;
                mlt_bidir_mps = bid.mps;
                mlt_lens_mps = mix.proposed[1] / std::max(1e-9, mix.seconds);
                mlt_acc[0] = mix.acceptance[0];
                mlt_acc[1] = mix.acceptance[1];
                mlt_bytes = mix.bytes_per_chain;
                std::printf("mlt mutations/s: %.3g (bidirectional mutations and perturbations, half each where one can move "
                            "the path: acceptance bidirectional %.3f, lens %.3f); bidirectional alone %.3g; %zu bytes per chain\n",
                            mlt_mps, mlt_acc[0], mlt_acc[1], mlt_bidir_mps, mlt_bytes);
                // the manifold perturbation on every path it can serve (E S* D S+ L), caustics seen directly included
                mf = mlt_bench(dev, s, bvh, b.seconds, b.max_depth, 0.5, 2);
                mf_proposals_s = mf.proposed[4] / std::max(1e-9, mf.seconds);
                mf_walks_s = mf.walks / std::max(1e-9, mf.seconds);
                if (mf.walks > 0)
                    std::printf("mlt --manifold all: %.3g mutations/s; manifold perturbation %.3g proposals/s, accepted "
                                "%.3f; %.3g walks/s, %.3f converged, %.2f Newton steps a walk\n",
                                mf.mps, mf_proposals_s, mf.acceptance[4], mf_walks_s, mf.converged, mf.mean_steps);
                else
                    std::printf("mlt --manifold all: no path the manifold perturbation serves (E S* D S+ L on an area light)\n");
            }
            js << (first_scene ? "" : ",") << "\n      {\"scene\": \"" << name << "\", \"triangles\": " << bvh.tris.size()
               << ", \"load_s\": " << load_s << ", \"bvh_build_s\": " << bvh.build_seconds << ", \"bvh_nodes\": "
               << bvh.nodes.size() << ", \"scene_device_bytes\": " << scene_bytes
               << ", \"rays\": [" << rj.str() << "], \"build_cold_s\": " << cold.seconds
               << ", \"build_cached_s\": " << cached.seconds << ", \"build_generic_cold_s\": " << gen_cold.seconds
               << ", \"pt_samples_per_s\": " << spec << ", \"pt_generic_samples_per_s\": " << gen
               << ", \"bdpt_samples_per_s\": " << bdpt << ", \"bdpt_bytes_per_sample\": " << bd_bytes
               << ", \"erpt_evaluations_per_s\": " << erpt << ", \"erpt_bytes_per_chain\": " << sizeof(PathState)
               << ", \"mlt_mutations_per_s\": " << mlt_mps << ", \"mlt_bidirectional_alone_mutations_per_s\": "
               << mlt_bidir_mps << ", \"mlt_lens_proposals_per_s\": " << mlt_lens_mps
               << ", \"mlt_acceptance\": {\"bidirectional\": " << mlt_acc[0] << ", \"lens\": " << mlt_acc[1]
               << "}, \"mlt_bytes_per_chain\": " << mlt_bytes
               << ", \"mlt_manifold\": {\"mutations_per_s\": " << mf.mps << ", \"proposals_per_s\": "
               << mf_proposals_s << ", \"acceptance\": " << mf.acceptance[4]
               << ", \"walks_per_s\": " << mf_walks_s << ", \"walks_converged\": "
               << mf.converged << ", \"mean_newton_steps\": " << mf.mean_steps << "}"
               << ", \"mmlt_mutations_per_s\": " << mm.fused_mps << ", \"mmlt_bytes_per_chain\": " << mm.bytes_per_chain
               << ", \"mmlt_stage_ms\": {\"mutate\": " << mm.stage_ms[0] << ", \"evaluate\": " << mm.stage_ms[1]
               << ", \"accept\": " << mm.stage_ms[2] << ", \"splat\": " << mm.stage_ms[3] << "}"
               << ", \"chains\": " << cm.chains << ", \"bytes_per_chain\": " << cm.bytes_per_chain
               << ", \"mutations_per_s\": " << cm.fused_mps << ", \"staged_mutations_per_s\": " << cm.staged_mps
               << ", \"mutations_per_s_depth8\": " << c8.fused_mps << ", \"mutations_per_s_depth64\": " << c64.fused_mps
               << ", \"bytes_per_chain_depth8\": " << c8.bytes_per_chain
               << ", \"bytes_per_chain_depth64\": " << c64.bytes_per_chain << ", \"stage_ms\": {\"mutate\": "
               << cm.stage_ms[0] << ", \"evaluate\": " << cm.stage_ms[1] << ", \"accept\": " << cm.stage_ms[2]
               << ", \"splat\": " << cm.stage_ms[3] << "}}";
            first_scene = false;
        }
        js << "\n    ]}";
    }
    js << "\n  ]\n}\n";
    if (!b.json.empty()) {
        FILE* f = std::fopen(b.json.c_str(), "w");
        if (!f) throw InputError(b.json + ": cannot write");
        std::fputs(js.str().c_str(), f);
        std::fclose(f);
    }
    return 0;
}

}  // namespace mlt
