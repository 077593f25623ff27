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
 * The fast recognizer (recognize_fast.c) calls it once per candidate: a candidate's
 * T-mode data matrix is the database's without one fibre (whose SVD is
 * precomputed, giving d) with the query's fibre z appended.
 */
#include "recognize_internal.h" /* MCT_RANK1_REFERENCE */

#include <float.h>
#include <math.h>
#include <string.h>

/* LAPACK's secular-equation root finder (Fortran; in liblapack / OpenBLAS). */
extern void dlasd4_(const int *n, const int *i, const double *d, const double *z, double *delta,
                    const double *rho, double *sigma, double *work, int *info);

void mct_sort_index(size_t *idx, const double *key, size_t n, int descending) {
    for (size_t a = 1; a < n; a++) {
        size_t v = idx[a], b = a;
        double kv = key[v];
        for (; b > 0; b--) {
            double ku = key[idx[b - 1]];
            int after = descending ? ku < kv : ku > kv; /* idx[b - 1] goes after v */
            if (!after && !(ku == kv && idx[b - 1] > v)) break;
            idx[b] = idx[b - 1];
        }
        idx[b] = v;
    }
}

void mct_value_order(size_t n, const double *lam, size_t *order) {
    for (size_t c = 0; c < n; c++) order[c] = n - 1 - c;
    mct_sort_index(order, lam, n, 1);
}

/* The workspace of mct_rank1_svd_ex, carved from work (mct_rank1_svd_work(n) doubles: seven
 * vectors of n, three n x n matrices and the rotations) and iwork (3 n entries). k is the
 * number of values left after deflation. */
typedef struct {
    double *dw, *zw;     /* n: |d| and z in the order of ascending |d| (perm) */
    double *dl, *wv;     /* k: the values left after deflation, and their z (then |w| = 1) */
    double *lam;         /* n: the singular values, unsorted */
    double *zh;          /* k: z recomputed from the roots (Gu-Eisenstat) */
    double *last;        /* n: z-row entry of [diag(d); z^T] v_j, for the left vectors */
    double *delta;       /* k x k: d_i - s_j (dlasd4), then the vectors v_j in its place */
    double *plus;        /* k x k: d_i + s_j */
    double *x;           /* n x n: the vectors as rows, in the sorted order */
    double *rot;         /* 4 (n - 1): the deflation rotations (p, q, c, s) */
    double *lane;        /* 13 n: the vectorized interior roots' per-root state (interior_roots) */
    size_t *perm;        /* n: the ascending order of |d| */
    size_t *nd;          /* k: the entries left after deflation */
    size_t *order;       /* n: the descending order of the values */
    unsigned char *defl; /* n flags: deflated entries; shares order's storage (used first) */
} rank1_ws;

static size_t carved(size_t n) { return 7 * n + 3 * n * n + 4 * n + 13 * n; }
/* rank1_carve's doubles, then d and z scaled (scaled_input) */
size_t mct_rank1_svd_work(size_t n) { return carved(n) + 2 * n; }

/* 0, or the exponent e (mct_pow2_exponent) that brings max(|d|, |z|) to [1, 2) where it is
 * outside [2^-200, 2^200] (then *d and *z point at the copies scaled by 2^e in `room`, 2 n
 * doubles): the values scale and the vectors do not, so it is exact, and at ordinary scales
 * nothing changes. Far from 1 the secular terms, the squares of the deflation tests and
 * rho = inf's cap (d_max^2 / eps^2) would under- or overflow. */
static int scaled_input(size_t n, const double **d, const double **z, double *room) {
    double big = 0;
    for (size_t j = 0; j < n; j++) {
        if (fabs((*d)[j]) > big) big = fabs((*d)[j]);
        if (fabs((*z)[j]) > big) big = fabs((*z)[j]);
    }
    int e = isfinite(big) ? mct_pow2_exponent(big, 200) : 0;
    if (e == 0) return 0;
    for (size_t j = 0; j < n; j++) {
        room[j] = ldexp((*d)[j], e);
        room[n + j] = ldexp((*z)[j], e);
    }
    *d = room;
    *z = room + n;
    return e;
}

static rank1_ws rank1_carve(size_t n, double *work, size_t *iwork) {
    rank1_ws w;
    w.dw = work;
    w.zw = w.dw + n;
    w.dl = w.zw + n;
    w.wv = w.dl + n;
    w.lam = w.wv + n;
    w.zh = w.lam + n;
    w.last = w.zh + n;
    w.delta = w.last + n;
    w.plus = w.delta + n * n;
    w.x = w.plus + n * n;
    w.rot = w.x + n * n;
    w.lane = w.rot + 4 * n;
    w.perm = iwork;
    w.nd = w.perm + n;
    w.order = w.nd + n;
    w.defl = (unsigned char *)w.order;
    return w;
}

/* Its O(n^2) loops are division-bound; clones for AVX-512 and AVX2 (MCT_CLONES) let them
 * run 8 or 4 divisions at a time where the CPU has them. The helpers below are inlined into
 * every clone. */
#if defined(__GNUC__)
#define MCT_INLINE static inline __attribute__((always_inline))
#else
#define MCT_INLINE static inline
#endif

size_t mct_secular_deflate(size_t n, const double *d, const double *z, int relative,
                           const mct_deflation *f, size_t *nrot, double *nw2) {
    double *dw = f->dw, *zw = f->zw;
    for (size_t i = 0; i < n; i++) f->perm[i] = i;
    mct_sort_index(f->perm, d, n, 0);
    double dmax = 0, zmax = 0;
    for (size_t j = 0; j < n; j++) {
        dw[j] = fabs(d[f->perm[j]]);
        zw[j] = z[f->perm[j]];
        if (dw[j] > dmax) dmax = dw[j];
        if (fabs(zw[j]) > zmax) zmax = fabs(zw[j]);
    }
    const double tol = 8.0 * DBL_EPSILON * (dmax > zmax ? dmax : zmax);
#define MCT_TOL(j) (relative ? 8.0 * DBL_EPSILON * dw[j] : tol)
    memset(f->defl, 0, n);
    size_t k = 0, pj = n;
    *nrot = 0;
    for (size_t j = 0; j < n; j++) {
        if (fabs(zw[j]) <= MCT_TOL(j)) {
            f->defl[j] = 1;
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
            double *rt = f->rot + 4 * (*nrot)++;
            rt[0] = (double)pj;
            rt[1] = (double)j;
            rt[2] = c;
            rt[3] = s;
            f->defl[pj] = 1;
        } else {
            f->nd[k++] = pj;
        }
        pj = j;
    }
#undef MCT_TOL
    if (pj != n) f->nd[k++] = pj;
    *nw2 = 0;
    for (size_t i = 0; i < k; i++) { /* nd[i] >= i: wv may be zw's own storage */
        f->dl[i] = dw[f->nd[i]];
        f->wv[i] = zw[f->nd[i]];
        *nw2 += f->wv[i] * f->wv[i];
    }
    return k;
}

double mct_secular_weight(double rho, double nw2, int relative, size_t k, const double *dl) {
    double rs = rho * nw2;
    if (relative && k >= 1) {
        double dm = dl[k - 1], cap = dm * dm / (DBL_EPSILON * DBL_EPSILON);
        if (!(rs <= cap) && cap > 0) rs = cap;
    }
    return rs;
}

static size_t deflate(size_t n, const double *d, const double *z, int relative, rank1_ws *w,
                      size_t *nrot, double *nw2) {
    mct_deflation f = {w->dw, w->zw, w->dl, w->wv, w->rot, w->perm, w->nd, w->defl};
    return mct_secular_deflate(n, d, z, relative, &f, nrot, nw2);
}

/* The inverted downdate's largest root (relative mode), where dlasd4 can fail to converge
 * when rs is large against d_max^2: with tau^2 = d_max^2 + x and a_j = d_max^2 - d_j^2 >= 0
 * it solves psi(x) = 1 / sum_j w_j^2 / (a_j + x) = rs; psi is increasing and concave (a
 * weighted harmonic mean of a_j + x), so Newton from x0 = rs w_max^2 (psi(x0) <= rs) climbs
 * to the root monotonically. Root j = k - 1 into lam, delta and plus as dlasd4 would. */
MCT_INLINE void largest_root(size_t k, double rs, rank1_ws *w) {
    size_t j = k - 1;
    const double *dl = w->dl, *wv = w->wv;
    double dm = dl[k - 1], *aj = w->delta + j * k; /* a_j, then d_j - tau */
    for (size_t i = 0; i < k; i++) aj[i] = (dm - dl[i]) * (dm + dl[i]);
    double xx = rs * wv[k - 1] * wv[k - 1];
    for (int it = 0; it < 100; it++) {
        double ph = 0, dph = 0;
        for (size_t i = 0; i < k; i++) {
            double r1 = 1.0 / (aj[i] + xx), t = wv[i] * wv[i] * r1;
            ph += t;
            dph += t * r1;
        }
        double step = (rs - 1.0 / ph) * ph * ph / dph;
        if (!(step > 0)) break;
        xx += step;
        if (step <= 2.0 * DBL_EPSILON * xx) break;
    }
    w->lam[j] = sqrt(dm * dm + xx);
    for (size_t i = 0; i < k; i++) {
        double dpl = dl[i] + w->lam[j];
        w->plus[j * k + i] = dpl;
        aj[i] = -(aj[i] + xx) / dpl; /* d_i - tau = (d_i^2 - tau^2) / (d_i + tau) */
    }
}

/* interior_roots' pass over the terms, for every lane l at once (the loop over lanes is
 * the inner one, and vectorizes): ft, the terms' sum (f - 1/rs); fd = f'; fb, the part of f'
 * from the terms below the root (the negative denominators); err, the sum of |terms| (the
 * evaluation's error bound, as dlasd4's). A (k x L): A_i for each lane's origin. */
MCT_INLINE void secular_terms(size_t k, size_t L, const double *restrict A,
                              const double *restrict w2, const double *restrict x,
                              double *restrict ft, double *restrict fd, double *restrict fb,
                              double *restrict err) {
    for (size_t l = 0; l < L; l++) ft[l] = fd[l] = fb[l] = err[l] = 0.0;
    for (size_t i = 0; i < k; i++) {
        const double *restrict ai = A + i * L;
        double wi = w2[i];
        for (size_t l = 0; l < L; l++) {
            double r = 1.0 / (ai[l] - x[l]), t = wi * r, tr = t * r;
            ft[l] += t;
            err[l] += fabs(t);
            fd[l] += tr;
            fb[l] += r < 0 ? tr : 0.0;
        }
    }
}

/* GCC: the loop's arrays do not overlap (lane_step's restrict pointers are lost to the
 * vectorizer once inlined, and eleven of them are too many to check at run time) */
#if defined(__GNUC__) && !defined(__clang__)
#define MCT_IVDEP _Pragma("GCC ivdep")
#else
#define MCT_IVDEP
#endif

/* interior_roots' step of lane l from its terms at x (secular_terms): the bracket shrinks
 * with the sign of f, then Li's middle way (c + Dj^2 fb / (Dj - e) + Dj1^2 (fd - fb) / (Dj1 -
 * e) = 0) inside it, bisection where it leaves it. Returns 1 where the lane has converged (it
 * was, |f| <= eps * its evaluation's error bound, f = 0, or the step no longer moves x), and
 * then leaves x as it was. & and |, not && and ||: no branch, so that the loop over lanes
 * vectorizes. */
MCT_INLINE size_t lane_step(size_t l, double rinv, const double *restrict ft,
                            const double *restrict fd, const double *restrict fb,
                            const double *restrict err, const double *restrict aj,
                            const double *restrict aj1, double *restrict x, double *restrict lo,
                            double *restrict hi, double *restrict done) {
    double f = rinv + ft[l], xl = x[l], df = fd[l], dp = fb[l], dq = df - dp;
    double bound = 8.0 * err[l] + rinv + fabs(xl) * df;
    long conv = (done[l] != 0.0) | (fabs(f) <= DBL_EPSILON * bound);
    double lol = f < 0 ? xl : lo[l], hil = f > 0 ? xl : hi[l];
    lo[l] = lol;
    hi[l] = hil;
    double dj = aj[l] - xl, dj1 = aj1[l] - xl;
    double c = f - dj * dp - dj1 * dq;
    double a = f * (dj + dj1) - dj * dj1 * df, b = f * dj * dj1;
    double disc = a * a - 4.0 * b * c;
    disc = disc > 0 ? disc : 0.0;
    double q = 0.5 * (a + copysign(sqrt(disc), a));
    double x1 = xl + q / c, x2 = xl + b / q, mid = 0.5 * (lol + hil);
    long in1 = (x1 > lol) & (x1 < hil), in2 = (x2 > lol) & (x2 < hil);
    double xn = in1 ? x1 : (in2 ? x2 : mid);
    conv = conv | (xn == xl) | (f == 0);
    x[l] = conv ? xl : xn;
    done[l] = conv ? 1.0 : 0.0;
    return (size_t)conv;
}

/* secular_terms for lane l alone (the same sums, in the same order) */
MCT_INLINE void lane_terms(size_t k, size_t L, size_t l, const double *restrict A,
                           const double *restrict w2, const double *restrict x, double *restrict ft,
                           double *restrict fd, double *restrict fb, double *restrict err) {
    double a = 0, b = 0, c = 0, e = 0, xl = x[l];
    for (size_t i = 0; i < k; i++) {
        double r = 1.0 / (A[i * L + l] - xl), t = w2[i] * r, tr = t * r;
        a += t;
        e += fabs(t);
        b += tr;
        c += r < 0 ? tr : 0.0;
    }
    ft[l] = a;
    fd[l] = b;
    fb[l] = c;
    err[l] = e;
}

/* The k - 1 interior roots s_j in (d_j, d_{j+1}) of f(s) = 1/rs + sum_i w_i^2 / (d_i^2 - s^2),
 * all at once: lane j holds root j, and every loop runs over the lanes, so that it
 * vectorizes (one division per term and lane; no branch in the loops over terms). The
 * method is LAPACK's (dlaed4/dlasd4) made branch-free: the sign of f at the midpoint of
 * (d_j^2, d_{j+1}^2) picks the origin o (the nearer pole), x = s^2 - d_o^2 is the unknown,
 * every denominator is A_i - x with A_i = (d_i - d_o)(d_i + d_o) (no cancellation at the
 * origin, at most a factor 2 at the other pole), the first guess solves the two-pole model
 * with the rest frozen at the midpoint, and each step solves Li's "middle way" model
 * (f and f' matched with one pole on each side) inside a bracket that shrinks with the sign
 * of f (bisection when the step leaves it). A lane stops where |f| <= eps * (its evaluation's
 * error bound), as dlasd4 does. Outputs as dlasd4's: lam, delta = d_i - s_j and plus =
 * d_i + s_j (rows j). Returns the number of lanes that did not converge in 60 steps, which
 * are marked by lam[j] = -1 (the caller solves those by dlasd4). */
MCT_INLINE size_t interior_roots(size_t k, double rs, rank1_ws *w) {
    const size_t L = k - 1;
    const double *restrict dl = w->dl, rinv = 1.0 / rs;
    double *restrict lane = w->lane, *restrict A = w->plus; /* A: k x L, overwritten below */
    double *restrict x = lane, *restrict lo = x + L, *restrict hi = lo + L, *restrict aj = hi + L;
    double *restrict aj1 = aj + L, *restrict ft = aj1 + L, *restrict fd = ft + L;
    double *restrict fb = fd + L, *restrict err = fb + L;
    double *restrict dor = err + L, *restrict done = dor + L, *restrict w2 = done + L;
    for (size_t i = 0; i < k; i++) w2[i] = w->wv[i] * w->wv[i];
    /* the midpoint, from origin j: x = (d_{j+1}^2 - d_j^2) / 2 */
    for (size_t l = 0; l < L; l++) {
        x[l] = 0.5 * (dl[l + 1] - dl[l]) * (dl[l + 1] + dl[l]);
        ft[l] = rinv;
    }
    for (size_t i = 0; i < k; i++) {
        const double di = dl[i], wi = w2[i];
        for (size_t l = 0; l < L; l++) ft[l] += wi / ((di - dl[l]) * (di + dl[l]) - x[l]);
    }
    /* origin, bracket, and the frozen two-pole model's root c x^2 - a x + b = 0, where c is f
     * at the midpoint without the two poles' terms */
    for (size_t l = 0; l < L; l++) {
        double gap2 = 2.0 * x[l], xm = x[l], wj = w2[l], wj1 = w2[l + 1];
        long org = ft[l] >= 0; /* the root is nearer d_j */
        double c = ft[l] + wj / xm - wj1 / (gap2 - xm);
        dor[l] = org ? dl[l] : dl[l + 1];
        aj[l] = org ? 0.0 : -gap2;
        aj1[l] = org ? gap2 : 0.0;
        lo[l] = org ? 0.0 : xm - gap2;
        hi[l] = org ? xm : 0.0;
        double a = c * (aj[l] + aj1[l]) + wj + wj1, b = wj * aj1[l] + wj1 * aj[l];
        double disc = a * a - 4.0 * b * c;
        disc = disc > 0 ? disc : 0.0;
        double q = 0.5 * (a + copysign(sqrt(disc), a));
        double r1 = q / c, r2 = b / q, mid = 0.5 * (lo[l] + hi[l]);
        long in1 = (r1 > lo[l]) & (r1 < hi[l]), in2 = (r2 > lo[l]) & (r2 < hi[l]);
        x[l] = in1 ? r1 : (in2 ? r2 : mid);
        done[l] = 0.0;
    }
    for (size_t i = 0; i < k; i++)
        for (size_t l = 0; l < L; l++) A[i * L + l] = (dl[i] - dor[l]) * (dl[i] + dor[l]);
    /* every lane at once while many are left; the last few (at most a quarter: usually one or
     * two, for a step or two) each alone, the terms of that lane only. A lane's arithmetic is
     * the same either way: secular.c is compiled without contracting products and sums into
     * FMAs (CMakeLists.txt), which the vectorized and the scalar code would do differently. */
    size_t left = L;
    for (int it = 0; it < 60 && left > 0; it++) {
        if (4 * left > L) {
            secular_terms(k, L, A, w2, x, ft, fd, fb, err);
            left = 0;
            MCT_IVDEP
            for (size_t l = 0; l < L; l++)
                left += 1 - lane_step(l, rinv, ft, fd, fb, err, aj, aj1, x, lo, hi, done);
        } else {
            left = 0;
            for (size_t l = 0; l < L; l++)
                if (done[l] == 0.0) {
                    lane_terms(k, L, l, A, w2, x, ft, fd, fb, err);
                    left += 1 - lane_step(l, rinv, ft, fd, fb, err, aj, aj1, x, lo, hi, done);
                }
        }
    }
    /* s_j = d_o + t, t = x / (d_o + sqrt(d_o^2 + x)); delta_i = (d_i - d_o) - t, plus_i =
     * (d_i + d_o) + t (A is plus's storage: it is not read after this) */
    for (size_t l = 0; l < L; l++) {
        double o = dor[l], t = x[l] / (o + sqrt(o * o + x[l]));
        double *restrict dj = w->delta + l * k, *restrict pj = w->plus + l * k;
        for (size_t i = 0; i < k; i++) {
            dj[i] = (dl[i] - o) - t;
            pj[i] = (dl[i] + o) + t;
        }
        w->lam[l] = done[l] != 0.0 ? o + t : -1.0;
    }
    return left;
}

/* The k >= 2 roots of the secular equation 1 + rs sum_i w_i^2 / (d_i^2 - s^2) = 0 (|w| = 1)
 * into lam, with d_i - s_j and d_i + s_j (delta, plus); 0, or j + 1 where dlasd4 failed.
 * The interior roots all at once (interior_roots), the largest by dlasd4 or, relative, by
 * largest_root; reference: every root by dlasd4 (the path before interior_roots, kept to
 * compare against in tests and benchmarks). */
MCT_INLINE int secular_roots(size_t k, double rs, int relative, int reference, rank1_ws *w) {
    int ik = (int)k;
    size_t left = reference ? k - 1 : interior_roots(k, rs, w);
    for (size_t j = reference || left ? 0 : k - 1; j < k; j++) {
        int jj = (int)j + 1, info = 0;
        if (j < k - 1 && !reference && w->lam[j] >= 0) continue;
        if (relative && j == k - 1) {
            largest_root(k, rs, w);
            continue;
        }
        dlasd4_(&ik, &jj, w->dl, w->wv, w->delta + j * k, &rs, &w->lam[j], w->plus + j * k, &info);
        if (info != 0) return (int)j + 1;
    }
    return 0;
}

/* The vectors from the roots (dlasd8): zh_i^2 = prod_j (d_i^2 - s_j^2) / prod_{j != i}
 * (d_i^2 - d_j^2), every difference in factored form, then v_j(i) = zh_i / ((d_i - s_j)
 * (d_i + s_j)), normalized, into the rows of x (columns nd), and each z-row entry into last. */
MCT_INLINE void secular_vectors(size_t n, size_t k, rank1_ws *w) {
    const double *dl = w->dl;
    double *zh = w->zh;
    /* branch-free inner loops over i (they vectorize): the j = i factor's
     * denominator is made 1 afterwards by dividing it back out */
    for (size_t i = 0; i < k; i++) zh[i] = 1.0;
    for (size_t j = 0; j < k; j++) {
        const double *dj = w->delta + j * k, *pj2 = w->plus + j * k;
        double dd = dl[j];
        for (size_t i = 0; i < k; i++) {
            double den = (dl[i] - dd) * (dl[i] + dd);
            zh[i] *= dj[i] * pj2[i] / (i == j ? 1.0 : den);
        }
    }
    for (size_t i = 0; i < k; i++) zh[i] = copysign(sqrt(fabs(zh[i])), w->wv[i]);
    /* built in delta's place (column j of delta is no longer needed once column j of v is
     * made) */
    for (size_t j = 0; j < k; j++) {
        double *restrict vj = w->delta + j * k, nrm = 0;
        const double *restrict pj2 = w->plus + j * k;
        for (size_t i = 0; i < k; i++) vj[i] = zh[i] / (vj[i] * pj2[i]); /* vectorizes */
        for (size_t i = 0; i < k; i++) nrm += vj[i] * vj[i];             /* in the order of i */
        nrm = 1.0 / sqrt(nrm);
        double *restrict xj = w->x + j * n;
        if (k == n) /* nothing deflated: nd is the identity */
            for (size_t i = 0; i < k; i++) xj[i] = vj[i] * nrm;
        else
            for (size_t i = 0; i < k; i++) xj[w->nd[i]] = vj[i] * nrm;
        w->last[j] = -nrm; /* z-row of [diag(d); zh^T] v_j: zh^T v_j = -nrm (secular equation) */
    }
}

void mct_secular_undeflate(size_t n, size_t k, const unsigned char *defl, const double *dw,
                           const double *rot, size_t nrot, double *lam, double *x, double *last) {
    for (size_t j = 0, c = k; j < n; j++)
        if (defl[j]) {
            lam[c] = dw[j];
            if (x) x[c * n + j] = 1.0;
            if (last) last[c] = 0.0;
            c++;
        }
    for (size_t e = nrot; x && e-- > 0;) { /* the rotations undone, last first */
        const double *rt = rot + 4 * e;
        size_t p = (size_t)rt[0], qq = (size_t)rt[1];
        double c = rt[2], s = rt[3];
        for (size_t col = 0; col < n; col++) {
            double xa = x[col * n + p], ya = x[col * n + qq];
            x[col * n + p] = c * xa - s * ya;
            x[col * n + qq] = s * xa + c * ya;
        }
    }
}

static void undeflate(size_t n, size_t k, size_t nrot, rank1_ws *w) {
    mct_secular_undeflate(n, k, w->defl, w->dw, w->rot, nrot, w->lam, w->x, w->last);
}

/* sigma descending and v (rows when transposed, else columns) in the input's order; u, when
 * not NULL, the left vectors of [diag(d); z^T]: A v_c = s_c u_c, its diagonal rows d_j v_c[j]
 * (no cancellation) and its z row from the secular equation, then normalized. */
MCT_INLINE void write_vectors(size_t n, const rank1_ws *w, double *sigma, double *v, int transposed,
                              double *u) {
    const double *x = w->x;
    const size_t *perm = w->perm, *order = w->order;
    for (size_t c = 0; c < n; c++) sigma[c] = w->lam[order[c]];
    int ident = 1; /* perm is the identity where d came ascending (the downdate route's) */
    for (size_t j = 0; j < n; j++) ident &= perm[j] == j;
    if (transposed) {
        for (size_t c = 0; c < n; c++) {
            const double *xc = x + order[c] * n;
            double *vc = v + c * n;
            if (ident)
                memcpy(vc, xc, n * sizeof(double));
            else
                for (size_t j = 0; j < n; j++) vc[perm[j]] = xc[j];
        }
    } else {
        for (size_t j = 0; j < n; j++)
            for (size_t c = 0; c < n; c++) v[perm[j] * n + c] = x[order[c] * n + j];
    }
    if (!u) return;
    for (size_t c = 0; c < n; c++) {
        const double *xc = x + order[c] * n;
        double *uc = u + c * (n + 1), nrm = 0;
        for (size_t j = 0; j < n; j++) {
            double e = w->dw[j] * xc[j];
            uc[perm[j]] = e;
            nrm += e * e;
        }
        uc[n] = w->last[order[c]];
        nrm += uc[n] * uc[n];
        nrm = nrm > 0 ? 1.0 / sqrt(nrm) : 0.0;
        for (size_t j = 0; j <= n; j++) uc[j] *= nrm;
    }
}

MCT_CLONES MCT_NO_TRAPPING_MATH
int mct_rank1_svd_ex(size_t n, const double *d, const double *z, double rho, int relative,
                     double *sigma, double *v, int transposed, double *u, double *work,
                     size_t *iwork) {
    if (n == 0) return 0;
    int e2 = scaled_input(n, &d, &z, work + carved(n));
    rank1_ws w = rank1_carve(n, work, iwork);
    size_t nrot;
    double nw2;
    size_t k = deflate(n, d, z, relative & 1, &w, &nrot, &nw2);
    memset(w.x, 0, n * n * sizeof(double));
    double rs = mct_secular_weight(rho, nw2, relative & 1, k, w.dl);
    if (k == 1) {
        w.lam[0] = sqrt(w.dl[0] * w.dl[0] + rs);
        w.x[0 * n + w.nd[0]] = 1.0;
        w.last[0] = copysign(sqrt(rs), w.wv[0]); /* [diag(d); z^T] e = [d e; z] */
    } else if (k >= 2) {
        double nw = sqrt(nw2);
        for (size_t i = 0; i < k; i++) w.wv[i] /= nw;
        int info = secular_roots(k, rs, relative & 1, relative & MCT_RANK1_REFERENCE, &w);
        if (info != 0) return info;
        secular_vectors(n, k, &w);
    }
    undeflate(n, k, nrot, &w);
    mct_value_order(n, w.lam, w.order);
    write_vectors(n, &w, sigma, v, transposed, u);
    if (e2 != 0)
        for (size_t c = 0; c < n; c++) sigma[c] = ldexp(sigma[c], -e2);
    return 0;
}

int mct_rank1_svd(size_t n, const double *d, const double *z, double *sigma, double *v,
                  int transposed, double *work, size_t *iwork) {
    return mct_rank1_svd_ex(n, d, z, 1.0, 0, sigma, v, transposed, NULL, work, iwork);
}
