/* test_context.c - device choice, overrides, device info, build failures, status strings. */
#define _POSIX_C_SOURCE 200809L
#include "testutil.h"

#include <sys/stat.h>
#include <unistd.h>

static void write_file(const char *path, const char *text) {
    FILE *f = fopen(path, "w");
    fputs(text, f);
    fclose(f);
}

/* default: first device with fp64, its info, and the device list that includes it */
static void default_device(mct_device_info *info) {
    char detail[4096];
    mct_context *ctx = NULL;
    CHECK(mct_context_create(NULL, &ctx, detail, sizeof detail) == MCT_OK, "default: %s", detail);
    CHECK(mct_context_device_info(ctx, info) == MCT_OK, "device info");
    CHECK(strlen(info->platform) > 0 && strlen(info->device) > 0, "names");
    CHECK(strstr(info->version, "OpenCL") == info->version, "version '%s'", info->version);
    CHECK(info->compute_units >= 1 && info->global_mem_bytes > 0, "units and memory");
    CHECK(strcmp(mct_context_last_error(ctx), "") == 0, "no error after create");
    printf("device: %s / %s / %s\n", info->platform, info->device, info->version);

    /* the listed devices include the chosen one */
    size_t count = 0;
    CHECK(mct_list_devices(NULL, 0, &count) == MCT_OK && count >= 1, "count %zu", count);
    mct_device_info *all = calloc(count, sizeof *all);
    size_t count2 = 0;
    CHECK(mct_list_devices(all, count, &count2) == MCT_OK && count2 == count, "list");
    int found = 0;
    for (size_t k = 0; k < count; k++) found |= strcmp(all[k].device, info->device) == 0;
    CHECK(found, "chosen device is listed");
    free(all);
    CHECK(mct_list_devices(NULL, 1, &count) == MCT_ERR_INVALID_ARG, "list with NULL and cap 1");
    mct_context_destroy(ctx);
}

/* options select by substring, case-insensitive; the environment variable, and options
 * taking precedence over it */
static void device_choice(const mct_device_info *info) {
    char detail[4096];
    mct_context *ctx = NULL;
    mct_context_options o = mct_context_options_default();
    char sub[8] = {0};
    memcpy(sub, info->device, 3);
    for (char *p = sub; *p; p++) *p = (char)(*p >= 'a' && *p <= 'z' ? *p - 32 : *p);
    o.device = sub;
    CHECK(mct_context_create(&o, &ctx, detail, sizeof detail) == MCT_OK, "device '%s': %s", sub,
          detail);
    mct_context_destroy(ctx);
    ctx = NULL;
    o.device = "no-such-device-xyz";
    mct_status s = mct_context_create(&o, &ctx, detail, sizeof detail);
    CHECK(s == MCT_ERR_NO_DEVICE && ctx == NULL, "missing device -> %s", mct_status_string(s));
    CHECK(strstr(detail, "no-such-device-xyz") != NULL, "detail names the request: %s", detail);

    setenv("MCT_DEVICE", "nowhere:nothing", 1);
    s = mct_context_create(NULL, &ctx, detail, sizeof detail);
    CHECK(s == MCT_ERR_NO_DEVICE, "MCT_DEVICE mismatch -> %s", mct_status_string(s));
    o.device = sub;
    s = mct_context_create(&o, &ctx, detail, sizeof detail);
    CHECK(s == MCT_OK, "options override MCT_DEVICE: %s", detail);
    mct_context_destroy(ctx);
    unsetenv("MCT_DEVICE");
}

/* a kernel folder that is missing, then one whose kernel does not compile, then the source
 * tree's */
static void kernel_folders(void) {
    char detail[4096];
    mct_context *ctx = NULL;
    mct_status s;
    char dir[] = "/tmp/mct_kernels_XXXXXX";
    CHECK(mkdtemp(dir) != NULL, "mkdtemp");
    mct_context_options o = mct_context_options_default();
    o.kernel_dir = "/nonexistent/kernels";
    CHECK(mct_context_create(&o, &ctx, detail, sizeof detail) == MCT_OK, "create with kernel_dir");
    const size_t shape[2] = {3, 4};
    double x[12] = {0}, y[12];
    s = mct_unfold(ctx, x, shape, 2, 0, MCT_UNFOLD_NUMPY, y);
    CHECK(s == MCT_ERR_IO, "missing kernel dir -> %s", mct_status_string(s));
    CHECK(strstr(mct_context_last_error(ctx), "/nonexistent/kernels") != NULL, "detail: %s",
          mct_context_last_error(ctx));
    mct_context_destroy(ctx);
    ctx = NULL;

    char path[256];
    snprintf(path, sizeof path, "%s/common.cl", dir);
    write_file(path, "#pragma OPENCL EXTENSION cl_khr_fp64 : enable\ntypedef double real;\n");
    snprintf(path, sizeof path, "%s/unfold.cl", dir);
    write_file(path,
               "__kernel void unfold_permute(__global real *a) { a[0] = undeclared_name; }\n");
    o.kernel_dir = dir;
    CHECK(mct_context_create(&o, &ctx, detail, sizeof detail) == MCT_OK, "create with bad dir");
    s = mct_unfold(ctx, x, shape, 2, 0, MCT_UNFOLD_NUMPY, y);
    CHECK(s == MCT_ERR_BUILD, "bad kernel -> %s", mct_status_string(s));
    const char *e = mct_context_last_error(ctx);
    CHECK(strstr(e, "clBuildProgram(unfold)") != NULL && strstr(e, "-11") != NULL,
          "detail has the call and code: %s", e);
    CHECK(strstr(e, "undeclared_name") != NULL, "detail has the build log: %s", e);
    mct_context_destroy(ctx);
    ctx = NULL;
    snprintf(path, sizeof path, "%s/common.cl", dir);
    unlink(path);
    snprintf(path, sizeof path, "%s/unfold.cl", dir);
    unlink(path);
    rmdir(dir);

    o.kernel_dir = MCT_SOURCE_KERNELS;
    CHECK(mct_context_create(&o, &ctx, detail, sizeof detail) == MCT_OK, "source kernel dir");
    double xs[12];
    for (int k = 0; k < 12; k++) xs[k] = k;
    CHECK_OK(ctx, mct_unfold(ctx, xs, shape, 2, 1, MCT_UNFOLD_NUMPY, y));
    CHECK(y[1] == 4 && y[3] == 1 && y[4] == 5, "transpose via kernel dir");
    mct_context_destroy(ctx);
}

/* status strings: one per code, never NULL */
static void status_strings(void) {
    for (int c = 0; c >= -10; c--) {
        const char *t = mct_status_string((mct_status)c);
        CHECK(t && strlen(t) > 0 && strcmp(t, "unknown status") != 0, "string for %d", c);
        for (int d = c + 1; d <= 0; d++)
            CHECK(strcmp(t, mct_status_string((mct_status)d)) != 0, "%d and %d share text", c, d);
    }
    CHECK(strcmp(mct_status_string((mct_status)-999), "unknown status") == 0, "unknown code");
    CHECK(strcmp(mct_version_string(), "0.1.0") == 0, "version %s", mct_version_string());
    mct_context_destroy(NULL); /* accepts NULL */
    CHECK(strcmp(mct_context_last_error(NULL), "") == 0, "last_error(NULL)");
}

int main(void) {
    mct_device_info info;
    default_device(&info);
    device_choice(&info);
    kernel_folders();
    status_strings();
    return test_report("test_context");
}
