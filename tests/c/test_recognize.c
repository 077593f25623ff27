/* test_recognize.c - the recognizer: fast path == literal path, and its well-definedness. */
#define _POSIX_C_SOURCE 200809L /* setenv */
#include "testutil.h"
#include "../../lib/recognize_internal.h" /* mct_pass_over_t, mct_small_gemm */

#include <cblas.h> /* openblas_{get,set}_num_threads */
#include <float.h>

static mct_context *ctx;
static mct_products g_products = MCT_PRODUCTS_AUTO;

static void scores(const double *d, size_t m, size_t n, size_t t, const double *q, size_t nq,
                   mct_path path, mct_criterion crit, double *e, size_t *best) {
    mct_recognizer_options o = mct_recognizer_options_default();
    o.path = path;
    o.criterion = crit;
    o.products = g_products;
    mct_recognizer *r = NULL;
    CHECK_OK(ctx, mct_recognizer_create(ctx, d, m, n, t, &o, &r));
    if (!r) return;
    CHECK_OK(ctx, mct_recognize(r, q, nq, e, best));
    mct_recognizer_destroy(r);
}

/* per-entry relative difference */
static double entry_rel(const double *a, const double *b, size_t n) {
    double w = 0;
    for (size_t k = 0; k < n; k++) {
        double den = fabs(b[k]) > 1e-300 ? fabs(b[k]) : 1e-300;
        double e = fabs(a[k] - b[k]) / den;
        if (e > w || e != e) w = e != e ? INFINITY : e;
    }
    return w;
}

static int all_finite(const double *a, size_t n) {
    for (size_t k = 0; k < n; k++)
        if (!isfinite(a[k])) return 0;
    return 1;
}

/* The same argmin, or a tie: the other path's choice scores within tol of the minimum
 * (two identical subjects give exactly tied cells, which rounding orders either way). */
static int same_best(const size_t *b, const size_t *bref, const double *eref, size_t nq, size_t n,
                     size_t K, double tol) {
    for (size_t q = 0; q < nq; q++) {
        size_t k = b[2 * q] * n + b[2 * q + 1], kr = bref[2 * q] * n + bref[2 * q + 1];
        if (k != kr && eref[q * K + k] > eref[q * K + kr] * (1 + tol) + 1e-300) return 0;
    }
    return 1;
}

static void fast_vs_literal(size_t m, size_t n, size_t t, size_t nq, double tol, const char *what,
                            double *d_in) {
    size_t K = m * n;
    double *d = d_in ? d_in : rand_array(K * t), *q = rand_array(nq * t);
    double *ef = malloc(nq * K * sizeof(double)), *el = malloc(nq * K * sizeof(double));
    double *es = malloc(nq * K * sizeof(double));
    size_t *bf = malloc(2 * nq * sizeof(size_t)), *bl = malloc(2 * nq * sizeof(size_t));
    size_t *bs = malloc(2 * nq * sizeof(size_t));
    for (int crit = 0; crit < 2; crit++) {
        scores(d, m, n, t, q, nq, MCT_PATH_FAST, (mct_criterion)crit, ef, bf);
        scores(d, m, n, t, q, nq, MCT_PATH_LITERAL, (mct_criterion)crit, el, bl);
        double e = entry_rel(ef, el, nq * K);
        CHECK(all_finite(ef, nq * K) && all_finite(el, nq * K), "%s: finite scores", what);
        CHECK(e <= tol, "%s crit %d: fast vs literal %.3g > %.1g", what, crit, e, tol);
        CHECK(same_best(bf, bl, el, nq, n, K, tol), "%s crit %d: argmin differs", what, crit);
        /* the svd path (no Gram matrix) is the fast path's accuracy reference */
        scores(d, m, n, t, q, nq, MCT_PATH_SVD, (mct_criterion)crit, es, bs);
        double e2 = entry_rel(es, el, nq * K);
        CHECK(e2 <= tol, "%s crit %d: svd vs literal %.3g > %.1g", what, crit, e2, tol);
        CHECK(same_best(bs, bl, el, nq, n, K, tol), "%s crit %d: svd argmin differs", what, crit);
        /* the other place for the products: the device when AUTO chose the host, or back */
        mct_device_info info;
        mct_context_device_info(ctx, &info);
        g_products = info.is_cpu ? MCT_PRODUCTS_DEVICE : MCT_PRODUCTS_HOST;
        scores(d, m, n, t, q, nq, MCT_PATH_FAST, (mct_criterion)crit, es, bs);
        g_products = MCT_PRODUCTS_AUTO;
        double e3 = entry_rel(es, ef, nq * K);
        CHECK(e3 <= tol / 10, "%s crit %d: fast, device vs host products %.3g", what, crit, e3);
        printf("%-40s crit %d: max entry rel diff vs literal: fast %.2e, svd %.2e;"
               " products %s vs %s %.1e\n",
               what, crit, e, e2, info.is_cpu ? "device" : "host", info.is_cpu ? "host" : "device",
               e3);
    }
    if (!d_in) free(d);
    free(q);
    free(ef);
    free(el);
    free(es);
    free(bf);
    free(bl);
    free(bs);
}

/* A database fibre as the query scores exactly 0 at its own cell, and a small perturbation
 * of it scores small there: E is continuous, which sign alignment makes it. */
static void self_and_continuity(void) {
    size_t m = 5, n = 3, t = 40, K = m * n;
    double *d = rand_array(K * t), *q = malloc(t * sizeof(double)), e[15], prev = INFINITY;
    size_t best[2];
    const size_t cell = 7; /* (2, 1) */
    memcpy(q, d + cell * t, t * sizeof(double));
    scores(d, m, n, t, q, 1, MCT_PATH_FAST, MCT_CRITERION_RELATIVE, e, best);
    CHECK(e[cell] < 1e-9, "own cell scores %.3g", e[cell]);
    CHECK(best[0] == 2 && best[1] == 1, "own cell is the argmin (%zu, %zu)", best[0], best[1]);
    for (double eps = 1e-2; eps >= 1e-8; eps *= 1e-2) {
        for (size_t s = 0; s < t; s++) q[s] = d[cell * t + s] + eps * rng_uniform();
        scores(d, m, n, t, q, 1, MCT_PATH_FAST, MCT_CRITERION_FROBENIUS, e, best);
        CHECK(e[cell] < 50 * eps && e[cell] < prev, "continuity: eps %.0e gives %.3g", eps,
              e[cell]);
        prev = e[cell];
    }
    free(d);
    free(q);
}

/* Rank-deficient databases: two identical subjects, a constant motion. */
static void degenerate(void) {
    size_t m = 4, n = 3, t = 30, K = m * n;
    double *d = rand_array(K * t);
    memcpy(d + 1 * n * t, d, n * t * sizeof(double));            /* subject 1 == subject 0 */
    for (size_t s = 0; s < t; s++) d[(2 * n + 2) * t + s] = 0.5; /* a constant motion */
    mct_recognizer_options o = mct_recognizer_options_default();
    mct_recognizer *r = NULL;
    CHECK_OK(ctx, mct_recognizer_create(ctx, d, m, n, t, &o, &r));
    size_t rk[3] = {0};
    mct_recognizer_ranks(r, rk);
    CHECK(rk[0] == 3 && rk[1] == 3 && rk[2] == 9, "ranks of the deficient database (%zu,%zu,%zu)",
          rk[0], rk[1], rk[2]);
    mct_recognizer_destroy(r);
    fast_vs_literal(m, n, t, 2, 1e-8, "two identical subjects + constant", d);
    free(d);
}

/* Leave-one-subject-out on separable data: subjects differ by amplitude only. */
static void loso(void) {
    size_t m = 5, n = 4, t = 60;
    double *d = malloc(m * n * t * sizeof(double));
    for (size_t i = 0; i < m; i++)
        for (size_t j = 0; j < n; j++)
            for (size_t s = 0; s < t; s++)
                d[(i * n + j) * t + s] =
                    (1.0 + 0.2 * (double)i) *
                    sin((double)(j + 1) * 6.2831853 * (double)s / (double)t + (double)j);
    double acc = -1;
    size_t conf[16], pred[40];
    CHECK_OK(ctx, mct_leave_one_subject_out(ctx, d, m, n, t, NULL, &acc, conf, pred));
    CHECK(acc == 1.0, "separable LOSO accuracy %.3f", acc);
    size_t diag = 0, sum = 0;
    for (size_t a = 0; a < n; a++)
        for (size_t b = 0; b < n; b++) {
            sum += conf[a * n + b];
            if (a == b) diag += conf[a * n + b];
        }
    CHECK(sum == m * n && diag == m * n, "confusion sums %zu, diagonal %zu", sum, diag);
    for (size_t p = 0; p < m; p++)
        for (size_t j = 0; j < n; j++)
            CHECK(pred[(p * n + j) * 2] != p && pred[(p * n + j) * 2] < m,
                  "predicted subject %zu of held-out %zu", pred[(p * n + j) * 2], p);
    free(d);
}

/* A database whose T-mode singular values span `decades` orders of magnitude (motion
 * data is like this: one dominant mean motion): fibre k = sum_c G[k, c] 10^(-decades c / K)
 * f_c with random G and f. The fast path squares nothing the svd path does not... except
 * its Gram matrices, so this is where it would lose digits first. */
static void graded(size_t m, size_t n, size_t t, double decades, double tol, const char *what) {
    size_t K = m * n;
    double *g = rand_array(K * K), *f = rand_array(K * t), *d = calloc(K * t, sizeof(double));
    for (size_t k = 0; k < K; k++)
        for (size_t c = 0; c < K; c++) {
            double w = g[k * K + c] * pow(10.0, -decades * (double)c / (double)K);
            for (size_t s = 0; s < t; s++) d[k * t + s] += w * f[c * t + s];
        }
    fast_vs_literal(m, n, t, 2, tol, what, d);
    free(g);
    free(f);
    free(d);
}

/* The fast path's two routes on the host (the downdate route, the default, and the bases
 * route, MCT_FAST_ROUTE=bases) give the same E; the bases route past its memory budget
 * (MCT_FAST_MAX_BYTES) takes the svd path, the downdate route has no such budget. Also a
 * query equal to a database fibre plus a multiple of it (beta at rounding level, the
 * downdate route's r3-coordinate case) on a database with T >= K. */
static void routes(void) {
    size_t m = 6, n = 4, t = 60, K = m * n, nq = 3;
    double *d = rand_array(K * t), *q = rand_array(nq * t);
    for (size_t s = 0; s < t; s++) q[2 * t + s] = 1.5 * d[5 * t + s] - 0.5 * d[11 * t + s];
    double *ed = malloc(nq * K * sizeof(double)), *eb = malloc(nq * K * sizeof(double));
    double *es = malloc(nq * K * sizeof(double)), *el = malloc(nq * K * sizeof(double));
    double *e2 = malloc(nq * K * sizeof(double));
    size_t bd[6], bb[6], bs[6], bl[6], b2[6];
    mct_products saved = g_products;
    g_products = MCT_PRODUCTS_HOST;
    scores(d, m, n, t, q, nq, MCT_PATH_LITERAL, MCT_CRITERION_RELATIVE, el, bl);
    scores(d, m, n, t, q, nq, MCT_PATH_FAST, MCT_CRITERION_RELATIVE, ed, bd);
    setenv("MCT_FAST_ROUTE", "bases", 1);
    scores(d, m, n, t, q, nq, MCT_PATH_FAST, MCT_CRITERION_RELATIVE, eb, bb);
    setenv("MCT_FAST_MAX_BYTES", "1", 1); /* the bases would need K r3 (r3 + K) doubles */
    scores(d, m, n, t, q, nq, MCT_PATH_FAST, MCT_CRITERION_RELATIVE, es, bs);
    unsetenv("MCT_FAST_ROUTE");
    scores(d, m, n, t, q, nq, MCT_PATH_FAST, MCT_CRITERION_RELATIVE, e2, b2);
    unsetenv("MCT_FAST_MAX_BYTES");
    g_products = saved;
    double x1 = entry_rel(ed, el, nq * K), x2 = entry_rel(eb, el, nq * K);
    double x3 = entry_rel(es, el, nq * K), x4 = entry_rel(e2, ed, nq * K);
    CHECK(x1 <= 1e-8 && same_best(bd, bl, el, nq, n, K, 1e-8), "downdate vs literal %.3g", x1);
    CHECK(x2 <= 1e-8 && same_best(bb, bl, el, nq, n, K, 1e-8), "bases vs literal %.3g", x2);
    CHECK(x3 <= 1e-8 && same_best(bs, bl, el, nq, n, K, 1e-8), "bases over budget %.3g", x3);
    CHECK(x4 == 0, "the downdate route ignores the bases' budget (%.3g)", x4);
    printf("routes %-30s downdate %.2e, bases %.2e, bases over budget (svd) %.2e vs literal\n",
           "6x4x60 (one query in span):", x1, x2, x3);
    free(d);
    free(q);
    free(ed);
    free(eb);
    free(es);
    free(el);
    free(e2);
}

/* The candidate loop sets OpenBLAS to one thread while its workers run (parallel.c)
 * and must give the caller's setting back; the scores do not depend on the threads. */
static void blas_threads(int blas0) {
    size_t m = 5, n = 4, t = 40, K = m * n, nq = 2;
    double *d = rand_array(K * t), *q = rand_array(nq * t);
    double *e1 = malloc(nq * K * sizeof(double)), *e2 = malloc(nq * K * sizeof(double));
    size_t b1[4], b2[4];
    int saved = openblas_get_num_threads();
    CHECK(saved == blas0, "OpenBLAS threads after the tests above: %d, at start %d", saved, blas0);
    openblas_set_num_threads(2);
    setenv("MCT_NUM_THREADS", "1", 1);
    scores(d, m, n, t, q, nq, MCT_PATH_FAST, MCT_CRITERION_RELATIVE, e1, b1);
    setenv("MCT_NUM_THREADS", "2", 1);
    scores(d, m, n, t, q, nq, MCT_PATH_FAST, MCT_CRITERION_RELATIVE, e2, b2);
    unsetenv("MCT_NUM_THREADS");
    int after = openblas_get_num_threads();
    openblas_set_num_threads(saved);
    CHECK(after == 2, "OpenBLAS threads after a 2-worker recognition: %d, set 2", after);
    double x = entry_rel(e1, e2, nq * K);
    /* bitwise: a loop with one worker runs on two where OpenBLAS has threads, so that it is
     * set to one thread either way (recognize_batch.c's run_loop) */
    CHECK(x == 0 && !memcmp(b1, b2, sizeof b1), "1 vs 2 workers: scores differ by %.3g", x);
    printf("blas threads: OpenBLAS at %d after a 2-worker recognition; 1 vs 2 workers %.2e\n",
           after, x);
    free(d);
    free(q);
    free(e1);
    free(e2);
}

/* Reproducible scores (issue 14.4): bitwise the same for MCT_NUM_THREADS = 1, 2, 3 and for a
 * query alone against the same query inside a batch, on both compressed paths (the pass over
 * T sums in a fixed order, recognize_batch.c; each candidate is one thread's work). OpenBLAS
 * stays at the 2 threads main() set. */
static void determinism(void) {
    size_t m = 10, n = 3, t = 2000, K = m * n, nq = 7;
    double *d = rand_array(K * t), *q = rand_array(nq * t);
    for (size_t s = 0; s < t; s++) q[3 * t + s] = d[4 * t + s] + 0.01 * q[3 * t + s];
    double *ref = malloc(nq * K * sizeof(double)), *e = malloc(nq * K * sizeof(double));
    size_t b[14];
    const mct_path paths[3] = {MCT_PATH_FAST, MCT_PATH_SVD, MCT_PATH_FAST};
    mct_products saved = g_products;
    for (int p = 0; p < 3; p++) {
        const char *name = p == 0 ? "fast" : p == 1 ? "svd" : "fast, device products";
        g_products = p == 2 ? MCT_PRODUCTS_DEVICE : MCT_PRODUCTS_HOST;
        setenv("MCT_NUM_THREADS", "1", 1);
        scores(d, m, n, t, q, nq, paths[p], MCT_CRITERION_RELATIVE, ref, b);
        int threads_same = 1, alone_same = 1;
        for (int th = 2; th <= 3; th++) {
            char v[4];
            snprintf(v, sizeof v, "%d", th);
            setenv("MCT_NUM_THREADS", v, 1);
            scores(d, m, n, t, q, nq, paths[p], MCT_CRITERION_RELATIVE, e, b);
            threads_same &= memcmp(e, ref, nq * K * sizeof(double)) == 0;
            CHECK(threads_same, "%s path: %d threads vs 1 differ by %.3g", name, th,
                  entry_rel(e, ref, nq * K));
        }
        setenv("MCT_NUM_THREADS", "2", 1);
        for (size_t j = 0; j < nq; j++) {
            scores(d, m, n, t, q + j * t, 1, paths[p], MCT_CRITERION_RELATIVE, e, b);
            alone_same &= memcmp(e, ref + j * K, K * sizeof(double)) == 0;
            CHECK(alone_same, "%s path: query %zu alone vs in the batch differ by %.3g", name, j,
                  entry_rel(e, ref + j * K, K));
        }
        printf("determinism %s path 10x3x2000, %zu queries: 1/2/3 threads %s, alone vs batch %s\n",
               name, nq, threads_same ? "bitwise equal" : "DIFFER",
               alone_same ? "bitwise equal" : "DIFFER");
    }
    unsetenv("MCT_NUM_THREADS");
    g_products = saved;
    free(d);
    free(q);
    free(ref);
    free(e);
}

/* The host's pass over T (recognize_batch.c) sums every entry by fma() in the order of t,
 * whichever kernel runs it (AVX-512 intrinsics, or the clones of the loop) and whatever the
 * block of queries or the chunk of rows: bit for bit a naive loop's sums. Shapes with r3 below,
 * at and past a multiple of 32 columns, T past one chunk of rows, blocks of queries of 16 and
 * 64 and a lone last query. */
static void pass_over_t(void) {
    const size_t r3s[] = {1, 5, 30, 32, 33, 70}, ts[] = {1, 7, 1300}, ns[] = {1, 2, 17, 300};
    size_t bad = 0, cases = 0;
    for (size_t a = 0; a < sizeof r3s / sizeof r3s[0]; a++)
        for (size_t b = 0; b < sizeof ts / sizeof ts[0]; b++)
            for (size_t c = 0; c < sizeof ns / sizeof ns[0]; c++) {
                size_t r3 = r3s[a], t = ts[b], n = ns[c];
                double *u3 = rand_array(t * r3), *rows = rand_array(n * t);
                double *proj = malloc(n * r3 * sizeof(double));
                CHECK(mct_pass_over_t(u3, t, r3, rows, n, proj) == 0, "pass r3=%zu T=%zu n=%zu",
                      r3, t, n);
                for (size_t q = 0; q < n; q++)
                    for (size_t e = 0; e < r3; e++) {
                        double s = 0.0;
                        for (size_t u = 0; u < t; u++) s = fma(rows[q * t + u], u3[u * r3 + e], s);
                        bad += memcmp(&s, &proj[q * r3 + e], sizeof s) != 0;
                    }
                cases++;
                free(u3);
                free(rows);
                free(proj);
            }
    CHECK(bad == 0, "pass over T: %zu entries differ from the naive fma loop's bits", bad);
    printf("pass over T: %zu shapes, %zu entries differ from the naive fixed-order sum\n", cases,
           bad);
}

/* small_gemm.c (the host's candidate cores) against a naive loop in the order of k: within
 * 4 eps of the sum of |products| at every entry (its AVX-512 kernel rounds once a step, the
 * loop's clones twice; dgemm from m n k = 32768 on, in its own order), over edge
 * shapes (0, 1 and either side of the kernel's 4 rows and 16 columns), leading dimensions past
 * the width, and magnitudes 1e-300 and 1e300 (from entries of 1e-150 and 1e150); C's padding
 * left untouched. */
static void small_gemm_vs_loops(void) {
    const size_t dims[] = {0, 1, 3, 4, 5, 15, 16, 17, 31, 33};
    const size_t nd = sizeof dims / sizeof dims[0];
    const double mags[] = {1.0, 1e-150, 1e150};
    double worst = 0;
    size_t bad = 0, padding = 0;
    for (size_t a = 0; a < nd; a++)
        for (size_t b = 0; b < nd; b++)
            for (size_t c = 0; c < nd; c += 3)
                for (size_t g = 0; g < 3; g++) {
                    size_t m = dims[a], n = dims[b], k = dims[c] + (g == 1);
                    size_t lda = k + 2, ldb = n + 3, ldc = n + 1;
                    double *A = rand_array(m * lda + 1), *B = rand_array(k * ldb + 1);
                    double *C = malloc((m * ldc + 1) * sizeof(double));
                    for (size_t e = 0; e < m * lda; e++) A[e] *= mags[g];
                    for (size_t e = 0; e < k * ldb; e++) B[e] *= mags[g];
                    for (size_t e = 0; e < m * ldc + 1; e++) C[e] = -7.0;
                    mct_small_gemm(m, n, k, A, lda, B, ldb, C, ldc);
                    for (size_t i = 0; i < m; i++) {
                        for (size_t j = 0; j < n; j++) {
                            double s = 0, sa = 0;
                            for (size_t p = 0; p < k; p++) {
                                s = fma(A[i * lda + p], B[p * ldb + j], s);
                                sa += fabs(A[i * lda + p] * B[p * ldb + j]);
                            }
                            double err = fabs(C[i * ldc + j] - s);
                            /* and a subnormal product's absolute rounding, per step */
                            double tol = 4 * DBL_EPSILON * sa + (double)k * DBL_TRUE_MIN;
                            if (!(err <= tol)) bad++;
                            if (sa > 0) worst = fmax(worst, err / sa);
                        }
                        for (size_t j = n; j < ldc && i * ldc + j < m * ldc; j++)
                            padding += C[i * ldc + j] != -7.0;
                    }
                    free(A);
                    free(B);
                    free(C);
                }
    CHECK(bad == 0, "small_gemm: %zu entries off the naive sums", bad);
    CHECK(padding == 0, "small_gemm: %zu padding entries written", padding);
    printf("small_gemm vs naive loops: worst error %.2g of the sum of |products|\n", worst);
}

int main(void) {
    /* OpenBLAS at 2 threads from the start whatever OPENBLAS_NUM_THREADS says (the
     * scripts set 1), so that every loop below runs the guard of parallel.c */
    openblas_set_num_threads(2);
    int blas0 = openblas_get_num_threads();
    ctx = test_context();
    rng_seed(99);
    fast_vs_literal(4, 3, 50, 3, 1e-8, "random 4x3x50", NULL);
    fast_vs_literal(10, 3, 200, 2, 1e-8, "random 10x3x200", NULL);
    fast_vs_literal(1, 4, 9, 2, 1e-8, "one subject 1x4x9", NULL);
    fast_vs_literal(3, 1, 7, 2, 1e-8, "one action 3x1x7", NULL);
    fast_vs_literal(5, 4, 12, 2, 1e-6, "T < M*N: 5x4x12", NULL);
    fast_vs_literal(15, 5, 120, 1, 1e-8, "random 15x5x120", NULL);
    graded(10, 3, 200, 3.0, 1e-8, "graded 10x3x200, 3 decades");
    graded(10, 3, 200, 6.0, 1e-8, "graded 10x3x200, 6 decades");
    /* over 9 decades the literal path's own smallest core entries carry about
     * eps * 1e9 ~ 2e-7 relative error: measured fast 3.7e-9, svd 1.6e-8 */
    graded(10, 3, 200, 9.0, 1e-7, "graded 10x3x200, 9 decades");
    self_and_continuity();
    degenerate();
    loso();
    routes();
    blas_threads(blas0);
    determinism();
    pass_over_t();
    small_gemm_vs_loops();
    mct_context_destroy(ctx);
    return test_report("test_recognize");
}
