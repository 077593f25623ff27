/* secular.c - the singular values and right singular vectors of a diagonal
 * matrix with one row appended, that is the eigendecomposition of
 *
 *     A^T A = diag(d)^2 + z z^T        (n x n, d >= 0),   A = [diag(d); z^T],
 *
 * in O(n^2) work: the singular values are the roots of the secular equation
 * 1 + sum_i z_i^2 / (d_i^2 - s^2) = 0, found by LAPACK's dlasd4, which returns
 * d_i - s_j and d_i + s_j separately, to full relative accuracy; deflation
 * follows LAPACK's dlasd2 (tiny z_i, and near-equal d_i rotated together) and
 * the vectors follow dlasd3/dlasd8: z is recomputed from the computed roots
 * (Gu and Eisenstat, SIAM J. Matrix Anal. Appl. 16, 1995), which makes the
 * vectors orthogonal to working precision even for clustered values.
 *
 * Working with singular values, not with eigenvalues d_i^2 of the Gram matrix,
 * is the point: a small singular value s_c keeps about eps s_1 absolute error
 * (like an SVD of A) instead of eps s_1^2 / s_c (like an eigensolver on A^T A),
 * and motion data, with one dominant mean motion, has s_1 / s_c of 1e3..1e6.
 *
 * The fast recognizer (recognize.c) calls it once per candidate: a candidate's
 * T-mode data matrix is the database's without one fibre (whose SVD is
 * precomputed, giving d) with the query's fibre z appended.
 */
#include "internal.h"

#include <float.h>
#include <math.h>
#include <string.h>

/* LAPACK's secular-equation root finder (Fortran; in liblapack / OpenBLAS). */
extern void dlasd4_(const int *n, const int *i, const double *d, const double *z, double *delta,
                    const double *rho, double *sigma, double *work, int *info);

size_t mct_rank1_svd_work(size_t n) { return 6 * n + 3 * n * n + 4 * n; }

/* ascending insertion sort of idx by key[idx] (inputs arrive nearly sorted) */
static void sort_idx(size_t *idx, const double *key, size_t n, int descending) {
    for (size_t a = 1; a < n; a++) {
        size_t v = idx[a], b = a;
        double kv = key[v];
        while (b > 0 && (descending ? key[idx[b - 1]] < kv : key[idx[b - 1]] > kv)) {
            idx[b] = idx[b - 1];
            b--;
        }
        idx[b] = v;
    }
}

/* Its O(n^2) loops are division-bound; clones for AVX-512 and AVX2 let them run 8 or
 * 4 divisions at a time where the CPU has them (GCC picks one at load time), while
 * the library itself is built for the baseline x86-64. */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
__attribute__((target_clones("avx512f", "avx2", "default")))
#endif
int mct_rank1_svd(size_t n, const double *d, const double *z, double *sigma, double *v,
                  int transposed, double *work, size_t *iwork) {
    if (n == 0) return 0;
    double *dw = work, *zw = dw + n, *dl = zw + n, *wv = dl + n, *lam = wv + n, *zh = lam + n;
    double *delta = zh + n, *plus = delta + n * n, *x = plus + n * n;
    size_t *perm = iwork, *nd = perm + n, *order = nd + n;
    /* rotations (p, q, c, s), at most n - 1 of 4 doubles: kept in `plus` until the
     * roots need it, then in x's last rows... simpler: a separate tail of x */
    size_t nrot = 0;
    double *rots = lam; /* reused below only after the rotations were moved */

    for (size_t i = 0; i < n; i++) perm[i] = i;
    sort_idx(perm, d, n, 0);
    double dmax = 0, zmax = 0;
    for (size_t w = 0; w < n; w++) {
        dw[w] = fabs(d[perm[w]]);
        zw[w] = z[perm[w]];
        if (dw[w] > dmax) dmax = dw[w];
        if (fabs(zw[w]) > zmax) zmax = fabs(zw[w]);
    }
    const double tol = 8.0 * DBL_EPSILON * (dmax > zmax ? dmax : zmax);

    /* deflation (dlasd2): a tiny z_j leaves (d_j, e_j) a singular pair; two d's
     * closer than tol are rotated so that one of them gets a zero z */
    unsigned char *defl = (unsigned char *)order; /* n flags, reuses `order` */
    memset(defl, 0, n);
    double *rbuf = plus; /* 4 (n - 1) <= n^2 doubles for n >= 2 */
    size_t k = 0, pj = n;
    for (size_t j = 0; j < n; j++) {
        if (fabs(zw[j]) <= tol) {
            defl[j] = 1;
            continue;
        }
        if (pj == n) {
            pj = j;
            continue;
        }
        if (dw[j] - dw[pj] <= tol) {
            double tau = hypot(zw[pj], zw[j]), c = zw[j] / tau, s = -zw[pj] / tau;
            zw[j] = tau;
            zw[pj] = 0.0;
            double *rt = rbuf + 4 * nrot++;
            rt[0] = (double)pj;
            rt[1] = (double)j;
            rt[2] = c;
            rt[3] = s;
            defl[pj] = 1;
        } else {
            nd[k++] = pj;
        }
        pj = j;
    }
    if (pj != n) nd[k++] = pj;
    (void)rots;
    /* move the rotations out of `plus` into the tail of x (x is n x n; its first k
     * columns of the rows are written below, the rotations are read after) */
    double *rsave = x + n * n; /* x has n^2 + 4 n doubles: see mct_rank1_svd_work */
    if (nrot) memcpy(rsave, rbuf, 4 * nrot * sizeof(double));

    double nw2 = 0;
    for (size_t i = 0; i < k; i++) {
        dl[i] = dw[nd[i]];
        wv[i] = zw[nd[i]];
        nw2 += wv[i] * wv[i];
    }
    memset(x, 0, n * n * sizeof(double));
    if (k == 1) {
        lam[0] = hypot(dl[0], wv[0]);
        x[0 * n + nd[0]] = 1.0;
    } else if (k >= 2) {
        double nw = sqrt(nw2), rho = nw2;
        for (size_t i = 0; i < k; i++) wv[i] /= nw;
        int ik = (int)k;
        for (size_t j = 0; j < k; j++) {
            int jj = (int)j + 1, info = 0;
            dlasd4_(&ik, &jj, dl, wv, delta + j * k, &rho, &lam[j], plus + j * k, &info);
            if (info != 0) return (int)j + 1;
        }
        /* Gu-Eisenstat (dlasd8): zh_i^2 = prod_j (d_i^2 - s_j^2) / prod_{j != i} (d_i^2 - d_j^2),
         * every difference in factored form */
        /* branch-free inner loops over i (they vectorize): the j = i factor's
         * denominator is made 1 afterwards by dividing it back out */
        for (size_t i = 0; i < k; i++) zh[i] = 1.0;
        for (size_t j = 0; j < k; j++) {
            const double *dj = delta + j * k, *pj2 = plus + j * k;
            double dd = dl[j];
            for (size_t i = 0; i < k; i++) {
                double den = (dl[i] - dd) * (dl[i] + dd);
                zh[i] *= dj[i] * pj2[i] / (i == j ? 1.0 : den);
            }
        }
        for (size_t i = 0; i < k; i++) zh[i] = copysign(sqrt(fabs(zh[i])), wv[i]);
        /* v_j(i) = zh_i / ((d_i - s_j)(d_i + s_j)), normalized; built in delta's place
         * (column j of delta is no longer needed once column j of v is made) */
        for (size_t j = 0; j < k; j++) {
            double *vj = delta + j * k, nrm = 0;
            const double *pj2 = plus + j * k;
            for (size_t i = 0; i < k; i++) {
                double vv = zh[i] / (vj[i] * pj2[i]);
                vj[i] = vv;
                nrm += vv * vv;
            }
            nrm = 1.0 / sqrt(nrm);
            for (size_t i = 0; i < k; i++) x[j * n + nd[i]] = vj[i] * nrm;
        }
    }
    for (size_t w = 0, c = k; w < n; w++)
        if (defl[w]) {
            lam[c] = dw[w];
            x[c * n + w] = 1.0;
            c++;
        }
    /* x holds the vectors as rows (x[c * n + w]); undo the deflation rotations, last first */
    for (size_t e = nrot; e-- > 0;) {
        const double *rt = rsave + 4 * e;
        size_t p = (size_t)rt[0], qq = (size_t)rt[1];
        double c = rt[2], s = rt[3];
        for (size_t col = 0; col < n; col++) {
            double xa = x[col * n + p], ya = x[col * n + qq];
            x[col * n + p] = c * xa - s * ya;
            x[col * n + qq] = s * xa + c * ya;
        }
    }
    for (size_t c = 0; c < n; c++) order[c] = c;
    sort_idx(order, lam, n, 1);
    for (size_t c = 0; c < n; c++) sigma[c] = lam[order[c]];
    if (transposed) {
        for (size_t c = 0; c < n; c++) {
            const double *xc = x + order[c] * n;
            double *vc = v + c * n;
            for (size_t w = 0; w < n; w++) vc[perm[w]] = xc[w];
        }
    } else {
        for (size_t w = 0; w < n; w++)
            for (size_t c = 0; c < n; c++) v[perm[w] * n + c] = x[order[c] * n + w];
    }
    return 0;
}
