/* bench_kernels.c - mode-n products and Gram kernels (OpenCL) against OpenBLAS on the same data.
 *
 * Usage: bench_kernels [reps]. Prints, per shape and mode, the best-of-reps time of
 * our kernel (device buffers, clFinish included) and of cblas_dgemm / cblas_dsyrk on
 * the same data in the same run, the ratio ours/theirs, and GFLOP/s and GB/s against
 * this machine's measured memory bandwidth (a copy of 512 MiB) and dgemm peak
 * (OpenBLAS 2000^3). Not a test: run it by hand or from benchmarks/run_all.sh.
 */
#define _POSIX_C_SOURCE 200809L
#include "internal.h"

#include "bench_util.h"

#include <cblas.h>
#include <string.h>

static double *rnd(size_t n) {
    double *a = malloc(n * sizeof(double));
    uint64_t s = 88172645463325252ull;
    for (size_t k = 0; k < n; k++) a[k] = xorshift(&s);
    return a;
}

#define BEST(reps, out, stmt)                                                                      \
    do {                                                                                           \
        out = 1e30;                                                                                \
        for (int r_ = 0; r_ < (reps); r_++) {                                                      \
            double t0_ = now();                                                                    \
            stmt;                                                                                  \
            double t1_ = now() - t0_;                                                              \
            if (t1_ < out) out = t1_;                                                              \
        }                                                                                          \
    } while (0)

static double g_bw, g_peak;

static void machine(void) {
    size_t n = (size_t)64 << 20; /* 512 MiB */
    double *a = rnd(n), *b = malloc(n * sizeof(double)), t;
    memcpy(b, a, n * sizeof(double));
    BEST(3, t, memcpy(b, a, n * sizeof(double)));
    g_bw = 2.0 * (double)n * 8 / t / 1e9; /* read + write */
    free(a);
    free(b);
    size_t m = 2000;
    double *x = rnd(m * m), *y = rnd(m * m), *z = malloc(m * m * sizeof(double));
    BEST(3, t,
         cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)m, (int)m, (int)m, 1.0, x,
                     (int)m, y, (int)m, 0.0, z, (int)m));
    g_peak = 2.0 * (double)m * m * m / t / 1e9;
    free(x);
    free(y);
    free(z);
    printf("machine: memory bandwidth (memcpy, read+write) %.1f GB/s; OpenBLAS dgemm 2000^3 %.1f "
           "GFLOP/s (%d threads)\n",
           g_bw, g_peak, openblas_get_num_threads());
}

static void line(const char *what, double ours, double theirs, double flops, double bytes) {
    printf("  %-34s ours %9.3f ms  openblas %9.3f ms  ratio %6.2f  | ours %6.1f GFLOP/s (%4.1f%% "
           "of dgemm peak) %6.1f GB/s (%4.1f%% of bw)\n",
           what, ours * 1e3, theirs * 1e3, ours / theirs, flops / ours / 1e9,
           100 * flops / ours / 1e9 / g_peak, bytes / ours / 1e9, 100 * bytes / ours / 1e9 / g_bw);
}

static void run_shape(mct_context *ctx, size_t m, size_t n, size_t t, int reps) {
    size_t shape[3] = {m, n, t}, total = m * n * t;
    printf("shape %zu x %zu x %zu (%.1f MB)\n", m, n, t, (double)total * 8 / 1e6);
    double *x = rnd(total);
    cl_mem xb, yb, ub, gb;
    mct_buffer(ctx, total * sizeof(double), x, &xb);
    for (size_t mode = 0; mode < 3; mode++) {
        size_t a, i, b;
        mct_view3(shape, 3, mode, &a, &i, &b);
        /* mode product with a rank-sized factor: J = min(I, 30) rows, as in a HOSVD core step */
        size_t j = i < 30 ? i : 30;
        double *u = rnd(j * i), *y = malloc(a * j * b * sizeof(double)), to, tb;
        mct_buffer(ctx, j * i * sizeof(double), u, &ub);
        mct_buffer(ctx, a * j * b * sizeof(double), NULL, &yb);
        mct_dev_mode_product(ctx, xb, a, i, b, ub, j, yb);
        clFinish(ctx->queue);
        BEST(reps, to, (mct_dev_mode_product(ctx, xb, a, i, b, ub, j, yb), clFinish(ctx->queue)));
        if (b == 1)
            BEST(reps, tb,
                 cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasTrans, (int)a, (int)j, (int)i, 1.0,
                             x, (int)i, u, (int)i, 0.0, y, (int)j));
        else
            BEST(reps, tb,
                 for (size_t s = 0; s < a; s++) cblas_dgemm(
                     CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)j, (int)b, (int)i, 1.0, u,
                     (int)i, x + s * i * b, (int)b, 0.0, y + s * j * b, (int)b));
        char what[96];
        snprintf(what, sizeof what, "mode-%zu product (%zu -> %zu rows)", mode, i, j);
        line(what, to, tb, 2.0 * (double)a * j * b * i, 8.0 * ((double)total + (double)a * j * b));
        clReleaseMemObject(ub);
        clReleaseMemObject(yb);
        free(u);
        free(y);
        /* Gram of the unfolding, for modes whose Gram is small; the T-mode uses fibre products */
        if (mode < 2) {
            double *g = malloc(i * i * sizeof(double));
            mct_buffer(ctx, i * i * sizeof(double), NULL, &gb);
            mct_dev_unfolding_gram(ctx, xb, a, i, b, gb);
            clFinish(ctx->queue);
            BEST(reps, to, (mct_dev_unfolding_gram(ctx, xb, a, i, b, gb), clFinish(ctx->queue)));
            BEST(reps, tb,
                 for (size_t s = 0; s < a; s++)
                     cblas_dsyrk(CblasRowMajor, CblasUpper, CblasNoTrans, (int)i, (int)b, 1.0,
                                 x + s * i * b, (int)b, s ? 1.0 : 0.0, g, (int)i));
            snprintf(what, sizeof what, "mode-%zu unfolding Gram (%zu x %zu)", mode, i, i);
            line(what, to, tb, (double)a * i * i * b, 8.0 * (double)total);
            clReleaseMemObject(gb);
            free(g);
        } else {
            size_t f = a;
            double *g = malloc(f * f * sizeof(double));
            mct_buffer(ctx, f * f * sizeof(double), NULL, &gb);
            mct_dev_contract_nt(ctx, xb, f, 0, xb, f, 0, i, 1, 1, gb, f);
            clFinish(ctx->queue);
            BEST(reps, to,
                 (mct_dev_contract_nt(ctx, xb, f, 0, xb, f, 0, i, 1, 1, gb, f),
                  clFinish(ctx->queue)));
            BEST(reps, tb,
                 cblas_dsyrk(CblasRowMajor, CblasUpper, CblasNoTrans, (int)f, (int)i, 1.0, x,
                             (int)i, 0.0, g, (int)f));
            snprintf(what, sizeof what, "mode-2 fibre Gram (%zu x %zu)", f, f);
            line(what, to, tb, (double)f * f * i, 8.0 * (double)total);
            clReleaseMemObject(gb);
            free(g);
        }
    }
    clReleaseMemObject(xb);
    free(x);
}

int main(int argc, char **argv) {
    long reps = 5;
    if (argc > 1 && (argc > 2 || !parse_count(argv[1], 1, 1000, &reps))) {
        fprintf(stderr, "usage: %s [repetitions, 1..1000; default 5] (got '%s')\n", argv[0],
                argv[1]);
        return 2;
    }
    mct_context *ctx = bench_context();
    mct_device_info info;
    mct_context_device_info(ctx, &info);
    printf("device: %s / %s / %s, %u compute units\n", info.platform, info.device, info.version,
           info.compute_units);
    machine();
    run_shape(ctx, 10, 3, 18000, (int)reps);
    run_shape(ctx, 100, 20, 18000, (int)reps);
    mct_context_destroy(ctx);
    return 0;
}
