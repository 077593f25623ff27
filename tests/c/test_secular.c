/* test_secular.c - the SVD update by the secular equation (lib/secular.c).
 *
 * For A = [diag(d); z^T] ((n+1) x n, d >= 0): the residual of the eigenpairs of
 * A^T A = diag(d)^2 + z z^T, the orthogonality of the vectors, and the singular
 * values against LAPACK's dgesvd of A itself, on random problems and on the hard
 * cases of the deflation (equal, clustered and zero d; zero and tiny z; n = 1, 2, 3).
 * A graded problem (d over 12 decades) checks the point of the method: every
 * singular value to a few eps of itself (relative), as an SVD gives, not the
 * eps s_1^2 / s_c of an eigensolver on A^T A; and A v_c = s_c u_c with
 * |A v_c| / s_c - 1 below 1e-12 even for the smallest s_c. */
#include "../../lib/internal.h"
#include "testutil.h"

#include <lapacke.h>

static void check_case(const char *name, size_t n, const double *d, const double *z,
                       double rel_tol) {
    double *sig = malloc(n * sizeof(double)), *v = malloc(n * n * sizeof(double));
    double *work = malloc(mct_rank1_svd_work(n) * sizeof(double));
    size_t *iwork = malloc(3 * n * sizeof(size_t));
    double *a = calloc((n + 1) * n, sizeof(double)), *sv = malloc(n * sizeof(double));
    double *superb = malloc(n * sizeof(double));
    int info = mct_rank1_svd(n, d, z, sig, v, 0, work, iwork);
    /* the transposed output is the same matrix */
    double *vt = malloc(n * n * sizeof(double)), *s2 = malloc(n * sizeof(double));
    CHECK(mct_rank1_svd(n, d, z, s2, vt, 1, work, iwork) == 0, "%s: transposed", name);
    int same = memcmp(s2, sig, n * sizeof(double)) == 0;
    for (size_t i = 0; i < n; i++)
        for (size_t c = 0; c < n; c++) same &= vt[c * n + i] == v[i * n + c];
    CHECK(same, "%s: transposed output differs", name);
    free(vt);
    free(s2);
    CHECK(info == 0, "%s: mct_rank1_svd info %d", name, info);
    for (size_t i = 0; i < n; i++) {
        a[i * n + i] = d[i];
        a[n * n + i] = z[i];
    }
    /* A v_c should be s_c times a unit vector: residual of the Gram form, scaled by s_1^2,
     * and |A v_c| against s_c relative to s_c (the accuracy of small values) */
    double s1 = 0, res = 0, orth = 0, vrel = 0;
    for (size_t c = 0; c < n; c++)
        if (sig[c] > s1) s1 = sig[c];
    for (size_t c = 0; c < n; c++) {
        double av2 = 0;
        for (size_t i = 0; i <= n; i++) {
            double t = 0;
            for (size_t j = 0; j < n; j++) t += a[i * n + j] * v[j * n + c];
            av2 += t * t;
        }
        if (sig[c] > 1e-300) {
            double e = fabs(sqrt(av2) / sig[c] - 1.0);
            if (e > vrel) vrel = e;
        }
        for (size_t c2 = 0; c2 < n; c2++) {
            double o = 0;
            for (size_t j = 0; j < n; j++) o += v[j * n + c] * v[j * n + c2];
            o -= c == c2;
            if (fabs(o) > orth) orth = fabs(o);
        }
        for (size_t i = 0; i < n; i++) {
            /* (A^T A v)_i - s^2 v_i */
            double t = d[i] * d[i] * v[i * n + c], zv = 0;
            for (size_t j = 0; j < n; j++) zv += z[j] * v[j * n + c];
            t += z[i] * zv - sig[c] * sig[c] * v[i * n + c];
            if (fabs(t) > res) res = fabs(t);
        }
        if (c) CHECK(sig[c] <= sig[c - 1], "%s: singular values not descending at %zu", name, c);
    }
    lapack_int ok = LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'N', 'N', (lapack_int)(n + 1), (lapack_int)n,
                                   a, (lapack_int)n, sv, NULL, 1, NULL, 1, superb);
    CHECK(ok == 0, "%s: dgesvd", name);
    double ev = 0;
    for (size_t c = 0; c < n; c++) {
        double e = fabs(sig[c] - sv[c]) / (rel_tol > 0 ? sv[c] : (s1 > 0 ? s1 : 1.0));
        if (e > ev) ev = e;
    }
    double tol = 1e-13 * (double)(n < 10 ? 10 : n), s12 = s1 > 0 ? s1 * s1 : 1.0;
    CHECK(res <= tol * s12, "%s: residual %.3g", name, res / s12);
    CHECK(orth <= tol, "%s: orthogonality %.3g", name, orth);
    CHECK(ev <= (rel_tol > 0 ? rel_tol : tol), "%s: singular values vs dgesvd %.3g", name, ev);
    if (rel_tol > 0) CHECK(vrel <= 1e-12, "%s: |A v_c| / s_c - 1 = %.3g", name, vrel);
    free(sig);
    free(v);
    free(work);
    free(iwork);
    free(a);
    free(sv);
    free(superb);
}

int main(void) {
    rng_seed(7);
    const size_t sizes[] = {1, 2, 3, 5, 17, 64, 151};
    char name[96];
    for (size_t s = 0; s < sizeof sizes / sizeof sizes[0]; s++) {
        size_t n = sizes[s];
        double *d = rand_array(n), *z = rand_array(n);
        for (size_t i = 0; i < n; i++) d[i] = 3.0 * fabs(d[i]);
        snprintf(name, sizeof name, "random n=%zu", n);
        check_case(name, n, d, z, 0);
        /* descending, as the recognizer passes them, with a zero last entry */
        for (size_t i = 0; i < n; i++) d[i] = (double)(n - 1 - i);
        snprintf(name, sizeof name, "descending with a zero n=%zu", n);
        check_case(name, n, d, z, 0);
        /* clusters: d takes 3 values (two of them zero-padded), some z are 0 or tiny */
        for (size_t i = 0; i < n; i++) {
            d[i] = (double)(i % 3) + (i % 2 ? 1e-15 : 0.0);
            if (i % 5 == 1) z[i] = 0.0;
            if (i % 7 == 2) z[i] = 1e-18;
        }
        snprintf(name, sizeof name, "clustered n=%zu", n);
        check_case(name, n, d, z, 0);
        memset(z, 0, n * sizeof(double));
        snprintf(name, sizeof name, "z = 0 n=%zu", n);
        check_case(name, n, d, z, 0);
        memset(d, 0, n * sizeof(double));
        z[0] = 1.0;
        snprintf(name, sizeof name, "d = 0 n=%zu", n);
        check_case(name, n, d, z, 0);
        free(d);
        free(z);
    }
    /* graded: d over 12 decades, z of all sizes; every singular value relative */
    for (size_t n = 8; n <= 64; n *= 2) {
        double *d = malloc(n * sizeof(double)), *z = rand_array(n);
        for (size_t i = 0; i < n; i++) {
            d[i] = pow(10.0, -12.0 * (double)i / (double)(n - 1));
            z[i] *= pow(10.0, -12.0 * (double)((i * 7) % n) / (double)(n - 1));
        }
        snprintf(name, sizeof name, "graded 12 decades n=%zu", n);
        check_case(name, n, d, z, 1e-12);
        free(d);
        free(z);
    }
    return test_report("test_secular");
}
