/* small_eigen.c - eigenvalues and eigenvectors of a small dense symmetric matrix, as the
 * recognizer's fast routes need them for every candidate's M x M and N x N Gram matrices
 * (recognize_fast.c, gram_factor): Householder tridiagonalization and the implicit QL
 * iteration with Wilkinson shifts (EISPACK's tred2 and tql2, Martin, Reinsch and Wilkinson;
 * in the form of JAMA's EigenvalueDecomposition), both backward stable like LAPACK's dsyevd.
 * For n of 3 to 20 this runs 2 to 3 times faster than LAPACKE_dsyevd (measured against it on
 * machine A, 2026-12-17: n = 10 in 7.7 against 18.3 us, n = 3 in 0.8 against 2.3 us; with
 * pythag for hypot, 2026-12-18: n = 10 in 6.1-9.0 against 8.6-12.5 us before), whose
 * cost at such sizes is mostly its own overhead (workspace queries, allocation, blocked
 * drivers for tiny blocks). tests/c/test_recognize.c checks the fast routes that use it
 * against the literal path; tests/c/test_secular.c checks it against dsyevd directly. */
#include "recognize_internal.h"

#include <float.h>
#include <math.h>

#define V(i, j) a[(i) * n + (j)]

/* sqrt(a^2 + b^2) without overflow or harmful underflow, as LAPACK's dlapy2 (to about 1.5 ulp;
 * libm's hypot rounds correctly and costs twice the latency, which the QL sweep's chain of
 * rotations waits on). The sum of squares directly where the larger magnitude lies within
 * 2^-500 .. 2^500, scaled by it elsewhere. */
static inline double pythag(double a, double b) {
    double x = fabs(a), y = fabs(b), w = x > y ? x : y, z = x > y ? y : x;
    if (w > 0x1p-500 && w < 0x1p500) return sqrt(a * a + b * b);
    if (!(w > 0) || !(w <= DBL_MAX)) return w + z; /* zero, infinity or NaN */
    double q = z / w;
    return w * sqrt(1.0 + q * q);
}


static int small_syev(double *restrict a, size_t n, double *restrict w, double *restrict e) {
    if (n == 0) return 0;
    /* tred2: Householder reduction to tridiagonal form (w: diagonal, e: off-diagonal), the
     * transformations accumulated in V = a (V(i, j): component i of vector j) */
    for (size_t j = 0; j < n; j++) w[j] = V(n - 1, j);
    for (size_t i = n - 1; i > 0; i--) {
        double scale = 0.0, h = 0.0;
        for (size_t k = 0; k < i; k++) scale += fabs(w[k]);
        if (scale == 0.0) {
            e[i] = w[i - 1];
            for (size_t j = 0; j < i; j++) {
                w[j] = V(i - 1, j);
                V(i, j) = 0.0;
                V(j, i) = 0.0;
            }
        } else {
            for (size_t k = 0; k < i; k++) {
                w[k] /= scale;
                h += w[k] * w[k];
            }
            double f = w[i - 1], g = sqrt(h);
            if (f > 0) g = -g;
            e[i] = scale * g;
            h -= f * g;
            w[i - 1] = f - g;
            for (size_t j = 0; j < i; j++) e[j] = 0.0;
            for (size_t j = 0; j < i; j++) {
                f = w[j];
                V(j, i) = f;
                g = e[j] + V(j, j) * f;
                for (size_t k = j + 1; k <= i - 1; k++) {
                    g += V(k, j) * w[k];
                    e[k] += V(k, j) * f;
                }
                e[j] = g;
            }
            f = 0.0;
            for (size_t j = 0; j < i; j++) {
                e[j] /= h;
                f += e[j] * w[j];
            }
            double hh = f / (h + h);
            for (size_t j = 0; j < i; j++) e[j] -= hh * w[j];
            for (size_t j = 0; j < i; j++) {
                f = w[j];
                g = e[j];
                for (size_t k = j; k <= i - 1; k++) V(k, j) -= (f * e[k] + g * w[k]);
                w[j] = V(i - 1, j);
                V(i, j) = 0.0;
            }
        }
        w[i] = h;
    }
    for (size_t i = 0; i < n - 1; i++) {
        V(n - 1, i) = V(i, i);
        V(i, i) = 1.0;
        double h = w[i + 1];
        if (h != 0.0) {
            for (size_t k = 0; k <= i; k++) w[k] = V(k, i + 1) / h;
            for (size_t j = 0; j <= i; j++) {
                double g = 0.0;
                for (size_t k = 0; k <= i; k++) g += V(k, i + 1) * V(k, j);
                for (size_t k = 0; k <= i; k++) V(k, j) -= g * w[k];
            }
        }
        for (size_t k = 0; k <= i; k++) V(k, i + 1) = 0.0;
    }
    for (size_t j = 0; j < n; j++) {
        w[j] = V(n - 1, j);
        V(n - 1, j) = 0.0;
    }
    V(n - 1, n - 1) = 1.0;
    e[0] = 0.0;
    /* from here on the vectors are the rows: R(j, k) = component k of vector j */
    for (size_t i = 0; i < n; i++)
        for (size_t j = i + 1; j < n; j++) {
            double t = V(i, j);
            V(i, j) = V(j, i);
            V(j, i) = t;
        }
    /* tql2: implicit QL with Wilkinson shifts on the tridiagonal matrix */
    for (size_t i = 1; i < n; i++) e[i - 1] = e[i];
    e[n - 1] = 0.0;
    double f = 0.0, tst1 = 0.0, eps = DBL_EPSILON;
    for (size_t l = 0; l < n; l++) {
        tst1 = fmax(tst1, fabs(w[l]) + fabs(e[l]));
        /* e[n - 1] = 0 stops the search (were a NaN to arise, it would have run past the end) */
        size_t m = l;
        while (m < n - 1 && !(fabs(e[m]) <= eps * tst1)) m++;
        if (m > l) {
            int iter = 0;
            do {
                if (++iter > 30 * (int)n) return -1;
                double g = w[l], p = (w[l + 1] - g) / (2.0 * e[l]), r = pythag(p, 1.0);
                if (p < 0) r = -r;
                w[l] = e[l] / (p + r);
                w[l + 1] = e[l] * (p + r);
                double dl1 = w[l + 1], h = g - w[l];
                for (size_t i = l + 2; i < n; i++) w[i] -= h;
                f += h;
                p = w[m];
                double c = 1.0, c2 = 1.0, c3 = 1.0, el1 = e[l + 1], s = 0.0, s2 = 0.0;
                for (size_t ii = m; ii-- > l;) {
                    size_t i = ii;
                    c3 = c2;
                    c2 = c;
                    s2 = s;
                    g = c * e[i];
                    h = c * p;
                    r = pythag(p, e[i]);
                    e[i + 1] = s * r;
                    s = e[i] / r;
                    c = p / r;
                    p = c * w[i] - s * g;
                    w[i + 1] = h + s * (c * g + s * w[i]);
                    double *restrict ri = a + i * n, *restrict ri1 = ri + n;
                    for (size_t k = 0; k < n; k++) {
                        double hk = ri1[k];
                        ri1[k] = s * ri[k] + c * hk;
                        ri[k] = c * ri[k] - s * hk;
                    }
                }
                p = -s * s2 * c3 * el1 * e[l] / dl1;
                e[l] = s * p;
                w[l] = c * p;
            } while (fabs(e[l]) > eps * tst1);
        }
        w[l] = w[l] + f;
        e[l] = 0.0;
    }
    /* ascending order (selection sort), vectors as rows */
    for (size_t i = 0; i + 1 < n; i++) {
        size_t k = i;
        double p = w[i];
        for (size_t j = i + 1; j < n; j++)
            if (w[j] < p) {
                k = j;
                p = w[j];
            }
        if (k != i) {
            w[k] = w[i];
            w[i] = p;
            for (size_t j = 0; j < n; j++) {
                double t = V(i, j);
                V(i, j) = V(k, j);
                V(k, j) = t;
            }
        }
    }
    return 0;
}

/* Where the largest |a_ij| lies outside 2^-500 .. 2^500, a is first scaled by the power of two
 * that brings it to [1, 2) (mct_pow2_exponent; exact, but for entries that become subnormal
 * or zero, negligible against the largest): far from 1 the Householder and QL steps' products
 * of two entries would under- or overflow. The values scale back and the vectors are the
 * same. (LAPACK's dsyev scales too, to the edge of its safe range.) */
int mct_small_syev(double *restrict a, size_t n, double *restrict w, double *restrict e) {
    double big = 0;
    if (mct_max_finite(a, n * n, &big) != n * n) return -1;
    int s = mct_pow2_exponent(big, 500);
    for (size_t i = 0; s != 0 && i < n * n; i++) a[i] = ldexp(a[i], s);
    int info = small_syev(a, n, w, e);
    /* entries spanning more than about 2^1000 can still overflow a QL shift (dsyevd copes) */
    for (size_t i = 0; i < n && info == 0; i++) info = isfinite(w[i]) ? 0 : -1;
    for (size_t i = 0; i < n * n && info == 0; i++) info = isfinite(a[i]) ? 0 : -1;
    if (s != 0)
        for (size_t i = 0; i < n; i++) w[i] = ldexp(w[i], -s);
    return info;
}

#undef V
