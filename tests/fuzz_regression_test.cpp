// Inputs found by the loader fuzzer (tools/fuzz_gltf.sh) and hand-made
// malformed files in tests/data/fuzz/: each must load or fail with an
// InputError, never crash or throw anything else.
#include <filesystem>

#include "common.h"

TEST(GltfFuzzRegression, EveryKeptInputLoadsOrFailsCleanly) {
    namespace fs = std::filesystem;
    int files = 0;
    for (const auto& e : fs::directory_iterator(std::string(MLT_SOURCE_DIR) + "/tests/data/fuzz")) {
        if (!e.is_regular_file()) continue;
        ++files;
        mlt::LoadOptions lo;
        lo.width = lo.height = 8;
        try {
            mlt::load_gltf(e.path().string(), lo);
        } catch (const mlt::InputError& err) {
            EXPECT_NE(std::string(err.what()).find(e.path().filename().string()), std::string::npos)
                << "the message names the file: " << err.what();
        } catch (const std::exception& err) {
            ADD_FAILURE() << e.path() << ": " << err.what();
        }
    }
    EXPECT_GT(files, 0);
}
