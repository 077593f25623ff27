/* bench_recognize.c - the fast recognizer: time per query, batches, phases, growth in M*N.
 *
 * Usage: bench_recognize [max_K] [agree], or bench_recognize batch (the batch of 2000 at
 * M=10 N=3 T=18000 alone, with the secular solves against dlasd4). The peers (TensorLy,
 * NumPy) run in benchmarks/bench_recognizer.py, which calls this library through Python in the
 * same run; this program gives the C-level breakdown and the cost model:
 *   t(query) ~ a T K  (the pass over D)  +  b K^3  (K candidates' secular-equation SVD
 *              updates, O(K^2) each)  +  c K^4  (K candidates' core products, O(K^3) each)
 * with K = M*N, fitted by least squares on the measured points. The svd path (three
 * LAPACK SVDs per candidate, O(K^3) each on the host) runs beside it at two sizes.
 */
#define _POSIX_C_SOURCE 200809L
#include "bench_util.h"
#include "recognize_internal.h" /* mct_rank1_svd_ex and its reference flag */

#include <cblas.h>
#include <lapacke.h>
#include <math.h>
#include <string.h>
#include <unistd.h>

static uint64_t g_s = 0x12345678abcdefull;
static double urand(void) { return xorshift(&g_s); }

static double g_create;  /* seconds of the last mct_recognizer_create */
static size_t g_rank[3]; /* its core's shape (r1, r2, r3), for the flop counts */

/* fast vs svd path on every cell of one query of a new person, at a size the literal path
 * cannot reach (the tests check fast and svd against literal where it can) */
static void agreement(mct_context *ctx, size_t m, size_t n, size_t t) {
    size_t K = m * n;
    double *d = bench_database(&g_s, m, n, t, 1), *e[2], tq[2];
    size_t b[2][2];
    for (int p = 0; p < 2; p++) {
        mct_recognizer_options o = mct_recognizer_options_default();
        o.path = p ? MCT_PATH_SVD : MCT_PATH_FAST;
        mct_recognizer *r = NULL;
        e[p] = malloc(K * sizeof(double));
        double t0 = now();
        if (mct_recognizer_create(ctx, d, m, n, t, &o, &r) != MCT_OK ||
            mct_recognize(r, d + K * t, 1, e[p], b[p]) != MCT_OK) {
            fprintf(stderr, "agreement: %s\n", mct_context_last_error(ctx));
            exit(1);
        }
        tq[p] = now() - t0;
        mct_recognizer_destroy(r);
    }
    double mx = bench_max_rel(e[0], e[1], K);
    printf("agreement M=%zu N=%zu T=%zu: fast vs svd path max rel diff of E over %zu cells "
           "%.3g, argmin %s (%zu, %zu); build + query fast %.1f s, svd %.1f s\n",
           m, n, t, K, mx, b[0][0] == b[1][0] && b[0][1] == b[1][1] ? "equal" : "DIFFERS", b[0][0],
           b[0][1], tq[0], tq[1]);
    free(e[0]);
    free(e[1]);
    free(d);
}

static double per_query(mct_context *ctx, size_t m, size_t n, size_t t, size_t q, int reps,
                        mct_path path, double phases[4]) {
    double *d = bench_database(&g_s, m, n, t, q);
    mct_recognizer *r = NULL;
    mct_recognizer_options o = mct_recognizer_options_default();
    o.path = path;
    double tc = now();
    if (mct_recognizer_create(ctx, d, m, n, t, &o, &r) != MCT_OK) {
        fprintf(stderr, "create: %s\n", mct_context_last_error(ctx));
        exit(1);
    }
    g_create = now() - tc;
    mct_recognizer_ranks(r, g_rank);
    double *e = malloc(q * m * n * sizeof(double)), best = 1e30, before[4], after[4];
    if (m * n <= 300) mct_recognize(r, d + m * n * t, q, e, NULL); /* warm-up: kernel builds */
    mct_recognizer_timings(r, before);
    for (int k = 0; k < reps; k++) {
        double t0 = now();
        if (mct_recognize(r, d + m * n * t, q, e, NULL) != MCT_OK) {
            fprintf(stderr, "recognize: %s\n", mct_context_last_error(ctx));
            exit(1);
        }
        double dt = now() - t0;
        if (dt < best) best = dt;
    }
    mct_recognizer_timings(r, after);
    for (int p = 0; p < 4; p++) phases[p] = (after[p] - before[p]) / reps;
    mct_recognizer_destroy(r);
    free(d);
    free(e);
    return best / (double)q;
}

/* OpenBLAS dgemm 2000^3 on every online core: the machine's peak, measured in the run */
static double dgemm_peak(void) {
    size_t m = 2000;
    double *a = malloc(m * m * sizeof(double)), *c = malloc(m * m * sizeof(double)), best = 1e30;
    for (size_t k = 0; k < m * m; k++) a[k] = urand();
    int saved = openblas_get_num_threads();
    openblas_set_num_threads((int)sysconf(_SC_NPROCESSORS_ONLN));
    for (int rep = 0; rep < 3; rep++) {
        double t0 = now();
        cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)m, (int)m, (int)m, 1.0, a,
                    (int)m, a, (int)m, 0.0, c, (int)m);
        double dt = now() - t0;
        if (dt < best) best = dt;
    }
    openblas_set_num_threads(saved);
    free(a);
    free(c);
    return 2.0 * (double)m * m * m / best;
}

/* The secular solves of one candidate of the downdate route at M=10 N=3 (n = R = 31, the
 * inverted downdate: relative, rho = inf, values over 3 decades): the vectorized interior
 * roots (secular.c) against LAPACK's dlasd4 one root at a time, microseconds per problem,
 * best of 20 x 200 calls; and the largest difference of their values (relative). */
static void secular_lanes_vs_dlasd4(void) {
    size_t n = 31;
    double dd[31], zz[31], q[31], nq = 0, sg[2][31], *v = malloc(n * n * sizeof(double));
    double *work = malloc(mct_rank1_svd_work(n) * sizeof(double)), us[2];
    size_t iw[93];
    for (size_t i = 0; i < n; i++) {
        q[i] = urand();
        nq += q[i] * q[i];
    }
    for (size_t i = 0; i < n; i++) {
        dd[i] = pow(10.0, 3.0 * (double)i / (double)(n - 1)); /* s_1 / s_i */
        zz[i] = q[i] / sqrt(nq) * dd[i];
    }
    for (int ref = 0; ref < 2; ref++) {
        int flags = 1 | (ref ? MCT_RANK1_REFERENCE : 0);
        double best = 1e30;
        for (int b = 0; b < 20; b++) {
            double t0 = now();
            for (int k = 0; k < 200; k++)
                mct_rank1_svd_ex(n, dd, zz, INFINITY, flags, sg[ref], v, 1, NULL, work, iw);
            double dt = (now() - t0) / 200;
            if (dt < best) best = dt;
        }
        us[ref] = best * 1e6;
    }
    double mx = 0;
    for (size_t c = 0; c < n; c++) mx = fmax(mx, fabs(sg[0][c] - sg[1][c]) / sg[1][c]);
    printf("secular solves (n=31 downdate, one candidate's T mode): vectorized roots %.2f us, "
           "dlasd4 per root %.2f us per problem, ratio %.2f; values agree to %.1e\n",
           us[0], us[1], us[0] / us[1], mx);
    free(v);
    free(work);
}

/* The candidates' mode-1 and mode-2 eigenproblems (M x M and N x N Gram matrices, here 10 and
 * 3): small_eigen.c against LAPACKE_dsyevd, microseconds per problem, best of 20 x 200. */
static void small_eigen_vs_dsyevd(void) {
    const size_t sizes[2] = {10, 3};
    for (int s = 0; s < 2; s++) {
        size_t n = sizes[s];
        double b[100], g[100], a[100], w[10], e[10], us[2];
        for (size_t i = 0; i < n * n; i++) b[i] = urand();
        for (size_t i = 0; i < n; i++)
            for (size_t j = 0; j < n; j++) {
                g[i * n + j] = 5.0;
                for (size_t k = 0; k < n; k++) g[i * n + j] += b[i * n + k] * b[j * n + k];
            }
        for (int lap = 0; lap < 2; lap++) {
            double best = 1e30;
            for (int rep = 0; rep < 20; rep++) {
                double t0 = now();
                for (int k = 0; k < 200; k++) {
                    memcpy(a, g, n * n * sizeof(double));
                    if (lap)
                        LAPACKE_dsyevd(LAPACK_COL_MAJOR, 'V', 'U', (lapack_int)n, a, (lapack_int)n,
                                       w);
                    else
                        mct_small_syev(a, n, w, e);
                }
                double dt = (now() - t0) / 200;
                if (dt < best) best = dt;
            }
            us[lap] = best * 1e6;
        }
        printf("eigenproblem %zu x %zu (a candidate's mode %d): small_eigen.c %.2f us, "
               "LAPACKE_dsyevd %.2f us, ratio %.2f\n",
               n, n, s ? 2 : 1, us[0], us[1], us[0] / us[1]);
    }
}

/* A batch of 2000 queries at M=10 N=3 (issue 12, goal 2): queries/s, its phases, the flop it
 * counts (the pass over T, 2 T r3 per query, and the core products, 2 (r1^2 r2 + r1 r2^2 +
 * r1 r2 r3) R per candidate; the secular solves and the M x M, N x N eigenproblems are
 * division- and latency-bound and not counted) against dgemm's peak measured here, and the
 * pass (a fixed-order sum, so that scores do not depend on the batch: recognize_batch.c)
 * against OpenBLAS dgemm of the same shape on the same queries. */
static void batch_table(mct_context *ctx, size_t T, const char *names[4]) {
    size_t m = 10, n = 3, nq = 2000, K = m * n;
    double ph[4], peak = dgemm_peak();
    double tb = per_query(ctx, m, n, T, nq, 3, MCT_PATH_FAST, ph);
    double r1 = (double)g_rank[0], r2 = (double)g_rank[1], r3 = (double)g_rank[2];
    double fpass = 2.0 * (double)T * r3 * (double)nq;
    double fprod = 2 * (r1 * r1 * r2 + r1 * r2 * r2 + r1 * r2 * r3) * (r3 + 1) * (double)(K * nq);
    double tot = ph[0] + ph[1] + ph[2] + ph[3], batch = tb * (double)nq;
    printf("batch of %zu queries, M=%zu N=%zu T=%zu: %.1f queries/s (%.3f s); per batch:", nq, m, n,
           T, 1.0 / tb, batch);
    for (int p = 0; p < 4; p++) printf(" %s %.1f%%,", names[p], 100 * ph[p] / tot);
    printf(" (%.3f s of the phases)\n", tot);
    printf("  flop counted %.3g (pass %.3g, products %.3g): %.2f GFLOP/s, %.2f%% of dgemm 2000^3 "
           "%.1f GFLOP/s on %ld cores in this run\n",
           fpass + fprod, fpass, fprod, (fpass + fprod) / batch / 1e9,
           100 * (fpass + fprod) / batch / peak, peak / 1e9, sysconf(_SC_NPROCESSORS_ONLN));
    /* the pass's peer: one OpenBLAS dgemm (nq x T) (T x r3) on as many threads */
    double *d = bench_database(&g_s, m, n, T, nq), *u = malloc(T * (size_t)r3 * sizeof(double));
    double *p = malloc(nq * (size_t)r3 * sizeof(double)), best = 1e30;
    for (size_t k = 0; k < T * (size_t)r3; k++) u[k] = urand();
    int saved = openblas_get_num_threads();
    openblas_set_num_threads((int)sysconf(_SC_NPROCESSORS_ONLN));
    for (int rep = 0; rep < 3; rep++) {
        double t0 = now();
        cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)nq, (int)r3, (int)T, 1.0,
                    d + K * T, (int)T, u, (int)r3, 0.0, p, (int)r3);
        double dt = now() - t0;
        if (dt < best) best = dt;
    }
    openblas_set_num_threads(saved);
    printf("  the pass over T (fixed-order sums, with the residual and C0 cq) %.1f ms; OpenBLAS "
           "dgemm of its product %.1f ms, ratio %.2f; the difference is %.1f%% of the batch\n",
           ph[0] * 1e3, best * 1e3, ph[0] / best, 100 * (ph[0] - best) / batch);
    free(d);
    free(u);
    free(p);
    secular_lanes_vs_dlasd4();
    small_eigen_vs_dsyevd();
}

/* one query per call and the svd path beside it, at M x N = 10 x 3 and 30 x 5; then a batch
 * of 2000 queries, phase by phase (batch_table) */
static void per_query_table(mct_context *ctx, size_t T) {
    double ph[4];
    const char *names[4] = {"pass over D", "candidate SVD updates", "core products", "comparison"};
    for (int sz = 0; sz < 2; sz++) {
        size_t m = sz ? 30 : 10, n = sz ? 5 : 3;
        int reps = sz ? 5 : 20;
        double tf = per_query(ctx, m, n, T, 1, reps, MCT_PATH_FAST, ph), cf = g_create;
        printf("M=%zu N=%zu T=%zu fast: %.3f ms per query (one query per call; create %.1f ms);"
               " phases [pass, updates, products, compare] %.3f %.3f %.3f %.3f ms\n",
               m, n, T, tf * 1e3, cf * 1e3, ph[0] * 1e3, ph[1] * 1e3, ph[2] * 1e3, ph[3] * 1e3);
        double ts = per_query(ctx, m, n, T, 1, sz ? 2 : 5, MCT_PATH_SVD, ph);
        printf("M=%zu N=%zu T=%zu svd:  %.3f ms per query (create %.1f ms); fast/svd %.3f\n", m, n,
               T, ts * 1e3, g_create * 1e3, tf / ts);
    }
    batch_table(ctx, T, names);
}

/* growth in T at K = 30: only the pass over D should grow (a T K) */
static void growth_in_t(mct_context *ctx) {
    double ph[4];
    printf("growth in T (M=10 N=3): T, ms/query, pass ms\n");
    const size_t Ts[] = {2000, 18000, 72000};
    for (int g = 0; g < 3; g++) {
        double tq = per_query(ctx, 10, 3, Ts[g], 1, 10, MCT_PATH_FAST, ph);
        printf("  T=%zu: %.3f ms  pass %.3f ms  (rest %.3f ms)\n", Ts[g], tq * 1e3, ph[0] * 1e3,
               (ph[1] + ph[2] + ph[3]) * 1e3);
    }
}

/* The growth table's sizes: M, N; K = M N */
static const size_t g_ms[8] = {10, 20, 20, 30, 40, 50, 60, 100},
                    g_ns[8] = {3, 3, 5, 5, 5, 5, 5, 10};

/* The cost model, one term per phase (each fitted on its own phase by least squares weighted
 * by 1/t, so relative error counts): pass = a T K, updates = b K^3, products = c K^4.
 * (One fit of all three terms to the totals is ill-posed here: K^3 and K^4 are nearly
 * collinear over K = 30..300, and it returned a negative c.) xs: the terms' variables at
 * every point, phase_at: the phases; the first nfit points are fitted. */
static void cost_model(size_t T, double xs[][3], const double *ys, double phase_at[][3], int npts,
                       int nfit) {
    double coef[3] = {0};
    for (int term = 0; term < 3; term++) {
        double num = 0, den = 0;
        for (int p = 0; p < nfit; p++) {
            double y = phase_at[p][term], x = xs[p][term];
            if (y <= 0) continue;
            num += x / y; /* sum (x/y) * (y/y) */
            den += x * x / (y * y);
        }
        coef[term] = den > 0 ? num / den : 0;
    }
    printf("cost model (fitted on K <= 300): pass %.3g s * T*K, updates %.3g s * K^3, products "
           "%.3g s * K^4\n",
           coef[0], coef[1], coef[2]);
    for (int p = 0; p < npts; p++)
        printf("  K=%4.0f measured %.2f ms, model %.2f ms%s\n", cbrt(xs[p][1]), ys[p] * 1e3,
               (coef[0] * xs[p][0] + coef[1] * xs[p][1] + coef[2] * xs[p][2]) * 1e3,
               p < nfit ? "" : "  (not in the fit)");
    printf("  model for M=100 N=10 (K=1000): %.1f s per query\n",
           coef[0] * (double)T * 1000 + coef[1] * 1e9 + coef[2] * 1e12);
}

/* growth in K = M*N at fixed T, up to maxk, and the cost model */
static void growth_in_k(mct_context *ctx, size_t T, size_t maxk) {
    double ph[4], xs[8][3], ys[8], phase_at[8][3];
    int npts = 0, nfit = 0; /* the model is fitted on K <= 300 only, and tested beyond */
    printf("growth (T=%zu): K, ms/query, phases [pass, updates, products, compare] ms, create\n",
           T);
    for (int g = 0; g < 8; g++) {
        size_t K = g_ms[g] * g_ns[g];
        if (K > maxk) {
            printf("  M=%zu N=%zu (K=%zu): skipped (above max_K=%zu; the model predicts below)\n",
                   g_ms[g], g_ns[g], K, maxk);
            continue;
        }
        double tq = per_query(ctx, g_ms[g], g_ns[g], T, 1, K > 150 ? 1 : 3, MCT_PATH_FAST, ph);
        /* the core products per candidate: 2 (r1^2 r2 + r1 r2^2 + r1 r2 r3) R, R = r3 + 1 */
        double r1 = (double)g_rank[0], r2 = (double)g_rank[1], r3 = (double)g_rank[2];
        double pflop = 2 * (r1 * r1 * r2 + r1 * r2 * r2 + r1 * r2 * r3) * (r3 + 1) * (double)K;
        printf("  M=%zu N=%zu K=%zu: %.2f ms  [%.2f %.2f %.2f %.2f]  create %.0f ms; core "
               "%zux%zux%zu, products %.3g flop, %.1f GFLOP/s\n",
               g_ms[g], g_ns[g], K, tq * 1e3, ph[0] * 1e3, ph[1] * 1e3, ph[2] * 1e3, ph[3] * 1e3,
               g_create * 1e3, g_rank[0], g_rank[1], g_rank[2], pflop,
               ph[2] > 0 ? pflop / ph[2] / 1e9 : 0.0);
        xs[npts][0] = (double)T * (double)K;
        xs[npts][1] = pow((double)K, 3);
        xs[npts][2] = pow((double)K, 4);
        phase_at[npts][0] = ph[0];
        phase_at[npts][1] = ph[1];
        phase_at[npts][2] = ph[2] + ph[3];
        ys[npts++] = tq;
        if (K <= 300) nfit = npts;
    }
    cost_model(T, xs, ys, phase_at, npts, nfit);
}

int main(int argc, char **argv) {
    long maxk = 300;
    int agree = argc > 2 && !strcmp(argv[2], "agree");
    if (argc == 2 && !strcmp(argv[1], "batch")) { /* the batch of 2000 only */
        const char *names[4] = {"pass over D", "candidate SVD updates", "core products",
                                "comparison"};
        mct_context *ctx = bench_context();
        batch_table(ctx, 18000, names);
        mct_context_destroy(ctx);
        return 0;
    }
    if (argc > 1 &&
        (argc > 3 || (argc == 3 && !agree) || !parse_count(argv[1], 30, 100000, &maxk))) {
        fprintf(stderr,
                "usage: %s [largest M*N of the growth table, 30..100000; default 300] "
                "[agree]\n  agree: then fast vs svd path on every cell at that size, "
                "T = 1200; or: %s batch (got '%s'%s)\n",
                argv[0], argv[0], argv[1], argc > 2 ? " ..." : "");
        return 2;
    }
    mct_context *ctx = bench_context();
    mct_device_info info;
    mct_context_device_info(ctx, &info);
    printf("device: %s / %s\n", info.platform, info.device);
    size_t T = 18000;
    per_query_table(ctx, T);
    growth_in_t(ctx);
    growth_in_k(ctx, T, (size_t)maxk);
    if (agree) {
        size_t gm = 10, gn = 3; /* the largest growth size run */
        for (int g = 0; g < 8; g++)
            if (g_ms[g] * g_ns[g] <= (size_t)maxk) gm = g_ms[g], gn = g_ns[g];
        agreement(ctx, gm, gn, 1200);
    }
    mct_context_destroy(ctx);
    return 0;
}
