/* test_errors.c - every error path of the tensor operations, the HOSVD and the recognizer
 * returns its status (run under valgrind by ctest when present). */
#include "testutil.h"

#include <stdint.h>

static const size_t shape[3] = {3, 4, 5}, zero[3] = {3, 0, 5}, huge[3] = {SIZE_MAX / 2, 3, 2};
static const size_t nine[9] = {1, 1, 1, 1, 1, 1, 1, 1, 1};

static void tensor_errors(mct_context *ctx, const double *x, double *y) {
    double u[64] = {0};
    const double *us[1] = {u};
    size_t mode0 = 0, rows1 = 2;
    EXPECT(mct_unfold(NULL, x, shape, 3, 0, MCT_UNFOLD_NUMPY, y), MCT_ERR_INVALID_ARG);
    EXPECT(mct_unfold(ctx, NULL, shape, 3, 0, MCT_UNFOLD_NUMPY, y), MCT_ERR_INVALID_ARG);
    EXPECT(mct_unfold(ctx, x, NULL, 3, 0, MCT_UNFOLD_NUMPY, y), MCT_ERR_INVALID_ARG);
    EXPECT(mct_unfold(ctx, x, shape, 3, 0, MCT_UNFOLD_NUMPY, NULL), MCT_ERR_INVALID_ARG);
    EXPECT(mct_unfold(ctx, x, shape, 3, 3, MCT_UNFOLD_NUMPY, y), MCT_ERR_INVALID_ARG);
    EXPECT(mct_unfold(ctx, x, shape, 3, 0, (mct_unfold_order)7, y), MCT_ERR_INVALID_ARG);
    EXPECT(mct_unfold(ctx, x, zero, 3, 0, MCT_UNFOLD_NUMPY, y), MCT_ERR_INVALID_ARG);
    CHECK(strstr(mct_context_last_error(ctx), "shape[1] is 0") != NULL, "names the zero: %s",
          mct_context_last_error(ctx));
    EXPECT(mct_unfold(ctx, x, huge, 3, 0, MCT_UNFOLD_NUMPY, y), MCT_ERR_OVERFLOW);
    EXPECT(mct_unfold(ctx, x, shape, 0, 0, MCT_UNFOLD_NUMPY, y), MCT_ERR_INVALID_ARG);
    EXPECT(mct_unfold(ctx, x, nine, 9, 0, MCT_UNFOLD_NUMPY, y), MCT_ERR_INVALID_ARG);
    CHECK(strstr(mct_context_last_error(ctx), "order 9") != NULL, "names the order: %s",
          mct_context_last_error(ctx));
    EXPECT(mct_fold(ctx, x, shape, 3, 5, MCT_UNFOLD_CYCLIC, y), MCT_ERR_INVALID_ARG);
    EXPECT(mct_mode_dot(ctx, x, shape, 3, 3, u, 2, 0, y), MCT_ERR_INVALID_ARG);
    EXPECT(mct_mode_dot(ctx, x, shape, 3, 0, NULL, 2, 0, y), MCT_ERR_INVALID_ARG);
    EXPECT(mct_mode_dot(ctx, x, shape, 3, 0, u, 0, 0, y), MCT_ERR_INVALID_ARG);
    EXPECT(mct_mode_dot(ctx, x, huge, 3, 0, u, 2, 0, y), MCT_ERR_OVERFLOW);
    EXPECT(mct_mode_dot(ctx, x, shape, 3, 1, u, SIZE_MAX / 4, 0, y), MCT_ERR_OVERFLOW);
    {
        const size_t modes2[2] = {1, 1}, rows2[2] = {2, 2};
        const double *u2[2] = {u, u};
        EXPECT(mct_multi_mode_dot(ctx, x, shape, 3, modes2, 2, u2, rows2, 0, y, NULL),
               MCT_ERR_INVALID_ARG);
        EXPECT(mct_multi_mode_dot(ctx, x, shape, 3, &mode0, 0, us, &rows1, 0, y, NULL),
               MCT_ERR_INVALID_ARG);
        EXPECT(mct_multi_mode_dot(ctx, x, shape, 3, &mode0, 4, us, &rows1, 0, y, NULL),
               MCT_ERR_INVALID_ARG);
    }
    EXPECT(mct_unfolding_gram(ctx, x, shape, 3, 3, y), MCT_ERR_INVALID_ARG);
    EXPECT(mct_unfolding_gram(ctx, NULL, shape, 3, 0, y), MCT_ERR_INVALID_ARG);
    EXPECT(mct_fibre_gram(ctx, x, zero, 3, 0, y), MCT_ERR_INVALID_ARG);
    EXPECT(mct_fibre_gram(ctx, x, shape, 3, 0, NULL), MCT_ERR_INVALID_ARG);
}

static void hosvd_errors(mct_context *ctx, const double *x, double *y) {
    mct_hosvd *h = (mct_hosvd *)&h; /* must be reset to NULL on failure */
    size_t big[3] = {4, 1, 1}, ok[3] = {3, 4, 5};
    mct_hosvd_options o = mct_hosvd_options_default();
    o.rank = big;
    EXPECT(mct_hosvd_compute(ctx, x, shape, 3, &o, &h), MCT_ERR_RANK);
    CHECK(h == NULL, "out reset on failure");
    CHECK(strstr(mct_context_last_error(ctx), "rank[0] = 4") != NULL, "rank detail: %s",
          mct_context_last_error(ctx));
    big[0] = 1;
    big[2] = 13; /* mode 2 unfolding is 5 x 12: at most 5 */
    EXPECT(mct_hosvd_compute(ctx, x, shape, 3, &o, &h), MCT_ERR_RANK);
    o.rank = ok;
    o.tol = 1.5;
    EXPECT(mct_hosvd_compute(ctx, x, shape, 3, &o, &h), MCT_ERR_INVALID_ARG);
    o.tol = 0;
    o.method = (mct_factor_method)9;
    EXPECT(mct_hosvd_compute(ctx, x, shape, 3, &o, &h), MCT_ERR_INVALID_ARG);
    { /* the options are named before the data: a bad method with a NaN in x */
        double *xn = malloc(60 * sizeof(double));
        memcpy(xn, x, 60 * sizeof(double));
        xn[7] = NAN;
        EXPECT(mct_hosvd_compute(ctx, xn, shape, 3, &o, &h), MCT_ERR_INVALID_ARG);
        CHECK(strstr(mct_context_last_error(ctx), "unknown factor method 9") != NULL,
              "options first: %s", mct_context_last_error(ctx));
        free(xn);
    }
    EXPECT(mct_hosvd_compute(ctx, NULL, shape, 3, NULL, &h), MCT_ERR_INVALID_ARG);
    EXPECT(mct_hosvd_compute(ctx, x, shape, 3, NULL, NULL), MCT_ERR_INVALID_ARG);
    EXPECT(mct_hosvd_compute(ctx, x, nine, 9, NULL, &h), MCT_ERR_INVALID_ARG);
    EXPECT(mct_hosvd_compute(NULL, x, shape, 3, NULL, &h), MCT_ERR_INVALID_ARG);
    EXPECT(mct_hosvd_compute(ctx, x, shape, 3, NULL, &h), MCT_OK);
    EXPECT(mct_hosvd_factor(h, 3, y), MCT_ERR_INVALID_ARG);
    EXPECT(mct_hosvd_factor(h, 0, NULL), MCT_ERR_INVALID_ARG);
    EXPECT(mct_hosvd_core(NULL, y), MCT_ERR_INVALID_ARG);
    EXPECT(mct_hosvd_singular_values(h, 7, y, NULL), MCT_ERR_INVALID_ARG);
    EXPECT(mct_hosvd_reconstruct(ctx, NULL, y), MCT_ERR_INVALID_ARG);
    {
        double *taken = NULL;
        EXPECT(mct_hosvd_take_factor(NULL, 0, &taken), MCT_ERR_INVALID_ARG);
        EXPECT(mct_hosvd_take_factor(h, 0, NULL), MCT_ERR_INVALID_ARG);
        EXPECT(mct_hosvd_take_factor(h, 99, &taken), MCT_ERR_INVALID_ARG);
    }
    EXPECT(mct_hosvd_reconstruct(ctx, h, NULL), MCT_ERR_INVALID_ARG);
    mct_hosvd_destroy(h);
    mct_hosvd_destroy(NULL);
}

static void recognizer_errors(mct_context *ctx, const double *x, double *y) {
    mct_recognizer *r = (mct_recognizer *)&r;
    mct_recognizer_options ro = mct_recognizer_options_default();
    EXPECT(mct_recognizer_create(ctx, NULL, 3, 4, 5, &ro, &r), MCT_ERR_INVALID_ARG);
    CHECK(r == NULL, "recognizer out reset");
    EXPECT(mct_recognizer_create(ctx, x, 0, 4, 5, &ro, &r), MCT_ERR_INVALID_ARG);
    EXPECT(mct_recognizer_create(ctx, x, SIZE_MAX / 2, 4, 5, &ro, &r), MCT_ERR_OVERFLOW);
    ro.criterion = (mct_criterion)5;
    EXPECT(mct_recognizer_create(ctx, x, 3, 4, 5, &ro, &r), MCT_ERR_INVALID_ARG);
    ro = mct_recognizer_options_default();
    ro.path = (mct_path)5;
    EXPECT(mct_recognizer_create(ctx, x, 3, 4, 5, &ro, &r), MCT_ERR_INVALID_ARG);
    ro = mct_recognizer_options_default();
    ro.floor = -1;
    EXPECT(mct_recognizer_create(ctx, x, 3, 4, 5, &ro, &r), MCT_ERR_INVALID_ARG);
    ro = mct_recognizer_options_default();
    double zeros[60] = {0};
    EXPECT(mct_recognizer_create(ctx, zeros, 3, 4, 5, &ro, &r), MCT_ERR_INVALID_ARG);
    EXPECT(mct_recognizer_create(ctx, x, 3, 4, 5, &ro, &r), MCT_OK);
    EXPECT(mct_recognize(r, NULL, 1, y, NULL), MCT_ERR_INVALID_ARG);
    EXPECT(mct_recognize(r, x, 0, y, NULL), MCT_ERR_INVALID_ARG);
    EXPECT(mct_recognize(r, x, 1, NULL, NULL), MCT_ERR_INVALID_ARG);
    EXPECT(mct_recognize(NULL, x, 1, y, NULL), MCT_ERR_INVALID_ARG);
    mct_recognizer_destroy(r);
    mct_recognizer_destroy(NULL);
    double acc;
    EXPECT(mct_leave_one_subject_out(ctx, x, 1, 4, 15, NULL, &acc, NULL, NULL),
           MCT_ERR_INVALID_ARG);
    EXPECT(mct_leave_one_subject_out(ctx, x, 3, 4, 5, NULL, NULL, NULL, NULL), MCT_ERR_INVALID_ARG);
}

int main(void) {
    mct_context *ctx = test_context();
    double x[60], y[256];
    for (int k = 0; k < 60; k++) x[k] = k;
    tensor_errors(ctx, x, y);
    hosvd_errors(ctx, x, y);
    recognizer_errors(ctx, x, y);
    mct_context_destroy(ctx);
    return test_report("test_errors");
}
