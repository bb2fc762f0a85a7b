// The mlt executable: exit codes, one-line errors, image output, time limit and
// Ctrl-C. Runs the built binary as a child process with the test caches.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <cstdlib>
#include <fstream>
#include <initializer_list>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <OpenImageIO/imageio.h>
#include <nlohmann/json.hpp>

#include "common.h"
#include "film.h"
#include "provenance.h"

extern char** environ;

namespace {

using Clock = std::chrono::steady_clock;

const std::string kMlt = std::string(MLT_BINARY_DIR) + "/mlt";
const std::string kCacheEnv[2] = {std::string("MLT_CACHE_DIR=") + MLT_BINARY_DIR + "/cl-cache",
                                  std::string("POCL_CACHE_DIR=") + MLT_BINARY_DIR + "/pocl-cache"};

std::string quote(const std::string& s) {
    std::string r = "'";
    for (char c : s) r += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return r + "'";
}

std::string read_all(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
}

std::vector<std::string> lines(const std::string& s) {
    std::vector<std::string> r;
    std::string cur;
    for (char c : s) {
        if (c == '\n') { r.push_back(cur); cur.clear(); }
        else cur += c;
    }
    if (!cur.empty()) r.push_back(cur);
    return r;
}

bool exists(const std::string& path) { return std::ifstream(path).good(); }

struct Result {
    int rc = -1;          // exit status, or 128 + signal
    std::string out, err;
    double seconds = 0;
};

int decode_status(int st) {
    if (st == -1) return -1;
    if (WIFEXITED(st)) return WEXITSTATUS(st);
    if (WIFSIGNALED(st)) return 128 + WTERMSIG(st);
    return -1;
}

// Runs `mlt ARGS` through the shell with stdout/stderr captured in tmp files named after `tag`;
// killed after `limit_s` (rc 124/137) so a run that ignores its stop condition fails instead of hanging.
Result run_mlt(const std::string& tag, const std::string& args, int limit_s = 60) {
    mlt_test::ensure_tmp_dir();
    std::string out = mlt_test::tmp_path("cli_" + tag + ".stdout"), err = mlt_test::tmp_path("cli_" + tag + ".stderr");
    std::string cmd = "timeout -k 5 " + std::to_string(limit_s) + " env " + quote(kCacheEnv[0]) + " " + quote(kCacheEnv[1]) + " " + quote(kMlt) + " " + args + " >" +
                      quote(out) + " 2>" + quote(err);
    Result r;
    auto t0 = Clock::now();
    r.rc = decode_status(std::system(cmd.c_str()));
    r.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    r.out = read_all(out);
    r.err = read_all(err);
    return r;
}

std::string cornell() { return quote(mlt_test::scene_path("cornell.gltf")); }

std::string fresh_output(const std::string& name) {
    mlt_test::ensure_tmp_dir();
    std::string p = mlt_test::tmp_path(name);
    std::remove(p.c_str());
    return p;
}

// stderr is exactly one line, "mlt: error: ..." naming every `parts` string.
void expect_one_line_error(const Result& r, std::initializer_list<std::string> parts) {
    EXPECT_NE(r.rc, 0);
    EXPECT_LT(r.rc, 128) << "killed by a signal";
    auto ls = lines(r.err);
    ASSERT_EQ(ls.size(), 1u) << "stderr:\n" << r.err;
    EXPECT_EQ(ls[0].rfind("mlt: error: ", 0), 0u) << ls[0];
    for (const auto& p : parts) EXPECT_NE(ls[0].find(p), std::string::npos) << "'" << p << "' not in: " << ls[0];
}

void expect_png(const std::string& path, int w, int h) {
    ASSERT_TRUE(exists(path)) << path;
    int iw = 0, ih = 0;
    std::vector<float> img = mlt::read_image(path, &iw, &ih);
    EXPECT_EQ(iw, w);
    EXPECT_EQ(ih, h);
    ASSERT_EQ(img.size(), (size_t)3 * w * h);
    EXPECT_TRUE(mlt_test::all_finite(img));
    EXPECT_GT(mlt_test::mean_luminance(img), 0.0) << "the Cornell box rendered black";
}

}  // namespace

TEST(Cli, MissingSceneIsOneLineError) {
    std::string scene = mlt_test::tmp_path("missing.gltf");
    std::remove(scene.c_str());
    std::string png = fresh_output("cli_missing.png");
    Result r = run_mlt("missing", "render " + quote(scene) + " -o " + quote(png) + " --quiet");
    EXPECT_EQ(r.rc, 1);
    expect_one_line_error(r, {scene, "cannot open"});
    EXPECT_FALSE(exists(png));
}

TEST(Cli, MalformedSceneIsOneLineError) {
    mlt_test::ensure_tmp_dir();
    std::string scene = mlt_test::tmp_path("cli_malformed.gltf");
    std::ofstream(scene) << "{\"asset\":{\"version\":\"2.0\"},\n\"nodes\":[{\"mesh\":0,]\n";
    std::string png = fresh_output("cli_malformed.png");
    Result r = run_mlt("malformed", "render " + quote(scene) + " -o " + quote(png) + " --quiet");
    EXPECT_EQ(r.rc, 1);
    expect_one_line_error(r, {scene, "not a valid glTF"});
    EXPECT_FALSE(exists(png));
}

TEST(Cli, UnknownOptionExits2) {
    Result r = run_mlt("unknown", "render " + cornell() + " --no-such-option");
    EXPECT_EQ(r.rc, 2);
    EXPECT_NE(r.err.find("unknown option --no-such-option"), std::string::npos) << r.err;
    Result v = run_mlt("badvalue", "render " + cornell() + " --spp lots");
    EXPECT_EQ(v.rc, 2);
    EXPECT_NE(v.err.find("--spp"), std::string::npos) << v.err;
}

// Every kind of bad command line, one row each: exit 2, exactly one line
// "mlt: error: ..." naming what is wrong (and, for a near miss, the nearest
// known word), before the scene is loaded (the loader's summary line, which
// names the triangles, is absent) and with no image written. A scene that
// cannot be read is not here: that is bad input, exit 1 (the tests above).
TEST(Cli, EveryBadCommandLineIsOneLineAndExit2) {
    std::string out = fresh_output("cli_table.png");
    const std::string base = "render " + cornell() + " --width 8 --height 8 --spp 1 --quiet -o " + quote(out) + " ";
    struct Row {
        std::string args;
        std::vector<std::string> names;
    };
    const std::vector<Row> rows = {
        // unknown words, with the nearest known one
        {"compre a.exr b.exr", {"unknown command 'compre'", "compare"}},
        {"devcies", {"unknown command 'devcies'", "devices"}},
        {base + "--spp-per-pixel 4", {"unknown option --spp-per-pixel"}},
        {base + "--small-step 2", {"--small-step", "--small-steps"}},
        {base + "--integrator ptt", {"--integrator 'ptt'", "did you mean pt"}},
        // missing values
        {base + "--spp", {"--spp needs a value"}},
        {base + "--integrator", {"--integrator needs a value"}},
        // numbers: not numbers, out of range (printed as people write them), fractions of whole ones
        {base + "--time abc", {"--time 'abc'", "[0.001, 10000000]"}},
        {base + "--time 0", {"--time '0'"}},
        {base + "--spp 1.5", {"--spp '1.5'", "whole number"}},
        {base + "--seed -1", {"--seed '-1'", "[0, 4294967295]"}},
        {base + "--width 0", {"--width '0'", "[1, 16384]"}},
        {base + "--max-depth 2.5", {"--max-depth '2.5'", "whole number"}},
        {base + "--large-step 1.5 --integrator pssmlt", {"--large-step '1.5'", "[0, 1]"}},
        {base + "--env-color 1,2", {"--env-color", "R,G,B"}},
        // names
        {base + "--filter boxx", {"--filter 'boxx'", "box or gaussian"}},
        {base + "--tonemap foo", {"--tonemap 'foo'"}},
        {base + "--tonemap aces -o " + quote(fresh_output("cli_table.exr")), {"--tonemap", "8-bit", "linear"}},
        {base + "--exposure 1 -o " + quote(fresh_output("cli_table.hdr")), {"--exposure", "8-bit"}},
        {base + "--reference " + quote(std::string(MLT_SOURCE_DIR) + "/docs/results/refs/cornell.exr"),
         {"cornell.exr", "256x256", "8x8"}},
        {base + "--sampler halton", {"--sampler", "halton"}},
        {base + "--features all", {"--features"}},
        {base + "--integrator pmc --pmc-paths bdpt", {"--pmc-paths"}},
        // options the chosen integrator does not read
        {base + "--integrator pt --small-steps 2,abc", {"--small-steps", "pt"}},
        {base + "--integrator pt --chains 64", {"--chains", "pt"}},
        {base + "--integrator mlt --bootstrap 100", {"--bootstrap", "mlt"}},
        {base + "--integrator pssmlt --chain-length 8", {"--chain-length", "pssmlt"}},
        {base + "--integrator erpt --perturb-share 0.5", {"--perturb-share", "erpt"}},
        {base + "--integrator bdpt --manifold on", {"--manifold", "bdpt"}},
        {base + "--integrator mlt --manifold yes", {"--manifold", "yes"}},
        {base + "--integrator mlt --mnee on", {"--mnee", "mlt"}},
        {base + "--mnee yes", {"--mnee", "yes"}},
        {base + "--save-every 0.01", {"--save-every", "0.01"}},
        {base + "--integrator bdpt --hybrid 0.5", {"--hybrid", "bdpt"}},
        {base + "--integrator pssmlt --sampler sobol", {"--sampler", "pssmlt"}},
        {base + "--integrator mmlt --weight-floor 0.1", {"--weight-floor", "mmlt"}},
        {base + "--integrator pmc --path-weight 0.5", {"--path-weight", "--pmc-paths"}},
        // outputs that cannot be written, and a log without its reference
        {base + "-o " + quote(mlt_test::tmp_path("no/such/dir/x.png")), {"no/such/dir", "folder"}},
        {base + "-o " + quote(mlt_test::tmp_path("cli_table.xyz")), {".xyz", "unknown image format"}},
        {base + "--stats /no/such/dir/s.json", {"/no/such/dir/s.json", "folder"}},
        {base + "--log x.csv", {"--log", "--reference"}},
        {"render " + cornell() + " a.gltf", {"more than one scene"}},
        {"compare onlyone.exr", {"compare needs IMAGE and REFERENCE"}},
        {"bench --seconds forever", {"--seconds 'forever'"}},
    };
    for (const Row& row : rows) {
        SCOPED_TRACE(row.args);
        Result r = run_mlt("table", row.args);
        EXPECT_EQ(r.rc, 2) << r.err;
        expect_one_line_error(r, {});
        for (const auto& n : row.names) EXPECT_NE(r.err.find(n), std::string::npos) << "'" << n << "' not in: " << r.err;
        EXPECT_EQ(r.err.find("triangles"), std::string::npos) << "failed only after loading";
        EXPECT_FALSE(exists(out));
    }
}

TEST(Cli, VersionNamesTheBuild) {
    Result r = run_mlt("version", "--version");
    EXPECT_EQ(r.rc, 0) << r.err;
    EXPECT_EQ(r.out.rfind("mlt ", 0), 0u) << r.out;
    EXPECT_GT(r.out.size(), 5u) << r.out;
}

TEST(Cli, BogusIntegratorFails) {
    std::string png = fresh_output("cli_bogus.png");
    Result r = run_mlt("bogus", "render " + cornell() + " --integrator bogus -o " + quote(png) + " --quiet");
    EXPECT_NE(r.rc, 0);
    EXPECT_LT(r.rc, 128) << "killed by a signal";
    EXPECT_EQ(r.err.rfind("mlt: ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find("'bogus'"), std::string::npos) << r.err;
    EXPECT_FALSE(exists(png));
}

TEST(Cli, DevicesListsAtLeastOne) {
    Result r = run_mlt("devices", "devices");
    EXPECT_EQ(r.rc, 0) << r.err;
    auto ls = lines(r.out);
    ASSERT_GE(ls.size(), 1u);
    EXPECT_EQ(ls[0].rfind("0: ", 0), 0u) << ls[0];
    EXPECT_NE(ls[0].find("default (--device 0)"), std::string::npos) << ls[0];
    for (const auto& l : ls)
        EXPECT_TRUE(l.find(": CPU | ") != std::string::npos || l.find(": GPU | ") != std::string::npos ||
                    l.find(": accelerator | ") != std::string::npos || l.find(": other | ") != std::string::npos)
            << "the kind first: " << l;
}

// --threads N: the CPU device as an OpenCL sub-device of N compute units
// (PoCL's pthread device here; the scene line names the partition); more
// than the device has is one line naming its count; 0 is a usage error.
TEST(Cli, ThreadsLimitsTheCpuDevice) {
    Result d = run_mlt("threads_devices", "devices");
    unsigned units = 0;
    const size_t at = d.out.find(" compute units");
    ASSERT_NE(at, std::string::npos) << d.out;
    units = (unsigned)std::atoi(d.out.c_str() + d.out.rfind("| ", at) + 2);
    ASSERT_GE(units, 1u) << d.out;
    if (d.out.find("0: CPU") != 0) GTEST_SKIP() << "device 0 is not a CPU: " << d.out;
    std::string png = fresh_output("cli_threads.png");
    Result r = run_mlt("threads", "render " + cornell() + " --width 16 --height 16 --spp 2 --threads 1 -o " + quote(png) + " --quiet");
    ASSERT_EQ(r.rc, 0) << r.err;
    expect_png(png, 16, 16);
    if (units > 1)
        EXPECT_NE(r.err.find("(1 of " + std::to_string(units) + " compute units)"), std::string::npos) << r.err;
    Result over = run_mlt("threads_over", "render " + cornell() + " --width 16 --height 16 --spp 2 --threads " +
                                              std::to_string(units + 1) + " -o " + quote(png) + " --quiet");
    expect_one_line_error(over, {"--threads", std::to_string(units) + " compute units"});
    EXPECT_EQ(run_mlt("threads_zero", "render " + cornell() + " --threads 0 -o " + quote(png)).rc, 2);
}

TEST(Cli, RenderWritesPng) {
    std::string png = fresh_output("cli_render.png");
    Result r = run_mlt("render", "render " + cornell() + " --width 32 --height 32 --spp 2 -o " + quote(png) + " --quiet");
    ASSERT_EQ(r.rc, 0) << r.err;
    expect_png(png, 32, 32);
    EXPECT_NE(r.out.find("pt: "), std::string::npos) << "summary on stdout: " << r.out;
    EXPECT_EQ(r.err.find("error"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
}

TEST(Cli, TimeLimitStopsAndWrites) {
    std::string png = fresh_output("cli_time.png");
    // 1e8 spp would take hours; --time 1 must stop it.
    Result r = run_mlt("time", "render " + cornell() + " --width 32 --height 32 --spp 100000000 --time 1 -o " + quote(png) + " --quiet", 30);
    ASSERT_EQ(r.rc, 0) << r.err;
    EXPECT_LT(r.seconds, 20.0) << "--time 1 was not honoured";
    expect_png(png, 32, 32);
}

// Runs `mlt render SCENE --width 32 --height 32 --spp 1e7 --quiet -o OUT
// extra...`, sends SIGINT about 2 s into the render, and checks it stops
// within 10 s, exits 0, says "interrupted" and writes OUT.
void sigint_render(const std::string& tag, const std::string& scene, const std::string& out_img,
                   const std::vector<std::string>& extra, const std::vector<std::string>& stop = {"--spp", "10000000"}) {
    std::string out = mlt_test::tmp_path("cli_sigint_" + tag + ".stdout"), err = mlt_test::tmp_path("cli_sigint_" + tag + ".stderr");
    // Everything the child needs is prepared before fork (no allocation after it).
    std::vector<std::string> args = {kMlt, "render", scene, "--width", "32", "--height", "32", "-o", out_img, "--quiet"};
    args.insert(args.end(), stop.begin(), stop.end());
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(&a[0]);
    argv.push_back(nullptr);
    std::vector<std::string> env_store;
    for (char** e = environ; *e; ++e) {
        std::string v = *e;
        if (v.rfind("MLT_CACHE_DIR=", 0) != 0 && v.rfind("POCL_CACHE_DIR=", 0) != 0) env_store.push_back(v);
    }
    env_store.push_back(kCacheEnv[0]);
    env_store.push_back(kCacheEnv[1]);
    std::vector<char*> envp;
    for (auto& e : env_store) envp.push_back(&e[0]);
    envp.push_back(nullptr);
    int fo = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    int fe = open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ASSERT_GE(fo, 0);
    ASSERT_GE(fe, 0);
    pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        dup2(fo, 1);
        dup2(fe, 2);
        execve(kMlt.c_str(), argv.data(), envp.data());
        _exit(127);
    }
    close(fo);
    close(fe);

    auto wait_for = [&](double secs, int* status) {
        auto t0 = Clock::now();
        while (std::chrono::duration<double>(Clock::now() - t0).count() < secs) {
            if (waitpid(pid, status, WNOHANG) == pid) return true;
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
        }
        return false;
    };
    // Wait for the scene line (printed just before rendering starts), then let it render ~2 s.
    int status = 0;
    bool exited = false;
    auto t0 = Clock::now();
    while (read_all(err).find(" triangles, ") == std::string::npos && !exited &&
           std::chrono::duration<double>(Clock::now() - t0).count() < 20.0)
        exited = wait_for(0.05, &status);
    ASSERT_FALSE(exited) << tag << ": mlt exited before rendering: " << read_all(err);
    exited = wait_for(2.0, &status);
    ASSERT_FALSE(exited) << tag << ": mlt finished before the signal (rc " << decode_status(status) << ")";
    ASSERT_EQ(kill(pid, SIGINT), 0);
    auto t1 = Clock::now();
    exited = wait_for(15.0, &status);
    if (!exited) {
        kill(pid, SIGKILL);
        waitpid(pid, &status, 0);
        FAIL() << tag << ": mlt did not stop within 15 s of SIGINT";
    }
    double stop_s = std::chrono::duration<double>(Clock::now() - t1).count();
    EXPECT_EQ(decode_status(status), 0) << read_all(err);
    EXPECT_LT(stop_s, 10.0) << tag;
    EXPECT_NE(read_all(out).find("interrupted"), std::string::npos) << tag << " summary: " << read_all(out);
    EXPECT_NE(read_all(err).find("wrote "), std::string::npos) << read_all(err);
}

TEST(Cli, SigintStopsAndWritesImage) {
    // Warm the program cache first so the signal lands while rendering, not while compiling.
    std::string warm = fresh_output("cli_sigint_warm.png");
    ASSERT_EQ(run_mlt("sigint_warm", "render " + cornell() + " --width 32 --height 32 --spp 1 -o " + quote(warm) + " --quiet").rc, 0);
    std::string png = fresh_output("cli_sigint.png");
    sigint_render("cornell", mlt_test::scene_path("cornell.gltf"), png, {});
    expect_png(png, 32, 32);
}

// Every integrator interrupted about 2 s into a furnace render (albedo 0.5,
// emission 1: every pixel 2) stops, writes its image so far, and that image
// is the furnace value: its mean within 3% (a few hundred samples per pixel
// at least: pt's mean is within 0.2%, a chain generation cut short leaves
// the chains' deposits unbiased but noisier); auto, interrupted in its pilots,
// writes its best pilot's image.
TEST(Cli, SigintImageIsTheFurnaceValueForEveryIntegrator) {
    std::string scene = mlt_test::furnace_scene(0.5, 1.0);
    // auto last: its candidates' programs are warm by then, and it takes --time, not --spp (the signal
    // lands in its pilots, whose best image so far is written)
    for (const char* integ : {"pt", "bdpt", "pssmlt", "mmlt", "pmc", "erpt", "mlt", "auto"}) {
        const bool pilots = std::string(integ) == "auto";
        std::string warm = fresh_output(std::string("cli_sigint_warm_") + integ + ".exr");
        if (!pilots)
            ASSERT_EQ(run_mlt(std::string("sigint_warm_") + integ, "render " + quote(scene) + " --width 32 --height 32 --spp 1 "
                              "--integrator " + integ + " -o " + quote(warm) + " --quiet").rc, 0) << integ;
        std::string exr = fresh_output(std::string("cli_sigint_") + integ + ".exr");
        if (pilots) sigint_render(integ, scene, exr, {"--integrator", integ}, {"--time", "60"});
        else sigint_render(integ, scene, exr, {"--integrator", integ});
        int w = 0, h = 0;
        std::vector<float> px = mlt::read_image(exr, &w, &h);
        ASSERT_EQ(px.size(), 32u * 32u * 3u) << integ;
        double mean = 0;
        for (float v : px) mean += v / px.size();
        std::printf("[%s] interrupted furnace image mean %.4f (answer 2)\n", integ, mean);
        EXPECT_NEAR(mean, 2.0, 0.06) << integ;
    }
}

TEST(Cli, UnknownOutputExtensionIsOneLineError) {
    std::string xyz = fresh_output("cli_out.xyz");
    Result r = run_mlt("xyz", "render " + cornell() + " --width 8 --height 8 --spp 1 -o " + quote(xyz) + " --quiet");
    EXPECT_EQ(r.rc, 2);
    // exactly one error line, naming the file and the format
    int errors = 0;
    for (const auto& l : lines(r.err)) {
        if (l.rfind("mlt: error: ", 0) != 0) continue;
        ++errors;
        EXPECT_NE(l.find(xyz), std::string::npos) << l;
        EXPECT_NE(l.find(".xyz"), std::string::npos) << l;
        EXPECT_NE(l.find("unknown image format"), std::string::npos) << l;
    }
    EXPECT_EQ(errors, 1) << r.err;
    EXPECT_FALSE(exists(xyz));
}

// A bad output is found before the scene is loaded (the summary line, printed
// after loading, is absent), so no render is lost at the end.
TEST(Cli, BadOutputFailsBeforeLoading) {
    mlt_test::ensure_tmp_dir();
    std::ofstream(mlt_test::tmp_path("cli_plain_file")) << "x";
    for (const std::string& out : {mlt_test::tmp_path("no/such/dir/x.png"), mlt_test::tmp_path("cli_plain_file/x.exr")}) {
        Result r = run_mlt("badout", "render " + cornell() + " --width 8 --height 8 --spp 1 -o " + quote(out) + " --quiet");
        EXPECT_EQ(r.rc, 2) << r.err;
        expect_one_line_error(r, {out, "folder"});
        EXPECT_EQ(r.err.find("triangles"), std::string::npos) << "failed only after loading:\n" << r.err;
    }
}

// pmc's path-chain options: refused with one line for another integrator,
// without --pmc-paths, or with an unknown family (usage errors, exit 2).
TEST(Cli, PmcPathOptionsAreChecked) {
    std::string out = quote(fresh_output("cli_pmcpaths.png"));
    Result r = run_mlt("pmcpaths_pt", "render " + cornell() + " --integrator pt --pmc-paths erpt -o " + out + " --quiet");
    EXPECT_EQ(r.rc, 2);
    expect_one_line_error(r, {"--pmc-paths", "pt"});
    Result w = run_mlt("pathweight", "render " + cornell() + " --integrator pmc --path-weight 0.5 -o " + out + " --quiet");
    EXPECT_EQ(w.rc, 2);
    expect_one_line_error(w, {"--path-weight", "--pmc-paths"});
    Result b = run_mlt("pmcpaths_bad", "render " + cornell() + " --integrator pmc --pmc-paths bogus -o " + out);
    EXPECT_EQ(b.rc, 2);
    EXPECT_NE(b.err.find("--pmc-paths"), std::string::npos) << b.err;
}

// --sampler: a name it knows, and only where it applies (pt, bdpt, mmlt --hybrid's bdpt part).
TEST(Cli, SamplerOptionIsChecked) {
    std::string out = quote(fresh_output("cli_sampler.png"));
    Result r = run_mlt("sampler_bad", "render " + cornell() + " --sampler halton -o " + out + " --quiet");
    EXPECT_EQ(r.rc, 2);
    expect_one_line_error(r, {"--sampler", "halton", "sobol", "independent"});
    Result c = run_mlt("sampler_chains", "render " + cornell() + " --integrator pssmlt --sampler sobol -o " + out + " --quiet");
    EXPECT_EQ(c.rc, 2);
    expect_one_line_error(c, {"--sampler", "pssmlt"});
    Result ok = run_mlt("sampler_ok", "render " + cornell() + " --width 16 --height 16 --spp 2 --sampler independent -o " + out +
                                          " --quiet");
    EXPECT_EQ(ok.rc, 0) << ok.err;
}

TEST(Cli, FolderAsSceneIsOneLineError) {
    mlt_test::ensure_tmp_dir();
    std::string dir = mlt_test::tmp_path("");
    Result r = run_mlt("folder", "render " + quote(dir) + " -o " + quote(fresh_output("cli_folder.png")) + " --quiet");
    EXPECT_EQ(r.rc, 1);
    expect_one_line_error(r, {dir, "folder"});
}

// --mnee: on by default for bdpt, off for pt (docs/manifold.md has the figures), either way on request;
// the summary line and --stats report the connections only when it runs.
TEST(Cli, MneeDefaultsByIntegrator) {
    std::string scene = quote(mlt_test::scene_path("pool.gltf")), out = quote(fresh_output("cli_mnee.png"));
    struct Case {
        const char* args;
        bool runs;
    };
    for (const Case& c : {Case{"--integrator bdpt", true}, Case{"--integrator bdpt --mnee off", false},
                          Case{"--integrator pt", false}, Case{"--integrator pt --mnee on", true}}) {
        std::string stats = fresh_output("cli_mnee.json");
        Result r = run_mlt("mnee", "render " + scene + " --width 16 --height 16 --spp 1 " + c.args + " --stats " + quote(stats) +
                                       " -o " + out + " --quiet");
        ASSERT_EQ(r.rc, 0) << c.args << ": " << r.err;
        std::string js = read_all(stats);
        EXPECT_EQ(js.find("\"mnee\"") != std::string::npos, c.runs) << c.args << ": " << js;
    }
}

// --save-every: the output file appears while the render runs, whole (written beside it and renamed
// over it), for a sample integrator and a chain one; the summary counts the writes; no hidden file
// is left behind.
TEST(Cli, SaveEveryWritesWhileRendering) {
    for (const char* integ : {"pt", "erpt"}) {
        std::string out = fresh_output(std::string("cli_save_") + integ + ".exr");
        std::string hidden = mlt_test::tmp_path(std::string(".cli_save_") + integ + ".saving.exr");
        std::string args = "render " + cornell() + " --integrator " + integ + " --width 24 --height 24 ";
        // the program built (and cached) first, so the timed render starts at once
        ASSERT_EQ(run_mlt(std::string("save_warm_") + integ, args + "--spp 1 --quiet -o " + quote(out)).rc, 0);
        std::remove(out.c_str());
        Result r;
        std::atomic<bool> done{false};
        std::thread t([&] {
            r = run_mlt(std::string("save_") + integ, args + "--time 4 --save-every 0.5 -o " + quote(out));
            done = true;
        });
        // a whole image must appear while the render still runs (its first write: after half a second)
        bool seen = false;
        while (!done.load() && !seen) {
            std::this_thread::sleep_for(std::chrono::milliseconds(50));
            if (!std::filesystem::exists(out)) continue;
            int w = 0, h = 0;
            auto img = mlt::read_image(out, &w, &h);
            seen = !done.load() && w == 24 && h == 24 && mlt_test::all_finite(img) && mlt_test::mean_luminance(img) > 0;
        }
        t.join();
        ASSERT_EQ(r.rc, 0) << integ << ": " << r.err;
        EXPECT_TRUE(seen) << integ << ": no whole image while the render ran";
        EXPECT_NE(r.out.find("saved the image so far"), std::string::npos) << r.out;
        EXPECT_FALSE(std::filesystem::exists(hidden)) << hidden;
    }
}

// One list of options (issue 26 item 2): every option `mlt --help` names is
// in the README, and every --option the README names is one `--help` knows,
// so neither can drift from the other unseen.
TEST(Cli, ReadmeAndHelpNameTheSameOptions) {
    Result r = run_mlt("help", "--help");
    ASSERT_EQ(r.rc, 0);
    auto options = [](const std::string& text) {
        std::set<std::string> out;
        for (size_t p = text.find("--"); p != std::string::npos; p = text.find("--", p + 2)) {
            size_t e = p + 2;
            while (e < text.size() && (std::isalnum((unsigned char)text[e]) || text[e] == '-')) ++e;
            if (e > p + 2 && std::islower((unsigned char)text[p + 2])) out.insert(text.substr(p, e - p));
            p = e - 2;
        }
        return out;
    };
    const std::set<std::string> help = options(r.out), readme = options(read_all(std::string(MLT_SOURCE_DIR) + "/README.md"));
    ASSERT_GT(help.size(), 40u) << r.out;
    for (const auto& o : help) EXPECT_TRUE(readme.count(o)) << o << " is in --help but not in README.md";
    for (const auto& o : readme) EXPECT_TRUE(help.count(o)) << o << " is in README.md but not in --help";
}

// Reproducible outputs (issue 26 item 4): the EXR's header, a PNG's text
// chunks and the stats JSON record the version, the command, the scene and its
// hash, the resolution, integrator and seed; `--from-stats` runs the recorded
// arguments again (not its outputs: it writes where told) and, at fixed spp,
// gives the same image bit for bit. A stats file without a record is one line
// and exit 2.
TEST(Cli, OutputsRecordTheRunAndFromStatsReproducesIt) {
    const std::string a = fresh_output("prov_a.exr"), b = fresh_output("prov_b.exr"), png = fresh_output("prov_c.png");
    const std::string js = fresh_output("prov_a.json"), js2 = fresh_output("prov_b.json");
    const std::string args = " --width 16 --height 12 --spp 4 --seed 7 --max-depth 6 --quiet";
    Result r = run_mlt("prov_a", "render " + cornell() + args + " -o " + quote(a) + " --stats " + quote(js));
    ASSERT_EQ(r.rc, 0) << r.err;
    const std::string scene = std::filesystem::canonical(mlt_test::scene_path("cornell.gltf")).string();
    auto in = OIIO::ImageInput::open(a);
    ASSERT_TRUE(in);
    const OIIO::ImageSpec spec = in->spec();
    in->close();
    EXPECT_FALSE(spec.get_string_attribute("mlt:version").empty());
    EXPECT_EQ(spec.get_string_attribute("mlt:scene"), scene);
    EXPECT_EQ(spec.get_string_attribute("mlt:scene_fnv1a64"), mlt::file_fnv1a64(scene));
    EXPECT_EQ(spec.get_string_attribute("mlt:scene_fnv1a64").size(), 16u);
    EXPECT_EQ(spec.get_string_attribute("mlt:resolution"), "16x12");
    EXPECT_EQ(spec.get_string_attribute("mlt:integrator"), "pt");
    EXPECT_EQ(spec.get_string_attribute("mlt:seed"), "7");
    EXPECT_EQ(spec.get_string_attribute("mlt:samples"), std::to_string(16 * 12 * 4));
    EXPECT_NE(spec.get_string_attribute("mlt:command").find("--spp 4 --seed 7"), std::string::npos)
        << spec.get_string_attribute("mlt:command");
    EXPECT_FALSE(spec.get_string_attribute("mlt:devices").empty());
    nlohmann::json j = nlohmann::json::parse(read_all(js), nullptr, false);
    ASSERT_FALSE(j.is_discarded()) << read_all(js);
    EXPECT_EQ(j["integrator"], "pt") << "the stats around the record are kept";
    ASSERT_TRUE(j.contains("run")) << read_all(js);
    EXPECT_EQ(j["run"]["seed"], "7");
    EXPECT_EQ(j["run"]["args"][0], scene);

    r = run_mlt("prov_b", "render --from-stats " + quote(js) + " -o " + quote(b) + " --stats " + quote(js2));
    ASSERT_EQ(r.rc, 0) << r.err;
    int w1, h1, w2, h2;
    std::vector<float> ia = mlt::read_image(a, &w1, &h1), ib = mlt::read_image(b, &w2, &h2);
    ASSERT_EQ(w2, 16);
    ASSERT_EQ(h2, 12);
    EXPECT_EQ(ia, ib) << "the same image, bit for bit";
    nlohmann::json j2 = nlohmann::json::parse(read_all(js2), nullptr, false);
    EXPECT_EQ(j2["run"]["command"], "mlt render " + scene + args + " -o " + b + " --stats " + js2)
        << "the new run records the arguments it ran with, the recorded outputs left out";

    r = run_mlt("prov_png", "render --from-stats " + quote(js) + " -o " + quote(png));
    ASSERT_EQ(r.rc, 0) << r.err;
    in = OIIO::ImageInput::open(png);
    ASSERT_TRUE(in);
    EXPECT_EQ(in->spec().get_string_attribute("mlt:seed"), "7") << "a PNG text chunk";
    in->close();
    // Options given again win over the recorded ones, a new stop condition replaces the recorded ones, and
    // recorded display options do not refuse a linear output: a PNG render at --tonemap aces, --spp 4, rerun
    // to an EXR at --spp 2.
    const std::string js3 = fresh_output("prov_c.json"), exr3 = fresh_output("prov_d.exr"), js4 = fresh_output("prov_d.json");
    r = run_mlt("prov_c", "render " + cornell() + args + " --tonemap aces -o " + quote(png) + " --stats " + quote(js3));
    ASSERT_EQ(r.rc, 0) << r.err;
    r = run_mlt("prov_d", "render --from-stats " + quote(js3) + " --spp 2 -o " + quote(exr3) + " --stats " + quote(js4));
    ASSERT_EQ(r.rc, 0) << r.err;
    nlohmann::json j4 = nlohmann::json::parse(read_all(js4), nullptr, false);
    const std::string cmd4 = j4["run"]["command"];
    EXPECT_NE(cmd4.find("--spp 2"), std::string::npos) << cmd4;
    EXPECT_EQ(cmd4.find("--spp 4"), std::string::npos) << cmd4;
    EXPECT_EQ(cmd4.find("--tonemap"), std::string::npos) << cmd4;
    EXPECT_EQ(j4["run"]["samples"], std::to_string(16 * 12 * 2));
    // A reference checked against --height alone: the width follows the camera (Cornell: square).
    r = run_mlt("prov_height", "render " + cornell() + " --height 256 --spp 1 --quiet -o " + quote(exr3) + " --reference " +
                                   quote(std::string(MLT_SOURCE_DIR) + "/docs/results/refs/cornell.exr"));
    EXPECT_EQ(r.rc, 0) << r.err;

    Result bad = run_mlt("prov_bad", "render --from-stats " + quote(a));
    expect_one_line_error(bad, {"prov_a.exr", "not a JSON file"});
    EXPECT_EQ(bad.rc, 2);
    bad = run_mlt("prov_bad2", "render --from-stats " + cornell());
    expect_one_line_error(bad, {"cornell.gltf", "records no render arguments"});
    EXPECT_EQ(bad.rc, 2);
}

// mlt info: the caustic scene's figures (its triangles, its glass, its two light triangles and their
// power pi L A = pi x 400 x 0.01, its features) and a sample model's warnings; a missing scene is the
// usual one-line error.
TEST(Cli, InfoSummarisesTheScene) {
    Result r = run_mlt("info", "info " + quote(mlt_test::scene_path("caustic.gltf")));
    ASSERT_EQ(r.rc, 0) << r.err;
    for (const char* part : {"triangles 2220", "smooth glass (ior 1.50", "area: 2 emissive triangles", "power 12.57",
                             "HAS_TRANSMISSION", "HAS_AREA_LIGHTS", "camera from the file"})
        EXPECT_NE(r.out.find(part), std::string::npos) << part << " in:\n" << r.out;
    Result m = run_mlt("info_missing", "info " + quote(mlt_test::tmp_path("no_such_scene.gltf")));
    expect_one_line_error(m, {"no_such_scene.gltf"});
}
