/* bench_util.h - what the C benchmarks share (header-only): a monotonic clock, a seeded
 * xorshift generator, the recognizer's synthetic database, the inverted downdate of its
 * downdate route, the largest relative difference, the command line's one number, and a
 * context on the default device. tests/c/test_recognize_large.c includes it too: the database
 * and downdates it checks are the ones the benchmarks time (and tests/c/testutil.h, the check
 * harness with its global counters, is no benchmark's). */
#ifndef MCT_BENCH_UTIL_H
#define MCT_BENCH_UTIL_H

#include "internal.h" /* mct_rank1_svd_ex */
#include "mocaptensor.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* xorshift64 (13, 7, 17): the next value of *s, uniform in [-0.5, 0.5) */
static double xorshift(uint64_t *s) {
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return (double)(*s >> 11) / 9007199254740992.0 - 0.5;
}

/* m n + extra rows of t samples: row i n + j (i < m) person i doing action j, smooth per-person
 * and per-action signals plus noise (like benchmarks/peers.py); the last `extra` rows are
 * queries of a new person (i = m) doing actions 0, 1, ... (mod n). Drawn from *s; free() it. */
static double *bench_database(uint64_t *s, size_t m, size_t n, size_t t, size_t extra) {
    double *d = malloc((m * n + extra) * t * sizeof(double));
    double *pa = malloc((m + 1) * 3 * sizeof(double)), *aa = malloc(n * 3 * sizeof(double));
    for (size_t k = 0; k < (m + 1) * 3; k++) pa[k] = xorshift(s);
    for (size_t k = 0; k < n * 3; k++) aa[k] = xorshift(s);
    for (size_t cell = 0; cell < m * n + extra; cell++) {
        size_t i = cell < m * n ? cell / n : m, j = cell < m * n ? cell % n : (cell - m * n) % n;
        for (size_t k = 0; k < t; k++) {
            double x = 6.283185307179586 * (double)k / (double)t;
            d[cell * t + k] = (1 + 0.3 * pa[i * 3]) * sin((double)(j + 1) * x + aa[j * 3]) +
                              0.3 * sin(2 * x + pa[i * 3 + 1]) + 0.2 * aa[j * 3 + 1] +
                              0.05 * xorshift(s);
        }
    }
    free(pa);
    free(aa);
    return d;
}

/* An inverted downdate as the recognizer's downdate route solves it (mct_rank1_svd_ex, relative
 * mode): n poles d and weights z, filled by the caller; roots sig (descending) and their vectors
 * v (rows, n x n); the same ascending in s and va. */
typedef struct {
    size_t n;
    double *d, *z, *sig, *v, *s, *va;
} bench_downdate;

static bench_downdate bench_downdate_create(size_t n) {
    size_t b = n * sizeof(double);
    bench_downdate p = {.n = n, .d = malloc(b), .z = malloc(b), .sig = malloc(b), .s = malloc(b)};
    p.v = malloc(n * b), p.va = malloc(n * b);
    return p;
}

/* roots and vectors of p's downdate with rho (INFINITY: no appended row); mct_rank1_svd_ex's
 * code (0: solved) */
static int bench_downdate_solve(bench_downdate *p, double rho) {
    size_t n = p->n;
    double *work = malloc(mct_rank1_svd_work(n) * sizeof(double));
    size_t *iwork = malloc(3 * n * sizeof(size_t));
    int rc = mct_rank1_svd_ex(n, p->d, p->z, rho, 1, p->sig, p->v, 1, NULL, work, iwork);
    for (size_t c = 0; c < n; c++) { /* ascending roots, their vectors as rows */
        p->s[c] = p->sig[n - 1 - c];
        memcpy(p->va + c * n, p->v + (n - 1 - c) * n, n * sizeof(double));
    }
    free(work);
    free(iwork);
    return rc;
}

static void bench_downdate_destroy(bench_downdate *p) {
    free(p->d);
    free(p->z);
    free(p->sig);
    free(p->v);
    free(p->s);
    free(p->va);
}

/* max_k |a_k - ref_k| / |ref_k| over n entries (NaN if any is) */
static double bench_max_rel(const double *a, const double *ref, size_t n) {
    double mx = 0;
    for (size_t k = 0; k < n; k++) {
        double x = fabs(a[k] - ref[k]) / fabs(ref[k]);
        if (x > mx || x != x) mx = x;
    }
    return mx;
}

/* arg as a whole number in lo..hi into *out; 0 when it is not one */
static int parse_count(const char *arg, long lo, long hi, long *out) {
    char *end;
    long v = strtol(arg, &end, 10);
    if (*end || end == arg || v < lo || v > hi) return 0;
    *out = v;
    return 1;
}

/* A context on the default device (MCT_DEVICE), or exit(1) with the reason. */
static mct_context *bench_context(void) {
    mct_context *ctx = NULL;
    char detail[1024];
    if (mct_context_create(NULL, &ctx, detail, sizeof detail) != MCT_OK) {
        fprintf(stderr, "no context: %s\n", detail);
        exit(1);
    }
    return ctx;
}

#endif
