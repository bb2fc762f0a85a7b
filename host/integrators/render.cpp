#include "render.h"
#include "metrics.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <cstdio>
#include <mutex>
#include <sstream>
#include <thread>

#include "chain_render.h"
#include "error_log.h"
#include "gpu_scene.h"

namespace mlt {

static long long now_ns() {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

void RenderClock::start() {
    long long expected = -1;
    start_ns_.compare_exchange_strong(expected, now_ns());
}

double RenderClock::elapsed() const {
    long long s = start_ns_.load();
    return s < 0 ? 0.0 : (double)(now_ns() - s) * 1e-9;
}

std::atomic<bool>& interrupt_flag() {
    static std::atomic<bool> flag{false};
    return flag;
}

std::atomic<bool>& peer_stop_flag() {
    static std::atomic<bool> flag{false};
    return flag;
}

static void on_sigint(int) { interrupt_flag().store(true); }
void install_interrupt_handler() {
    std::signal(SIGINT, on_sigint);
    std::signal(SIGTERM, on_sigint);
}

// 1234567 -> "1.23M"
static std::string short_count(double x) {
    char b[32];
    const char* suffix[] = {"", "k", "M", "G", "T"};
    int k = 0;
    while (x >= 1000 && k < 4) {
        x /= 1000;
        ++k;
    }
    std::snprintf(b, sizeof b, x < 10 && k > 0 ? "%.2f%s" : x < 100 && k > 0 ? "%.1f%s" : "%.0f%s", x, suffix[k]);
    return b;
}

std::string progress_text(double f, double secs, double count, const char* unit, double est) {
    char b[160];
    std::string out;
    if (f >= 0) {
        std::snprintf(b, sizeof b, "%5.1f%%  ", 100.0 * std::min(1.0, f));
        out += b;
    }
    std::snprintf(b, sizeof b, "%.1f s", secs);
    out += b;
    if (count > 0 && secs > 0) out += "  " + short_count(count / secs) + " " + unit + "/s";
    if (f > 0 && f < 1) {
        const double left = secs * (1 - f) / f;
        if (left < 90) std::snprintf(b, sizeof b, "  ETA %.0f s", left);
        else if (left < 5400) std::snprintf(b, sizeof b, "  ETA %.0f min", left / 60);
        else std::snprintf(b, sizeof b, "  ETA %.1f h", left / 3600);
        out += b;
    }
    if (est >= 0) {
        std::snprintf(b, sizeof b, "  est. relMSE %.2g", est);
        out += b;
    }
    return out;
}

void print_progress(double f, double secs, double count, const char* unit, double est) {
    const int width = 30;
    // Into a file or a pipe: one plain line every 5 seconds instead of redraws.
    static const bool tty = isatty(fileno(stderr)) != 0;
    if (!tty) {
        static double next = 5.0;
        if (secs < next) return;
        next = secs + 5.0;
        std::fprintf(stderr, "progress: %s\n", progress_text(f, secs, count, unit, est).c_str());
        std::fflush(stderr);
        return;
    }
    std::string bar = f < 0 ? std::string("...") : std::string((size_t)(std::min(1.0, f) * width), '#');
    // padded so that a shorter line overwrites all of the last one
    std::fprintf(stderr, "\r[%-*s] %-64s", width, bar.c_str(), progress_text(f, secs, count, unit, est).c_str());
    std::fflush(stderr);
}

double throttle_device(int index, double launch_seconds) {
    static const std::pair<int, double> slow = [] {
        const char* e = std::getenv("MLT_SLOW_DEVICE");
        int i = -1;
        double f = 1;
        if (e && std::sscanf(e, "%d:%lf", &i, &f) != 2) i = -1;
        return std::make_pair(i, f);
    }();
    if (index != slow.first || !(slow.second > 1) || !(launch_seconds > 0)) return 0;
    // Not the device's first launch: PoCL compiles the kernels then, and a
    // slower device would not compile slower.
    static std::atomic<int> launches{0};
    if (launches++ == 0) return 0;
    double extra = (slow.second - 1) * launch_seconds;
    std::this_thread::sleep_for(std::chrono::duration<double>(extra));
    return extra;
}

// A device's share of the work, busy fraction and idle time at the end of a render of `seconds`.
struct DeviceFigures {
    double share, busy_fraction, idle;
};
static std::vector<DeviceFigures> device_figures(const std::vector<DeviceTally>& devs, double seconds) {
    double total = 0;
    for (auto& d : devs) total += d.work;
    std::vector<DeviceFigures> out;
    for (const DeviceTally& d : devs)
        out.push_back({total > 0 ? d.work / total : 0.0, seconds > 0 ? d.busy / seconds : 0.0,
                       d.end < 0 ? seconds : std::max(0.0, seconds - d.end)});
    return out;
}

static std::string device_lines(const std::vector<DeviceTally>& devs, double seconds) {
    std::vector<DeviceFigures> f = device_figures(devs, seconds);
    std::string out;
    char buf[256];
    for (size_t i = 0; i < devs.size(); ++i) {
        std::snprintf(buf, sizeof buf, "  device %zu (%s): share %.3f, busy %.0f%%, idle at the end %.2f s\n", i,
                      devs[i].name.c_str(), f[i].share, 100.0 * f[i].busy_fraction, f[i].idle);
        out += buf;
    }
    return out;
}

std::string RenderStats::summary() const {
    char buf[512];
    double s = seconds > 0 ? seconds : 1e-9;
    const char* unit = integrator == "pt" || integrator == "bdpt" ? "samples" : "mutations";
    std::snprintf(buf, sizeof buf, "%s: %.2f s, %llu %s (%.3g %s/s), %llu rays (%.3g rays/s), program %.2f s%s%s",
                  integrator.c_str(), seconds, samples, unit, samples / s, unit, rays, rays / s, build_seconds,
                  build_cached ? " (cached)" : "", interrupted ? ", interrupted" : "");
    std::string out = buf;
    if (est_rel_mse >= 0) {
        std::snprintf(buf, sizeof buf, "\nestimated relMSE %.4g (from two half-images, no reference)", est_rel_mse);
        out += buf;
    }
    if (devices.size() > 1) {
        std::string lines = device_lines(devices, seconds);
        out += "\n" + lines.substr(0, lines.size() - 1);
    }
    return out;
}

std::string RenderStats::json() const {
    std::ostringstream o;
    o << "{\n  \"integrator\": \"" << integrator << "\",\n  \"seconds\": " << seconds
      << ",\n  \"build_seconds\": " << build_seconds << ",\n  \"build_cached\": " << (build_cached ? "true" : "false")
      << ",\n  \"samples\": " << samples << ",\n  \"uniform_samples\": " << uniform_samples << ",\n  \"rays\": " << rays
      << ",\n  \"interrupted\": " << (interrupted ? "true" : "false");
    if (est_rel_mse >= 0) o << ",\n  \"estimated_rel_mse\": " << est_rel_mse;
    if (!extra_json.empty()) o << ",\n" << extra_json;
    if (!devices.empty()) {
        std::vector<DeviceFigures> f = device_figures(devices, seconds);
        o << ",\n  \"device_stats\": [";
        for (size_t i = 0; i < devices.size(); ++i) {
            const DeviceTally& d = devices[i];
            o << (i ? ", " : "") << "{\"device\": " << i << ", \"name\": \"" << d.name << "\", \"work\": " << d.work
              << ", \"share\": " << f[i].share << ", \"busy_seconds\": " << d.busy
              << ", \"busy_fraction\": " << f[i].busy_fraction
              << ", \"longest_launch_seconds\": " << d.longest << ", \"idle_at_end_seconds\": " << f[i].idle << "}";
        }
        o << "]";
    }
    o << "\n}\n";
    return o.str();
}

double EstimateWatch::take() {
    if (!halves) return -1;
    const auto t0 = std::chrono::steady_clock::now();
    const double e = half_image_rel_mse(halves());
    cost_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return e;
}

void EstimateWatch::finish(RenderStats& rs) const {
    if (!halves) return;
    rs.halves = halves();
    rs.est_rel_mse = half_image_rel_mse(rs.halves);
}

bool EstimateWatch::tick(double t, bool progress) {
    if (!halves) return false;
    if (target > 0 && t >= next_check_) {
        next_check_ = t + std::max(20 * cost_, std::min(1.0, std::max(0.1, t / 10)));
        const double e = take();
        if (e >= 0 && e <= target) reached = e;
    }
    if (progress && t >= next_shown_) {  // once a second (it reads the whole image)
        next_shown_ = t + std::max(1.0, 20 * cost_);
        shown = take();
    }
    return reached >= 0;
}

void EstimateWatch::report(RenderStats& rs) const {
    if (reached < 0) return;
    char buf[160];
    std::snprintf(buf, sizeof buf, "stopped at --target-error %g: estimated relMSE %.4g after %.2f s\n", target, reached,
                  rs.seconds);
    rs.extra_text += buf;
    rs.extra_json += ",\n  \"target_error_reached\": true";
}

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

struct SampleShared {
    std::mutex mu;
    Film* film;
    // The error estimate's two half-images: stream 0's samples are also summed in `half`. Each stream has
    // its own sample indices (its own numbers and Sobol' scrambles), so the halves are independent (two
    // halves of one scrambled sequence are not: together they are better stratified than either, and
    // their difference overstated the error 1.4x on the Cornell box).
    Film half;
    unsigned long long half_samples = 0;  // per-pixel samples in `half`
    unsigned long long flushes = 0;
    unsigned long long next_index[2] = {0, 0};      // under mu: the next sample index of each stream
    std::atomic<unsigned long long> next_sample{0}; // samples handed out, both streams
    std::atomic<unsigned long long> done_samples{0};  // per-pixel samples merged into the film
    std::atomic<unsigned long long> rays{0};
    std::atomic<unsigned long long> mnee_tries{0}, mnee_found{0};  // pt --mnee: connections tried, found
    std::atomic<bool> stop{false};
    unsigned long long target = 0;  // 0: until time or interrupt
    double time_limit = 0;
    RenderClock clock;
    double build_seconds = 0;
    bool build_cached = true;
    size_t scratch_bytes = 0;       // device scratch per device (bdpt's light vertices)
    std::string error;
    std::vector<DeviceTally> tally;
};

void sample_device_loop(RenderContext& ctx, int di, SampleShared& sh, const SampleIntegrator& integ) {
    Device& dev = *ctx.devices[di];
    const Scene& s = ctx.scene;
    FilterSpec filt = make_filter(ctx.settings.filter);
    SceneInfo si = make_scene_info(s, ctx.bvh, ctx.settings.max_depth, ctx.settings.rr_depth, filt);
    GpuScene gs(dev, s, ctx.bvh, si);
    BuildStats bs;
    Program& prog = dev.program(integ.program, program_defines(s, ctx.settings.features == "generic") + integ.defines, &bs);
    {
        std::lock_guard<std::mutex> lk(sh.mu);
        sh.build_seconds = std::max(sh.build_seconds, bs.seconds);
        sh.build_cached &= bs.from_cache;
    }
    size_t npix = (size_t)s.camera.width * s.camera.height;
    Buffer film = dev.alloc(npix * 3 * sizeof(float), nullptr, "film");
    // the ray counter, then pt --mnee's two counters (pt.cl)
    Buffer rays = dev.alloc(3 * sizeof(cl_uint), nullptr, "ray counter");
    SamplePass pass = integ.make(dev, gs, prog, film, rays);
    {
        std::lock_guard<std::mutex> lk(sh.mu);
        sh.scratch_bytes = std::max(sh.scratch_bytes, pass.scratch_bytes);
    }
    std::vector<float> host(npix * 3);
    sh.clock.start();
    unsigned pending = 0;         // samples in the device film not yet merged
    unsigned stream = 0;          // the half-image they are of (chosen when the film is empty)
    unsigned spp_pass = 1;
    auto last_flush = Clock::now();
    auto flush = [&] {
        if (!pending) return;
        dev.read(film, host.data(), host.size() * sizeof(float));
        cl_uint r[3] = {0, 0, 0};
        dev.read(rays, r, sizeof r);
        dev.fill_zero(film);
        dev.fill_zero(rays);
        std::lock_guard<std::mutex> lk(sh.mu);
        sh.film->add(host);
        ++sh.flushes;
        if (stream == 0) {
            sh.half.add(host);
            sh.half_samples += pending;
        }
        sh.done_samples += pending;
        sh.rays += r[0];
        sh.mnee_tries += r[1];
        sh.mnee_found += r[2];
        pending = 0;
        last_flush = Clock::now();
    };
    // Fault injection for the robustness tests: MLT_FAULT_AFTER_PASSES=N makes the
    // device fail after N passes, as a lost or out-of-memory device would.
    const char* fault_env = std::getenv("MLT_FAULT_AFTER_PASSES");
    long fault_after = fault_env ? std::atol(fault_env) : -1;
    long passes = 0;
    for (bool first_pass = true; !sh.stop.load() && !interrupt_flag().load() && !peer_stop_flag().load();
         first_pass = false) {
        if (fault_after >= 0 && passes++ >= fault_after) {
            flush();
            throw DeviceError("injected device fault after " + std::to_string(fault_after) +
                                  " passes (MLT_FAULT_AFTER_PASSES)",
                              CL_OUT_OF_RESOURCES);
        }
        // At least one pass per device, even if its first launch (PoCL compiles
        // the kernel then) used up a short --time.
        if (!first_pass && sh.time_limit > 0 && sh.clock.elapsed() >= sh.time_limit) break;
        unsigned long long given = sh.next_sample.fetch_add(spp_pass);
        if (sh.target && given >= sh.target) break;
        unsigned n = sh.target ? (unsigned)std::min<unsigned long long>(spp_pass, sh.target - given) : spp_pass;
        unsigned long long first;
        {
            // A film that is empty starts the stream with fewer samples so far: the flushes alternate
            // between the halves on one device and keep them level over several.
            std::lock_guard<std::mutex> lk(sh.mu);
            if (!pending) stream = sh.next_index[0] <= sh.next_index[1] ? 0 : 1;
            first = sh.next_index[stream];
            sh.next_index[stream] += n;
        }
        auto t0 = Clock::now();
        pass.run((unsigned)first, n, stream);
        dev.finish();
        double dt = since(t0);
        dt += throttle_device(di, dt);
        pending += n;
        {
            std::lock_guard<std::mutex> lk(sh.mu);
            sh.tally[di].add_launch((double)n * (double)npix, dt);
        }
        // Aim for passes of ~0.25 s so stop requests and the time limit are honoured promptly;
        // the 32-bit ray counter bounds a flush (max_pending samples per pixel).
        if (dt < 0.1 && spp_pass < 64 && spp_pass < integ.max_pending) spp_pass *= 2;
        else if (dt > 0.5 && spp_pass > 1) spp_pass /= 2;
        // Flushes alternate between the two halves of the error estimate: every eighth of the time so
        // far (0.05 s to 0.5 s), so that a short render has its four and --target-error is checked early.
        const double every = std::min(0.5, std::max(0.05, sh.clock.elapsed() / 8));
        if (since(last_flush) > every || pending + spp_pass > integ.max_pending) flush();
    }
    flush();
    std::lock_guard<std::mutex> lk(sh.mu);
    sh.tally[di].end = sh.clock.elapsed();
}

}  // namespace

RenderStats render_samples(RenderContext& ctx, Film& film, const SampleIntegrator& integ) {
    SampleShared sh;
    sh.film = &film;
    sh.half = Film(film.width, film.height, film.filter);
    const auto& st = ctx.settings;
    sh.target = st.spp > 0 ? (unsigned long long)st.spp : (st.time_limit > 0 || st.target_error > 0 ? 0ull : 16ull);
    sh.time_limit = st.time_limit;
    for (Device* d : ctx.devices) sh.tally.push_back(DeviceTally{d->info().name});
    std::vector<std::thread> threads;
    std::vector<std::string> errors(ctx.devices.size());
    std::atomic<int> running{(int)ctx.devices.size()};
    for (size_t d = 0; d < ctx.devices.size(); ++d) {
        threads.emplace_back([&, d] {
            try {
                sample_device_loop(ctx, (int)d, sh, integ);
            } catch (const std::exception& e) {
                errors[d] = e.what();
                sh.stop = true;
            }
            --running;
        });
    }
    size_t npix = (size_t)ctx.scene.camera.width * ctx.scene.camera.height;
    auto snapshot = [&] {
        std::lock_guard<std::mutex> lk(sh.mu);
        Film f = film;
        f.scale = sh.done_samples ? 1.0 / (double)sh.done_samples.load() : 0.0;
        return f.image();
    };
    // The reference-free estimate (half_image_rel_mse): stream 0's samples against stream 1's, believed
    // from four flushes on. One process only (MPI ranks hold parts).
    // The sums are copied under the lock and the estimate computed outside it (the devices take the lock
    // after every pass).
    EstimateWatch watch;
    watch.target = st.target_error;
    watch.halves = [&]() -> HalfImages {
        Film f, h;
        unsigned long long n = 0, nh = 0;
        {
            std::lock_guard<std::mutex> lk(sh.mu);
            n = sh.done_samples.load();
            if (sh.flushes < 4 || ctx.peers || !n) return {};
            f = film;
            h = sh.half;
            nh = sh.half_samples;
        }
        f.scale = 1.0 / (double)n;
        h.scale = nh ? 1.0 / (double)nh : 0.0;
        return {f.image(), h.image(), (double)n, (double)nh, f.width, f.height};
    };
    if (ctx.log) ctx.log->set_estimate([&] { return watch.take(); });
    while (running.load() > 0) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        if (watch.tick(sh.clock.elapsed(), (bool)ctx.progress)) sh.stop = true;
        if (ctx.progress) {
            double f = sh.target ? (double)sh.done_samples / sh.target
                                 : (sh.time_limit > 0 ? sh.clock.elapsed() / sh.time_limit : -1.0);
            ctx.progress(f, sh.clock.elapsed(), (double)sh.done_samples.load() * npix, "samples", watch.shown);
        }
        if (ctx.log) ctx.log->tick(sh.clock.elapsed(), sh.done_samples.load() * npix, snapshot);
        if (ctx.saver && sh.done_samples.load() > 0) ctx.saver->tick(sh.clock.elapsed(), snapshot);
        if (ctx.peers && ctx.peers->poll(sh.clock.elapsed(), snapshot, (double)sh.done_samples.load() * npix,
                                         sh.done_samples.load() * npix))
            peer_stop_flag() = true;
    }
    for (auto& t : threads) t.join();
    if (ctx.log) ctx.log->tick(sh.clock.elapsed(), sh.done_samples.load() * npix, snapshot, true);
    RenderStats rs;
    rs.integrator = integ.name;
    rs.seconds = sh.clock.elapsed();
    rs.samples = sh.done_samples.load() * (unsigned long long)ctx.scene.camera.width * ctx.scene.camera.height;
    rs.uniform_samples = (double)rs.samples;
    watch.finish(rs);
    if (ctx.log) ctx.log->set_estimate(nullptr);  // it refers to this function's state
    rs.rays = sh.rays.load();
    rs.build_seconds = sh.build_seconds;
    rs.build_cached = sh.build_cached;
    rs.interrupted = interrupt_flag().load();
    rs.devices = sh.tally;
    for (auto& e : errors)
        if (!e.empty()) rs.error = e;
    film.scale = sh.done_samples ? 1.0 / (double)sh.done_samples.load() : 0.0;
    std::ostringstream o;
    o << "  \"spp\": " << sh.done_samples.load() << ",\n  \"devices\": " << ctx.devices.size();
    if (sh.scratch_bytes) o << ",\n  \"scratch_bytes\": " << sh.scratch_bytes;
    if (integ.defines.find("_MNEE") != std::string::npos) {
        unsigned long long tries = sh.mnee_tries.load(), found = sh.mnee_found.load();
        o << ",\n  \"mnee\": {\"tried\": " << tries << ", \"found\": " << found << "}";
        char buf[160];
        std::snprintf(buf, sizeof buf, "mnee: %llu connections through refractions tried, %llu found (%.1f%%)\n", tries, found,
                      tries ? 100.0 * (double)found / (double)tries : 0.0);
        rs.extra_text += buf;
    }
    rs.extra_json = o.str();
    watch.report(rs);
    return rs;
}

int sampler_mode(const std::string& name) {
    if (name.empty() || name == "sobol") return SAMPLER_SOBOL;
    if (name == "independent") return SAMPLER_PT;
    throw InputError("--sampler '" + name + "': expected sobol or independent");
}

// MNEE's partition needs the connection and the other strategies to see one scene: a stochastic
// alpha test (BLEND) draws afresh per ray, so there --mnee is left off, with a word (mnee.h).
bool mnee_blocked_by_alpha(const Scene& s, bool asked) {
    bool blend = false;
    for (const auto& m : s.materials) blend |= (m.flags & MATF_ALPHA_BLEND) != 0;
    if (blend && asked)
        std::fprintf(stderr, "mlt: warning: --mnee on left off: the scene has alpha-blended surfaces (stochastic)\n");
    return blend;
}

RenderStats render_pt(RenderContext& ctx, Film& film) {
    SampleIntegrator pt;
    pt.name = "pt";
    pt.program = "integrators/pt.cl";
    if (ctx.settings.mnee_for("pt") && !mnee_blocked_by_alpha(ctx.scene, ctx.settings.mnee == 1)) pt.defines = " -DPT_MNEE";
    pt.make = [&](Device& dev, const GpuScene& gs, Program& prog, Buffer& film_buf, Buffer& rays) {
        cl_kernel k = prog.kernel("pt");
        size_t npix = (size_t)ctx.scene.camera.width * ctx.scene.camera.height;
        SamplePass p;
        p.run = [&dev, &gs, &film_buf, &rays, k, npix, seed = ctx.settings.seed,
                 mode = sampler_mode(ctx.settings.sampler)](unsigned first, unsigned n, unsigned stream) {
            cl_uint i = gs.bind(k, 0);
            set_arg(k, i++, film_buf);
            set_arg(k, i++, rays);
            set_arg(k, i++, (cl_uint)seed);
            set_arg(k, i++, (cl_int)mode);
            set_arg(k, i++, (cl_uint)stream);
            set_arg(k, i++, (cl_uint)first);
            set_arg(k, i++, (cl_uint)n);
            dev.run(k, npix);
        };
        return p;
    };
    return render_samples(ctx, film, pt);
}

// mmlt --hybrid h: path space split in two (bdpt.h, PATH_CLASS): the paths
// with no delta scattering (diffuse and glossy only: what independent samples
// do well) by bdpt in a share h of the budget, the rest (caustics, what is
// seen in or through smooth glass and mirrors) by MMLT's chains in the
// remainder, so no mutation is spent on the easy paths (as Mitsuba 0.6's MLT
// renders direct light apart). Each part is an unbiased image of its class
// of paths; the image is their sum. The error log gets the sum at the end.
static RenderStats render_hybrid(RenderContext& ctx, Film& film) {
    const RenderSettings& st = ctx.settings;
    const double h = st.hybrid;
    RenderSettings a = st, b = st;
    a.integrator = "bdpt";
    a.path_class = 1;
    b.path_class = 2;
    a.hybrid = b.hybrid = 0;
    if (st.time_limit > 0) {
        a.time_limit = st.time_limit * h;
        b.time_limit = st.time_limit - a.time_limit;
    }
    if (st.spp > 0) {
        a.spp = std::max(1, (int)std::lround(st.spp * h));
        b.spp = std::max(1, st.spp - a.spp);
    }
    Film fa(film.width, film.height, film.filter), fb(film.width, film.height, film.filter);
    RenderContext ca{ctx.scene, ctx.bvh, a, ctx.devices, ctx.progress};
    RenderContext cb{ctx.scene, ctx.bvh, b, ctx.devices, ctx.progress};
    ca.peers = cb.peers = ctx.peers;
    RenderStats ra = render_bdpt(ca, fa);
    RenderStats rb;
    rb.integrator = "mmlt";
    if (ra.error.empty() && !interrupt_flag().load() && !peer_stop_flag().load()) rb = render_pssmlt(cb, fb);
    std::vector<float> ia = fa.image(), ib = rb.samples > 0 ? fb.image() : std::vector<float>(ia.size(), 0.0f);
    film.sum.assign(ia.size(), 0.0);
    for (size_t k = 0; k < ia.size(); ++k) film.sum[k] = (double)ia[k] + (double)ib[k];
    film.scale = 1.0;
    film.filter = FilterSpec();  // the parts' images are final: no second border normalisation
    RenderStats rs = rb;
    // The parts are independent: their variances add (the estimate of each from its own halves).
    rs.halves = HalfImages();
    // a part that rendered without halves (too short for them) leaves the sum without an estimate
    const bool unseen = (ra.samples > 0 && ra.halves.full.empty()) || (rb.samples > 0 && rb.halves.full.empty());
    rs.est_rel_mse = unseen ? -1 : summed_half_image_rel_mse(ra.halves, rb.samples > 0 ? rb.halves : HalfImages());
    rs.seconds = ra.seconds + rb.seconds;
    rs.rays = ra.rays + rb.rays;
    rs.uniform_samples = ra.uniform_samples + rb.uniform_samples;
    rs.build_seconds = std::max(ra.build_seconds, rb.build_seconds);
    rs.build_cached = ra.build_cached && (rb.samples == 0 || rb.build_cached);
    rs.interrupted = ra.interrupted || rb.interrupted;
    if (rs.error.empty()) rs.error = ra.error;
    if (!rb.warning.empty() && ra.samples > 0)
        rs.warning = "mmlt --hybrid: the chains found no path with delta scattering (the bdpt part has the whole image)";
    std::ostringstream o;
    o << (rs.extra_json.empty() ? "" : ",\n") << "  \"hybrid\": {\"share\": " << h << ", \"bdpt_seconds\": " << ra.seconds
      << ", \"bdpt_samples\": " << ra.samples << ", \"bdpt_rays\": " << ra.rays << ", \"mmlt_seconds\": " << rb.seconds
      << "}";
    rs.extra_json += o.str();
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "hybrid: bdpt on paths without delta scattering %.2f s (%llu samples), mmlt chains on the rest %.2f s\n",
                  ra.seconds, ra.samples, rb.seconds);
    rs.extra_text = buf + rs.extra_text;
    if (ctx.log) ctx.log->tick(rs.seconds, rs.samples, [&] { return film.image(); }, true);
    return rs;
}

bool scene_has_delta(const Scene& s) {
    for (const auto& m : s.materials)
        if (m.flags & MATF_DELTA) return true;
    return false;
}

std::vector<AutoCandidate> auto_candidates(const Scene& s, double seconds) {
    // The pilots render a quarter of the pixels (render_auto). pt and bdpt give an estimate after four
    // flushes; the chains need a generation in each half (erpt, mlt) or four mutations per chain, and
    // their start-up (seeds, bootstrap) weighs on a short run. At full 256x256 bdpt's four flushes took
    // 1.2 s on the caustic and an mlt generation about 1 s (2.9 s for two at a 2 s limit).
    const double quick = std::max(0.4, 0.01 * seconds), slow = std::max(0.8, 0.02 * seconds);
    std::vector<AutoCandidate> c = {{"pt", 0, quick}, {"bdpt", 0, quick}, {"erpt", 0, slow}, {"mlt", 0, slow}};
    if (scene_has_delta(s)) c.push_back({"mmlt", 0.5, slow});
    return c;
}

// --integrator auto: each candidate renders a pilot of its seconds at half the width and height (a
// quarter of the time for the same samples per pixel: full-size pilots took 9.9 of a 30 s render on the
// caustic); the one with the smallest estimated relMSE x seconds (EstimateWatch's estimate; the product
// stays about constant as relMSE falls as 1/t) renders the rest of --time at full size. A candidate
// without an estimate at the end of its pilot (no light found yet, too few generations) ranks last.
static RenderStats render_auto(RenderContext& ctx, Film& film) {
    const RenderSettings& st = ctx.settings;
    if (!(st.time_limit >= kAutoMinSeconds))
        throw InputError("--integrator auto needs --time of at least 4 s (its pilots and the winner share it)");
    const auto t0 = Clock::now();
    const std::vector<AutoCandidate> cands = auto_candidates(ctx.scene, st.time_limit);
    auto settings_of = [&](const AutoCandidate& c, double seconds) {
        RenderSettings s = st;
        s.integrator = c.integrator;
        s.hybrid = c.hybrid;
        s.time_limit = seconds;
        return s;
    };
    auto label = [](const AutoCandidate& c) {
        return c.hybrid > 0 ? c.integrator + " --hybrid " + std::to_string(c.hybrid).substr(0, 3) : c.integrator;
    };
    Scene small = ctx.scene;  // the pilots' camera
    const int pw = film.width >= 64 ? film.width / 2 : film.width, ph = film.height >= 64 ? film.height / 2 : film.height;
    set_camera_resolution(small.camera, pw, ph);
    std::ostringstream json, text;
    json << "  \"auto\": {\"pilot_width\": " << pw << ", \"pilot_height\": " << ph << ", \"pilots\": [";
    text << "auto: pilots (estimated relMSE x seconds):";
    size_t best = 0;
    double best_cost = INFINITY, pilot_seconds = 0;
    std::string failed;             // the pilots' errors
    std::vector<float> best_image;  // the best pilot's, for a Ctrl-C before the winner starts
    RenderStats best_stats;
    for (size_t k = 0; k < cands.size() && !interrupt_flag().load(); ++k) {
        const RenderSettings s = settings_of(cands[k], cands[k].pilot_seconds);
        RenderContext cc{small, ctx.bvh, s, ctx.devices, ctx.progress};
        Film f(pw, ph, film.filter);
        RenderStats r = render(cc, f);
        if (!r.error.empty()) {  // this candidate failed on the device (a build, memory): the others go on
            std::string e = r.error;
            std::replace(e.begin(), e.end(), '"', '\'');
            json << (k ? ", " : "") << "{\"integrator\": \"" << label(cands[k]) << "\", \"error\": \"" << e << "\"}";
            text << " " << label(cands[k]) << " failed (" << r.error << ");";
            failed += r.error + "; ";
            continue;
        }
        pilot_seconds += r.seconds;
        const double cost = r.est_rel_mse >= 0 ? r.est_rel_mse * r.seconds : INFINITY;
        json << (k ? ", " : "") << "{\"integrator\": \"" << label(cands[k]) << "\", \"seconds\": " << r.seconds
             << ", \"estimated_rel_mse\": " << r.est_rel_mse << ", \"cost\": " << (std::isfinite(cost) ? cost : -1) << "}";
        char buf[160];
        if (std::isfinite(cost)) std::snprintf(buf, sizeof buf, " %s %.3g x %.2f s = %.3g;", label(cands[k]).c_str(), r.est_rel_mse, r.seconds, cost);
        else std::snprintf(buf, sizeof buf, " %s no estimate after %.2f s;", label(cands[k]).c_str(), r.seconds);
        text << buf;
        if (cost < best_cost || best_image.empty()) {
            best = k;
            best_cost = cost;
            best_image = f.image();
            best_stats = r;
        }
    }
    if (best_image.empty() && !failed.empty()) {  // every pilot failed
        RenderStats rs;
        rs.error = "auto: every candidate failed: " + failed.substr(0, failed.size() - 2);
        film.sum.assign((size_t)film.width * film.height * 3, 0.0);
        return rs;
    }
    const AutoCandidate& w = cands[best];
    // at least a tenth of --time for the winner, even if the pilots' program builds took longer
    const double left = std::max(st.time_limit - since(t0), 0.1 * st.time_limit);
    RenderStats rs;
    const bool run_winner = !interrupt_flag().load();
    if (run_winner) {
        const RenderSettings s = settings_of(w, left);
        RenderContext cm{ctx.scene, ctx.bvh, s, ctx.devices, ctx.progress};
        cm.saver = ctx.saver;
        cm.log = ctx.log;  // --log rows are the winner's, from its start
        rs = render(cm, film);
    } else {  // Ctrl-C during the pilots: the best pilot's image so far, each of its pixels over 2x2
        film.sum.assign((size_t)film.width * film.height * 3, 0.0);
        for (int y = 0; y < film.height && !best_image.empty(); ++y)
            for (int x = 0; x < film.width; ++x)
                for (int c = 0; c < 3; ++c)
                    film.sum[3 * ((size_t)y * film.width + x) + c] =
                        best_image[3 * ((size_t)(y * ph / film.height) * pw + (size_t)(x * pw / film.width)) + c];
        film.scale = 1.0;
        film.filter = FilterSpec();
        rs = best_stats;
        rs.interrupted = true;
    }
    json << "], \"chosen\": \"" << label(w) << "\", \"pilot_seconds\": " << pilot_seconds << ", \"winner_seconds\": "
         << (run_winner ? left : 0.0) << "}";
    char buf[160];
    if (run_winner)
        std::snprintf(buf, sizeof buf, " chosen %s for the remaining %.2f s (pilots at %dx%d)\n", label(w).c_str(), left,
                      pw, ph);
    else
        std::snprintf(buf, sizeof buf, " interrupted: the image is %s's pilot at %dx%d%s\n", label(w).c_str(), pw, ph,
                      pw < film.width ? ", each pixel over 2x2" : "");
    text << buf;
    rs.extra_json += (rs.extra_json.empty() ? "" : ",\n") + json.str();
    rs.extra_text = text.str() + rs.extra_text;
    rs.integrator = w.integrator;  // the summary's figures are the winner's; --stats' "auto" has the pilots
    if (ctx.log && !run_winner) ctx.log->tick(since(t0), rs.samples, [&] { return film.image(); }, true);
    return rs;
}

RenderStats render(RenderContext& ctx, Film& film) {
    const std::string& i = ctx.settings.integrator;
    film.filter = make_filter(ctx.settings.filter);
    if (i == "auto") return render_auto(ctx, film);
    if (i == "mmlt" && ctx.settings.hybrid > 0) return render_hybrid(ctx, film);
    if (i == "pt") return render_pt(ctx, film);
    if (i == "pssmlt" || i == "mmlt") return render_pssmlt(ctx, film);  // MMLT runs on the PSSMLT chains (pssmlt.cpp)
    if (i == "pmc") return render_pmc(ctx, film);
    if (i == "erpt") return render_erpt(ctx, film);
    if (i == "mlt") return render_mlt(ctx, film);
    if (i == "bdpt") return render_bdpt(ctx, film);
    throw InputError("--integrator '" + i + "': expected pt, bdpt, pssmlt, mmlt, pmc, erpt, mlt or auto");
}

}  // namespace mlt
