// device.h: one object per OpenCL device owning its context, queue and built
// programs; nothing is global, so a render can drive a list of them.
#pragma once
#define CL_TARGET_OPENCL_VERSION 120
#include <CL/cl.h>

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "error.h"

namespace mlt {

struct DeviceInfo {
    cl_platform_id platform = nullptr;
    cl_device_id id = nullptr;
    std::string name, platform_name, version, driver;
    cl_device_type type = 0;
    cl_ulong global_mem = 0, max_alloc = 0, local_mem = 0;
    cl_uint compute_units = 0;
    size_t max_work_group = 0;
};

std::vector<DeviceInfo> list_devices();
// "0", "1,2" or "all" → indices into list_devices(); throws InputError if out of range.
std::vector<int> parse_device_list(const std::string& spec, int count);

struct BuildStats {
    double seconds = 0;
    bool from_cache = false;     // loaded from our program cache (MLT_CACHE_DIR)
    bool driver_cache = false;   // the driver keeps its own (PoCL): ours is not used
    std::string key;
};

// A built program and its kernels.
class Program {
public:
    Program(cl_program p) : prog_(p) {}
    ~Program();
    Program(const Program&) = delete;
    Program& operator=(const Program&) = delete;
    cl_kernel kernel(const std::string& name);  // created once, owned here
    cl_program get() const { return prog_; }

private:
    cl_program prog_;
    std::map<std::string, cl_kernel> kernels_;
};

// A device buffer (RAII).
class Buffer {
public:
    Buffer() = default;
    Buffer(cl_mem m, size_t bytes) : mem_(m), bytes_(bytes) {}
    ~Buffer() { if (mem_) clReleaseMemObject(mem_); }
    Buffer(Buffer&& o) noexcept : mem_(o.mem_), bytes_(o.bytes_) { o.mem_ = nullptr; o.bytes_ = 0; }
    Buffer& operator=(Buffer&& o) noexcept {
        if (this != &o) { if (mem_) clReleaseMemObject(mem_); mem_ = o.mem_; bytes_ = o.bytes_; o.mem_ = nullptr; o.bytes_ = 0; }
        return *this;
    }
    cl_mem get() const { return mem_; }
    const cl_mem* ptr() const { return &mem_; }
    size_t bytes() const { return bytes_; }

private:
    cl_mem mem_ = nullptr;
    size_t bytes_ = 0;
};

class Device {
public:
    // threads > 0: a CPU device limited to that many compute units (an OpenCL
    // sub-device partitioned by counts); InputError on a GPU or beyond its units.
    explicit Device(const DeviceInfo& info, int threads = 0);
    ~Device();
    Device(const Device&) = delete;
    Device& operator=(const Device&) = delete;

    const DeviceInfo& info() const { return info_; }
    cl_context context() const { return ctx_; }
    cl_command_queue queue() const { return queue_; }

    // Builds (or loads from the on-disk cache) the program whose main file is
    // `main_file` (under kernels/), with -D options `defines`. Kept in memory too.
    Program& program(const std::string& main_file, const std::string& defines, BuildStats* stats = nullptr);

    // Allocates a buffer; `what` names it in the out-of-memory error. Zero bytes
    // allocate a 16-byte dummy so kernels always get a valid argument.
    Buffer alloc(size_t bytes, const void* init, const char* what, cl_mem_flags flags = CL_MEM_READ_WRITE);
    void write(const Buffer& b, const void* src, size_t bytes, size_t offset = 0);
    void read(const Buffer& b, void* dst, size_t bytes, size_t offset = 0);
    void fill_zero(const Buffer& b);
    void finish();

    // Enqueue a 1-D range (global rounded up to the local size); returns the
    // kernel's run time in seconds if `profile` (waits), else 0.
    double run(cl_kernel k, size_t global, bool profile = false);
    size_t preferred_local(cl_kernel k);

private:
    DeviceInfo info_;
    cl_device_id sub_device_ = nullptr;  // --threads: the partition info_.id names (released with the device)
    cl_context ctx_ = nullptr;
    cl_command_queue queue_ = nullptr;
    std::map<std::string, std::unique_ptr<Program>> programs_;
};

// Where built programs are cached: $MLT_CACHE_DIR, else $XDG_CACHE_HOME/mlt,
// else $HOME/.cache/mlt. Empty string disables the cache.
std::string program_cache_dir();

template <typename T>
void set_arg(cl_kernel k, cl_uint i, const T& v) {
    CL_CHECK(clSetKernelArg(k, i, sizeof(T), &v));
}
inline void set_arg(cl_kernel k, cl_uint i, const Buffer& b) { CL_CHECK(clSetKernelArg(k, i, sizeof(cl_mem), b.ptr())); }
// A __local pointer argument of `bytes` bytes per work-group (at least 4: zero is refused).
inline void set_local_arg(cl_kernel k, cl_uint i, size_t bytes) {
    CL_CHECK(clSetKernelArg(k, i, bytes < 4 ? 4 : bytes, nullptr));
}

}  // namespace mlt
