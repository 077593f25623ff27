/* database.c - what the tensor recognizers (recognize*.c, multilinear.c) share about the
 * M x N x T database and the queries against it: their validation, the database's truncated
 * HOSVD, and a query's residual off the span of its T-mode basis. */
#include "internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

mct_status mct_check_create(mct_context *ctx, int has_out, const double *d, size_t m, size_t n,
                            size_t t, size_t *total, const char *fn) {
    const size_t shape[3] = {m, n, t};
    char what[128];
    if (!has_out) return mct_fail(ctx, MCT_ERR_INVALID_ARG, "%s: out is NULL", fn);
    if (!d) return mct_fail(ctx, MCT_ERR_INVALID_ARG, "%s: D is NULL", fn);
    snprintf(what, sizeof what, "%s: D (M x N x T)", fn);
    return mct_check_shape(ctx, shape, 3, total, what);
}

mct_status mct_check_database(mct_context *ctx, const double *d, size_t m, size_t n, size_t t,
                              double *max_abs, const char *fn) {
    double dmax = 0;
    for (size_t e = 0; e < m * n * t; e++) {
        if (!isfinite(d[e]))
            return mct_fail(ctx, MCT_ERR_INVALID_ARG, "%s: D[%zu, %zu, %zu] is not finite", fn,
                            e / (n * t), (e / t) % n, e % t);
        if (fabs(d[e]) > dmax) dmax = fabs(d[e]);
    }
    if (dmax == 0)
        return mct_fail(ctx, MCT_ERR_INVALID_ARG,
                        "%s: D (%zu x %zu x %zu) is all zeros: its core is empty", fn, m, n, t);
    if (max_abs) *max_abs = dmax;
    return MCT_OK;
}

mct_status mct_check_queries(mct_context *ctx, const double *queries, size_t q, size_t t,
                             double *max_abs, const char *fn) {
    if (!queries) return mct_fail(ctx, MCT_ERR_INVALID_ARG, "%s: queries is NULL", fn);
    if (q == 0) return mct_fail(ctx, MCT_ERR_INVALID_ARG, "%s: no queries (Q = 0)", fn);
    size_t n;
    if (mct_mul_overflows(q, t, &n) || n > SIZE_MAX / sizeof(double))
        return mct_fail(ctx, MCT_ERR_OVERFLOW, "%s: queries (%zu x %zu) overflow", fn, q, t);
    double big = 0; /* one pass: finite, and the largest magnitude */
    for (size_t e = 0; e < n; e++) {
        if (!isfinite(queries[e]))
            return mct_fail(ctx, MCT_ERR_INVALID_ARG, "%s: queries[%zu, %zu] is not finite", fn,
                            e / t, e % t);
        if (fabs(queries[e]) > big) big = fabs(queries[e]);
    }
    if (max_abs) *max_abs = big;
    return MCT_OK;
}

mct_status mct_tucker3_compute(mct_context *ctx, const double *d, size_t m, size_t n, size_t t,
                               const size_t *rank, double tol, const char *fn, mct_tucker3 *out) {
    mct_status st = MCT_OK;
    mct_hosvd *h = NULL;
    const size_t shape[3] = {m, n, t};
    mct_tucker3 f = {{0, 0, 0}, NULL, NULL, NULL, NULL};
    mct_hosvd_options ho = mct_hosvd_options_default();
    ho.method = MCT_FACTOR_AUTO; /* the SVD route wherever a Gram cannot be trusted (hosvd.c) */
    ho.rank = rank;
    ho.tol = tol;
    MCT_TRY(mct_hosvd_compute(ctx, d, shape, 3, &ho, &h));
    mct_hosvd_ranks(h, f.r);
    f.u1 = malloc(m * f.r[0] * sizeof(double));
    f.u2 = malloc(n * f.r[1] * sizeof(double));
    f.u3 = malloc(t * f.r[2] * sizeof(double));
    f.z = malloc(f.r[0] * f.r[1] * f.r[2] * sizeof(double));
    MCT_CHECK(!f.u1 || !f.u2 || !f.u3 || !f.z, MCT_ERR_NOMEM, "%s: malloc failed", fn);
    MCT_TRY(mct_hosvd_factor(h, 0, f.u1));
    MCT_TRY(mct_hosvd_factor(h, 1, f.u2));
    MCT_TRY(mct_hosvd_factor(h, 2, f.u3));
    MCT_TRY(mct_hosvd_core(h, f.z));
    *out = f;
    memset(&f, 0, sizeof f);
cleanup:
    mct_tucker3_free(&f);
    mct_hosvd_destroy(h);
    return st;
}

void mct_tucker3_free(mct_tucker3 *f) {
    free(f->u1);
    free(f->u2);
    free(f->u3);
    free(f->z);
    f->u1 = f->u2 = f->u3 = f->z = NULL;
}

double mct_residual_sq(const double *u3, size_t t, size_t r3, const double *d, double *c,
                       double **scratch) {
    double dd = mct_sumsq(d, t), b2 = dd - mct_sumsq(c, r3);
    if (b2 >= 1e-4 * dd) return b2;
    if (!*scratch && !(*scratch = malloc((t + r3) * sizeof(double)))) return -1;
    double *rho = *scratch, *c2 = rho + t;
    for (size_t s = 0; s < t; s++) {
        double v = d[s];
        for (size_t e = 0; e < r3; e++) v -= u3[s * r3 + e] * c[e];
        rho[s] = v;
    }
    for (size_t e = 0; e < r3; e++) c2[e] = 0;
    for (size_t s = 0; s < t; s++)
        for (size_t e = 0; e < r3; e++) c2[e] += u3[s * r3 + e] * rho[s];
    for (size_t s = 0; s < t; s++)
        for (size_t e = 0; e < r3; e++) rho[s] -= u3[s * r3 + e] * c2[e];
    for (size_t e = 0; e < r3; e++) c[e] += c2[e];
    return mct_sumsq(rho, t);
}
