// Every program variant the test scenes (and the generic build) need compiles
// on the device, so a kernel error fails the suite without a GPU.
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
