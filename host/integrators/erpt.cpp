// erpt.cpp: energy redistribution path tracing in path space (Cline, Talbot
// and Egbert 2005) with Veach's lens perturbation; kernels/integrators/
// lens.h derives the measure and the acceptance, docs/erpt.md the rest.
//
// Generation g: one pt sample per pixel split into its paths. The paths no
// lens perturbation can move are deposited as they are; of the others one is
// kept per pixel with the sum of their energies e_i. The host starts n_i =
// floor(e_i / e_d + xi) chains at pixel i's path (systematic, E[n_i] = e_i /
// e_d); each makes L perturbations depositing e_d / L after each. The energy
// placed on paths has density F, every perturbation preserves F, so each
// generation is an unbiased image, normalised like pt's by its samples per pixel.
//
// mlt (Veach 1997, kernels/integrators/mlt.h) runs on the same driver: its
// seeds are bidirectional paths (one candidate per pixel) whose energies
// alone come back; chains started at candidate i replay its path into a slot
// of their own (the whole path, up to max depth + 1 vertices) and mutate it
// by bidirectional mutations and lens perturbations. Each chain deposits
// e_d = the generation's total seed energy / chains, which is Veach's b
// scaling with the chains started by resampling.
#include <algorithm>
#include <random>

#include "chain_render.h"
#include "gpu_scene.h"
#include "resample.h"
#include "shared/sampling.h"

namespace mlt {

namespace {

// A perturbation's three sizes as D-kernels (kernels/integrators/lens.h): the
// lens offset's outer radius or the caustic angle's bound. Weights adapted per
// generation by pmc's rule when --adapt-rate > 0 (Lai et al. 2007), else the
// middle size alone (as before); counters at `at` in the chain kernels' stats.
struct SizeFamily {
    const char* name;
    int at;
    std::vector<double> start;
    KindTotals total[3];
    std::vector<std::vector<double>> history;  // the first device's weights per generation

    SizeFamily(const char* n, int a, bool adapt)
        : name(n), at(a), start(adapt ? std::vector<double>{1 / 3.0, 1 / 3.0, 1 / 3.0} : std::vector<double>{0, 1, 0}) {}
    static cl_float4 cdf(const std::vector<double>& w) { return {{(float)w[0], (float)(w[0] + w[1]), 1.0f, 0.0f}}; }
    // One generation's counters: next weights (w unchanged unless adapting).
    void update(const cl_uint* cs, unsigned L, bool record, const RenderSettings& st, std::vector<double>& w) {
        std::vector<KindTotals> g(3);
        for (int k = 0; k < 3; ++k) {
            g[k].proposed = cs[at + 3 * k];
            g[k].accepted = cs[at + 3 * k + 1];
            g[k].sum_jump2 = (double)cs[at + 3 * k + 2] / 64.0 * (double)L;
            total[k].add(g[k]);
        }
        if (record) history.push_back(w);
        if (st.adapt_rate > 0) w = adapt_weights(w, g, st.adapt_rate, st.weight_floor);
    }
    void json(std::ostream& o, const double sizes[3]) const {
        o << ",\n  \"" << name << "_sizes\": [";
        for (int k = 0; k < 3; ++k) {
            const KindTotals& t = total[k];
            o << (k ? ", " : "") << "{\"size\": " << sizes[k] << ", \"proposed\": " << t.proposed
              << ", \"acceptance\": " << (t.proposed > 0 ? t.accepted / t.proposed : 0.0)
              << ", \"mean_credited_jump2\": " << (t.proposed > 0 ? t.sum_jump2 / t.proposed : 0.0) << "}";
        }
        o << "],\n  \"" << name << "_weights_per_generation\": [";
        for (size_t g = 0; g < history.size(); ++g)
            o << (g ? ", " : "") << "[" << history[g][0] << ", " << history[g][1] << ", " << history[g][2] << "]";
        o << "]";
    }
    std::string text(const char* what) const {
        if (history.empty()) return "";
        const std::vector<double>& w = history.back();
        double a[3];
        for (int k = 0; k < 3; ++k) a[k] = total[k].proposed > 0 ? total[k].accepted / total[k].proposed : 0.0;
        char b[240];
        std::snprintf(b, sizeof b, "  %s: weights %.3f / %.3f / %.3f after %zu generations, acceptance %.3f / %.3f / %.3f\n",
                      what, w[0], w[1], w[2], history.size(), a[0], a[1], a[2]);
        return b;
    }
};

// What differs between the two integrators on this driver.
struct EnergyChains {
    const char* name;
    const char* program;
    const char* seed_kernel;
    const char* chain_kernel;
    unsigned default_length;
    size_t default_spc;
    bool replay;             // mlt: seeds give energies only; chains replay them into slots of their own
    size_t state_bytes;      // per pixel (erpt) or per chain (mlt)
    const char* kinds[4];    // the mutation kinds of the stats (their first words name them in the JSON; null: none)
};

RenderStats render_energy_chains(RenderContext& ctx, Film& film, const EnergyChains& cfg) {
    const RenderSettings& st = ctx.settings;
    const Scene& scene = ctx.scene;
    const size_t npix = (size_t)scene.camera.width * scene.camera.height;
    if (st.chain_length < 0) throw InputError("--chain-length must be at least 1");
    if (st.seeds_per_chain < 0) throw InputError("--seeds-per-chain must be at least 1");
    const unsigned L = (unsigned)(st.chain_length > 0 ? st.chain_length : cfg.default_length);
    const size_t spc = (size_t)(st.seeds_per_chain > 0 ? st.seeds_per_chain : cfg.default_spc);
    ChainRunShared sh;
    sh.film.assign(npix * 3, 0.0);
    // --spp counts path evaluations per pixel, seeds and perturbations alike (as pmc's).
    sh.budget = st.spp > 0 ? (unsigned long long)st.spp * npix : (st.time_limit > 0 ? 0ull : 16ull * npix);
    std::atomic<unsigned long long> next{0};    // generation numbers, unique over the devices
    double passes = 0;                              // generations merged (one seed per pixel each)
    struct Kind {
        double proposed = 0, accepted = 0, jump = 0;
    } kinds[4];
    // Counters of kind k in the chain kernels' stats: accepted, proposed, summed per-chain mean jump x 1024.
    const int acc_at[4] = {0, 5, 8, 11}, prop_at[4] = {1, 6, 9, 12}, jump_at[4] = {3, 7, 10, 13};
    int nkinds = 0;
    while (nkinds < 4 && cfg.kinds[nkinds]) ++nkinds;
    unsigned long long immobile = 0;
    std::vector<long long> chains_history;
    if (!(st.weight_floor >= 0 && st.weight_floor * 3 < 1)) throw InputError("--weight-floor must be in [0, 1/3) here");
    const bool adapt = st.adapt_rate > 0;
    SizeFamily lens_f("lens", 14, adapt), angle_f("angle", 23, adapt);  // lens.h LENS_STATS, ANGLE_STATS

    std::string err = run_on_devices(ctx, sh, [&](int di, Device& dev) {
        SceneInfo si = make_scene_info(scene, ctx.bvh, st.max_depth, st.rr_depth, make_filter(st.filter));
        GpuScene gs(dev, scene, ctx.bvh, si);
        BuildStats bs;
        Program& prog = dev.program(cfg.program, program_defines(scene, st.features == "generic"), &bs);
        {
            std::lock_guard<std::mutex> lk(sh.mu);
            sh.build_seconds = std::max(sh.build_seconds, bs.seconds);
            sh.build_cached &= bs.from_cache;
            sh.bytes_per_chain = (int)cfg.state_bytes;
        }
        sh.clock.start();
        cl_kernel ks = prog.kernel(cfg.seed_kernel), kc = prog.kernel(cfg.chain_kernel);
        Buffer film_b = dev.alloc(npix * 3 * sizeof(float), nullptr, "film");
        Buffer energy = dev.alloc(npix * sizeof(float), nullptr, "seed energies");
        Buffer rays = dev.alloc(sizeof(cl_uint), nullptr, "ray counter");
        Buffer stats = dev.alloc(32 * sizeof(cl_uint), nullptr, "chain counters");
        size_t starts_cap = std::max<size_t>(1, npix / spc * 2);
        Buffer starts = dev.alloc(starts_cap * sizeof(cl_uint), nullptr, "chain starts");
        // erpt: a seed path per pixel; mlt: a path slot per chain (grown with the chains).
        size_t seeds_cap = cfg.replay ? starts_cap : npix;
        Buffer seeds = dev.alloc(seeds_cap * cfg.state_bytes, nullptr, cfg.replay ? "mlt chain paths" : "ERPT seed paths");
        RngKey key = chain_rng_key(st.seed, di);
        // The chains' key mixes the seed and the device (key.k0 is the seed itself: xor-ing them, as before,
        // gave every --seed the same perturbations). mlt's chains replay their seeds: both kernels use it.
        const cl_uint chain_seed = key.k0 ^ (key.k1 * 0x9e3779b9u), seed_seed = cfg.replay ? chain_seed : (cl_uint)st.seed;
        std::mt19937 rng(key.k0 ^ (key.k1 * 2654435761u));
        std::vector<float> e(npix), host(npix * 3);
        std::vector<double> ed_in(npix);
        std::vector<double> lens_w = lens_f.start, angle_w = angle_f.start;
        for (bool first = true;; first = false) {
            if (!first && sh.out_of_time(st)) break;  // at least one generation per device
            unsigned long long g = next.fetch_add(1);
            auto t0 = std::chrono::steady_clock::now();
            cl_uint i = gs.bind(ks, 0);
            if (!cfg.replay) {
                set_arg(ks, i++, film_b);
                set_arg(ks, i++, seeds);
            }
            set_arg(ks, i++, energy);
            set_arg(ks, i++, rays);
            set_arg(ks, i++, seed_seed);
            set_arg(ks, i++, (cl_uint)g);
            dev.run(ks, npix);
            dev.read(energy, e.data(), npix * sizeof(float));
            double total = 0;
            for (size_t p = 0; p < npix; ++p) total += ed_in[p] = std::isfinite(e[p]) && e[p] > 0 ? (double)e[p] : 0.0;
            // e_d: the chains per generation one per seeds_per_chain seeds (at least one).
            double ed = st.energy_quantum > 0 ? st.energy_quantum
                                              : total / (double)std::max<size_t>(1, npix / spc);
            std::vector<unsigned> list = total > 0 ? chains_from_energy(ed_in, ed, rng) : std::vector<unsigned>();
            if (!list.empty()) {
                if (list.size() > starts_cap) {
                    starts_cap = list.size() * 2;
                    starts = dev.alloc(starts_cap * sizeof(cl_uint), nullptr, "chain starts");
                }
                if (cfg.replay && list.size() > seeds_cap) {
                    seeds_cap = list.size() * 2;
                    seeds = dev.alloc(seeds_cap * cfg.state_bytes, nullptr, "mlt chain paths");
                }
                dev.write(starts, list.data(), list.size() * sizeof(cl_uint));
                cl_uint j = gs.bind(kc, 0);
                set_arg(kc, j++, film_b);
                set_arg(kc, j++, seeds);
                set_arg(kc, j++, starts);
                set_arg(kc, j++, rays);
                set_arg(kc, j++, stats);
                set_arg(kc, j++, (cl_uint)list.size());
                set_arg(kc, j++, (cl_uint)L);
                set_arg(kc, j++, (cl_float)ed);
                set_arg(kc, j++, chain_seed);
                set_arg(kc, j++, (cl_uint)g);
                if (cfg.replay) set_arg(kc, j++, (cl_float)st.perturb_share);
                set_arg(kc, j++, SizeFamily::cdf(lens_w));
                set_arg(kc, j++, SizeFamily::cdf(angle_w));
                set_arg(kc, j++, (cl_float)st.jump_cap);
                dev.run(kc, list.size());
            }
            dev.read(film_b, host.data(), host.size() * sizeof(float));
            cl_uint r = 0, cs[32] = {0};
            dev.read(rays, &r, sizeof r);
            dev.read(stats, cs, sizeof cs);
            dev.fill_zero(film_b);
            dev.fill_zero(rays);
            dev.fill_zero(stats);
            const unsigned long long proposed = (unsigned long long)cs[1] + cs[6] + cs[9] + cs[12];
            sh.launched(di, (double)npix + (double)proposed, t0);
            sh.spent += npix + proposed;
            std::lock_guard<std::mutex> lk(sh.mu);
            for (size_t p = 0; p < host.size(); ++p) sh.film[p] += host[p];
            passes += 1;
            sh.mutations += proposed;
            sh.rays += r;
            sh.chains_total += (long long)list.size();
            for (int k = 0; k < nkinds; ++k) {
                kinds[k].proposed += cs[prop_at[k]];
                kinds[k].accepted += cs[acc_at[k]];
                kinds[k].jump += (double)cs[jump_at[k]] / 1024.0 * (double)L;
            }
            immobile += cs[2];
            lens_f.update(cs, L, di == 0, st, lens_w);
            angle_f.update(cs, L, di == 0, st, angle_w);
            sh.longest_run = std::max(sh.longest_run, (unsigned)cs[4]);
            if (di == 0) chains_history.push_back((long long)list.size());
        }
    }, [&] {
        Film f(film.width, film.height, film.filter);
        f.sum = sh.film;
        f.scale = passes > 0 ? 1.0 / passes : 0.0;
        return f.image();
    });

    film.sum = sh.film;
    film.scale = passes > 0 ? 1.0 / passes : 0.0;
    RenderStats rs = sh.stats(cfg.name, err);
    rs.samples = (unsigned long long)(passes * (double)npix) + sh.mutations;
    rs.uniform_samples = passes * (double)npix;
    const char* const* names = cfg.kinds;
    std::ostringstream kj, kt;
    for (int k = 0; k < nkinds; ++k) {
        double acc = kinds[k].proposed > 0 ? kinds[k].accepted / kinds[k].proposed : 0.0;
        double jump = kinds[k].accepted > 0 ? kinds[k].jump / kinds[k].accepted : 0.0;
        std::string name = names[k];
        name = name.substr(0, name.find(' '));
        kj << (k ? ", " : "") << "{\"name\": \"" << name << "\", \"proposed\": " << kinds[k].proposed
           << ", \"acceptance\": " << acc << ", \"accepted_fraction\": " << acc << ", \"mean_jump_px\": " << jump << "}";
        char b[160];
        std::snprintf(b, sizeof b, "%s%s: %.0f proposed, accepted %.3f, mean jump %.2f px", k ? "; " : "",
                      names[k], kinds[k].proposed, acc, jump);
        kt << b;
    }
    std::ostringstream o;
    o << "  \"generations\": " << passes << ",\n  \"chains_started\": " << sh.chains_total
      << ",\n  \"chains\": " << (passes > 0 ? (double)sh.chains_total / passes : 0.0)
      << ",\n  \"bytes_per_chain\": " << cfg.state_bytes << ",\n  \"chain_length\": " << L
      << ",\n  \"longest_rejection_run\": " << sh.longest_run
      << ",\n  \"mutations\": " << sh.mutations
      << ",\n  \"mutations_per_second\": " << sh.mutations / std::max(1e-9, rs.seconds)
      << ",\n  \"kinds\": [" << kj.str() << "],\n  \"chains_unevaluable\": " << immobile
      ;
    {
        // the sizes the kernels use (shared/sampling.h): pixels and radians
        double r2[3], t2[3];
        for (int k = 0; k < 3; ++k) {
            r2[k] = mlt_cl::lens_r2_size(scene.camera.width, scene.camera.height, k);
            t2[k] = mlt_cl::caustic_t2_size(k);
        }
        lens_f.json(o, r2);
        angle_f.json(o, t2);
    }
    o << ",\n  \"chains_per_generation\": [";
    for (size_t g = 0; g < chains_history.size(); ++g) o << (g ? ", " : "") << chains_history[g];
    o << "]";
    rs.extra_json = o.str();
    char buf[256];
    std::snprintf(buf, sizeof buf, "%s: %.0f generations, %lld chains started (%zu bytes each), longest rejection run %u\n  ",
                  cfg.name, passes, sh.chains_total, cfg.state_bytes, sh.longest_run);
    rs.extra_text = buf + kt.str() + "\n";
    if (adapt) {
        rs.extra_text += lens_f.text("lens sizes (1/4, 1, 4 x 5% of the image)");
        if (angle_f.total[0].proposed + angle_f.total[1].proposed + angle_f.total[2].proposed > 0)
            rs.extra_text += angle_f.text("angle sizes (0.025, 0.1, 0.4 rad)");
    }
    double sum = 0;
    for (double v : sh.film) sum += v;
    if (err.empty() && passes > 0 && !(sum > 0))
        rs.warning = std::string(cfg.name) + ": no seed path carried light to the camera: the image is black (no light reaches the view)";
    return rs;
}

}  // namespace

RenderStats render_erpt(RenderContext& ctx, Film& film) {
    // Defaults from the door (30 s, 256x256): seeds per chain 4 and 64 steps gave relMSE 0.042; 1 and 16 0.106,
    // 1 and 64 0.19; pmc's 256 and 256 left a few long-lived blobs (Cornell 0.0126 against 0.0040).
    EnergyChains cfg{"erpt", "integrators/erpt.cl", "erpt_seed", "erpt_chains", 64, 4, false, sizeof(PathState),
                     {"lens perturbation", "caustic perturbation", nullptr, nullptr}};
    return render_energy_chains(ctx, film, cfg);
}

RenderStats render_mlt(RenderContext& ctx, Film& film) {
    for (const Light& l : ctx.scene.lights)
        if (l.type == LIGHT_ENV || l.type == LIGHT_DIRECTIONAL)
            throw InputError("--integrator mlt: the scene has an environment or distant light, which mlt's path space "
                             "does not hold yet (use pt, bdpt, mmlt or erpt)");
    // kernels/integrators/mlt.h: MV_MAX_VERTS vertices at most (seeds build whole paths in private memory).
    if (ctx.settings.max_depth > 64)
        throw InputError("--integrator mlt holds paths of at most 65 vertices: --max-depth 64 at most (got " +
                         std::to_string(ctx.settings.max_depth) + ")");
    const size_t slot = (size_t)(ctx.settings.max_depth + 2) * sizeof(LightVertex);
    EnergyChains cfg{"mlt", "integrators/mlt.cl", "mlt_seed", "mlt_chains", 256, 16, true, slot,
                     {"bidirectional mutation", "lens perturbation", "caustic perturbation", "multi-chain perturbation"}};
    return render_energy_chains(ctx, film, cfg);
}

}  // namespace mlt
