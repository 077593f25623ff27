#define _POSIX_C_SOURCE 200809L /* setenv */
/* test_recognize_large.c - the fast multipole product of lib/recognize_cauchy.c (issue 12,
 * goal 4), against the plain loops.
 *
 * The inverted downdates the recognizer's downdate route solves (mct_rank1_svd_ex, relative
 * mode, rho finite and infinite), with poles over 1 and 6 decades: a (L x n) times the vectors
 * of the nt smallest roots, by mct_cauchy_product, against the naive sum, entry by entry
 * relative to sum_i |a_ri v_ci| (the scale of a dgemm's own rounding): within 1e-10, and by
 * the multipole method (return 1) where the structure holds; with two equal poles (a
 * deflation) it must give the dgemm's result (return 0).
 *
 * Then the recognizer end to end at a medium size (M = 20, N = 8, K = 160, T = 400, so
 * r3 = K and every candidate has 161 poles) with MCT_CAUCHY_MIN = 100: the fast path, whose
 * candidates take the multipole product, against the svd path (three LAPACK SVDs per
 * candidate): every score within 1e-8 relative, the same argmin, on a query of a new person
 * and on a database cell (its own cell, exactly 0 and computed as rounding, against the
 * median score); and against the same fast path with dgemm products, within 1e-10. Where the
 * product site does not call it (recognize_batch.c not wired to mct_cauchy_core: no product
 * counted), that part exits 77, which ctest reports as skipped. */
#include "../../benchmarks/bench_util.h" /* the problems the benchmarks time */
#include "../../lib/recognize_internal.h"
#include "testutil.h"

static uint64_t g_s = 0x9e3779b97f4a7c15ull;
static double urand(void) { return xorshift(&g_s); }

/* one problem: n poles (graded: over `decades`), L rows; want: the expected return */
static void product_case(const char *name, size_t n, size_t L, double decades, double rho, int ties,
                         int want) {
    bench_downdate p = bench_downdate_create(n);
    double *a = malloc(L * n * sizeof(double)), *zf = malloc(L * n * sizeof(double));
    double *at = malloc(L * n * sizeof(double));
    for (size_t i = 0; i < n; i++) {
        double x = (double)i / (double)(n - 1);
        p.d[i] = decades > 0 ? pow(10.0, decades * x) * (1 + 0.2 / (double)n * urand())
                             : 1.0 + (double)i + 0.4 * urand();
        p.z[i] = urand() + 0.6 * (urand() > 0 ? 1 : -1);
    }
    if (ties) p.d[n / 2 + 1] = p.d[n / 2];
    for (size_t e = 0; e < L * n; e++) a[e] = urand();
    for (size_t r = 0; r < L; r++)
        for (size_t i = 0; i < n; i++) at[i * L + r] = a[r * n + i];
    int rc = bench_downdate_solve(&p, rho);
    CHECK(rc == 0, "%s: mct_rank1_svd_ex -> %d", name, rc);
    for (size_t nt = n - 1; nt <= n; nt++) {
        int got = mct_cauchy_product(L, n, nt, at, L, p.d, p.s, p.va, n, p.v, p.sig[0], zf, L);
        CHECK(got == want, "%s nt=%zu: returned %d, want %d", name, nt, got, want);
        double worst = 0;
        for (size_t r = 0; r < L; r++)
            for (size_t c = 0; c < nt; c++) {
                double ref = 0, scale = 0;
                for (size_t i = 0; i < n; i++) {
                    ref += a[r * n + i] * p.va[c * n + i];
                    scale += fabs(a[r * n + i] * p.va[c * n + i]);
                }
                double e = fabs(zf[c * L + r] - ref) / scale;
                if (e > worst || e != e) worst = e;
            }
        CHECK(worst <= 1e-10, "%s nt=%zu: worst entry error %.3g of its scale", name, nt, worst);
        printf("%s n=%zu L=%zu nt=%zu: %s, worst entry error %.2e of its scale\n", name, n, L, nt,
               got == 1 ? "multipole" : "dgemm", worst);
    }
    bench_downdate_destroy(&p);
    free(a);
    free(at);
    free(zf);
}

/* Scores of both queries (the new person, then cell (3, 5) itself) on one path. */
static void run_path(mct_context *ctx, const double *d, size_t M, size_t N, size_t T, mct_path p,
                     double *e, size_t *b) {
    size_t K = M * N;
    mct_recognizer_options o = mct_recognizer_options_default();
    o.path = p;
    mct_recognizer *r = NULL;
    CHECK_OK(ctx, mct_recognizer_create(ctx, d, M, N, T, &o, &r));
    for (size_t qi = 0; qi < 2 && r; qi++)
        CHECK_OK(ctx, mct_recognize(r, d + (qi ? 3 * N + 5 : K) * T, 1, e + qi * K, b + 2 * qi));
    mct_recognizer_destroy(r);
}

/* worst relative difference of a against b over K cells; the query's own cell (own < K),
 * whose exact score is 0 and whose computed one is rounding, against the median score */
static double worst_rel(const double *a, const double *b, size_t K, size_t own) {
    double worst = 0, med = 0;
    for (size_t k = 0; k < K; k++) med += fabs(b[k]) / (double)K;
    for (size_t k = 0; k < K; k++) {
        double x = fabs(a[k] - b[k]) / (k == own ? med : fabs(b[k]));
        if (x > worst || x != x) worst = x;
    }
    return worst;
}

/* fast (multipole products), fast (dgemm) and svd; 1 when the multipole product ran */
static int end_to_end(void) {
    size_t M = 20, N = 8, T = 400, K = M * N;
    double *d = bench_database(&g_s, M, N, T, 1), *e[3]; /* + a new person's action 0 */
    size_t b[3][4];
    mct_context *ctx = NULL;
    char detail[512];
    if (mct_context_create(NULL, &ctx, detail, sizeof detail) != MCT_OK) {
        CHECK(0, "no context: %s", detail);
        free(d);
        return 0;
    }
    for (int p = 0; p < 3; p++) e[p] = malloc(2 * K * sizeof(double));
    size_t before = mct_cauchy_products_done();
    setenv("MCT_CAUCHY_MIN", "100", 1);
    run_path(ctx, d, M, N, T, MCT_PATH_FAST, e[0], b[0]);
    size_t used = mct_cauchy_products_done() - before;
    setenv("MCT_CAUCHY_MIN", "1000000", 1);
    run_path(ctx, d, M, N, T, MCT_PATH_FAST, e[1], b[1]);
    unsetenv("MCT_CAUCHY_MIN");
    run_path(ctx, d, M, N, T, MCT_PATH_SVD, e[2], b[2]);
    for (size_t qi = 0; qi < 2; qi++) {
        size_t own = qi ? 3 * N + 5 : K;
        double ws = worst_rel(e[0] + qi * K, e[2] + qi * K, K, own);
        double wd = worst_rel(e[0] + qi * K, e[1] + qi * K, K, own);
        double w0 = worst_rel(e[1] + qi * K, e[2] + qi * K, K, own);
        CHECK(ws <= 1e-8, "query %zu: multipole vs svd worst relative score difference %.3g", qi,
              ws);
        CHECK(wd <= 1e-10, "query %zu: multipole vs dgemm products %.3g", qi, wd);
        CHECK(b[0][2 * qi] == b[2][2 * qi] && b[0][2 * qi + 1] == b[2][2 * qi + 1],
              "query %zu: argmin multipole (%zu, %zu), svd (%zu, %zu)", qi, b[0][2 * qi],
              b[0][2 * qi + 1], b[2][2 * qi], b[2][2 * qi + 1]);
        printf("end to end M=%zu N=%zu K=%zu T=%zu query %zu: worst relative score difference "
               "multipole vs svd %.2e (dgemm products vs svd %.2e), multipole vs dgemm %.2e; "
               "argmin (%zu, %zu) both; multipole products %zu\n",
               M, N, K, T, qi, ws, w0, wd, b[0][2 * qi], b[0][2 * qi + 1], used);
    }
    for (int p = 0; p < 3; p++) free(e[p]);
    mct_context_destroy(ctx);
    free(d);
    return used > 0;
}

int main(void) {
    product_case("uniform, rho = inf", 300, 40, 0, INFINITY, 0, 1);
    product_case("uniform, rho = 2", 300, 40, 0, 2.0, 0, 1);
    product_case("1 decade, rho = inf", 256, 30, 1, INFINITY, 0, 1);
    product_case("6 decades, rho = inf", 400, 30, 6, INFINITY, 0, 1);
    product_case("6 decades, rho = 0.5", 400, 30, 6, 0.5, 0, 1);
    product_case("two equal poles", 300, 20, 0, INFINITY, 1, 0);
    product_case("small (n < 4 leaves)", 40, 10, 0, INFINITY, 0, 0);
    int wired = end_to_end();
    printf("%d checks, %d failures\n", g_checks, g_failures);
    if (g_failures) return 1;
    if (!wired) {
        printf("SKIPPED: the product site does not call mct_cauchy_core (recognize_batch.c)\n");
        return 77;
    }
    return 0;
}
