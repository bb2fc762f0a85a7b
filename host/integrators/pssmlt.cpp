// pssmlt.cpp: Kelemen et al. 2002 primary-sample-space MLT over a population of
// chains on each device.
//
// The chains sample u with density F(u)/b, b = integral of F over [0,1)^d, so
//   I_j = npix * integral h_j C du = npix * b * E_F[h_j C / F],
// estimated as npix * (b / M) * sum over M mutations of the expected-value
// splats (a C'/F' at the proposal, (1-a) C/F at the current state). b is the
// mean F of the bootstrap samples and of every large-step proposal (both are
// uniform samples of u). Chains start by systematic resampling of the bootstrap
// samples in proportion to F (stratified over the image), so they start in
// equilibrium: no burn-in and no start-up bias. The population is sized from
// the budget (population.h): long chains explore, short ones leave blotches.
#include <random>

#include "chain_render.h"
#include "population.h"
#include "resample.h"

namespace mlt {

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
}  // namespace

RenderStats render_pssmlt(RenderContext& ctx, Film& film) {
    const RenderSettings& st = ctx.settings;
    const Scene& scene = ctx.scene;
    size_t npix = (size_t)scene.camera.width * scene.camera.height;
    ChainRunShared sh;
    sh.film.assign(npix * 3, 0.0);
    sh.budget = st.spp > 0 ? (unsigned long long)st.spp * npix : (st.time_limit > 0 ? 0ull : 16ull * npix);
    MutationMixture mix = default_mixture(st, scene.camera.width);
    for (auto& k : mix.kinds) sh.kind_names.push_back(k.name);
    double boot_sum = 0, boot_n = 0;
    // b from the bootstrap and all large-step proposals (uniform samples of u); under sh.mu.
    auto current_b = [&] {
        double large_f = sh.kinds.empty() ? 0 : sh.kinds[KIND_LARGE].sum_f;
        double large_n = sh.kinds.empty() ? 0 : sh.kinds[KIND_LARGE].proposed;
        return (boot_sum + large_f) / std::max(1.0, boot_n + large_n);
    };
    auto image_of = [&](Film& f) {
        f.sum = sh.film;
        f.scale = sh.mutations ? (double)npix * current_b() / (double)sh.mutations : 0.0;
    };
    const int ndev = (int)ctx.devices.size();

    std::string err = run_on_devices(ctx, sh, [&](int di, Device& dev) {
        auto pipeline = sh.open_pipeline(ctx, dev, di);
        ChainPipeline& cp = *pipeline;
        std::mt19937 rng(chain_rng_key(st.seed, di).k1 ^ st.seed);
        // The bootstrap in whole passes over the pixels (uniform stratified film
        // density); the first pass also measures this device's path rate.
        std::vector<float> f;
        double sum = 0;
        auto add_bootstrap = [&](int count) {
            std::vector<float> more = cp.bootstrap(0, (unsigned)f.size(), count);
            for (float x : more) sum += x;
            f.insert(f.end(), more.begin(), more.end());
            sh.spent += count;
        };
        auto t0 = Clock::now();
        add_bootstrap(whole_passes(st.bootstrap > 0 ? st.bootstrap : 1, npix));
        double path_rate = f.size() / std::max(1e-6, since(t0));
        // Mutations this device is expected to make, then the population.
        double mutations = 0;
        if (sh.budget)
            mutations = ((double)sh.budget - (double)sh.spent.load()) / ndev;
        else
            mutations = kMutationRateOfPathRate * path_rate * std::max(0.0, st.time_limit - sh.elapsed());
        int n = st.chains > 0 ? st.chains
                              : pssmlt_chains(population_rule(dev.info(), cp.work_group(),
                                                              ChainPipeline::bytes_per_chain(cp.dims())),
                                              mutations);
        // pbrt-v3's 100 bootstrap samples per chain, so no single sample starts
        // many chains; a small sample budget leaves at least half to the chains.
        if (st.bootstrap <= 0) {
            long long want = 100ll * n;
            if (sh.budget) want = std::min<long long>(want, (long long)(sh.budget / (2 * ndev)));
            int extra = want > (long long)f.size() ? whole_passes(want - (long long)f.size(), npix) : 0;
            if (extra > 0) add_bootstrap(extra);
        }
        {
            std::lock_guard<std::mutex> lk(sh.mu);
            boot_sum += sum;
            boot_n += f.size();
        }
        // No light found: nothing to start chains from. This device adds its
        // bootstrap to b and stops; if every device does, b = 0 and the image
        // is black, as the path tracer's would be (a warning, not an error).
        if (!(sum > 0)) return;
        sh.set_population(cp, n);
        cp.seed(resample_systematic(f, n, rng), 0);
        cp.set_mixture(mix);
        std::vector<double> local(npix * 3, 0.0);
        unsigned long long pending = 0;
        auto last = Clock::now();
        // The device's 32-bit ray counter must not wrap between flushes.
        unsigned long long max_pending = 1500000000ull / (2ull * (st.max_depth + 1));
        auto flush = [&] {
            auto k = cp.flush(local);
            std::lock_guard<std::mutex> lk(sh.mu);
            for (size_t i = 0; i < local.size(); ++i) sh.film[i] += local[i];
            std::fill(local.begin(), local.end(), 0.0);
            sh.merge_kinds(k);
            sh.mutations += pending;
            pending = 0;
            last = Clock::now();
        };
        // Launches of `steps` mutations per chain, sized to ~30 ms so stop
        // requests are honoured promptly; at least one, even when the first
        // launch (PoCL compiles each kernel then) used up a short --time.
        int steps = 1;
        for (bool first = true; first || !sh.out_of_time(st); first = false) {
            int k = steps;
            if (sh.budget) {
                unsigned long long left = sh.budget > sh.spent.load() ? sh.budget - sh.spent.load() : 0;
                k = (int)std::clamp<unsigned long long>((left + n - 1) / n, 1, (unsigned long long)k);
            }
            k = (int)std::min<unsigned long long>(k, std::max<unsigned long long>(1, max_pending / n));
            auto t = Clock::now();
            cp.run(n, k, 1.0f);
            dev.finish();
            double dt = since(t);
            if (dt < 0.015 && steps < 4096) steps *= 2;
            else if (dt > 0.06 && steps > 1) steps /= 2;
            pending += (unsigned long long)n * k;
            sh.spent += (unsigned long long)n * k;
            if (since(last) > 1.0 || pending + (unsigned long long)n * steps >= max_pending) flush();
        }
        flush();
        sh.finish_device(cp);
    }, [&] {
        Film f(film.width, film.height, film.filter);
        image_of(f);
        return f.image();
    });

    double b = current_b();
    image_of(film);

    RenderStats rs = sh.stats("pssmlt", err);
    if (err.empty() && !(b > 0))
        rs.warning = "pssmlt: none of " + std::to_string((long long)boot_n) +
                     " bootstrap paths carried light to the camera: the image is black (no light reaches the view, or "
                     "try more --bootstrap samples)";
    rs.uniform_samples = boot_n + (sh.kinds.empty() ? 0.0 : sh.kinds[KIND_LARGE].proposed);
    std::ostringstream o;
    o << "  \"b\": " << b << ",\n  \"b_bootstrap\": " << boot_sum / std::max(1.0, boot_n)
      << ",\n  \"bootstrap_samples\": " << boot_n << ",\n  \"chains\": " << sh.population
      << ",\n  \"bytes_per_chain\": " << sh.bytes_per_chain << ",\n  \"mutations\": " << sh.mutations
      << ",\n  \"mutations_per_chain\": " << sh.mutations / std::max(1, sh.population)
      << ",\n  \"mutations_per_second\": " << sh.mutations / std::max(1e-9, rs.seconds)
      << ",\n  \"longest_rejection_run\": " << sh.longest_run << ",\n  \"weights\": [";
    for (size_t k = 0; k < mix.weights.size(); ++k) o << (k ? ", " : "") << mix.weights[k];
    o << "],\n" << kinds_json(sh.kind_names, sh.kinds);
    rs.extra_json = o.str();
    char buf[256];
    std::snprintf(buf, sizeof buf, "pssmlt: b %.5g, %d chains x %d bytes, %.3g mutations per chain, longest rejection run %u\n",
                  b, sh.population, sh.bytes_per_chain, (double)sh.mutations / std::max(1, sh.population), sh.longest_run);
    rs.extra_text = buf + kinds_summary(sh.kind_names, sh.kinds);
    return rs;
}

}  // namespace mlt
