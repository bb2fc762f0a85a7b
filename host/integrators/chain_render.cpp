#include "chain_render.h"

#include <sstream>
#include <thread>

#include "error_log.h"
#include "render.h"

namespace mlt {

double ChainRunShared::elapsed() const { return clock.elapsed(); }

bool ChainRunShared::out_of_time(const RenderSettings& st) const {
    return interrupt_flag().load() || peer_stop_flag().load() || (st.time_limit > 0 && elapsed() >= st.time_limit) ||
           (budget && spent.load() >= budget) || target_met.load();
}

void ChainRunShared::merge_kinds(const std::vector<KindTotals>& k) {
    if (kinds.size() < k.size()) kinds.resize(k.size());
    for (size_t i = 0; i < k.size(); ++i) kinds[i].add(k[i]);
}

std::unique_ptr<ChainPipeline> ChainRunShared::open_pipeline(RenderContext& ctx, Device& dev, int di) {
    BuildStats bs;
    auto cp = std::make_unique<ChainPipeline>(dev, ctx.scene, ctx.bvh, ctx.settings, chain_rng_key(ctx.settings.seed, di),
                                              &bs);
    clock.start();
    std::lock_guard<std::mutex> lk(mu);
    build_seconds = std::max(build_seconds, bs.seconds);
    build_cached &= bs.from_cache;
    return cp;
}

void ChainRunShared::set_population(ChainPipeline& cp, int n) {
    cp.set_population(n);
    std::lock_guard<std::mutex> lk(mu);
    bytes_per_chain = (int)ChainPipeline::bytes_per_chain(cp.dims());
    population += n;
    half_population += (n + 1) / 2;
}

double ChainRunShared::launched(int di, double work, std::chrono::steady_clock::time_point start) {
    double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    seconds += throttle_device(di, seconds);
    std::lock_guard<std::mutex> lk(mu);
    tally[di].add_launch(work, seconds);
    return seconds;
}

void ChainRunShared::finish_device(ChainPipeline& cp) {
    unsigned lr = cp.longest_rejection_run();
    std::lock_guard<std::mutex> lk(mu);
    rays += cp.rays();
    longest_run = std::max(longest_run, lr);
}

HalfImages ChainRunShared::halves(const Film& like,
                                  const std::function<bool(double& scale, double& n, double& n_half)>& weights) {
    Film f(like.width, like.height, like.filter), h(like.width, like.height, like.filter);
    double scale = 0, n = 0, nh = 0;
    {
        std::lock_guard<std::mutex> lk(mu);
        if (!weights(scale, n, nh) || !(nh > 0) || !(n > nh)) return {};
        f.sum = film;
        h.sum = half;
    }
    f.scale = scale;
    h.scale = scale * n / nh;
    return {f.image(), h.image(), n, nh, f.width, f.height};
}

int whole_passes(long long want, size_t npix) {
    long long p = (long long)npix;
    return (int)std::max<long long>(p, (want + p - 1) / p * p);
}

RenderStats ChainRunShared::stats(const std::string& integrator, const std::string& error) const {
    RenderStats rs;
    rs.integrator = integrator;
    rs.seconds = elapsed();
    rs.samples = mutations;
    rs.rays = rays;
    rs.build_seconds = build_seconds;
    rs.build_cached = build_cached;
    rs.interrupted = interrupt_flag().load();
    rs.error = error;
    rs.devices = tally;
    return rs;
}

std::string run_on_devices(RenderContext& ctx, ChainRunShared& sh, const std::function<void(int, Device&)>& body,
                           const std::function<std::vector<float>()>& image) {
    auto snapshot = [&] {
        std::lock_guard<std::mutex> lk(sh.mu);
        return image();
    };
    std::vector<std::thread> threads;
    std::vector<std::string> errors(ctx.devices.size());
    std::atomic<int> running{(int)ctx.devices.size()};
    sh.tally.clear();
    for (Device* d : ctx.devices) sh.tally.push_back(DeviceTally{d->info().name});
    sh.watch.target = ctx.settings.target_error;
    if (ctx.peers) sh.watch.halves = nullptr;  // under MPI each rank holds a part: no estimate
    if (ctx.log && sh.watch.halves) ctx.log->set_estimate([&] { return sh.watch.take(); });
    for (size_t d = 0; d < ctx.devices.size(); ++d)
        threads.emplace_back([&, d] {
            try {
                body((int)d, *ctx.devices[d]);
            } catch (const std::exception& e) {
                errors[d] = e.what();
            }
            {
                std::lock_guard<std::mutex> lk(sh.mu);
                sh.tally[d].end = sh.elapsed();
            }
            --running;
        });
    while (running.load() > 0) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        if (sh.watch.tick(sh.elapsed(), (bool)ctx.progress)) sh.target_met = true;
        if (ctx.log) ctx.log->tick(sh.elapsed(), sh.mutations, snapshot);
        if (ctx.saver && sh.mutations > 0) ctx.saver->tick(sh.elapsed(), snapshot);
        if (ctx.peers && ctx.peers->poll(sh.elapsed(), snapshot, (double)sh.spent.load(), sh.mutations))
            peer_stop_flag() = true;
        if (ctx.progress) {
            const auto& st = ctx.settings;
            double f = sh.budget ? (double)sh.spent.load() / sh.budget
                                 : (st.time_limit > 0 ? sh.elapsed() / st.time_limit : -1.0);
            ctx.progress(f, sh.elapsed(), (double)sh.mutations, "mutations", sh.watch.shown);
        }
    }
    for (auto& t : threads) t.join();
    if (ctx.log) ctx.log->tick(sh.elapsed(), sh.mutations, snapshot, true);
    if (ctx.log) ctx.log->set_estimate(nullptr);  // it refers to the integrator's state
    for (auto& e : errors)
        if (!e.empty()) return e;
    return "";
}

std::string kinds_json(const std::vector<std::string>& names, const std::vector<KindTotals>& k) {
    std::ostringstream o;
    o << "  \"kinds\": [";
    for (size_t i = 0; i < k.size(); ++i) {
        double p = std::max(1.0, k[i].proposed);
        o << (i ? ", " : "") << "{\"name\": \"" << (i < names.size() ? names[i] : "?") << "\", \"proposed\": " << k[i].proposed
          << ", \"acceptance\": " << k[i].sum_accept / p << ", \"accepted_fraction\": " << k[i].accepted / p
          << ", \"mean_jump_px\": " << k[i].sum_jump / p << ", \"esjd_px2\": " << k[i].sum_jump2 / p
          << ", \"zero_f_fraction\": " << k[i].zero_f / p << "}";
    }
    o << "]";
    return o.str();
}

std::string kinds_summary(const std::vector<std::string>& names, const std::vector<KindTotals>& k) {
    std::ostringstream o;
    char buf[256];
    for (size_t i = 0; i < k.size(); ++i) {
        double p = std::max(1.0, k[i].proposed);
        std::snprintf(buf, sizeof buf, "  %-24s proposed %12.0f  acceptance %.3f  mean jump %7.2f px\n",
                      i < names.size() ? names[i].c_str() : "?", k[i].proposed, k[i].sum_accept / p, k[i].sum_jump / p);
        o << buf;
    }
    return o.str();
}

}  // namespace mlt
