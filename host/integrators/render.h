// render.h: the integrator loop shared by every integrator: a list of devices,
// a host film they merge into, stop conditions (samples, time, Ctrl-C) and stats.
#pragma once
#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "bvh.h"
#include "device.h"
#include "film.h"
#include "image_saver.h"
#include "metrics.h"
#include "scene.h"
#include "settings.h"

namespace mlt {

// One device's part of a render (--stats "device_stats", and the summary
// when several devices share it).
struct DeviceTally {
    std::string name;
    double work = 0;       // pixel samples (pt, bdpt) or mutations and bootstrap paths (chains) it did
    double busy = 0;       // seconds in its launches
    double longest = 0;    // its longest launch (seconds): how long the others may wait for it at the end
    double end = -1;       // render-clock second it finished its last launch (-1: never started)
    // One launch of `w` work that took `seconds` (under the caller's lock).
    void add_launch(double w, double seconds) {
        work += w;
        busy += seconds;
        longest = longest > seconds ? longest : seconds;
    }
};

// Injected slowness for the balance tests: MLT_SLOW_DEVICE="INDEX:FACTOR"
// makes device INDEX take FACTOR times as long per launch after its first
// (it sleeps the difference after each). Returns the seconds slept.
double throttle_device(int index, double launch_seconds);

struct RenderStats {
    std::string integrator;
    double seconds = 0;               // wall time of the render loop
    double build_seconds = 0;         // program build (all devices, max)
    bool build_cached = false;
    unsigned long long samples = 0;   // pixel samples (pt) or mutations (chains)
    unsigned long long rays = 0;
    // Independent uniform (path-traced) samples the image's normalisation
    // rests on: pt's samples, pssmlt's bootstrap and large-step proposals
    // (b), pmc's seeds. Its error behaves like a path tracer's at this count.
    double uniform_samples = 0;
    double est_rel_mse = -1;          // relMSE estimated from two half-images (EstimateWatch; -1: none)
    HalfImages halves;                // what it was estimated from (mmlt --hybrid and auto combine them)
    bool interrupted = false;
    std::string error;                // set if a device failed mid-render
    std::string warning;              // a finished render a person should know about (no light reached the view)
    std::string extra_json;           // integrator-specific statistics (JSON object members)
    std::string extra_text;           // the same for people (printed after the summary)
    std::vector<DeviceTally> devices; // per device: share, busy time, end (with several devices)
    std::string summary() const;
    std::string json() const;
};

// Wall clock of a render. It starts when the first device has its program and
// buffers ready, so --time, the progress bar and the error log measure
// rendering, not program builds (a cold build can take longer than --time).
class RenderClock {
public:
    void start();              // the first call wins
    double elapsed() const;    // seconds since start(); 0 before it
private:
    std::atomic<long long> start_ns_{-1};
};

// Set by SIGINT; every render loop polls it and stops after the current pass.
std::atomic<bool>& interrupt_flag();
void install_interrupt_handler();

// Progress: fraction done in [0,1] (negative: unknown), elapsed seconds, the
// work done so far (`count` of `unit`: "samples" or "mutations") and the
// relMSE estimated without a reference (negative: none; pt, bdpt).
using ProgressFn = std::function<void(double fraction, double seconds, double count, const char* unit, double est)>;
void print_progress(double fraction, double seconds, double count, const char* unit, double est);
// The text print_progress shows after its bar: "45.0%  12.3 s  1.23M samples/s  ETA 15 s  est. relMSE 0.0012"
// (no percentage or ETA when the fraction is unknown, no rate before any work, no estimate without one).
std::string progress_text(double fraction, double seconds, double count, const char* unit, double est = -1);

class ErrorLog;

// Other processes rendering the same image (MPI ranks, host/dist/cluster.h).
// The render loops call poll() from their monitoring loop (every ~50 ms)
// with their image so far, its weight (uniform samples so far) and its count
// for the log; true means every process stops now (a time limit, Ctrl-C or a
// failure on one of them).
struct RenderPeers {
    virtual ~RenderPeers() = default;
    virtual bool poll(double elapsed, const std::function<std::vector<float>()>& image, double weight,
                      unsigned long long count) = 0;
};

// Set when the peers asked this process to stop; the loops poll it beside
// interrupt_flag().
std::atomic<bool>& peer_stop_flag();

struct RenderContext {
    const Scene& scene;
    const FlatBvh& bvh;
    const RenderSettings& settings;
    std::vector<Device*> devices;
    ProgressFn progress;
    ErrorLog* log = nullptr;   // error against time, if a reference was given
    RenderPeers* peers = nullptr;  // other ranks of an MPI render (null: none)
    ImageSaver* saver = nullptr;   // --save-every, one process (under MPI the cluster saves the merged image)
};

// The reference-free relMSE estimate while a render runs (issue 25 item 4; every integrator):
// `halves` gives the integrator's two independent half-images (none yet, or under MPI, where each
// rank holds a part). tick(), every ~50 ms on the monitor thread, takes it
// for the progress line once a second and, with --target-error, every tenth of the time so far
// (0.1 s to 1 s: the estimate falls as 1/t, so a render stops within ~10% of the target), never
// more than 5% of the monitor's time by its measured cost; true once it reached the target.
struct EstimateWatch {
    std::function<HalfImages()> halves;  // the integrator's current halves (empty: none yet)
    double target = 0;       // --target-error (0: none)
    double reached = -1;     // the estimate that met the target
    double shown = -1;       // the latest for the progress line
    double take();           // the estimate now, timed (-1: none)
    void finish(RenderStats& rs) const;  // the final halves and estimate into rs
    bool tick(double elapsed, bool progress);
    // Adds the summary's line and --stats' member when the target stopped the render (after the
    // integrator's own extra_text and extra_json are set).
    void report(RenderStats& rs) const;

private:
    double cost_ = 0, next_check_ = 0.1, next_shown_ = 1.0;
};

// An integrator of independent samples per pixel (pt, bdpt): its program and
// how it launches n samples per pixel starting at sample index `first` into
// the device film (W x H x 3 floats, normalised by samples per pixel) and
// ray counter. The loop around it (render_samples) is shared.
struct GpuScene;
struct SamplePass {
    // Samples first .. first + n - 1 of stream `stream` (0 or 1: the two half-images, each its own
    // independent numbers and Sobol' scrambles).
    std::function<void(unsigned first, unsigned n, unsigned stream)> run;
    size_t scratch_bytes = 0;          // device memory beyond the scene and the film
};
struct SampleIntegrator {
    std::string name, program;
    std::string defines;               // added to the scene's program defines
    unsigned max_pending = 200;        // samples per pixel between flushes (the 32-bit ray counter)
    std::function<SamplePass(Device&, const GpuScene&, Program&, Buffer& film, Buffer& rays)> make;
};
RenderStats render_samples(RenderContext& ctx, Film& film, const SampleIntegrator& integ);

// --sampler for pt and bdpt: "sobol" or "" (the default) -> SAMPLER_SOBOL,
// "independent" -> SAMPLER_PT (types.h); anything else is an InputError.
int sampler_mode(const std::string& name);

RenderStats render_pt(RenderContext& ctx, Film& film);
bool mnee_blocked_by_alpha(const Scene& s, bool asked);  // MNEE cannot run here (alpha blending); said on stderr if asked
RenderStats render_bdpt(RenderContext& ctx, Film& film);

// --integrator auto's candidates for a scene and a --time: pt, bdpt, erpt, mlt, and mmlt --hybrid 0.5
// where the scene has delta scattering (smooth glass, mirrors); each with its pilot's seconds.
struct AutoCandidate {
    std::string integrator;
    double hybrid = 0;
    double pilot_seconds = 0;
};
std::vector<AutoCandidate> auto_candidates(const Scene& s, double seconds);
constexpr double kAutoMinSeconds = 4;  // the least --time auto takes: its pilots need about 3 s
bool scene_has_delta(const Scene& s);

// Renders with settings.integrator; dispatches to the integrators.
RenderStats render(RenderContext& ctx, Film& film);

}  // namespace mlt
