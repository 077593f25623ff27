/* kernels.c - the program cache (OpenCL programs built lazily, once per context, and their
 * kernels), device buffers and kernel launches.
 *
 * Each program is kernels/common.cl followed by one family file. Sources are
 * embedded at build time (cmake/embed_kernels.cmake); MCT_KERNEL_DIR or
 * mct_context_options.kernel_dir points at a folder to read instead, for
 * development. Compiled binaries are cached on disk by the OpenCL
 * implementation itself (PoCL: POCL_CACHE_DIR), so we keep no cache of our own.
 */
#include "internal.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    const char *name;
    const char *source;
} mct_embedded_kernel;
extern const mct_embedded_kernel mct_embedded_kernels[];

static const char *prog_file[MCT_PROG_COUNT] = {"unfold", "contract", "candidates", "secular"};

static const char *embedded(const char *name) {
    for (const mct_embedded_kernel *k = mct_embedded_kernels; k->name; k++)
        if (strcmp(k->name, name) == 0) return k->source;
    return NULL;
}

/* Read <dir>/<name>.cl into a malloc'd string. */
static char *read_file(const char *dir, const char *name, char *path, size_t pathsz) {
    snprintf(path, pathsz, "%s/%s.cl", dir, name);
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    char *buf = NULL;
    if (fseek(f, 0, SEEK_END) == 0) {
        long n = ftell(f);
        if (n >= 0 && fseek(f, 0, SEEK_SET) == 0 && (buf = malloc((size_t)n + 1))) {
            if (fread(buf, 1, (size_t)n, f) != (size_t)n) {
                free(buf);
                buf = NULL;
            } else {
                buf[n] = '\0';
            }
        }
    }
    fclose(f);
    return buf;
}

static mct_status build_program(mct_context *ctx, mct_prog_id id) {
    mct_status st = MCT_OK;
    char *owned[2] = {NULL, NULL};
    const char *src[2];
    const char *names[2] = {"common", prog_file[id]};
    char *log = NULL;
    cl_program prog = NULL;
    for (int k = 0; k < 2; k++) {
        if (ctx->kernel_dir[0]) {
            char path[1200];
            owned[k] = read_file(ctx->kernel_dir, names[k], path, sizeof path);
            MCT_CHECK(!owned[k], MCT_ERR_IO, "cannot read kernel source %s (MCT_KERNEL_DIR)", path);
            src[k] = owned[k];
        } else {
            src[k] = embedded(names[k]);
            MCT_CHECK(!src[k], MCT_ERR_BUILD, "kernel source %s.cl is not embedded", names[k]);
        }
    }
    cl_int rc;
    prog = clCreateProgramWithSource(ctx->cl, 2, src, NULL, &rc);
    MCT_CHECK(rc != CL_SUCCESS, MCT_ERR_OPENCL,
              "clCreateProgramWithSource(%s): OpenCL error %d (%s)", prog_file[id], (int)rc,
              mct_cl_error_name(rc));
    /* No fast-math flags: results are compared with LAPACK at 1e-12. */
    rc = clBuildProgram(prog, 1, &ctx->device, "-cl-std=CL1.2", NULL, NULL);
    if (rc != CL_SUCCESS) {
        size_t n = 0;
        clGetProgramBuildInfo(prog, ctx->device, CL_PROGRAM_BUILD_LOG, 0, NULL, &n);
        log = malloc(n + 1);
        if (log) {
            clGetProgramBuildInfo(prog, ctx->device, CL_PROGRAM_BUILD_LOG, n, log, NULL);
            log[n] = '\0';
        }
        MCT_CHECK(1, MCT_ERR_BUILD, "clBuildProgram(%s): %d (%s): %s", prog_file[id], (int)rc,
                  mct_cl_error_name(rc), log ? log : "(no build log)");
    }
    ctx->programs[id] = prog;
    prog = NULL;
cleanup:
    if (prog) clReleaseProgram(prog);
    free(log);
    free(owned[0]);
    free(owned[1]);
    return st;
}

mct_status mct_get_kernel(mct_context *ctx, mct_prog_id id, const char *name, cl_kernel *out) {
    mct_status st = MCT_OK;
    for (size_t k = 0; k < ctx->nkernels; k++)
        if (strcmp(ctx->kernels[k].name, name) == 0) {
            *out = ctx->kernels[k].kernel;
            return MCT_OK;
        }
    if (!ctx->programs[id]) MCT_TRY(build_program(ctx, id));
    MCT_CHECK(ctx->nkernels == MCT_MAX_KERNELS, MCT_ERR_OPENCL, "kernel cache is full");
    cl_int rc;
    cl_kernel k = clCreateKernel(ctx->programs[id], name, &rc);
    MCT_CHECK(rc != CL_SUCCESS, MCT_ERR_OPENCL, "clCreateKernel(%s): OpenCL error %d (%s)", name,
              (int)rc, mct_cl_error_name(rc));
    ctx->kernels[ctx->nkernels].name = name;
    ctx->kernels[ctx->nkernels].kernel = k;
    ctx->nkernels++;
    *out = k;
cleanup:
    return st;
}

void mct_release_programs(mct_context *ctx) {
    for (size_t k = 0; k < ctx->nkernels; k++) clReleaseKernel(ctx->kernels[k].kernel);
    ctx->nkernels = 0;
    for (int p = 0; p < MCT_PROG_COUNT; p++)
        if (ctx->programs[p]) {
            clReleaseProgram(ctx->programs[p]);
            ctx->programs[p] = NULL;
        }
}

mct_status mct_buffer(mct_context *ctx, size_t bytes, const void *host, cl_mem *out) {
    cl_int rc;
    *out = NULL;
    if (bytes == 0) bytes = sizeof(double); /* a zero-size buffer is an OpenCL error */
    cl_mem_flags fl = CL_MEM_READ_WRITE | (host ? CL_MEM_COPY_HOST_PTR : 0);
    *out = clCreateBuffer(ctx->cl, fl, bytes, (void *)host, &rc);
    if (rc != CL_SUCCESS)
        return mct_fail(ctx, rc == CL_INVALID_BUFFER_SIZE ? MCT_ERR_NOMEM : mct_cl_status(rc),
                        "clCreateBuffer(%zu bytes): OpenCL error %d (%s)", bytes, (int)rc,
                        mct_cl_error_name(rc));
    return MCT_OK;
}

mct_status mct_read(mct_context *ctx, cl_mem buf, size_t bytes, void *host) {
    mct_status st = MCT_OK;
    MCT_CL(clEnqueueReadBuffer(ctx->queue, buf, CL_TRUE, 0, bytes, host, 0, NULL, NULL));
cleanup:
    return st;
}

mct_status mct_write(mct_context *ctx, cl_mem buf, size_t bytes, const void *host) {
    mct_status st = MCT_OK;
    MCT_CL(clEnqueueWriteBuffer(ctx->queue, buf, CL_TRUE, 0, bytes, host, 0, NULL, NULL));
cleanup:
    return st;
}

mct_status mct_launch(mct_context *ctx, cl_kernel k, cl_uint dims, const size_t *global,
                      const size_t *local, const char *name) {
    for (cl_uint d = 0; d < dims; d++)
        if (global[d] == 0) return MCT_OK; /* nothing to do */
    cl_int rc = clEnqueueNDRangeKernel(ctx->queue, k, dims, NULL, global, local, 0, NULL, NULL);
    if (rc != CL_SUCCESS)
        return mct_fail(ctx, MCT_ERR_OPENCL, "clEnqueueNDRangeKernel(%s): OpenCL error %d (%s)",
                        name, (int)rc, mct_cl_error_name(rc));
    return MCT_OK;
}

mct_status mct_run_kernel(mct_context *ctx, mct_prog_id prog, const char *name,
                          const mct_kernel_arg *args, size_t nargs, cl_uint dims,
                          const size_t *global, const size_t *local) {
    mct_status st = MCT_OK;
    cl_kernel k;
    MCT_TRY(mct_get_kernel(ctx, prog, name, &k));
    for (size_t a = 0; a < nargs; a++) {
        cl_int rc = clSetKernelArg(k, (cl_uint)a, args[a].size, args[a].value);
        MCT_CHECK(rc != CL_SUCCESS, mct_cl_status(rc),
                  "clSetKernelArg(%s, %zu): OpenCL error %d (%s)", name, a, (int)rc,
                  mct_cl_error_name(rc));
    }
    MCT_TRY(mct_launch(ctx, k, dims, global, local, name));
cleanup:
    return st;
}
