/* context.c - OpenCL platform and device choice, device info, the context and its queue. */
#include "internal.h"

#include <ctype.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

mct_context_options mct_context_options_default(void) {
    mct_context_options o = {NULL, NULL, NULL};
    return o;
}

/* case-insensitive substring test; an empty needle matches */
static int contains_ci(const char *hay, const char *needle) {
    if (!needle || !*needle) return 1;
    size_t n = strlen(needle);
    for (; *hay; hay++) {
        size_t k = 0;
        while (k < n && hay[k] &&
               tolower((unsigned char)hay[k]) == tolower((unsigned char)needle[k]))
            k++;
        if (k == n) return 1;
    }
    return 0;
}

static void fill_info(cl_platform_id p, cl_device_id d, mct_device_info *info) {
    memset(info, 0, sizeof *info);
    clGetPlatformInfo(p, CL_PLATFORM_NAME, sizeof info->platform - 1, info->platform, NULL);
    clGetDeviceInfo(d, CL_DEVICE_NAME, sizeof info->device - 1, info->device, NULL);
    clGetDeviceInfo(d, CL_DEVICE_VERSION, sizeof info->version - 1, info->version, NULL);
    clGetDeviceInfo(d, CL_DRIVER_VERSION, sizeof info->driver - 1, info->driver, NULL);
    cl_uint cu = 0;
    cl_ulong mem = 0;
    cl_device_type type = 0;
    clGetDeviceInfo(d, CL_DEVICE_MAX_COMPUTE_UNITS, sizeof cu, &cu, NULL);
    clGetDeviceInfo(d, CL_DEVICE_GLOBAL_MEM_SIZE, sizeof mem, &mem, NULL);
    clGetDeviceInfo(d, CL_DEVICE_TYPE, sizeof type, &type, NULL);
    info->compute_units = cu;
    info->global_mem_bytes = (size_t)mem;
    info->is_cpu = (type & CL_DEVICE_TYPE_CPU) != 0;
}

static int has_fp64(cl_device_id d) {
    cl_device_fp_config cfg = 0;
    if (clGetDeviceInfo(d, CL_DEVICE_DOUBLE_FP_CONFIG, sizeof cfg, &cfg, NULL) == CL_SUCCESS &&
        cfg != 0)
        return 1;
    char ext[8192] = {0};
    clGetDeviceInfo(d, CL_DEVICE_EXTENSIONS, sizeof ext - 1, ext, NULL);
    return strstr(ext, "cl_khr_fp64") != NULL;
}

#define MCT_MAX_PLATFORMS 16
#define MCT_MAX_DEVICES 64

/* The installed platforms (at most MCT_MAX_PLATFORMS) into plats; *rc the OpenCL status. */
static cl_uint platform_ids(cl_platform_id *plats, cl_int *rc) {
    cl_uint np = 0;
    *rc = clGetPlatformIDs(MCT_MAX_PLATFORMS, plats, &np);
    if (*rc != CL_SUCCESS) return 0;
    return np > MCT_MAX_PLATFORMS ? MCT_MAX_PLATFORMS : np;
}

/* Every device of platform p (at most MCT_MAX_DEVICES) into devs; 0 when it has none. */
static cl_uint device_ids(cl_platform_id p, cl_device_id *devs) {
    cl_uint nd = 0;
    if (clGetDeviceIDs(p, CL_DEVICE_TYPE_ALL, MCT_MAX_DEVICES, devs, &nd) != CL_SUCCESS) return 0;
    return nd > MCT_MAX_DEVICES ? MCT_MAX_DEVICES : nd;
}

mct_status mct_list_devices(mct_device_info *infos, size_t cap, size_t *count) {
    if (!count || (cap > 0 && !infos)) return MCT_ERR_INVALID_ARG;
    cl_platform_id plats[MCT_MAX_PLATFORMS];
    cl_int rc;
    *count = 0;
    cl_uint np = platform_ids(plats, &rc); /* none: an empty list */
    for (cl_uint p = 0; p < np; p++) {
        cl_device_id devs[MCT_MAX_DEVICES];
        cl_uint nd = device_ids(plats[p], devs);
        for (cl_uint d = 0; d < nd; d++) {
            if (*count < cap) fill_info(plats[p], devs[d], &infos[*count]);
            (*count)++;
        }
    }
    return MCT_OK;
}

static void set_detail(char *detail, size_t size, const char *msg) {
    if (detail && size) snprintf(detail, size, "%s", msg);
}

/* The request: options first, then MCT_DEVICE ("platform:device" or "device"). */
static const char *device_request(const mct_context_options *opts, char *plat, char *dev,
                                  size_t size) {
    const char *env = getenv("MCT_DEVICE");
    plat[0] = dev[0] = '\0';
    if (opts && ((opts->platform && *opts->platform) || (opts->device && *opts->device))) {
        snprintf(plat, size, "%s", opts->platform ? opts->platform : "");
        snprintf(dev, size, "%s", opts->device ? opts->device : "");
    } else if (env && *env) {
        const char *colon = strchr(env, ':');
        if (colon) {
            snprintf(plat, size, "%.*s", (int)(colon - env), env);
            snprintf(dev, size, "%s", colon + 1);
        } else {
            snprintf(dev, size, "%s", env);
        }
    }
    return env;
}

/* The first device with fp64 whose platform and device names contain want_plat and want_dev
 * into ctx->platform and ctx->device; the error says why there is none. */
static mct_status choose_device(mct_context *ctx, const char *want_plat, const char *want_dev,
                                const char *env) {
    mct_status st = MCT_OK;
    cl_platform_id plats[MCT_MAX_PLATFORMS];
    cl_int rc;
    cl_uint np = platform_ids(plats, &rc);
    MCT_CHECK(np == 0, MCT_ERR_NO_DEVICE,
              "clGetPlatformIDs: OpenCL error %d (%s): no OpenCL platform is installed "
              "(on Debian: apt-get install pocl-opencl-icd)",
              (int)rc, mct_cl_error_name(rc));
    int matched_without_fp64 = 0;
    char no_fp64_name[256] = "";
    for (cl_uint p = 0; p < np && !ctx->device; p++) {
        char pname[256] = {0};
        clGetPlatformInfo(plats[p], CL_PLATFORM_NAME, sizeof pname - 1, pname, NULL);
        if (!contains_ci(pname, want_plat)) continue;
        cl_device_id devs[MCT_MAX_DEVICES];
        cl_uint nd = device_ids(plats[p], devs);
        for (cl_uint d = 0; d < nd; d++) {
            char dname[256] = {0};
            clGetDeviceInfo(devs[d], CL_DEVICE_NAME, sizeof dname - 1, dname, NULL);
            if (!contains_ci(dname, want_dev)) continue;
            if (!has_fp64(devs[d])) {
                if (!matched_without_fp64) snprintf(no_fp64_name, sizeof no_fp64_name, "%s", dname);
                matched_without_fp64 = 1;
                continue;
            }
            ctx->platform = plats[p];
            ctx->device = devs[d];
            break;
        }
    }
    MCT_CHECK(!ctx->device && matched_without_fp64, MCT_ERR_NO_FP64,
              "device '%s' matches platform '%s' device '%s' but has no cl_khr_fp64", no_fp64_name,
              want_plat, want_dev);
    MCT_CHECK(!ctx->device, MCT_ERR_NO_DEVICE,
              "no OpenCL device matches platform '%s' device '%s' (MCT_DEVICE=%s); "
              "`mocaptensor info` lists the devices",
              want_plat, want_dev, env ? env : "(unset)");
cleanup:
    return st;
}

mct_status mct_context_create(const mct_context_options *opts, mct_context **out, char *detail,
                              size_t detail_size) {
    if (!out) {
        set_detail(detail, detail_size, "mct_context_create: out is NULL");
        return MCT_ERR_INVALID_ARG;
    }
    *out = NULL;
    mct_context *ctx = calloc(1, sizeof *ctx);
    if (!ctx) {
        set_detail(detail, detail_size, "mct_context_create: calloc failed");
        return MCT_ERR_NOMEM;
    }
    mct_status st = MCT_OK;
    char want_plat[256], want_dev[256];
    const char *env = device_request(opts, want_plat, want_dev, sizeof want_plat);
    const char *kdir = opts && opts->kernel_dir ? opts->kernel_dir : getenv("MCT_KERNEL_DIR");
    if (kdir && *kdir) snprintf(ctx->kernel_dir, sizeof ctx->kernel_dir, "%s", kdir);
    MCT_TRY(choose_device(ctx, want_plat, want_dev, env));
    fill_info(ctx->platform, ctx->device, &ctx->info);

    cl_int rc;
    cl_context_properties props[] = {CL_CONTEXT_PLATFORM, (cl_context_properties)ctx->platform, 0};
    ctx->cl = clCreateContext(props, 1, &ctx->device, NULL, NULL, &rc);
    MCT_CHECK(rc != CL_SUCCESS, MCT_ERR_OPENCL, "clCreateContext: OpenCL error %d (%s)", (int)rc,
              mct_cl_error_name(rc));
    /* clCreateCommandQueue is deprecated in 2.0 but is the 1.2 entry point that
     * every ICD has; we target 1.2 for portability (NVIDIA, PoCL, Intel). */
    ctx->queue = clCreateCommandQueue(ctx->cl, ctx->device, 0, &rc);
    MCT_CHECK(rc != CL_SUCCESS, MCT_ERR_OPENCL, "clCreateCommandQueue: OpenCL error %d (%s)",
              (int)rc, mct_cl_error_name(rc));
    /* OpenBLAS's first work buffer, while there is room (headroom.c); without room the first
     * LAPACK call fails with MCT_ERR_NOMEM instead */
    mct_blas_leave(mct_blas_enter(1));
    *out = ctx;
    ctx->err[0] = '\0';
    return MCT_OK;
cleanup:
    set_detail(detail, detail_size, ctx->err);
    mct_context_destroy(ctx);
    return st;
}

void mct_context_destroy(mct_context *ctx) {
    if (!ctx) return;
    mct_release_programs(ctx);
    if (ctx->queue) clReleaseCommandQueue(ctx->queue);
    if (ctx->cl) clReleaseContext(ctx->cl);
    free(ctx);
}

mct_status mct_context_device_info(const mct_context *ctx, mct_device_info *info) {
    if (!ctx || !info) return MCT_ERR_INVALID_ARG;
    *info = ctx->info;
    return MCT_OK;
}
