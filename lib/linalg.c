/* linalg.c - LAPACKE wrappers (the recognizers' per-candidate LAPACK calls stay beside their
 * workspaces in recognize_fast.c) and small host matrix helpers. Row-major throughout. */
#include "internal.h"

#include <float.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* LAPACKE's own allocation failures (its work arrays, its row-major copies) */
#define LAPACK_NOMEM(info)                                                                         \
    ((info) == LAPACK_WORK_MEMORY_ERROR || (info) == LAPACK_TRANSPOSE_MEMORY_ERROR)

mct_status mct_svd(mct_context *ctx, double *a, size_t m, size_t n, double *u, double *s,
                   double *vt) {
    size_t k = m < n ? m : n;
    double *vt_own = NULL, *copy = NULL, *superb = NULL;
    mct_status st = MCT_OK;
    mct_blas_region region = {1, 0, 0}; /* not entered yet */
    if (!vt) {
        vt_own = malloc(k * n * sizeof(double));
        MCT_CHECK(!vt_own, MCT_ERR_NOMEM, "mct_svd: malloc(%zu x %zu) failed", k, n);
        vt = vt_own;
    }
    /* dgesdd destroys a; keep a copy for the dgesvd fallback */
    copy = malloc(m * n * sizeof(double));
    MCT_CHECK(!copy, MCT_ERR_NOMEM, "mct_svd: malloc(%zu x %zu) failed", m, n);
    memcpy(copy, a, m * n * sizeof(double));
    region = mct_blas_enter(1);
    if (!region.granted) {
        st = mct_blas_nomem(ctx, "mct_svd");
        goto cleanup;
    }
    lapack_int info = LAPACKE_dgesdd(LAPACK_ROW_MAJOR, 'S', (lapack_int)m, (lapack_int)n, a,
                                     (lapack_int)n, s, u, (lapack_int)k, vt, (lapack_int)n);
    if (info > 0) { /* divide and conquer did not converge: QR iteration instead */
        superb = malloc((k > 1 ? k : 2) * sizeof(double));
        MCT_CHECK(!superb, MCT_ERR_NOMEM, "mct_svd: malloc failed");
        info = LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'S', 'S', (lapack_int)m, (lapack_int)n, copy,
                              (lapack_int)n, s, u, (lapack_int)k, vt, (lapack_int)n, superb);
    }
    MCT_CHECK(LAPACK_NOMEM(info), MCT_ERR_NOMEM,
              "LAPACKE_dgesdd/dgesvd(%zu x %zu): its workspace "
              "could not be allocated",
              m, n);
    MCT_CHECK(info != 0, MCT_ERR_LAPACK, "LAPACKE_dgesdd/dgesvd(%zu x %zu): info %d", m, n,
              (int)info);
cleanup:
    mct_blas_leave(region);
    free(vt_own);
    free(copy);
    free(superb);
    return st;
}

mct_status mct_syev_desc(mct_context *ctx, double *g, size_t n, double *w) {
    mct_status st = MCT_OK;
    mct_blas_region region = mct_blas_enter(1);
    if (!region.granted) return mct_blas_nomem(ctx, "mct_syev_desc");
    lapack_int info =
        LAPACKE_dsyevd(LAPACK_ROW_MAJOR, 'V', 'U', (lapack_int)n, g, (lapack_int)n, w);
    mct_blas_leave(region);
    MCT_CHECK(LAPACK_NOMEM(info), MCT_ERR_NOMEM,
              "LAPACKE_dsyevd(%zu x %zu): its workspace could not be allocated", n, n);
    MCT_CHECK(info != 0, MCT_ERR_LAPACK, "LAPACKE_dsyevd(%zu x %zu): info %d", n, n, (int)info);
    /* ascending -> descending: reverse the values and the columns */
    for (size_t c = 0; c < n / 2; c++) {
        size_t d = n - 1 - c;
        double t = w[c];
        w[c] = w[d];
        w[d] = t;
        for (size_t r = 0; r < n; r++) {
            t = g[r * n + c];
            g[r * n + c] = g[r * n + d];
            g[r * n + d] = t;
        }
    }
cleanup:
    return st;
}

int mct_pow2_exponent(double big, int lim) {
    if (big == 0 || (big >= ldexp(1.0, -lim) && big <= ldexp(1.0, lim))) return 0;
    return -ilogb(big);
}

/* max |x| over n entries into *amax, and the index of the first entry that is not finite
 * (n: none), in one pass: blocks of 4096 without a branch per entry; a block with a NaN or an
 * infinity is searched again for its first one. */
MCT_CLONES MCT_NO_TRAPPING_MATH
size_t mct_max_finite(const double *x, size_t n, double *amax) {
    double big = 0;
    for (size_t e0 = 0; e0 < n; e0 += 4096) {
        size_t e1 = n - e0 < 4096 ? n : e0 + 4096;
        double m = 0;
        int bad = 0;
        for (size_t e = e0; e < e1; e++) {
            double v = fabs(x[e]);
            bad |= !(v <= DBL_MAX);
            m = v > m ? v : m;
        }
        if (bad)
            for (size_t e = e0; e < e1; e++)
                if (!isfinite(x[e])) return e;
        big = m > big ? m : big;
    }
    *amax = big;
    return n;
}

double mct_sumsq(const double *v, size_t n) {
    double s = 0;
    for (size_t k = 0; k < n; k++) s += v[k] * v[k];
    return s;
}

void mct_transpose(const double *a, size_t m, size_t n, double *t) {
    for (size_t i = 0; i < m; i++)
        for (size_t j = 0; j < n; j++) t[j * m + i] = a[i * n + j];
}
