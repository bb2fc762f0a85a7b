// cli.cpp: the mlt executable. Parses the command line into settings (the only
// place that does), then calls the library.
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <OpenImageIO/imageio.h>

#include "bench.h"
#include "bvh.h"
#include "cluster.h"
#include "device.h"
#include "film.h"
#include "error_image.h"
#include "error_log.h"
#include "metrics.h"
#include "population.h"
#include "provenance.h"
#include "render.h"
#include "scene.h"
#include "settings.h"

#include "mlt_version.h"  // generated at every build (cmake/version.cmake)
#ifndef MLT_VERSION
#define MLT_VERSION "unknown"
#endif
#ifndef MLT_DEFAULT_SCENE
#define MLT_DEFAULT_SCENE "scenes/cornell.gltf"
#endif

using namespace mlt;

// The help states the population rule's figure: keep the two together.
static_assert(kMutationsPerChain == 50000, "update --chains in kUsage");

static const char* kUsage =
    "usage: mlt [render] [SCENE] [options]     render a glTF scene (default: the Cornell box to out.png)\n"
    "       mlt devices                        list OpenCL devices\n"
    "       mlt info SCENE [scene options]     triangles, materials, lights and their power, camera, bounds, the kernel\n"
    "                                          features the scene turns on and its warnings (no device needed)\n"
    "       mlt --version                      the commit this build was made from\n"
    "       mlt --help                         this text\n"
    "       mlt bench [SCENE...] [--device LIST] [--json FILE] [--seconds S] [--width W --height H] [--rays-only]\n"
    "                                          rays/s (ours vs Embree, same rays), samples/s, chain stage times, build times\n"
    "       mlt compare IMAGE REFERENCE [--variance VAR.exr] [--crop X,Y,W,H] [--diff D.png [--diff-range LO,HI]]\n"
    "                                          relMSE, RMSE, MAPE and mean luminance against a reference (8-bit files\n"
    "                                          sRGB-decoded); with the reference's variance, also relMSE less the\n"
    "                                          reference's own noise; --crop measures one region; --diff writes a\n"
    "                                          false-colour picture of the per-pixel relative error, log scale\n"
    "                                          from LO to HI [0.001,1]\n"
    "       mlt reference SCENE -o REF.exr [--time S | --spp N] [--parts N] [--variance VAR.exr] [render options]\n"
    "                                          a long pt (or --integrator bdpt) reference in N independent parts [2]; their\n"
    "                                          spread estimates its remaining relMSE and, with --variance, the\n"
    "                                          variance of every pixel\n"
    "\n"
    "render options:\n"
    "  --from-stats S.json   run again what S recorded (its scene and arguments; options given here win)\n"
    "  -o, --output FILE     image to write; format from the extension: .png/.jpg (sRGB), .exr/.hdr/.pfm (linear) [out.png]\n"
    "  --exposure EV         8-bit outputs: scale by 2^EV before the tone curve [0]\n"
    "  --tonemap NAME        8-bit outputs: clamp, aces (Narkowicz's fit) or agx [clamp]; linear outputs are untouched\n"
    "  --integrator NAME     pt (path tracer), bdpt (bidirectional path tracer), pssmlt (Kelemen PSSMLT),\n"
    "                        mmlt (multiplexed MLT over bidirectional paths), pmc (PMC-ERPT), erpt (ERPT in\n"
    "                        path space: lens perturbations of pt seeds, Cline 2005) or mlt (Veach's MLT: whole\n"
    "                        paths under bidirectional mutations, lens, caustic and multi-chain perturbations; area\n"
    "                        and point lights), or auto (short pilots of pt, bdpt, erpt, mlt and, with smooth glass\n"
    "                        or mirrors, mmlt --hybrid 0.5, ranked by estimated relMSE x seconds; the winner gets the\n"
    "                        rest of --time, which auto needs, 4 s at least) [pt]\n"
    "  --spp N               path evaluations per pixel (samples, or bootstrap/seed paths + mutations) [16 unless --time]\n"
    "  --time S              stop after S seconds of rendering (the image so far is written)\n"
    "  --target-error E      stop when the relMSE estimated from two independent half-images (no reference) reaches E;\n"
    "                        with --time or --spp, whichever comes first; not with --hybrid [off]\n"
    "  --max-depth D         maximum number of bounces (Russian roulette ends most paths sooner) [64]\n"
    "  --rr-depth D          Russian roulette from bounce D on [3]\n"
    "  --sampler NAME        pt, bdpt: sobol (Owen-scrambled Sobol' points per pixel) or independent [sobol]\n"
    "  --mnee MODE           pt, bdpt: manifold next-event estimation, lights reached through smooth\n"
    "                        refractions (caustics under or behind glass and water; Hanika et al. 2015): on or off\n"
    "                        [pt off, bdpt on]\n"
    "  --seed K              random seed [1]\n"
    "  --device LIST         device index, comma list or 'all' (see 'mlt devices') [0]\n"
    "                        (mpirun -np N mlt render ...: N ranks render one image, rank 0 writes it; docs/mpi.md)\n"
    "  --width W --height H  image size [512 wide, camera aspect]\n"
    "  --camera NAME|INDEX   glTF camera by its or its node's name, or by its index in the file;\n"
    "                        perspective or orthographic [the first in the scene]\n"
    "  --filter NAME         pixel filter: box or gaussian (radius 1.5 px) [box]\n"
    "  --env FILE            environment light: an equirectangular map (.exr, .hdr; +Y up, the map's centre\n"
    "                        toward -Z), importance sampled [a scene with no lights: a studio sun and sky]\n"
    "  --env-color R,G,B     uniform environment of this radiance (or a tint of --env's map)\n"
    "  --env-rotate DEG      turn the environment about +Y [0]\n"
    "  --env-intensity S     scale the environment [1]\n"
    "  --features generic    build the program with every feature instead of the scene's\n"
    "  --stats FILE          write statistics as JSON\n"
    "  --quiet               no progress bar (its line: done, seconds, samples or mutations/s, ETA, pt/bdpt's estimated relMSE)\n"
    "  --threads N           CPU devices: use N of their compute units (an OpenCL sub-device) [all]\n"
    "  --reference IMG       log the error against IMG (relMSE, RMSE, MAPE, mean luminance) during the render\n"
    "  --log-every S         seconds between error-log rows [1]\n"
    "  --save-every S        write the image so far to the -o file every S seconds while rendering (written\n"
    "                        beside it and renamed over it; under MPI rank 0 writes the merged image) [off]\n"
    "  --log FILE            write the error log as CSV (seconds,samples,relmse,rmse,mape,mean_luminance,est_relmse)\n"
    "\n"
    "Markov-chain options (pssmlt, mmlt, pmc, erpt, mlt; each names the integrators it applies to):\n"
    "  --chains N            population size [pssmlt: expected mutations / 50000, at least compute units x\n"
    "                        work-group x 8 (CPU) or 16 (GPU), at most 1/4 of device memory; pmc: that least number]\n"
    "  --bootstrap N         pssmlt, mmlt: bootstrap samples for b and the chain starts [100 per chain, mmlt at\n"
    "                        least 2000 per depth; whole pixel passes]\n"
    "  --no-depth-sort       mmlt: leave the chains in resampling order instead of sorted by path depth\n"
    "  --hybrid H            mmlt: bdpt renders the paths with no delta (smooth glass, mirror) scattering in a share H\n"
    "                        of the budget, the chains the rest (caustics, what glass shows) [0: off; 0.5 for caustics]\n"
    "  --large-step P        large-step probability (pssmlt) or weight (pmc) [pssmlt 0.3 (Kelemen 2002), pmc 0.1]\n"
    "  --small-steps LIST    Gaussian small steps: standard deviations on [0,1), each a number or 1/N, or none\n"
    "                        [pssmlt 1/1024,1/128,1/16; pmc 1/1024,1/128]\n"
    "  --film-steps LIST     film steps: standard deviations in pixels of a move of the image point alone,\n"
    "                        every later number kept, or none [2,8]\n"
    "  --chain-length L      pmc, erpt, mlt: mutations per chain [pmc 256, erpt 64, mlt 256]\n"
    "  --seeds-per-chain S   pmc, erpt, mlt: seed paths per generation per chain started [pmc 256, erpt 4, mlt 16]\n"
    "  --energy-quantum E    pmc, erpt, mlt: energy per chain e_d [0: total seed energy / chains per generation]\n"
    "  --manifold MODE       mlt (and pmc's mlt chains): manifold perturbations (walks on the specular manifold,\n"
    "                        Jakob and Marschner 2012): on, for caustics seen through glass or in mirrors\n"
    "                        (E S+ D S+ L) instead of the multi-chain perturbation; all, also for caustics seen\n"
    "                        directly (E D S+ L) instead of the caustic perturbation; off [off]\n"
    "  --perturb-share P     mlt: probability of a perturbation (lens, caustic or multi-chain) for a path one can\n"
    "                        move, else a bidirectional mutation; 0: bidirectional alone, 1: perturbations alone [0.5]\n"
    "  --weight-floor W      pmc: least weight of a mutation kind [0.02]\n"
    "  --adapt-rate R        pmc: blend of new weights per generation [0: fixed weights]; erpt, mlt: the same for\n"
    "                        three lens-perturbation sizes (0: the middle one alone)\n"
    "  --jump-cap PX         pmc: image-plane jump credited at most when adapting [16]\n"
    "  --pmc-paths K         pmc: path-space chains beside the primary-sample ones: none, erpt (lens and\n"
    "                        caustic perturbations) or mlt (with bidirectional mutations and multi-chain) [none]\n"
    "  --path-weight W|auto  pmc --pmc-paths: the probability that a generation is the path chains'; auto moves\n"
    "                        it toward the family with the smaller relMSE x time [auto, from 0.5]\n"
    "Ctrl-C stops the render and still writes the image so far.\n";

// A bad command line: one line, "mlt: error: ...", exit 2, before anything is loaded.
[[noreturn]] static void usage_error(const std::string& msg) {
    std::fprintf(stderr, "mlt: error: %s (mlt --help lists the options)\n", msg.c_str());
    // Under mpirun: exit without MPI_Finalize, so the launcher ends the other
    // ranks too (they parse the same command line and stop here as well).
    std::exit(2);
}

// A number as people write it: 0.001, 1e+07, 4294967295.
static std::string num(double x) {
    char b[32];
    std::snprintf(b, sizeof b, "%.10g", x);
    return b;
}

static double parse_number(const std::string& opt, const char* v, double lo, double hi) {
    char* end = nullptr;
    double x = std::strtod(v, &end);
    if (!*v || *end || !(x >= lo && x <= hi))
        usage_error(opt + " '" + v + "': expected a number in [" + num(lo) + ", " + num(hi) + "]");
    return x;
}

static long long parse_int(const std::string& opt, const char* v, double lo, double hi) {
    char* end = nullptr;
    double x = std::strtod(v, &end);
    if (!*v || *end || !(x >= lo && x <= hi) || x != std::floor(x))
        usage_error(opt + " '" + v + "': expected a whole number in [" + num(lo) + ", " + num(hi) + "]");
    return (long long)x;
}

// Levenshtein distance, for "did you mean".
static size_t edit_distance(const std::string& a, const std::string& b) {
    std::vector<size_t> row(b.size() + 1);
    for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
    for (size_t i = 1; i <= a.size(); ++i) {
        size_t diag = row[0];
        row[0] = i;
        for (size_t j = 1; j <= b.size(); ++j) {
            size_t up = row[j];
            row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] != b[j - 1])});
            diag = up;
        }
    }
    return row[b.size()];
}

// " (did you mean X?)" for the nearest of `known` within a third of the word, or "".
static std::string nearest(const std::string& word, const std::vector<std::string>& known) {
    std::string best;
    size_t bd = std::max<size_t>(2, word.size() / 3) + 1;
    for (const auto& k : known) {
        size_t d = edit_distance(word, k);
        if (d < bd) { bd = d; best = k; }
    }
    return best.empty() ? "" : " (did you mean " + best + "?)";
}

static const std::vector<std::string> kCommands = {"render", "devices", "bench", "compare", "reference", "info"};

static int cmd_devices() {
    auto devs = list_devices();
    for (size_t i = 0; i < devs.size(); ++i) {
        const auto& d = devs[i];
        const char* kind = (d.type & CL_DEVICE_TYPE_GPU) ? "GPU" : (d.type & CL_DEVICE_TYPE_CPU) ? "CPU"
                           : (d.type & CL_DEVICE_TYPE_ACCELERATOR) ? "accelerator" : "other";
        std::printf("%zu: %s | %s | %s | %s | driver %s | %u compute units | %llu MiB%s\n", i, kind, d.name.c_str(),
                    d.platform_name.c_str(), d.version.c_str(), d.driver.c_str(), d.compute_units,
                    (unsigned long long)(d.global_mem >> 20), i == 0 ? " | default (--device 0)" : "");
    }
    return 0;
}

static int cmd_bench(int argc, char** argv) {
    BenchSettings b;
    for (int i = 2; i < argc; ++i) {
        std::string a = argv[i];
        auto next = [&]() -> const char* {
            if (i + 1 >= argc) usage_error(a + " needs a value");
            return argv[++i];
        };
        if (a == "--device") b.devices = next();
        else if (a == "--json") b.json = next();
        else if (a == "--seconds") b.seconds = parse_number(a, next(), 0.01, 1e4);
        else if (a == "--width") b.width = (int)parse_number(a, next(), 1, 16384);
        else if (a == "--height") b.height = (int)parse_number(a, next(), 1, 16384);
        else if (a == "--max-depth") b.max_depth = (int)parse_number(a, next(), 1, 1000);
        else if (a == "--rays-only") b.rays_only = true;
        else if (!a.empty() && a[0] == '-') usage_error("unknown bench option " + a);
        else b.scenes.push_back(a);
    }
    return run_bench(b);
}

// "A,B,..." as n numbers, each checked by `one`; a usage error otherwise.
template <class F>
static std::vector<double> parse_tuple(const std::string& opt, const char* v, size_t n, const std::string& what, F one) {
    std::vector<double> out;
    std::string s = v;
    for (size_t p = 0; p <= s.size();) {
        size_t q = s.find(',', p);
        if (q == std::string::npos) q = s.size();
        out.push_back(one(s.substr(p, q - p)));
        p = q + 1;
    }
    if (out.size() != n) usage_error(opt + " '" + v + "': expected " + what);
    return out;
}

static int cmd_compare(int argc, char** argv) {
    std::string var_path, diff_path;
    std::vector<std::string> files;
    std::vector<double> crop, range = {1e-3, 1.0};
    for (int i = 2; i < argc; ++i) {
        std::string a = argv[i];
        auto next = [&]() -> const char* {
            if (i + 1 >= argc) usage_error(a + " needs a value");
            return argv[++i];
        };
        if (a == "--variance") var_path = next();
        else if (a == "--diff") diff_path = next();
        else if (a == "--crop") {
            const char* v = next();
            crop = parse_tuple(a, v, 4, "X,Y,W,H (whole numbers, W and H at least 1)",
                               [&](const std::string& t) { return (double)parse_int(a, t.c_str(), 0, 1e6); });
            if (crop[2] < 1 || crop[3] < 1) usage_error(a + " '" + v + "': W and H must be at least 1");
        } else if (a == "--diff-range") {
            const char* v = next();
            range = parse_tuple(a, v, 2, "LO,HI with 0 < LO < HI",
                                [&](const std::string& t) { return parse_number(a, t.c_str(), 1e-30, 1e30); });
            if (!(range[0] < range[1])) usage_error(a + " '" + v + "': expected LO,HI with 0 < LO < HI");
        } else if (!a.empty() && a[0] == '-') usage_error("unknown compare option " + a);
        else files.push_back(a);
    }
    if (files.size() != 2) usage_error("compare needs IMAGE and REFERENCE");
    if (!diff_path.empty()) {
        if (!is_8bit_image(diff_path))
            usage_error("--diff " + diff_path + ": the error picture is an 8-bit image (.png, .jpg, .tif, .bmp)");
        try {
            check_output_folder(diff_path);
        } catch (const InputError& e) {
            usage_error(e.what());
        }
    }
    int w1, h1, w2, h2;
    bool s1 = false, s2 = false;
    auto a = read_image(files[0], &w1, &h1, &s1);
    auto b = read_image(files[1], &w2, &h2, &s2);
    // 8-bit files hold display values: compared as the linear radiance they encode, clipped where it was above 1.
    for (int k = 0; k < 2; ++k)
        if (k ? s2 : s1)
            std::printf("%s: 8-bit, decoded from sRGB to linear (values above 1 were clipped when it was written; compare "
                        ".exr files for radiance)\n",
                        files[k].c_str());
    if (w1 != w2 || h1 != h2)
        throw InputError(files[0] + " is " + std::to_string(w1) + "x" + std::to_string(h1) + " but " + files[1] + " is " +
                         std::to_string(w2) + "x" + std::to_string(h2));
    std::vector<float> v;
    if (!var_path.empty()) {
        int w3, h3;
        v = read_image(var_path, &w3, &h3);
        if (w3 != w2 || h3 != h2) throw InputError(var_path + " is not the size of the reference " + files[1]);
    }
    int w = w1, h = h1;
    if (!crop.empty()) {
        const int x = (int)crop[0], y = (int)crop[1], cw = (int)crop[2], ch = (int)crop[3];
        if (x + cw > w1 || y + ch > h1)
            usage_error("--crop " + std::to_string(x) + "," + std::to_string(y) + "," + std::to_string(cw) + "," +
                        std::to_string(ch) + ": outside the " + std::to_string(w1) + "x" + std::to_string(h1) + " images");
        a = crop_rgb(a, w1, x, y, cw, ch);
        b = crop_rgb(b, w1, x, y, cw, ch);
        if (!v.empty()) v = crop_rgb(v, w1, x, y, cw, ch);
        w = cw;
        h = ch;
        std::printf("in the %dx%d region at (%d, %d):\n", cw, ch, x, y);
    }
    ImageError e = image_error(a, b);
    std::printf("relMSE %.6g  RMSE %.6g  MAPE %.6g  mean luminance %.6g vs %.6g (%+.3f%%)\n", e.rel_mse, e.rmse, e.mape,
                e.mean_lum, e.ref_mean_lum, 100.0 * (e.mean_lum / e.ref_mean_lum - 1.0));
    if (!v.empty()) {
        // The image and the reference are independent, so E[(x - r)^2] is the
        // image's own error plus the reference's variance: subtract the latter
        // (its per-pixel estimate from `mlt reference --variance`).
        double ref = reference_rel_mse(b, v);
        std::printf("relMSE less the reference's own noise %.6g (the reference adds %.3g)\n", e.rel_mse - ref, ref);
    }
    if (!diff_path.empty()) {
        std::vector<float> err = relative_error_map(a, b);
        std::vector<float> sorted;
        for (float x : err)
            if (std::isfinite(x)) sorted.push_back(x);
        std::sort(sorted.begin(), sorted.end());
        auto q = [&](double p) { return sorted.empty() ? 0.0 : (double)sorted[(size_t)(p * (sorted.size() - 1))]; };
        const size_t above = sorted.end() - std::lower_bound(sorted.begin(), sorted.end(), (float)range[1]);
        write_error_image(diff_path, w, h, err, ErrorImageScale{range[0], range[1]});
        std::printf("%s: per-pixel relative error sqrt(mean over rgb of (x - r)^2 / (r^2 + 0.01)), log scale %s (dark "
                    "blue) to %s (yellow), a tick per power of ten on the bar below; median %.3g, 99th percentile %.3g, "
                    "%zu pixels at or above %s, %zu not finite (magenta)\n",
                    diff_path.c_str(), num(range[0]).c_str(), num(range[1]).c_str(), q(0.5), q(0.99), above,
                    num(range[1]).c_str(), err.size() - sorted.size());
    }
    return 0;
}

// Every option the help names (the words starting "--" in kUsage): what an unknown one is matched against.
static std::vector<std::string> usage_options() {
    std::vector<std::string> out;
    const std::string u = kUsage;
    for (size_t p = u.find("--"); p != std::string::npos; p = u.find("--", p + 2)) {
        size_t e = p + 2;
        while (e < u.size() && (std::isalnum((unsigned char)u[e]) || u[e] == '-')) ++e;
        std::string o = u.substr(p, e - p);
        if (o.size() > 2 && std::find(out.begin(), out.end(), o) == out.end()) out.push_back(o);
    }
    return out;
}

// Options that only some integrators read: given to another, they would be ignored silently.
static void check_applies(const RenderSettings& st, const std::vector<std::string>& given) {
    struct Scope {
        const char* option;
        std::vector<std::string> integrators;
    };
    static const std::vector<Scope> scopes = {
        {"--chains", {"pssmlt", "mmlt", "pmc"}},
        {"--bootstrap", {"pssmlt", "mmlt"}},
        {"--no-depth-sort", {"mmlt"}},
        {"--hybrid", {"mmlt"}},
        {"--large-step", {"pssmlt", "mmlt", "pmc"}},
        {"--small-steps", {"pssmlt", "mmlt", "pmc"}},
        {"--film-steps", {"pssmlt", "mmlt", "pmc"}},
        {"--chain-length", {"pmc", "erpt", "mlt"}},
        {"--seeds-per-chain", {"pmc", "erpt", "mlt"}},
        {"--energy-quantum", {"pmc", "erpt", "mlt"}},
        {"--perturb-share", {"mlt", "pmc"}},
        {"--manifold", {"mlt", "pmc"}},
        {"--mnee", {"pt", "bdpt"}},
        {"--weight-floor", {"pmc"}},
        {"--jump-cap", {"pmc"}},
        {"--adapt-rate", {"pmc", "erpt", "mlt"}},
        {"--pmc-paths", {"pmc"}},
        {"--path-weight", {"pmc"}},
    };
    for (const auto& sc : scopes) {
        if (std::find(given.begin(), given.end(), sc.option) == given.end()) continue;
        const auto& in = sc.integrators;
        if (std::find(in.begin(), in.end(), st.integrator) != in.end()) continue;
        std::string list;
        for (size_t k = 0; k < in.size(); ++k) list += (k ? (k + 1 == in.size() ? " and " : ", ") : "") + in[k];
        usage_error(std::string(sc.option) + " is " + (in[0][0] == 'm' ? "an " : "a ") + list + " option (got --integrator " +
                    st.integrator + ")");
    }
    if (st.path_weight >= 0 && st.pmc_paths == "none") usage_error("--path-weight needs --pmc-paths erpt or mlt");
    if (st.hybrid > 0 && st.target_error > 0)
        usage_error("--target-error does not apply to mmlt --hybrid (its two parts run one after the other, each its share of "
                    "--time or --spp)");
    if (!st.sampler.empty() && st.integrator != "pt" && st.integrator != "bdpt" && !(st.integrator == "mmlt" && st.hybrid > 0))
        usage_error("--sampler is a pt and bdpt option (got --integrator " + st.integrator + ")");
}

// What a bad value or name looks like from the command line alone, before the scene loads.
static void check_command_line(const RenderSettings& st, const std::vector<std::string>& given) {
    static const std::vector<std::string> integrators = {"pt", "bdpt", "pssmlt", "mmlt", "pmc", "erpt", "mlt", "auto"};
    if (std::find(integrators.begin(), integrators.end(), st.integrator) == integrators.end())
        usage_error("--integrator '" + st.integrator + "': expected pt, bdpt, pssmlt, mmlt, pmc, erpt, mlt or auto" +
                    nearest(st.integrator, integrators));
    if (st.integrator == "auto") {
        if (!(st.time_limit >= kAutoMinSeconds))
            usage_error("--integrator auto needs --time of at least 4 s (its pilots and the winner share it)");
        for (const char* o : {"--spp", "--target-error"})
            if (std::find(given.begin(), given.end(), o) != given.end())
                usage_error(std::string(o) + " does not apply to --integrator auto (it shares --time between pilots and the winner)");
    }
    check_applies(st, given);
    // Names and output paths, each checked by the code that will use them (InputError: what is wrong).
    try {
        make_filter(st.filter);
        check_display(st.display);
        if (!st.sampler.empty()) sampler_mode(st.sampler);
        check_image_format(st.output);
        if (!st.variance_out.empty()) check_image_format(st.variance_out);
        for (const std::string* f : {&st.stats_json, &st.log_csv})
            if (!f->empty()) check_output_folder(*f);
    } catch (const InputError& e) {
        usage_error(e.what());
    }
    if (!st.log_csv.empty() && st.reference.empty()) usage_error("--log needs --reference (the error is against it)");
    // The display transform shapes 8-bit outputs only: on a linear file it would be dropped unsaid.
    const bool linear = is_linear_image(st.output);
    for (const char* o : {"--tonemap", "--exposure"})
        if (linear && std::find(given.begin(), given.end(), o) != given.end())
            usage_error(std::string(o) + " applies to 8-bit outputs (.png, .jpg); " + st.output +
                        " is written as linear radiance");
    // The reference's size, from its header, against the render's (512 wide by default).
    if (!st.reference.empty()) {
        auto in = OIIO::ImageInput::open(st.reference);
        if (!in) usage_error(st.reference + ": cannot read the reference (" + OIIO::geterror() + ")");
        const int rw = in->spec().width, rh = in->spec().height;
        in->close();
        // the width is 512 unless given, or the height times the camera's aspect when only --height is
        // (then the scene's camera decides: ErrorLog checks it after loading)
        const int w = st.width > 0 ? st.width : 512;
        const bool width_known = st.width > 0 || st.height == 0;
        if ((width_known && rw != w) || (st.height > 0 && rh != st.height))
            usage_error(st.reference + ": reference is " + std::to_string(rw) + "x" + std::to_string(rh) + " but the render is " +
                        (width_known ? std::to_string(w) : std::string("")) +
                        (st.height > 0 ? (width_known ? "x" : "") + std::to_string(st.height) + (width_known ? "" : " high")
                                       : " wide") +
                        " (--width W --height H to match it)");
    }
}

// `path` made absolute (symbolic links resolved), or as it is where it does not exist.
static std::string absolute_path(const std::string& path) {
    char* p = ::realpath(path.c_str(), nullptr);
    std::string out = p ? std::string(p) : path;
    std::free(p);
    return out;
}

static RenderSettings parse_render(int argc, char** argv, int first) {
    // --from-stats S.json: the arguments S recorded, less its outputs (-o, --stats, --log, ...: the run writes
    // where this command line says, never over the files it reproduces), then the rest of this command line.
    for (int i = first; i < argc; ++i)
        if (std::string(argv[i]) == "--from-stats") {
            if (i + 1 >= argc) usage_error("--from-stats needs a value");
            std::vector<std::string> recorded, args;
            std::string hash;
            try {
                recorded = args_from_stats(argv[i + 1], &hash);
            } catch (const InputError& e) {
                usage_error(e.what());
            }
            // Left out of the recorded ones: the outputs, every option this command line sets again (later
            // wins, and a check of the recorded value must not refuse the new one), the other stop conditions
            // when this one sets one, and the display options when this output is linear.
            static const std::vector<std::string> outputs = {"-o", "--output", "--stats", "--log", "--save-every", "--variance"};
            static const std::vector<std::string> stops = {"--spp", "--time", "--target-error"};
            static const std::vector<std::string> flags = {"--quiet", "--no-depth-sort"};  // options without a value
            auto in = [](const std::vector<std::string>& v, const std::string& x) {
                return std::find(v.begin(), v.end(), x) != v.end();
            };
            std::vector<std::string> here;
            std::string out_here;
            for (int k = first; k < argc; ++k) {
                if (k == i || k == i + 1) continue;
                here.push_back(argv[k]);
                if ((here.back() == "-o" || here.back() == "--output") && k + 1 < argc) out_here = argv[k + 1];
            }
            bool stop_here = false;
            for (const auto& h : here) stop_here |= in(stops, h);
            const bool linear_here = is_linear_image(out_here);
            for (size_t k = 0; k < recorded.size(); ++k) {
                const std::string& a = recorded[k];
                const bool option = a.size() > 1 && a[0] == '-' && k > 0;
                const bool takes_value = option && !in(flags, a);
                const bool drop = option && (in(outputs, a) || in(here, a) || (stop_here && in(stops, a)) ||
                                             (linear_here && (a == "--tonemap" || a == "--exposure")));
                if (!drop) args.push_back(a);
                if (takes_value && ++k < recorded.size() && !drop) args.push_back(recorded[k]);  // its value, whatever it reads
            }
            args.insert(args.end(), here.begin(), here.end());
            std::vector<char*> av = {argv[0]};
            for (std::string& a : args) av.push_back(a.data());
            RenderSettings st = parse_render((int)av.size(), av.data(), 1);
            if (!hash.empty() && file_fnv1a64(st.scene) != hash)
                std::fprintf(stderr, "warning: %s has changed since %s recorded it (its hash differs)\n", st.scene.c_str(),
                             argv[i + 1]);
            return st;
        }
    RenderSettings st;
    std::vector<std::string> given;
    int scene_at = -1;
    for (int i = first; i < argc; ++i) {
        std::string a = argv[i];
        auto next = [&]() -> const char* {
            if (i + 1 >= argc) usage_error(a + " needs a value");
            return argv[++i];
        };
        if (!a.empty() && a[0] == '-') given.push_back(a);
        if (a == "-o" || a == "--output") st.output = next();
        else if (a == "--integrator") st.integrator = next();
        else if (a == "--hybrid") st.hybrid = parse_number(a, next(), 0, 0.99);
        else if (a == "--spp") st.spp = (int)parse_int(a, next(), 1, 1e8);
        else if (a == "--time") st.time_limit = parse_number(a, next(), 1e-3, 1e7);
        else if (a == "--target-error") st.target_error = parse_number(a, next(), 1e-9, 1e3);
        else if (a == "--max-depth") st.max_depth = (int)parse_int(a, next(), 0, 100000);
        else if (a == "--rr-depth") st.rr_depth = (int)parse_int(a, next(), 0, 100000);
        else if (a == "--sampler") st.sampler = next();
        else if (a == "--mnee") {
            std::string v = next();
            if (v != "on" && v != "off") usage_error("--mnee expects on or off (got '" + v + "')");
            st.mnee = v == "on" ? 1 : 0;
        }
        else if (a == "--seed") st.seed = (uint32_t)parse_int(a, next(), 0, 4294967295.0);
        else if (a == "--device") st.devices = next();
        else if (a == "--width") st.width = (int)parse_int(a, next(), 1, 16384);
        else if (a == "--height") st.height = (int)parse_int(a, next(), 1, 16384);
        else if (a == "--camera") st.camera = next();
        else if (a == "--filter") st.filter = next();
        else if (a == "--features") {
            st.features = next();
            if (st.features != "generic" && st.features != "scene") usage_error("--features expects generic or scene");
        } else if (a == "--stats") st.stats_json = next();
        else if (a == "--reference") st.reference = next();
        else if (a == "--log-every") st.log_every = parse_number(a, next(), 1e-3, 1e6);
        else if (a == "--save-every") st.save_every = parse_number(a, next(), 0.1, 1e7);
        else if (a == "--log") st.log_csv = next();
        else if (a == "--chains") st.chains = (int)parse_int(a, next(), 1, 1 << 26);
        else if (a == "--bootstrap") st.bootstrap = (int)parse_int(a, next(), 1, 1 << 30);
        else if (a == "--large-step") st.large_step = parse_number(a, next(), 0, 1);
        else if (a == "--small-steps") st.small_steps = next();
        else if (a == "--film-steps") st.film_steps = next();
        else if (a == "--chain-length") st.chain_length = (int)parse_int(a, next(), 1, 1 << 20);
        else if (a == "--seeds-per-chain") st.seeds_per_chain = (int)parse_int(a, next(), 1, 1 << 20);
        else if (a == "--energy-quantum") st.energy_quantum = parse_number(a, next(), 0, 1e30);
        else if (a == "--perturb-share") st.perturb_share = parse_number(a, next(), 0, 1);
        else if (a == "--manifold") {
            std::string v = next();
            if (v != "on" && v != "off" && v != "all") usage_error("--manifold expects off, on or all (got '" + v + "')");
            st.manifold = v == "all" ? 2 : (v == "on" ? 1 : 0);
        }
        else if (a == "--weight-floor") st.weight_floor = parse_number(a, next(), 0, 0.124);
        else if (a == "--adapt-rate") st.adapt_rate = parse_number(a, next(), 0, 1);
        else if (a == "--pmc-paths") {
            st.pmc_paths = next();
            if (st.pmc_paths != "none" && st.pmc_paths != "erpt" && st.pmc_paths != "mlt")
                usage_error("--pmc-paths expects none, erpt or mlt");
        } else if (a == "--path-weight") {
            std::string v = next();
            st.path_weight = v == "auto" ? -1 : parse_number(a, v.c_str(), 0, 1);
        }
        else if (a == "--jump-cap") st.jump_cap = parse_number(a, next(), 0, 1e6);
        else if (a == "--parts") st.reference_parts = (int)parse_int(a, next(), 1, 4096);
        else if (a == "--variance") st.variance_out = next();
        else if (a == "--env") st.env.file = next();
        else if (a == "--env-color") {
            std::string v = next();
            std::vector<double> c;
            size_t pos = 0;
            while (pos <= v.size()) {
                size_t e = v.find(',', pos);
                if (e == std::string::npos) e = v.size();
                c.push_back(parse_number(a, v.substr(pos, e - pos).c_str(), 0, 1e30));
                pos = e + 1;
            }
            if (c.size() != 1 && c.size() != 3) usage_error(a + " '" + v + "': expected R,G,B or one number");
            for (int k = 0; k < 3; ++k) st.env.color[k] = (float)c[c.size() == 1 ? 0 : k];
            st.env.has_color = true;
        } else if (a == "--env-rotate") st.env.rotate_deg = parse_number(a, next(), -1e6, 1e6);
        else if (a == "--env-intensity") st.env.intensity = (float)parse_number(a, next(), 0, 1e30);
        else if (a == "--exposure") st.display.exposure_ev = parse_number(a, next(), -64, 64);
        else if (a == "--tonemap") st.display.tonemap = next();
        else if (a == "--quiet") st.progress = false;
        else if (a == "--threads") st.threads = (int)parse_int(a, next(), 1, 4096);
        else if (a == "--no-depth-sort") st.depth_sort = false;
        else if (a == "-h" || a == "--help") { std::fputs(kUsage, stdout); std::exit(0); }
        else if (!a.empty() && a[0] == '-') usage_error("unknown option " + a + nearest(a, usage_options()));
        else if (st.scene.empty()) {
            st.scene = a;
            scene_at = i;
        } else usage_error("more than one scene given ('" + st.scene + "' and '" + a + "')");
    }
    if (st.scene.empty()) {
        st.scene = MLT_DEFAULT_SCENE;
        if (!std::ifstream(st.scene)) st.scene = "scenes/cornell.gltf";
    }
    // The arguments as run, for the outputs' record: the scene by its absolute path, first.
    st.args = {absolute_path(st.scene)};
    for (int i = first; i < argc; ++i) {
        if (i == scene_at) continue;
        // input files by absolute path, so that --from-stats finds them from anywhere
        const bool file_value = i > first && (std::string(argv[i - 1]) == "--reference" || std::string(argv[i - 1]) == "--env");
        st.args.push_back(file_value ? absolute_path(argv[i]) : std::string(argv[i]));
    }
    check_command_line(st, given);
    return st;
}

struct Prepared {
    Scene scene;
    FlatBvh bvh;
    std::vector<std::unique_ptr<Device>> owned;
    std::vector<Device*> devs;
};

static Prepared prepare(const RenderSettings& st) {
    // The command line was checked when parsed (check_command_line): what is left needs the scene.
    LoadOptions lo;
    lo.camera_name = st.camera;
    lo.width = st.width;
    lo.height = st.height;
    Prepared p{load_gltf(st.scene, lo), {}, {}, {}};
    light_scene(p.scene, st.env);
    // Under mpirun every rank loads the same scene: rank 0 speaks for them.
    const bool speak = Cluster::instance().rank() == 0;
    if (speak)
        for (const auto& w : p.scene.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
    p.bvh = build_bvh(p.scene);
    auto infos = list_devices();
    const std::vector<int> chosen = parse_device_list(st.devices, (int)infos.size());
    // --threads limits the CPU devices among those chosen; GPUs beside them run as they are
    bool any_cpu = false;
    for (int i : chosen) any_cpu |= (infos[i].type & CL_DEVICE_TYPE_CPU) != 0;
    for (int i : chosen) {
        const bool cpu = (infos[i].type & CL_DEVICE_TYPE_CPU) != 0;
        p.owned.push_back(std::make_unique<Device>(infos[i], cpu || !any_cpu ? st.threads : 0));
        p.devs.push_back(p.owned.back().get());
    }
    if (!speak) return p;
    std::fprintf(stderr, "%s: %zu triangles, %zu lights, %zu BVH nodes (depth %d, %.3f s), %dx%d on", st.scene.c_str(),
                 p.scene.tris.size(), p.scene.lights.size(), p.bvh.nodes.size(), p.bvh.depth, p.bvh.build_seconds,
                 p.scene.camera.width, p.scene.camera.height);
    for (auto* d : p.devs) std::fprintf(stderr, " [%s]", d->info().name.c_str());
    if (Cluster::instance().active()) std::fprintf(stderr, " x %d ranks", Cluster::instance().size());
    std::fprintf(stderr, "\n");
    return p;
}

// mlt info SCENE (issue 26 item 6): what the renderer makes of a scene, without a device: its
// triangles, materials by kind, lights by kind and power, camera, bounds, the kernel features it
// turns on and what a render would warn about. The scene's options (--camera, --env*, --width,
// --height) apply as for render.
static int cmd_info(const RenderSettings& st) {
    LoadOptions lo;
    lo.camera_name = st.camera;
    lo.width = st.width;
    lo.height = st.height;
    Scene s = load_gltf(st.scene, lo);
    light_scene(s, st.env);
    std::printf("%s\n", st.scene.c_str());
    std::printf("  triangles %zu\n", s.tris.size());
    std::printf("  bounds (%g, %g, %g) .. (%g, %g, %g), radius %g\n", s.bounds.lo[0], s.bounds.lo[1], s.bounds.lo[2],
                s.bounds.hi[0], s.bounds.hi[1], s.bounds.hi[2], s.radius());
    const Camera& c = s.camera;
    std::printf("  camera %s, %s, at (%g, %g, %g) looking along (%g, %g, %g), %dx%d\n",
                s.has_camera ? "from the file" : "the default framing", c.orthographic ? "orthographic" : "perspective",
                c.position.x, c.position.y, c.position.z, c.forward.x, c.forward.y, c.forward.z, c.width, c.height);
    std::printf("  materials %zu\n", s.materials.size());
    std::vector<int> tris_of(s.materials.size(), 0);
    for (const auto& t : s.shade)
        if (t.material >= 0 && t.material < (int)tris_of.size()) ++tris_of[t.material];
    for (size_t i = 0; i < s.materials.size(); ++i) {
        const Material& m = s.materials[i];
        std::string kind;
        const bool delta = (m.flags & MATF_DELTA) != 0;
        if (m.transmission > 0 && m.metallic < 1)
            kind = std::string((m.flags & MATF_THIN) ? "thin " : "") + (delta ? "smooth" : "rough") + " glass (ior " +
                   std::to_string(m.ior).substr(0, 4) + ", transmission " + std::to_string(m.transmission).substr(0, 4) + ")";
        else if (m.metallic >= 1)
            kind = delta ? "mirror metal" : "metal";
        else
            kind = m.metallic > 0 ? "dielectric with metal" : "dielectric";
        char buf[160];
        std::snprintf(buf, sizeof buf, ", roughness %.3g, base (%.3g, %.3g, %.3g)", m.roughness, m.base_color.x, m.base_color.y,
                      m.base_color.z);
        kind += buf;
        if (m.emission.x > 0 || m.emission.y > 0 || m.emission.z > 0) {
            std::snprintf(buf, sizeof buf, ", emits (%.3g, %.3g, %.3g)", m.emission.x, m.emission.y, m.emission.z);
            kind += buf;
        }
        std::string tex;
        if (m.base_color_tex >= 0) tex += " base";
        if (m.metal_rough_tex >= 0) tex += " metal-rough";
        if (m.emission_tex >= 0) tex += " emission";
        if (m.normal_tex >= 0) tex += " normal";
        if (!tex.empty()) kind += ", textures:" + tex;
        if (m.flags & MATF_ALPHA_MASK) kind += ", alpha mask";
        if (m.flags & MATF_ALPHA_BLEND) kind += ", alpha blend";
        std::string name = i < s.material_names.size() ? s.material_names[i] : "";
        std::printf("    %zu %s: %s; %d triangles\n", i, name.empty() ? "(unnamed)" : name.c_str(), kind.c_str(), tris_of[i]);
    }
    // lights by kind; power in watts of luminance (area: pi L A; point: 4 pi I; spot: its cone)
    const char* kinds[] = {"area", "point", "spot", "directional", "environment"};
    int count[5] = {0, 0, 0, 0, 0};
    double power[5] = {0, 0, 0, 0, 0};
    for (const Light& l : s.lights) {
        if (l.type < 0 || l.type > 4) continue;
        ++count[l.type];
        double lum = 0.2126 * l.radiance.x + 0.7152 * l.radiance.y + 0.0722 * l.radiance.z;
        if (l.type == LIGHT_AREA) power[l.type] += M_PI * lum * l.area;
        else if (l.type == LIGHT_POINT) power[l.type] += 4 * M_PI * lum;
        else if (l.type == LIGHT_SPOT) power[l.type] += 2 * M_PI * (1 - l.cos_outer) * lum;
    }
    std::printf("  lights %zu\n", s.lights.size());
    for (int k = 0; k < 5; ++k) {
        if (!count[k]) continue;
        if (k == LIGHT_AREA) std::printf("    area: %d emissive triangles, power %.4g (luminance x area x pi)\n", count[k], power[k]);
        else if (k == LIGHT_POINT || k == LIGHT_SPOT) std::printf("    %s: %d, power %.4g\n", kinds[k], count[k], power[k]);
        else std::printf("    %s: %d\n", kinds[k], count[k]);
    }
    std::string f = s.features().defines();
    std::printf("  kernel features%s\n", f.empty() ? ": none" : f.c_str());
    std::printf("  warnings %zu\n", s.warnings.size());
    for (const auto& w : s.warnings) std::printf("    %s\n", w.c_str());
    return 0;
}

static int cmd_reference(RenderSettings st) {
    // A reference is made of independent samples: the path tracer, or the
    // bidirectional one where pt cannot find the light (caustics seen through glass).
    if (st.integrator != "pt" && st.integrator != "bdpt")
        throw InputError("reference: --integrator '" + st.integrator + "': expected pt or bdpt (independent samples)");
    if (st.time_limit <= 0 && st.spp <= 0) st.time_limit = 600;
    const int parts = st.reference_parts;
    Prepared p = prepare(st);
    if (!st.variance_out.empty()) check_image_format(st.variance_out);
    install_interrupt_handler();
    std::vector<std::vector<float>> part;
    RenderStats total;
    for (int h = 0; h < parts && !interrupt_flag().load(); ++h) {
        RenderSettings hs = st;
        hs.seed = st.seed * (uint32_t)parts + (uint32_t)h;
        if (hs.time_limit > 0) hs.time_limit = st.time_limit / parts;
        if (hs.spp > 0) hs.spp = std::max(1, st.spp / parts);
        Film film(p.scene.camera.width, p.scene.camera.height);
        RenderContext ctx{p.scene, p.bvh, hs, p.devs, st.progress ? ProgressFn(print_progress) : ProgressFn()};
        RenderStats rs = render(ctx, film);
        if (st.progress && isatty(fileno(stderr))) std::fprintf(stderr, "\n");
        if (!rs.error.empty()) throw InputError(rs.error);
        if (rs.samples == 0) break;
        part.push_back(film.image());
        total.samples += rs.samples;
        total.rays += rs.rays;
        total.seconds += rs.seconds;
    }
    if (part.empty()) throw InputError("reference: stopped before any sample was rendered");
    // The mean of the parts, and (two or more parts) the variance of that mean
    // per pixel and channel: the parts are independent renders of equal size.
    size_t m = part.size();
    std::vector<float> img(part[0].size(), 0.0f), var(part[0].size(), 0.0f);
    for (size_t i = 0; i < img.size(); ++i) {
        double mean = 0, ss = 0;
        for (const auto& q : part) mean += q[i];
        mean /= m;
        for (const auto& q : part) ss += (q[i] - mean) * (q[i] - mean);
        img[i] = (float)mean;
        var[i] = m > 1 ? (float)(ss / (m - 1) / m) : 0.0f;
    }
    write_image(st.output, p.scene.camera.width, p.scene.camera.height, img, st.display);
    std::printf("reference %s: %.1f s, %llu samples in %zu parts\n", st.output.c_str(), total.seconds, total.samples, m);
    if (m > 1) {
        std::printf("estimated remaining relMSE of the reference: %.3g (from the variance between its %zu parts)\n",
                    reference_rel_mse(img, var), m);
        if (!st.variance_out.empty()) {
            write_image(st.variance_out, p.scene.camera.width, p.scene.camera.height, var);
            std::printf("variance of the reference per pixel and channel: %s\n", st.variance_out.c_str());
        }
    }
    return 0;
}

static int cmd_render(RenderSettings st) {
    // Under mpirun every rank renders its share (its seed, its part of
    // --spp) and rank 0 writes the merged image (host/dist/cluster.h).
    Cluster& cluster = Cluster::instance();
    const RenderSettings asked = st;  // the outputs record the command line's settings, not this rank's share
    if (cluster.active() && st.target_error > 0)
        usage_error("--target-error needs one process: under MPI each rank holds part of the image (no estimate)");
    if (cluster.active() && st.integrator == "auto")
        usage_error("--integrator auto needs one process: under MPI each rank holds part of the image (no estimate to rank by)");
    cluster.split(st);
    Prepared p = prepare(st);
    const Scene& scene = p.scene;
    std::vector<Device*>& devs = p.devs;
    const FlatBvh& bvh = p.bvh;
    install_interrupt_handler();
    Film film(scene.camera.width, scene.camera.height);
    RenderContext ctx{scene, bvh, st, devs, st.progress ? ProgressFn(print_progress) : ProgressFn()};
    std::unique_ptr<ErrorLog> log;
    const bool logging = !st.reference.empty();
    if (logging) {
        if (cluster.rank() == 0)
            log = std::make_unique<ErrorLog>(st.reference, scene.camera.width, scene.camera.height, st.log_every,
                                             st.log_csv);
    } else if (!st.log_csv.empty()) {
        throw InputError("--log needs --reference");
    }
    std::unique_ptr<ImageSaver> saver;
    if (st.save_every > 0 && cluster.rank() == 0)
        saver = std::make_unique<ImageSaver>(st.output, scene.camera.width, scene.camera.height, st.display, st.save_every);
    if (cluster.active()) {
        ctx.peers = &cluster;
        cluster.begin(logging, log.get(), st.log_every, st.time_limit, (size_t)scene.camera.width * scene.camera.height * 3,
                      saver.get(), st.save_every);
    } else {
        ctx.log = log.get();
        ctx.saver = saver.get();
    }
    RenderStats rs = render(ctx, film);
    if (st.progress && isatty(fileno(stderr))) std::fprintf(stderr, "\n");
    std::vector<float> img = film.image();
    cluster.finish(rs, img);
    if (cluster.rank() != 0) return 0;
    if (log)
        std::printf("error log (seconds,samples,relmse,rmse,mape,mean_luminance,est_relmse): %s  [logging took %.3f s]\n",
                    log->last_line().c_str(), log->seconds_spent());
    bool have_image = rs.samples > 0 || rs.uniform_samples > 0;
    if (have_image) {
        // One behaviour for every integrator where no light reaches the view:
        // the black image, exit 0, and a warning.
        bool black = std::all_of(img.begin(), img.end(), [](float v) { return v == 0.0f; });
        if (rs.warning.empty() && black && rs.error.empty())
            rs.warning = rs.integrator + ": no path carried light to the camera: the image is black (no light reaches the view)";
        if (!rs.warning.empty()) std::fprintf(stderr, "warning: %s\n", rs.warning.c_str());
        Metadata record = run_record(asked, rs, film.width, film.height, MLT_VERSION);
        record.push_back({"mlt:ranks", std::to_string(cluster.size())});
        write_image(st.output, film.width, film.height, img, st.display, record);
        std::fprintf(stderr, "wrote %s%s\n", st.output.c_str(), rs.error.empty() ? "" : " (partial)");
    }
    std::printf("%s\n%s", rs.summary().c_str(), rs.extra_text.c_str());
    if (saver) std::printf("saved the image so far: %d writes (--save-every %g)\n", saver->saves(), st.save_every);
    if (!st.stats_json.empty()) {
        std::ofstream f(st.stats_json);
        if (!f) throw InputError(st.stats_json + ": cannot write statistics");
        Metadata record = run_record(asked, rs, film.width, film.height, MLT_VERSION);
        record.push_back({"mlt:ranks", std::to_string(cluster.size())});
        f << with_run_record(rs.json(), record, st.args);
    }
    if (!rs.error.empty()) {
        std::fprintf(stderr, "mlt: error: %s\n", rs.error.c_str());
        return 1;
    }
    if (!have_image) {
        std::fprintf(stderr, "mlt: error: stopped before any sample was rendered; no image written\n");
        return 1;
    }
    return 0;
}

static int run(int argc, char** argv) {
    // Under mpirun a failure on one rank reaches every rank (Cluster::fail);
    // rank 0 prints it, naming the rank.
    auto report = [](const char* kind, const char* what) {
        std::string msg = Cluster::instance().fail(what);
        if (!msg.empty()) std::fprintf(stderr, "mlt: %s: %s\n", kind, msg.c_str());
    };
    try {
        std::string cmd = argc > 1 ? argv[1] : "render";
        // Under mpirun only `render` is shared; the other commands run on rank 0 alone.
        const bool other = cmd == "devices" || cmd == "compare" || cmd == "bench" || cmd == "reference" || cmd == "info" ||
                           cmd == "-h" || cmd == "--version" || cmd == "--help";
        if (other && Cluster::instance().rank() != 0) return 0;
        if (cmd == "devices") return cmd_devices();
        if (cmd == "compare") return cmd_compare(argc, argv);
        if (cmd == "bench") return cmd_bench(argc, argv);
        if (cmd == "reference") return cmd_reference(parse_render(argc, argv, 2));
        if (cmd == "info") return cmd_info(parse_render(argc, argv, 2));
        if (cmd == "-h" || cmd == "--help") { std::fputs(kUsage, stdout); return 0; }
        if (cmd == "--version") { std::printf("mlt %s\n", MLT_VERSION); return 0; }
        if (cmd == "render") return cmd_render(parse_render(argc, argv, 2));
        // A word that is no file and has no extension or folder is a mistyped command, not a scene.
        if (!cmd.empty() && cmd[0] != '-' && cmd.find_first_of("./") == std::string::npos && ::access(cmd.c_str(), F_OK) != 0)
            usage_error("unknown command '" + cmd + "'" + nearest(cmd, kCommands));
        return cmd_render(parse_render(argc, argv, 1));
    } catch (const InputError& e) {
        report("error", e.what());
    } catch (const DeviceError& e) {
        report("device error", e.what());
    } catch (const std::bad_alloc&) {
        report("error", "out of host memory (the scene or image is too large)");
    } catch (const std::exception& e) {
        report("error", e.what());
    }
    return 1;
}

int main(int argc, char** argv) {
    Cluster::instance().init(&argc, &argv);
    int rc = run(argc, argv);
    Cluster::instance().finalize();
    return rc;
}
