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
// equilibrium: no burn-in and no start-up bias.
#include <random>

#include "chain_render.h"
#include "resample.h"

namespace mlt {

RenderStats render_pssmlt(RenderContext& ctx, Film& film) {
    const RenderSettings& st = ctx.settings;
    const Scene& scene = ctx.scene;
    size_t npix = (size_t)scene.camera.width * scene.camera.height;
    ChainRunShared sh;
    sh.film.assign(npix * 3, 0.0);
    sh.budget = st.spp > 0 ? (unsigned long long)st.spp * npix : (st.time_limit > 0 ? 0ull : 16ull * npix);
    MutationMixture mix = default_mixture(st);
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

    std::string err = run_on_devices(ctx, sh, [&](int di, Device& dev) {
        auto pipeline = sh.open_pipeline(ctx, dev);
        ChainPipeline& cp = *pipeline;
        int n = cp.chains();
        unsigned key = st.seed * 0x9e3779b9u + 0x85ebca6bu * (unsigned)(di + 1);
        std::mt19937 rng(key);
        // Whole passes over the pixels, so the stratified film density is uniform.
        long long want = st.bootstrap > 0 ? st.bootstrap : std::max(1 << 16, 4 * n);
        // A small sample budget leaves at least half of it to the chains.
        if (sh.budget && st.bootstrap <= 0)
            want = std::min<long long>(want, (long long)(sh.budget / (2 * ctx.devices.size())));
        int nboot = whole_passes(want, npix);
        std::vector<float> f = cp.bootstrap(key, 0, nboot);
        double sum = 0;
        for (float x : f) sum += x;
        sh.spent += nboot;
        {
            std::lock_guard<std::mutex> lk(sh.mu);
            boot_sum += sum;
            boot_n += nboot;
        }
        if (!(sum > 0))
            throw InputError("pssmlt bootstrap: none of " + std::to_string(nboot) +
                             " paths carries light to the camera (no light reaches the view, or try more --bootstrap samples)");
        std::vector<unsigned> starts = resample_systematic(f, n, rng);
        cp.seed(starts, key, key ^ 0x68e31da4u);
        cp.set_mixture(mix);
        std::vector<double> local(npix * 3, 0.0);
        unsigned long long pending = 0;
        auto last = std::chrono::steady_clock::now();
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
            last = std::chrono::steady_clock::now();
        };
        int queued = 0;
        // At least one step, even when the first launches (PoCL compiles each
        // kernel then) used up a short --time.
        for (bool first = true; first || !sh.out_of_time(st); first = false) {
            cp.step(n, 1.0f);
            // Keep a few steps in flight; waiting lets stop requests through.
            if (++queued >= 4) { dev.finish(); queued = 0; }
            pending += n;
            sh.spent += n;
            if (std::chrono::duration<double>(std::chrono::steady_clock::now() - last).count() > 1.0 ||
                pending * 1ull >= max_pending)
                flush();
        }
        flush();
        unsigned lr = cp.longest_rejection_run();
        std::lock_guard<std::mutex> lk(sh.mu);
        sh.rays += cp.rays();
        sh.longest_run = std::max(sh.longest_run, lr);
    }, [&] {
        Film f(film.width, film.height);
        image_of(f);
        return f.image();
    });

    double b = current_b();
    image_of(film);

    RenderStats rs = sh.stats("pssmlt", err);
    std::ostringstream o;
    o << "  \"b\": " << b << ",\n  \"b_bootstrap\": " << boot_sum / std::max(1.0, boot_n)
      << ",\n  \"bootstrap_samples\": " << boot_n << ",\n  \"chains\": " << sh.population
      << ",\n  \"bytes_per_chain\": " << sh.bytes_per_chain << ",\n  \"mutations\": " << sh.mutations
      << ",\n  \"mutations_per_second\": " << sh.mutations / std::max(1e-9, rs.seconds)
      << ",\n  \"longest_rejection_run\": " << sh.longest_run << ",\n  \"weights\": [";
    for (size_t k = 0; k < mix.weights.size(); ++k) o << (k ? ", " : "") << mix.weights[k];
    o << "],\n" << kinds_json(sh.kind_names, sh.kinds);
    rs.extra_json = o.str();
    char buf[256];
    std::snprintf(buf, sizeof buf, "pssmlt: b %.5g, %d chains x %d bytes, longest rejection run %u\n", b, sh.population,
                  sh.bytes_per_chain, sh.longest_run);
    rs.extra_text = buf + kinds_summary(sh.kind_names, sh.kinds);
    return rs;
}

}  // namespace mlt
