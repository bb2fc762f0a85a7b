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
#include <algorithm>
#include <random>

#include "chain_render.h"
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

RenderStats render_pmc(RenderContext& ctx, Film& film) {
    const RenderSettings& st = ctx.settings;
    const Scene& scene = ctx.scene;
    size_t npix = (size_t)scene.camera.width * scene.camera.height;
    if (st.chain_length < 0) throw InputError("--chain-length must be at least 1");
    if (st.seeds_per_chain < 0) throw InputError("--seeds-per-chain must be at least 1");
    const int L = st.chain_length > 0 ? st.chain_length : 256;
    const int spc = st.seeds_per_chain > 0 ? st.seeds_per_chain : 256;
    if (!(st.weight_floor >= 0 && st.weight_floor * MAX_KINDS < 1)) throw InputError("--weight-floor must be in [0, 1/8)");
    ChainRunShared sh;
    sh.film.assign(npix * 3, 0.0);
    sh.budget = st.spp > 0 ? (unsigned long long)st.spp * npix : (st.time_limit > 0 ? 0ull : 16ull * npix);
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
    };
    std::vector<DeviceShare> shares(ctx.devices.size());
    std::vector<std::vector<double>> weight_history;  // device 0's
    std::vector<long long> chains_history;
    std::vector<double> ed_history;
    bool any_energy = false;

    std::string err = run_on_devices(ctx, sh, [&](int di, Device& dev) {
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
        int nseed = whole_passes(want, npix);
        long long per_gen = ((long long)nseed / spc + n - 1) / n * n;
        std::vector<double> local(npix * 3, 0.0);
        bool cut = false;
        for (unsigned g = 0; !cut; ++g) {
            if (g > 0 && sh.out_of_time(st)) break;  // at least one generation
            auto tb = std::chrono::steady_clock::now();
            std::vector<float> f = cp.bootstrap(g, 0, nseed);
            sh.launched(di, nseed, tb);
            sh.spent += nseed;
            std::vector<double> e(nseed);
            double total = 0;
            for (int i = 0; i < nseed; ++i) total += e[i] = (double)npix * f[i] / nseed;
            double ed = st.energy_quantum > 0 ? st.energy_quantum : total / per_gen;
            std::vector<unsigned> list = total > 0 ? chains_from_energy(e, ed, rng) : std::vector<unsigned>();
            // Random order: a generation cut short is then an unbiased fraction of it.
            std::shuffle(list.begin(), list.end(), rng);
            cp.set_mixture(mix);
            unsigned long long steps_done = 0;
            for (size_t b0 = 0; b0 < list.size() && !cut; b0 += n) {
                std::vector<unsigned> batch(list.begin() + b0, list.begin() + std::min(list.size(), b0 + n));
                int m = (int)batch.size();
                cp.seed(batch, g);
                for (int l = 0; l < L && !cut;) {
                    // A sample budget is honoured to the step (--spp cuts mid-generation).
                    int k = L - l;
                    if (sh.budget) {
                        unsigned long long left = sh.budget > sh.spent.load() ? sh.budget - sh.spent.load() : 0;
                        k = (int)std::clamp<unsigned long long>((left + m - 1) / m, 1, (unsigned long long)k);
                    }
                    auto tr = std::chrono::steady_clock::now();
                    cp.run(m, k, (float)(ed / L));
                    dev.finish();
                    sh.launched(di, (double)m * k, tr);
                    l += k;
                    steps_done += (unsigned long long)m * k;
                    sh.spent += (unsigned long long)m * k;
                    cut = sh.out_of_time(st);
                }
            }
            auto kinds = cp.flush(local);
            double frac = list.empty() ? 1.0 : (double)steps_done / ((double)list.size() * L);
            {
                std::lock_guard<std::mutex> lk(sh.mu);
                for (size_t i = 0; i < local.size(); ++i) sh.film[i] += (double)nseed * local[i];
                weight_sum += (double)nseed * frac;
                seeds_total += nseed;
                shares[di].chains = n;
                shares[di].seeds_per_generation = nseed;
                shares[di].generations += frac;
                shares[di].weight += (double)nseed * frac;
                sh.merge_kinds(kinds);
                sh.mutations += steps_done;
                sh.chains_total += (long long)list.size();
                generations += frac;
                any_energy |= total > 0;
                if (di == 0) {
                    weight_history.push_back(mix.weights);
                    chains_history.push_back((long long)list.size());
                    ed_history.push_back(ed);
                }
            }
            std::fill(local.begin(), local.end(), 0.0);
            mix.weights = adapt_weights(mix.weights, kinds, st.adapt_rate, st.weight_floor);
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
    rs.extra_text = buf + kinds_summary(sh.kind_names, sh.kinds) + w + "\n";
    return rs;
}

}  // namespace mlt
