// pmc.cpp: population Monte Carlo energy redistribution path tracing
// (Cline et al. 2005 ERPT; Lai et al. 2007 PMC-ERPT; Douc et al. 2007 for the
// adaptive mixture). See docs/pmc.md for the unbiasedness argument.
//
// Generation g: N seed paths u_i by path tracing (stratified over the image),
// energy e_i = npix F(u_i) / N. The host starts n_i = floor(e_i / e_d + xi)
// chains at u_i (E[n_i] = e_i / e_d: weak seeds die, strong ones fork); each
// chain makes L mutations that preserve F and deposits e_d/L * h C/F after each
// (expected-value splats). Averaged over seeds this equals the path tracer's
// expectation, so every generation is an unbiased image and their mean is too.
// Between generations the host re-weights the mutation kinds from what it read
// back (acceptance, capped expected squared image-plane jump), with a floor.
//
// --pmc-paths erpt|mlt adds path-space chains (energy_chains.h: Veach's lens,
// caustic and multi-chain perturbations, with mlt bidirectional mutations) as
// a second family of kernels beside the Kelemen steps: each generation is the
// path chains' with probability w and the primary-sample chains' otherwise
// (docs/pmc.md, "Two state spaces"). w is adapted between generations toward
// the family with the smaller relMSE x seconds, measured from each family's
// own generations.
#include <algorithm>
#include <memory>
#include <optional>
#include <random>

#include "chain_render.h"
#include "energy_chains.h"
#include "metrics.h"
#include "population.h"
#include "resample.h"

namespace mlt {

// Next generation's weights: blend of the old weights and the kinds' efficiency
// (expected squared image-plane jump per proposal, capped), with a floor.
std::vector<double> adapt_weights(const std::vector<double>& w, const std::vector<KindTotals>& k, double rate,
                                  double floor) {
    std::vector<double> score(w.size(), 0.0);
    double total = 0;
    for (size_t i = 0; i < w.size() && i < k.size(); ++i) {
        score[i] = k[i].proposed > 0 ? k[i].sum_jump2 / k[i].proposed : 0.0;
        total += score[i];
    }
    std::vector<double> out(w.size());
    double sum = 0;
    for (size_t i = 0; i < w.size(); ++i) {
        // A kind that was not tried keeps its weight.
        double target = (total > 0 && i < k.size() && k[i].proposed > 0) ? score[i] / total : w[i];
        out[i] = (1 - rate) * w[i] + rate * target;
        sum += out[i];
    }
    for (double& x : out) x /= sum;
    // Floor: raise small weights to `floor` and scale the others down to keep the sum 1.
    for (int iter = 0; iter < 4; ++iter) {
        double deficit = 0, rest = 0;
        for (double x : out) (x < floor ? deficit += floor - x : rest += x);
        if (deficit <= 0) break;
        for (double& x : out) x = x < floor ? floor : x * (1 - deficit / rest);
    }
    return out;
}

// One family's generations (pmc --pmc-paths) summed in two halves by parity,
// as luminance (4 bytes a pixel a half): the halves' difference is the
// realized error of the family's own image.
struct FamilyError {
    std::vector<float> half[2];
    int n[2] = {0, 0};
    double seconds = 0;
    template <class T>
    void add(const std::vector<T>& film, double secs) {
        int k = n[0] > n[1] ? 1 : 0;
        std::vector<float>& h = half[k];
        if (h.empty()) h.assign(film.size() / 3, 0.0f);
        for (size_t i = 0; i < h.size(); ++i) h[i] += (float)luminance(&film[3 * i]);
        ++n[k];
        seconds += secs;
    }
    int count() const { return n[0] + n[1]; }
    double mean_seconds() const { return seconds / count(); }
    bool measured() const { return n[0] > 0 && n[1] > 0; }
    double at(int k, size_t i) const { return (double)half[k][i] / n[k]; }
};

// The luminance of an rgb film (3 doubles a pixel) times `scale`, averaged
// over the part of a 5x5 box inside the image (two 1-D passes).
static std::vector<float> box5_luminance(const std::vector<double>& rgb, double scale, int w, int h) {
    std::vector<float> l(rgb.size() / 3), t(l.size()), out(l.size());
    for (size_t i = 0; i < l.size(); ++i) l[i] = (float)(luminance(&rgb[3 * i]) * scale);
    for (int pass = 0; pass < 2; ++pass) {
        const std::vector<float>& in = pass ? t : l;
        std::vector<float>& o = pass ? out : t;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                double sum = 0;
                int cnt = 0;
                for (int k = -2; k <= 2; ++k) {
                    int xx = pass ? x : x + k, yy = pass ? y + k : y;
                    if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
                    sum += in[(size_t)yy * w + xx];
                    ++cnt;
                }
                o[(size_t)y * w + x] = (float)(sum / cnt);
            }
    }
    return out;
}

// Each family's relMSE x seconds per generation (0 until both halves of both
// families have a generation): the variance V of one generation's image (its
// luminance) times its mean time. A family's halves are images of variance
// V/n_k; their difference has V (1/n_0 + 1/n_1). The relMSE's denominator is
// the render so far (both families) averaged over 5x5 pixels, the same for
// both families. Measured on the way (30 s, 256x256, against each family
// alone): a family's own image as the denominator holds its fireflies and caps
// their terms near 4 (it underrated erpt's and pmc's error 3-fold on the
// door); the render so far unblurred still capped erpt's fireflies on the
// caustic while erpt's generations were most of it (erpt's cost read 0.12 for
// 15); the other family's image, or the middle two of the four halves, lack
// the caustic's hot spot that only some of mlt's generations hold (mlt's cost
// read 14 for 1.3).
static void family_costs(const FamilyError& p, const FamilyError& s, const std::vector<double>& ref, double rs, int w,
                         int h, double* cost_p, double* cost_s) {
    const size_t npx = (size_t)w * h;
    if (!p.measured() || !s.measured() || p.half[0].size() != npx || s.half[0].size() != npx || ref.size() != 3 * npx)
        return;
    std::vector<float> r = box5_luminance(ref, rs, w, h);
    double ep = 0, es = 0;
    for (size_t i = 0; i < npx; ++i) {
        double den = (double)r[i] * r[i] + 0.01;
        double dp = p.at(0, i) - p.at(1, i), ds = s.at(0, i) - s.at(1, i);
        ep += dp * dp / den;
        es += ds * ds / den;
    }
    auto cost = [&](const FamilyError& f, double e) {
        double V = e / (double)std::max<size_t>(1, npx) * f.n[0] * f.n[1] / (double)f.count();
        return V * f.mean_seconds();
    };
    *cost_p = cost(p, ep);
    *cost_s = cost(s, es);
}

double next_path_weight(double w, double cost_paths, double cost_primary, double floor, int measured) {
    if (!(cost_paths > 0) || !(cost_primary > 0) || !std::isfinite(cost_paths) || !std::isfinite(cost_primary)) return w;
    // Generations weighted by their time give a render whose relMSE x time is the families' V t averaged
    // by their shares of the time (docs/pmc.md, "Two state spaces"): least with the family of the smaller
    // V t alone. The costs come from a few noisy generations (and a family whose error is rare bright
    // paths reads low until it has shown some), so the target is soft: in proportion to cost^-k, k growing
    // from 1 to 4 as the family measured less has 4 to 16 generations (at k = 4 a cost ratio of 1.5 gives
    // the cheaper family 0.84; of 3, 0.988).
    double k = 4.0 * std::clamp(measured / 16.0, 0.25, 1.0);
    double a = std::pow(cost_primary / cost_paths, k);
    double target = a / (a + 1);
    w = (1 - kPathWeightRate) * w + kPathWeightRate * target;
    return std::clamp(w, floor, 1 - floor);
}

RenderStats render_pmc(RenderContext& ctx, Film& film) {
    const RenderSettings& st = ctx.settings;
    const Scene& scene = ctx.scene;
    size_t npix = (size_t)scene.camera.width * scene.camera.height;
    if (st.chain_length < 0) throw InputError("--chain-length must be at least 1");
    if (st.seeds_per_chain < 0) throw InputError("--seeds-per-chain must be at least 1");
    const int L = st.chain_length > 0 ? st.chain_length : 256;
    const int spc = st.seeds_per_chain > 0 ? st.seeds_per_chain : 256;
    if (!(st.weight_floor >= 0 && st.weight_floor * MAX_KINDS < 1)) throw InputError("--weight-floor must be in [0, 1/8)");
    // Path-space chains among the primary-sample ones' generations (--pmc-paths).
    std::optional<EnergyChains> pcfg;
    if (st.pmc_paths == "erpt") pcfg = erpt_chains_config();
    else if (st.pmc_paths == "mlt") pcfg = mlt_chains_config(ctx);
    else if (st.pmc_paths != "none") throw InputError("--pmc-paths '" + st.pmc_paths + "': expected none, erpt or mlt");
    if (!pcfg && st.path_weight >= 0) throw InputError("--path-weight needs --pmc-paths erpt or mlt");
    std::unique_ptr<EnergyChainTotals> ptot;
    if (pcfg) ptot = std::make_unique<EnergyChainTotals>(*pcfg, st);
    const bool auto_weight = pcfg && st.path_weight < 0;
    std::atomic<unsigned long long> path_gen{0};
    std::vector<double> path_weight_history;  // device 0's: the probability of a path generation
    std::vector<int> path_ran_history;        // and whether it was one
    unsigned path_L = 0;

    ChainRunShared sh;
    sh.film.assign(npix * 3, 0.0);
    sh.budget = st.spp > 0 ? (unsigned long long)st.spp * npix : (st.time_limit > 0 || st.target_error > 0 ? 0ull : 16ull * npix);
    MutationMixture mix0 = default_mixture(st, scene.camera.width);
    for (auto& k : mix0.kinds) sh.kind_names.push_back(k.name);
    // Every device-generation's film is an unbiased image (docs/pmc.md); they
    // are averaged with weights fixed before they run: the generation's seed
    // count (its variance falls as 1/seeds), times the fraction of its
    // mutations that ran when a render is cut mid-generation.
    double generations = 0, weight_sum = 0, seeds_total = 0;
    struct DeviceShare {
        int chains = 0, seeds_per_generation = 0;
        double generations = 0, weight = 0;
        // --pmc-paths: each family's realized error, and its relMSE x seconds per generation from it
        FamilyError paths, primary;
        double cost_paths = 0, cost_primary = 0;
    };
    std::vector<DeviceShare> shares(ctx.devices.size());
    // The reference-free estimate: every other generation (all devices, in the order they end) against
    // the rest; each is an independent unbiased image (fresh seeds, chains that end with it), weighed as
    // in the image. From one generation in each.
    sh.half.assign(npix * 3, 0.0);
    double half_weight = 0;
    long long ended = 0;
    sh.watch.halves = [&] {
        return sh.halves(film, [&](double& scale, double& n, double& nh) {
            n = weight_sum;
            nh = half_weight;
            scale = n > 0 ? 1.0 / n : 0.0;
            return ended >= 2;
        });
    };
    std::vector<std::vector<double>> weight_history;  // device 0's
    std::vector<long long> chains_history;
    std::vector<double> ed_history;
    bool any_energy = false;

    std::string err = run_on_devices(ctx, sh, [&](int di, Device& dev) {
        // The path chains' program is built first: open_pipeline starts the render clock.
        std::unique_ptr<EnergyChainDevice> ec;
        if (pcfg) {
            BuildStats bs;
            ec = std::make_unique<EnergyChainDevice>(ctx, dev, di, *pcfg, &bs);
            std::lock_guard<std::mutex> lk(sh.mu);
            sh.build_seconds = std::max(sh.build_seconds, bs.seconds);
            sh.build_cached &= bs.from_cache;
            path_L = ec->chain_length();
        }
        auto pipeline = sh.open_pipeline(ctx, dev, di);
        ChainPipeline& cp = *pipeline;
        // The population is the batch of chains run at once: the device's
        // parallel width (chains live L mutations whatever the budget).
        int n = st.chains > 0 ? st.chains
                              : population_rule(dev.info(), cp.work_group(), ChainPipeline::bytes_per_chain(cp.dims()))
                                    .min_chains;
        sh.set_population(cp, n);
        MutationMixture mix = mix0;
        std::mt19937 rng(chain_rng_key(st.seed, di).k1 ^ st.seed);
        // Seeds per generation: seeds_per_chain per chain of the population,
        // rounded up to whole passes over the pixels (uniform film density);
        // chains per generation: one per seeds_per_chain seeds, in full batches.
        long long want = std::min<long long>((long long)spc * n, 1 << 26);
        const int nseed0 = whole_passes(want, npix);
        long long per_gen = ((long long)nseed0 / spc + n - 1) / n * n;
        std::vector<double> local(npix * 3, 0.0);
        // The probability that a generation is the path chains' (--pmc-paths).
        double wp = !pcfg ? 0.0 : st.path_weight >= 0 ? st.path_weight : 0.5;
        std::vector<double> lens_w, angle_w;
        if (ptot) lens_w = ptot->lens_f.start, angle_w = ptot->angle_f.start;
        EnergyGeneration pg;
        bool cut = false;
        int k_max = L;  // mutations per chain in one launch (halved while launches are long)
        for (unsigned g = 0; !cut; ++g) {
            if (g > 0 && sh.out_of_time(st)) break;  // at least one generation
            // The generation's family, drawn before it runs: the path chains with probability wp, else the
            // primary-sample chains. Either gives an unbiased image, so the average of the generations is one.
            const bool paths = pcfg && std::uniform_real_distribution<double>(0, 1)(rng) < wp;
            auto t0 = std::chrono::steady_clock::now();
            double seconds = 0, total = 0, ed = 0, frac = 1;
            unsigned long long steps_done = 0;
            size_t chains = 0;
            std::vector<KindTotals> kinds;
            if (paths) {
                ec->run(path_gen.fetch_add(1), lens_w, angle_w, pg);
                seconds = sh.launched(di, (double)npix + (double)pg.proposed, t0);
                sh.spent += npix + pg.proposed;
                total = pg.energy;
                ed = pg.ed;
                chains = pg.chains;
                steps_done = pg.proposed;
            } else {
                std::vector<float> f = cp.bootstrap(g, 0, nseed0);
                seconds += sh.launched(di, nseed0, t0);
                sh.spent += nseed0;
                std::vector<double> e(nseed0);
                for (int i = 0; i < nseed0; ++i) total += e[i] = (double)npix * f[i] / nseed0;
                ed = st.energy_quantum > 0 ? st.energy_quantum : total / per_gen;
                std::vector<unsigned> list = total > 0 ? chains_from_energy(e, ed, rng) : std::vector<unsigned>();
                // Random order: a generation cut short is then an unbiased fraction of it.
                std::shuffle(list.begin(), list.end(), rng);
                cp.set_mixture(mix);
                // Out of time after the seeds (a later generation): cut before any mutation, the generation
                // then weighs 0 (frac 0). Waiting for a launch of mutations made a device 4x slower than its
                // peer run 1.6 s past a 3 s --time, its peer idle meanwhile.
                if (g > 0 && sh.out_of_time(st)) cut = true;
                for (size_t b0 = 0; b0 < list.size() && !cut; b0 += n) {
                    std::vector<unsigned> batch(list.begin() + b0, list.begin() + std::min(list.size(), b0 + n));
                    int m = (int)batch.size();
                    cp.seed(batch, g);
                    for (int l = 0; l < L && !cut;) {
                        // A sample budget is honoured to the step (--spp cuts mid-generation).
                        int k = std::min(L - l, k_max);
                        if (sh.budget) {
                            unsigned long long left = sh.budget > sh.spent.load() ? sh.budget - sh.spent.load() : 0;
                            k = (int)std::clamp<unsigned long long>((left + m - 1) / m, 1, (unsigned long long)k);
                        }
                        auto tr = std::chrono::steady_clock::now();
                        cp.run(m, k, (float)(ed / L));
                        dev.finish();
                        double dt = sh.launched(di, (double)m * k, tr);
                        seconds += dt;
                        // launches of ~0.05-0.3 s, so a stop (time, Ctrl-C) is honoured within one of them
                        if (dt > 0.3 && k_max > 1) k_max /= 2;
                        else if (dt < 0.05 && k_max < L) k_max *= 2;
                        l += k;
                        steps_done += (unsigned long long)m * k;
                        sh.spent += (unsigned long long)m * k;
                        cut = sh.out_of_time(st);
                    }
                }
                kinds = cp.flush(local);
                chains = list.size();
                frac = list.empty() ? 1.0 : (double)steps_done / ((double)list.size() * L);
            }
            {
                std::lock_guard<std::mutex> lk(sh.mu);
                DeviceShare& me = shares[di];
                // A generation's weight in the average is fixed before it runs: its seed count, and with path
                // chains, a path generation's by the ratio of the families' mean seconds per generation so far
                // (timings, not image values): generations of different lengths then weigh by the time in them,
                // as the time-share of each family is what the cost rule below compares.
                double c = (double)nseed0;
                if (paths && me.paths.count() > 0 && me.primary.count() > 0)
                    c *= me.paths.mean_seconds() / me.primary.mean_seconds();
                const bool in_half = ended++ % 2 == 0;
                for (size_t i = 0; i < local.size(); ++i) {
                    const double v = c * (paths ? (double)pg.film[i] : local[i]);
                    sh.film[i] += v;
                    if (in_half) sh.half[i] += v;
                }
                weight_sum += c * frac;
                if (in_half) half_weight += c * frac;
                seeds_total += paths ? (double)npix : (double)nseed0;
                me.chains = n;
                me.seeds_per_generation = nseed0;
                me.generations += frac;
                me.weight += c * frac;
                sh.mutations += steps_done;
                sh.chains_total += (long long)chains;
                generations += frac;
                if (paths) {
                    sh.rays += pg.rays;
                    sh.longest_run = std::max(sh.longest_run, (unsigned)pg.cs[4]);
                    ptot->add(pg, ec->chain_length(), di == 0, st, lens_w, angle_w);
                    any_energy |= pg.energy > 0;
                } else {
                    sh.merge_kinds(kinds);
                    any_energy |= total > 0;
                }
                if (di == 0) {
                    weight_history.push_back(mix.weights);
                    chains_history.push_back((long long)chains);
                    ed_history.push_back(ed);
                    if (pcfg) {
                        path_weight_history.push_back(wp);
                        path_ran_history.push_back(paths ? 1 : 0);
                    }
                }
                if (ptot && frac >= 1) {
                    // Each family's relMSE x seconds per generation (docs/pmc.md, "Two state spaces"): a
                    // constant of the family and the scene, whose ratio is their equal-time error ratio.
                    if (paths) me.paths.add(pg.film, seconds);
                    else me.primary.add(local, seconds);
                    family_costs(me.paths, me.primary, sh.film, 1.0 / weight_sum, scene.camera.width, scene.camera.height,
                                 &me.cost_paths, &me.cost_primary);
                    // From two generations a half of each family on (fewer gave costs off by 10x either way).
                    if (auto_weight && me.paths.count() >= kMeasuredGenerations && me.primary.count() >= kMeasuredGenerations)
                        wp = next_path_weight(wp, me.cost_paths, me.cost_primary, st.weight_floor,
                                              std::min(me.paths.count(), me.primary.count()));
                }
            }
            std::fill(local.begin(), local.end(), 0.0);
            if (!paths) mix.weights = adapt_weights(mix.weights, kinds, st.adapt_rate, st.weight_floor);
        }
        sh.finish_device(cp);
    }, [&] {
        Film f(film.width, film.height, film.filter);
        f.sum = sh.film;
        f.scale = weight_sum > 0 ? 1.0 / weight_sum : 0.0;
        return f.image();
    });

    std::string dark;
    if (err.empty() && generations > 0 && !any_energy)
        dark = "pmc: no seed path carried light to the camera in any generation: the image is black (no light reaches the view)";

    film.sum = sh.film;
    film.scale = weight_sum > 0 ? 1.0 / weight_sum : 0.0;
    RenderStats rs = sh.stats("pmc", err);
    sh.watch.finish(rs);
    rs.warning = dark;
    rs.uniform_samples = seeds_total;
    std::ostringstream o;
    o << "  \"generations\": " << generations << ",\n  \"chains_started\": " << sh.chains_total
      << ",\n  \"chains\": " << sh.population
      << ",\n  \"bytes_per_chain\": " << sh.bytes_per_chain << ",\n  \"chain_length\": " << L
      << ",\n  \"mutations\": " << sh.mutations
      << ",\n  \"mutations_per_second\": " << sh.mutations / std::max(1e-9, rs.seconds)
      << ",\n  \"longest_rejection_run\": " << sh.longest_run << ",\n  \"devices\": [";
    for (size_t d = 0; d < shares.size(); ++d)
        o << (d ? ", " : "") << "{\"chains\": " << shares[d].chains << ", \"seeds_per_generation\": "
          << shares[d].seeds_per_generation << ", \"generations\": " << shares[d].generations
          << ", \"weight_share\": " << shares[d].weight / std::max(1e-300, weight_sum) << "}";
    o << "],\n  \"chains_per_generation\": [";
    for (size_t g = 0; g < chains_history.size(); ++g) o << (g ? ", " : "") << chains_history[g];
    o << "],\n  \"energy_quantum_per_generation\": [";
    for (size_t g = 0; g < ed_history.size(); ++g) o << (g ? ", " : "") << ed_history[g];
    o << "],\n  \"weights_per_generation\": [";
    for (size_t g = 0; g < weight_history.size(); ++g) {
        o << (g ? ", " : "") << "[";
        for (size_t k = 0; k < weight_history[g].size(); ++k) o << (k ? ", " : "") << weight_history[g][k];
        o << "]";
    }
    o << "],\n" << kinds_json(sh.kind_names, sh.kinds);
    std::string ptext;
    if (pcfg) {
        const DeviceShare& d0 = shares[0];
        double cp_ = d0.cost_paths, cs_ = d0.cost_primary;
        o << ",\n  \"path_weight_per_generation\": [";
        for (size_t g = 0; g < path_weight_history.size(); ++g) o << (g ? ", " : "") << path_weight_history[g];
        o << "],\n  \"path_generation\": [";
        for (size_t g = 0; g < path_ran_history.size(); ++g) o << (g ? ", " : "") << path_ran_history[g];
        o << "],\n  \"path_chains\": {\n  \"integrator\": \"" << pcfg->name << "\",\n  \"bytes_per_chain\": "
          << pcfg->state_bytes << ",\n  \"chain_length\": " << path_L << ",\n  \"generations\": " << ptot->generations
          << ",\n  \"rel_mse_seconds\": {\"paths\": " << cp_ << ", \"primary\": " << cs_
          << ", \"paths_generations\": " << d0.paths.count() << ", \"primary_generations\": " << d0.primary.count() << "},\n"
          << ptot->json(scene) << "}";
        int ran = 0;
        for (int x : path_ran_history) ran += x;
        char b[400];
        std::snprintf(b, sizeof b,
                      "  path chains (%s, %zu bytes, %u steps): %d of %zu generations, probability %.3f at the end (%s); "
                      "relMSE x s per generation: path chains %.4g (%d), primary-sample chains %.4g (%d)\n",
                      pcfg->name, pcfg->state_bytes, path_L, ran, path_ran_history.size(),
                      path_weight_history.empty() ? 0.0 : path_weight_history.back(), auto_weight ? "adapted" : "fixed",
                      cp_, d0.paths.count(), cs_, d0.primary.count());
        ptext = b + ptot->text();
    }
    rs.extra_json = o.str();
    char buf[512];
    std::snprintf(buf, sizeof buf, "pmc: %.2f generations, %d chains x %d bytes, %lld chains started, longest rejection run %u\n",
                  generations, sh.population, sh.bytes_per_chain, sh.chains_total, sh.longest_run);
    std::string w = "  final weights:";
    if (!weight_history.empty())
        for (size_t k = 0; k < sh.kind_names.size(); ++k) {
            char b2[96];
            std::snprintf(b2, sizeof b2, " %s %.3f", sh.kind_names[k].c_str(), weight_history.back()[k]);
            w += b2;
        }
    rs.extra_text = buf + kinds_summary(sh.kind_names, sh.kinds) + w + "\n" + ptext;
    sh.watch.report(rs);
    return rs;
}

}  // namespace mlt
