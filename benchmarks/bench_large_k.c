/* bench_large_k.c - one query at large K = M*N (issue 12, goal 4): the fast path's time per
 * query and its phases, and, with `svd`, the svd path on the same query (the accuracy
 * reference): max relative difference of the scores and the argmin, and the time ratio.
 *
 * Usage: bench_large_k M N [T] [svd|cauchy]   (T default 1200)
 *   svd     then the svd path on the same query (slow: O(K^4) LAPACK work per query)
 *   cauchy  the fast path twice, its downdate route's mode-3 product by one dgemm per candidate
 *           (MCT_CAUCHY_MIN = 10^6) and by the multipole method (MCT_CAUCHY_MIN = 0,
 *           lib/recognize_cauchy.c; where recognize_batch.c calls it), in the same run: times,
 *           phases, ratio, and their max relative score difference
 *        bench_large_k product n L      the mode-3 product alone (lib/recognize_cauchy.c):
 *                                       L x n times the vectors of an inverted downdate with n
 *                                       poles over 3 decades, multipole against one dgemm
 * Example: bench_large_k 100 10 1200 cauchy   (K = 1000, the goal's size)
 */
#define _POSIX_C_SOURCE 200809L /* setenv, clock_gettime */
#include "bench_util.h"
#include "recognize_internal.h"

#include <math.h>
#include <string.h>

#include <cblas.h>

static uint64_t g_s = 0x12345678abcdefull;
static double urand(void) { return xorshift(&g_s); }

/* one query on path p: its scores into e, argmin into b, the query's seconds returned */
static double run(mct_context *ctx, const double *d, size_t m, size_t n, size_t t, mct_path p,
                  double *e, size_t b[2], double ph[4], double *create) {
    mct_recognizer_options o = mct_recognizer_options_default();
    o.path = p;
    mct_recognizer *r = NULL;
    double t0 = now();
    if (mct_recognizer_create(ctx, d, m, n, t, &o, &r) != MCT_OK) {
        fprintf(stderr, "create: %s\n", mct_context_last_error(ctx));
        exit(1);
    }
    double t1 = now();
    if (mct_recognize(r, d + m * n * t, 1, e, b) != MCT_OK) {
        fprintf(stderr, "recognize: %s\n", mct_context_last_error(ctx));
        exit(1);
    }
    double t2 = now();
    mct_recognizer_timings(r, ph);
    mct_recognizer_destroy(r);
    *create = t1 - t0;
    return t2 - t1;
}

/* the product alone (transposed, as the route runs it: Z^T = V A^T with A^T n x L): multipole
 * vs one dgemm, best of 3 each, and their max difference */
static int product_bench(size_t n, size_t L) {
    bench_downdate p = bench_downdate_create(n);
    double *a = malloc(L * n * sizeof(double)), *zf = malloc(L * n * sizeof(double));
    double *zd = malloc(L * n * sizeof(double));
    for (size_t i = 0; i < n; i++) {
        p.d[i] = pow(10.0, 3.0 * (double)i / (double)(n - 1)) * (1 + 0.1 / (double)n * urand());
        p.z[i] = urand() + 0.6;
    }
    for (size_t e = 0; e < L * n; e++) a[e] = urand();
    if (bench_downdate_solve(&p, INFINITY) != 0) return 1;
    double tf = 1e30, td = 1e30;
    int how = -1;
    for (int rep = 0; rep < 3; rep++) {
        double t0 = now();
        how = mct_cauchy_product(L, n, n - 1, a, L, p.d, p.s, p.va, n, p.v, p.sig[0], zf, L);
        double t1 = now();
        cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)n - 1, (int)L, (int)n, 1.0,
                    p.va, (int)n, a, (int)L, 0.0, zd, (int)L);
        double t2 = now();
        if (t1 - t0 < tf) tf = t1 - t0;
        if (t2 - t1 < td) td = t2 - t1;
    }
    double mx = 0, mz = 0;
    for (size_t e2 = 0; e2 < (n - 1) * L; e2++) {
        double e = fabs(zf[e2] - zd[e2]);
        if (e > mx || e != e) mx = e;
        if (fabs(zd[e2]) > mz) mz = fabs(zd[e2]);
    }
    printf("product L=%zu n=%zu: %s %.2f ms, dgemm %.2f ms, ratio multipole/dgemm %.3f; "
           "max |diff| %.2e of max |Z| %.2e\n",
           L, n, how == 1 ? "multipole" : "FELL BACK to dgemm", tf * 1e3, td * 1e3, tf / td, mx,
           mz);
    bench_downdate_destroy(&p);
    free(a), free(zf), free(zd);
    return 0;
}

int main(int argc, char **argv) {
    long m, n, t = 1200;
    if (argc == 4 && !strcmp(argv[1], "product")) {
        if (!parse_count(argv[2], 2, 100000, &n) || !parse_count(argv[3], 1, 100000, &m)) {
            fprintf(stderr, "usage: %s product n L\n", argv[0]);
            return 2;
        }
        return product_bench((size_t)n, (size_t)m);
    }
    int svd = argc > 1 && !strcmp(argv[argc - 1], "svd");
    int cau = argc > 1 && !strcmp(argv[argc - 1], "cauchy");
    int na = argc - svd - cau;
    if (na < 3 || na > 4 || !parse_count(argv[1], 2, 1000, &m) ||
        !parse_count(argv[2], 2, 1000, &n) || (na == 4 && !parse_count(argv[3], 2, 1000000, &t))) {
        fprintf(stderr, "usage: %s M N [T] [svd|cauchy]\n       %s product n L\n", argv[0],
                argv[0]);
        return 2;
    }
    mct_context *ctx = bench_context();
    size_t M = (size_t)m, N = (size_t)n, T = (size_t)t, K = M * N;
    double *d = bench_database(&g_s, M, N, T, 1), *e0 = malloc(K * sizeof(double)),
           *e1 = malloc(K * sizeof(double));
    double ph[4], cr;
    size_t b0[2], b1[2];
    const char *mins = getenv("MCT_CAUCHY_MIN");
    if (cau) setenv("MCT_CAUCHY_MIN", "1000000", 1);
    size_t used0 = mct_cauchy_products_done();
    double tf = run(ctx, d, M, N, T, MCT_PATH_FAST, e0, b0, ph, &cr);
    printf("M=%zu N=%zu K=%zu T=%zu fast (MCT_CAUCHY_MIN=%s): %.1f ms per query "
           "[pass %.1f, updates %.1f, products %.1f, compare %.1f ms], create %.2f s; "
           "%zu multipole products\n",
           M, N, K, T,
           cau    ? "1000000"
           : mins ? mins
                  : "default",
           tf * 1e3, ph[0] * 1e3, ph[1] * 1e3, ph[2] * 1e3, ph[3] * 1e3, cr,
           mct_cauchy_products_done() - used0);
    if (cau) {
        setenv("MCT_CAUCHY_MIN", "0", 1);
        used0 = mct_cauchy_products_done();
        double tc = run(ctx, d, M, N, T, MCT_PATH_FAST, e1, b1, ph, &cr);
        double mx = bench_max_rel(e1, e0, K);
        printf("M=%zu N=%zu K=%zu T=%zu fast (MCT_CAUCHY_MIN=0): %.1f ms per query "
               "[pass %.1f, updates %.1f, products %.1f, compare %.1f ms]; %zu multipole "
               "products; multipole/dgemm %.3f; max rel diff of E %.3g; argmin (%zu, %zu) "
               "(%zu, %zu) %s\n",
               M, N, K, T, tc * 1e3, ph[0] * 1e3, ph[1] * 1e3, ph[2] * 1e3, ph[3] * 1e3,
               mct_cauchy_products_done() - used0, tc / tf, mx, b1[0], b1[1], b0[0], b0[1],
               b0[0] == b1[0] && b0[1] == b1[1] ? "equal" : "DIFFERS");
    }
    if (svd) {
        double ts = run(ctx, d, M, N, T, MCT_PATH_SVD, e1, b1, ph, &cr);
        double mx = bench_max_rel(e0, e1, K);
        printf("svd path: %.1f ms per query; fast/svd %.3f; max rel diff of E over %zu cells "
               "%.3g; argmin fast (%zu, %zu) svd (%zu, %zu) %s\n",
               ts * 1e3, tf / ts, K, mx, b0[0], b0[1], b1[0], b1[1],
               b0[0] == b1[0] && b0[1] == b1[1] ? "equal" : "DIFFERS");
    }
    free(d);
    free(e0);
    free(e1);
    mct_context_destroy(ctx);
    return 0;
}
