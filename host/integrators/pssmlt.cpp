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
//
// MMLT (Hachisuka et al. 2014; pbrt-v3 MLTIntegrator) runs on the same
// chains with bidirectional samples (bdpt.h mmlt_path): each chain holds one
// path depth d and picks its strategy (s, t) with a primary number. Then
//   I_j = npix * sum_d b_d * E_{F_d}[h_j C / F_d],   b_d = integral of F_d,
// estimated per depth: chains of depth d splat with weight b_d / n_d (n_d
// chains at that depth, the same steps each), the image is npix / (steps per
// chain) times the film. b_d is the mean F of the bootstrap samples of depth
// d (sample j has depth j mod (D + 1)) and of the large-step proposals of
// depth-d chains, refreshed at every flush. Chains start by systematic
// resampling of all bootstrap samples in proportion to F taken in depth
// order (mmlt_seeds), so depth d gets floor or ceil of E_d = n b_d / b chains
// and they start in its equilibrium. A depth expected to draw fewer than one
// chain splats with b_d / E_d per chain it drew (pbrt-v3's b / n): it draws
// one with probability E_d, so it counts in expectation, and together those
// depths draw their total share within one chain. Chains run sorted by
// depth, so a work-group walks paths of one length (--no-depth-sort to
// measure it).
#include <algorithm>
#include <numeric>
#include <random>

#include "chain_render.h"
#include "metrics.h"
#include "population.h"
#include "resample.h"

namespace mlt {

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
}  // namespace

// MMLT's chain starts: systematic resampling of f / N_d (seed index idx[i]
// has depth idx[i] % depths, N_d samples of depth d) taken in depth order, so
// depth d draws floor(E_d) or ceil(E_d) chains, E_d = n b_d / b
// (expected[d]), and the depths expected
// to draw fewer than one together draw their total within one. Within a depth
// the chains start in proportion to F. The result is sorted by depth; with
// sort false it is shuffled (to measure what the sorting buys).
static std::vector<unsigned> mmlt_seeds(const std::vector<float>& f, const std::vector<unsigned>& idx, int n, int depths,
                                        bool sort, std::mt19937& rng, std::vector<double>& expected) {
    std::vector<unsigned> order(f.size());
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(),
                     [&](unsigned a, unsigned b) { return idx[a] % depths < idx[b] % depths; });
    // Each sample weighs F / N_d (N_d samples of its depth): depth d's total is b_d.
    std::vector<double> count(depths, 0.0);
    for (unsigned j : idx) count[j % depths] += 1;
    std::vector<float> fs(f.size());
    for (size_t i = 0; i < f.size(); ++i) fs[i] = (float)(f[order[i]] / count[idx[order[i]] % depths]);
    std::vector<unsigned> seeds = resample_systematic(fs, n, rng);
    for (unsigned& s : seeds) s = idx[order[s]];
    expected.assign(depths, 0.0);
    double total = 0;
    for (float x : fs) total += x;
    for (size_t i = 0; i < f.size(); ++i) expected[idx[order[i]] % depths] += fs[i];
    for (double& e : expected) e = total > 0 ? e * n / total : 0.0;
    if (!sort) std::shuffle(seeds.begin(), seeds.end(), rng);
    return seeds;
}

RenderStats render_pssmlt(RenderContext& ctx, Film& film) {
    const RenderSettings& st = ctx.settings;
    const bool mmlt = st.integrator == "mmlt";
    const std::string name = mmlt ? "mmlt" : "pssmlt";
    const int depths = std::max(0, st.max_depth) + 1;
    const Scene& scene = ctx.scene;
    size_t npix = (size_t)scene.camera.width * scene.camera.height;
    ChainRunShared sh;
    sh.film.assign(npix * 3, 0.0);
    sh.budget = st.spp > 0 ? (unsigned long long)st.spp * npix : (st.time_limit > 0 || st.target_error > 0 ? 0ull : 16ull * npix);
    MutationMixture mix = default_mixture(st, scene.camera.width);
    for (auto& k : mix.kinds) sh.kind_names.push_back(k.name);
    double boot_sum = 0, boot_n = 0;
    // MMLT: F sums and counts per depth of the bootstrap and of the large steps; steps per chain (all devices).
    std::vector<double> depth_f(depths, 0.0), depth_n(depths, 0.0);
    double chain_steps = 0;
    std::vector<int> mmlt_chains_at(depths, 0);   // chains per depth, all devices
    auto depth_b = [&] {
        std::vector<double> b(depths, 0.0);
        for (int d = 0; d < depths; ++d) b[d] = depth_f[d] / std::max(1.0, depth_n[d]);
        return b;
    };
    // b from the bootstrap and all large-step proposals (uniform samples of u); under sh.mu.
    auto current_b = [&] {
        if (mmlt) {
            std::vector<double> b = depth_b();
            return std::accumulate(b.begin(), b.end(), 0.0);
        }
        double large_f = sh.kinds.empty() ? 0 : sh.kinds[KIND_LARGE].sum_f;
        double large_n = sh.kinds.empty() ? 0 : sh.kinds[KIND_LARGE].proposed;
        return (boot_sum + large_f) / std::max(1.0, boot_n + large_n);
    };
    auto image_scale = [&] {
        if (mmlt) return chain_steps > 0 ? (double)npix / chain_steps : 0.0;
        return sh.mutations ? (double)npix * current_b() / (double)sh.mutations : 0.0;
    };
    auto image_of = [&](Film& f) {
        f.sum = sh.film;
        f.scale = image_scale();
    };
    const int ndev = (int)ctx.devices.size();
    // The reference-free estimate: the even chains against the odd (independent chains, each of the whole
    // render); believed from four mutations per chain on.
    sh.half.assign(npix * 3, 0.0);
    sh.watch.halves = [&] {
        return sh.halves(film, [&](double& scale, double& n, double& nh) {
            scale = image_scale();
            n = sh.population;
            nh = sh.half_population;
            return sh.mutations >= 4ull * (unsigned long long)sh.population;
        });
    };

    std::string err = run_on_devices(ctx, sh, [&](int di, Device& dev) {
        auto pipeline = sh.open_pipeline(ctx, dev, di);
        ChainPipeline& cp = *pipeline;
        std::mt19937 rng(chain_rng_key(st.seed, di).k1 ^ st.seed);
        // The bootstrap in whole passes over the pixels (uniform stratified film
        // density); the first pass also measures this device's path rate.
        // MMLT's extra bootstrap: split over the depths in proportion to 1 / (d + 2),
        // the inverse of a depth's path cost, so the cheap short depths (the light
        // seen directly, often the brightest and rarest) get the most samples.
        std::vector<float> f;
        std::vector<unsigned> fidx;            // seed index of f[i]
        std::vector<unsigned> drawn(depths, 0);
        double sum = 0;
        auto stopping = [] { return interrupt_flag().load() || peer_stop_flag().load(); };
        // deadline: render seconds after which the bootstrap stops drawing. MMLT's first call
        // (`interleaved`) draws every depth alike in launches where sample j has depth j mod depths
        // (the kernel's depth -1): one launch for all depths instead of one each (65 launches of a
        // few paths made a device 4x slower than its peer finish its bootstrap 0.4 s past a 3 s
        // --time, its peer idle meanwhile); the later calls draw per depth in proportion to 1 / (d + 2).
        auto add_bootstrap = [&](long long count, double deadline, bool interleaved) {
            std::vector<long long> per(1, count);
            if (mmlt && !interleaved) {
                double wsum = 0;
                for (int d = 0; d < depths; ++d) wsum += 1.0 / (d + 2);
                per.resize(depths);
                for (int d = 0; d < depths; ++d) per[d] = std::max(1ll, std::llround(count / ((d + 2) * wsum)));
            }
            const long long step = mmlt && interleaved ? depths : 1;  // launches hold whole rounds of depths
            if (mmlt && interleaved) per[0] = (count + step - 1) / step * step;
            // In launches of about 2^16 paths (whole passes where it can), so that Ctrl-C, a peer's
            // stop or the deadline ends a large bootstrap (20 M paths for --spp 1e7 at 32 x 32 took
            // 80 s in one launch).
            long long chunk = (long long)std::max<size_t>(npix, ((size_t)1 << 16) / npix * npix);
            chunk = std::max(step, chunk / step * step);
            long long extra_paths = 0;  // this call's paths and seconds (its rate)
            double extra_seconds = 0;
            // One launch of c samples from index `first` (MMLT: of depth d, or interleaved with d < 0).
            auto launch = [&](unsigned first, int c, int d) {
                auto tb = Clock::now();
                std::vector<float> more = cp.bootstrap(0, first, c, d);
                extra_seconds += sh.launched(di, c, tb);
                extra_paths += c;
                for (size_t i = 0; i < more.size(); ++i) {
                    sum += more[i];
                    unsigned j = first + (unsigned)i;
                    fidx.push_back(mmlt && d >= 0 ? (unsigned)d + (unsigned)depths * j : j);
                }
                f.insert(f.end(), more.begin(), more.end());
                if (mmlt && d < 0) for (unsigned& n : drawn) n = first / depths + (unsigned)(c / depths);
                else if (mmlt) drawn[d] += c;
                sh.spent += c;
            };
            // Once stopped, the first call still makes one launch (a depth without bootstrap samples
            // would have no b_d, and its light would be missing from the image).
            bool cut = false;
            for (int d = 0; d < (int)per.size() && !cut; ++d)
                for (long long done = 0; done < per[d];) {
                    bool stop = stopping() || sh.elapsed() > deadline;
                    if (stop && (done > 0 || !f.empty())) { cut = true; break; }
                    long long cap = stop ? std::max<long long>(step, (long long)npix / step * step) : chunk;
                    int c = (int)std::min(per[d] - done, cap);
                    if (!mmlt) launch((unsigned)f.size(), c, -1);
                    else if (interleaved) launch((unsigned)depths * drawn[0], c, -1);
                    else launch(drawn[d], c, d);
                    done += c;
                }
            // MMLT's per-depth draws cut by a stop or the deadline leave the depths after the cut with the
            // first call's few samples each (9 at 24 x 24 and depth 64: an interrupted furnace read 6% low,
            // a timed one on two devices 15% high, the early flushes splatting with those b_d): one
            // interleaved launch gives every depth min(pixels, chunk / depths) more, past the most any
            // has drawn (indices skipped are samples not used, not a bias). Cut by the deadline, the
            // launch is also held to a tenth of the time left at this device's bootstrap rate (the full
            // one took a device 4x slower than its peer 3.7 s, its peer idle 1.8 s at the end of a 3 s
            // render); the chains' large steps refine the b_d from there.
            if (cut && mmlt && !interleaved) {
                unsigned k0 = *std::max_element(drawn.begin(), drawn.end());
                long long q = std::max(1ll, std::min<long long>((long long)npix, chunk / depths));
                if (!stopping() && extra_seconds > 0) {
                    double left = std::max(0.0, st.time_limit - sh.elapsed());
                    double rate = (double)extra_paths / extra_seconds;
                    q = std::max(1ll, std::min(q, (long long)(rate * std::max(0.1, 0.1 * left)) / depths));
                }
                launch((unsigned)depths * k0, (int)(q * depths), -1);
            }
        };
        auto t0 = Clock::now();
        add_bootstrap(whole_passes(st.bootstrap > 0 ? st.bootstrap : 1, npix), INFINITY, true);
        double path_rate = f.size() / std::max(1e-6, since(t0));
        // Mutations this device is expected to make, then the population.
        double mutations = 0;
        if (sh.budget)
            mutations = ((double)sh.budget - (double)sh.spent.load()) / ndev;
        else
            mutations = kMutationRateOfPathRate * path_rate * std::max(0.0, st.time_limit - sh.elapsed());
        PopulationRule rule = population_rule(dev.info(), cp.work_group(), ChainPipeline::bytes_per_chain(cp.dims()));
        int n = st.chains > 0 ? st.chains : pssmlt_chains(rule, mutations);
        // pbrt-v3's 100 bootstrap samples per chain, so no single sample starts
        // many chains; a small sample budget leaves at least half to the chains.
        if (st.bootstrap <= 0) {
            // MMLT: the b_d rest on the bootstrap until large steps refine
            // them, and a depth it misses gets no chain: also 2000 per depth
            // and 5% of a timed render's paths.
            long long want = 100ll * n;
            if (mmlt) {
                want = std::max(want, 2000ll * depths);
                if (!sh.budget) want = std::max(want, (long long)(0.05 * path_rate * st.time_limit));
            }
            double deadline = INFINITY;
            if (sh.budget) want = std::min<long long>(want, (long long)(sh.budget / (2 * ndev)));
            // A timed render: the extra bootstrap ends a quarter of the time left from now, whatever
            // it has drawn by then (mmlt's 2000 per depth took a device 4x slower than its peer 4 s
            // past a 3 s --time, its peer idle meanwhile; a cap on the count from the first pass's
            // rate, which carries the first launch's cost, left a fast device 72 paths per depth).
            else deadline = sh.elapsed() + 0.25 * std::max(0.0, st.time_limit - sh.elapsed());
            long long extra = want > (long long)f.size() ? whole_passes(want - (long long)f.size(), npix) : 0;
            if (extra > 0) add_bootstrap(extra, deadline, false);  // stopped: at once cut, and topped up
        }
        // Stopped during the bootstrap (Ctrl-C, a peer's stop): the least population, so that its
        // allocation and one launch give the image without the wait (--spp 1e7 at 32 x 32 sized
        // 2.5 GB of chains: tens of seconds to write before the first launch).
        if (stopping()) n = std::min(n, std::max(1, rule.min_chains));
        {
            std::lock_guard<std::mutex> lk(sh.mu);
            boot_sum += sum;
            boot_n += f.size();
            if (mmlt)
                for (size_t i = 0; i < f.size(); ++i) { depth_f[fidx[i] % depths] += f[i]; depth_n[fidx[i] % depths] += 1; }
        }
        // No light found: nothing to start chains from. This device adds its
        // bootstrap to b and stops; if every device does, b = 0 and the image
        // is black, as the path tracer's would be (a warning, not an error).
        if (!(sum > 0)) return;
        std::vector<double> expected;
        std::vector<unsigned> seeds =
            mmlt ? mmlt_seeds(f, fidx, n, depths, st.depth_sort, rng, expected) : resample_systematic(f, n, rng);
        n = (int)seeds.size();
        sh.set_population(cp, n);
        cp.seed(seeds, 0);
        cp.set_mixture(mix);
        // MMLT: this device's chains per depth, and their splat weights b_d / n_d (under sh.mu).
        // Chain i's half is i's parity (the error estimate, chains.cl). Where both halves have chains at a
        // depth, each half weighs it so that it holds its share of the population of the depth's image
        // (b_d x share / its chains there), so that either half alone is the same image, whatever the
        // depth's split; a depth whose chains are all in one half (one chain, or fewer than one expected)
        // keeps the plain weight there, and the halves differ by it (docs/usage.md).
        std::vector<int> chains_at(depths, 0), half_at(2 * depths, 0);
        for (size_t i = 0; i < seeds.size(); ++i) {
            ++chains_at[seeds[i] % depths];
            ++half_at[(i & 1) * depths + seeds[i] % depths];
        }
        const double share[2] = {(double)((n + 1) / 2) / n, (double)(n / 2) / n};
        auto set_weights = [&] {
            std::vector<double> b = depth_b();
            std::vector<float> w(2 * depths, 0.0f);
            for (int d = 0; d < depths; ++d) {
                const double plain = !chains_at[d] ? 0.0 : expected[d] < 1.0 ? b[d] / expected[d] : b[d] / chains_at[d];
                const bool split = half_at[d] > 0 && half_at[depths + d] > 0 && expected[d] >= 1.0;
                for (int h = 0; h < 2; ++h)
                    w[h * depths + d] = (float)(split ? b[d] * share[h] / half_at[h * depths + d] : plain);
            }
            cp.set_depth_weights(w);
        };
        if (mmlt) {
            std::lock_guard<std::mutex> lk(sh.mu);
            set_weights();
            for (int d = 0; d < depths; ++d) mmlt_chains_at[d] += chains_at[d];
        }
        std::vector<double> local(npix * 3, 0.0), local_half(npix * 3, 0.0);
        unsigned long long pending = 0;
        auto last = Clock::now();
        // The device's 32-bit ray counter must not wrap between flushes.
        unsigned long long max_pending = 1500000000ull / (2ull * (st.max_depth + 1));
        std::vector<double> large_f, large_n;
        auto flush = [&] {
            auto k = cp.flush(local, &local_half);
            if (mmlt) cp.flush_depths(large_f, large_n);
            std::lock_guard<std::mutex> lk(sh.mu);
            for (size_t i = 0; i < local.size(); ++i) {
                sh.film[i] += local[i];
                sh.half[i] += local_half[i];
            }
            std::fill(local.begin(), local.end(), 0.0);
            std::fill(local_half.begin(), local_half.end(), 0.0);
            sh.merge_kinds(k);
            sh.mutations += pending;
            if (mmlt) {
                chain_steps += (double)pending / n;
                for (int d = 0; d < depths; ++d) { depth_f[d] += large_f[d]; depth_n[d] += large_n[d]; }
                std::fill(large_f.begin(), large_f.end(), 0.0);
                std::fill(large_n.begin(), large_n.end(), 0.0);
                set_weights();
            }
            pending = 0;
            last = Clock::now();
        };
        // Launches of `steps` mutations per chain, sized to ~30 ms so stop
        // requests are honoured promptly; at least one, even when the first
        // launch (PoCL compiles each kernel then) used up a short --time.
        int steps = 1, flushes = 0;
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
            double dt = sh.launched(di, (double)n * k, t);
            if (dt < 0.015 && steps < 4096) steps *= 2;
            else if (dt > 0.06 && steps > 1) steps /= 2;
            pending += (unsigned long long)n * k;
            sh.spent += (unsigned long long)n * k;
            // MMLT refreshes its depth weights at every flush and the film keeps the
            // weights it was splatted with: flush early ones often (0.05 s, doubling
            // to 1 s) so the bootstrap-only weights weigh little.
            double interval = mmlt ? std::min(1.0, 0.05 * std::ldexp(1.0, std::min(flushes, 10))) : 1.0;
            if (since(last) > interval || pending + (unsigned long long)n * steps >= max_pending) { flush(); ++flushes; }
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

    RenderStats rs = sh.stats(name, err);
    sh.watch.finish(rs);
    if (err.empty() && !(b > 0))
        rs.warning = name + ": none of " + std::to_string((long long)boot_n) +
                     " bootstrap paths carried light to the camera: the image is black (no light reaches the view, or "
                     "try more --bootstrap samples)";
    rs.uniform_samples = boot_n + (sh.kinds.empty() ? 0.0 : sh.kinds[KIND_LARGE].proposed);
    if (mmlt) rs.uniform_samples /= depths;  // per depth: each b_d rests on its own share
    std::ostringstream o;
    o << "  \"b\": " << b << ",\n  \"b_bootstrap\": " << boot_sum / std::max(1.0, boot_n)
      << ",\n  \"bootstrap_samples\": " << boot_n << ",\n  \"chains\": " << sh.population
      << ",\n  \"bytes_per_chain\": " << sh.bytes_per_chain << ",\n  \"mutations\": " << sh.mutations
      << ",\n  \"mutations_per_chain\": " << sh.mutations / std::max(1, sh.population)
      << ",\n  \"mutations_per_second\": " << sh.mutations / std::max(1e-9, rs.seconds)
      << ",\n  \"longest_rejection_run\": " << sh.longest_run << ",\n  \"weights\": [";
    for (size_t k = 0; k < mix.weights.size(); ++k) o << (k ? ", " : "") << mix.weights[k];
    o << "],\n" << kinds_json(sh.kind_names, sh.kinds);
    std::string depth_text;
    if (mmlt) {
        std::vector<double> bd = depth_b();
        o << ",\n  \"depth_sort\": " << (st.depth_sort ? "true" : "false") << ",\n  \"depths\": [";
        bool first = true;
        for (int d = 0; d < depths; ++d) {
            if (!(bd[d] > 0) && !mmlt_chains_at[d]) continue;
            o << (first ? "" : ", ") << "{\"depth\": " << d << ", \"b\": " << bd[d] << ", \"chains\": " << mmlt_chains_at[d]
              << ", \"samples\": " << depth_n[d] << "}";
            if (first || mmlt_chains_at[d]) {
                char line[128];
                std::snprintf(line, sizeof line, "%s%d:%.3g/%d", first ? "  depth:b/chains " : " ", d, bd[d], mmlt_chains_at[d]);
                depth_text += line;
            }
            first = false;
        }
        o << "]";
        if (!depth_text.empty()) depth_text += "\n";
    }
    rs.extra_json = o.str();
    char buf[256];
    std::snprintf(buf, sizeof buf, "%s: b %.5g, %d chains x %d bytes, %.3g mutations per chain, longest rejection run %u\n",
                  name.c_str(), b, sh.population, sh.bytes_per_chain, (double)sh.mutations / std::max(1, sh.population),
                  sh.longest_run);
    rs.extra_text = buf + depth_text + kinds_summary(sh.kind_names, sh.kinds);
    sh.watch.report(rs);
    return rs;
}

}  // namespace mlt
