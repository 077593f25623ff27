/* tensor.c - unfold, fold, mode-n products, Gram matrices and fibre inner products.
 *
 * Public entry points copy the caller's array to the device, run one kernel
 * launch per operation (two where a layout change comes first), and copy the
 * result back. The mct_dev_* primitives work on device buffers and are what
 * hosvd.c and the recognizers chain together without round trips.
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

/* ---- device primitives ----------------------------------------------------------------------- */

mct_status mct_dev_permute(mct_context *ctx, cl_mem src, cl_mem dst, size_t a, size_t i, size_t b,
                           mct_layout layout, int inverse) {
    cl_ulong A = a, I = i, B = b;
    cl_int lay = (cl_int)layout, inv = inverse;
    mct_kernel_arg args[] = {MCT_ARG(src), MCT_ARG(dst), MCT_ARG(A),  MCT_ARG(I),
                             MCT_ARG(B),   MCT_ARG(lay), MCT_ARG(inv)};
    size_t g[1] = {ROUNDUP(a * i * b, 64)}, l[1] = {64};
    return mct_run_kernel(ctx, MCT_PROG_UNFOLD, "unfold_permute", args, MCT_NARGS(args), 1, g, l);
}

mct_status mct_dev_contract_nt_batched(mct_context *ctx, cl_mem p, size_t rows, size_t sp, cl_mem q,
                                       size_t cols, size_t sq, size_t len, size_t nsum, int sym,
                                       cl_mem c, size_t ldc, size_t batch, size_t bp, size_t bq,
                                       size_t bo) {
    cl_ulong v[] = {rows, sp, cols, sq, len, nsum, ldc, bp, bq, bo};
    cl_int sy = sym;
    mct_kernel_arg args[] = {MCT_ARG(p),    MCT_ARG(v[0]), MCT_ARG(v[1]), MCT_ARG(q),
                             MCT_ARG(v[2]), MCT_ARG(v[3]), MCT_ARG(v[4]), MCT_ARG(v[5]),
                             MCT_ARG(sy),   MCT_ARG(c),    MCT_ARG(v[6]), MCT_ARG(v[7]),
                             MCT_ARG(v[8]), MCT_ARG(v[9])};
    /* local size 1: each work-item is a long register-blocked loop already, and
     * small outputs (a 10 x 10 Gram is 9 tiles) still spread over every core */
    size_t g[3] = {DIVUP(cols, NT_TC), DIVUP(rows, NT_TR), batch}, l[3] = {1, 1, 1};
    return mct_run_kernel(ctx, MCT_PROG_CONTRACT, "contract_nt", args, MCT_NARGS(args), 3, g, l);
}

mct_status mct_dev_contract_nt(mct_context *ctx, cl_mem p, size_t rows, size_t sp, cl_mem q,
                               size_t cols, size_t sq, size_t len, size_t nsum, int sym, cl_mem c,
                               size_t ldc) {
    return mct_dev_contract_nt_batched(ctx, p, rows, sp, q, cols, sq, len, nsum, sym, c, ldc, 1, 0,
                                       0, 0);
}

mct_status mct_dev_mode_product(mct_context *ctx, cl_mem x, size_t a, size_t i, size_t b, cl_mem u,
                                size_t j, cl_mem y) {
    if (b == 1) /* last mode: rows of X against rows of U, contiguous in i */
        return mct_dev_contract_nt(ctx, x, a, 0, u, j, 0, i, 1, 0, y, j);
    cl_ulong A = a, I = i, B = b, J = j;
    mct_kernel_arg args[] = {MCT_ARG(x), MCT_ARG(u), MCT_ARG(y), MCT_ARG(A),
                             MCT_ARG(I), MCT_ARG(B), MCT_ARG(J)};
    /* one work-group spans every j-tile of a b-panel (see contract.cl); at most 16
     * j-tiles (64 rows) per group keeps the variants PoCL compiles few */
    size_t jt = DIVUP(j, NN_TJ), lj = jt < 16 ? jt : 16;
    size_t g[3] = {ROUNDUP(jt, lj), DIVUP(b, NN_TB), a}, l[3] = {lj, 1, 1};
    return mct_run_kernel(ctx, MCT_PROG_CONTRACT, "contract_nn", args, MCT_NARGS(args), 3, g, l);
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

mct_status mct_dev_inner(mct_context *ctx, const double *a, size_t n, size_t len, cl_mem mat,
                         size_t rows, double *out) {
    mct_status st = MCT_OK;
    cl_mem ab = NULL, ob = NULL;
    size_t chunk = (16u << 20) / (len ? len : 1), abytes, obytes;
    if (chunk == 0) chunk = 1;
    if (chunk > n) chunk = n;
    MCT_CHECK(mct_bytes_overflow(chunk, len, sizeof(double), &abytes) ||
                  mct_bytes_overflow(chunk, rows, sizeof(double), &obytes),
              MCT_ERR_OVERFLOW, "inner products: %zu x %zu against %zu rows overflow", chunk, len,
              rows);
    MCT_TRY(mct_buffer(ctx, abytes, NULL, &ab));
    MCT_TRY(mct_buffer(ctx, obytes, NULL, &ob));
    for (size_t i = 0; i < n; i += chunk) {
        size_t c = n - i < chunk ? n - i : chunk;
        MCT_TRY(mct_write(ctx, ab, c * len * sizeof(double), a + i * len));
        MCT_TRY(mct_dev_contract_nt(ctx, ab, c, 0, mat, rows, 0, len, 1, 0, ob, rows));
        MCT_TRY(mct_read(ctx, ob, c * rows * sizeof(double), out + i * rows));
    }
cleanup:
    if (ab) clReleaseMemObject(ab);
    if (ob) clReleaseMemObject(ob);
    return st;
}

/* ---- public API ------------------------------------------------------------------------------ */

#define CHECK_CTX(fn)                                                                              \
    do {                                                                                           \
        if (!ctx) return MCT_ERR_INVALID_ARG;                                                      \
        mct_clear_error(ctx);                                                                      \
    } while (0)

/* The arguments of a one-mode operation: in and out not NULL, a valid shape (*n elements),
 * mode below the order; (a, i, b) = its view around mode. */
static mct_status check_mode_args(mct_context *ctx, const double *in, const void *out,
                                  const size_t *shape, size_t order, size_t mode, size_t *n,
                                  size_t *a, size_t *i, size_t *b, const char *fn) {
    mct_status st = MCT_OK;
    MCT_CHECK(!in || !out, MCT_ERR_INVALID_ARG, "%s: null array", fn);
    MCT_TRY(mct_check_shape(ctx, shape, order, n, fn));
    MCT_CHECK(mode >= order, MCT_ERR_INVALID_ARG, "%s: mode %zu is not below the order %zu", fn,
              mode, order);
    mct_view3(shape, order, mode, a, i, b);
cleanup:
    return st;
}

static mct_status unfold_common(mct_context *ctx, const double *in, const size_t *shape,
                                size_t order, size_t mode, mct_unfold_order uo, double *out,
                                int inverse, const char *fn) {
    mct_status st = MCT_OK;
    cl_mem s = NULL, d = NULL;
    size_t n, a, i, b;
    MCT_TRY(check_mode_args(ctx, in, out, shape, order, mode, &n, &a, &i, &b, fn));
    MCT_CHECK(uo != MCT_UNFOLD_NUMPY && uo != MCT_UNFOLD_CYCLIC, MCT_ERR_INVALID_ARG,
              "%s: unknown unfolding order %d", fn, (int)uo);
    MCT_TRY(mct_buffer(ctx, n * sizeof(double), in, &s));
    MCT_TRY(mct_buffer(ctx, n * sizeof(double), NULL, &d));
    MCT_TRY(mct_dev_permute(ctx, s, d, a, i, b,
                            uo == MCT_UNFOLD_NUMPY ? MCT_LAYOUT_NUMPY : MCT_LAYOUT_CYCLIC,
                            inverse));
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
    mct_transpose(u, in, rows, t);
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
        size_t tmp;
        MCT_CHECK(mct_bytes_overflow(rows[f], cs[modes[f]], sizeof(double), &tmp),
                  MCT_ERR_OVERFLOW, "mct_multi_mode_dot: factor %zu (%zu x %zu) overflows", f,
                  rows[f], cs[modes[f]]);
        cs[modes[f]] = rows[f];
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
    MCT_TRY(
        check_mode_args(ctx, x, gram, shape, order, mode, &n, &a, &i, &b, "mct_unfolding_gram"));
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
    MCT_TRY(check_mode_args(ctx, x, out, shape, order, mode, &n, &a, &i, &b, "mct_fibre_gram"));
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
