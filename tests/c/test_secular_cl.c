/* test_secular_cl.c - the secular-equation SVD on the OpenCL device (lib/secular_cl.c,
 * kernels/secular.cl: one work-item per root) against the host's.
 *
 * Batches of problems [diag(d); z^T] scaled to diag(d)^2 + rho z z^T, solved by
 * mct_secular_roots_cl, against secular.c's SIMD C loop (mct_rank1_svd_ex) and LAPACK's dlasd4
 * one root at a time (mct_rank1_svd_ex with MCT_RANK1_REFERENCE) on the same problems: every
 * singular value to 8 eps of itself (relative; 16 eps against dlasd4, which the C loop's own
 * values reach on the graded problems at 1e150) and the vectors to 1e-12, the bounds
 * test_secular.c states for the C loop against dlasd4 (the host's on the problem scaled by a
 * power of two into [1/2, 1), as the device path scales it); and, for the updates (rho = 1), the
 * values against LAPACKE_dgesvd of the explicit (n + 1) x n matrix to 1e-13 max(n, 10) of s_1.
 * Problems: random, graded (12 decades in d and in z), clustered (gaps of 1e-9 relative),
 * tiny z components (1e-13), at scales 1e-150 .. 1e150; updates (with the recognizer's zero
 * last d), relative updates (rho = 4) and the recognizer's inverted downdate (rho = inf). The
 * two root kernels (one root per work-item, and 8 per work-item in double8 lanes) give the
 * same values and vectors bitwise, and so do the values-only and the vectors calls. A batch
 * larger than one chunk, a batch reused for new problems, and the NULL-argument errors. */
#include "../../lib/recognize_internal.h" /* MCT_RANK1_REFERENCE */
#include "../../lib/secular_cl.h"
#include "testutil.h"

#include <float.h>
#include <lapacke.h>

static double g_worst_c[2], g_worst_ref[2], g_worst_svd, g_worst_host; /* [values, vectors] */

/* the batch's problem p of kind `kind` (0 random, 1 graded, 2 clustered, 3 tiny z) */
static void make_problem(size_t n, int kind, int mode, double scale, double *d, double *z) {
    for (size_t i = 0; i < n; i++) {
        double u = fabs(rng_uniform());
        z[i] = rng_uniform();
        d[i] = kind == 0   ? 0.1 + 3.0 * u
               : kind == 1 ? pow(10.0, -12.0 * (double)i / (double)(n > 1 ? n - 1 : 1))
               : kind == 2 ? 1.0 + (double)(i / 2) + 1e-9 * (double)(i % 2)
                           : 1.0 + (double)i;
        if (kind == 1) z[i] *= pow(10.0, -12.0 * (double)((i * 7) % n) / (double)n);
        if (kind == 3 && i % 3 == 1) z[i] *= 1e-13;
    }
    if (mode == 0 && kind != 1) d[n - 1] = 0.0; /* the recognizer's zero-padded value */
    if (mode > 0)                               /* relative: the inverted downdate, d >= 1 */
        for (size_t i = 0; i < n; i++) d[i] = 1.0 / (d[i] > 0 ? d[i] : 1.0);
    for (size_t i = 0; i < n; i++) {
        d[i] *= scale;
        z[i] *= scale;
    }
}

/* max over the batch of |a - b| / b per value, and max |va - vb| */
static void compare(size_t np, size_t n, const double *sa, const double *va, const double *sb,
                    const double *vb, double *ev, double *ex) {
    *ev = *ex = 0;
    for (size_t e = 0; e < np * n; e++) {
        double den = sb[e] > 0 ? sb[e] : 1.0;
        double r = fabs(sa[e] - sb[e]) / den;
        *ev = r > *ev || r != r ? (r != r ? INFINITY : r) : *ev;
    }
    for (size_t e = 0; e < np * n * n; e++) {
        double r = fabs(va[e] - vb[e]);
        *ex = r > *ex || r != r ? (r != r ? INFINITY : r) : *ex;
    }
}

/* the phases by hand with the kernel chosen by flags (np <= MCT_SECULAR_CHUNK) */
static mct_status run_phases(mct_context *ctx, size_t np, size_t n, const double *d,
                             const double *z, const double *rho, int rel, int flags, double *sg,
                             double *v) {
    mct_secular_batch *b = NULL;
    mct_status st = mct_secular_cl_prepare(ctx, np, n, d, z, rho, rel, &b);
    if (st == MCT_OK) st = mct_secular_cl_solve(ctx, b, flags);
    if (st == MCT_OK) st = mct_secular_cl_finish(ctx, b, sg, v);
    mct_secular_cl_free(b);
    return st;
}

static void check_batch(mct_context *ctx, size_t np, size_t n, int kind, int mode, double scale) {
    double *d = malloc(np * n * sizeof(double)), *z = malloc(np * n * sizeof(double));
    double *rho = malloc(np * sizeof(double)), *sg[5], *v[4];
    for (int a = 0; a < 5; a++) sg[a] = malloc(np * n * sizeof(double));
    for (int a = 0; a < 4; a++) v[a] = malloc(np * n * n * sizeof(double));
    double *work = malloc(mct_rank1_svd_work(n) * sizeof(double));
    size_t *iwork = malloc(3 * n * sizeof(size_t));
    int rel = mode > 0;
    for (size_t p = 0; p < np; p++) {
        make_problem(n, kind, mode, scale, d + p * n, z + p * n);
        rho[p] = mode == 0 ? 1.0 : mode == 1 ? 4.0 : INFINITY;
    }
    /* 0: the device; 1: the SIMD C loop; 2: dlasd4 per root; 3: the device, values only; 4: the
     * device's other kernel for the roots (one per work-item on a CPU, where 0 runs 8-wide) */
    CHECK_OK(ctx, mct_secular_roots_cl(ctx, np, n, d, z, rho, rel, sg[0], v[0]));
    CHECK_OK(ctx, mct_secular_roots_cl(ctx, np, n, d, z, rho, rel, sg[3], NULL));
    if (np <= MCT_SECULAR_CHUNK) {
        mct_device_info info;
        mct_context_device_info(ctx, &info);
        int other = MCT_SECULAR_VECTORS | (info.is_cpu ? 0 : MCT_SECULAR_WIDE);
        CHECK_OK(ctx, run_phases(ctx, np, n, d, z, rho, rel, other, sg[4], v[3]));
        CHECK(memcmp(sg[0], sg[4], np * n * sizeof(double)) == 0 &&
                  memcmp(v[0], v[3], np * n * n * sizeof(double)) == 0,
              "n=%zu kind %d mode %d scale %.0e: one-root and 8-wide kernels differ", n, kind, mode,
              scale);
    }
    /* the host's on the problem scaled by 2^-e into max(|d|, |z|) in [1/2, 1) (exact, as the
     * device path scales; secular.c does not scale, and past about 1e+-75 it fails unscaled),
     * the values scaled back */
    int info = 0;
    double *ds = malloc(n * sizeof(double)), *zs = malloc(n * sizeof(double));
    for (size_t p = 0; p < np; p++) {
        double mx = 0;
        int e = 0;
        for (size_t i = 0; i < n; i++) mx = fmax(mx, fmax(fabs(d[p * n + i]), fabs(z[p * n + i])));
        if (mx > 0) frexp(mx, &e);
        for (size_t i = 0; i < n; i++) {
            ds[i] = ldexp(d[p * n + i], -e);
            zs[i] = ldexp(z[p * n + i], -e);
        }
        info |= mct_rank1_svd_ex(n, ds, zs, rho[p], rel, sg[1] + p * n, v[1] + p * n * n, 1, NULL,
                                 work, iwork);
        info |= mct_rank1_svd_ex(n, ds, zs, rho[p], rel | MCT_RANK1_REFERENCE, sg[2] + p * n,
                                 v[2] + p * n * n, 1, NULL, work, iwork);
        for (size_t c = 0; c < n; c++) {
            sg[1][p * n + c] = ldexp(sg[1][p * n + c], e);
            sg[2][p * n + c] = ldexp(sg[2][p * n + c], e);
        }
    }
    free(ds);
    free(zs);
    char what[96];
    snprintf(what, sizeof what, "n=%zu kind %d mode %d scale %.0e", n, kind, mode, scale);
    CHECK(info == 0, "%s: host info %d", what, info);
    CHECK(memcmp(sg[0], sg[3], np * n * sizeof(double)) == 0, "%s: values-only call differs", what);
    double ev, ex;
    compare(np, n, sg[0], v[0], sg[1], v[1], &ev, &ex);
    CHECK(ev <= 8 * DBL_EPSILON, "%s: values vs the C loop %.3g", what, ev);
    CHECK(ex <= 1e-12, "%s: vectors vs the C loop %.3g", what, ex);
    g_worst_c[0] = fmax(g_worst_c[0], ev);
    g_worst_c[1] = fmax(g_worst_c[1], ex);
    compare(np, n, sg[0], v[0], sg[2], v[2], &ev, &ex);
    CHECK(ev <= 16 * DBL_EPSILON, "%s: values vs dlasd4 %.3g", what, ev);
    CHECK(ex <= 1e-12, "%s: vectors vs dlasd4 %.3g", what, ex);
    g_worst_ref[0] = fmax(g_worst_ref[0], ev);
    g_worst_ref[1] = fmax(g_worst_ref[1], ex);
    compare(np, n, sg[1], v[1], sg[2], v[2], &ev, &ex); /* the C loop's own, for the record */
    g_worst_host = fmax(g_worst_host, ev);
    if (mode == 0) { /* the explicit matrix's SVD */
        double *a = malloc((n + 1) * n * sizeof(double)), *sv = malloc(n * sizeof(double));
        double *superb = malloc(n * sizeof(double)), tol = 1e-13 * (double)(n < 10 ? 10 : n);
        for (size_t p = 0; p < np; p++) {
            memset(a, 0, (n + 1) * n * sizeof(double));
            for (size_t i = 0; i < n; i++) {
                a[i * n + i] = d[p * n + i];
                a[n * n + i] = z[p * n + i];
            }
            lapack_int ok =
                LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'N', 'N', (lapack_int)(n + 1), (lapack_int)n, a,
                               (lapack_int)n, sv, NULL, 1, NULL, 1, superb);
            CHECK(ok == 0, "%s: dgesvd %d", what, (int)ok);
            double e = 0, s1 = sv[0] > 0 ? sv[0] : 1.0;
            for (size_t c = 0; c < n; c++) e = fmax(e, fabs(sg[0][p * n + c] - sv[c]) / s1);
            CHECK(e <= tol, "%s: problem %zu values vs dgesvd %.3g (of s_1)", what, p, e);
            g_worst_svd = fmax(g_worst_svd, e);
        }
        free(a);
        free(sv);
        free(superb);
    }
    free(d);
    free(z);
    free(rho);
    for (int a = 0; a < 5; a++) free(sg[a]);
    for (int a = 0; a < 4; a++) free(v[a]);
    free(work);
    free(iwork);
}

/* a batch reused for new problems of the same shape gives what a fresh one gives, bitwise */
static void reuse(mct_context *ctx) {
    size_t np = 7, n = 12;
    double d[2][84], z[2][84], rho[7], s0[84], s1[84], v0[7 * 144], v1[7 * 144];
    for (int a = 0; a < 2; a++)
        for (size_t p = 0; p < np; p++) make_problem(n, a, 1, 1.0, d[a] + p * n, z[a] + p * n);
    for (size_t p = 0; p < np; p++) rho[p] = 4.0;
    mct_secular_batch *b = NULL;
    int fl = MCT_SECULAR_VECTORS | MCT_SECULAR_WIDE;
    CHECK_OK(ctx, mct_secular_cl_prepare(ctx, np, n, d[0], z[0], rho, 1, &b));
    CHECK_OK(ctx, mct_secular_cl_solve(ctx, b, fl));
    CHECK_OK(ctx, mct_secular_cl_prepare(ctx, np, n, d[1], z[1], rho, 1, &b)); /* reused */
    CHECK_OK(ctx, mct_secular_cl_solve(ctx, b, fl));
    CHECK_OK(ctx, mct_secular_cl_finish(ctx, b, s0, v0));
    mct_secular_cl_free(b);
    CHECK_OK(ctx, run_phases(ctx, np, n, d[1], z[1], rho, 1, fl, s1, v1));
    CHECK(memcmp(s0, s1, sizeof s0) == 0 && memcmp(v0, v1, sizeof v0) == 0,
          "a reused batch differs from a fresh one");
}

static void errors(mct_context *ctx) {
    double d[2] = {1, 2}, z[2] = {1, 1}, rho[1] = {1}, s[2];
    mct_secular_batch *b = NULL;
    EXPECT(mct_secular_roots_cl(ctx, 1, 2, NULL, z, rho, 0, s, NULL), MCT_ERR_INVALID_ARG);
    EXPECT(mct_secular_roots_cl(ctx, 1, 2, d, z, rho, 0, NULL, NULL), MCT_ERR_INVALID_ARG);
    EXPECT(mct_secular_roots_cl(ctx, 0, 2, d, z, rho, 0, s, NULL), MCT_ERR_INVALID_ARG);
    EXPECT(mct_secular_cl_prepare(ctx, 1, 0, d, z, rho, 0, &b), MCT_ERR_INVALID_ARG);
    CHECK(b == NULL, "a failed prepare leaves *out NULL");
    EXPECT(mct_secular_cl_prepare(ctx, (size_t)1 << 62, 2, d, z, rho, 0, &b), MCT_ERR_OVERFLOW);
    CHECK_OK(ctx, mct_secular_cl_prepare(ctx, 1, 2, d, z, rho, 0, &b));
    CHECK_OK(ctx, mct_secular_cl_solve(ctx, b, MCT_SECULAR_WIDE));
    EXPECT(mct_secular_cl_finish(ctx, b, s, s), MCT_ERR_INVALID_ARG); /* no vectors made */
    mct_secular_cl_free(b);
    mct_secular_cl_free(NULL);
}

int main(void) {
    rng_seed(11);
    mct_context *ctx = test_context();
    const size_t sizes[] = {2, 3, 4, 9, 17, 31, 64};
    const double scales[] = {1e-150, 1e-75, 1.0, 1e75, 1e150};
    for (size_t a = 0; a < sizeof sizes / sizeof sizes[0]; a++)
        for (int kind = 0; kind < 4; kind++)
            for (int mode = 0; mode < 3; mode++)
                for (size_t s = 0; s < sizeof scales / sizeof scales[0]; s++) {
                    check_batch(ctx, 6, sizes[a], kind, mode, scales[s]);
                }
    /* more problems than one chunk (MCT_SECULAR_CHUNK) */
    check_batch(ctx, MCT_SECULAR_CHUNK + 5, 5, 0, 2, 1.0);
    reuse(ctx);
    errors(ctx);
    printf("device roots vs the SIMD C loop: values within %.2g (relative), vectors within %.2g; "
           "vs dlasd4: %.2g, %.2g (the C loop's values vs dlasd4: %.2g); updates vs dgesvd %.2g "
           "of s_1\n",
           g_worst_c[0], g_worst_c[1], g_worst_ref[0], g_worst_ref[1], g_worst_host, g_worst_svd);
    mct_context_destroy(ctx);
    return test_report("test_secular_cl");
}
