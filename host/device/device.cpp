#include "device.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "kernel_sources.h"

namespace mlt {

static std::string device_string(cl_device_id d, cl_device_info what) {
    size_t n = 0;
    CL_CHECK(clGetDeviceInfo(d, what, 0, nullptr, &n));
    std::string s(n, '\0');
    CL_CHECK(clGetDeviceInfo(d, what, n, s.data(), nullptr));
    while (!s.empty() && s.back() == '\0') s.pop_back();
    return s;
}

std::vector<DeviceInfo> list_devices() {
    cl_uint np = 0;
    cl_int err = clGetPlatformIDs(0, nullptr, &np);
    if (err == -1001 || np == 0)
        throw InputError("no OpenCL platform found (install pocl-opencl-icd or a GPU driver's ICD)");
    CL_CHECK(err);
    std::vector<cl_platform_id> plats(np);
    CL_CHECK(clGetPlatformIDs(np, plats.data(), nullptr));
    std::vector<DeviceInfo> out;
    for (auto p : plats) {
        cl_uint nd = 0;
        if (clGetDeviceIDs(p, CL_DEVICE_TYPE_ALL, 0, nullptr, &nd) != CL_SUCCESS || nd == 0) continue;
        std::vector<cl_device_id> ids(nd);
        CL_CHECK(clGetDeviceIDs(p, CL_DEVICE_TYPE_ALL, nd, ids.data(), nullptr));
        size_t pn = 0;
        CL_CHECK(clGetPlatformInfo(p, CL_PLATFORM_NAME, 0, nullptr, &pn));
        std::string pname(pn, '\0');
        CL_CHECK(clGetPlatformInfo(p, CL_PLATFORM_NAME, pn, pname.data(), nullptr));
        while (!pname.empty() && pname.back() == '\0') pname.pop_back();
        for (auto d : ids) {
            DeviceInfo di;
            di.platform = p;
            di.id = d;
            di.platform_name = pname;
            di.name = device_string(d, CL_DEVICE_NAME);
            di.version = device_string(d, CL_DEVICE_VERSION);
            di.driver = device_string(d, CL_DRIVER_VERSION);
            CL_CHECK(clGetDeviceInfo(d, CL_DEVICE_TYPE, sizeof di.type, &di.type, nullptr));
            CL_CHECK(clGetDeviceInfo(d, CL_DEVICE_GLOBAL_MEM_SIZE, sizeof di.global_mem, &di.global_mem, nullptr));
            CL_CHECK(clGetDeviceInfo(d, CL_DEVICE_MAX_MEM_ALLOC_SIZE, sizeof di.max_alloc, &di.max_alloc, nullptr));
            CL_CHECK(clGetDeviceInfo(d, CL_DEVICE_MAX_COMPUTE_UNITS, sizeof di.compute_units, &di.compute_units, nullptr));
            CL_CHECK(clGetDeviceInfo(d, CL_DEVICE_MAX_WORK_GROUP_SIZE, sizeof di.max_work_group, &di.max_work_group, nullptr));
            CL_CHECK(clGetDeviceInfo(d, CL_DEVICE_LOCAL_MEM_SIZE, sizeof di.local_mem, &di.local_mem, nullptr));
            out.push_back(di);
        }
    }
    if (out.empty()) throw InputError("no OpenCL device found on any platform");
    return out;
}

std::vector<int> parse_device_list(const std::string& spec, int count) {
    std::vector<int> out;
    if (spec == "all") {
        for (int i = 0; i < count; ++i) out.push_back(i);
        return out;
    }
    std::stringstream ss(spec);
    std::string tok;
    while (std::getline(ss, tok, ',')) {
        char* end = nullptr;
        long v = std::strtol(tok.c_str(), &end, 10);
        if (tok.empty() || *end || v < 0 || v >= count)
            throw InputError("--device '" + spec + "': no device " + tok + " (there are " + std::to_string(count) +
                             "; see 'mlt devices')");
        out.push_back((int)v);
    }
    return out;
}

Program::~Program() {
    for (auto& k : kernels_) clReleaseKernel(k.second);
    if (prog_) clReleaseProgram(prog_);
}

cl_kernel Program::kernel(const std::string& name) {
    auto it = kernels_.find(name);
    if (it != kernels_.end()) return it->second;
    cl_int err = 0;
    cl_kernel k = clCreateKernel(prog_, name.c_str(), &err);
    if (err != CL_SUCCESS) throw_cl_error(err, ("clCreateKernel(" + name + ")").c_str(), __FILE__, __LINE__);
    kernels_[name] = k;
    return k;
}

Device::Device(const DeviceInfo& info, int threads) : info_(info) {
    cl_int err = 0;
    if (threads > 0) {
        if (!(info.type & CL_DEVICE_TYPE_CPU))
            throw InputError("--threads " + std::to_string(threads) + ": " + info.name +
                             " is not a CPU device (--threads limits CPU devices)");
        if ((cl_uint)threads > info.compute_units)
            throw InputError("--threads " + std::to_string(threads) + ": " + info.name + " has " +
                             std::to_string(info.compute_units) + " compute units");
        if ((cl_uint)threads < info.compute_units) {
            // OpenCL 1.2 device fission: one sub-device of `threads` compute units
            const cl_device_partition_property part[] = {CL_DEVICE_PARTITION_BY_COUNTS, (cl_device_partition_property)threads,
                                                         CL_DEVICE_PARTITION_BY_COUNTS_LIST_END, 0};
            cl_device_id sub = nullptr;
            cl_uint n = 0;
            err = clCreateSubDevices(info.id, part, 1, &sub, &n);
            if (err != CL_SUCCESS || n != 1)
                throw InputError("--threads " + std::to_string(threads) + ": " + info.name +
                                 " cannot be partitioned (clCreateSubDevices: " + std::to_string(err) + ")");
            sub_device_ = sub;
            info_.id = sub;
            info_.compute_units = (cl_uint)threads;
            info_.name += " (" + std::to_string(threads) + " of " + std::to_string(info.compute_units) + " compute units)";
        }
    }
    cl_context_properties props[] = {CL_CONTEXT_PLATFORM, (cl_context_properties)info.platform, 0};
    try {
        ctx_ = clCreateContext(props, 1, &info_.id, nullptr, nullptr, &err);
        CL_CHECK(err);
        queue_ = clCreateCommandQueue(ctx_, info_.id, CL_QUEUE_PROFILING_ENABLE, &err);
        CL_CHECK(err);
    } catch (...) {  // the destructor does not run for a constructor that throws
        if (ctx_) clReleaseContext(ctx_);
        if (sub_device_) clReleaseDevice(sub_device_);
        throw;
    }
}

Device::~Device() {
    programs_.clear();
    if (queue_) clReleaseCommandQueue(queue_);
    if (ctx_) clReleaseContext(ctx_);
    if (sub_device_) clReleaseDevice(sub_device_);
}

std::string program_cache_dir() {
    namespace fs = std::filesystem;
    std::string dir;
    if (const char* d = std::getenv("MLT_CACHE_DIR")) dir = d;
    else if (const char* x = std::getenv("XDG_CACHE_HOME")) dir = std::string(x) + "/mlt";
    else if (const char* h = std::getenv("HOME")) dir = std::string(h) + "/.cache/mlt";
    if (dir.empty()) return dir;
    std::error_code ec;
    fs::create_directories(dir, ec);
    return ec ? std::string() : dir;
}

static unsigned long long fnv1a(const std::string& s) {
    unsigned long long h = 1469598103934665603ull;
    for (unsigned char c : s) { h ^= c; h *= 1099511628211ull; }
    return h;
}

static std::string build_log(cl_program p, cl_device_id d) {
    size_t n = 0;
    clGetProgramBuildInfo(p, d, CL_PROGRAM_BUILD_LOG, 0, nullptr, &n);
    std::string log(n, '\0');
    clGetProgramBuildInfo(p, d, CL_PROGRAM_BUILD_LOG, n, log.data(), nullptr);
    while (!log.empty() && (log.back() == '\0' || log.back() == '\n')) log.pop_back();
    return log;
}

Program& Device::program(const std::string& main_file, const std::string& defines, BuildStats* stats) {
    std::string mem_key = main_file + "|" + defines;
    auto it = programs_.find(mem_key);
    if (it != programs_.end()) {
        if (stats) { *stats = BuildStats(); stats->from_cache = true; stats->key = mem_key; }
        return *it->second;
    }
    auto t0 = std::chrono::steady_clock::now();
    std::string src = resolve_kernel_source(main_file);
    // No -cl-fast-relaxed-math (it implies finite math, and the NaN/Inf guards
    // must survive) and no -cl-mad-enable (watertight edge tests need exact products).
    std::string options = "-cl-std=CL1.2 " + defines;
    char hex[32];
    std::snprintf(hex, sizeof hex, "%016llx",
                  fnv1a(info_.platform_name + "|" + info_.name + "|" + info_.driver + "|" + options + "|" + src));
    // PoCL caches built programs itself (POCL_CACHE_DIR), and asking it for a binary makes it
    // compile every kernel of the program for any work-group size first, on top of the
    // specialised compile at each kernel's first launch: with our cache a cold 16x16 render of
    // the Cornell box took 22.0 s (pssmlt) and 26.6 s (mlt), without it 10.6 s and 13.2 s. So
    // on PoCL ours is left out (MLT_OWN_CACHE=1 keeps it: the test of our cache).
    const char* own = std::getenv("MLT_OWN_CACHE");
    const bool force_own = own && std::string(own) == "1";
    const bool driver_cache =
        !force_own && info_.platform_name.find("Portable Computing Language") != std::string::npos;
    std::string cache_dir = driver_cache ? std::string() : program_cache_dir();
    std::string cache_file = cache_dir.empty() ? "" : cache_dir + "/" + hex + ".bin";

    cl_program prog = nullptr;
    bool cached = false;
    if (!cache_file.empty()) {
        std::ifstream f(cache_file, std::ios::binary);
        if (f) {
            std::vector<unsigned char> bin((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
            const unsigned char* bp = bin.data();
            size_t bn = bin.size();
            cl_int st = 0, err = 0;
            prog = clCreateProgramWithBinary(ctx_, 1, &info_.id, &bn, &bp, &st, &err);
            if (err != CL_SUCCESS || st != CL_SUCCESS ||
                clBuildProgram(prog, 1, &info_.id, options.c_str(), nullptr, nullptr) != CL_SUCCESS) {
                if (prog) clReleaseProgram(prog);
                prog = nullptr;  // stale or foreign binary: rebuild from source
            } else {
                cached = true;
            }
        }
    }
    if (!prog) {
        const char* s = src.c_str();
        size_t n = src.size();
        cl_int err = 0;
        prog = clCreateProgramWithSource(ctx_, 1, &s, &n, &err);
        CL_CHECK(err);
        err = clBuildProgram(prog, 1, &info_.id, options.c_str(), nullptr, nullptr);
        if (err != CL_SUCCESS) {
            std::string log = build_log(prog, info_.id);
            clReleaseProgram(prog);
            throw DeviceError("kernel program '" + main_file + "' failed to build on " + info_.name + " (" +
                                  cl_error_name(err) + ") with options '" + options + "':\n" + log,
                              err);
        }
        if (!cache_file.empty()) {
            size_t bn = 0;
            if (clGetProgramInfo(prog, CL_PROGRAM_BINARY_SIZES, sizeof bn, &bn, nullptr) == CL_SUCCESS && bn > 0) {
                std::vector<unsigned char> bin(bn);
                unsigned char* bp = bin.data();
                if (clGetProgramInfo(prog, CL_PROGRAM_BINARIES, sizeof bp, &bp, nullptr) == CL_SUCCESS) {
                    // a name no other process or thread uses: processes sharing the
                    // cache build the same program at once (std::rand() unseeded gave them all one name)
                    static std::atomic<unsigned> writes{0};
                    std::string tmp = cache_file + ".tmp" + std::to_string((long)::getpid()) + "_" +
                                      std::to_string(writes++);
                    {
                        std::ofstream f(tmp, std::ios::binary);
                        f.write((const char*)bin.data(), (std::streamsize)bn);
                    }
                    std::error_code ec;
                    std::filesystem::rename(tmp, cache_file, ec);
                }
            }
        }
    }
    double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (stats) { stats->seconds = secs; stats->from_cache = cached; stats->driver_cache = driver_cache; stats->key = hex; }
    auto& slot = programs_[mem_key];
    slot = std::make_unique<Program>(prog);
    return *slot;
}

Buffer Device::alloc(size_t bytes, const void* init, const char* what, cl_mem_flags flags) {
    size_t n = bytes == 0 ? 16 : bytes;
    if (n > info_.max_alloc)
        throw DeviceError(std::string("buffer '") + what + "' needs " + std::to_string(n >> 20) + " MiB, more than " +
                              info_.name + "'s largest allocation (" + std::to_string(info_.max_alloc >> 20) + " MiB)",
                          CL_MEM_OBJECT_ALLOCATION_FAILURE);
    cl_int err = 0;
    if (init && bytes) flags |= CL_MEM_COPY_HOST_PTR;
    cl_mem m = clCreateBuffer(ctx_, flags, n, (init && bytes) ? const_cast<void*>(init) : nullptr, &err);
    if (err != CL_SUCCESS)
        throw DeviceError(std::string("out of device memory allocating buffer '") + what + "' (" +
                              std::to_string(n >> 20) + " MiB) on " + info_.name + ": " + cl_error_name(err),
                          err);
    Buffer b(m, n);
    if (!init || !bytes) fill_zero(b);
    return b;
}

void Device::write(const Buffer& b, const void* src, size_t bytes, size_t offset) {
    if (bytes) CL_CHECK(clEnqueueWriteBuffer(queue_, b.get(), CL_TRUE, offset, bytes, src, 0, nullptr, nullptr));
}
void Device::read(const Buffer& b, void* dst, size_t bytes, size_t offset) {
    if (bytes) CL_CHECK(clEnqueueReadBuffer(queue_, b.get(), CL_TRUE, offset, bytes, dst, 0, nullptr, nullptr));
}
void Device::fill_zero(const Buffer& b) {
    cl_uint zero = 0;
    CL_CHECK(clEnqueueFillBuffer(queue_, b.get(), &zero, sizeof zero, 0, b.bytes() & ~size_t(3), 0, nullptr, nullptr));
}
void Device::finish() { CL_CHECK(clFinish(queue_)); }

size_t Device::preferred_local(cl_kernel k) {
    size_t mult = 1, maxwg = 1;
    CL_CHECK(clGetKernelWorkGroupInfo(k, info_.id, CL_KERNEL_PREFERRED_WORK_GROUP_SIZE_MULTIPLE, sizeof mult, &mult,
                                      nullptr));
    CL_CHECK(clGetKernelWorkGroupInfo(k, info_.id, CL_KERNEL_WORK_GROUP_SIZE, sizeof maxwg, &maxwg, nullptr));
    // A couple of warps/wavefronts on GPUs; on CPUs the multiple is the SIMD width.
    size_t local = mult * ((info_.type & CL_DEVICE_TYPE_GPU) ? 2 : 1);
    while (local > maxwg && local > 1) local /= 2;
    return local < 1 ? 1 : local;
}

double Device::run(cl_kernel k, size_t global, bool profile) {
    size_t local = preferred_local(k);
    size_t g = (global + local - 1) / local * local;
    cl_event ev = nullptr;
    CL_CHECK(clEnqueueNDRangeKernel(queue_, k, 1, nullptr, &g, &local, 0, nullptr, profile ? &ev : nullptr));
    if (!profile) return 0.0;
    CL_CHECK(clWaitForEvents(1, &ev));
    cl_ulong a = 0, b = 0;
    CL_CHECK(clGetEventProfilingInfo(ev, CL_PROFILING_COMMAND_START, sizeof a, &a, nullptr));
    CL_CHECK(clGetEventProfilingInfo(ev, CL_PROFILING_COMMAND_END, sizeof b, &b, nullptr));
    clReleaseEvent(ev);
    return (double)(b - a) * 1e-9;
}

}  // namespace mlt
