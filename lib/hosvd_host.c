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
 * refines only where sigma_1 / sigma_r > MCT_HOSVD_REFINE_SPREAD (a random 100 x 20 x 18000 tensor
 * has at most 2.1, a motion database 10 to 1000). A tall mode goes first: where its factor
 * keeps all of the tensor (compressible), the other modes and the core come from the
 * compressed tensor X x_t U_t^T (a database's M x N x r3 coordinates, which the recognizer
 * keeps as C0) instead of further passes over X. The core is a chain of dgemm mode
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

void mct_hosvd_mirror_upper(double *g, size_t n) {
    for (size_t r = 1; r < n; r++)
        for (size_t c = 0; c < r; c++) g[r * n + c] = g[c * n + r];
}

/* Whether the Gram's eigenvalues w (n, descending; each entry a sum of `len` products)
 * resolve the factor. A Gram's values carry an absolute error of about `noise` = eps
 * sigma_1^2 (formation and eigensolver), so a value within noise of the rank threshold
 * thr^2 cannot be placed on either side of it. Trusted when every value is clearly above
 * or below thr^2 (or the rank `want` was given) and sigma_r >= sigma_1 / GRAM_SPREAD. */
int mct_hosvd_gram_trusted(const double *w, size_t n, size_t len, size_t want, double thr,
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
int mct_hosvd_first_order(const double *K, size_t n, size_t r, double *a) {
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

/* Each column's entry of largest magnitude over the rows of u (m x k, m >= 1), first on
 * ties: mag[c] its magnitude, val[c] the entry, continued from mag and val where `more` (a
 * later block of rows), else started at row 0. One pass, row by row, without an index: a
 * blend for the entry and compares free to be selects, a form GCC vectorizes. */
MCT_CLONES MCT_NO_TRAPPING_MATH
void mct_hosvd_column_peaks(const double *restrict u, size_t m, size_t k, int more,
                            double *restrict mag, double *restrict val) {
    for (size_t c = 0; c < k && !more; c++) {
        mag[c] = fabs(u[c]);
        val[c] = u[c];
    }
    for (size_t r = more ? 0 : 1; r < m; r++)
        for (size_t c = 0; c < k; c++) {
            double x = u[r * k + c], v = x < 0 ? -x : x, s = mag[c];
            double mk = v > s ? 1.0 : 0.0; /* a blend, exact: u is finite */
            val[c] = mk * x + (1.0 - mk) * val[c];
            mag[c] = v > s ? v : s;
        }
}

void mct_hosvd_sign_columns(double *u, size_t m, size_t k, int peak, double *sign, double *val) {
    if (!peak) mct_hosvd_column_peaks(u, m, k, 0, sign, val);
    int flip = 0;
    for (size_t c = 0; c < k; c++) {
        sign[c] = val[c] < 0 ? -1.0 : 1.0;
        flip |= sign[c] < 0;
    }
    if (flip) /* a pass over u only where some column changes */
        for (size_t r = 0; r < m; r++)
            for (size_t c = 0; c < k; c++) u[r * k + c] *= sign[c];
}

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
        cblas_dsyrk(CblasRowMajor, CblasUpper, CblasTrans, (int)i, (int)a, 1.0, x, (int)i, 0.0, g,
                    (int)i);
    } else if (a == 1 || b >= 64) { /* the A slabs (I x B, contiguous), summed */
        for (size_t p = 0; p < a; p++)
            cblas_dsyrk(CblasRowMajor, CblasUpper, CblasNoTrans, (int)i, (int)b, 1.0, x + p * i * b,
                        (int)b, p ? 1.0 : 0.0, g, (int)i);
    } else { /* short rows: unfold first, then one product */
        host_unfold(x, a, i, b, tmp);
        cblas_dsyrk(CblasRowMajor, CblasUpper, CblasNoTrans, (int)i, (int)(a * b), 1.0, tmp,
                    (int)(a * b), 0.0, g, (int)i);
    }
    mct_hosvd_mirror_upper(g, i);
}

/* K (I x I) = W W^T with W = U^T X_(n) (U = u, I x I), x viewed as (A, I, B), W formed cb
 * columns at a time in y (I x cb): one pass over x, W never whole. */
static void refined_gram(const double *x, size_t a, size_t i, size_t b, const double *u, double *y,
                         size_t cb, double *k) {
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
                cblas_dgemm(CblasRowMajor, CblasTrans, CblasNoTrans, (int)i, (int)n, (int)i, 1.0, u,
                            (int)i, x + p * i * b + c0, (int)b, 0.0, y, (int)n);
                cblas_dsyrk(CblasRowMajor, CblasUpper, CblasNoTrans, (int)i, (int)n, 1.0, y, (int)n,
                            first ? 0.0 : 1.0, k, (int)i);
                first = 0;
            }
    }
    mct_hosvd_mirror_upper(k, i);
}

/* A wide mode from its Gram into md (u, r) and sv; refined unless force (method GRAM).
 * *ok = 0 when it cannot be trusted. tmp: A I B doubles. */
static mct_status factor_wide(mct_context *ctx, const double *x, mct_host_mode *md, double thr,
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
    } else if (!(*ok = mct_hosvd_gram_trusted(w, i, j, want, thr, &r))) {
        goto cleanup;
    }
    u = malloc(i * r * sizeof(double));
    MCT_CHECK(!u, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc(%zu x %zu) failed", i, r);
    if (force || sv[0] <= MCT_HOSVD_REFINE_SPREAD * sv[r - 1]) {
        for (size_t row = 0; row < i; row++) memcpy(u + row * r, g + row * i, r * sizeof(double));
    } else { /* K = W W^T with W = U^T X_(n), a block of columns at a time; U <- U (I + A) */
        size_t cb = b > 1 && b < REFINE_BLOCK ? b : REFINE_BLOCK;
        y = malloc(i * cb * sizeof(double));
        km = malloc(i * i * sizeof(double));
        rot = malloc(i * r * sizeof(double));
        MCT_CHECK(!y || !km || !rot, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc failed");
        refined_gram(x, a, i, b, g, y, cb, km);
        if (!(*ok = mct_hosvd_first_order(km, i, r, rot))) goto cleanup;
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

/* Factor n on the host into md (u, r; yn for a tall Gram factor) and sv (min(I, J)
 * values); tmp holds A I B doubles. jfull: the column count of the unfolding whose rank
 * threshold applies (the original tensor's, where x is its compressed form; 0: x's own). */
static mct_status host_factor(mct_context *ctx, const double *x, const size_t *shape, size_t order,
                              size_t mode, size_t jfull, const mct_hosvd_options *o, double *sv,
                              double *tmp, mct_host_mode *md) {
    mct_status st = MCT_OK;
    size_t a, i, b;
    mct_view3(shape, order, mode, &a, &i, &b);
    size_t j = a * b, k = i < j ? i : j, want = o->rank ? o->rank[mode] : 0, r;
    size_t jt = jfull ? jfull : j; /* the threshold's size: the original unfolding's */
    double *g = NULL, *vecs = NULL, *sign = NULL;
    double *best = NULL;
    int ok = 0, force = o->method == MCT_FACTOR_GRAM;
    double svd_thr = o->tol > 0 ? o->tol : (double)(i > jt ? i : jt) * DBL_EPSILON;
    double thr = force ? (o->tol > 0 ? o->tol : sqrt((double)i * DBL_EPSILON)) : svd_thr;
    *md = (mct_host_mode){a, i, b, j, 0, NULL, NULL, NULL};
    MCT_CHECK(want > k, MCT_ERR_RANK,
              "mct_hosvd_compute: rank[%zu] = %zu but the mode-%zu unfolding is %zu x %zu "
              "(at most %zu)",
              mode, want, mode, i, j, k);
    if (o->method != MCT_FACTOR_SVD) {
        if (i > j)
            MCT_TRY(mct_hosvd_factor_tall(ctx, x, md, thr, want, force, sv, tmp, &ok));
        else
            MCT_TRY(factor_wide(ctx, x, md, thr, want, force, sv, tmp, &ok));
    }
    if (!ok) { /* LAPACK's SVD of the unfolding */
        g = malloc(i * j * sizeof(double));
        vecs = malloc(i * k * sizeof(double));
        MCT_CHECK(!g || !vecs, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc(%zu x %zu) failed", i, j);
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
    best = malloc(md->r * sizeof(double));
    MCT_CHECK(!sign || !best, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc failed");
    mct_hosvd_sign_columns(md->u, i, md->r, md->peak != NULL, sign, md->peak ? md->peak : best);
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

/* A tall mode's yn (R x A B, NumPy order) folded into a malloc'd (A, R, B) tensor: x x_n U^T. */
static double *fold_yn(const mct_host_mode *f) {
    double *y = malloc(f->a * f->r * f->b * sizeof(double));
    if (y)
        for (size_t p = 0; p < f->a; p++)
            for (size_t q = 0; q < f->r; q++)
                memcpy(y + (p * f->r + q) * f->b, f->yn + q * f->j + p * f->b,
                       f->b * sizeof(double));
    return y;
}

/* The core Z = x x_0 U_0^T ... on the host into *core (malloc'd); a tall Gram mode's
 * product is its yn, folded, and comes first. done < order: x already holds mode done's
 * product (the compressed tensor), whose factor is skipped. */
static mct_status host_core(mct_context *ctx, const double *x, const size_t *shape, size_t order,
                            const mct_host_mode *md, size_t done, double **core) {
    mct_status st = MCT_OK;
    size_t cs[MCT_MAX_ORDER], first = order, c = 1;
    double *cur = NULL, *nxt = NULL;
    memcpy(cs, shape, order * sizeof(size_t));
    for (size_t m = 0; m < order && done == order; m++)
        if (md[m].yn) first = m;
    const double *src = x;
    if (first < order) { /* yn folded */
        cur = fold_yn(&md[first]);
        MCT_CHECK(!cur, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc failed");
        cs[first] = md[first].r;
        src = cur;
    }
    for (size_t m = 0; m < order; m++) {
        if (m == first || m == done) continue;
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

/* Whether the modes other than the tall mode t (factored into f) can be factored on the
 * compressed tensor Y = x x_t U_t^T, M x N x r3 for a database, instead of on x: x's
 * unfoldings are Y's times U_t, so their Grams are Y's, up to the values that U_t drops. It
 * may drop only values below COMPRESS_DROP sigma_1, whose squares change a Gram by 1e-16 of
 * its largest entry (rounding), and every requested rank must fit Y's unfoldings. Then the
 * other modes cost passes over Y (K r3 entries) instead of over x (K T). */
#define COMPRESS_DROP 1e-8
static int compressible(const mct_hosvd *h, const mct_hosvd_options *o, size_t t,
                        const mct_host_mode *f) {
    if (h->order < 2 || !f->yn || !(h->sv[t][0] > 0)) return 0; /* order 1: nothing to gain */
    if (f->r < f->j && !(h->sv[t][f->r] <= COMPRESS_DROP * h->sv[t][0])) return 0;
    size_t ys[MCT_MAX_ORDER];
    memcpy(ys, h->shape, h->order * sizeof(size_t));
    ys[t] = f->r;
    for (size_t m = 0; m < h->order; m++) {
        size_t a, i, b, want = o->rank ? o->rank[m] : 0;
        mct_view3(ys, h->order, m, &a, &i, &b);
        if (m != t && want > (i < a * b ? i : a * b)) return 0;
    }
    return 1;
}

/* Whether factoring x (shape) needs host_factor's scratch copy: short rows or fibres. */
static int needs_tmp(const size_t *shape, size_t order) {
    int need = 0;
    for (size_t m = 0; m < order; m++) {
        size_t a, i, b;
        mct_view3(shape, order, m, &a, &i, &b);
        need |= a > 1 && b > 1 && (i > a * b || b < 64);
    }
    return need;
}

/* The other modes and the core on the compressed tensor y (h->shape with mode t at rank
 * md[t].r; see compressible); y becomes h->coords. tmp: NULL or at least y's size. */
static mct_status compressed_modes(mct_context *ctx, double *y, size_t t,
                                   const mct_hosvd_options *o, double *tmp, mct_host_mode *md,
                                   mct_hosvd *h) {
    mct_status st = MCT_OK;
    size_t ys[MCT_MAX_ORDER], ny = 1;
    memcpy(ys, h->shape, h->order * sizeof(size_t));
    ys[t] = md[t].r;
    for (size_t m = 0; m < h->order; m++) ny *= ys[m];
    double *own = NULL;
    if (!tmp && needs_tmp(ys, h->order)) tmp = own = malloc(ny * sizeof(double));
    MCT_CHECK(needs_tmp(ys, h->order) && !tmp, MCT_ERR_NOMEM,
              "mct_hosvd_compute: malloc of %zu doubles failed", ny);
    for (size_t m = 0; m < h->order; m++) {
        if (m == t) continue;
        size_t a, i, b, ay, by;
        mct_view3(h->shape, h->order, m, &a, &i, &b);
        mct_view3(ys, h->order, m, &ay, &i, &by);
        MCT_TRY(host_factor(ctx, y, ys, h->order, m, a * b, o, h->sv[m], tmp, &md[m]));
        h->rank[m] = md[m].r;
        for (size_t c = i < ay * by ? i : ay * by; c < h->nsv[m]; c++) h->sv[m][c] = 0.0;
    }
    MCT_TRY(host_core(ctx, y, ys, h->order, md, t, &h->core));
    h->coords = y;
    h->coords_mode = t;
cleanup:
    free(own);
    return st;
}

mct_status mct_hosvd_host(mct_context *ctx, const double *x, size_t n, const mct_hosvd_options *o,
                          mct_hosvd *h) {
    mct_status st = MCT_OK;
    mct_host_mode md[MCT_MAX_ORDER];
    memset(md, 0, sizeof md);
    double *tmp = NULL, *y = NULL;
    size_t tall = h->order; /* at most one mode is tall (I > J) */
    for (size_t m = 0; m < h->order; m++) {
        size_t a, i, b;
        mct_view3(h->shape, h->order, m, &a, &i, &b);
        if (i > a * b) tall = m;
    }
    int need = needs_tmp(h->shape, h->order); /* a copy of x for short rows or fibres */
    if (need) tmp = malloc(n * sizeof(double));
    mct_blas_region region = mct_blas_enter(1);
    MCT_CHECK(need && !tmp, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc of %zu doubles failed", n);
    if (!region.granted) {
        st = mct_blas_nomem(ctx, "mct_hosvd_compute");
        goto cleanup;
    }
    if (tall < h->order) { /* first: its yn may carry the other modes (compressible) */
        MCT_TRY(host_factor(ctx, x, h->shape, h->order, tall, 0, o, h->sv[tall], tmp, &md[tall]));
        h->rank[tall] = md[tall].r;
        if (compressible(h, o, tall, &md[tall])) {
            y = fold_yn(&md[tall]);
            MCT_CHECK(!y, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc failed");
            MCT_TRY(compressed_modes(ctx, y, tall, o, tmp, md, h));
            y = NULL; /* h->coords */
        }
    }
    if (!h->coords) {
        for (size_t m = 0; m < h->order; m++) {
            if (m == tall) continue;
            MCT_TRY(host_factor(ctx, x, h->shape, h->order, m, 0, o, h->sv[m], tmp, &md[m]));
            h->rank[m] = md[m].r;
        }
        MCT_TRY(host_core(ctx, x, h->shape, h->order, md, h->order, &h->core));
    }
    for (size_t m = 0; m < h->order; m++) {
        h->factor[m] = md[m].u;
        md[m].u = NULL;
    }
cleanup:
    mct_blas_leave(region);
    for (size_t m = 0; m < MCT_MAX_ORDER; m++) {
        free(md[m].u);
        free(md[m].yn);
        free(md[m].peak);
    }
    free(y);
    free(tmp);
    return st;
}
