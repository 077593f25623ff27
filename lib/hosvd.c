/* hosvd.c - the N-mode SVD of De Lathauwer, De Moor and Vandewalle (2000): the API, the
 * scaling, and the device (OpenCL) route; hosvd_host.c holds the host route.
 *
 * U_n = leading left singular vectors of X_(n); Z = X x_1 U_1^T ... x_N U_N^T.
 * Where it runs: on a CPU device (PoCL) every step runs on the host with OpenBLAS
 * (hosvd_host.c: the Gram of the smaller side of each unfolding, refined to the SVD's
 * accuracy, LAPACK's SVD where a Gram cannot be trusted); on other devices (a GPU) the
 * tensor is uploaded once and each factor comes from one of two routes:
 *  - Gram: G = X_(n) X_(n)^T (an OpenCL kernel, I_n x I_n), then LAPACKE_dsyevd.
 *    Cheap when the unfolding is wide (J_n >> I_n) but it squares the condition
 *    number: sigma_k = sqrt(lambda_k) carries an absolute error of about
 *    eps * sigma_1^2 / sigma_k, so values below ~1e-8 sigma_1 lose all accuracy.
 *  - SVD: LAPACKE_dgesdd on the unfolding itself (copied back from the device),
 *    accurate to about eps * sigma_1 for every value.
 *  AUTO takes the Gram route when J_n >= 4 I_n and the SVD route otherwise; the core is a
 *  chain of mode-product kernels on the device. MCT_HOSVD_ROUTE=host|device overrides the
 *  choice (tests run both on every device).
 * Scale: a tensor whose max |x| lies outside 2^-250..2^250 is scaled by a power of two first
 * (exact), so that no Gram underflows or overflows (a Gram of 1e-200 values is 0); the
 * singular values and the core are scaled back, and a result past the range of doubles is
 * MCT_ERR_OVERFLOW, never an inf. A non-finite x is MCT_ERR_INVALID_ARG.
 */
#include "hosvd_internal.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

mct_hosvd_options mct_hosvd_options_default(void) {
    mct_hosvd_options o = {NULL, 0.0, MCT_FACTOR_AUTO};
    return o;
}

void mct_hosvd_destroy(mct_hosvd *h) {
    if (!h) return;
    for (size_t n = 0; n < MCT_MAX_ORDER; n++) {
        free(h->factor[n]);
        free(h->sv[n]);
    }
    free(h->core);
    free(h->coords);
    free(h);
}

/* One factor: all min(I, J) singular values into sv, the leading `want` (0 = numerical rank)
 * left singular vectors into *u (malloc'd, I x rank). */
static mct_status mode_factor(mct_context *ctx, cl_mem xb, const size_t *shape, size_t order,
                              size_t mode, const mct_hosvd_options *o, size_t *rank_out,
                              double **u_out, double *sv) {
    mct_status st = MCT_OK;
    size_t a, i, b;
    mct_view3(shape, order, mode, &a, &i, &b);
    size_t j = a * b, k = i < j ? i : j;
    double *work = NULL, *vecs = NULL, *w = NULL, *u = NULL, *signs = NULL;
    cl_mem gb = NULL, mb = NULL;
    size_t want = o->rank ? o->rank[mode] : 0;
    MCT_CHECK(want > k, MCT_ERR_RANK,
              "mct_hosvd_compute: rank[%zu] = %zu but the mode-%zu unfolding is %zu x %zu "
              "(at most %zu)",
              mode, want, mode, i, j, k);
    int gram = o->method == MCT_FACTOR_GRAM || (o->method == MCT_FACTOR_AUTO && j >= 4 * i);
    if (gram) {
        work = malloc(i * i * sizeof(double));
        w = malloc(i * sizeof(double));
        MCT_CHECK(!work || !w, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc(%zu x %zu) failed", i, i);
        MCT_TRY(mct_buffer(ctx, i * i * sizeof(double), NULL, &gb));
        MCT_TRY(mct_dev_unfolding_gram(ctx, xb, a, i, b, gb));
        MCT_TRY(mct_read(ctx, gb, i * i * sizeof(double), work));
        MCT_TRY(mct_syev_desc(ctx, work, i, w));
        for (size_t c = 0; c < k; c++) sv[c] = w[c] > 0 ? sqrt(w[c]) : 0.0;
        vecs = work; /* i x i, columns in descending order */
    } else {
        work = malloc(i * j * sizeof(double));
        vecs = malloc(i * k * sizeof(double));
        MCT_CHECK(!work || !vecs, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc(%zu x %zu) failed", i,
                  j);
        MCT_TRY(mct_buffer(ctx, i * j * sizeof(double), NULL, &mb));
        MCT_TRY(mct_dev_permute(ctx, xb, mb, a, i, b, MCT_LAYOUT_NUMPY, 0));
        MCT_TRY(mct_read(ctx, mb, i * j * sizeof(double), work));
        MCT_TRY(mct_svd(ctx, work, i, j, vecs, sv, NULL));
    }
    size_t ld = gram ? i : k; /* columns of vecs */
    size_t r = want;
    if (r == 0) {
        double thr = o->tol > 0 ? o->tol * sv[0]
                     : gram     ? sqrt((double)i * DBL_EPSILON) * sv[0]
                                : (double)(i > j ? i : j) * DBL_EPSILON * sv[0];
        r = 0;
        while (r < k && sv[r] > thr) r++;
        if (r == 0) r = 1; /* a zero tensor keeps one (zero) component */
    }
    u = malloc(i * r * sizeof(double));
    MCT_CHECK(!u, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc(%zu x %zu) failed", i, r);
    for (size_t row = 0; row < i; row++) memcpy(u + row * r, vecs + row * ld, r * sizeof(double));
    signs = malloc(2 * r * sizeof(double));
    MCT_CHECK(!signs, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc failed");
    mct_hosvd_sign_columns(u, i, r, 0, signs, signs + r);
    *u_out = u;
    u = NULL;
    *rank_out = r;
cleanup:
    if (vecs != work) free(vecs);
    free(work);
    free(w);
    free(u);
    free(signs);
    if (gb) clReleaseMemObject(gb);
    if (mb) clReleaseMemObject(mb);
    return st;
}

/* y = x x_0 F_0 ... on the device; F_n given as rows[n] x shape_n row-major host arrays,
 * with cs the running shape (updated). Returns the result buffer in *out. */
static mct_status chain_products(mct_context *ctx, cl_mem x, size_t *cs, size_t order,
                                 double *const *f, const size_t *rows, cl_mem *out) {
    mct_status st = MCT_OK;
    cl_mem cur = x, nxt = NULL, ub = NULL;
    for (size_t m = 0; m < order; m++) {
        size_t a, i, b;
        mct_view3(cs, order, m, &a, &i, &b);
        MCT_TRY(mct_buffer(ctx, rows[m] * i * sizeof(double), f[m], &ub));
        MCT_TRY(mct_buffer(ctx, a * rows[m] * b * sizeof(double), NULL, &nxt));
        MCT_TRY(mct_dev_mode_product(ctx, cur, a, i, b, ub, rows[m], nxt));
        clReleaseMemObject(ub);
        ub = NULL;
        if (cur != x) clReleaseMemObject(cur);
        cur = nxt;
        nxt = NULL;
        cs[m] = rows[m];
    }
    *out = cur;
    cur = NULL;
cleanup:
    if (cur && cur != x) clReleaseMemObject(cur);
    if (nxt) clReleaseMemObject(nxt);
    if (ub) clReleaseMemObject(ub);
    return st;
}

static double *transpose_copy(const double *u, size_t m, size_t k) {
    double *t = malloc(m * k * sizeof(double));
    if (t) mct_transpose(u, m, k, t);
    return t;
}

/* Every factor and the core through the device (a GPU): the tensor uploaded once, the
 * factors' products chained on it. */
static mct_status device_compute(mct_context *ctx, const double *x, size_t n,
                                 const mct_hosvd_options *o, mct_hosvd *h) {
    mct_status st = MCT_OK;
    cl_mem xb = NULL, zb = NULL;
    double *ft[MCT_MAX_ORDER] = {0};
    size_t order = h->order;
    MCT_TRY(mct_buffer(ctx, n * sizeof(double), x, &xb));
    for (size_t m = 0; m < order; m++) {
        MCT_TRY(mode_factor(ctx, xb, h->shape, order, m, o, &h->rank[m], &h->factor[m], h->sv[m]));
        ft[m] = transpose_copy(h->factor[m], h->shape[m], h->rank[m]);
        MCT_CHECK(!ft[m], MCT_ERR_NOMEM, "mct_hosvd_compute: malloc failed");
    }
    size_t cs[MCT_MAX_ORDER], csize = 1;
    memcpy(cs, h->shape, order * sizeof(size_t));
    MCT_TRY(chain_products(ctx, xb, cs, order, ft, h->rank, &zb));
    for (size_t m = 0; m < order; m++) csize *= h->rank[m];
    h->core = malloc(csize * sizeof(double));
    MCT_CHECK(!h->core, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc failed");
    MCT_TRY(mct_read(ctx, zb, csize * sizeof(double), h->core));
cleanup:
    for (size_t m = 0; m < MCT_MAX_ORDER; m++) free(ft[m]);
    if (xb) clReleaseMemObject(xb);
    if (zb && zb != xb) clReleaseMemObject(zb);
    return st;
}

/* Tensors with max |x| in [2^-MCT_SCALE_FREE, 2^MCT_SCALE_FREE] are decomposed as they are; others
 * are scaled by a power of two first (exact), so that no Gram underflows or overflows, and
 * the singular values and the core are scaled back. */
#define MCT_SCALE_FREE 250

/* the options' method and tol (NULL: the defaults, valid) */
static mct_status check_options(mct_context *ctx, const mct_hosvd_options *o) {
    mct_status st = MCT_OK;
    if (!o) return MCT_OK;
    MCT_CHECK(o->method < MCT_FACTOR_AUTO || o->method > MCT_FACTOR_SVD, MCT_ERR_INVALID_ARG,
              "mct_hosvd_compute: unknown factor method %d", (int)o->method);
    MCT_CHECK(!(o->tol >= 0 && o->tol < 1), MCT_ERR_INVALID_ARG,
              "mct_hosvd_compute: tol %g is not in [0, 1)", o->tol);
cleanup:
    return st;
}

mct_status mct_hosvd_compute(mct_context *ctx, const double *x, const size_t *shape, size_t order,
                             const mct_hosvd_options *opts, mct_hosvd **out) {
    if (!ctx) return MCT_ERR_INVALID_ARG;
    mct_clear_error(ctx);
    mct_status st = MCT_OK;
    double amax = 0;
    size_t n;
    MCT_CHECK(!out, MCT_ERR_INVALID_ARG, "mct_hosvd_compute: out is NULL");
    *out = NULL;
    MCT_CHECK(!x, MCT_ERR_INVALID_ARG, "mct_hosvd_compute: x is NULL");
    MCT_TRY(mct_check_shape(ctx, shape, order, &n, "mct_hosvd_compute"));
    MCT_TRY(check_options(ctx, opts));
    size_t bad = mct_max_finite(x, n, &amax);
    MCT_CHECK(bad < n, MCT_ERR_INVALID_ARG, "mct_hosvd_compute: x[%zu] is not finite", bad);
    return mct_hosvd_compute_checked(ctx, x, shape, order, opts, amax, out);
cleanup:
    return st;
}

mct_status mct_hosvd_compute_checked(mct_context *ctx, const double *x, const size_t *shape,
                                     size_t order, const mct_hosvd_options *opts, double amax,
                                     mct_hosvd **out) {
    mct_status st = MCT_OK;
    mct_hosvd *h = NULL;
    double *scaled = NULL;
    size_t n;
    int e2 = 0;
    mct_hosvd_options o = opts ? *opts : mct_hosvd_options_default();
    *out = NULL;
    MCT_TRY(mct_check_shape(ctx, shape, order, &n, "mct_hosvd_compute"));
    MCT_TRY(check_options(ctx, &o));
    MCT_CHECK(!(amax <= DBL_MAX), MCT_ERR_INVALID_ARG, "mct_hosvd_compute: max |x| = %g", amax);
    if (amax > 0) frexp(amax, &e2);
    if (e2 < -MCT_SCALE_FREE || e2 > MCT_SCALE_FREE) {
        scaled = malloc(n * sizeof(double));
        MCT_CHECK(!scaled, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc of %zu doubles failed", n);
        for (size_t e = 0; e < n; e++) scaled[e] = ldexp(x[e], -e2);
        x = scaled;
    } else {
        e2 = 0;
    }
    h = calloc(1, sizeof *h);
    MCT_CHECK(!h, MCT_ERR_NOMEM, "mct_hosvd_compute: calloc failed");
    h->order = order;
    memcpy(h->shape, shape, order * sizeof(size_t));
    for (size_t m = 0; m < order; m++) {
        size_t a, i, b;
        mct_view3(shape, order, m, &a, &i, &b);
        h->nsv[m] = i < a * b ? i : a * b;
        h->sv[m] = malloc(h->nsv[m] * sizeof(double));
        MCT_CHECK(!h->sv[m], MCT_ERR_NOMEM, "mct_hosvd_compute: malloc failed");
    }
    if (mct_hosvd_use_host(ctx))
        MCT_TRY(mct_hosvd_host(ctx, x, n, &o, h));
    else
        MCT_TRY(device_compute(ctx, x, n, &o, h));
    /* the scale back, exact unless a value leaves the range of doubles: then an error */
    size_t csize = 1;
    for (size_t m = 0; m < order; m++) csize *= h->rank[m];
    int finite = 1;
    for (size_t m = 0; m < order; m++)
        for (size_t c = 0; c < h->nsv[m]; c++) {
            h->sv[m][c] = ldexp(h->sv[m][c], e2);
            finite &= isfinite(h->sv[m][c]);
        }
    for (size_t c = 0; c < csize; c++) {
        h->core[c] = ldexp(h->core[c], e2);
        finite &= isfinite(h->core[c]);
    }
    if (h->coords && e2 != 0) {
        size_t ccount = n / h->shape[h->coords_mode] * h->rank[h->coords_mode];
        for (size_t c = 0; c < ccount; c++) {
            h->coords[c] = ldexp(h->coords[c], e2);
            finite &= isfinite(h->coords[c]);
        }
    }
    MCT_CHECK(!finite, MCT_ERR_OVERFLOW,
              "mct_hosvd_compute: the singular values or the core overflow (max |x| = %g)", amax);
    *out = h;
    h = NULL;
cleanup:
    free(scaled);
    mct_hosvd_destroy(h);
    return st;
}

void mct_hosvd_release(mct_hosvd *h, double **factor, double **core, double **coords,
                       size_t *coords_mode) {
    for (size_t m = 0; m < h->order; m++) {
        factor[m] = h->factor[m];
        h->factor[m] = NULL;
    }
    *core = h->core;
    *coords = h->coords;
    *coords_mode = h->coords ? h->coords_mode : h->order;
    h->core = h->coords = NULL;
}

size_t mct_hosvd_order(const mct_hosvd *h) { return h ? h->order : 0; }

void mct_hosvd_ranks(const mct_hosvd *h, size_t *rank) {
    if (h && rank) memcpy(rank, h->rank, h->order * sizeof(size_t));
}

mct_status mct_hosvd_core(const mct_hosvd *h, double *core) {
    if (!h || !core) return MCT_ERR_INVALID_ARG;
    size_t c = 1;
    for (size_t m = 0; m < h->order; m++) c *= h->rank[m];
    memcpy(core, h->core, c * sizeof(double));
    return MCT_OK;
}

mct_status mct_hosvd_factor(const mct_hosvd *h, size_t mode, double *u) {
    if (!h || !u || mode >= h->order || !h->factor[mode]) return MCT_ERR_INVALID_ARG;
    memcpy(u, h->factor[mode], h->shape[mode] * h->rank[mode] * sizeof(double));
    return MCT_OK;
}

mct_status mct_hosvd_take_factor(mct_hosvd *h, size_t mode, double **u) {
    if (!h || !u || mode >= h->order || !h->factor[mode]) return MCT_ERR_INVALID_ARG;
    *u = h->factor[mode];
    h->factor[mode] = NULL;
    return MCT_OK;
}

void mct_free(void *p) { free(p); }

mct_status mct_hosvd_singular_values(const mct_hosvd *h, size_t mode, double *s, size_t *count) {
    if (!h || mode >= h->order) return MCT_ERR_INVALID_ARG;
    if (count) *count = h->nsv[mode];
    if (s) memcpy(s, h->sv[mode], h->nsv[mode] * sizeof(double));
    return MCT_OK;
}

mct_status mct_hosvd_reconstruct(mct_context *ctx, const mct_hosvd *h, double *x_hat) {
    if (!ctx) return MCT_ERR_INVALID_ARG;
    mct_clear_error(ctx);
    mct_status st = MCT_OK;
    cl_mem zb = NULL, yb = NULL;
    MCT_CHECK(!h || !x_hat, MCT_ERR_INVALID_ARG, "mct_hosvd_reconstruct: null argument");
    for (size_t m = 0; m < h->order; m++)
        MCT_CHECK(!h->factor[m], MCT_ERR_INVALID_ARG,
                  "mct_hosvd_reconstruct: factor %zu was handed over (mct_hosvd_take_factor)", m);
    size_t cs[MCT_MAX_ORDER], csize = 1, n = 1;
    memcpy(cs, h->rank, h->order * sizeof(size_t));
    for (size_t m = 0; m < h->order; m++) {
        csize *= h->rank[m];
        n *= h->shape[m];
    }
    MCT_TRY(mct_buffer(ctx, csize * sizeof(double), h->core, &zb));
    MCT_TRY(chain_products(ctx, zb, cs, h->order, h->factor, h->shape, &yb));
    MCT_TRY(mct_read(ctx, yb, n * sizeof(double), x_hat));
cleanup:
    if (zb) clReleaseMemObject(zb);
    if (yb && yb != zb) clReleaseMemObject(yb);
    return st;
}
