// libFuzzer target for the glTF loader: any input must either load or throw
// mlt::InputError; anything else (a crash, a sanitizer report, another
// exception) is a finding. Built by tools/fuzz_gltf.sh.
#include <cstdint>
#include <string>

#include "error.h"
#include "scene.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    mlt::LoadOptions lo;
    lo.width = 8;
    lo.height = 8;
    try {
        // A base folder that does not exist: external URIs fail cleanly, no file I/O.
        mlt::load_gltf_memory(std::string(reinterpret_cast<const char*>(data), size), "/nonexistent-mlt-fuzz", "fuzz", lo);
    } catch (const mlt::InputError&) {
    }
    return 0;
}
