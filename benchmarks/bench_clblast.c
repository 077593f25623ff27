/* bench_clblast.c - our Gram and product kernels against CLBlast (same device, same cl_mem
 * buffers) and OpenBLAS (host), at the HOSVD-at-scale shapes.
 *
 * Usage: bench_clblast [reps] (default 3). Built only where CLBlast is found
 * (benchmarks/CMakeLists.txt). For each operation it first checks every implementation
 * against OpenBLAS at the benchmark shape (relative Frobenius error <= 1e-12), after a small
 * case checked against naive loops; then times them interleaved (ours, CLBlast variants,
 * OpenBLAS, repeated reps times; best of reps), so a busy machine slows all alike. CLBlast's
 * first call of each routine (its OpenCL compilation on this device; run with an empty
 * POCL_CACHE_DIR to see the cold compile) is printed apart from the warm time.
 *
 * Operations, on X viewed as (S, R, L) or (A, I, B) as lib/tensor.c does:
 *   Gram    G[r, c] = sum_s sum_l X[s, r, l] X[s, c, l]   (R x R; flops counted as S R^2 L)
 *   product Y[a, j, b] = sum_i U[j, i] X[a, i, b]          (flops 2 A J I B)
 * A mode-0 Gram of M x N x T is (1, M, NT), the mode-1 Gram (M, N, T), the T-mode fibre Gram
 * (1, MN, T); the products are the HOSVD core steps with min(I_n, 30) rows, as bench_kernels.
 */
#define _POSIX_C_SOURCE 200809L
#include "internal.h"

#include "bench_util.h"

#include <cblas.h>
#include <clblast_c.h>
#include <math.h>
#include <string.h>

#define TOL 1e-12
#define NVAR 3 /* implementations beyond ours and OpenBLAS: CLBlast variants */

static double g_peak;
static int g_failed, g_nogemm;
static mct_context *g_ctx;

static double *rnd(size_t n, uint64_t seed) {
    double *a = malloc(n * sizeof(double));
    uint64_t s = seed;
    for (size_t k = 0; k < n; k++) a[k] = xorshift(&s);
    return a;
}

static void die_cl(const char *what, int code) {
    fprintf(stderr, "%s failed: %d\n", what, code);
    exit(1);
}

static void clb(CLBlastStatusCode s, const char *what) {
    if (s != CLBlastSuccess) die_cl(what, (int)s);
}

static void mct(mct_status s, const char *what) {
    if (s != MCT_OK) {
        fprintf(stderr, "%s: %s: %s\n", what, mct_status_string(s), mct_context_last_error(g_ctx));
        exit(1);
    }
}

static void finish(void) {
    cl_int rc = clFinish(g_ctx->queue);
    if (rc != CL_SUCCESS) die_cl("clFinish", rc);
}

static void loadavg(const char *when) {
    char buf[128] = "?";
    FILE *f = fopen("/proc/loadavg", "r");
    if (f) {
        if (!fgets(buf, sizeof buf, f)) strcpy(buf, "?\n");
        fclose(f);
    }
    printf("load average (%s): %s", when, buf);
}

/* ---- one operation: its shape and each implementation ---------------------------------------- */

typedef enum { GRAM, PRODUCT } op_kind;

typedef struct {
    op_kind kind;
    const char *label;
    size_t s, r, l;    /* GRAM: X as (S, R, L), output R x R */
    size_t a, i, b, j; /* PRODUCT: X as (A, I, B), U J x I, output A x J x B */
} op;

static size_t out_len(const op *o) { return o->kind == GRAM ? o->r * o->r : o->a * o->j * o->b; }
static size_t in_len(const op *o) {
    return o->kind == GRAM ? o->s * o->r * o->l : o->a * o->i * o->b;
}
static double flops(const op *o) {
    return o->kind == GRAM ? (double)o->s * o->r * o->r * o->l : 2.0 * o->a * o->j * o->i * o->b;
}

typedef struct {
    cl_mem x, u, y, tmp; /* tmp: the unfolding for the permute + syrk variant */
    const double *hx, *hu;
    double *hy;
} bufs;

static const char *var_name(const op *o, int v) {
    if (o->kind == GRAM) {
        static const char *g[NVAR] = {"clblast dsyrk", "clblast dgemm(A,A^T)", "permute+dsyrk"};
        return g[v];
    }
    static const char *p[NVAR] = {"clblast dgemm", NULL, NULL};
    return p[v];
}

/* whether CLBlast variant v applies to o (permute + syrk only where a Gram sums slabs) */
static int var_ok(const op *o, int v) {
    if (o->kind == PRODUCT) return v == 0;
    return v == 0 || (v == 1 && !g_nogemm) || (v == 2 && o->s > 1);
}

static void run_ours(const op *o, bufs *d) {
    if (o->kind == GRAM)
        mct(mct_dev_unfolding_gram(g_ctx, d->x, o->s, o->r, o->l, d->y), "mct_dev_unfolding_gram");
    else
        mct(mct_dev_mode_product(g_ctx, d->x, o->a, o->i, o->b, d->u, o->j, d->y),
            "mct_dev_mode_product");
    finish();
}

static void run_clblast(const op *o, bufs *d, int v) {
    cl_command_queue *q = &g_ctx->queue;
    if (o->kind == GRAM && v == 2) {
        /* the unfolding made contiguous by our permute kernel, then one syrk over S L columns */
        mct(mct_dev_permute(g_ctx, d->x, d->tmp, o->s, o->r, o->l, MCT_LAYOUT_NUMPY, 0),
            "mct_dev_permute");
        clb(CLBlastDsyrk(CLBlastLayoutRowMajor, CLBlastTriangleUpper, CLBlastTransposeNo, o->r,
                         o->s * o->l, 1.0, d->tmp, 0, o->s * o->l, 0.0, d->y, 0, o->r, q, NULL),
            "CLBlastDsyrk");
    } else if (o->kind == GRAM) {
        for (size_t s = 0; s < o->s; s++) {
            size_t off = s * o->r * o->l;
            double beta = s ? 1.0 : 0.0;
            if (v == 0)
                clb(CLBlastDsyrk(CLBlastLayoutRowMajor, CLBlastTriangleUpper, CLBlastTransposeNo,
                                 o->r, o->l, 1.0, d->x, off, o->l, beta, d->y, 0, o->r, q, NULL),
                    "CLBlastDsyrk");
            else
                clb(CLBlastDgemm(CLBlastLayoutRowMajor, CLBlastTransposeNo, CLBlastTransposeYes,
                                 o->r, o->r, o->l, 1.0, d->x, off, o->l, d->x, off, o->l, beta,
                                 d->y, 0, o->r, q, NULL),
                    "CLBlastDgemm");
        }
    } else if (o->b == 1) { /* Y (A x J) = X (A x I) U^T */
        clb(CLBlastDgemm(CLBlastLayoutRowMajor, CLBlastTransposeNo, CLBlastTransposeYes, o->a, o->j,
                         o->i, 1.0, d->x, 0, o->i, d->u, 0, o->i, 0.0, d->y, 0, o->j, q, NULL),
            "CLBlastDgemm");
    } else if (o->a == 1) { /* Y (J x B) = U (J x I) X (I x B) */
        clb(CLBlastDgemm(CLBlastLayoutRowMajor, CLBlastTransposeNo, CLBlastTransposeNo, o->j, o->b,
                         o->i, 1.0, d->u, 0, o->i, d->x, 0, o->b, 0.0, d->y, 0, o->b, q, NULL),
            "CLBlastDgemm");
    } else { /* one slab per batch item, U shared (stride 0) */
        clb(CLBlastDgemmStridedBatched(CLBlastLayoutRowMajor, CLBlastTransposeNo,
                                       CLBlastTransposeNo, o->j, o->b, o->i, 1.0, d->u, 0, o->i, 0,
                                       d->x, 0, o->b, o->i * o->b, 0.0, d->y, 0, o->b, o->j * o->b,
                                       o->a, q, NULL),
            "CLBlastDgemmStridedBatched");
    }
    finish();
}

static void run_openblas(const op *o, bufs *d) {
    if (o->kind == GRAM) {
        for (size_t s = 0; s < o->s; s++)
            cblas_dsyrk(CblasRowMajor, CblasUpper, CblasNoTrans, (int)o->r, (int)o->l, 1.0,
                        d->hx + s * o->r * o->l, (int)o->l, s ? 1.0 : 0.0, d->hy, (int)o->r);
    } else if (o->b == 1) {
        cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasTrans, (int)o->a, (int)o->j, (int)o->i, 1.0,
                    d->hx, (int)o->i, d->hu, (int)o->i, 0.0, d->hy, (int)o->j);
    } else {
        for (size_t s = 0; s < o->a; s++)
            cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)o->j, (int)o->b, (int)o->i,
                        1.0, d->hu, (int)o->i, d->hx + s * o->i * o->b, (int)o->b, 0.0,
                        d->hy + s * o->j * o->b, (int)o->b);
    }
}

/* impl 0 = ours, 1..NVAR = CLBlast variant impl-1, NVAR+1 = OpenBLAS */
#define NIMPL (NVAR + 2)
static int impl_ok(const op *o, int k) { return k == 0 || k == NIMPL - 1 || var_ok(o, k - 1); }
static const char *impl_name(const op *o, int k) {
    return k == 0 ? "ours" : k == NIMPL - 1 ? "openblas" : var_name(o, k - 1);
}

static double run_impl(const op *o, bufs *d, int k) {
    double t0 = now();
    if (k == 0)
        run_ours(o, d);
    else if (k == NIMPL - 1)
        run_openblas(o, d);
    else
        run_clblast(o, d, k - 1);
    return now() - t0;
}

/* the result of impl k as a host array (syrk's upper triangle mirrored) */
static void result(const op *o, bufs *d, int k, double *out) {
    size_t n = out_len(o);
    if (k == NIMPL - 1)
        memcpy(out, d->hy, n * sizeof(double));
    else
        mct(mct_read(g_ctx, d->y, n * sizeof(double), out), "mct_read");
    int syrk = o->kind == GRAM && (k == NIMPL - 1 || k == 1 || k == 3);
    if (syrk)
        for (size_t r = 0; r < o->r; r++)
            for (size_t c = 0; c < r; c++) out[r * o->r + c] = out[c * o->r + r];
}

static double rel_err(const double *a, const double *ref, size_t n) {
    double e = 0, s = 0;
    for (size_t k = 0; k < n; k++) {
        e += (a[k] - ref[k]) * (a[k] - ref[k]);
        s += ref[k] * ref[k];
    }
    return s > 0 ? sqrt(e / s) : sqrt(e);
}

static void setup(const op *o, bufs *d, uint64_t seed) {
    memset(d, 0, sizeof *d);
    double *hx = rnd(in_len(o), seed), *hu = NULL;
    d->hx = hx;
    mct(mct_buffer(g_ctx, in_len(o) * sizeof(double), hx, &d->x), "mct_buffer");
    if (o->kind == PRODUCT) {
        hu = rnd(o->j * o->i, seed + 1);
        d->hu = hu;
        mct(mct_buffer(g_ctx, o->j * o->i * sizeof(double), hu, &d->u), "mct_buffer");
    } else if (o->s > 1) {
        mct(mct_buffer(g_ctx, in_len(o) * sizeof(double), NULL, &d->tmp), "mct_buffer");
    }
    d->hy = malloc(out_len(o) * sizeof(double));
    mct(mct_buffer(g_ctx, out_len(o) * sizeof(double), NULL, &d->y), "mct_buffer");
}

static void teardown(bufs *d) {
    cl_mem m[4] = {d->x, d->u, d->y, d->tmp};
    for (int k = 0; k < 4; k++)
        if (m[k]) clReleaseMemObject(m[k]);
    free((void *)d->hx);
    free((void *)d->hu);
    free(d->hy);
}

/* every implementation against ref (n values); prints the errors; counts failures; the time of
 * each call into t (may be NULL) */
static void check_all(const op *o, bufs *d, const double *ref, const char *against, double *t) {
    size_t n = out_len(o);
    double *got = malloc(n * sizeof(double));
    printf("  check %-44s vs %s:", o->label, against);
    for (int k = 0; k < NIMPL; k++) {
        if (!impl_ok(o, k)) continue;
        double tk = run_impl(o, d, k);
        if (t) t[k] = tk;
        result(o, d, k, got);
        double e = rel_err(got, ref, n);
        printf(" %s %.1e%s", impl_name(o, k), e, e <= TOL ? "" : " FAIL");
        if (!(e <= TOL)) g_failed++;
    }
    printf("\n");
    free(got);
}

/* ---- the naive check on a small tensor --------------------------------------------------------
 */

static void naive_case(void) {
    enum { M = 7, N = 5, T = 37 };
    double *x = rnd((size_t)M * N * T, 7), *u = rnd(30 * T, 8);
    printf("naive check on a %d x %d x %d tensor (tails of every tile), tolerance %.0e "
           "(relative Frobenius):\n",
           M, N, T, TOL);
#define X(i, j, k) x[((size_t)(i)*N + (j)) * T + (k)]
    op ops[6] = {
        {GRAM, "mode-0 Gram 7x7", 1, M, N * T, 0, 0, 0, 0},
        {GRAM, "mode-1 Gram 5x5 (7 slabs)", M, N, T, 0, 0, 0, 0},
        {GRAM, "T-mode fibre Gram 35x35", 1, M * N, T, 0, 0, 0, 0},
        {PRODUCT, "mode-0 product 7->7", 0, 0, 0, 1, M, N * T, M},
        {PRODUCT, "mode-1 product 5->5", 0, 0, 0, M, N, T, N},
        {PRODUCT, "T-mode product 37->30", 0, 0, 0, M * N, T, 1, 30},
    };
    for (int c = 0; c < 6; c++) {
        op *o = &ops[c];
        size_t n = out_len(o);
        double *ref = calloc(n, sizeof(double));
        /* straight from the definitions on x[i][j][k] */
        if (c == 0)
            for (int i = 0; i < M; i++)
                for (int i2 = 0; i2 < M; i2++)
                    for (int j = 0; j < N; j++)
                        for (int k = 0; k < T; k++) ref[i * M + i2] += X(i, j, k) * X(i2, j, k);
        if (c == 1)
            for (int j = 0; j < N; j++)
                for (int j2 = 0; j2 < N; j2++)
                    for (int i = 0; i < M; i++)
                        for (int k = 0; k < T; k++) ref[j * N + j2] += X(i, j, k) * X(i, j2, k);
        if (c == 2)
            for (int f = 0; f < M * N; f++)
                for (int f2 = 0; f2 < M * N; f2++)
                    for (int k = 0; k < T; k++)
                        ref[f * M * N + f2] += X(f / N, f % N, k) * X(f2 / N, f2 % N, k);
        /* products: the factor U of o->j x o->i is u's first rows (setup draws its own) */
        bufs d;
        setup(o, &d, 7);
        memcpy((double *)d.hx, x, in_len(o) * sizeof(double)); /* same x as the naive loops */
        mct(mct_write(g_ctx, d.x, in_len(o) * sizeof(double), x), "mct_write");
        if (o->kind == PRODUCT) {
            memcpy((double *)d.hu, u, o->j * o->i * sizeof(double));
            mct(mct_write(g_ctx, d.u, o->j * o->i * sizeof(double), u), "mct_write");
        }
#define U(jj, ii) u[(size_t)(jj)*o->i + (ii)]
        if (c == 3)
            for (int j = 0; j < M; j++)
                for (int i = 0; i < M; i++)
                    for (int b = 0; b < N * T; b++)
                        ref[(size_t)j * N * T + b] += U(j, i) * X(i, b / T, b % T);
        if (c == 4)
            for (int a = 0; a < M; a++)
                for (int j = 0; j < N; j++)
                    for (int i = 0; i < N; i++)
                        for (int k = 0; k < T; k++)
                            ref[((size_t)a * N + j) * T + k] += U(j, i) * X(a, i, k);
        if (c == 5)
            for (int f = 0; f < M * N; f++)
                for (int j = 0; j < 30; j++)
                    for (int k = 0; k < T; k++)
                        ref[(size_t)f * 30 + j] += U(j, k) * X(f / N, f % N, k);
#undef U
        check_all(o, &d, ref, "naive", NULL);
        teardown(&d);
        free(ref);
    }
#undef X
    free(x);
    free(u);
}

/* ---- first calls, peak, and the timed shapes --------------------------------------------------
 */

/* CLBlast builds each routine's program on its first call on a device (and keeps it for the
 * process); ours builds the contract program on first use. Time a first and a second call of
 * each on a small shape. */
static void first_calls(void) {
    op g = {GRAM, "first calls", 2, 64, 2048, 0, 0, 0, 0};
    op p = {PRODUCT, "first calls", 0, 0, 0, 4, 64, 512, 32};
    bufs dg, dp;
    setup(&g, &dg, 11);
    setup(&p, &dp, 12);
    printf("first call (program build) and second call, small shapes:\n");
    struct {
        const op *o;
        bufs *d;
        int k;
        const char *what;
    } c[] = {{&g, &dg, 0, "ours contract_nt (Gram)"},
             {&p, &dp, 0, "ours contract_nn (product)"},
             {&g, &dg, 1, "CLBlastDsyrk"},
             {&g, &dg, 2, "CLBlastDgemm (A A^T)"},
             {&p, &dp, 1, "CLBlastDgemmStridedBatched"},
             {&g, &dg, 3, "ours permute + CLBlastDsyrk"}};
    for (size_t n = 0; n < sizeof c / sizeof c[0]; n++) {
        double t1 = run_impl(c[n].o, c[n].d, c[n].k), t2 = run_impl(c[n].o, c[n].d, c[n].k);
        printf("  %-30s first %9.1f ms  second %8.2f ms\n", c[n].what, t1 * 1e3, t2 * 1e3);
    }
    teardown(&dg);
    teardown(&dp);
}

static void peak(void) {
    size_t m = 2000;
    double *x = rnd(m * m, 1), *y = rnd(m * m, 2), *z = malloc(m * m * sizeof(double)), t = 1e30;
    for (int r = 0; r < 3; r++) {
        double t0 = now();
        cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)m, (int)m, (int)m, 1.0, x,
                    (int)m, y, (int)m, 0.0, z, (int)m);
        t0 = now() - t0;
        if (t0 < t) t = t0;
    }
    g_peak = 2.0 * (double)m * m * m / t / 1e9;
    printf("OpenBLAS dgemm 2000^3: %.1f GFLOP/s (%d threads)\n", g_peak,
           openblas_get_num_threads());
    free(x);
    free(y);
    free(z);
}

static void bench_op(const op *o, int reps) {
    bufs d;
    setup(o, &d, 99);
    size_t n = out_len(o);
    double *ref = malloc(n * sizeof(double)), best[NIMPL], first[NIMPL];
    run_openblas(o, &d);
    result(o, &d, NIMPL - 1, ref);
    for (int k = 0; k < NIMPL; k++) best[k] = first[k] = 1e30;
    check_all(o, &d, ref, "openblas", first); /* also the first call of each at this shape */
    for (int r = 0; r < reps; r++)
        for (int k = 0; k < NIMPL; k++)
            if (impl_ok(o, k)) {
                double t = run_impl(o, &d, k);
                if (t < best[k]) best[k] = t;
            }
    int bc = 1; /* fastest CLBlast variant */
    for (int k = 2; k < NIMPL - 1; k++)
        if (impl_ok(o, k) && best[k] < best[bc]) bc = k;
    double f = flops(o), ob = best[NIMPL - 1];
    printf("  %s (%.2f GFLOP)\n", o->label, f / 1e9);
    for (int k = 0; k < NIMPL; k++) {
        if (!impl_ok(o, k)) continue;
        printf("    %-22s %10.2f ms %7.1f GFLOP/s (%3.0f%% of openblas here, %3.0f%% of dgemm "
               "peak); first call here %.2f ms\n",
               impl_name(o, k), best[k] * 1e3, f / best[k] / 1e9, 100 * ob / best[k],
               100 * f / best[k] / 1e9 / g_peak, first[k] * 1e3);
    }
    printf("    ratios (time): ours/clblast %.2f  clblast/openblas %.2f  ours/openblas %.2f  "
           "(best clblast: %s)\n",
           best[0] / best[bc], best[bc] / ob, best[0] / ob, impl_name(o, bc));
    free(ref);
    teardown(&d);
}

int main(int argc, char **argv) {
    long reps = 3;
    if (argc > 4 || (argc > 1 && !parse_count(argv[1], 1, 100, &reps)) ||
        (argc > 3 && strcmp(argv[3], "nogemm") != 0)) {
        fprintf(stderr,
                "usage: %s [repetitions, 1..100; default 3] [only operations whose label "
                "contains this] [nogemm: no CLBlast dgemm for Grams] (got '%s')\n",
                argv[0], argc > 1 ? argv[1] : "");
        return 2;
    }
    const char *only = argc > 2 ? argv[2] : "";
    setvbuf(stdout, NULL, _IOLBF, 0); /* progress shows in a log file */
    g_nogemm = argc > 3;
    g_ctx = bench_context();
    mct_device_info info;
    mct_context_device_info(g_ctx, &info);
    /* OpenBLAS on as many threads as the device has compute units: the same cores */
    openblas_set_num_threads((int)info.compute_units);
    printf("device: %s / %s / %s, %u compute units; POCL_CACHE_DIR=%s\n", info.platform,
           info.device, info.version, info.compute_units,
           getenv("POCL_CACHE_DIR") ? getenv("POCL_CACHE_DIR") : "(unset)");
    loadavg("start");
    first_calls();
    naive_case();
    peak();
    printf("timed: best of %ld, interleaved (ours, clblast variants, openblas) x %ld\n", reps,
           reps);
    const size_t sh[2][3] = {{10, 3, 18000}, {100, 20, 18000}};
    for (int t = 0; t < 2; t++) {
        size_t m = sh[t][0], nn = sh[t][1], tt = sh[t][2], j0 = m < 30 ? m : 30,
               j1 = nn < 30 ? nn : 30;
        char l[6][96];
        snprintf(l[0], 96, "%zux%zux%zu mode-0 Gram %zux%zu", m, nn, tt, m, m);
        snprintf(l[1], 96, "%zux%zux%zu mode-1 Gram %zux%zu", m, nn, tt, nn, nn);
        snprintf(l[2], 96, "%zux%zux%zu T-mode fibre Gram %zux%zu", m, nn, tt, m * nn, m * nn);
        snprintf(l[3], 96, "%zux%zux%zu mode-0 product %zu->%zu", m, nn, tt, m, j0);
        snprintf(l[4], 96, "%zux%zux%zu mode-1 product %zu->%zu", m, nn, tt, nn, j1);
        snprintf(l[5], 96, "%zux%zux%zu T-mode product %zu->30", m, nn, tt, tt);
        op ops[6] = {
            {GRAM, l[0], 1, m, nn * tt, 0, 0, 0, 0}, {GRAM, l[1], m, nn, tt, 0, 0, 0, 0},
            {GRAM, l[2], 1, m * nn, tt, 0, 0, 0, 0}, {PRODUCT, l[3], 0, 0, 0, 1, m, nn * tt, j0},
            {PRODUCT, l[4], 0, 0, 0, m, nn, tt, j1}, {PRODUCT, l[5], 0, 0, 0, m * nn, tt, 1, 30},
        };
        for (int c = 0; c < 6; c++)
            if (strstr(ops[c].label, only)) bench_op(&ops[c], (int)reps);
    }
    loadavg("end");
    mct_context_destroy(g_ctx);
    if (g_failed) printf("%d checks FAILED\n", g_failed);
    return g_failed ? 1 : 0;
}
