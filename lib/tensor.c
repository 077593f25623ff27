/* tensor.c - unfold, fold, mode-n products, Gram matrices and fibre inner products.
 *
 * Public entry points copy the caller's array to the device, run one kernel
 * launch per operation (two where a layout change comes first), and copy the
 * result back. The mct_dev_* primitives work on device buffers and are what
 * hosvd.c and recognize.c chain together without round trips.
 */
#include "internal.h"

#include <stdlib.h>
#include <string.h>

#define DIVUP(a, b) (((a) + (b)-1) / (b))
#define ROUNDUP(a, b) (DIVUP(a, b) * (b))
#define NN_TB 16 /* b-extent of one contract_nn work-item (two double8) */
#define NN_TJ 4
#define NT_TR 4
#define NT_TC 4

mct_status mct_shape_size(const size_t *shape, size_t order, size_t *size) {
    if (!shape || !size || order == 0 || order > MCT_MAX_ORDER) return MCT_ERR_INVALID_ARG;
    size_t n = 1;
    for (size_t k = 0; k < order; k++) {
        if (shape[k] == 0) return MCT_ERR_INVALID_ARG;
        if (mct_mul_overflows(n, shape[k], &n)) return MCT_ERR_OVERFLOW;
    }
    /* bytes must fit too */
    if (n > SIZE_MAX / sizeof(double)) return MCT_ERR_OVERFLOW;
    *size = n;
    return MCT_OK;
}

mct_status mct_check_shape(mct_context *ctx, const size_t *shape, size_t order, size_t *size,
                           const char *what) {
    if (!shape) return mct_fail(ctx, MCT_ERR_INVALID_ARG, "%s: shape is NULL", what);
    if (order == 0 || order > MCT_MAX_ORDER)
        return mct_fail(ctx, MCT_ERR_INVALID_ARG, "%s: order %zu is not in 1..%d", what, order,
                        MCT_MAX_ORDER);
    for (size_t k = 0; k < order; k++)
        if (shape[k] == 0)
            return mct_fail(ctx, MCT_ERR_INVALID_ARG, "%s: shape[%zu] is 0", what, k);
    mct_status st = mct_shape_size(shape, order, size);
    if (st == MCT_ERR_OVERFLOW)
        return mct_fail(ctx, st, "%s: the product of the %zu sizes overflows", what, order);
    return st;
}

void mct_view3(const size_t *shape, size_t order, size_t mode, size_t *a, size_t *i, size_t *b) {
    *a = 1;
    *b = 1;
    for (size_t k = 0; k < mode; k++) *a *= shape[k];
    for (size_t k = mode + 1; k < order; k++) *b *= shape[k];
    *i = shape[mode];
}

/* ---- device primitives ------------------------------------------------- */

mct_status mct_dev_permute(mct_context *ctx, cl_mem src, cl_mem dst, size_t a, size_t i, size_t b,
                           mct_layout layout, int inverse) {
    mct_status st = MCT_OK;
    cl_kernel k;
    MCT_TRY(mct_get_kernel(ctx, MCT_PROG_UNFOLD, "unfold_permute", &k));
    cl_ulong A = a, I = i, B = b;
    cl_int lay = (cl_int)layout, inv = inverse;
    MCT_CL(clSetKernelArg(k, 0, sizeof(cl_mem), &src));
    MCT_CL(clSetKernelArg(k, 1, sizeof(cl_mem), &dst));
    MCT_CL(clSetKernelArg(k, 2, sizeof A, &A));
    MCT_CL(clSetKernelArg(k, 3, sizeof I, &I));
    MCT_CL(clSetKernelArg(k, 4, sizeof B, &B));
    MCT_CL(clSetKernelArg(k, 5, sizeof lay, &lay));
    MCT_CL(clSetKernelArg(k, 6, sizeof inv, &inv));
    size_t g[1] = {ROUNDUP(a * i * b, 64)}, l[1] = {64};
    MCT_TRY(mct_launch(ctx, k, 1, g, l, "unfold_permute"));
cleanup:
    return st;
}

mct_status mct_dev_contract_nt_batched(mct_context *ctx, cl_mem p, size_t rows, size_t sp,
                                       cl_mem q, size_t cols, size_t sq, size_t len, size_t nsum,
                                       int sym, cl_mem c, size_t ldc, size_t batch, size_t bp,
                                       size_t bq, size_t bo) {
    mct_status st = MCT_OK;
    cl_kernel k;
    MCT_TRY(mct_get_kernel(ctx, MCT_PROG_CONTRACT, "contract_nt", &k));
    cl_ulong v[] = {rows, sp, cols, sq, len, nsum, ldc, bp, bq, bo};
    cl_int sy = sym;
    MCT_CL(clSetKernelArg(k, 0, sizeof(cl_mem), &p));
    MCT_CL(clSetKernelArg(k, 1, sizeof v[0], &v[0]));
    MCT_CL(clSetKernelArg(k, 2, sizeof v[1], &v[1]));
    MCT_CL(clSetKernelArg(k, 3, sizeof(cl_mem), &q));
    MCT_CL(clSetKernelArg(k, 4, sizeof v[2], &v[2]));
    MCT_CL(clSetKernelArg(k, 5, sizeof v[3], &v[3]));
    MCT_CL(clSetKernelArg(k, 6, sizeof v[4], &v[4]));
    MCT_CL(clSetKernelArg(k, 7, sizeof v[5], &v[5]));
    MCT_CL(clSetKernelArg(k, 8, sizeof sy, &sy));
    MCT_CL(clSetKernelArg(k, 9, sizeof(cl_mem), &c));
    MCT_CL(clSetKernelArg(k, 10, sizeof v[6], &v[6]));
    MCT_CL(clSetKernelArg(k, 11, sizeof v[7], &v[7]));
    MCT_CL(clSetKernelArg(k, 12, sizeof v[8], &v[8]));
    MCT_CL(clSetKernelArg(k, 13, sizeof v[9], &v[9]));
    /* local size 1: each work-item is a long register-blocked loop already, and
     * small outputs (a 10 x 10 Gram is 9 tiles) still spread over every core */
    size_t g[3] = {DIVUP(cols, NT_TC), DIVUP(rows, NT_TR), batch}, l[3] = {1, 1, 1};
    MCT_TRY(mct_launch(ctx, k, 3, g, l, "contract_nt"));
cleanup:
    return st;
}

mct_status mct_dev_contract_nt(mct_context *ctx, cl_mem p, size_t rows, size_t sp, cl_mem q,
                               size_t cols, size_t sq, size_t len, size_t nsum, int sym, cl_mem c,
                               size_t ldc) {
    return mct_dev_contract_nt_batched(ctx, p, rows, sp, q, cols, sq, len, nsum, sym, c, ldc, 1, 0,
                                       0, 0);
}

mct_status mct_dev_mode_product(mct_context *ctx, cl_mem x, size_t a, size_t i, size_t b, cl_mem u,
                                size_t j, cl_mem y) {
    mct_status st = MCT_OK;
    if (b == 1) /* last mode: rows of X against rows of U, contiguous in i */
        return mct_dev_contract_nt(ctx, x, a, 0, u, j, 0, i, 1, 0, y, j);
    cl_kernel k;
    MCT_TRY(mct_get_kernel(ctx, MCT_PROG_CONTRACT, "contract_nn", &k));
    cl_ulong A = a, I = i, B = b, J = j;
    MCT_CL(clSetKernelArg(k, 0, sizeof(cl_mem), &x));
    MCT_CL(clSetKernelArg(k, 1, sizeof(cl_mem), &u));
    MCT_CL(clSetKernelArg(k, 2, sizeof(cl_mem), &y));
    MCT_CL(clSetKernelArg(k, 3, sizeof A, &A));
    MCT_CL(clSetKernelArg(k, 4, sizeof I, &I));
    MCT_CL(clSetKernelArg(k, 5, sizeof B, &B));
    MCT_CL(clSetKernelArg(k, 6, sizeof J, &J));
    /* one work-group spans every j-tile of a b-panel (see contract.cl); at most 16
     * j-tiles (64 rows) per group keeps the variants PoCL compiles few */
    size_t jt = DIVUP(j, NN_TJ), lj = jt < 16 ? jt : 16;
    size_t g[3] = {ROUNDUP(jt, lj), DIVUP(b, NN_TB), a}, l[3] = {lj, 1, 1};
    MCT_TRY(mct_launch(ctx, k, 3, g, l, "contract_nn"));
cleanup:
    return st;
}

mct_status mct_dev_unfolding_gram(mct_context *ctx, cl_mem x, size_t a, size_t i, size_t b,
                                  cl_mem gram) {
    mct_status st = MCT_OK;
    cl_mem tmp = NULL;
    if (a == 1 || b >= 8) {
        /* G[i, i'] = sum_a sum_b X[a, i, b] X[a, i', b]: rows of length B, summed over a */
        MCT_TRY(mct_dev_contract_nt(ctx, x, i, i * b, x, i, i * b, b, a, 1, gram, i));
    } else {
        /* short rows: unfold first so each row of X_(n) is contiguous (length A*B) */
        MCT_TRY(mct_buffer(ctx, a * i * b * sizeof(double), NULL, &tmp));
        MCT_TRY(mct_dev_permute(ctx, x, tmp, a, i, b, MCT_LAYOUT_NUMPY, 0));
        MCT_TRY(mct_dev_contract_nt(ctx, tmp, i, 0, tmp, i, 0, a * b, 1, 1, gram, i));
    }
cleanup:
    if (tmp) clReleaseMemObject(tmp);
    return st;
}

/* ---- public API -------------------------------------------------------- */

#define CHECK_CTX(fn)                                                                              \
    do {                                                                                           \
        if (!ctx) return MCT_ERR_INVALID_ARG;                                                      \
        mct_clear_error(ctx);                                                                      \
    } while (0)

static mct_status unfold_common(mct_context *ctx, const double *in, const size_t *shape,
                                size_t order, size_t mode, mct_unfold_order uo, double *out,
                                int inverse, const char *fn) {
    mct_status st = MCT_OK;
    cl_mem s = NULL, d = NULL;
    size_t n, a, i, b;
    MCT_CHECK(!in || !out, MCT_ERR_INVALID_ARG, "%s: null array", fn);
    MCT_TRY(mct_check_shape(ctx, shape, order, &n, fn));
    MCT_CHECK(mode >= order, MCT_ERR_INVALID_ARG, "%s: mode %zu is not below the order %zu", fn,
              mode, order);
    MCT_CHECK(uo != MCT_UNFOLD_NUMPY && uo != MCT_UNFOLD_CYCLIC, MCT_ERR_INVALID_ARG,
              "%s: unknown unfolding order %d", fn, (int)uo);
    mct_view3(shape, order, mode, &a, &i, &b);
    MCT_TRY(mct_buffer(ctx, n * sizeof(double), in, &s));
    MCT_TRY(mct_buffer(ctx, n * sizeof(double), NULL, &d));
    MCT_TRY(mct_dev_permute(ctx, s, d, a, i, b,
                            uo == MCT_UNFOLD_NUMPY ? MCT_LAYOUT_NUMPY : MCT_LAYOUT_CYCLIC, inverse));
    MCT_TRY(mct_read(ctx, d, n * sizeof(double), out));
cleanup:
    if (s) clReleaseMemObject(s);
    if (d) clReleaseMemObject(d);
    return st;
}

mct_status mct_unfold(mct_context *ctx, const double *x, const size_t *shape, size_t order,
                      size_t mode, mct_unfold_order uorder, double *out) {
    CHECK_CTX();
    return unfold_common(ctx, x, shape, order, mode, uorder, out, 0, "mct_unfold");
}

mct_status mct_fold(mct_context *ctx, const double *mat, const size_t *shape, size_t order,
                    size_t mode, mct_unfold_order uorder, double *x) {
    CHECK_CTX();
    return unfold_common(ctx, mat, shape, order, mode, uorder, x, 1, "mct_fold");
}

/* U as the kernels want it (rows x I row-major); transposes a host copy if needed. */
static mct_status upload_factor(mct_context *ctx, const double *u, size_t rows, size_t in,
                                int transpose, cl_mem *out) {
    if (!transpose) return mct_buffer(ctx, rows * in * sizeof(double), u, out);
    double *t = malloc(rows * in * sizeof(double));
    if (!t) return mct_fail(ctx, MCT_ERR_NOMEM, "malloc of a %zu x %zu factor failed", rows, in);
    for (size_t r = 0; r < rows; r++)
        for (size_t k = 0; k < in; k++) t[r * in + k] = u[k * rows + r];
    mct_status st = mct_buffer(ctx, rows * in * sizeof(double), t, out);
    free(t);
    return st;
}

mct_status mct_multi_mode_dot(mct_context *ctx, const double *x, const size_t *shape, size_t order,
                              const size_t *modes, size_t nfactors, const double *const *u,
                              const size_t *rows, int transpose, double *y, size_t *out_shape) {
    CHECK_CTX();
    mct_status st = MCT_OK;
    cl_mem cur = NULL, nxt = NULL, ub = NULL;
    size_t n, cs[MCT_MAX_ORDER];
    MCT_CHECK(!x || !y, MCT_ERR_INVALID_ARG, "mct_multi_mode_dot: null array");
    MCT_TRY(mct_check_shape(ctx, shape, order, &n, "mct_multi_mode_dot"));
    MCT_CHECK(nfactors == 0 || nfactors > order || !modes || !u || !rows, MCT_ERR_INVALID_ARG,
              "mct_multi_mode_dot: %zu factors for order %zu (modes, u, rows must be given)",
              nfactors, order);
    memcpy(cs, shape, order * sizeof(size_t));
    for (size_t f = 0; f < nfactors; f++) {
        MCT_CHECK(modes[f] >= order, MCT_ERR_INVALID_ARG,
                  "mct_multi_mode_dot: modes[%zu] = %zu is not below the order %zu", f, modes[f],
                  order);
        MCT_CHECK(!u[f] || rows[f] == 0, MCT_ERR_INVALID_ARG,
                  "mct_multi_mode_dot: factor %zu is NULL or has 0 rows", f);
        for (size_t g = 0; g < f; g++)
            MCT_CHECK(modes[g] == modes[f], MCT_ERR_INVALID_ARG,
                      "mct_multi_mode_dot: mode %zu appears twice", modes[f]);
        cs[modes[f]] = rows[f];
        size_t tmp;
        MCT_CHECK(mct_shape_size(cs, order, &tmp) != MCT_OK, MCT_ERR_OVERFLOW,
                  "mct_multi_mode_dot: result size overflows");
    }
    memcpy(cs, shape, order * sizeof(size_t));
    MCT_TRY(mct_buffer(ctx, n * sizeof(double), x, &cur));
    for (size_t f = 0; f < nfactors; f++) {
        size_t m = modes[f], a, i, b, nn;
        mct_view3(cs, order, m, &a, &i, &b);
        MCT_TRY(upload_factor(ctx, u[f], rows[f], i, transpose, &ub));
        nn = a * rows[f] * b;
        MCT_TRY(mct_buffer(ctx, nn * sizeof(double), NULL, &nxt));
        MCT_TRY(mct_dev_mode_product(ctx, cur, a, i, b, ub, rows[f], nxt));
        clReleaseMemObject(ub);
        ub = NULL;
        clReleaseMemObject(cur);
        cur = nxt;
        nxt = NULL;
        cs[m] = rows[f];
        n = nn;
    }
    MCT_TRY(mct_read(ctx, cur, n * sizeof(double), y));
    if (out_shape) memcpy(out_shape, cs, order * sizeof(size_t));
cleanup:
    if (cur) clReleaseMemObject(cur);
    if (nxt) clReleaseMemObject(nxt);
    if (ub) clReleaseMemObject(ub);
    return st;
}

mct_status mct_mode_dot(mct_context *ctx, const double *x, const size_t *shape, size_t order,
                        size_t mode, const double *u, size_t rows, int transpose, double *y) {
    const double *us[1] = {u};
    return mct_multi_mode_dot(ctx, x, shape, order, &mode, 1, us, &rows, transpose, y, NULL);
}

mct_status mct_unfolding_gram(mct_context *ctx, const double *x, const size_t *shape, size_t order,
                              size_t mode, double *gram) {
    CHECK_CTX();
    mct_status st = MCT_OK;
    cl_mem xb = NULL, gb = NULL;
    size_t n, a, i, b, gsz;
    MCT_CHECK(!x || !gram, MCT_ERR_INVALID_ARG, "mct_unfolding_gram: null array");
    MCT_TRY(mct_check_shape(ctx, shape, order, &n, "mct_unfolding_gram"));
    MCT_CHECK(mode >= order, MCT_ERR_INVALID_ARG,
              "mct_unfolding_gram: mode %zu is not below the order %zu", mode, order);
    mct_view3(shape, order, mode, &a, &i, &b);
    MCT_CHECK(mct_mul_overflows(i, i, &gsz) || gsz > SIZE_MAX / sizeof(double), MCT_ERR_OVERFLOW,
              "mct_unfolding_gram: %zu x %zu Gram overflows", i, i);
    MCT_TRY(mct_buffer(ctx, n * sizeof(double), x, &xb));
    MCT_TRY(mct_buffer(ctx, gsz * sizeof(double), NULL, &gb));
    MCT_TRY(mct_dev_unfolding_gram(ctx, xb, a, i, b, gb));
    MCT_TRY(mct_read(ctx, gb, gsz * sizeof(double), gram));
cleanup:
    if (xb) clReleaseMemObject(xb);
    if (gb) clReleaseMemObject(gb);
    return st;
}

mct_status mct_fibre_gram(mct_context *ctx, const double *x, const size_t *shape, size_t order,
                          size_t mode, double *out) {
    CHECK_CTX();
    mct_status st = MCT_OK;
    cl_mem xb = NULL, fb = NULL, ob = NULL;
    size_t n, a, i, b, f, osz;
    MCT_CHECK(!x || !out, MCT_ERR_INVALID_ARG, "mct_fibre_gram: null array");
    MCT_TRY(mct_check_shape(ctx, shape, order, &n, "mct_fibre_gram"));
    MCT_CHECK(mode >= order, MCT_ERR_INVALID_ARG,
              "mct_fibre_gram: mode %zu is not below the order %zu", mode, order);
    mct_view3(shape, order, mode, &a, &i, &b);
    f = a * b;
    MCT_CHECK(mct_mul_overflows(f, f, &osz) || osz > SIZE_MAX / sizeof(double), MCT_ERR_OVERFLOW,
              "mct_fibre_gram: %zu x %zu result overflows", f, f);
    MCT_TRY(mct_buffer(ctx, n * sizeof(double), x, &xb));
    MCT_TRY(mct_buffer(ctx, osz * sizeof(double), NULL, &ob));
    if (b != 1) { /* make every fibre contiguous first */
        MCT_TRY(mct_buffer(ctx, n * sizeof(double), NULL, &fb));
        MCT_TRY(mct_dev_permute(ctx, xb, fb, a, i, b, MCT_LAYOUT_FIBRES, 0));
    }
    MCT_TRY(mct_dev_contract_nt(ctx, fb ? fb : xb, f, 0, fb ? fb : xb, f, 0, i, 1, 1, ob, f));
    MCT_TRY(mct_read(ctx, ob, osz * sizeof(double), out));
cleanup:
    if (xb) clReleaseMemObject(xb);
    if (fb) clReleaseMemObject(fb);
    if (ob) clReleaseMemObject(ob);
    return st;
}
