#include "error.h"

#include <CL/cl.h>

#include <cstdio>

namespace mlt {

const char* cl_error_name(int code) {
    switch (code) {
#define E(x) case x: return #x;
        E(CL_DEVICE_NOT_FOUND) E(CL_DEVICE_NOT_AVAILABLE) E(CL_COMPILER_NOT_AVAILABLE)
        E(CL_MEM_OBJECT_ALLOCATION_FAILURE) E(CL_OUT_OF_RESOURCES) E(CL_OUT_OF_HOST_MEMORY)
        E(CL_BUILD_PROGRAM_FAILURE) E(CL_INVALID_VALUE) E(CL_INVALID_DEVICE) E(CL_INVALID_CONTEXT)
        E(CL_INVALID_COMMAND_QUEUE) E(CL_INVALID_MEM_OBJECT) E(CL_INVALID_BINARY)
        E(CL_INVALID_BUILD_OPTIONS) E(CL_INVALID_PROGRAM) E(CL_INVALID_PROGRAM_EXECUTABLE)
        E(CL_INVALID_KERNEL_NAME) E(CL_INVALID_KERNEL) E(CL_INVALID_ARG_INDEX)
        E(CL_INVALID_ARG_VALUE) E(CL_INVALID_ARG_SIZE) E(CL_INVALID_KERNEL_ARGS)
        E(CL_INVALID_WORK_DIMENSION) E(CL_INVALID_WORK_GROUP_SIZE) E(CL_INVALID_WORK_ITEM_SIZE)
        E(CL_INVALID_GLOBAL_OFFSET) E(CL_INVALID_EVENT_WAIT_LIST) E(CL_INVALID_OPERATION)
        E(CL_INVALID_BUFFER_SIZE) E(CL_INVALID_GLOBAL_WORK_SIZE) E(CL_INVALID_PLATFORM)
        E(CL_PROFILING_INFO_NOT_AVAILABLE)
#undef E
        case -1001: return "CL_PLATFORM_NOT_FOUND_KHR (no OpenCL platform installed)";
        default: return "unknown OpenCL error";
    }
}

void throw_cl_error(int code, const char* call, const char* file, int line) {
    char buf[512];
    std::snprintf(buf, sizeof buf, "OpenCL error %s (%d) in %s at %s:%d", cl_error_name(code), code, call, file,
                  line);
    throw DeviceError(buf, code);
}

void check_failed(const char* cond, const char* file, int line, const std::string& msg) {
    char buf[512];
    std::snprintf(buf, sizeof buf, "internal check failed: %s (%s) at %s:%d", cond, msg.c_str(), file, line);
    throw std::logic_error(buf);
}

}  // namespace mlt
