// energy_chains.cpp: energy redistribution path tracing in path space (Cline, Talbot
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
//
// pmc runs generations of this driver among its own (pmc.cpp, --pmc-paths):
// EnergyChainDevice is one device's part.
#include "energy_chains.h"

#include <algorithm>
#include <cstdlib>
#include <random>

#include "metrics.h"
#include "resample.h"
#include "shared/sampling.h"

namespace mlt {

SizeFamily::SizeFamily(const char* n, int a, bool adapt)
    : name(n), at(a), start(adapt ? std::vector<double>{1 / 3.0, 1 / 3.0, 1 / 3.0} : std::vector<double>{0, 1, 0}) {}

cl_float4 SizeFamily::cdf(const std::vector<double>& w) { return {{(float)w[0], (float)(w[0] + w[1]), 1.0f, 0.0f}}; }

void SizeFamily::update(const cl_uint* cs, unsigned L, bool record, const RenderSettings& st, std::vector<double>& w) {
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

void SizeFamily::json(std::ostream& o, const double sizes[3]) const {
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

std::string SizeFamily::text(const char* what) const {
    if (history.empty()) return "";
    const std::vector<double>& w = history.back();
    double a[3];
    for (int k = 0; k < 3; ++k) a[k] = total[k].proposed > 0 ? total[k].accepted / total[k].proposed : 0.0;
    char b[240];
    std::snprintf(b, sizeof b, "  %s: weights %.3f / %.3f / %.3f after %zu generations, acceptance %.3f / %.3f / %.3f\n",
                  what, w[0], w[1], w[2], history.size(), a[0], a[1], a[2]);
    return b;
}

EnergyChains erpt_chains_config() {
    // Defaults from the door (30 s, 256x256): seeds per chain 4 and 64 steps gave relMSE 0.042; 1 and 16 0.106,
    // 1 and 64 0.19; pmc's 256 and 256 left a few long-lived blobs (Cornell 0.0126 against 0.0040).
    return {"erpt", "integrators/erpt.cl", "erpt_seed", "erpt_chains", 64, 4, false, sizeof(PathState), 0,
            {"lens perturbation", "caustic perturbation", nullptr, nullptr}};
}

MltLayout mlt_layout(int max_depth) {
    MltLayout m;
    const size_t maxv = (size_t)max_depth + 1;
    m.slot = maxv + 1;
    m.ratio = (3 * (maxv + 2) + 7) / 8;  // three float4 arrays of maxv + 2, 8 float4 per LightVertex
    m.chain = m.slot + maxv + m.ratio;
    m.seed = 2 * maxv + m.ratio;
    return m;
}

EnergyChains mlt_chains_config(const RenderContext& ctx) {
    const MltLayout m = mlt_layout(ctx.settings.max_depth);
    return {"mlt", "integrators/mlt.cl", "mlt_seed", "mlt_chains", 256, 16, true, m.chain * sizeof(LightVertex),
            m.seed * sizeof(LightVertex),
            {"bidirectional mutation", "lens perturbation", "caustic perturbation", "multi-chain perturbation",
             "manifold perturbation"}};
}

namespace {
// Counters of kind k in the chain kernels' stats (erpt.cl, mlt.cl): accepted, proposed, summed per-chain mean
// jump x 1024.
const int kAcceptedAt[kMaxEnergyKinds] = {0, 5, 8, 11, 32}, kProposedAt[kMaxEnergyKinds] = {1, 6, 9, 12, 33},
          kJumpAt[kMaxEnergyKinds] = {3, 7, 10, 13, 34};

// mlt's seed scratch and chain slots run in batches of at most this many bytes: `cap`, and a quarter of the
// device's largest allocation (MLT_BATCH_BYTES=N: N bytes, for the tests of batching).
size_t batch_budget(const Device& dev, size_t cap) {
    const char* env = std::getenv("MLT_BATCH_BYTES");
    const size_t given = env ? (size_t)std::strtoull(env, nullptr, 10) : 0;
    return given ? given : std::min<size_t>(cap, (size_t)(dev.info().max_alloc / 4));
}

SceneInfo energy_scene_info(const RenderContext& ctx) {
    const RenderSettings& st = ctx.settings;
    return make_scene_info(ctx.scene, ctx.bvh, st.max_depth, st.rr_depth, make_filter(st.filter));
}
}  // namespace

EnergyChainDevice::EnergyChainDevice(RenderContext& ctx, Device& dev, int di, const EnergyChains& cfg,
                                     BuildStats* build)
    : dev_(dev),
      cfg_(cfg),
      st_(ctx.settings),
      npix_((size_t)ctx.scene.camera.width * ctx.scene.camera.height),
      gs_(dev, ctx.scene, ctx.bvh, energy_scene_info(ctx)) {
    // pmc's --chain-length and --seeds-per-chain are its own chains': its path chains keep these defaults.
    const bool own = !st_.is_pmc();
    L_ = (unsigned)(own && st_.chain_length > 0 ? st_.chain_length : cfg.default_length);
    spc_ = (size_t)(own && st_.seeds_per_chain > 0 ? st_.seeds_per_chain : cfg.default_spc);
    Program& prog = dev.program(cfg.program, program_defines(ctx.scene, st_.features == "generic"), build);
    ks_ = prog.kernel(cfg.seed_kernel);
    kc_ = prog.kernel(cfg.chain_kernel);
    film_ = dev.alloc(npix_ * 3 * sizeof(float), nullptr, "film");
    energy_ = dev.alloc(npix_ * sizeof(float), nullptr, "seed energies");
    // mlt: each seed's film point and colour, deposited if its chain cannot replay it
    if (cfg.replay) seed_info_ = dev.alloc(npix_ * 2 * sizeof(cl_float4), nullptr, "mlt seed film points");
    // mlt: seed candidates run in batches, so that their walks' scratch (sized to the depth) stays within
    // 256 MiB (batch_budget)
    if (cfg.seed_bytes > 0) {
        seed_batch_ = std::max<size_t>(1, std::min(npix_, batch_budget(dev, (size_t)256 << 20) / cfg.seed_bytes));
        seed_scratch_ = dev.alloc(seed_batch_ * cfg.seed_bytes, nullptr, "mlt seed walks");
    }
    rays_ = dev.alloc(sizeof(cl_uint), nullptr, "ray counter");
    stats_ = dev.alloc(sizeof(EnergyGeneration::cs), nullptr, "chain counters");
    starts_cap_ = std::max<size_t>(1, npix_ / spc_ * 2);
    starts_ = dev.alloc(starts_cap_ * sizeof(cl_uint), nullptr, "chain starts");
    // erpt: a seed path per pixel; mlt: a path slot per chain (grown with the chains).
    // mlt: the chains run in batches whose slots (sized to the depth) stay within 512 MiB (batch_budget)
    if (cfg.replay) chain_batch_ = std::max<size_t>(1, batch_budget(dev, (size_t)512 << 20) / cfg.state_bytes);
    seeds_cap_ = cfg.replay ? std::min(starts_cap_, chain_batch_) : npix_;
    seeds_ = dev.alloc(seeds_cap_ * cfg.state_bytes, nullptr, cfg.replay ? "mlt chain paths" : "ERPT seed paths");
    RngKey key = chain_rng_key(st_.seed, di);
    // The chains' key mixes the seed and the device (key.k0 is the seed itself: xor-ing them, as before,
    // gave every --seed the same perturbations). mlt's chains replay their seeds: both kernels use it.
    chain_seed_ = key.k0 ^ (key.k1 * 0x9e3779b9u);
    seed_seed_ = cfg.replay ? chain_seed_ : (cl_uint)st_.seed;
    rng_.seed(key.k0 ^ (key.k1 * 2654435761u));
    e_.resize(npix_);
    ed_in_.resize(npix_);
}

void EnergyChainDevice::run(unsigned long long g, const std::vector<double>& lens_w,
                            const std::vector<double>& angle_w, EnergyGeneration& out) {
    cl_uint i = gs_.bind(ks_, 0);
    if (!cfg_.replay) {
        set_arg(ks_, i++, film_);
        set_arg(ks_, i++, seeds_);
    }
    set_arg(ks_, i++, energy_);
    if (cfg_.replay) set_arg(ks_, i++, seed_info_);
    set_arg(ks_, i++, rays_);
    if (cfg_.replay) {
        set_arg(ks_, i++, seed_scratch_);
        for (size_t first = 0; first < npix_; first += seed_batch_) {
            const size_t n = std::min(seed_batch_, npix_ - first);
            set_arg(ks_, i, (cl_uint)first);
            set_arg(ks_, i + 1, (cl_uint)n);
            set_arg(ks_, i + 2, seed_seed_);
            set_arg(ks_, i + 3, (cl_uint)g);
            dev_.run(ks_, n);
        }
    } else {
        set_arg(ks_, i++, seed_seed_);
        set_arg(ks_, i++, (cl_uint)g);
        dev_.run(ks_, npix_);
    }
    dev_.read(energy_, e_.data(), npix_ * sizeof(float));
    double total = 0;
    for (size_t p = 0; p < npix_; ++p) total += ed_in_[p] = std::isfinite(e_[p]) && e_[p] > 0 ? (double)e_[p] : 0.0;
    // e_d: the chains per generation one per seeds_per_chain seeds (at least one).
    double ed = st_.energy_quantum > 0 ? st_.energy_quantum : total / (double)std::max<size_t>(1, npix_ / spc_);
    std::vector<unsigned> list = total > 0 ? chains_from_energy(ed_in_, ed, rng_) : std::vector<unsigned>();
    if (!list.empty()) {
        if (list.size() > starts_cap_) {
            starts_cap_ = list.size() * 2;
            starts_ = dev_.alloc(starts_cap_ * sizeof(cl_uint), nullptr, "chain starts");
        }
        if (cfg_.replay && list.size() > seeds_cap_ && seeds_cap_ < chain_batch_) {
            seeds_cap_ = std::min(list.size() * 2, chain_batch_);
            seeds_ = dev_.alloc(seeds_cap_ * cfg_.state_bytes, nullptr, "mlt chain paths");
        }
        dev_.write(starts_, list.data(), list.size() * sizeof(cl_uint));
        cl_uint j = gs_.bind(kc_, 0);
        set_arg(kc_, j++, film_);
        set_arg(kc_, j++, seeds_);
        set_arg(kc_, j++, starts_);
        if (cfg_.replay) set_arg(kc_, j++, seed_info_);
        set_arg(kc_, j++, rays_);
        set_arg(kc_, j++, stats_);
        const cl_uint count_at = j++;
        set_arg(kc_, j++, (cl_uint)L_);
        set_arg(kc_, j++, (cl_float)ed);
        set_arg(kc_, j++, chain_seed_);
        set_arg(kc_, j++, (cl_uint)g);
        if (cfg_.replay) set_arg(kc_, j++, (cl_float)st_.perturb_share);
        set_arg(kc_, j++, SizeFamily::cdf(lens_w));
        set_arg(kc_, j++, SizeFamily::cdf(angle_w));
        set_arg(kc_, j++, (cl_float)st_.jump_cap);
        if (cfg_.replay) set_arg(kc_, j++, (cl_int)st_.manifold);
        const size_t batch = cfg_.replay ? seeds_cap_ : list.size();
        for (size_t first = 0; first < list.size(); first += batch) {
            const size_t n = std::min(batch, list.size() - first);
            set_arg(kc_, count_at, (cl_uint)n);
            if (cfg_.replay) set_arg(kc_, j, (cl_uint)first);
            dev_.run(kc_, n);
        }
    }
    out.film.resize(npix_ * 3);
    dev_.read(film_, out.film.data(), out.film.size() * sizeof(float));
    dev_.read(rays_, &out.rays, sizeof out.rays);
    dev_.read(stats_, out.cs, sizeof out.cs);
    dev_.fill_zero(film_);
    dev_.fill_zero(rays_);
    dev_.fill_zero(stats_);
    out.chains = list.size();
    out.energy = total;
    out.ed = ed;
    out.proposed = 0;
    for (int k : kProposedAt) out.proposed += out.cs[k];
}

EnergyChainTotals::EnergyChainTotals(const EnergyChains& c, const RenderSettings& st)
    : cfg(c), lens_f("lens", 14, st.adapt_rate > 0), angle_f("angle", 23, st.adapt_rate > 0) {  // lens.h LENS_STATS, ANGLE_STATS
    while (nkinds < kMaxEnergyKinds && cfg.kinds[nkinds]) ++nkinds;
}

void EnergyChainTotals::add(const EnergyGeneration& g, unsigned L, bool first_device, const RenderSettings& st,
                            std::vector<double>& lens_w, std::vector<double>& angle_w) {
    for (int k = 0; k < nkinds; ++k) {
        kinds[k].proposed += g.cs[kProposedAt[k]];
        kinds[k].accepted += g.cs[kAcceptedAt[k]];
        kinds[k].jump += (double)g.cs[kJumpAt[k]] / 1024.0 * (double)L;
    }
    immobile += g.cs[2];
    manifold_walks += g.cs[35];
    manifold_steps += g.cs[36];
    manifold_converged += g.cs[37];
    lens_f.update(g.cs, L, first_device, st, lens_w);
    angle_f.update(g.cs, L, first_device, st, angle_w);
    if (first_device) chains_history.push_back((long long)g.chains);
    generations += 1;
}

std::string EnergyChainTotals::json(const Scene& scene) const {
    std::ostringstream o;
    o << "  \"kinds\": [";
    for (int k = 0; k < nkinds; ++k) {
        double acc = kinds[k].acceptance(), jump = kinds[k].mean_jump();
        std::string name = cfg.kinds[k];
        name = name.substr(0, name.find(' '));
        o << (k ? ", " : "") << "{\"name\": \"" << name << "\", \"proposed\": " << kinds[k].proposed
          << ", \"acceptance\": " << acc << ", \"accepted_fraction\": " << acc << ", \"mean_jump_px\": " << jump << "}";
    }
    o << "],\n  \"chains_unevaluable\": " << immobile;
    if (nkinds > 4)
        o << ",\n  \"manifold_walks\": " << manifold_walks << ", \"manifold_mean_steps\": "
          << (manifold_walks > 0 ? manifold_steps / manifold_walks : 0.0) << ", \"manifold_walks_converged\": "
          << (manifold_walks > 0 ? manifold_converged / manifold_walks : 0.0);
    // the sizes the kernels use (shared/sampling.h): pixels and radians
    double r2[3], t2[3];
    for (int k = 0; k < 3; ++k) {
        r2[k] = mlt_cl::lens_r2_size(scene.camera.width, scene.camera.height, k);
        t2[k] = mlt_cl::caustic_t2_size(k);
    }
    lens_f.json(o, r2);
    angle_f.json(o, t2);
    o << ",\n  \"chains_per_generation\": [";
    for (size_t g = 0; g < chains_history.size(); ++g) o << (g ? ", " : "") << chains_history[g];
    o << "]";
    return o.str();
}

std::string EnergyChainTotals::text() const {
    std::string t = "  ";
    for (int k = 0; k < nkinds; ++k) {
        double acc = kinds[k].acceptance(), jump = kinds[k].mean_jump();
        char b[160];
        std::snprintf(b, sizeof b, "%s%s: %.0f proposed, accepted %.3f, mean jump %.2f px", k ? "; " : "",
                      cfg.kinds[k], kinds[k].proposed, acc, jump);
        t += b;
    }
    t += "\n";
    if (lens_f.start[0] > 0) {  // adapting
        t += lens_f.text("lens sizes (1/4, 1, 4 x 5% of the image)");
        if (angle_f.total[0].proposed + angle_f.total[1].proposed + angle_f.total[2].proposed > 0)
            t += angle_f.text("angle sizes (0.025, 0.1, 0.4 rad)");
    }
    return t;
}

namespace {

RenderStats render_energy_chains(RenderContext& ctx, Film& film, const EnergyChains& cfg) {
    const RenderSettings& st = ctx.settings;
    const Scene& scene = ctx.scene;
    const size_t npix = (size_t)scene.camera.width * scene.camera.height;
    if (st.chain_length < 0) throw InputError("--chain-length must be at least 1");
    if (st.seeds_per_chain < 0) throw InputError("--seeds-per-chain must be at least 1");
    ChainRunShared sh;
    sh.film.assign(npix * 3, 0.0);
    // --spp counts path evaluations per pixel, seeds and perturbations alike (as pmc's).
    sh.budget = st.spp > 0 ? (unsigned long long)st.spp * npix : (st.time_limit > 0 || st.target_error > 0 ? 0ull : 16ull * npix);
    std::atomic<unsigned long long> next{0};    // generation numbers, unique over the devices
    if (!(st.weight_floor >= 0 && st.weight_floor * 3 < 1)) throw InputError("--weight-floor must be in [0, 1/3) here");
    EnergyChainTotals tot(cfg, st);
    unsigned L = 0;
    // The reference-free estimate: the even generations against the odd (each an independent unbiased
    // image: fresh seeds, chains that end with it), from one generation in each.
    sh.half.assign(npix * 3, 0.0);
    double half_generations = 0;
    sh.watch.halves = [&] {
        return sh.halves(film, [&](double& scale, double& n, double& nh) {
            n = tot.generations;
            nh = half_generations;
            scale = n > 0 ? 1.0 / n : 0.0;
            return n >= 2;
        });
    };

    std::string err = run_on_devices(ctx, sh, [&](int di, Device& dev) {
        BuildStats bs;
        EnergyChainDevice ec(ctx, dev, di, cfg, &bs);
        {
            std::lock_guard<std::mutex> lk(sh.mu);
            sh.build_seconds = std::max(sh.build_seconds, bs.seconds);
            sh.build_cached &= bs.from_cache;
            sh.bytes_per_chain = (int)cfg.state_bytes;
            L = ec.chain_length();
        }
        sh.clock.start();
        std::vector<double> lens_w = tot.lens_f.start, angle_w = tot.angle_f.start;
        EnergyGeneration gen;
        for (bool first = true;; first = false) {
            if (!first && sh.out_of_time(st)) break;  // at least one generation per device
            auto t0 = std::chrono::steady_clock::now();
            const unsigned long long g = next.fetch_add(1);
            ec.run(g, lens_w, angle_w, gen);
            sh.launched(di, (double)npix + (double)gen.proposed, t0);
            sh.spent += npix + gen.proposed;
            std::lock_guard<std::mutex> lk(sh.mu);
            for (size_t p = 0; p < gen.film.size(); ++p) sh.film[p] += gen.film[p];
            if (g % 2 == 0) {
                for (size_t p = 0; p < gen.film.size(); ++p) sh.half[p] += gen.film[p];
                half_generations += 1;
            }
            sh.mutations += gen.proposed;
            sh.rays += gen.rays;
            sh.chains_total += (long long)gen.chains;
            tot.add(gen, ec.chain_length(), di == 0, st, lens_w, angle_w);
            sh.longest_run = std::max(sh.longest_run, (unsigned)gen.cs[4]);
        }
    }, [&] {
        Film f(film.width, film.height, film.filter);
        f.sum = sh.film;
        f.scale = tot.generations > 0 ? 1.0 / tot.generations : 0.0;
        return f.image();
    });

    const double passes = tot.generations;
    film.sum = sh.film;
    film.scale = passes > 0 ? 1.0 / passes : 0.0;
    RenderStats rs = sh.stats(cfg.name, err);
    sh.watch.finish(rs);
    rs.samples = (unsigned long long)(passes * (double)npix) + sh.mutations;
    rs.uniform_samples = passes * (double)npix;
    std::ostringstream o;
    o << "  \"generations\": " << passes << ",\n  \"chains_started\": " << sh.chains_total
      << ",\n  \"chains\": " << (passes > 0 ? (double)sh.chains_total / passes : 0.0)
      << ",\n  \"bytes_per_chain\": " << cfg.state_bytes << ",\n  \"chain_length\": " << L
      << ",\n  \"longest_rejection_run\": " << sh.longest_run
      << ",\n  \"mutations\": " << sh.mutations
      << ",\n  \"mutations_per_second\": " << sh.mutations / std::max(1e-9, rs.seconds)
      << ",\n" << tot.json(scene);
    rs.extra_json = o.str();
    char buf[256];
    std::snprintf(buf, sizeof buf, "%s: %.0f generations, %lld chains started (%zu bytes each), longest rejection run %u\n",
                  cfg.name, passes, sh.chains_total, cfg.state_bytes, sh.longest_run);
    rs.extra_text = buf + tot.text();
    sh.watch.report(rs);
    double sum = 0;
    for (double v : sh.film) sum += v;
    if (err.empty() && passes > 0 && !(sum > 0))
        rs.warning = std::string(cfg.name) + ": no seed path carried light to the camera: the image is black (no light reaches the view)";
    return rs;
}

}  // namespace

RenderStats render_erpt(RenderContext& ctx, Film& film) { return render_energy_chains(ctx, film, erpt_chains_config()); }

RenderStats render_mlt(RenderContext& ctx, Film& film) { return render_energy_chains(ctx, film, mlt_chains_config(ctx)); }

}  // namespace mlt
