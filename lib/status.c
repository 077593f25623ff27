/* status.c - the one table of status strings (after zstd's error_private.c), the names of
 * OpenCL error codes, and the last error of a context (the detail behind MCT_CHECK, MCT_TRY
 * and MCT_CL). */
#include "internal.h"

#include <stdio.h>

const char *mct_status_string(mct_status s) {
    switch (s) {
    case MCT_OK: return "success";
    case MCT_ERR_INVALID_ARG: return "invalid argument";
    case MCT_ERR_NOMEM: return "out of memory";
    case MCT_ERR_OVERFLOW: return "size overflow";
    case MCT_ERR_NO_DEVICE: return "no matching OpenCL device";
    case MCT_ERR_NO_FP64: return "OpenCL device has no fp64 (cl_khr_fp64)";
    case MCT_ERR_BUILD: return "OpenCL program build failed";
    case MCT_ERR_OPENCL: return "OpenCL call failed";
    case MCT_ERR_LAPACK: return "LAPACK routine failed";
    case MCT_ERR_RANK: return "requested rank larger than the mode allows";
    case MCT_ERR_IO: return "kernel source could not be read";
    }
    return "unknown status";
}

#define MCT_STR2(x) #x
#define MCT_STR(x) MCT_STR2(x)
const char *mct_version_string(void) {
    return MCT_STR(MCT_VERSION_MAJOR) "." MCT_STR(MCT_VERSION_MINOR) "." MCT_STR(MCT_VERSION_PATCH);
}

/* The table is packed by hand (clang-format would put one name a line). */
// clang-format off
const char *mct_cl_error_name(cl_int code) {
    switch (code) {
#define E(x) case x: return #x;
        E(CL_DEVICE_NOT_FOUND) E(CL_DEVICE_NOT_AVAILABLE) E(CL_COMPILER_NOT_AVAILABLE)
        E(CL_MEM_OBJECT_ALLOCATION_FAILURE) E(CL_OUT_OF_RESOURCES) E(CL_OUT_OF_HOST_MEMORY)
        E(CL_BUILD_PROGRAM_FAILURE) E(CL_INVALID_VALUE) E(CL_INVALID_PLATFORM) E(CL_INVALID_DEVICE)
        E(CL_INVALID_CONTEXT) E(CL_INVALID_COMMAND_QUEUE) E(CL_INVALID_MEM_OBJECT)
        E(CL_INVALID_BUILD_OPTIONS) E(CL_INVALID_PROGRAM) E(CL_INVALID_PROGRAM_EXECUTABLE)
        E(CL_INVALID_KERNEL_NAME) E(CL_INVALID_KERNEL) E(CL_INVALID_ARG_INDEX)
        E(CL_INVALID_ARG_VALUE) E(CL_INVALID_ARG_SIZE) E(CL_INVALID_KERNEL_ARGS)
        E(CL_INVALID_WORK_DIMENSION) E(CL_INVALID_WORK_GROUP_SIZE) E(CL_INVALID_WORK_ITEM_SIZE)
        E(CL_INVALID_GLOBAL_OFFSET) E(CL_INVALID_BUFFER_SIZE) E(CL_INVALID_GLOBAL_WORK_SIZE)
#undef E
    case -1001: return "CL_PLATFORM_NOT_FOUND_KHR"; /* cl_khr_icd, from the ICD loader */
    default: return "unknown OpenCL error";
    }
}
// clang-format on

mct_status mct_cl_status(cl_int code) {
    return code == CL_OUT_OF_HOST_MEMORY || code == CL_MEM_OBJECT_ALLOCATION_FAILURE ||
                   code == CL_OUT_OF_RESOURCES
               ? MCT_ERR_NOMEM
               : MCT_ERR_OPENCL;
}

mct_status mct_fail(mct_context *ctx, mct_status status, const char *fmt, ...) {
    if (ctx) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(ctx->err, sizeof ctx->err, fmt, ap);
        va_end(ap);
    }
    return status;
}

void mct_clear_error(mct_context *ctx) {
    if (ctx) ctx->err[0] = '\0';
}

const char *mct_context_last_error(const mct_context *ctx) { return ctx ? ctx->err : ""; }

int mct_mul_overflows(size_t a, size_t b, size_t *out) {
    if (a != 0 && b > SIZE_MAX / a) return 1;
    *out = a * b;
    return 0;
}

int mct_bytes_overflow(size_t rows, size_t cols, size_t elem, size_t *bytes) {
    size_t n, b;
    if (mct_mul_overflows(rows, cols, &n) || mct_mul_overflows(n, elem, &b)) return 1;
    *bytes = b;
    return 0;
}
