/* test_hosvd.c - HOSVD invariants, both factor routes (host BLAS and OpenCL), ranks, signs,
 * and tensors scaled from 1e-300 to 1e300. */
#define _POSIX_C_SOURCE 200809L /* setenv */
#include "testutil.h"

#include <float.h>

static void unravel(size_t lin, const size_t *shape, size_t order, size_t *idx) {
    for (size_t k = order; k-- > 0;) {
        idx[k] = lin % shape[k];
        lin /= shape[k];
    }
}

/* <Z_{i_n = a}, Z_{i_n = b}> for the core */
static double slice_dot(const double *z, const size_t *r, size_t order, size_t n, size_t a,
                        size_t b) {
    size_t total = prod(r, order), idx[MCT_MAX_ORDER];
    double s = 0;
    for (size_t l = 0; l < total; l++) {
        unravel(l, r, order, idx);
        if (idx[n] != a) continue;
        size_t stride = 1;
        for (size_t k = n + 1; k < order; k++) stride *= r[k];
        s += z[l] * z[l + (b - a) * stride];
    }
    return s;
}

static void check(mct_context *ctx, const size_t *shape, size_t order, mct_factor_method method,
                  const char *name) {
    size_t total = prod(shape, order);
    double *x = rand_array(total);
    mct_hosvd_options o = mct_hosvd_options_default();
    o.method = method;
    mct_hosvd *h = NULL;
    CHECK_OK(ctx, mct_hosvd_compute(ctx, x, shape, order, &o, &h));
    if (!h) {
        free(x);
        return;
    }
    size_t r[MCT_MAX_ORDER];
    mct_hosvd_ranks(h, r);
    CHECK(mct_hosvd_order(h) == order, "%s: order", name);
    double tol_sv = method == MCT_FACTOR_SVD ? 1e-12 : 1e-10;
    for (size_t n = 0; n < order; n++) {
        size_t other = total / shape[n], k = shape[n] < other ? shape[n] : other;
        CHECK(r[n] == k, "%s: mode %zu numerical rank %zu of a random tensor, want %zu", name, n,
              r[n], k);
        double *u = malloc(shape[n] * r[n] * sizeof(double));
        CHECK_OK(ctx, mct_hosvd_factor(h, n, u));
        /* orthonormal columns */
        double worst = 0;
        for (size_t a = 0; a < r[n]; a++)
            for (size_t b = 0; b < r[n]; b++) {
                double s = 0;
                for (size_t i = 0; i < shape[n]; i++) s += u[i * r[n] + a] * u[i * r[n] + b];
                double e = fabs(s - (a == b));
                if (e > worst) worst = e;
            }
        CHECK(worst < 1e-12, "%s: U_%zu^T U_%zu - I = %.3g", name, n, n, worst);
        /* sign convention: the largest-magnitude entry of each column is positive */
        for (size_t a = 0; a < r[n]; a++) {
            size_t best = 0;
            for (size_t i = 0; i < shape[n]; i++)
                if (fabs(u[i * r[n] + a]) > fabs(u[best * r[n] + a])) best = i;
            CHECK(u[best * r[n] + a] > 0, "%s: sign of U_%zu column %zu", name, n, a);
        }
        free(u);
    }
    /* all-orthogonal core, slice norms equal the singular values, ordered */
    size_t csize = prod(r, order);
    double *z = malloc(csize * sizeof(double));
    CHECK_OK(ctx, mct_hosvd_core(h, z));
    double znorm = 0;
    for (size_t l = 0; l < csize; l++) znorm += z[l] * z[l];
    for (size_t n = 0; n < order; n++) {
        double sv[4096];
        size_t cnt = 0;
        CHECK_OK(ctx, mct_hosvd_singular_values(h, n, sv, &cnt));
        double off = 0, dev = 0, prev = INFINITY;
        for (size_t a = 0; a < r[n]; a++) {
            for (size_t b = a + 1; b < r[n]; b++) {
                double d = fabs(slice_dot(z, r, order, n, a, b));
                if (d > off) off = d;
            }
            double nrm = sqrt(slice_dot(z, r, order, n, a, a));
            if (fabs(nrm - sv[a]) > dev) dev = fabs(nrm - sv[a]);
            CHECK(nrm <= prev * (1 + 1e-12), "%s: mode %zu slice norms not ordered at %zu", name, n,
                  a);
            prev = nrm;
        }
        CHECK(off <= 1e-12 * znorm, "%s: mode %zu slices not orthogonal (%.3g)", name, n, off);
        CHECK(dev <= tol_sv * sqrt(znorm), "%s: mode %zu slice norms vs singular values %.3g", name,
              n, dev);
    }
    /* exact reconstruction at full rank */
    double *xh = malloc(total * sizeof(double));
    CHECK_OK(ctx, mct_hosvd_reconstruct(ctx, h, xh));
    double e = rel_err(xh, x, total);
    CHECK(e < 1e-12, "%s: reconstruction rel err %.3g", name, e);
    /* a factor handed over is the one mct_hosvd_factor copies, and then gone from h */
    for (size_t n = 0; n < order; n++) {
        double *copy = malloc(shape[n] * r[n] * sizeof(double)), *own = NULL;
        CHECK_OK(ctx, mct_hosvd_factor(h, n, copy));
        CHECK_OK(ctx, mct_hosvd_take_factor(h, n, &own));
        CHECK(own && memcmp(own, copy, shape[n] * r[n] * sizeof(double)) == 0,
              "%s: taken factor %zu differs from its copy", name, n);
        CHECK(mct_hosvd_take_factor(h, n, &own) == MCT_ERR_INVALID_ARG &&
                  mct_hosvd_factor(h, n, copy) == MCT_ERR_INVALID_ARG,
              "%s: factor %zu still readable after it was taken", name, n);
        CHECK(mct_hosvd_reconstruct(ctx, h, xh) == MCT_ERR_INVALID_ARG &&
                  strstr(mct_context_last_error(ctx), "handed over") != NULL,
              "%s: reconstruct without factor %zu: %s", name, n, mct_context_last_error(ctx));
        mct_free(own);
        free(copy);
    }
    mct_free(NULL);
    free(xh);
    free(z);
    mct_hosvd_destroy(h); /* with its factors taken: frees the rest */
    free(x);
}

/* Gram and SVD routes agree (singular values, and factors up to the sign convention) */
static void routes_agree(mct_context *ctx) {
    const size_t shape[3] = {6, 4, 50};
    double *x = rand_array(prod(shape, 3));
    mct_hosvd_options og = mct_hosvd_options_default(), os = og;
    og.method = MCT_FACTOR_GRAM;
    os.method = MCT_FACTOR_SVD;
    mct_hosvd *hg = NULL, *hs = NULL;
    CHECK_OK(ctx, mct_hosvd_compute(ctx, x, shape, 3, &og, &hg));
    CHECK_OK(ctx, mct_hosvd_compute(ctx, x, shape, 3, &os, &hs));
    for (size_t n = 0; n < 2 && hg && hs; n++) {
        double a[64], b[64], ua[64 * 64], ub[64 * 64];
        size_t ca, cb;
        mct_hosvd_singular_values(hg, n, a, &ca);
        mct_hosvd_singular_values(hs, n, b, &cb);
        CHECK(ca == cb && rel_err(a, b, ca) < 1e-12, "routes: singular values of mode %zu", n);
        mct_hosvd_factor(hg, n, ua);
        mct_hosvd_factor(hs, n, ub);
        CHECK(rel_err(ua, ub, shape[n] * shape[n]) < 1e-10, "routes: factor %zu", n);
    }
    mct_hosvd_destroy(hg);
    mct_hosvd_destroy(hs);
    free(x);
}

/* The host route factors the modes other than a tall one on the compressed tensor
 * X x_t U_t^T where U_t keeps all of X (to rounding): the same singular values, factors and
 * core as LAPACK's SVD of every unfolding of X itself, for a T mode with decaying values (a
 * database's), a rank-deficient T mode, and a requested T-mode rank that drops real values
 * (where the other modes must come from X: compressed, mode 0 would differ by ~1e-2). */
static void compressed_route(mct_context *ctx) {
    for (int c = 0; c < 4; c++) {
        /* c = 3: J = 270, past the striped passes' TALL_STRIPED_MAX (hosvd_host.c) */
        const size_t shape[3] = {c == 3 ? 3 : 8, c == 3 ? 90 : 3, c == 3 ? 300 : 200};
        const size_t K = shape[0] * shape[1], T = shape[2];
        size_t rank = c == 1 ? 10 : K; /* fibres: combinations of `rank` directions */
        double *g = rand_array(K * rank), *v = rand_array(rank * T), *x = calloc(K * T, 8);
        for (size_t k = 0; k < K; k++)
            for (size_t e = 0; e < rank; e++)
                for (size_t t = 0; t < T; t++)
                    x[k * T + t] +=
                        g[k * rank + e] * pow(10.0, -3.0 * (double)e / (double)K) * v[e * T + t];
        size_t want[3] = {0, 0, c == 2 ? 6 : 0};
        mct_hosvd_options oa = mct_hosvd_options_default(), os = oa;
        oa.rank = os.rank = want;
        os.method = MCT_FACTOR_SVD;
        mct_hosvd *ha = NULL, *hs = NULL;
        CHECK_OK(ctx, mct_hosvd_compute(ctx, x, shape, 3, &oa, &ha));
        CHECK_OK(ctx, mct_hosvd_compute(ctx, x, shape, 3, &os, &hs));
        size_t ra[3] = {0}, rs[3] = {0};
        if (ha && hs) {
            mct_hosvd_ranks(ha, ra);
            mct_hosvd_ranks(hs, rs);
        }
        CHECK(ha && hs && memcmp(ra, rs, sizeof ra) == 0,
              "compressed %d: ranks (%zu,%zu,%zu) vs svd (%zu,%zu,%zu)", c, ra[0], ra[1], ra[2],
              rs[0], rs[1], rs[2]);
        for (size_t n = 0; n < 3 && ha && hs && !memcmp(ra, rs, sizeof ra); n++) {
            double a[512], b[512], *ua = malloc(T * K * 8), *ub = malloc(T * K * 8);
            size_t ca, cb;
            mct_hosvd_singular_values(ha, n, a, &ca);
            mct_hosvd_singular_values(hs, n, b, &cb);
            CHECK(ca == cb && rel_err(a, b, ca) < 1e-12, "compressed %d: mode %zu values %.3g", c,
                  n, rel_err(a, b, ca));
            mct_hosvd_factor(ha, n, ua);
            mct_hosvd_factor(hs, n, ub);
            double e = rel_err(ua, ub, shape[n] * ra[n]);
            CHECK(e < 1e-9, "compressed %d: factor %zu differs by %.3g", c, n, e);
            free(ua);
            free(ub);
        }
        if (ha && hs && !memcmp(ra, rs, sizeof ra)) {
            double *za = malloc(prod(ra, 3) * 8), *zs = malloc(prod(ra, 3) * 8);
            mct_hosvd_core(ha, za);
            mct_hosvd_core(hs, zs);
            CHECK(rel_err(za, zs, prod(ra, 3)) < 1e-10, "compressed %d: core differs by %.3g", c,
                  rel_err(za, zs, prod(ra, 3)));
            free(za);
            free(zs);
        }
        mct_hosvd_destroy(ha);
        mct_hosvd_destroy(hs);
        free(g);
        free(v);
        free(x);
    }
}

/* The refined tall factor is orthonormal to working precision in each of its layouts (the
 * T mode, a == 1, fibres copied), at a database-like spread sigma_1 / sigma_r ~ 100 x the
 * refinement's threshold: its rotation fitted to B = X V must be applied to that same B (a
 * second product X (V rot) gave 3e-14). Sums in long double. */
static void tall_orthonormal(mct_context *ctx) {
    const size_t shapes[3][3] = {{10, 3, 3000}, {2000, 3, 10}, {3, 2000, 10}}, tall[3] = {2, 0, 1};
    for (int c = 0; c < 3; c++) {
        const size_t *sh = shapes[c];
        size_t n = prod(sh, 3), I = sh[tall[c]], K = n / I, b = 1;
        for (size_t m = tall[c] + 1; m < 3; m++) b *= sh[m];
        double *g = rand_array(K * K), *v = rand_array(K * I), *x = calloc(n, sizeof(double));
        for (size_t l = 0; l < n; l++) {
            size_t q = (l / b) % I, k = (l / (b * I)) * b + l % b;
            for (size_t e = 0; e < K; e++)
                x[l] += g[k * K + e] * pow(10.0, -2.0 * (double)e / (double)K) * v[e * I + q];
        }
        mct_hosvd *h = NULL;
        CHECK_OK(ctx, mct_hosvd_compute(ctx, x, sh, 3, NULL, &h));
        size_t r[3] = {0};
        if (h) mct_hosvd_ranks(h, r);
        size_t rk = r[tall[c]];
        double *u = malloc(I * (rk ? rk : 1) * sizeof(double)), worst = 0;
        if (h) mct_hosvd_factor(h, tall[c], u);
        for (size_t a = 0; h && a < rk; a++)
            for (size_t e = 0; e < rk; e++) {
                long double sum = 0;
                for (size_t i = 0; i < I; i++) sum += (long double)u[i * rk + a] * u[i * rk + e];
                worst = fmax(worst, fabs((double)(sum - (a == e))));
            }
        CHECK(h && rk == K && worst < 5e-15, "tall factor %d (rank %zu): |U^T U - I| = %.2e", c, rk,
              worst);
        mct_hosvd_destroy(h);
        free(g);
        free(v);
        free(x);
        free(u);
    }
}

/* An order-1 tensor (a vector: its one mode is tall) and an order-2 one: core +-|x| */
static void low_orders(mct_context *ctx) {
    double x[5] = {3, -4, 0, 0, 0}, z = 0, *y = rand_array(120);
    const size_t s1[1] = {5}, s2[2] = {40, 3};
    mct_hosvd *h = NULL;
    CHECK_OK(ctx, mct_hosvd_compute(ctx, x, s1, 1, NULL, &h));
    if (h) mct_hosvd_core(h, &z);
    CHECK(fabs(fabs(z) - 5) < 1e-14, "order 1: core %g, want +-5", z);
    mct_hosvd_destroy(h);
    h = NULL;
    CHECK_OK(ctx, mct_hosvd_compute(ctx, y, s2, 2, NULL, &h));
    mct_hosvd_destroy(h);
    free(y);
}

/* truncation by rank and by tolerance on a tensor of known multilinear rank (2, 3, 2) */
static void truncation(mct_context *ctx) {
    const size_t shape[3] = {7, 5, 40}, r0[3] = {2, 3, 2};
    double *g = rand_array(12), *a = rand_array(14), *b = rand_array(15), *c = rand_array(80);
    double *x = calloc(prod(shape, 3), sizeof(double));
    for (size_t i = 0; i < 7; i++)
        for (size_t j = 0; j < 5; j++)
            for (size_t t = 0; t < 40; t++) {
                double s = 0;
                for (size_t p = 0; p < 2; p++)
                    for (size_t q = 0; q < 3; q++)
                        for (size_t w = 0; w < 2; w++)
                            s +=
                                g[(p * 3 + q) * 2 + w] * a[i * 2 + p] * b[j * 3 + q] * c[t * 2 + w];
                x[(i * 5 + j) * 40 + t] = s;
            }
    mct_hosvd_options o = mct_hosvd_options_default();
    o.method = MCT_FACTOR_SVD;
    mct_hosvd *h = NULL;
    CHECK_OK(ctx, mct_hosvd_compute(ctx, x, shape, 3, &o, &h));
    size_t r[3] = {0};
    mct_hosvd_ranks(h, r);
    CHECK(memcmp(r, r0, sizeof r) == 0, "numerical rank (%zu,%zu,%zu), want (2,3,2)", r[0], r[1],
          r[2]);
    double *xh = malloc(prod(shape, 3) * sizeof(double));
    CHECK_OK(ctx, mct_hosvd_reconstruct(ctx, h, xh));
    CHECK(rel_err(xh, x, prod(shape, 3)) < 1e-12, "low-rank reconstruction");
    mct_hosvd_destroy(h);
    h = NULL;
    size_t want[3] = {1, 2, 1};
    o.rank = want;
    CHECK_OK(ctx, mct_hosvd_compute(ctx, x, shape, 3, &o, &h));
    mct_hosvd_ranks(h, r);
    CHECK(r[0] == 1 && r[1] == 2 && r[2] == 1, "requested rank");
    mct_hosvd_destroy(h);
    h = NULL;
    o.rank = NULL;
    o.tol = 0.5; /* keeps only values above half the largest */
    CHECK_OK(ctx, mct_hosvd_compute(ctx, x, shape, 3, &o, &h));
    for (size_t n = 0; n < 3 && h; n++) {
        double sv[64];
        size_t cnt;
        mct_hosvd_singular_values(h, n, sv, &cnt);
        size_t expect = 0;
        while (expect < cnt && sv[expect] > 0.5 * sv[0]) expect++;
        mct_hosvd_ranks(h, r);
        CHECK(r[n] == expect, "tol rank of mode %zu: %zu, want %zu", n, r[n], expect);
    }
    mct_hosvd_destroy(h);
    free(g);
    free(a);
    free(b);
    free(c);
    free(x);
    free(xh);
}

/* h of s x equals h of x (the reference, at scale 1) with the singular values and the core
 * times s: the same ranks, singular values and core to 1e-12 relative, factors to 1e-10 */
static void scaled_like(mct_context *ctx, const double *x, const size_t *shape, size_t order,
                        mct_factor_method method, double s, const char *name) {
    size_t total = prod(shape, order);
    double *xs = malloc(total * sizeof(double));
    for (size_t e = 0; e < total; e++) xs[e] = x[e] * s;
    mct_hosvd_options o = mct_hosvd_options_default(), ref = o;
    o.method = method;
    ref.method = MCT_FACTOR_SVD;
    mct_hosvd *h = NULL, *hr = NULL;
    CHECK_OK(ctx, mct_hosvd_compute(ctx, xs, shape, order, &o, &h));
    CHECK_OK(ctx, mct_hosvd_compute(ctx, x, shape, order, &ref, &hr));
    if (!h || !hr) goto done;
    size_t r[MCT_MAX_ORDER], rr[MCT_MAX_ORDER];
    mct_hosvd_ranks(h, r);
    mct_hosvd_ranks(hr, rr);
    CHECK(memcmp(r, rr, order * sizeof(size_t)) == 0, "%s at %g: ranks differ (mode 0: %zu vs %zu)",
          name, s, r[0], rr[0]);
    if (memcmp(r, rr, order * sizeof(size_t)) != 0) goto done;
    for (size_t n = 0; n < order; n++) {
        double a[4096], b[4096];
        size_t ca, cb, keep = r[n];
        mct_hosvd_singular_values(h, n, a, &ca);
        mct_hosvd_singular_values(hr, n, b, &cb);
        for (size_t c = 0; c < keep; c++) a[c] /= s;
        CHECK(ca == cb && rel_err(a, b, keep) < 1e-12,
              "%s at %g: singular values of mode %zu (%.3g)", name, s, n, rel_err(a, b, keep));
        double *ua = malloc(shape[n] * r[n] * sizeof(double));
        double *ub = malloc(shape[n] * r[n] * sizeof(double));
        mct_hosvd_factor(h, n, ua);
        mct_hosvd_factor(hr, n, ub);
        CHECK(rel_err(ua, ub, shape[n] * r[n]) < 1e-10, "%s at %g: factor %zu (%.3g)", name, s, n,
              rel_err(ua, ub, shape[n] * r[n]));
        free(ua);
        free(ub);
    }
    size_t cs = prod(r, order);
    double *za = malloc(cs * sizeof(double)), *zb = malloc(cs * sizeof(double));
    mct_hosvd_core(h, za);
    mct_hosvd_core(hr, zb);
    for (size_t c = 0; c < cs; c++) za[c] /= s;
    CHECK(rel_err(za, zb, cs) < 1e-12, "%s at %g: core (%.3g)", name, s, rel_err(za, zb, cs));
    free(za);
    free(zb);
    double *xh = malloc(total * sizeof(double));
    CHECK_OK(ctx, mct_hosvd_reconstruct(ctx, h, xh));
    CHECK(rel_err(xh, xs, total) < 1e-12, "%s at %g: reconstruction (%.3g)", name, s,
          rel_err(xh, xs, total));
    free(xh);
done:
    mct_hosvd_destroy(h);
    mct_hosvd_destroy(hr);
    free(xs);
}

/* Scales from 1e-300 to 1e300 (issue 14): every method, a random and a low-rank tensor, a
 * tall T mode as in a database; where the result cannot be represented, an error. */
static void scales(mct_context *ctx) {
    const size_t s1[3] = {10, 3, 180}, s2[3] = {7, 5, 40}, s3[3] = {4, 3, 200};
    double *x1 = rand_array(prod(s1, 3)), *x3 = rand_array(prod(s3, 3));
    double *x2 = calloc(prod(s2, 3), sizeof(double)); /* multilinear rank (2, 3, 2) */
    double *g = rand_array(12), *a = rand_array(14), *b = rand_array(15), *c = rand_array(80);
    for (size_t i = 0; i < 7; i++)
        for (size_t j = 0; j < 5; j++)
            for (size_t t = 0; t < 40; t++)
                for (size_t p = 0; p < 2; p++)
                    for (size_t q = 0; q < 3; q++)
                        for (size_t w = 0; w < 2; w++)
                            x2[(i * 5 + j) * 40 + t] +=
                                g[(p * 3 + q) * 2 + w] * a[i * 2 + p] * b[j * 3 + q] * c[t * 2 + w];
    const double sc[] = {1e-300, 1e-200, 1e-150, 1e-20, 1.0, 1e20, 1e150, 1e200, 1e300};
    const mct_factor_method m[2] = {MCT_FACTOR_AUTO, MCT_FACTOR_SVD};
    for (size_t k = 0; k < sizeof sc / sizeof sc[0]; k++)
        for (int q = 0; q < 2; q++) {
            const char *nm = q ? "svd" : "auto";
            char buf[64];
            snprintf(buf, sizeof buf, "scaled 10x3x180/%s", nm);
            scaled_like(ctx, x1, s1, 3, m[q], sc[k], buf);
            snprintf(buf, sizeof buf, "scaled rank-(2,3,2) 7x5x40/%s", nm);
            scaled_like(ctx, x2, s2, 3, m[q], sc[k], buf);
            snprintf(buf, sizeof buf, "scaled 4x3x200/%s", nm);
            scaled_like(ctx, x3, s3, 3, m[q], sc[k], buf);
        }
    /* method GRAM at every scale: the same ranks and values as at scale 1 (its own accuracy) */
    mct_hosvd_options og = mct_hosvd_options_default();
    og.method = MCT_FACTOR_GRAM;
    mct_hosvd *h1 = NULL;
    CHECK_OK(ctx, mct_hosvd_compute(ctx, x2, s2, 3, &og, &h1));
    size_t n2 = prod(s2, 3);
    double *xs = malloc(n2 * sizeof(double));
    for (size_t k = 0; k < sizeof sc / sizeof sc[0] && h1; k++) {
        for (size_t e = 0; e < n2; e++) xs[e] = x2[e] * sc[k];
        mct_hosvd *h = NULL;
        CHECK_OK(ctx, mct_hosvd_compute(ctx, xs, s2, 3, &og, &h));
        size_t r[3] = {0}, r1[3];
        mct_hosvd_ranks(h, r);
        mct_hosvd_ranks(h1, r1);
        CHECK(memcmp(r, r1, sizeof r) == 0 && r[0] == 2 && r[1] == 3 && r[2] == 2,
              "gram at %g: rank (%zu, %zu, %zu), want (2, 3, 2)", sc[k], r[0], r[1], r[2]);
        double *xh = malloc(n2 * sizeof(double));
        CHECK_OK(ctx, mct_hosvd_reconstruct(ctx, h, xh));
        CHECK(rel_err(xh, xs, n2) < 1e-10, "gram at %g: reconstruction %.3g", sc[k],
              rel_err(xh, xs, n2));
        free(xh);
        mct_hosvd_destroy(h);
    }
    mct_hosvd_destroy(h1);
    /* values past the range of doubles: an error, never a silent inf */
    const size_t s4[3] = {4, 4, 4};
    double big[64], bad[64];
    for (size_t e = 0; e < 64; e++) big[e] = bad[e] = 1.5e308;
    bad[5] = NAN;
    mct_hosvd *h = NULL;
    EXPECT(mct_hosvd_compute(ctx, big, s4, 3, NULL, &h), MCT_ERR_OVERFLOW);
    CHECK(h == NULL, "overflow: no handle");
    EXPECT(mct_hosvd_compute(ctx, bad, s4, 3, NULL, &h), MCT_ERR_INVALID_ARG);
    free(xs);
    free(x1);
    free(x2);
    free(x3);
    free(g);
    free(a);
    free(b);
    free(c);
}

int main(void) {
    mct_context *ctx = test_context();
    const size_t s1[] = {10, 3, 180}, s2[] = {1, 7, 5}, s3[] = {13, 11, 3}, s4[] = {2, 3, 5, 7};
    const size_t s5[] = {3, 2, 60}, s6[] = {60, 2, 3}, s7[] = {2, 40, 3};
    const mct_factor_method m[3] = {MCT_FACTOR_AUTO, MCT_FACTOR_GRAM, MCT_FACTOR_SVD};
    const char *names[3] = {"auto", "gram", "svd"};
    /* both routes on this device: the host's OpenBLAS (a CPU device's default) and OpenCL */
    const char *routes[2] = {"host", "device"};
    for (int rt = 0; rt < 2; rt++) {
        setenv("MCT_HOSVD_ROUTE", routes[rt], 1);
        rng_seed(7);
        for (int k = 0; k < 3; k++) {
            char buf[96];
            const size_t *shapes[7] = {s1, s2, s3, s4, s5, s6, s7};
            const size_t orders[7] = {3, 3, 3, 4, 3, 3, 3};
            for (int q = 0; q < 7; q++) {
                snprintf(buf, sizeof buf, "%s: %zux%zux%zu%s/%s", routes[rt], shapes[q][0],
                         shapes[q][1], shapes[q][2], orders[q] == 4 ? "x7" : "", names[k]);
                check(ctx, shapes[q], orders[q], m[k], buf);
            }
        }
        routes_agree(ctx);
        compressed_route(ctx);
        tall_orthonormal(ctx);
        low_orders(ctx);
        truncation(ctx);
        scales(ctx);
    }
    unsetenv("MCT_HOSVD_ROUTE");
    mct_context_destroy(ctx);
    return test_report("test_hosvd");
}
