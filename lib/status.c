/* status.c - the one table of status strings (after zstd's error_private.c). */
#include "internal.h"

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

int mct_mul_overflows(size_t a, size_t b, size_t *out) {
    if (a != 0 && b > SIZE_MAX / a) return 1;
    *out = a * b;
    return 0;
}
