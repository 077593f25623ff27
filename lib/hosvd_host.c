/* hosvd_host.c - the HOSVD's host route: OpenBLAS on the caller's array, no device buffers.
 *
 * Taken on a CPU device (PoCL), where kernel launches, buffer copies and PoCL's thread start
 * cost more than the arithmetic of a small tensor (10 x 3 x 18000: 35-55 ms through PoCL and
 * dgesdd, a few ms here). Each factor comes from the Gram matrix of the smaller side of X_(n):
 *  - wide (I <= J): G = X_(n) X_(n)^T (dsyrk), U = its eigenvectors;
 *  - tall (I > J, the T mode of a database): H = X_(n)^T X_(n) (J x J) = V L V^T, and
 *    U = X_(n) V L^-1/2 (dgemm);
 * then (method AUTO) one refinement that gives back the SVD's accuracy: the Gram of the
 * rotated unfolding (W = U^T X_(n), or B = X_(n) V) is diagonal up to the Gram's error, and
 * computed from W (B) its entries are accurate relative to the values they hold, so the
 * first-order rotation A_kl = K_kl / (K_ll - K_kk) that diagonalizes it fixes the factor
 * to eps sigma_1 / |sigma_k - sigma_l| (the SVD's bound) and sqrt(K_kk) gives the singular
 * values. That costs two to three times the Gram itself, and buys little where the values
 * are close together: the Gram's errors are (sigma_1 / sigma_k) times the SVD's, so AUTO
 * refines only where sigma_1 / sigma_r > REFINE_SPREAD (a random 100 x 20 x 18000 tensor
 * has at most 2.1, a motion database 10 to 1000). The core is a chain of dgemm mode
 * products. Where a Gram cannot be trusted
 * (gram_trusted, or a rotation angle above REFINE_MAX_ANGLE: nearly equal values, where the
 * first order fails) that mode takes LAPACK's SVD of its unfolding. method GRAM skips the
 * refinement (Gram accuracy, eps sigma_1^2 / sigma_k, documented). The tensor is scaled by
 * a power of two first (mct_hosvd_compute), so no Gram underflows or overflows. */
#include "hosvd_internal.h"

#include <cblas.h>
#include <float.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>


#define GRAM_SPREAD 1e4       /* sigma_1 / sigma_r beyond which AUTO takes the SVD */
#define REFINE_MAX_ANGLE 1e-7 /* the first order's error is the angle squared */
#define REFINE_SPREAD 3.0     /* AUTO refines a Gram whose sigma_1 / sigma_r exceeds this */
#define SHORTCUT_MAX_ERROR 1e-12 /* a tall mode's U^T X from its eigenpairs up to this */
#define REFINE_BLOCK 512      /* columns of W formed at a time (stays in cache) */

int mct_hosvd_use_host(const mct_context *ctx) {
    const char *env = getenv("MCT_HOSVD_ROUTE"); /* "host" or "device": tests, benchmarks */
    if (env && strcmp(env, "device") == 0) return 0;
    if (env && strcmp(env, "host") == 0) return 1;
    return ctx->info.is_cpu;
}

/* m (I x A*B) = the NumPy unfolding of x viewed as (A, I, B) */
static void host_unfold(const double *x, size_t a, size_t i, size_t b, double *m) {
    for (size_t p = 0; p < a; p++)
        for (size_t q = 0; q < i; q++)
            memcpy(m + q * a * b + p * b, x + (p * i + q) * b, b * sizeof(double));
}

static void mirror_upper(double *g, size_t n) {
    for (size_t r = 1; r < n; r++)
        for (size_t c = 0; c < r; c++) g[r * n + c] = g[c * n + r];
}

/* Whether the Gram's eigenvalues w (n, descending; each entry a sum of `len` products)
 * resolve the factor. A Gram's values carry an absolute error of about `noise` = eps
 * sigma_1^2 (formation and eigensolver), so a value within noise of the rank threshold
 * thr^2 cannot be placed on either side of it. Trusted when every value is clearly above
 * or below thr^2 (or the rank `want` was given) and sigma_r >= sigma_1 / GRAM_SPREAD. */
static int gram_trusted(const double *w, size_t n, size_t len, size_t want, double thr,
                        size_t *rank) {
    if (!(w[0] > 0)) return 0;
    double noise = (16.0 + 2.0 * sqrt((double)len) + (double)n) * DBL_EPSILON * w[0];
    size_t r = want;
    if (!want) {
        double t2 = thr * thr * w[0];
        for (size_t k = 0; k < n; k++) {
            if (fabs(w[k] - t2) <= noise) return 0;
            if (w[k] > t2) r++;
        }
    }
    if (r == 0 || w[r - 1] <= noise || w[r - 1] < w[0] / (GRAM_SPREAD * GRAM_SPREAD)) return 0;
    *rank = r;
    return 1;
}

/* The first-order rotation of the nearly diagonal symmetric K (n x n) into a (n x n):
 * a_kl = delta_kl + K_kl / (K_ll - K_kk) for the columns l < r (all rows k); 0 when some
 * angle with a kept column exceeds REFINE_MAX_ANGLE or the diagonal is not descending. */
static int first_order(const double *K, size_t n, size_t r, double *a) {
    for (size_t l = 0; l < r; l++) {
        if (l && K[l * n + l] > K[(l - 1) * n + l - 1]) return 0;
        for (size_t k = 0; k < n; k++) {
            double v = k == l ? 1.0 : K[k * n + l] / (K[l * n + l] - K[k * n + k]);
            if (k != l && !(fabs(v) <= REFINE_MAX_ANGLE)) return 0;
            a[k * r + l] = v;
        }
    }
    return 1;
}

/* Flip columns of u (m x k) so that each one's entry of largest magnitude is positive (first
 * on ties, as mct_sign_largest_positive); sign[c] = the factor applied to column c; best
 * holds k entries of scratch. */
static void sign_columns(double *u, size_t m, size_t k, double *sign, size_t *best) {
    for (size_t c = 0; c < k; c++) best[c] = 0; /* one pass, row by row */
    for (size_t r = 1; r < m; r++)
        for (size_t c = 0; c < k; c++)
            if (fabs(u[r * k + c]) > fabs(u[best[c] * k + c])) best[c] = r;
    for (size_t c = 0; c < k; c++) sign[c] = u[best[c] * k + c] < 0 ? -1.0 : 1.0;
    for (size_t r = 0; r < m; r++)
        for (size_t c = 0; c < k; c++) u[r * k + c] *= sign[c];
}

/* One mode of the host route: x viewed as (a, i, b), j = a b; the factor u (i x r); for a
 * tall Gram factor also yn = (X x_n U^T)_(n) (r x j). */
typedef struct {
    size_t a, i, b, j, r;
    double *u, *yn;
} host_mode;

/* y = x x_m U^T: x viewed as (A, I, B), U (I x R) with leading dimension ldu, y (A, R, B). */
static void host_mode_product(const double *x, size_t a, size_t i, size_t b, const double *u,
                              size_t r, size_t ldu, double *y) {
    if (b == 1) {
        cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)a, (int)r, (int)i, 1.0, x,
                    (int)i, u, (int)ldu, 0.0, y, (int)r);
        return;
    }
    for (size_t p = 0; p < a; p++)
        cblas_dgemm(CblasRowMajor, CblasTrans, CblasNoTrans, (int)r, (int)b, (int)i, 1.0, u,
                    (int)ldu, x + p * i * b, (int)b, 0.0, y + p * r * b, (int)b);
}

/* G (I x I) = X_(n) X_(n)^T of x viewed as (A, I, B); tmp (A I B doubles) for short rows. */
static void gram_wide(const double *x, size_t a, size_t i, size_t b, double *g, double *tmp) {
    if (b == 1) { /* X_(n) = M^T, M = A x I */
        cblas_dsyrk(CblasRowMajor, CblasUpper, CblasTrans, (int)i, (int)a, 1.0, x, (int)i, 0.0,
                    g, (int)i);
    } else if (a == 1 || b >= 64) { /* the A slabs (I x B, contiguous), summed */
        for (size_t p = 0; p < a; p++)
            cblas_dsyrk(CblasRowMajor, CblasUpper, CblasNoTrans, (int)i, (int)b, 1.0,
                        x + p * i * b, (int)b, p ? 1.0 : 0.0, g, (int)i);
    } else { /* short rows: unfold first, then one product */
        host_unfold(x, a, i, b, tmp);
        cblas_dsyrk(CblasRowMajor, CblasUpper, CblasNoTrans, (int)i, (int)(a * b), 1.0, tmp,
                    (int)(a * b), 0.0, g, (int)i);
    }
    mirror_upper(g, i);
}

/* K (I x I) = W W^T with W = U^T X_(n) (U = u, I x I), x viewed as (A, I, B), W formed cb
 * columns at a time in y (I x cb): one pass over x, W never whole. */
static void refined_gram(const double *x, size_t a, size_t i, size_t b, const double *u,
                         double *y, size_t cb, double *k) {
    int first = 1;
    if (b == 1) { /* X_(n) = M^T (M = A x I): W^T = M U, rows of M in blocks */
        for (size_t p0 = 0; p0 < a; p0 += cb) {
            size_t n = a - p0 < cb ? a - p0 : cb;
            cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)n, (int)i, (int)i, 1.0,
                        x + p0 * i, (int)i, u, (int)i, 0.0, y, (int)i);
            cblas_dsyrk(CblasRowMajor, CblasUpper, CblasTrans, (int)i, (int)n, 1.0, y, (int)i,
                        first ? 0.0 : 1.0, k, (int)i);
            first = 0;
        }
    } else {
        for (size_t p = 0; p < a; p++)
            for (size_t c0 = 0; c0 < b; c0 += cb) {
                size_t n = b - c0 < cb ? b - c0 : cb;
                cblas_dgemm(CblasRowMajor, CblasTrans, CblasNoTrans, (int)i, (int)n, (int)i, 1.0,
                            u, (int)i, x + p * i * b + c0, (int)b, 0.0, y, (int)n);
                cblas_dsyrk(CblasRowMajor, CblasUpper, CblasNoTrans, (int)i, (int)n, 1.0, y,
                            (int)n, first ? 0.0 : 1.0, k, (int)i);
                first = 0;
            }
    }
    mirror_upper(k, i);
}

/* A wide mode from its Gram into md (u, r) and sv; refined unless force (method GRAM).
 * *ok = 0 when it cannot be trusted. tmp: A I B doubles. */
static mct_status factor_wide(mct_context *ctx, const double *x, host_mode *md, double thr,
                              size_t want, int force, double *sv, double *tmp, int *ok) {
    mct_status st = MCT_OK;
    size_t a = md->a, i = md->i, b = md->b, j = md->j, k = i < j ? i : j, r = 0;
    double *g = malloc(i * i * sizeof(double)), *w = malloc(i * sizeof(double));
    double *y = NULL, *km = NULL, *rot = NULL, *u = NULL;
    MCT_CHECK(!g || !w, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc(%zu x %zu) failed", i, i);
    gram_wide(x, a, i, b, g, tmp);
    MCT_TRY(mct_syev_desc(ctx, g, i, w));
    for (size_t c = 0; c < k; c++) sv[c] = w[c] > 0 ? sqrt(w[c]) : 0.0;
    *ok = 1;
    if (force) { /* method GRAM: the values the Gram resolves */
        while (r < k && sv[r] > thr * sv[0]) r++;
        r = want ? want : r ? r : 1; /* a zero tensor keeps one (zero) component */
    } else if (!(*ok = gram_trusted(w, i, j, want, thr, &r))) {
        goto cleanup;
    }
    u = malloc(i * r * sizeof(double));
    MCT_CHECK(!u, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc(%zu x %zu) failed", i, r);
    if (force || sv[0] <= REFINE_SPREAD * sv[r - 1]) {
        for (size_t row = 0; row < i; row++) memcpy(u + row * r, g + row * i, r * sizeof(double));
    } else { /* K = W W^T with W = U^T X_(n), a block of columns at a time; U <- U (I + A) */
        size_t cb = b > 1 && b < REFINE_BLOCK ? b : REFINE_BLOCK;
        y = malloc(i * cb * sizeof(double));
        km = malloc(i * i * sizeof(double));
        rot = malloc(i * r * sizeof(double));
        MCT_CHECK(!y || !km || !rot, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc failed");
        refined_gram(x, a, i, b, g, y, cb, km);
        if (!(*ok = first_order(km, i, r, rot))) goto cleanup;
        cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)i, (int)r, (int)i, 1.0, g,
                    (int)i, rot, (int)r, 0.0, u, (int)r);
        for (size_t c = 0; c < r; c++) sv[c] = sqrt(km[c * i + c]);
        for (size_t c = r; c < k; c++) sv[c] = fmin(sv[c], sv[r - 1]);
    }
    md->u = u;
    md->r = r;
    u = NULL;
cleanup:
    free(g);
    free(w);
    free(y);
    free(km);
    free(rot);
    free(u);
    return st;
}

/* A tall mode (I > J) from H = X_(n)^T X_(n) into md (u, r, yn) and sv; refined unless force
 * (then one Cholesky-QR step makes U orthonormal). *ok = 0 when it cannot be trusted.
 * tmp: A I B doubles. */
static mct_status factor_tall(mct_context *ctx, const double *x, host_mode *md, double thr,
                              size_t want, int force, double *sv, double *tmp, int *ok) {
    mct_status st = MCT_OK;
    size_t a = md->a, i = md->i, b = md->b, j = md->j, r = 0;
    double *h = malloc(j * j * sizeof(double)), *w = malloc(j * sizeof(double));
    double *u = NULL, *yn = NULL, *km = NULL, *rot = NULL;
    MCT_CHECK(!h || !w, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc(%zu x %zu) failed", j, j);
    /* X_(n) = op(M): M^T when b == 1 (M = x, A x I), M when a == 1 (M = x, I x B), else the
     * fibres F (J x I) transposed */
    const double *m = x;
    int trans = 1;
    size_t ldm = i;
    if (b != 1 && a == 1) {
        trans = 0;
        ldm = b;
    } else if (b != 1) {
        for (size_t p = 0; p < a; p++) mct_transpose(x + p * i * b, i, b, tmp + p * b * i);
        m = tmp;
    }
    cblas_dsyrk(CblasRowMajor, CblasUpper, trans ? CblasNoTrans : CblasTrans, (int)j, (int)i, 1.0,
                m, (int)ldm, 0.0, h, (int)j);
    mirror_upper(h, j);
    MCT_TRY(mct_syev_desc(ctx, h, j, w));
    for (size_t c = 0; c < j; c++) sv[c] = w[c] > 0 ? sqrt(w[c]) : 0.0;
    if (force) {
        while (r < j && sv[r] > thr * sv[0]) r++;
        if (want) r = want;
        *ok = r > 0 && sv[r - 1] > 0;
    } else {
        *ok = gram_trusted(w, j, i, want, thr, &r);
    }
    if (!*ok) goto cleanup;
    u = malloc(i * r * sizeof(double));
    yn = malloc(r * j * sizeof(double));
    km = malloc(r * r * sizeof(double));
    rot = malloc(r * r * sizeof(double));
    MCT_CHECK(!u || !yn || !km || !rot, MCT_ERR_NOMEM,
              "mct_hosvd_compute: malloc(%zu x %zu) failed", i, r);
    /* B = X_(n) V_r into u; K = B^T B */
    cblas_dgemm(CblasRowMajor, trans ? CblasTrans : CblasNoTrans, CblasNoTrans, (int)i, (int)r,
                (int)j, 1.0, m, (int)ldm, h, (int)j, 0.0, u, (int)r);
    if (force || sv[0] <= REFINE_SPREAD * sv[r - 1]) {
        /* U = B L^-1/2, then U^T U = R^T R, U <- U R^-1, yn = R^-T L^1/2 V_r^T */
        for (size_t row = 0; row < i; row++)
            for (size_t c = 0; c < r; c++) u[row * r + c] /= sv[c];
        /* U's columns are orthogonal to about eps (sigma_1 / sigma_r)^2 sqrt(J): the
         * Cholesky-QR step only where that shows (R = I otherwise) */
        double spread = sv[0] / sv[r - 1];
        int step = spread * spread * sqrt((double)j) * DBL_EPSILON > SHORTCUT_MAX_ERROR;
        if (step) {
            cblas_dsyrk(CblasRowMajor, CblasUpper, CblasTrans, (int)r, (int)i, 1.0, u, (int)r,
                        0.0, km, (int)r);
            if (!(*ok = LAPACKE_dpotrf(LAPACK_ROW_MAJOR, 'U', (lapack_int)r, km, (lapack_int)r) ==
                        0))
                goto cleanup;
            for (size_t q = 1; q < r; q++)
                for (size_t c = 0; c < q; c++) km[q * r + c] = 0.0;
        }
        if (step)
            cblas_dtrsm(CblasRowMajor, CblasRight, CblasUpper, CblasNoTrans, CblasNonUnit, (int)i,
                        (int)r, 1.0, km, (int)r, u, (int)r);
        for (size_t c = 0; c < r; c++)
            for (size_t e = 0; e < j; e++) yn[c * j + e] = sv[c] * h[e * j + c];
        if (step)
            cblas_dtrsm(CblasRowMajor, CblasLeft, CblasUpper, CblasTrans, CblasNonUnit, (int)r,
                        (int)j, 1.0, km, (int)r, yn, (int)j);
    } else { /* K = B^T B, U = B (I + A) S^-1 with S = diag(K)^1/2 */
        cblas_dsyrk(CblasRowMajor, CblasUpper, CblasTrans, (int)r, (int)i, 1.0, u, (int)r, 0.0,
                    km, (int)r);
        mirror_upper(km, r);
        if (!(*ok = first_order(km, r, r, rot))) goto cleanup;
        for (size_t c = 0; c < r; c++) sv[c] = sqrt(km[c * r + c]);
        for (size_t c = r; c < j; c++) sv[c] = fmin(sv[c], sv[r - 1]);
        for (size_t q = 0; q < r; q++)
            for (size_t c = 0; c < r; c++) rot[q * r + c] /= sv[c];
        size_t nb = i < REFINE_BLOCK ? i : REFINE_BLOCK; /* U = B M, a block of rows at a time */
        double *bm = nb <= r ? km : malloc(nb * r * sizeof(double)); /* K is no longer needed */
        MCT_CHECK(!bm, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc(%zu x %zu) failed", nb, r);
        for (size_t r0 = 0; r0 < i; r0 += nb) {
            size_t nr = i - r0 < nb ? i - r0 : nb;
            memcpy(bm, u + r0 * r, nr * r * sizeof(double));
            cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)nr, (int)r, (int)r, 1.0,
                        bm, (int)r, rot, (int)r, 0.0, u + r0 * r, (int)r);
        }
        if (bm != km) free(bm);
        /* yn = U^T X_(n): S^-1 (I + A)^T L_r V_r^T from the eigenpairs, whose rows carry an
         * error of about eps sqrt(J) sigma_1 / sigma_k relative to the direct product's;
         * by dgemm where that could show (above 1e-12) */
        if (sv[0] / sv[r - 1] * sqrt((double)j) * DBL_EPSILON > SHORTCUT_MAX_ERROR) {
            cblas_dgemm(CblasRowMajor, CblasTrans, trans ? CblasTrans : CblasNoTrans, (int)r,
                        (int)j, (int)i, 1.0, u, (int)r, m, (int)ldm, 0.0, yn, (int)j);
        } else {
            double *lv = malloc(r * j * sizeof(double));
            MCT_CHECK(!lv, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc(%zu x %zu) failed", r, j);
            for (size_t c = 0; c < r; c++)
                for (size_t e = 0; e < j; e++) lv[c * j + e] = w[c] * h[e * j + c];
            cblas_dgemm(CblasRowMajor, CblasTrans, CblasNoTrans, (int)r, (int)j, (int)r, 1.0, rot,
                        (int)r, lv, (int)j, 0.0, yn, (int)j);
            free(lv);
        }
    }
    md->u = u;
    md->yn = yn;
    md->r = r;
    u = yn = NULL;
cleanup:
    free(h);
    free(w);
    free(u);
    free(yn);
    free(km);
    free(rot);
    return st;
}

/* Factor n on the host into md (u, r; yn for a tall Gram factor) and sv (min(I, J)
 * values); tmp holds A I B doubles. */
static mct_status host_factor(mct_context *ctx, const double *x, const size_t *shape,
                              size_t order, size_t mode, const mct_hosvd_options *o, double *sv,
                              double *tmp, host_mode *md) {
    mct_status st = MCT_OK;
    size_t a, i, b;
    mct_view3(shape, order, mode, &a, &i, &b);
    size_t j = a * b, k = i < j ? i : j, want = o->rank ? o->rank[mode] : 0, r;
    double *g = NULL, *vecs = NULL, *sign = NULL;
    size_t *best = NULL;
    int ok = 0, force = o->method == MCT_FACTOR_GRAM;
    double svd_thr = o->tol > 0 ? o->tol : (double)(i > j ? i : j) * DBL_EPSILON;
    double thr = force ? (o->tol > 0 ? o->tol : sqrt((double)i * DBL_EPSILON)) : svd_thr;
    *md = (host_mode){a, i, b, j, 0, NULL, NULL};
    MCT_CHECK(want > k, MCT_ERR_RANK,
              "mct_hosvd_compute: rank[%zu] = %zu but the mode-%zu unfolding is %zu x %zu "
              "(at most %zu)",
              mode, want, mode, i, j, k);
    if (o->method != MCT_FACTOR_SVD) {
        if (i > j)
            MCT_TRY(factor_tall(ctx, x, md, thr, want, force, sv, tmp, &ok));
        else
            MCT_TRY(factor_wide(ctx, x, md, thr, want, force, sv, tmp, &ok));
    }
    if (!ok) { /* LAPACK's SVD of the unfolding */
        g = malloc(i * j * sizeof(double));
        vecs = malloc(i * k * sizeof(double));
        MCT_CHECK(!g || !vecs, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc(%zu x %zu) failed", i,
                  j);
        host_unfold(x, a, i, b, g);
        MCT_TRY(mct_svd(ctx, g, i, j, vecs, sv, NULL));
        r = want;
        while (!want && r < k && sv[r] > svd_thr * sv[0]) r++;
        if (r == 0) r = 1; /* a zero tensor keeps one (zero) component */
        md->u = malloc(i * r * sizeof(double));
        MCT_CHECK(!md->u, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc(%zu x %zu) failed", i, r);
        for (size_t row = 0; row < i; row++)
            memcpy(md->u + row * r, vecs + row * k, r * sizeof(double));
        md->r = r;
    }
    sign = malloc(md->r * sizeof(double));
    best = malloc(md->r * sizeof(size_t));
    MCT_CHECK(!sign || !best, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc failed");
    sign_columns(md->u, i, md->r, sign, best);
    if (md->yn)
        for (size_t c = 0; c < md->r; c++)
            if (sign[c] < 0)
                for (size_t e = 0; e < j; e++) md->yn[c * j + e] = -md->yn[c * j + e];
cleanup:
    free(g);
    free(vecs);
    free(sign);
    free(best);
    return st;
}

/* The core Z = x x_0 U_0^T ... on the host into *core (malloc'd); a tall Gram mode's
 * product is its yn, folded, and comes first. */
static mct_status host_core(mct_context *ctx, const double *x, const size_t *shape, size_t order,
                            const host_mode *md, double **core) {
    mct_status st = MCT_OK;
    size_t cs[MCT_MAX_ORDER], first = order, c = 1;
    double *cur = NULL, *nxt = NULL;
    memcpy(cs, shape, order * sizeof(size_t));
    for (size_t m = 0; m < order; m++)
        if (md[m].yn) first = m;
    const double *src = x;
    if (first < order) { /* yn (R x A B, NumPy order) folded into (A, R, B) */
        const host_mode *f = &md[first];
        cur = malloc(f->a * f->r * f->b * sizeof(double));
        MCT_CHECK(!cur, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc failed");
        for (size_t p = 0; p < f->a; p++)
            for (size_t q = 0; q < f->r; q++)
                memcpy(cur + (p * f->r + q) * f->b, f->yn + q * f->j + p * f->b,
                       f->b * sizeof(double));
        cs[first] = f->r;
        src = cur;
    }
    for (size_t m = 0; m < order; m++) {
        if (m == first) continue;
        size_t a, i, b;
        mct_view3(cs, order, m, &a, &i, &b);
        nxt = malloc(a * md[m].r * b * sizeof(double));
        MCT_CHECK(!nxt, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc failed");
        host_mode_product(src, a, i, b, md[m].u, md[m].r, md[m].r, nxt);
        free(cur);
        src = cur = nxt;
        nxt = NULL;
        cs[m] = md[m].r;
    }
    for (size_t m = 0; m < order; m++) c *= cs[m];
    MCT_CHECK(!cur, MCT_ERR_INVALID_ARG, "mct_hosvd_compute: no mode product (order %zu)", order);
    *core = cur;
    cur = NULL;
cleanup:
    (void)c;
    free(cur);
    free(nxt);
    return st;
}

mct_status mct_hosvd_host(mct_context *ctx, const double *x, size_t n, const mct_hosvd_options *o,
                          mct_hosvd *h) {
    mct_status st = MCT_OK;
    host_mode md[MCT_MAX_ORDER];
    memset(md, 0, sizeof md);
    double *tmp = NULL;
    int need = 0; /* a copy of x for short rows or fibres (gram_wide, factor_tall) */
    for (size_t m = 0; m < h->order; m++) {
        size_t a, i, b;
        mct_view3(h->shape, h->order, m, &a, &i, &b);
        need |= a > 1 && b > 1 && (i > a * b || b < 64);
    }
    if (need) tmp = malloc(n * sizeof(double));
    mct_blas_region region = mct_blas_enter(1);
    MCT_CHECK(need && !tmp, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc of %zu doubles failed", n);
    if (!region.granted) {
        st = mct_blas_nomem(ctx, "mct_hosvd_compute");
        goto cleanup;
    }
    for (size_t m = 0; m < h->order; m++) {
        MCT_TRY(host_factor(ctx, x, h->shape, h->order, m, o, h->sv[m], tmp, &md[m]));
        h->rank[m] = md[m].r;
    }
    MCT_TRY(host_core(ctx, x, h->shape, h->order, md, &h->core));
    for (size_t m = 0; m < h->order; m++) {
        h->factor[m] = md[m].u;
        md[m].u = NULL;
    }
cleanup:
    mct_blas_leave(region);
    for (size_t m = 0; m < MCT_MAX_ORDER; m++) {
        free(md[m].u);
        free(md[m].yn);
    }
    free(tmp);
    return st;
}

