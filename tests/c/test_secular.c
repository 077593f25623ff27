/* test_secular.c - the SVD update by the secular equation (lib/secular.c).
 *
 * For A = [diag(d); z^T] ((n+1) x n, d >= 0): the residual of the eigenpairs of
 * A^T A = diag(d)^2 + z z^T, the orthogonality of the vectors, and the singular
 * values against LAPACK's dgesvd of A itself, on random problems and on the hard
 * cases of the deflation (equal, clustered and zero d; zero and tiny z; n = 1, 2, 3).
 * A graded problem (d over 12 decades) checks the point of the method: every
 * singular value to a few eps of itself (relative), as an SVD gives, not the
 * eps s_1^2 / s_c of an eigensolver on A^T A; and A v_c = s_c u_c with
 * |A v_c| / s_c - 1 below 1e-12 even for the smallest s_c. The left vectors
 * (mct_rank1_svd_ex's u): A v_c = s_c u_c and orthonormal, for every s_c > 0.
 *
 * The downdate (mct_rank1_svd_ex on the inverted problem, as the recognizer's
 * downdate route calls it): for B = diag(s) Q_{-0}^T, Q with orthonormal columns
 * ((n + p) x n) and Q_{-0} Q without its row 0 = l^T, the values and vectors of
 * B B^T = diag(s) (I - l l^T) diag(s) against dgesvd of B, the residual, the
 * orthogonality, |B^T x_c| / w_c - 1 (relative accuracy, graded spectra to 12
 * decades), and the exact zero when p = 0 (u0 = 0, rho = infinity).
 *
 * The vectorized interior roots (the default) against LAPACK's dlasd4 root by root
 * (MCT_RANK1_REFERENCE) on the same problems: values to 8 eps, vectors to 1e-12. And the
 * small symmetric eigensolver (small_eigen.c) against dsyevd. */
#include "../../lib/recognize_internal.h" /* MCT_RANK1_REFERENCE */
#include "testutil.h"

#include <float.h>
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
    /* the left vectors: A v_c = s_c u_c, orthonormal where s_c > 0 */
    double *ul = malloc(n * (n + 1) * sizeof(double)), *s3 = malloc(n * sizeof(double));
    double *v3 = malloc(n * n * sizeof(double));
    CHECK(mct_rank1_svd_ex(n, d, z, 1.0, 0, s3, v3, 0, ul, work, iwork) == 0, "%s: ex", name);
    {
        double smax = s3[0] > 0 ? s3[0] : 1.0, lres = 0, lorth = 0;
        for (size_t c = 0; c < n; c++) {
            if (!(s3[c] > 1e-13 * smax)) continue;
            for (size_t i = 0; i <= n; i++) {
                double av = i < n ? d[i] * v3[i * n + c] : 0.0;
                if (i == n)
                    for (size_t j = 0; j < n; j++) av += z[j] * v3[j * n + c];
                double e = fabs(av - s3[c] * ul[c * (n + 1) + i]);
                if (e > lres) lres = e;
            }
            for (size_t c2 = 0; c2 < n; c2++) {
                if (!(s3[c2] > 1e-13 * smax)) continue;
                double o = 0;
                for (size_t i = 0; i <= n; i++) o += ul[c * (n + 1) + i] * ul[c2 * (n + 1) + i];
                o -= c == c2;
                if (fabs(o) > lorth) lorth = fabs(o);
            }
        }
        double ltol = 1e-13 * (double)(n < 10 ? 10 : n);
        CHECK(lres <= ltol * smax, "%s: A v - s u = %.3g", name, lres / smax);
        CHECK(lorth <= ltol, "%s: left vectors' orthogonality %.3g", name, lorth);
    }
    free(ul);
    free(s3);
    free(v3);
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

/* Q (rows x n, orthonormal columns) = the first n columns of the Q factor of a random
 * rows x rows matrix; *u0 = |row 0 of the other columns| */
static double *random_orthonormal(size_t rows, size_t n, double *u0) {
    double *a = rand_array(rows * rows), *tau = malloc(rows * sizeof(double));
    LAPACKE_dgeqrf(LAPACK_ROW_MAJOR, (lapack_int)rows, (lapack_int)rows, a, (lapack_int)rows, tau);
    LAPACKE_dorgqr(LAPACK_ROW_MAJOR, (lapack_int)rows, (lapack_int)rows, (lapack_int)rows, a,
                   (lapack_int)rows, tau);
    double *q = malloc(rows * n * sizeof(double)), s = 0;
    for (size_t i = 0; i < rows; i++) memcpy(q + i * n, a + i * rows, n * sizeof(double));
    for (size_t c = n; c < rows; c++) s += a[c] * a[c];
    *u0 = sqrt(s);
    free(a);
    free(tau);
    return q;
}

/* s descending, > 0; q (n + p) x n orthonormal columns, u0 the norm of row 0's complement */
static void check_downdate(const char *name, size_t n, const double *s, const double *q, size_t p,
                           double u0, double rel_tol) {
    size_t rows = n + p, m = rows - 1; /* B is n x m */
    double *dd = malloc(n * sizeof(double)), *zz = malloc(n * sizeof(double));
    double *tau = malloc(n * sizeof(double)), *x = malloc(n * n * sizeof(double));
    double *work = malloc(mct_rank1_svd_work(n) * sizeof(double));
    size_t *iwork = malloc(3 * n * sizeof(size_t));
    double *b = malloc(n * (m ? m : 1) * sizeof(double)), *sv = calloc(n, sizeof(double));
    double *superb = malloc(n * sizeof(double)), *w = malloc(n * sizeof(double));
    for (size_t i = 0; i < n; i++) {
        dd[i] = s[0] / s[i];
        zz[i] = q[i] * dd[i]; /* l = row 0 of q */
    }
    int info = mct_rank1_svd_ex(n, dd, zz, u0 > 0 ? 1.0 / (u0 * u0) : INFINITY, 1, tau, x, 1, NULL,
                                work, iwork);
    CHECK(info == 0, "%s: info %d", name, info);
    for (size_t c = 0; c < n; c++) w[c] = s[0] / tau[n - 1 - c];
    for (size_t i = 0; i < n; i++)
        for (size_t r = 1; r < rows; r++) b[i * m + (r - 1)] = s[i] * q[r * n + i];
    double *b2 = malloc(n * (m ? m : 1) * sizeof(double));
    memcpy(b2, b, n * m * sizeof(double));
    if (m > 0) {
        lapack_int ok = LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'N', 'N', (lapack_int)n, (lapack_int)m, b2,
                                       (lapack_int)m, sv, NULL, 1, NULL, 1, superb);
        CHECK(ok == 0, "%s: dgesvd", name);
    }
    double ev = 0, res = 0, orth = 0, vrel = 0, tol = 1e-13 * (double)(n < 10 ? 10 : n);
    for (size_t c = 0; c < n; c++) {
        const double *xc = x + (n - 1 - c) * n;
        double e = fabs(w[c] - sv[c]) / s[0];
        if (e > ev) ev = e;
        if (c) CHECK(w[c] <= w[c - 1] * (1 + 1e-15), "%s: not descending at %zu", name, c);
        /* B^T x_c (m entries), then B B^T x_c - w_c^2 x_c */
        double bx2 = 0;
        double *bt = malloc((m ? m : 1) * sizeof(double));
        for (size_t r = 0; r < m; r++) {
            double t = 0;
            for (size_t i = 0; i < n; i++) t += b[i * m + r] * xc[i];
            bt[r] = t;
            bx2 += t * t;
        }
        for (size_t i = 0; i < n; i++) {
            double t = 0;
            for (size_t r = 0; r < m; r++) t += b[i * m + r] * bt[r];
            t -= w[c] * w[c] * xc[i];
            if (fabs(t) > res) res = fabs(t);
        }
        free(bt);
        if (w[c] > 1e-13 * s[0] && rel_tol > 0) {
            double e2 = fabs(sqrt(bx2) / w[c] - 1.0);
            if (e2 > vrel) vrel = e2;
        }
        for (size_t c2 = 0; c2 < n; c2++) {
            double o = 0;
            for (size_t i = 0; i < n; i++) o += xc[i] * x[(n - 1 - c2) * n + i];
            o -= c == c2;
            if (fabs(o) > orth) orth = fabs(o);
        }
    }
    CHECK(ev <= tol, "%s: values vs dgesvd %.3g (of s_1)", name, ev);
    CHECK(res <= tol * s[0] * s[0], "%s: residual %.3g", name, res / (s[0] * s[0]));
    CHECK(orth <= tol, "%s: orthogonality %.3g", name, orth);
    if (rel_tol > 0) CHECK(vrel <= rel_tol, "%s: |B^T x_c| / w_c - 1 = %.3g", name, vrel);
    if (p == 0) CHECK(w[n - 1] <= tol * s[0], "%s: the deleted dimension %.3g", name, w[n - 1]);
    free(dd);
    free(zz);
    free(tau);
    free(x);
    free(work);
    free(iwork);
    free(b);
    free(b2);
    free(sv);
    free(superb);
    free(w);
}

static void downdate_cases(void) {
    char name[128];
    const size_t sizes[] = {2, 3, 5, 17, 64};
    const size_t extra[] = {0, 1, 3};
    for (size_t a = 0; a < sizeof sizes / sizeof sizes[0]; a++)
        for (size_t e = 0; e < 3; e++)
            for (int kind = 0; kind < 4; kind++) {
                size_t n = sizes[a], p = extra[e];
                double u0, *q = random_orthonormal(n + p, n, &u0);
                double *s = malloc(n * sizeof(double));
                const double dec[4] = {0, 3, 6, 12};
                for (size_t i = 0; i < n; i++)
                    s[i] = kind == 0 ? 1.0 + 2.0 * (double)(n - i) / (double)n
                                     : pow(10.0, -dec[kind] * (double)i / (double)(n - 1));
                snprintf(name, sizeof name, "downdate n=%zu p=%zu, %s", n, p,
                         kind == 0   ? "flat"
                         : kind == 1 ? "3 decades"
                         : kind == 2 ? "6 decades"
                                     : "12 decades");
                check_downdate(name, n, s, q, p, p ? u0 : 0.0, kind ? 1e-11 : 0);
                /* deflation: l with zeros (q's row 0 rotated into two columns), and
                 * equal values */
                for (size_t i = 0; i < n; i++) s[i] = 3.0 - (double)(i / 2);
                for (size_t i = 0; i < n; i++)
                    if (s[i] <= 0) s[i] = 0.5 / (double)(i + 1);
                snprintf(name, sizeof name, "downdate n=%zu p=%zu, pairs of equal values", n, p);
                check_downdate(name, n, s, q, p, p ? u0 : 0.0, 0);
                free(q);
                free(s);
            }
    /* l = e_0 (Q = I): the first direction is deleted exactly */
    for (size_t n = 2; n <= 17; n += 5) {
        double *q = calloc(n * n, sizeof(double)), *s = malloc(n * sizeof(double));
        for (size_t i = 0; i < n; i++) {
            q[i * n + i] = 1.0;
            s[i] = (double)(n - i);
        }
        snprintf(name, sizeof name, "downdate n=%zu, l = e_0", n);
        check_downdate(name, n, s, q, 0, 0.0, 1e-12);
        free(q);
        free(s);
    }
}

/* The vectorized interior roots (the default) against LAPACK's dlasd4 one root at a time
 * (MCT_RANK1_REFERENCE), on the same problems: every singular value to 8 eps of itself, and
 * the vectors to 1e-12; random, graded (12 decades, in d and in z), clustered (gaps of 1e-9
 * relative) and tiny-z problems, as updates and as relative downdates (rho finite, and
 * infinite as the recognizer's full-rank downdate). */
static void lanes_vs_dlasd4(void) {
    const size_t sizes[] = {2, 3, 4, 9, 31, 64, 151};
    double worst_v = 0, worst_x = 0;
    for (size_t a = 0; a < sizeof sizes / sizeof sizes[0]; a++)
        for (int kind = 0; kind < 4; kind++)
            for (int mode = 0; mode < 3; mode++) {
                size_t n = sizes[a];
                double *d = malloc(n * sizeof(double)), *z = rand_array(n);
                double *s0 = malloc(n * sizeof(double)), *s1 = malloc(n * sizeof(double));
                double *v0 = malloc(n * n * sizeof(double)), *v1 = malloc(n * n * sizeof(double));
                double *work = malloc(mct_rank1_svd_work(n) * sizeof(double));
                size_t *iwork = malloc(3 * n * sizeof(size_t));
                for (size_t i = 0; i < n; i++) {
                    double u = fabs(rng_uniform());
                    d[i] = kind == 0   ? 0.1 + 3.0 * u
                           : kind == 1 ? pow(10.0, -12.0 * (double)i / (double)(n - 1))
                           : kind == 2 ? 1.0 + (double)(i / 2) + 1e-9 * (double)(i % 2)
                                       : 1.0 + (double)i;
                    if (kind == 1) z[i] *= pow(10.0, -12.0 * (double)((i * 7) % n) / (double)n);
                    if (kind == 3 && i % 3 == 1) z[i] *= 1e-13;
                }
                if (mode == 0 && kind != 1) d[n - 1] = 0.0; /* the recognizer's zero-padded value */
                if (mode > 0) /* relative: the inverted downdate, d >= 1 */
                    for (size_t i = 0; i < n; i++) d[i] = 1.0 / (d[i] > 0 ? d[i] : 1.0);
                double rho = mode == 0 ? 1.0 : mode == 1 ? 4.0 : INFINITY;
                int rel = mode > 0;
                int i0 = mct_rank1_svd_ex(n, d, z, rho, rel, s0, v0, 1, NULL, work, iwork);
                int i1 = mct_rank1_svd_ex(n, d, z, rho, rel | MCT_RANK1_REFERENCE, s1, v1, 1, NULL,
                                          work, iwork);
                CHECK(i0 == 0 && i1 == 0, "n=%zu kind %d mode %d: info %d, %d", n, kind, mode, i0,
                      i1);
                double ev = 0, ex = 0;
                for (size_t c = 0; c < n; c++) {
                    double den = s1[c] > 0 ? s1[c] : 1.0;
                    ev = fmax(ev, fabs(s0[c] - s1[c]) / den);
                }
                for (size_t e = 0; e < n * n; e++) ex = fmax(ex, fabs(v0[e] - v1[e]));
                CHECK(ev <= 8 * DBL_EPSILON, "n=%zu kind %d mode %d: values differ by %.3g", n,
                      kind, mode, ev);
                CHECK(ex <= 1e-12, "n=%zu kind %d mode %d: vectors differ by %.3g", n, kind, mode,
                      ex);
                worst_v = fmax(worst_v, ev);
                worst_x = fmax(worst_x, ex);
                free(d);
                free(z);
                free(s0);
                free(s1);
                free(v0);
                free(v1);
                free(work);
                free(iwork);
            }
    printf("vectorized roots vs dlasd4: values within %.2g (relative), vectors within %.2g\n",
           worst_v, worst_x);
}

/* small_eigen.c (the fast routes' M x M and N x N eigenproblems) against LAPACK's dsyevd:
 * eigenvalues ascending and within 1e-13 ||A|| of dsyevd's, residual A v - w v and the
 * vectors' orthogonality within 1e-13 n; random, graded (8 decades), repeated eigenvalues
 * (I + a rank-one), diagonal and zero matrices, each also scaled by 1e-300 and 1e300 (where
 * the QL rotations' sums of squares would under- or overflow unscaled). */
static void small_eigen(void) {
    const size_t sizes[] = {1, 2, 3, 5, 10, 17, 24};
    const double scales[] = {1.0, 1e-300, 1e300};
    double worst = 0;
    for (size_t a = 0; a < sizeof sizes / sizeof sizes[0]; a++)
        for (int kind = 0; kind < 5 * 3; kind++) {
            double sc = scales[kind / 5];
            int form = kind % 5;
            size_t n = sizes[a];
            double *b = rand_array(n * n), *g = malloc(n * n * sizeof(double));
            double *v = malloc(n * n * sizeof(double)), *l = malloc(n * n * sizeof(double));
            double *w = malloc(n * sizeof(double)), *wl = malloc(n * sizeof(double));
            double *e = malloc(n * sizeof(double)), nrm = 0;
            for (size_t i = 0; i < n; i++)
                for (size_t j = 0; j < n; j++) {
                    double x = 0;
                    for (size_t k = 0; k < n; k++)
                        x += b[i * n + k] * b[j * n + k] *
                             (form == 1 ? pow(10.0, -8.0 * (double)k / (double)n) : 1.0);
                    if (form == 2) x = (i == j) + b[i] * b[j];
                    if (form == 3) x = i == j ? (double)(i % 3) : 0.0;
                    if (form == 4) x = 0.0;
                    g[i * n + j] = x * sc;
                }
            for (size_t i = 0; i < n * n; i++) nrm = fmax(nrm, fabs(g[i]));
            memcpy(v, g, n * n * sizeof(double));
            memcpy(l, g, n * n * sizeof(double));
            int info = mct_small_syev(v, n, w, e);
            CHECK(info == 0, "small_syev n=%zu kind %d: info %d", n, kind, info);
            CHECK(LAPACKE_dsyevd(LAPACK_COL_MAJOR, 'V', 'U', (lapack_int)n, l, (lapack_int)n, wl) ==
                      0,
                  "dsyevd n=%zu", n);
            double ev = 0, res = 0, orth = 0, scale = nrm > 0 ? nrm : 1.0;
            for (size_t c = 0; c < n; c++) {
                ev = fmax(ev, fabs(w[c] - wl[c]) / scale);
                if (c) CHECK(w[c] >= w[c - 1], "small_syev n=%zu kind %d: not ascending", n, kind);
                for (size_t i = 0; i < n; i++) {
                    double t = -w[c] * v[c * n + i];
                    for (size_t j = 0; j < n; j++) t += g[i * n + j] * v[c * n + j];
                    res = fmax(res, fabs(t) / scale);
                }
                for (size_t c2 = 0; c2 < n; c2++) {
                    double o = -(double)(c == c2);
                    for (size_t i = 0; i < n; i++) o += v[c * n + i] * v[c2 * n + i];
                    orth = fmax(orth, fabs(o));
                }
            }
            double tol = 1e-13 * (double)(n < 10 ? 10 : n);
            CHECK(ev <= 1e-13, "small_syev n=%zu kind %d: values vs dsyevd %.3g", n, kind, ev);
            CHECK(res <= tol, "small_syev n=%zu kind %d: residual %.3g", n, kind, res);
            CHECK(orth <= tol, "small_syev n=%zu kind %d: orthogonality %.3g", n, kind, orth);
            worst = fmax(worst, fmax(ev, fmax(res, orth)));
            free(b);
            free(g);
            free(v);
            free(l);
            free(w);
            free(wl);
            free(e);
        }
    /* a NaN or an infinity is refused (the QL search for a negligible e[m] relies on e[n-1] =
     * 0 being found: with a NaN in tst1 it ran past the end and wrote there) */
    for (int bad = 0; bad < 2; bad++) {
        double g[9] = {2, 1, 0, 1, 2, 1, 0, 1, 2}, w[3], e[3];
        g[4] = bad ? INFINITY : NAN;
        CHECK(mct_small_syev(g, 3, w, e) != 0, "small_syev with %s: not refused",
              bad ? "inf" : "NaN");
    }
    /* subnormal entries (the scaling's factor 2^e would overflow there): [[2t, t], [t, 2t]],
     * t = 2^-1060, has the values t and 3t, both exact */
    {
        const double t = 0x1p-1060;
        double g[4] = {2 * t, t, t, 2 * t}, w[2], e[2];
        CHECK(mct_small_syev(g, 2, w, e) == 0, "small_syev subnormal: refused");
        CHECK(fabs(w[0] - t) <= 0x1p-1073 && fabs(w[1] - 3 * t) <= 0x1p-1073,
              "small_syev subnormal: values %a %a (want %a %a)", w[0], w[1], t, 3 * t);
    }
    /* entries spanning 2^1055 (a review's find): a QL shift overflows; the answer must be a
     * refusal (the recognizer then asks dsyevd), never NaN values with success */
    {
        double g[9] = {0, 0, -0x1.e9f486bd3b571p-613, 0, -0x1.30e8915de8163p+309,
                       0x1.ae54bdbc77f7bp+442, -0x1.e9f486bd3b571p-613, 0x1.ae54bdbc77f7bp+442,
                       0x1.9fe38a465002ap+293};
        double w[3], e[3];
        int info = mct_small_syev(g, 3, w, e);
        int finite = isfinite(w[0]) && isfinite(w[1]) && isfinite(w[2]);
        CHECK(info != 0 || finite, "small_syev wide range: success with values %g %g %g", w[0],
              w[1], w[2]);
    }
    printf("small symmetric eigenproblems vs dsyevd: worst of values, residual, orthogonality "
           "%.2g\n",
           worst);
}

/* Scale-free: [diag(d); z^T] scaled by 10^+-150 and 10^+-300 (past the squares' range)
 * gives the unscaled values times the scale (to 4 eps, relative) and the same vectors (to
 * 1e-13), for the update and for the recognizer's inverted downdate (relative, rho = inf). */
static void extreme_scales(void) {
    const double scales[] = {1e-300, 1e-150, 1e150, 1e300};
    const size_t n = 9;
    double d[9], z[9], ds[9], zs[9], s0[9], s1[9], v0[81], v1[81];
    double *work = malloc(mct_rank1_svd_work(n) * sizeof(double));
    size_t *iwork = malloc(3 * n * sizeof(size_t));
    for (size_t i = 0; i < n; i++) {
        d[i] = 1.0 + (double)(n - i) * 0.37;
        z[i] = 0.2 + 0.05 * (double)i;
    }
    for (int relative = 0; relative <= 1; relative++) {
        double rho = relative ? INFINITY : 1.0;
        CHECK(mct_rank1_svd_ex(n, d, z, rho, relative, s0, v0, 1, NULL, work, iwork) == 0,
              "scales: the unscaled problem");
        for (size_t k = 0; k < sizeof scales / sizeof scales[0]; k++) {
            for (size_t i = 0; i < n; i++) {
                ds[i] = d[i] * scales[k];
                zs[i] = z[i] * scales[k];
            }
            int info = mct_rank1_svd_ex(n, ds, zs, rho, relative, s1, v1, 1, NULL, work, iwork);
            CHECK(info == 0, "scale %g relative %d: info %d", scales[k], relative, info);
            double ev = 0, vd = 0;
            for (size_t c = 0; c < n; c++) {
                double want = s0[c] * scales[k];
                if (relative && c == 0) continue; /* rho = inf's largest root overflows at 1e300 */
                ev = fmax(ev, fabs(s1[c] - want) / want);
            }
            for (size_t e = 0; e < n * n; e++) vd = fmax(vd, fabs(fabs(v1[e]) - fabs(v0[e])));
            CHECK(ev <= 4 * DBL_EPSILON, "scale %g relative %d: values %.3g", scales[k], relative,
                  ev);
            CHECK(vd <= 1e-13, "scale %g relative %d: vectors %.3g", scales[k], relative, vd);
        }
    }
    /* subnormal d and z (the scaling's factor 2^e would overflow there): the same values as
     * the problem scaled up exactly by 2^1040, scaled back (to subnormal precision) */
    {
        double dd[2] = {0x1p-1040, 0x1p-1030}, zz[2] = {0x1p-1035, 0x1p-1036}, s2[2], v2[4];
        double du[2], zu[2], su[2], vu[4];
        for (size_t i = 0; i < 2; i++) {
            du[i] = ldexp(dd[i], 1040);
            zu[i] = ldexp(zz[i], 1040);
        }
        CHECK(mct_rank1_svd_ex(2, dd, zz, 1.0, 0, s2, v2, 1, NULL, work, iwork) == 0 &&
                  mct_rank1_svd_ex(2, du, zu, 1.0, 0, su, vu, 1, NULL, work, iwork) == 0,
              "subnormal scale: a solve failed");
        for (size_t c = 0; c < 2; c++) {
            double want = ldexp(su[c], -1040);
            CHECK(isfinite(s2[c]) && fabs(s2[c] - want) <= 4 * DBL_EPSILON * want + 0x1p-1073,
                  "subnormal scale: value %zu %a, want %a", c, s2[c], want);
        }
    }
    free(work);
    free(iwork);
}

int main(void) {
    rng_seed(7);
    lanes_vs_dlasd4();
    small_eigen();
    extreme_scales();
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
    downdate_cases();
    return test_report("test_secular");
}
