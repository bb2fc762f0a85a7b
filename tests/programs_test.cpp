// Every program variant the test scenes (and the generic build) need compiles
// on the device, so a kernel error fails the suite without a GPU.
#include <filesystem>
#include <fstream>
#include <unistd.h>
#include "common.h"
#include "gpu_scene.h"

using namespace mlt;

TEST(Programs, EveryVariantBuilds) {
    Device& dev = mlt_test::device();
    std::vector<std::pair<std::string, std::string>> variants = {
        {"tests/probe.cl", ""}, {"tests/trace.cl", ""}, {"tests/bsdf_test.cl", "-DHAS_TRANSMISSION"}, {"integrators/pt.cl", Features::all().defines()}};
    for (const char* s : {"cornell.gltf", "caustic.gltf", "door.gltf", "furnace.gltf"}) {
        auto ls = mlt_test::load(mlt_test::scene_path(s), 8, 8);
        variants.push_back({"integrators/pt.cl", program_defines(ls.scene, false)});
    }
    for (const auto& v : variants) {
        BuildStats bs;
        EXPECT_NO_THROW(dev.program(v.first, v.second, &bs)) << v.first << " " << v.second;
        std::printf("%s [%s]: %.2f s%s\n", v.first.c_str(), v.second.c_str(), bs.seconds, bs.from_cache ? " (cached)" : "");
    }
}

// Our program cache (MLT_CACHE_DIR; on PoCL only with MLT_OWN_CACHE=1, PoCL keeping its own):
// a program one device built is loaded from the cache by a new one (as by the next process), and
// a corrupt cache file is rebuilt from source, not an error.
TEST(Programs, OwnCacheLoadsWhatAnotherDeviceBuilt) {
    std::string dir = mlt_test::tmp_path("own_cache_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir);
    // set for this test, put back however it ends (the suite's other tests share the process)
    struct EnvGuard {
        std::string saved;
        bool had;
        EnvGuard(const std::string& dir) {
            const char* d = std::getenv("MLT_CACHE_DIR");
            had = d != nullptr;
            saved = had ? d : "";
            setenv("MLT_CACHE_DIR", dir.c_str(), 1);
            setenv("MLT_OWN_CACHE", "1", 1);
        }
        ~EnvGuard() {
            unsetenv("MLT_OWN_CACHE");
            if (had) setenv("MLT_CACHE_DIR", saved.c_str(), 1);
            else unsetenv("MLT_CACHE_DIR");
        }
    } guard(dir);
    auto info = mlt::list_devices().at(0);
    auto build = [&] {
        Device d(info);
        BuildStats bs;
        d.program("tests/probe.cl", "", &bs);
        return bs;
    };
    BuildStats first = build(), second = build();
    EXPECT_FALSE(first.from_cache);
    EXPECT_FALSE(first.driver_cache);
    EXPECT_TRUE(second.from_cache) << "the second device did not load the first one's binary";
    ASSERT_TRUE(std::filesystem::exists(dir + "/" + first.key + ".bin"));
    std::ofstream(dir + "/" + first.key + ".bin", std::ios::binary) << "not a program binary";
    BuildStats third;
    EXPECT_NO_THROW(third = build());
    EXPECT_FALSE(third.from_cache) << "a corrupt cache file was taken as a program";
    std::filesystem::remove_all(dir);
}

TEST(Programs, BuildFailureReportsTheLog) {
    Device& dev = mlt_test::device();
    try {
        dev.program("integrators/pt.cl", "-Dmake_scene=123");  // turns a function name into a syntax error
        FAIL() << "a broken program must not build";
    } catch (const DeviceError& e) {
        std::string m = e.what();
        EXPECT_NE(m.find("failed to build"), std::string::npos) << m;
        EXPECT_NE(m.find("integrators/pt.cl"), std::string::npos) << m;
    }
}
