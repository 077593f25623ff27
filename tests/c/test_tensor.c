/* test_tensor.c - every tensor kernel against a naive C loop at 1e-12 relative. */
#include "testutil.h"

#define TOL 1e-12

/* multi-index helpers */
static void unravel(size_t lin, const size_t *shape, size_t order, size_t *idx) {
    for (size_t k = order; k-- > 0;) {
        idx[k] = lin % shape[k];
        lin /= shape[k];
    }
}

/* column of element idx in the mode-n unfolding */
static size_t unfold_col(const size_t *idx, const size_t *shape, size_t order, size_t n,
                         int cyclic) {
    size_t col = 0;
    if (!cyclic) {
        for (size_t k = 0; k < order; k++)
            if (k != n) col = col * shape[k] + idx[k];
    } else {
        for (size_t s = 1; s < order; s++) {
            size_t k = (n + s) % order;
            col = col * shape[k] + idx[k];
        }
    }
    return col;
}

static void naive_unfold(const double *x, const size_t *shape, size_t order, size_t n, int cyclic,
                         double *out) {
    size_t total = prod(shape, order), cols = total / shape[n], idx[MCT_MAX_ORDER];
    for (size_t l = 0; l < total; l++) {
        unravel(l, shape, order, idx);
        out[idx[n] * cols + unfold_col(idx, shape, order, n, cyclic)] = x[l];
    }
}

/* y = x x_n U (U rows x I_n) */
static void naive_mode_dot(const double *x, const size_t *shape, size_t order, size_t n,
                           const double *u, size_t rows, double *y) {
    size_t ys[MCT_MAX_ORDER], idx[MCT_MAX_ORDER];
    memcpy(ys, shape, order * sizeof(size_t));
    ys[n] = rows;
    size_t total = prod(ys, order);
    for (size_t l = 0; l < total; l++) {
        unravel(l, ys, order, idx);
        double s = 0;
        size_t j = idx[n];
        for (size_t i = 0; i < shape[n]; i++) {
            idx[n] = i;
            size_t lin = 0;
            for (size_t k = 0; k < order; k++) lin = lin * shape[k] + idx[k];
            s += u[j * shape[n] + i] * x[lin];
        }
        y[l] = s;
    }
}

/* g[p, q] = sum_k a[p si + k sk] a[q si + k sk] for p, q < n, k < len */
static void naive_gram(const double *a, size_t n, size_t len, size_t si, size_t sk, double *g) {
    for (size_t p = 0; p < n; p++)
        for (size_t q = 0; q < n; q++) {
            double s = 0;
            for (size_t k = 0; k < len; k++) s += a[p * si + k * sk] * a[q * si + k * sk];
            g[p * n + q] = s;
        }
}

/* unfold and fold of mode n, both unfolding orders, exactly */
static void check_unfold(mct_context *ctx, const double *x, const size_t *shape, size_t order,
                         size_t n, const char *name) {
    size_t total = prod(shape, order);
    double *ref = malloc(total * sizeof(double)), *got = malloc(total * sizeof(double));
    double *back = malloc(total * sizeof(double));
    for (int cyc = 0; cyc < 2; cyc++) {
        naive_unfold(x, shape, order, n, cyc, ref);
        CHECK_OK(ctx, mct_unfold(ctx, x, shape, order, n, cyc, got));
        CHECK(rel_err(got, ref, total) == 0, "unfold %s mode %zu cyclic %d", name, n, cyc);
        CHECK_OK(ctx, mct_fold(ctx, got, shape, order, n, cyc, back));
        CHECK(rel_err(back, x, total) == 0, "fold %s mode %zu cyclic %d", name, n, cyc);
    }
    free(ref);
    free(got);
    free(back);
}

/* mode product with U (rows x I_n), rows = 1, I_n, I_n + 5, and with U^T */
static void check_mode_dot(mct_context *ctx, const double *x, const size_t *shape, size_t order,
                           size_t n, const char *name) {
    size_t rows_list[3] = {1, shape[n], shape[n] + 5};
    for (int r = 0; r < 3; r++) {
        size_t rows = rows_list[r], ys[MCT_MAX_ORDER];
        memcpy(ys, shape, order * sizeof(size_t));
        ys[n] = rows;
        size_t ytot = prod(ys, order);
        double *u = rand_array(rows * shape[n]);
        double *ut = malloc(rows * shape[n] * sizeof(double));
        for (size_t a = 0; a < rows; a++)
            for (size_t b = 0; b < shape[n]; b++) ut[b * rows + a] = u[a * shape[n] + b];
        double *yr = malloc(ytot * sizeof(double)), *yg = malloc(ytot * sizeof(double));
        naive_mode_dot(x, shape, order, n, u, rows, yr);
        CHECK_OK(ctx, mct_mode_dot(ctx, x, shape, order, n, u, rows, 0, yg));
        double e = rel_err(yg, yr, ytot);
        CHECK(e <= TOL, "mode_dot %s mode %zu rows %zu: rel err %.3g", name, n, rows, e);
        CHECK_OK(ctx, mct_mode_dot(ctx, x, shape, order, n, ut, rows, 1, yg));
        e = rel_err(yg, yr, ytot);
        CHECK(e <= TOL, "mode_dot^T %s mode %zu rows %zu: rel err %.3g", name, n, rows, e);
        free(u);
        free(ut);
        free(yr);
        free(yg);
    }
}

/* Gram of the unfolding and fibre inner products, from the naive unfolding */
static void check_grams(mct_context *ctx, const double *x, const size_t *shape, size_t order,
                        size_t n, const char *name) {
    size_t total = prod(shape, order), in = shape[n], cols = total / in;
    double *ref = malloc(total * sizeof(double));
    naive_unfold(x, shape, order, n, 0, ref);
    double *g = malloc(in * in * sizeof(double)), *gr = malloc(in * in * sizeof(double));
    naive_gram(ref, in, cols, cols, 1, gr);
    CHECK_OK(ctx, mct_unfolding_gram(ctx, x, shape, order, n, g));
    double e = rel_err(g, gr, in * in);
    CHECK(e <= TOL, "unfolding_gram %s mode %zu: rel err %.3g", name, n, e);
    free(g);
    free(gr);
    if (cols <= 600) {
        double *f = malloc(cols * cols * sizeof(double));
        double *fr = malloc(cols * cols * sizeof(double));
        naive_gram(ref, cols, in, 1, cols, fr);
        CHECK_OK(ctx, mct_fibre_gram(ctx, x, shape, order, n, f));
        e = rel_err(f, fr, cols * cols);
        CHECK(e <= TOL, "fibre_gram %s mode %zu: rel err %.3g", name, n, e);
        free(f);
        free(fr);
    }
    free(ref);
}

/* multi-mode product over every mode, in reverse order, against chained naive products */
static void check_multi_mode_dot(mct_context *ctx, const double *x, const size_t *shape,
                                 size_t order, const char *name) {
    size_t total = prod(shape, order);
    const double *us[MCT_MAX_ORDER];
    double *own[MCT_MAX_ORDER];
    size_t modes[MCT_MAX_ORDER], rows[MCT_MAX_ORDER], cs[MCT_MAX_ORDER], outs[MCT_MAX_ORDER];
    memcpy(cs, shape, order * sizeof(size_t));
    double *cur = malloc(total * sizeof(double));
    memcpy(cur, x, total * sizeof(double));
    for (size_t f = 0; f < order; f++) {
        modes[f] = order - 1 - f;
        rows[f] = 1 + (shape[modes[f]] + f) % 4;
        own[f] = rand_array(rows[f] * shape[modes[f]]);
        us[f] = own[f];
        size_t ns[MCT_MAX_ORDER];
        memcpy(ns, cs, order * sizeof(size_t));
        ns[modes[f]] = rows[f];
        double *nx = malloc(prod(ns, order) * sizeof(double));
        naive_mode_dot(cur, cs, order, modes[f], own[f], rows[f], nx);
        free(cur);
        cur = nx;
        memcpy(cs, ns, order * sizeof(size_t));
    }
    size_t ytot = prod(cs, order);
    double *yg = malloc(ytot * sizeof(double));
    CHECK_OK(ctx, mct_multi_mode_dot(ctx, x, shape, order, modes, order, us, rows, 0, yg, outs));
    double e = rel_err(yg, cur, ytot);
    CHECK(e <= TOL, "multi_mode_dot %s: rel err %.3g", name, e);
    CHECK(memcmp(outs, cs, order * sizeof(size_t)) == 0, "multi_mode_dot %s: out shape", name);
    for (size_t f = 0; f < order; f++) free(own[f]);
    free(cur);
    free(yg);
}

static void check_shape(mct_context *ctx, const size_t *shape, size_t order) {
    double *x = rand_array(prod(shape, order));
    char name[128] = "";
    for (size_t k = 0; k < order; k++)
        snprintf(name + strlen(name), sizeof name - strlen(name), "%s%zu", k ? "x" : "", shape[k]);
    for (size_t n = 0; n < order; n++) {
        check_unfold(ctx, x, shape, order, n, name);
        check_mode_dot(ctx, x, shape, order, n, name);
        check_grams(ctx, x, shape, order, n, name);
    }
    check_multi_mode_dot(ctx, x, shape, order, name);
    free(x);
}

int main(void) {
    mct_context *ctx = test_context();
    rng_seed(20261212);
    const size_t s1[] = {1, 7, 5};                /* a mode of size 1 */
    const size_t s2[] = {13, 1, 17};              /* primes, a middle mode of size 1 */
    const size_t s3[] = {3, 2, 1009};             /* T far larger than M*N */
    const size_t s4[] = {53, 41, 3};              /* M*N far larger than T */
    const size_t s5[] = {2, 3, 5, 7};             /* order 4 */
    const size_t s6[] = {11};                     /* order 1 */
    const size_t s7[] = {2, 1, 3, 1, 2, 2, 1, 3}; /* order 8 */
    const size_t s8[] = {10, 3, 97};              /* the paper's M x N with a prime T */
    const size_t s9[] = {19, 23};                 /* a matrix */
    check_shape(ctx, s1, 3);
    check_shape(ctx, s2, 3);
    check_shape(ctx, s3, 3);
    check_shape(ctx, s4, 3);
    check_shape(ctx, s5, 4);
    check_shape(ctx, s6, 1);
    check_shape(ctx, s7, 8);
    check_shape(ctx, s8, 3);
    check_shape(ctx, s9, 2);
    mct_context_destroy(ctx);
    return test_report("test_tensor");
}
