/* test_multilinear.c - the multilinear recognizer and projection (lib/multilinear.c): each
 * against a naive loop on random data, exact recoveries, synthesis, and every error path. */
#include "testutil.h"

static mct_context *ctx;

/* ---- naive helpers --------------------------------------------------------------------------- */

/* Solve the n x n system a x = b in place by Gaussian elimination with partial pivoting. */
static void gauss_solve(double *a, double *b, size_t n) {
    for (size_t c = 0; c < n; c++) {
        size_t piv = c;
        for (size_t r = c + 1; r < n; r++)
            if (fabs(a[r * n + c]) > fabs(a[piv * n + c])) piv = r;
        for (size_t k = 0; k < n; k++) {
            double t = a[c * n + k];
            a[c * n + k] = a[piv * n + k];
            a[piv * n + k] = t;
        }
        double t = b[c];
        b[c] = b[piv];
        b[piv] = t;
        for (size_t r = c + 1; r < n; r++) {
            double f = a[r * n + c] / a[c * n + c];
            for (size_t k = c; k < n; k++) a[r * n + k] -= f * a[c * n + k];
            b[r] -= f * b[c];
        }
    }
    for (size_t c = n; c-- > 0;) {
        double v = b[c];
        for (size_t k = c + 1; k < n; k++) v -= a[c * n + k] * b[k];
        b[c] = v / a[c * n + c];
    }
}

typedef struct {
    size_t m, n, t, r[3];
    double *u1, *u2, *u3, *z;
} model;

static void model_get(mct_multilinear *ml, size_t m, size_t n, size_t t, model *md) {
    md->m = m;
    md->n = n;
    md->t = t;
    mct_multilinear_ranks(ml, md->r);
    md->u1 = malloc(m * md->r[0] * sizeof(double));
    md->u2 = malloc(n * md->r[1] * sizeof(double));
    md->u3 = malloc(t * md->r[2] * sizeof(double));
    md->z = malloc(md->r[0] * md->r[1] * md->r[2] * sizeof(double));
    CHECK_OK(ctx, mct_multilinear_factor(ml, 0, md->u1));
    CHECK_OK(ctx, mct_multilinear_factor(ml, 1, md->u2));
    CHECK_OK(ctx, mct_multilinear_factor(ml, 2, md->u3));
    CHECK_OK(ctx, mct_multilinear_core(ml, md->z));
}

static void model_free(model *md) {
    free(md->u1);
    free(md->u2);
    free(md->u3);
    free(md->z);
}

/* B_a (T x r1) = Z x2 U2[a,:] x3 U3, by the definition */
static void naive_basis(const model *md, size_t a, double *b) {
    size_t r1 = md->r[0], r2 = md->r[1], r3 = md->r[2];
    for (size_t s = 0; s < md->t; s++)
        for (size_t i = 0; i < r1; i++) {
            double v = 0;
            for (size_t k = 0; k < r2; k++)
                for (size_t c = 0; c < r3; c++)
                    v += md->z[(i * r2 + k) * r3 + c] * md->u2[a * r2 + k] * md->u3[s * r3 + c];
            b[s * r1 + i] = v;
        }
}

/* ---- multilinear vs naive -------------------------------------------------------------------- */

static void multilinear_naive(size_t m, size_t n, size_t t, size_t nq, const size_t *rank,
                              double ridge, const char *what) {
    double *d = rand_array(m * n * t), *q = rand_array(nq * t);
    mct_multilinear_options o = mct_multilinear_options_default();
    if (rank) memcpy(o.rank, rank, sizeof o.rank);
    o.ridge = ridge;
    mct_multilinear *ml = NULL;
    CHECK_OK(ctx, mct_multilinear_create(ctx, d, m, n, t, &o, &ml));
    if (!ml) return;
    model md;
    model_get(ml, m, n, t, &md);
    size_t r1 = md.r[0];
    double *res = malloc(nq * n * sizeof(double)), *sig = malloc(nq * n * r1 * sizeof(double));
    size_t *best = malloc(2 * nq * sizeof(size_t));
    CHECK_OK(ctx, mct_multilinear_recognize(ml, q, nq, res, sig, best));
    double zz = dot(md.z, md.z, r1 * md.r[1] * md.r[2]), lam = ridge * zz / ((double)n * r1);
    double *b = malloc(t * r1 * sizeof(double)), *g = malloc(r1 * r1 * sizeof(double));
    double *p = malloc(r1 * sizeof(double));
    double werr_r = 0, werr_p = 0;
    for (size_t a = 0; a < n; a++) {
        naive_basis(&md, a, b);
        for (size_t k = 0; k < nq; k++) {
            const double *dq = q + k * t;
            for (size_t i = 0; i < r1; i++) {
                for (size_t j = 0; j < r1; j++) {
                    double v = 0;
                    for (size_t s = 0; s < t; s++) v += b[s * r1 + i] * b[s * r1 + j];
                    g[i * r1 + j] = v + (i == j ? lam : 0.0);
                }
                double v = 0;
                for (size_t s = 0; s < t; s++) v += b[s * r1 + i] * dq[s];
                p[i] = v;
            }
            gauss_solve(g, p, r1);
            double rr = 0;
            for (size_t s = 0; s < t; s++) {
                double v = dq[s];
                for (size_t i = 0; i < r1; i++) v -= b[s * r1 + i] * p[i];
                rr += v * v;
            }
            double dd = dot(dq, dq, t), er = fabs(rr - res[k * n + a]) / dd;
            double ep = rel_err(sig + (k * n + a) * r1, p, r1);
            if (er > werr_r) werr_r = er;
            if (ep > werr_p) werr_p = ep;
        }
    }
    /* argmin and the nearest U1 row, naive */
    for (size_t k = 0; k < nq; k++) {
        size_t ja = 0;
        for (size_t a = 1; a < n; a++)
            if (res[k * n + a] < res[k * n + ja]) ja = a;
        size_t ip = 0;
        double bd = INFINITY;
        for (size_t i = 0; i < m; i++) {
            double dist = 0;
            for (size_t c = 0; c < r1; c++) {
                double v = sig[(k * n + ja) * r1 + c] - md.u1[i * r1 + c];
                dist += v * v;
            }
            if (dist < bd) bd = dist, ip = i;
        }
        CHECK(best[2 * k] == ip && best[2 * k + 1] == ja, "%s: best (%zu, %zu) vs (%zu, %zu)", what,
              best[2 * k], best[2 * k + 1], ip, ja);
    }
    CHECK(werr_r <= 1e-10, "%s: residuals vs naive %.3g > 1e-10 (relative to |d|^2)", what, werr_r);
    CHECK(werr_p <= 1e-8, "%s: signatures vs naive %.3g > 1e-8", what, werr_p);
    printf("%-44s ranks (%zu,%zu,%zu): residual %.1e, signature %.1e\n", what, md.r[0], md.r[1],
           md.r[2], werr_r, werr_p);
    free(b);
    free(g);
    free(p);
    free(res);
    free(sig);
    free(best);
    model_free(&md);
    mct_multilinear_destroy(ml);
    free(d);
    free(q);
}

/* Projection vs naive: R from the normal equations of Z_(3), v by power iteration on R^T R. */
static void projection_naive(size_t m, size_t n, size_t t, size_t nq, const char *what) {
    double *d = rand_array(m * n * t), *q = rand_array(nq * t);
    mct_multilinear *ml = NULL;
    CHECK_OK(ctx, mct_multilinear_create(ctx, d, m, n, t, NULL, &ml));
    if (!ml) return;
    model md;
    model_get(ml, m, n, t, &md);
    size_t r1 = md.r[0], r2 = md.r[1], r3 = md.r[2], K = r1 * r2;
    double *as = malloc(nq * n * sizeof(double)), *ps = malloc(nq * m * sizeof(double));
    double *pv = malloc(nq * r1 * sizeof(double)), *av = malloc(nq * r2 * sizeof(double));
    size_t *best = malloc(2 * nq * sizeof(size_t));
    CHECK_OK(ctx, mct_multilinear_project(ml, q, nq, as, ps, pv, av, best));
    double *g = malloc(r3 * r3 * sizeof(double)), *y = malloc(r3 * sizeof(double));
    double *rm = malloc(K * sizeof(double)), *v = malloc(r2 * sizeof(double));
    double *u = malloc(r1 * sizeof(double)), *v2 = malloc(r2 * sizeof(double));
    double werr = 0;
    for (size_t k = 0; k < nq; k++) {
        /* y = U3^T d; w = (Z3 Z3^T)^-1 y; R = Z3^T w (Z3 has full row rank here) */
        for (size_t c = 0; c < r3; c++) {
            double s = 0;
            for (size_t e = 0; e < t; e++) s += md.u3[e * r3 + c] * q[k * t + e];
            y[c] = s;
            for (size_t c2 = 0; c2 < r3; c2++) {
                double gg = 0;
                for (size_t e = 0; e < K; e++) gg += md.z[e * r3 + c] * md.z[e * r3 + c2];
                g[c * r3 + c2] = gg;
            }
        }
        gauss_solve(g, y, r3);
        for (size_t e = 0; e < K; e++) rm[e] = dot(md.z + e * r3, y, r3);
        for (size_t j = 0; j < r2; j++) v[j] = 1.0 + 0.01 * (double)j;
        for (int it = 0; it < 3000; it++) {
            for (size_t i = 0; i < r1; i++) u[i] = dot(rm + i * r2, v, r2);
            for (size_t j = 0; j < r2; j++) {
                double s = 0;
                for (size_t i = 0; i < r1; i++) s += rm[i * r2 + j] * u[i];
                v2[j] = s;
            }
            double nv = sqrt(dot(v2, v2, r2));
            for (size_t j = 0; j < r2; j++) v[j] = v2[j] / nv;
        }
        for (size_t i = 0; i < r1; i++) u[i] = dot(rm + i * r2, v, r2); /* s u */
        for (size_t j = 0; j < n; j++) {
            const double *row = md.u2 + j * r2;
            double c = fabs(dot(row, v, r2)) / sqrt(dot(row, row, r2));
            if (fabs(c - as[k * n + j]) > werr) werr = fabs(c - as[k * n + j]);
        }
        double nu = sqrt(dot(u, u, r1));
        for (size_t i = 0; i < m; i++) {
            double c = fabs(dot(md.u1 + i * r1, u, r1)) / nu /
                       sqrt(dot(md.u1 + i * r1, md.u1 + i * r1, r1));
            if (fabs(c - ps[k * m + i]) > werr) werr = fabs(c - ps[k * m + i]);
        }
        /* person action^T reproduces s u v^T (sign-free) */
        double e2 = 0, n2 = 0;
        for (size_t i = 0; i < r1; i++)
            for (size_t j = 0; j < r2; j++) {
                double a = pv[k * r1 + i] * av[k * r2 + j], b = u[i] * v[j];
                e2 += (a - b) * (a - b);
                n2 += b * b;
            }
        if (sqrt(e2 / n2) > werr) werr = sqrt(e2 / n2);
        size_t ja = 0, ip = 0;
        for (size_t j = 1; j < n; j++)
            if (as[k * n + j] > as[k * n + ja]) ja = j;
        for (size_t i = 1; i < m; i++)
            if (ps[k * m + i] > ps[k * m + ip]) ip = i;
        CHECK(best[2 * k] == ip && best[2 * k + 1] == ja, "%s: best is the argmax", what);
        CHECK(dot(md.u2 + ja * r2, av + k * r2, r2) >= 0, "%s: action sign", what);
    }
    CHECK(werr <= 1e-10, "%s: projection vs naive %.3g > 1e-10", what, werr);
    printf("%-44s ranks (%zu,%zu,%zu): cosines and s u v^T %.1e\n", what, r1, r2, r3, werr);
    free(g);
    free(y);
    free(rm);
    free(v);
    free(u);
    free(v2);
    free(as);
    free(ps);
    free(pv);
    free(av);
    free(best);
    model_free(&md);
    mct_multilinear_destroy(ml);
    free(d);
    free(q);
}

/* ---- exact recoveries ------------------------------------------------------------------------ */

static void multilinear_exact(void) {
    size_t m = 4, n = 3, t = 40;
    double *d = rand_array(m * n * t);
    mct_multilinear_options o = mct_multilinear_options_default();
    o.ridge = 0;
    mct_multilinear *ml = NULL;
    CHECK_OK(ctx, mct_multilinear_create(ctx, d, m, n, t, &o, &ml));
    if (!ml) return;
    model md;
    model_get(ml, m, n, t, &md);
    size_t r1 = md.r[0], r2 = md.r[1];
    CHECK(md.r[0] == m && md.r[1] == n && md.r[2] == m * n, "full ranks (%zu,%zu,%zu)", md.r[0],
          md.r[1], md.r[2]);
    /* every database motion returns its own cell, residual ~0 and signature U1[i,:] */
    double res[3], sig[3 * 4], as[3], ps[4], pv[4], av[3];
    size_t best[2];
    int own = 1, ownp = 1;
    double wres = 0, wsig = 0;
    for (size_t i = 0; i < m; i++)
        for (size_t a = 0; a < n; a++) {
            const double *q = d + (i * n + a) * t;
            CHECK_OK(ctx, mct_multilinear_recognize(ml, q, 1, res, sig, best));
            own &= best[0] == i && best[1] == a;
            double r = res[a] / dot(q, q, t), e = rel_err(sig + a * r1, md.u1 + i * r1, r1);
            if (r > wres) wres = r;
            if (e > wsig) wsig = e;
            CHECK_OK(ctx, mct_multilinear_project(ml, q, 1, as, ps, pv, av, best));
            ownp &=
                best[0] == i && best[1] == a && fabs(as[a] - 1) < 1e-10 && fabs(ps[i] - 1) < 1e-10;
        }
    CHECK(own, "multilinear: every database motion returns its own cell");
    CHECK(ownp, "projection: every database motion returns its own cell, cosines 1");
    CHECK(wres < 1e-20, "own-cell residual %.3g (relative to |d|^2)", wres);
    CHECK(wsig < 1e-10, "own-cell signature vs U1[i,:] %.3g", wsig);
    /* a new person: d = Z x1 p x2 U2[a] x3 U3 is action a, residual ~0, signature p */
    double p[4], syn[40];
    for (size_t a = 0; a < n; a++) {
        for (size_t b = 0; b < r1; b++) p[b] = rng_uniform();
        CHECK_OK(ctx, mct_multilinear_synthesize(ml, p, &a, 1, syn));
        /* naive synthesis */
        double *bb = malloc(t * r1 * sizeof(double)), e = 0;
        naive_basis(&md, a, bb);
        for (size_t s = 0; s < t; s++) {
            double v = dot(bb + s * r1, p, r1);
            if (fabs(v - syn[s]) > e) e = fabs(v - syn[s]);
        }
        free(bb);
        CHECK(e < 1e-12, "synthesis vs naive %.3g", e);
        CHECK_OK(ctx, mct_multilinear_recognize(ml, syn, 1, res, sig, best));
        CHECK(best[1] == a, "synthesized action %zu recognized as %zu", a, best[1]);
        CHECK(res[a] / dot(syn, syn, t) < 1e-20, "synthesized residual %.3g", res[a]);
        CHECK(rel_err(sig + a * r1, p, r1) < 1e-10, "signature recovers p: %.3g",
              rel_err(sig + a * r1, p, r1));
        CHECK_OK(ctx, mct_multilinear_project(ml, syn, 1, as, ps, pv, av, best));
        double cp = fabs(dot(pv, p, r1)) / sqrt(dot(pv, pv, r1) * dot(p, p, r1));
        CHECK(best[1] == a && fabs(as[a] - 1) < 1e-10 && fabs(cp - 1) < 1e-10,
              "projection of a synthesized action %zu: %zu, cos %.15f, person cos %.15f", a,
              best[1], as[a], cp);
        /* person action^T = p U2[a]^T exactly */
        double e2 = 0;
        for (size_t b = 0; b < r1; b++)
            for (size_t k = 0; k < r2; k++) {
                double v = pv[b] * av[k] - p[b] * md.u2[a * r2 + k];
                e2 = fabs(v) > e2 ? fabs(v) : e2;
            }
        CHECK(e2 < 1e-10, "projection recovers p U2[a]^T: %.3g", e2);
    }
    /* the default ridge shrinks the signature by about 1e-6 only */
    mct_multilinear *ml2 = NULL;
    CHECK_OK(ctx, mct_multilinear_create(ctx, d, m, n, t, NULL, &ml2));
    size_t a0 = 1;
    CHECK_OK(ctx, mct_multilinear_synthesize(ml, p, &a0, 1, syn));
    CHECK_OK(ctx, mct_multilinear_recognize(ml2, syn, 1, res, sig, best));
    CHECK(best[1] == a0 && rel_err(sig + a0 * r1, p, r1) < 1e-4,
          "default ridge: action %zu, signature %.3g", best[1], rel_err(sig + a0 * r1, p, r1));
    mct_multilinear_destroy(ml2);
    /* truncated ranks keep the own cell for a database motion (low-noise data) */
    model_free(&md);
    mct_multilinear_destroy(ml);
    free(d);
}

/* ---- error paths ----------------------------------------------------------------------------- */

static void errors(void) {
    size_t m = 3, n = 2, t = 8;
    double *d = rand_array(m * n * t), q[16], out[64], zeros[48] = {0};
    size_t best[8];
    mct_multilinear *ml = (mct_multilinear *)&ml; /* must be reset to NULL on failure */
    mct_multilinear_options o = mct_multilinear_options_default();
    EXPECT(mct_multilinear_create(NULL, d, m, n, t, NULL, &ml), MCT_ERR_INVALID_ARG);
    EXPECT(mct_multilinear_create(ctx, d, m, n, t, NULL, NULL), MCT_ERR_INVALID_ARG);
    EXPECT(mct_multilinear_create(ctx, NULL, m, n, t, NULL, &ml), MCT_ERR_INVALID_ARG);
    CHECK(ml == NULL, "out is NULL after a failure");
    EXPECT(mct_multilinear_create(ctx, d, m, 0, t, NULL, &ml), MCT_ERR_INVALID_ARG);
    CHECK(strstr(mct_context_last_error(ctx), "shape[1] is 0") != NULL, "names the zero: %s",
          mct_context_last_error(ctx));
    EXPECT(mct_multilinear_create(ctx, zeros, m, n, t, NULL, &ml), MCT_ERR_INVALID_ARG);
    o.rank[0] = 4; /* mode 1 has M = 3 */
    EXPECT(mct_multilinear_create(ctx, d, m, n, t, &o, &ml), MCT_ERR_RANK);
    CHECK(strstr(mct_context_last_error(ctx), "rank[0]") != NULL, "names the rank: %s",
          mct_context_last_error(ctx));
    o = mct_multilinear_options_default();
    o.rank[2] = 7; /* at most M N = 6 */
    EXPECT(mct_multilinear_create(ctx, d, m, n, t, &o, &ml), MCT_ERR_RANK);
    o = mct_multilinear_options_default();
    o.ridge = -1;
    EXPECT(mct_multilinear_create(ctx, d, m, n, t, &o, &ml), MCT_ERR_INVALID_ARG);
    CHECK(strstr(mct_context_last_error(ctx), "ridge") != NULL, "names ridge: %s",
          mct_context_last_error(ctx));
    o.ridge = NAN;
    EXPECT(mct_multilinear_create(ctx, d, m, n, t, &o, &ml), MCT_ERR_INVALID_ARG);
    o = mct_multilinear_options_default();
    o.tol = 1;
    EXPECT(mct_multilinear_create(ctx, d, m, n, t, &o, &ml), MCT_ERR_INVALID_ARG);
    d[5] = NAN;
    EXPECT(mct_multilinear_create(ctx, d, m, n, t, NULL, &ml), MCT_ERR_INVALID_ARG);
    CHECK(strstr(mct_context_last_error(ctx), "D[0, 0, 5]") != NULL, "names the entry: %s",
          mct_context_last_error(ctx));
    d[5] = 0.5;
    o = mct_multilinear_options_default();
    o.rank[0] = 2;
    o.rank[1] = 1;
    o.rank[2] = 2;
    CHECK_OK(ctx, mct_multilinear_create(ctx, d, m, n, t, &o, &ml));
    size_t rk[3];
    mct_multilinear_ranks(ml, rk);
    CHECK(rk[0] == 2 && rk[1] == 1 && rk[2] == 2, "requested ranks kept (%zu,%zu,%zu)", rk[0],
          rk[1], rk[2]);
    for (int k = 0; k < 16; k++) q[k] = rng_uniform();
    EXPECT(mct_multilinear_recognize(NULL, q, 1, out, NULL, best), MCT_ERR_INVALID_ARG);
    EXPECT(mct_multilinear_recognize(ml, NULL, 1, out, NULL, best), MCT_ERR_INVALID_ARG);
    EXPECT(mct_multilinear_recognize(ml, q, 0, out, NULL, best), MCT_ERR_INVALID_ARG);
    EXPECT(mct_multilinear_recognize(ml, q, 2, NULL, NULL, NULL), MCT_OK);
    EXPECT(mct_multilinear_project(NULL, q, 1, NULL, NULL, NULL, NULL, best), MCT_ERR_INVALID_ARG);
    EXPECT(mct_multilinear_project(ml, q, 0, NULL, NULL, NULL, NULL, best), MCT_ERR_INVALID_ARG);
    q[3] = INFINITY;
    EXPECT(mct_multilinear_recognize(ml, q, 1, out, NULL, best), MCT_ERR_INVALID_ARG);
    CHECK(strstr(mct_context_last_error(ctx), "queries[0, 3]") != NULL, "names the entry: %s",
          mct_context_last_error(ctx));
    EXPECT(mct_multilinear_project(ml, q, 1, NULL, NULL, NULL, NULL, best), MCT_ERR_INVALID_ARG);
    q[3] = 0;
    /* a query orthogonal to span(U3): defined, every cosine 0 */
    double zq[8] = {0}, as[2], ps[3];
    EXPECT(mct_multilinear_project(ml, zq, 1, as, ps, NULL, NULL, best), MCT_OK);
    CHECK(as[0] == 0 && as[1] == 0 && best[0] == 0 && best[1] == 0, "zero query: cosines 0");
    size_t bad_a = 2, ok_a = 1;
    EXPECT(mct_multilinear_synthesize(ml, q, &bad_a, 1, out), MCT_ERR_INVALID_ARG);
    EXPECT(mct_multilinear_synthesize(ml, NULL, &ok_a, 1, out), MCT_ERR_INVALID_ARG);
    EXPECT(mct_multilinear_synthesize(ml, q, &ok_a, 0, out), MCT_ERR_INVALID_ARG);
    EXPECT(mct_multilinear_factor(ml, 3, out), MCT_ERR_INVALID_ARG);
    EXPECT(mct_multilinear_core(NULL, out), MCT_ERR_INVALID_ARG);
    mct_multilinear_destroy(ml);
    mct_multilinear_destroy(NULL);

    free(d);
}

int main(void) {
    ctx = test_context();
    rng_seed(2024);
    const size_t r332[3] = {3, 3, 2}, r215[3] = {2, 1, 5};
    multilinear_naive(4, 3, 50, 5, NULL, 0.0, "multilinear 4x3x50, full ranks, ridge 0");
    multilinear_naive(4, 3, 50, 5, NULL, 1e-2, "multilinear 4x3x50, full ranks, ridge 1e-2");
    multilinear_naive(6, 5, 80, 4, r332, 1e-6, "multilinear 6x5x80, ranks (3,3,2)");
    multilinear_naive(5, 4, 30, 3, r215, 0.5, "multilinear 5x4x30, ranks (2,1,5), ridge .5");
    multilinear_naive(5, 4, 12, 3, NULL, 0.0, "multilinear T < M*N: 5x4x12");
    projection_naive(4, 3, 50, 5, "projection 4x3x50");
    projection_naive(3, 5, 40, 4, "projection 3x5x40");
    multilinear_exact();
    errors();
    mct_context_destroy(ctx);
    return test_report("test_multilinear");
}
