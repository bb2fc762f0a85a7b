// One render over MPI ranks (host/dist/cluster.h), run as a user would:
// `mpirun --oversubscribe -np N mlt render ...` on this machine. Skipped in a
// build without MPI (the README's commands install it, so CI has it).
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "common.h"
#include "metrics.h"

namespace {

#ifdef MLT_HAVE_MPI
// mpirun's exit status and output; `ranks` is the launch part ("-np 2 {mlt}",
// {mlt} replaced by the binary and its arguments), within a 240 s limit so a
// hang fails.
int mpirun(const std::string& ranks, const std::string& args, std::string* out) {
    mlt_test::ensure_tmp_dir();
    static int calls = 0;
    std::string log = mlt_test::tmp_path("mpirun_" + std::to_string(::getpid()) + "_" + std::to_string(calls++) + ".txt");
    std::string bin = std::string(MLT_BINARY_DIR) + "/mlt";
    std::string launch = ranks;
    for (size_t p; (p = launch.find("{mlt}")) != std::string::npos;) launch.replace(p, 5, bin + " " + args);
    std::string cmd = std::string("OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 MLT_CACHE_DIR=") +
                      MLT_BINARY_DIR + "/cl-cache POCL_CACHE_DIR=" + MLT_BINARY_DIR +
                      "/pocl-cache timeout 240 mpirun --oversubscribe " + launch + " > " + log + " 2>&1";
    int rc = std::system(cmd.c_str());
    std::ifstream f(log);
    std::stringstream ss;
    ss << f.rdbuf();
    *out = ss.str();
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : 128 + WTERMSIG(rc);
}

double mean_of(const std::string& path) {
    int w = 0, h = 0;
    return mlt_test::mean_luminance(mlt::read_image(path, &w, &h));
}
#endif

// The furnace (L_e / (1 - rho) = 2) on two ranks for every integrator, and
// the statistics that say both ranks took part. Tolerance 3% (as the
// single-process furnaces at this size and budget).
class MpiFurnace : public ::testing::TestWithParam<const char*> {};
TEST_P(MpiFurnace, TwoRanksGiveTheFurnaceValue) {
#ifndef MLT_HAVE_MPI
    GTEST_SKIP() << "built without MPI";
#else
    std::string img = mlt_test::tmp_path(std::string("mpi_furnace_") + GetParam() + ".exr");
    std::string json = mlt_test::tmp_path(std::string("mpi_furnace_") + GetParam() + ".json");
    std::string out;
    int rc = mpirun("-np 2 {mlt}", "render " + mlt_test::scene_path("furnace.gltf") +
                                     " --width 24 --height 24 --spp 256 --max-depth 64 --quiet --integrator " +
                                     GetParam() + " -o " + img + " --stats " + json,
                    &out);
    ASSERT_EQ(rc, 0) << out;
    EXPECT_NEAR(mean_of(img), 2.0, 0.06) << out;
    std::ifstream f(json);
    std::stringstream ss;
    ss << f.rdbuf();
    std::string s = ss.str();
    size_t r0 = s.find("{\"rank\": 0"), r1 = s.find("{\"rank\": 1");
    ASSERT_NE(r1, std::string::npos) << s;
    for (size_t at : {r0, r1}) {
        double w = std::atof(s.c_str() + s.find("\"weight\": ", at) + 10);
        EXPECT_GT(w, 0.2) << "each rank's share of the merged image\n" << s;
    }
    // One scene line and one summary: rank 0 speaks for both.
    size_t lines = 0;
    for (size_t p = out.find("wrote "); p != std::string::npos; p = out.find("wrote ", p + 1)) ++lines;
    EXPECT_EQ(lines, 1u) << out;
#endif
}
INSTANTIATE_TEST_SUITE_P(Integrators, MpiFurnace, ::testing::Values("pt", "bdpt", "pssmlt", "mmlt", "pmc", "erpt", "mlt"));

// At the same total samples, two ranks give the error one process gives:
// relMSE against the committed 48x48 reference of the Cornell box
// (tests/data/ref_cornell_48.exr: pt, 32768 spp, max depth 8, as these
// renders), pt and pssmlt at 256 spp in all. Over 6912 pixel channels the
// relMSE of one render varies by a few per cent (pt) and more for the chains
// (their b); the ratio must be within [0.7, 1.4]. (It rendered a 24x24
// reference of its own at 16384 spp before: most of the test's time.)
TEST(Mpi, TwoRanksMatchOneAtEqualSamples) {
#ifndef MLT_HAVE_MPI
    GTEST_SKIP() << "built without MPI";
#else
    std::string out;
    int w = 0, h = 0;
    auto r = mlt::read_image(std::string(MLT_SOURCE_DIR) + "/tests/data/ref_cornell_48.exr", &w, &h);
    ASSERT_EQ(w, 48);
    for (const char* it : {"pt", "pssmlt"}) {
        double rel[2];
        for (int np = 1; np <= 2; ++np) {
            std::string img = mlt_test::tmp_path("mpi_eq_" + std::to_string(np) + ".exr");
            int rc = mpirun("-np " + std::to_string(np) + " {mlt}", "render " + mlt_test::scene_path("cornell.gltf") +
                                                                      " --width 48 --height 48 --max-depth 8 --spp 256 --quiet "
                                                                      "--integrator " + it + " -o " + img,
                            &out);
            ASSERT_EQ(rc, 0) << out;
            rel[np - 1] = mlt::image_error(mlt::read_image(img, &w, &h), r).rel_mse;
        }
        std::printf("%s: relMSE 1 rank %.5f, 2 ranks %.5f (ratio %.3f)\n", it, rel[0], rel[1], rel[1] / rel[0]);
        EXPECT_GT(rel[1] / rel[0], 0.7) << it;
        EXPECT_LT(rel[1] / rel[0], 1.4) << it;
    }
#endif
}

// A rank whose device fails mid-render (MLT_FAULT_AFTER_PASSES on rank 1
// only, by mpirun's MPMD form) ends the run: one line naming the rank, a
// non-zero exit, no hang (the 240 s limit would fail it).
TEST(Mpi, FailingRankEndsTheRunWithOneLine) {
#ifndef MLT_HAVE_MPI
    GTEST_SKIP() << "built without MPI";
#else
    std::string out;
    std::string args = "render " + mlt_test::scene_path("cornell.gltf") + " --width 24 --height 24 --time 20 --quiet -o " +
                       mlt_test::tmp_path("mpi_fail.exr");
    int rc = mpirun("-np 1 {mlt} : -np 1 env MLT_FAULT_AFTER_PASSES=3 {mlt}", args, &out);
    EXPECT_NE(rc, 0) << out;
    EXPECT_EQ(mlt_test::error_lines(out), 1) << out;
    EXPECT_NE(out.find("rank 1: injected device fault"), std::string::npos) << out;
#endif
}

}  // namespace

namespace {
// --save-every under MPI: rank 0 writes the ranks' merged image at the steps nearest each interval
// (cluster.cpp); 2 ranks, 3 s at 0.5 s must write several times, and the file is the whole image.
TEST(Mpi, SaveEveryWritesTheMergedImage) {
#ifndef MLT_HAVE_MPI
    GTEST_SKIP() << "built without MPI";
#else
    std::string img = mlt_test::tmp_path("mpi_save.exr"), out;
    std::remove(img.c_str());
    int rc = mpirun("-np 2 {mlt}", "render " + mlt_test::scene_path("cornell.gltf") +
                                       " --width 24 --height 24 --time 3 --save-every 0.5 --quiet -o " + img,
                    &out);
    ASSERT_EQ(rc, 0) << out;
    auto p = out.find("saved the image so far: ");
    ASSERT_NE(p, std::string::npos) << out;
    int n = std::atoi(out.c_str() + p + std::strlen("saved the image so far: "));
    EXPECT_GE(n, 2) << out;
    int w = 0, h = 0;
    auto im = mlt::read_image(img, &w, &h);
    EXPECT_EQ(w, 24);
    EXPECT_GT(mlt_test::mean_luminance(im), 0.0);
#endif
}
}  // namespace
