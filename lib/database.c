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
    size_t bad = mct_max_finite(d, m * n * t, &dmax);
    if (bad < m * n * t)
        return mct_fail(ctx, MCT_ERR_INVALID_ARG, "%s: D[%zu, %zu, %zu] is not finite", fn,
                        bad / (n * t), (bad / t) % n, bad % t);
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
    size_t bad = mct_max_finite(queries, n, &big);
    if (bad < n)
        return mct_fail(ctx, MCT_ERR_INVALID_ARG, "%s: queries[%zu, %zu] is not finite", fn,
                        bad / t, bad % t);
    if (max_abs) *max_abs = big;
    return MCT_OK;
}

mct_status mct_tucker3_compute(mct_context *ctx, const double *d, size_t m, size_t n, size_t t,
                               double dmax, const size_t *rank, double tol, mct_tucker3 *out) {
    mct_status st = MCT_OK;
    mct_hosvd *h = NULL;
    const size_t shape[3] = {m, n, t};
    mct_tucker3 f = {{0, 0, 0}, NULL, NULL, NULL, NULL, NULL};
    mct_hosvd_options ho = mct_hosvd_options_default();
    ho.method = MCT_FACTOR_AUTO; /* the SVD route wherever a Gram cannot be trusted (hosvd.c) */
    ho.rank = rank;
    ho.tol = tol;
    MCT_TRY(mct_hosvd_compute_checked(ctx, d, shape, 3, &ho, dmax, &h));
    mct_hosvd_ranks(h, f.r);
    /* the factors, not copies: no fresh pages for U3, T x r3 (the size of D when r3 = M N) */
    double *factor[3], *coords;
    size_t cmode;
    mct_hosvd_release(h, factor, &f.z, &coords, &cmode);
    f.u1 = factor[0];
    f.u2 = factor[1];
    f.u3 = factor[2];
    if (cmode == 2) /* D x3 U3^T, M x N x r3: C0 */
        f.c0 = coords;
    else
        free(coords);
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
    free(f->c0);
    f->u1 = f->u2 = f->u3 = f->z = f->c0 = NULL;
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
