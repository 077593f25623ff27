/* test_loso.c - leave-one-subject-out (lib/loso.c): every method on separable takes, the
 * samples driver against the tensor driver, and every error path. */
#include "testutil.h"

static mct_context *ctx;

/* ---- leave one subject out ------------------------------------------------------------------- */

/* Subjects differ by amplitude, takes by a little noise: every method should get all right. */
static void loso(void) {
    size_t m = 5, n = 4, t = 60, takes = 2, S = m * n * takes;
    double *x = malloc(S * t * sizeof(double));
    size_t *sub = malloc(S * sizeof(size_t)), *lab = malloc(S * sizeof(size_t));
    size_t *pred = malloc(2 * S * sizeof(size_t)), conf[16];
    for (size_t k = 0, row = 0; k < takes; k++)
        for (size_t i = 0; i < m; i++)
            for (size_t j = 0; j < n; j++, row++) {
                sub[row] = i;
                lab[row] = j;
                for (size_t s = 0; s < t; s++)
                    x[row * t + s] =
                        (1.0 + 0.2 * (double)i) *
                            sin((double)(j + 1) * 6.2831853 * (double)s / (double)t + (double)j) +
                        0.01 * rng_uniform();
            }
    const char *names[] = {"paper", "multilinear", "projection", "nearest", "nearest mean", "pca"};
    for (int meth = MCT_METHOD_PAPER; meth <= MCT_METHOD_PCA; meth++) {
        mct_method_options o = mct_method_options_default();
        o.method = (mct_method)meth;
        /* the projection with the numerical ranks fits the takes' noise (pinv(Z_(3)) amplifies
         * it, 78% here); the amplitude-only subjects need r1 = 1 */
        if (meth == MCT_METHOD_MULTILINEAR_PROJECTION) o.multilinear.rank[0] = 1;
        double acc = -1;
        CHECK_OK(ctx,
                 mct_leave_one_subject_out_samples(ctx, x, S, t, sub, lab, &o, &acc, conf, pred));
        size_t sum = 0, diag = 0;
        for (size_t a = 0; a < n; a++)
            for (size_t b = 0; b < n; b++) {
                sum += conf[a * n + b];
                diag += a == b ? conf[a * n + b] : 0;
            }
        CHECK(sum == S, "%s: confusion sums to %zu", names[meth], sum);
        CHECK(acc == (double)diag / (double)S, "%s: accuracy is the diagonal", names[meth]);
        CHECK(acc == 1.0, "%s: separable LOSO accuracy %.3f", names[meth], acc);
        int subj_ok = 1;
        for (size_t r = 0; r < S; r++)
            subj_ok &= meth == MCT_METHOD_NEAREST_MEAN ? pred[2 * r] == MCT_NO_SUBJECT
                                                       : pred[2 * r] != sub[r] && pred[2 * r] < m;
        CHECK(subj_ok, "%s: predicted subjects are other subjects", names[meth]);
        printf("%-44s LOSO accuracy %.3f\n", names[meth], acc);
    }
    /* the paper method agrees with mct_leave_one_subject_out on one take per cell */
    {
        double *d = malloc(m * n * t * sizeof(double));
        for (size_t r = 0; r < m * n; r++) /* the first take of every cell */
            memcpy(d + (sub[r] * n + lab[r]) * t, x + r * t, t * sizeof(double));
        double a1 = -1, a2 = -2;
        size_t p1[40], p2[40], c1[16], c2[16];
        CHECK_OK(ctx, mct_leave_one_subject_out(ctx, d, m, n, t, NULL, &a1, c1, p1));
        mct_method_options o = mct_method_options_default();
        size_t *s2 = malloc(m * n * sizeof(size_t)), *l2 = malloc(m * n * sizeof(size_t));
        for (size_t i = 0; i < m; i++)
            for (size_t j = 0; j < n; j++) s2[i * n + j] = i, l2[i * n + j] = j;
        CHECK_OK(ctx, mct_leave_one_subject_out_samples(ctx, d, m * n, t, s2, l2, &o, &a2, c2, p2));
        CHECK(a1 == a2 && memcmp(c1, c2, sizeof c1) == 0 && memcmp(p1, p2, sizeof p1) == 0,
              "paper: samples LOSO == tensor LOSO (%.3f vs %.3f)", a1, a2);
        free(s2);
        free(l2);
        free(d);
    }
    free(x);
    free(sub);
    free(lab);
    free(pred);
}

/* ---- error paths ----------------------------------------------------------------------------- */

static void errors(void) {
    size_t t = 8;
    double *d = rand_array(6 * t);
    size_t lab[6] = {0, 1, 0, 1, 0, 1}, sub[6] = {0, 0, 1, 1, 2, 2};
    double acc;
    mct_method_options mo = mct_method_options_default();
    EXPECT(mct_leave_one_subject_out_samples(NULL, d, 6, t, sub, lab, &mo, &acc, NULL, NULL),
           MCT_ERR_INVALID_ARG);
    EXPECT(mct_leave_one_subject_out_samples(ctx, d, 6, t, NULL, lab, &mo, &acc, NULL, NULL),
           MCT_ERR_INVALID_ARG);
    EXPECT(mct_leave_one_subject_out_samples(ctx, d, 6, t, sub, lab, &mo, NULL, NULL, NULL),
           MCT_ERR_INVALID_ARG);
    EXPECT(mct_leave_one_subject_out_samples(ctx, d, 6, 0, sub, lab, &mo, &acc, NULL, NULL),
           MCT_ERR_INVALID_ARG);
    size_t one[6] = {1, 1, 1, 1, 1, 1};
    EXPECT(mct_leave_one_subject_out_samples(ctx, d, 6, t, one, lab, &mo, &acc, NULL, NULL),
           MCT_ERR_INVALID_ARG);
    CHECK(strstr(mct_context_last_error(ctx), ">= 2 subjects") != NULL, "names subjects: %s",
          mct_context_last_error(ctx));
    mo.method = (mct_method)9;
    EXPECT(mct_leave_one_subject_out_samples(ctx, d, 6, t, sub, lab, &mo, &acc, NULL, NULL),
           MCT_ERR_INVALID_ARG);
    size_t holes[6] = {0, 1, 0, 0, 0, 1}; /* subject 1 has no take of action 1 */
    for (int meth = MCT_METHOD_PAPER; meth <= MCT_METHOD_MULTILINEAR_PROJECTION; meth++) {
        mo.method = (mct_method)meth;
        EXPECT(mct_leave_one_subject_out_samples(ctx, d, 6, t, sub, holes, &mo, &acc, NULL, NULL),
               MCT_ERR_INVALID_ARG);
        CHECK(strstr(mct_context_last_error(ctx), "subject 1 has no take of action 1") != NULL,
              "names the cell: %s", mct_context_last_error(ctx));
    }
    mo.method = MCT_METHOD_NEAREST;
    EXPECT(mct_leave_one_subject_out_samples(ctx, d, 6, t, sub, holes, &mo, &acc, NULL, NULL),
           MCT_OK);
    mo.method = MCT_METHOD_MULTILINEAR;
    mo.multilinear.rank[0] = 3; /* the training folds have only 2 subjects */
    EXPECT(mct_leave_one_subject_out_samples(ctx, d, 6, t, sub, lab, &mo, &acc, NULL, NULL),
           MCT_ERR_RANK);
    free(d);
}

int main(void) {
    ctx = test_context();
    rng_seed(2024);
    loso();
    errors();
    mct_context_destroy(ctx);
    return test_report("test_loso");
}
