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

size_t mct_rank1_svd_work(size_t n) { return 7 * n + 3 * n * n + 4 * n; }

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
int mct_rank1_svd_ex(size_t n, const double *d, const double *z, double rho, int relative,
                     double *sigma, double *v, int transposed, double *u, double *work,
                     size_t *iwork) {
    if (n == 0) return 0;
    double *dw = work, *zw = dw + n, *dl = zw + n, *wv = dl + n, *lam = wv + n, *zh = lam + n;
    double *last = zh + n, *delta = last + n, *plus = delta + n * n, *x = plus + n * n;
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
    /* absolute (dlasd2): a perturbation of tol is small against the matrix; relative: against
     * each d_j (the downdate's inverted problem, whose d span many decades) */
    const double tol = 8.0 * DBL_EPSILON * (dmax > zmax ? dmax : zmax);
#define MCT_TOL(j) (relative ? 8.0 * DBL_EPSILON * dw[j] : tol)

    /* deflation (dlasd2): a tiny z_j leaves (d_j, e_j) a singular pair; two d's
     * closer than tol are rotated so that one of them gets a zero z */
    unsigned char *defl = (unsigned char *)order; /* n flags, reuses `order` */
    memset(defl, 0, n);
    double *rbuf = plus; /* 4 (n - 1) <= n^2 doubles for n >= 2 */
    size_t k = 0, pj = n;
    for (size_t j = 0; j < n; j++) {
        if (fabs(zw[j]) <= MCT_TOL(j)) {
            defl[j] = 1;
            continue;
        }
        if (pj == n) {
            pj = j;
            continue;
        }
        if (dw[j] - dw[pj] <= MCT_TOL(j)) {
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
#undef MCT_TOL
    memset(x, 0, n * n * sizeof(double));
    /* rho z z^T = rs w w^T with |w| = 1; rho = inf (the downdate of a full-rank matrix, whose
     * smallest value becomes 0) is capped where 1 / rs is below eps^2 / d_max^2, under which it
     * cannot change a finite root (the secular terms sum to at least 1 / d_max^2 there) */
    double rs = rho * nw2;
    if (relative && k >= 1) {
        double dm = dl[k - 1], cap = dm * dm / (DBL_EPSILON * DBL_EPSILON);
        if (!(rs <= cap) && cap > 0) rs = cap;
    }
    if (k == 1) {
        lam[0] = sqrt(dl[0] * dl[0] + rs);
        x[0 * n + nd[0]] = 1.0;
        last[0] = copysign(sqrt(rs), wv[0]); /* [diag(d); z^T] e = [d e; z] */
    } else if (k >= 2) {
        double nw = sqrt(nw2);
        for (size_t i = 0; i < k; i++) wv[i] /= nw;
        double rsv = rs, dm = dl[k - 1];
        /* the inverted downdate's largest root (relative mode), where dlasd4 can fail to
         * converge when rs is large against d_max^2: with tau^2 = d_max^2 + x and
         * a_j = d_max^2 - d_j^2 >= 0 it solves psi(x) = 1 / sum_j w_j^2 / (a_j + x) = rs;
         * psi is increasing and concave (a weighted harmonic mean of a_j + x), so Newton
         * from x0 = rs w_max^2 (psi(x0) <= rs) climbs to the root monotonically */
        int direct = relative;
        int ik = (int)k;
        for (size_t j = 0; j < k; j++) {
            int jj = (int)j + 1, info = 0;
            if (direct && j == k - 1) {
                double *aj = delta + j * k; /* a_j, then d_j - tau */
                for (size_t i = 0; i < k; i++) aj[i] = (dm - dl[i]) * (dm + dl[i]);
                double xx = rsv * wv[k - 1] * wv[k - 1];
                for (int it = 0; it < 100; it++) {
                    double ph = 0, dph = 0;
                    for (size_t i = 0; i < k; i++) {
                        double r1 = 1.0 / (aj[i] + xx), t = wv[i] * wv[i] * r1;
                        ph += t;
                        dph += t * r1;
                    }
                    double step = (rsv - 1.0 / ph) * ph * ph / dph;
                    if (!(step > 0)) break;
                    xx += step;
                    if (step <= 2.0 * DBL_EPSILON * xx) break;
                }
                lam[j] = sqrt(dm * dm + xx);
                for (size_t i = 0; i < k; i++) {
                    double dpl = dl[i] + lam[j];
                    plus[j * k + i] = dpl;
                    aj[i] = -(aj[i] + xx) / dpl; /* d_i - tau = (d_i^2 - tau^2) / (d_i + tau) */
                }
                continue;
            }
            dlasd4_(&ik, &jj, dl, wv, delta + j * k, &rsv, &lam[j], plus + j * k, &info);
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
            last[j] = -nrm; /* z-row of [diag(d); zh^T] v_j: zh^T v_j = -nrm (secular equation) */
        }
    }
    for (size_t w = 0, c = k; w < n; w++)
        if (defl[w]) {
            lam[c] = dw[w];
            x[c * n + w] = 1.0;
            last[c] = 0.0;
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
    if (u) {
        /* left vectors of [diag(d); z^T]: A v_c = s_c u_c, its diagonal rows d_w v_c[w]
         * (no cancellation) and its z row from the secular equation, then normalized */
        for (size_t c = 0; c < n; c++) {
            const double *xc = x + order[c] * n;
            double *uc = u + c * (n + 1), nrm = 0;
            for (size_t w = 0; w < n; w++) {
                double e = dw[w] * xc[w];
                uc[perm[w]] = e;
                nrm += e * e;
            }
            uc[n] = last[order[c]];
            nrm += uc[n] * uc[n];
            nrm = nrm > 0 ? 1.0 / sqrt(nrm) : 0.0;
            for (size_t w = 0; w <= n; w++) uc[w] *= nrm;
        }
    }
    return 0;
}

int mct_rank1_svd(size_t n, const double *d, const double *z, double *sigma, double *v,
                  int transposed, double *work, size_t *iwork) {
    return mct_rank1_svd_ex(n, d, z, 1.0, 0, sigma, v, transposed, NULL, work, iwork);
}
