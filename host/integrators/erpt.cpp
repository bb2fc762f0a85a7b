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
#include <algorithm>
#include <random>

#include "chain_render.h"
#include "gpu_scene.h"
#include "resample.h"

namespace mlt {

RenderStats render_erpt(RenderContext& ctx, Film& film) {
    const RenderSettings& st = ctx.settings;
    const Scene& scene = ctx.scene;
    const size_t npix = (size_t)scene.camera.width * scene.camera.height;
    if (st.chain_length < 0) throw InputError("--chain-length must be at least 1");
    if (st.seeds_per_chain < 0) throw InputError("--seeds-per-chain must be at least 1");
    // Defaults from the door (30 s, 256x256): seeds per chain 4 and 64 steps gave relMSE 0.042; 1 and 16 0.106,
    // 1 and 64 0.19; pmc's 256 and 256 left a few long-lived blobs (Cornell 0.0126 against 0.0040).
    const unsigned L = (unsigned)(st.chain_length > 0 ? st.chain_length : 64);
    const size_t spc = (size_t)(st.seeds_per_chain > 0 ? st.seeds_per_chain : 4);
    ChainRunShared sh;
    sh.film.assign(npix * 3, 0.0);
    // --spp counts path evaluations per pixel, seeds and perturbations alike (as pmc's).
    sh.budget = st.spp > 0 ? (unsigned long long)st.spp * npix : (st.time_limit > 0 ? 0ull : 16ull * npix);
    std::atomic<unsigned long long> next{0};    // generation numbers, unique over the devices
    double passes = 0;                              // generations merged (one seed per pixel each)
    struct Kind {
        double proposed = 0, accepted = 0, jump = 0;
    } kinds[2];                                  // lens, caustic
    unsigned long long immobile = 0;
    std::vector<long long> chains_history;

    std::string err = run_on_devices(ctx, sh, [&](int di, Device& dev) {
        SceneInfo si = make_scene_info(scene, ctx.bvh, st.max_depth, st.rr_depth, make_filter(st.filter));
        GpuScene gs(dev, scene, ctx.bvh, si);
        BuildStats bs;
        Program& prog = dev.program("integrators/erpt.cl", program_defines(scene, st.features == "generic"), &bs);
        {
            std::lock_guard<std::mutex> lk(sh.mu);
            sh.build_seconds = std::max(sh.build_seconds, bs.seconds);
            sh.build_cached &= bs.from_cache;
            sh.bytes_per_chain = (int)sizeof(PathState);
        }
        sh.clock.start();
        cl_kernel ks = prog.kernel("erpt_seed"), kc = prog.kernel("erpt_chains");
        Buffer film_b = dev.alloc(npix * 3 * sizeof(float), nullptr, "film");
        Buffer seeds = dev.alloc(npix * sizeof(PathState), nullptr, "ERPT seed paths");
        Buffer energy = dev.alloc(npix * sizeof(float), nullptr, "ERPT seed energies");
        Buffer rays = dev.alloc(sizeof(cl_uint), nullptr, "ray counter");
        Buffer stats = dev.alloc(8 * sizeof(cl_uint), nullptr, "ERPT counters");
        size_t starts_cap = std::max<size_t>(1, npix / spc * 2);
        Buffer starts = dev.alloc(starts_cap * sizeof(cl_uint), nullptr, "ERPT chain starts");
        RngKey key = chain_rng_key(st.seed, di);
        std::mt19937 rng(key.k0 ^ (key.k1 * 2654435761u));
        std::vector<float> e(npix), host(npix * 3);
        std::vector<double> ed_in(npix);
        for (bool first = true;; first = false) {
            if (!first && sh.out_of_time(st)) break;  // at least one generation per device
            unsigned long long g = next.fetch_add(1);
            auto t0 = std::chrono::steady_clock::now();
            cl_uint i = gs.bind(ks, 0);
            set_arg(ks, i++, film_b);
            set_arg(ks, i++, seeds);
            set_arg(ks, i++, energy);
            set_arg(ks, i++, rays);
            set_arg(ks, i++, (cl_uint)st.seed);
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
                    starts = dev.alloc(starts_cap * sizeof(cl_uint), nullptr, "ERPT chain starts");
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
                set_arg(kc, j++, (cl_uint)(key.k0 ^ st.seed));
                set_arg(kc, j++, (cl_uint)g);
                dev.run(kc, list.size());
            }
            dev.read(film_b, host.data(), host.size() * sizeof(float));
            cl_uint r = 0, cs[8] = {0, 0, 0, 0, 0, 0, 0, 0};
            dev.read(rays, &r, sizeof r);
            dev.read(stats, cs, sizeof cs);
            dev.fill_zero(film_b);
            dev.fill_zero(rays);
            dev.fill_zero(stats);
            sh.launched(di, (double)npix + (double)cs[1] + (double)cs[6], t0);
            sh.spent += npix + cs[1] + cs[6];
            std::lock_guard<std::mutex> lk(sh.mu);
            for (size_t p = 0; p < host.size(); ++p) sh.film[p] += host[p];
            passes += 1;
            sh.mutations += cs[1] + cs[6];
            sh.rays += r;
            sh.chains_total += (long long)list.size();
            for (int k = 0; k < 2; ++k) {
                kinds[k].proposed += cs[k ? 6 : 1];
                kinds[k].accepted += cs[k ? 5 : 0];
                kinds[k].jump += (double)cs[k ? 7 : 3] / 1024.0 * (double)L;
            }
            immobile += cs[2];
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
    RenderStats rs = sh.stats("erpt", err);
    rs.samples = (unsigned long long)(passes * (double)npix) + sh.mutations;
    rs.uniform_samples = passes * (double)npix;
    const char* names[2] = {"lens", "caustic"};
    std::ostringstream kj, kt;
    for (int k = 0; k < 2; ++k) {
        double acc = kinds[k].proposed > 0 ? kinds[k].accepted / kinds[k].proposed : 0.0;
        double jump = kinds[k].accepted > 0 ? kinds[k].jump / kinds[k].accepted : 0.0;
        kj << (k ? ", " : "") << "{\"name\": \"" << names[k] << "\", \"proposed\": " << kinds[k].proposed
           << ", \"acceptance\": " << acc << ", \"accepted_fraction\": " << acc << ", \"mean_jump_px\": " << jump << "}";
        char b[160];
        std::snprintf(b, sizeof b, "%s%s perturbation: %.0f proposed, accepted %.3f, mean jump %.2f px", k ? "; " : "",
                      names[k], kinds[k].proposed, acc, jump);
        kt << b;
    }
    std::ostringstream o;
    o << "  \"generations\": " << passes << ",\n  \"chains_started\": " << sh.chains_total
      << ",\n  \"chains\": " << (passes > 0 ? (double)sh.chains_total / passes : 0.0)
      << ",\n  \"bytes_per_chain\": " << sizeof(PathState) << ",\n  \"chain_length\": " << L
      << ",\n  \"longest_rejection_run\": " << sh.longest_run
      << ",\n  \"mutations\": " << sh.mutations
      << ",\n  \"mutations_per_second\": " << sh.mutations / std::max(1e-9, rs.seconds)
      << ",\n  \"kinds\": [" << kj.str() << "],\n  \"chains_unevaluable\": " << immobile
      << ",\n  \"chains_per_generation\": [";
    for (size_t g = 0; g < chains_history.size(); ++g) o << (g ? ", " : "") << chains_history[g];
    o << "]";
    rs.extra_json = o.str();
    char buf[256];
    std::snprintf(buf, sizeof buf, "erpt: %.0f generations, %lld chains started (%zu bytes each), longest rejection run %u\n  ",
                  passes, sh.chains_total, sizeof(PathState), sh.longest_run);
    rs.extra_text = buf + kt.str() + "\n";
    double sum = 0;
    for (double v : sh.film) sum += v;
    if (err.empty() && passes > 0 && !(sum > 0))
        rs.warning = "erpt: no seed path carried light to the camera: the image is black (no light reaches the view)";
    return rs;
}

}  // namespace mlt
