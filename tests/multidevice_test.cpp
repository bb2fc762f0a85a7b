// Several devices in one render: PoCL exposes two devices with
// POCL_DEVICES="pthread basic"; every integrator must give the furnace answer
// when both share the work (films and statistics merged on the host).
#include <unistd.h>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "common.h"

namespace {

double furnace_mean_on_two_devices(const std::string& integrator, int spp, const std::string& extra = "") {
    mlt_test::ensure_tmp_dir();
    // Named after the test too: ctest -j2 ran PmcFurnace and PmcWeighsGenerationsBySeeds at once, and one
    // removed the other's image before it was read.
    std::string stem = "two_devices_" + integrator + "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::string out = mlt_test::tmp_path(stem + ".exr");
    std::string log = mlt_test::tmp_path(stem + ".log");
    std::remove(out.c_str());
    std::string cmd = std::string("POCL_DEVICES='pthread basic' MLT_CACHE_DIR=") + MLT_BINARY_DIR +
                      "/cl-cache POCL_CACHE_DIR=" + MLT_BINARY_DIR + "/pocl-cache timeout 300 " + MLT_BINARY_DIR +
                      "/mlt render " + mlt_test::scene_path("furnace.gltf") +
                      " --width 24 --height 24 --spp " + std::to_string(spp) + " --max-depth 64 --device all --quiet --integrator " +
                      integrator + " -o " + out + " " + extra + " > " + log + " 2>&1";
    int rc = std::system(cmd.c_str());
    EXPECT_EQ(rc, 0) << cmd;
    int w = 0, h = 0;
    auto img = mlt::read_image(out, &w, &h);
    EXPECT_EQ(w, 24);
    return mlt_test::mean_value(img);
}

// Tolerance: 2% of L_e/(1-rho) = 2. The path tracer's image mean has a
// standard error of ~0.3% here; PSSMLT's mean is its b (~0.4%); PMC's carries
// the energy-quantum rounding noise, about 1/sqrt(chains started) (~0.6% at
// 1024 spp, 3% at 128 spp, which is why it gets the larger budget).
TEST(MultiDevice, PathTracerFurnace) { EXPECT_NEAR(furnace_mean_on_two_devices("pt", 128), 2.0, 0.04); }
TEST(MultiDevice, PssmltFurnace) { EXPECT_NEAR(furnace_mean_on_two_devices("pssmlt", 128), 2.0, 0.04); }
TEST(MultiDevice, PmcFurnace) { EXPECT_NEAR(furnace_mean_on_two_devices("pmc", 1024), 2.0, 0.04); }

}  // namespace

namespace {

// PMC on two devices of unequal populations (the pthread device has two
// compute units, basic one: 128 and 64 chains here): every device-generation's
// image is unbiased, and they are averaged with weights fixed in advance, the
// generation's seed count (its variance falls as 1/seeds), so the small
// population does not dominate the noise. The statistics report each device's
// share; it must equal seeds x generations over the total, and the image the
// furnace value.
TEST(MultiDevice, PmcWeighsGenerationsBySeeds) {
    std::string json = mlt_test::tmp_path("two_devices_pmc.json");
    double mean = furnace_mean_on_two_devices("pmc", 1024, "--stats " + json);
    EXPECT_NEAR(mean, 2.0, 0.04);
    std::ifstream f(json);
    std::stringstream ss;
    ss << f.rdbuf();
    std::string s = ss.str();
    std::vector<double> chains, seeds, gens, share;
    for (size_t pos = s.find("{\"chains\": "); pos != std::string::npos; pos = s.find("{\"chains\": ", pos + 1)) {
        auto num = [&](const char* key) {
            size_t k = s.find(key, pos);
            return std::atof(s.c_str() + k + std::strlen(key));
        };
        chains.push_back(num("\"chains\": "));
        seeds.push_back(num("\"seeds_per_generation\": "));
        gens.push_back(num("\"generations\": "));
        share.push_back(num("\"weight_share\": "));
    }
    ASSERT_EQ(chains.size(), 2u) << s;
    EXPECT_NE(chains[0], chains[1]) << "the two PoCL devices get unequal populations";
    double total = seeds[0] * gens[0] + seeds[1] * gens[1];
    for (int d = 0; d < 2; ++d) {
        std::printf("device %d: %g chains, %g seeds per generation, %.2f generations, weight share %.3f\n", d, chains[d],
                    seeds[d], gens[d], share[d]);
        EXPECT_NEAR(share[d], seeds[d] * gens[d] / total, 1e-3);
    }
}

}  // namespace

namespace {

struct DeviceStat {
    double share = 0, busy = 0, idle = 0, longest = 0, seconds = 0;
};

// A 3 s furnace render on the two PoCL devices, device 1 made `slow` times
// slower (MLT_SLOW_DEVICE); its per-device statistics and image mean.
std::vector<DeviceStat> balance_run(const std::string& integrator, double slow, double* mean) {
    mlt_test::ensure_tmp_dir();
    std::string tag = "balance_" + integrator + "_" + std::to_string((int)slow) + "_" + std::to_string(::getpid());
    std::string out = mlt_test::tmp_path(tag + ".exr"), json = mlt_test::tmp_path(tag + ".json");
    std::remove(json.c_str());
    char env[128];
    std::snprintf(env, sizeof env, "POCL_DEVICES='pthread basic' MLT_SLOW_DEVICE=1:%g", slow);
    int rc = 0;
    std::string log = mlt_test::run_mlt("render " + mlt_test::scene_path("furnace.gltf") +
                                            " --width 24 --height 24 --time 3 --max-depth 64 --device all --quiet "
                                            "--integrator " + integrator + " -o " + out + " --stats " + json,
                                        &rc, env);
    EXPECT_EQ(rc, 0) << log;
    int w = 0, h = 0;
    *mean = mlt_test::mean_luminance(mlt::read_image(out, &w, &h));
    std::ifstream f(json);
    std::stringstream ss;
    ss << f.rdbuf();
    std::string s = ss.str();
    std::vector<DeviceStat> r;
    for (size_t pos = s.find("{\"device\": "); pos != std::string::npos; pos = s.find("{\"device\": ", pos + 1)) {
        auto num = [&](const char* key) { return std::atof(s.c_str() + s.find(key, pos) + std::strlen(key)); };
        r.push_back({num("\"share\": "), num("\"busy_fraction\": "), num("\"idle_at_end_seconds\": "),
                     num("\"longest_launch_seconds\": "), std::atof(s.c_str() + s.find("\"seconds\": ") + 11)});
    }
    EXPECT_EQ(r.size(), 2u) << s;
    return r;
}

// Balance with unequal devices: each device pulls work as it finishes
// (samples) or runs its own chains until the shared stop, so its share
// follows its throughput: made 4 times slower, device 1's share falls (to
// well under its share at full speed), and the image is still the furnace
// value (3%: a 3 s render). Neither device waits at the end longer than the
// other's longest launch (it waits for the other's last one; 1.2 s at least,
// about one flush interval): unloaded the fast one waits 0.35-0.4 s, under CI
// load 1.3-1.4 s behind a slow launch of as long. Before that end each is busy
// >= 70% of the time (observed 90-100%).
class Balance : public ::testing::TestWithParam<const char*> {};
TEST_P(Balance, SharesFollowThroughput) {
    double mean_fast = 0, mean_slow = 0;
    auto fast = balance_run(GetParam(), 1, &mean_fast);
    auto slow = balance_run(GetParam(), 4, &mean_slow);
    ASSERT_EQ(fast.size(), 2u);
    ASSERT_EQ(slow.size(), 2u);
    std::printf("%s: device 1 share %.3f at full speed, %.3f at 1/4; busy %.2f / %.2f, idle at end %.2f / %.2f s, "
                "longest launch %.2f / %.2f s of %.2f s\n",
                GetParam(), fast[1].share, slow[1].share, slow[0].busy, slow[1].busy, slow[0].idle, slow[1].idle,
                slow[0].longest, slow[1].longest, slow[0].seconds);
    EXPECT_LT(slow[1].share, 0.75 * fast[1].share);
    for (int d = 0; d < 2; ++d) {
        const DeviceStat& other = slow[1 - d];
        EXPECT_LE(slow[d].idle, std::max(1.2, 1.2 * other.longest + 0.1)) << "device " << d;
        EXPECT_GE(slow[d].busy * slow[d].seconds, 0.7 * (slow[d].seconds - slow[d].idle)) << "device " << d;
    }
    EXPECT_NEAR(mean_slow, 2.0, 0.06);
    EXPECT_NEAR(mean_fast, 2.0, 0.06);
}
INSTANTIATE_TEST_SUITE_P(Integrators, Balance, ::testing::Values("pt", "bdpt", "pssmlt", "mmlt", "pmc", "erpt", "mlt"));

}  // namespace
