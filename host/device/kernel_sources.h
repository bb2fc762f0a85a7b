// kernel_sources.h: kernel files embedded at build time (cmake/embed_kernels.cmake)
// and a resolver that inlines #include "..." so programs build from memory.
#pragma once
#include <string>

namespace mlt {

struct KernelFile {
    const char* path;  // relative to kernels/, e.g. "shared/bsdf.h"
    const char* text;
};
extern const KernelFile kKernelFiles[];
extern const int kNumKernelFiles;

// The embedded text of one file, or throws InputError.
const std::string& kernel_file(const std::string& path);
// `path` with every #include "..." replaced by the file's text, each file once.
std::string resolve_kernel_source(const std::string& path);

}  // namespace mlt
