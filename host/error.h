// error.h: the three kinds of error (STYLE.md 9). Bad input throws InputError
// with where it came from; broken invariants use MLT_CHECK; OpenCL calls use
// CL_CHECK, which names the call, file and line.
#pragma once
#include <stdexcept>
#include <string>

namespace mlt {

// Bad input or an unusable environment: printed as one line, non-zero exit.
struct InputError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// An OpenCL failure: code kept so callers can tell out-of-memory apart.
struct DeviceError : std::runtime_error {
    int code;
    DeviceError(const std::string& what, int c) : std::runtime_error(what), code(c) {}
};

const char* cl_error_name(int code);
[[noreturn]] void throw_cl_error(int code, const char* call, const char* file, int line);
[[noreturn]] void check_failed(const char* cond, const char* file, int line, const std::string& msg);

}  // namespace mlt

#define CL_CHECK(call)                                                        \
    do {                                                                      \
        cl_int cl_check_err_ = (call);                                        \
        if (cl_check_err_ != CL_SUCCESS)                                      \
            ::mlt::throw_cl_error(cl_check_err_, #call, __FILE__, __LINE__);  \
    } while (0)

#define MLT_CHECK(cond, msg)                                                  \
    do {                                                                      \
        if (!(cond)) ::mlt::check_failed(#cond, __FILE__, __LINE__, (msg));   \
    } while (0)
