#define _POSIX_C_SOURCE 200809L /* clock_gettime */
/* recognize.c - the paper's recognizer: core substitution over all M*N cells.
 *
 * For a query d and every cell (i, j), the database D (M x N x T) with D_ij
 * replaced by d is decomposed again and its core Z' compared with the
 * database's core Z. docs/design.md gives the derivation; in short:
 *
 *  literal  a full HOSVD (LAPACK SVD of each unfolding) of every substituted
 *           tensor: O(M N T (M N)) per candidate. The reference.
 *  fast     the columns of every substituted tensor lie in span(U3) + span(d).
 *           With Q = [U3, rho/beta] (rho = d - U3 U3^T d, beta = |rho|), the
 *           substituted tensor is exactly Y x3 Q with Y the M x N x (r3+1)
 *           coordinate tensor, and the HOSVD of Y gives the HOSVD of the
 *           substituted tensor (U3' = Q P). So only U3^T d touches length T
 *           (one matrix product for a batch of queries). The T mode of Y is the
 *           database's coordinates C0 with row k replaced: an SVD update and
 *           downdate, solved in the singular-value domain by the secular
 *           equation (secular.c), O(K^2) per candidate; modes 1 and 2 come from
 *           the M x M and N x N Grams changed in one row. Two routes:
 *             downdate (host products, the default on a CPU device): the query
 *               appended to C0 once per query (an update), then each candidate
 *               deletes its cell's row (an inverted downdate); the database side
 *               is one SVD of C0: O(K r3^2) to build, O(K^2) memory;
 *             bases (device products): the SVD of C0 without row k precomputed
 *               for every k (O(K^4) to build, K r3 (r3 + K) doubles), each
 *               candidate one update; past a memory budget, the svd path.
 *           Then the cores: three products per candidate (OpenBLAS on the host,
 *           or batched OpenCL kernels) and the comparison. Nothing is squared
 *           (no Gram matrix of the T mode), so small singular values keep the
 *           accuracy of the literal path.
 *  svd      the same coordinates, three LAPACK SVDs of Y per candidate.
 *
 * Well-definedness (each has a test in tests/c/test_recognize.c):
 *  - ranks: the database's numerical ranks (rank_tol); the T-mode basis is thin,
 *    r3 <= min(T, M*N), never padded; every candidate is truncated to the same
 *    ranks, so Z and Z' have one shape;
 *  - signs: each column of a candidate's factors is flipped to agree with the
 *    database's column (sign of their inner product; kept when it is 0);
 *  - relative criterion: entries with |Z| <= floor * max|Z| are left out;
 *    frobenius: ||Z - Z'||_F / ||Z||_F. An all-zero database is rejected.
 */
#include "internal.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <cblas.h>
#include <lapacke.h>
#include <stdatomic.h>

struct mct_recognizer {
    mct_context *ctx;
    size_t m, n, t, k;
    mct_recognizer_options o;
    size_t r[3];
    double *d;   /* K x T, the database (literal path) */
    double *u1;  /* M x r1 */
    double *u2;  /* N x r2 */
    double *u3;  /* T x r3 */
    double *c0;  /* K x r3: c0[k, c] = <D_k, u3_c> */
    double *z;   /* r1 x r2 x r3 */
    double *inv; /* r1*r2*r3 weights of the relative criterion, or 1/||Z||_F */
    cl_mem u3t;  /* r3 x T on the device */
    cl_mem c0b, zb, invb;
    /* fast path (rank-one updates), set up by update_setup() */
    double *lk;      /* K x r3: singular values of C0 without its row k (zero-padded) */
    double *qk;      /* K x r3 x r3: its right singular vectors Q_k (columns) */
    double *gf;      /* K x K: C0 C0^T, the fibres' inner products */
    double *g1, *g2; /* M x M, N x N: the database's mode-1 and mode-2 Gram matrices */
    double *pk;      /* K x K x r3: C0 Q_k, every fibre in the basis of cell k's Q_k (host) */
    cl_mem pkb;      /* the same on the device (device products) */
    /* the downdate route (host products; no per-cell bases), set up by downdate_setup() */
    int downdate;
    double *vc; /* K x r3: C0 = Vc diag(sc) Wc^T */
    double *sc; /* r3 */
    double *wc; /* r3 x r3, row-major */
    double *u0; /* K: |row k of an orthonormal basis of C0's left null space| (0 if r3 = K) */
    double timing[4];
};

static double wall(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void mct_recognizer_timings(const mct_recognizer *r, double seconds[4]) {
    if (r && seconds) memcpy(seconds, r->timing, sizeof r->timing);
}

mct_recognizer_options mct_recognizer_options_default(void) {
    mct_recognizer_options o = {MCT_CRITERION_RELATIVE, MCT_PATH_FAST, MCT_PRODUCTS_AUTO, 1e-12,
                                1e-10};
    return o;
}

void mct_recognizer_destroy(mct_recognizer *r) {
    if (!r) return;
    free(r->d);
    free(r->u1);
    free(r->u2);
    free(r->u3);
    free(r->c0);
    free(r->z);
    free(r->inv);
    free(r->lk);
    free(r->qk);
    free(r->gf);
    free(r->g1);
    free(r->g2);
    free(r->pk);
    free(r->vc);
    free(r->sc);
    free(r->wc);
    free(r->u0);
    if (r->pkb) clReleaseMemObject(r->pkb);
    if (r->u3t) clReleaseMemObject(r->u3t);
    if (r->c0b) clReleaseMemObject(r->c0b);
    if (r->zb) clReleaseMemObject(r->zb);
    if (r->invb) clReleaseMemObject(r->invb);
    free(r);
}

void mct_recognizer_ranks(const mct_recognizer *r, size_t *rank) {
    if (r && rank) memcpy(rank, r->r, sizeof r->r);
}

static mct_status check_options(mct_context *ctx, const mct_recognizer_options *o) {
    if (o->criterion != MCT_CRITERION_RELATIVE && o->criterion != MCT_CRITERION_FROBENIUS)
        return mct_fail(ctx, MCT_ERR_INVALID_ARG, "recognizer: unknown criterion %d",
                        (int)o->criterion);
    if (o->path != MCT_PATH_FAST && o->path != MCT_PATH_LITERAL && o->path != MCT_PATH_SVD)
        return mct_fail(ctx, MCT_ERR_INVALID_ARG, "recognizer: unknown path %d", (int)o->path);
    if (o->products != MCT_PRODUCTS_AUTO && o->products != MCT_PRODUCTS_DEVICE &&
        o->products != MCT_PRODUCTS_HOST)
        return mct_fail(ctx, MCT_ERR_INVALID_ARG, "recognizer: unknown products %d",
                        (int)o->products);
    if (!(o->floor >= 0 && o->floor < 1))
        return mct_fail(ctx, MCT_ERR_INVALID_ARG, "recognizer: floor %g is not in [0, 1)",
                        o->floor);
    if (!(o->rank_tol >= 0 && o->rank_tol < 1))
        return mct_fail(ctx, MCT_ERR_INVALID_ARG, "recognizer: rank_tol %g is not in [0, 1)",
                        o->rank_tol);
    return MCT_OK;
}

mct_status mct_check_database(mct_context *ctx, const double *d, size_t m, size_t n, size_t t,
                              const char *fn) {
    double dmax = 0;
    for (size_t e = 0; e < m * n * t; e++) {
        if (!isfinite(d[e]))
            return mct_fail(ctx, MCT_ERR_INVALID_ARG, "%s: D[%zu, %zu, %zu] is not finite", fn,
                            e / (n * t), (e / t) % n, e % t);
        if (fabs(d[e]) > dmax) dmax = fabs(d[e]);
    }
    if (dmax == 0)
        return mct_fail(ctx, MCT_ERR_INVALID_ARG,
                        "%s: D (%zu x %zu x %zu) is all zeros: its core is empty", fn, m, n, t);
    return MCT_OK;
}

static mct_status update_setup(mct_recognizer *r);

mct_status mct_recognizer_create(mct_context *ctx, const double *d, size_t m, size_t n, size_t t,
                                 const mct_recognizer_options *opts, mct_recognizer **out) {
    if (!ctx) return MCT_ERR_INVALID_ARG;
    mct_clear_error(ctx);
    mct_status st = MCT_OK;
    mct_recognizer *r = NULL;
    mct_hosvd *h = NULL;
    double *u3t = NULL;
    const size_t shape[3] = {m, n, t};
    size_t total;
    MCT_CHECK(!out, MCT_ERR_INVALID_ARG, "mct_recognizer_create: out is NULL");
    *out = NULL;
    MCT_CHECK(!d, MCT_ERR_INVALID_ARG, "mct_recognizer_create: D is NULL");
    MCT_TRY(mct_check_shape(ctx, shape, 3, &total, "mct_recognizer_create: D (M x N x T)"));
    mct_recognizer_options o = opts ? *opts : mct_recognizer_options_default();
    MCT_TRY(check_options(ctx, &o));
    if (o.products == MCT_PRODUCTS_AUTO)
        o.products = ctx->info.is_cpu ? MCT_PRODUCTS_HOST : MCT_PRODUCTS_DEVICE;
    MCT_TRY(mct_check_database(ctx, d, m, n, t, "mct_recognizer_create"));
    r = calloc(1, sizeof *r);
    MCT_CHECK(!r, MCT_ERR_NOMEM, "mct_recognizer_create: calloc failed");
    r->ctx = ctx;
    r->m = m;
    r->n = n;
    r->t = t;
    r->k = m * n;
    r->o = o;
    r->d = malloc(total * sizeof(double));
    MCT_CHECK(!r->d, MCT_ERR_NOMEM, "mct_recognizer_create: malloc of D failed");
    memcpy(r->d, d, total * sizeof(double));

    mct_hosvd_options ho = mct_hosvd_options_default();
    ho.method = MCT_FACTOR_SVD;
    ho.tol = o.rank_tol > 0 ? o.rank_tol : 0;
    MCT_TRY(mct_hosvd_compute(ctx, d, shape, 3, &ho, &h));
    mct_hosvd_ranks(h, r->r);
    size_t r1 = r->r[0], r2 = r->r[1], r3 = r->r[2], L = r1 * r2 * r3;
    r->u1 = malloc(m * r1 * sizeof(double));
    r->u2 = malloc(n * r2 * sizeof(double));
    r->u3 = malloc(t * r3 * sizeof(double));
    r->z = malloc(L * sizeof(double));
    r->inv = malloc(L * sizeof(double));
    r->c0 = malloc(r->k * r3 * sizeof(double));
    u3t = malloc(t * r3 * sizeof(double));
    MCT_CHECK(!r->u1 || !r->u2 || !r->u3 || !r->z || !r->inv || !r->c0 || !u3t, MCT_ERR_NOMEM,
              "mct_recognizer_create: malloc failed");
    MCT_TRY(mct_hosvd_factor(h, 0, r->u1));
    MCT_TRY(mct_hosvd_factor(h, 1, r->u2));
    MCT_TRY(mct_hosvd_factor(h, 2, r->u3));
    MCT_TRY(mct_hosvd_core(h, r->z));
    double zmax = 0, zf = 0;
    for (size_t e = 0; e < L; e++) {
        if (fabs(r->z[e]) > zmax) zmax = fabs(r->z[e]);
        zf += r->z[e] * r->z[e];
    }
    if (o.criterion == MCT_CRITERION_FROBENIUS) {
        r->inv[0] = 1.0 / sqrt(zf);
    } else {
        for (size_t e = 0; e < L; e++)
            r->inv[e] = fabs(r->z[e]) > o.floor * zmax ? 1.0 / fabs(r->z[e]) : 0.0;
    }
    for (size_t c = 0; c < r3; c++)
        for (size_t s = 0; s < t; s++) u3t[c * t + s] = r->u3[s * r3 + c];
    /* C0 = D x3 U3^T: rows of D against rows of U3^T, on the device */
    cl_mem db = NULL;
    MCT_TRY(mct_buffer(ctx, total * sizeof(double), d, &db));
    st = mct_buffer(ctx, t * r3 * sizeof(double), u3t, &r->u3t);
    if (st == MCT_OK) st = mct_buffer(ctx, r->k * r3 * sizeof(double), NULL, &r->c0b);
    if (st == MCT_OK)
        st = mct_dev_contract_nt(ctx, db, r->k, 0, r->u3t, r3, 0, t, 1, 0, r->c0b, r3);
    if (st == MCT_OK) st = mct_read(ctx, r->c0b, r->k * r3 * sizeof(double), r->c0);
    clReleaseMemObject(db);
    if (st != MCT_OK) goto cleanup;
    MCT_TRY(mct_buffer(ctx, L * sizeof(double), r->z, &r->zb));
    MCT_TRY(mct_buffer(ctx, L * sizeof(double), r->inv, &r->invb));
    if (o.path == MCT_PATH_FAST) MCT_TRY(update_setup(r));
    *out = r;
    r = NULL;
cleanup:
    free(u3t);
    mct_hosvd_destroy(h);
    mct_recognizer_destroy(r);
    return st;
}

/* ---- shared by both paths ------------------------------------------------ */

/* cols of the row-major rows x cols matrix `a`; for factor column c of the new
 * decomposition (new: rows x kn), the sign that aligns it with old[:, c]. */
static double align_sign(const double *old, size_t ko, const double *nw, size_t kn, size_t rows,
                         size_t c) {
    double s = 0;
    for (size_t i = 0; i < rows; i++) s += old[i * ko + c] * nw[i * kn + c];
    return s < 0 ? -1.0 : 1.0;
}

static double compare_host(const mct_recognizer *r, const double *zn) {
    size_t L = r->r[0] * r->r[1] * r->r[2];
    double s = 0;
    if (r->o.criterion == MCT_CRITERION_FROBENIUS) {
        for (size_t e = 0; e < L; e++) s += (r->z[e] - zn[e]) * (r->z[e] - zn[e]);
        return sqrt(s) * r->inv[0];
    }
    for (size_t e = 0; e < L; e++) s += fabs(r->z[e] - zn[e]) * r->inv[e];
    return s;
}

/* ---- literal path ------------------------------------------------------- */

static mct_status literal_query(mct_recognizer *r, const double *q, double *scores) {
    mct_context *ctx = r->ctx;
    mct_status st = MCT_OK;
    size_t K = r->k, T = r->t, L = r->r[0] * r->r[1] * r->r[2];
    const size_t shape[3] = {r->m, r->n, r->t};
    const size_t dims[3] = {r->m, r->n, r->t};
    double *dp = malloc(K * T * sizeof(double)), *zn = malloc(L * sizeof(double));
    double *f[3] = {NULL, NULL, NULL}, *sign[3] = {NULL, NULL, NULL};
    const double *old[3] = {r->u1, r->u2, r->u3};
    mct_hosvd *h = NULL;
    MCT_CHECK(!dp || !zn, MCT_ERR_NOMEM, "literal path: malloc failed");
    for (int n = 0; n < 3; n++) {
        f[n] = malloc(dims[n] * r->r[n] * sizeof(double));
        sign[n] = malloc(r->r[n] * sizeof(double));
        MCT_CHECK(!f[n] || !sign[n], MCT_ERR_NOMEM, "literal path: malloc failed");
    }
    mct_hosvd_options ho = mct_hosvd_options_default();
    ho.method = MCT_FACTOR_SVD;
    ho.rank = r->r;
    for (size_t k = 0; k < K; k++) {
        memcpy(dp, r->d, K * T * sizeof(double));
        memcpy(dp + k * T, q, T * sizeof(double));
        MCT_TRY(mct_hosvd_compute(ctx, dp, shape, 3, &ho, &h));
        MCT_TRY(mct_hosvd_core(h, zn));
        for (int n = 0; n < 3; n++) {
            MCT_TRY(mct_hosvd_factor(h, (size_t)n, f[n]));
            for (size_t c = 0; c < r->r[n]; c++)
                sign[n][c] = align_sign(old[n], r->r[n], f[n], r->r[n], dims[n], c);
        }
        for (size_t a = 0, e = 0; a < r->r[0]; a++)
            for (size_t b = 0; b < r->r[1]; b++)
                for (size_t c = 0; c < r->r[2]; c++, e++) zn[e] *= sign[0][a] * sign[1][b] * sign[2][c];
        scores[k] = compare_host(r, zn);
        mct_hosvd_destroy(h);
        h = NULL;
    }
cleanup:
    mct_hosvd_destroy(h);
    free(dp);
    free(zn);
    for (int n = 0; n < 3; n++) {
        free(f[n]);
        free(sign[n]);
    }
    return st;
}

/* ---- fast paths ----------------------------------------------------------- */

/* Phase 0, the one pass over length T: for every query, its coordinates in
 * [U3, rho/beta] (cq, R = r3 + 1 entries, cq[r3] = beta), its inner products with
 * the database's fibres in those coordinates (gq = C0 cq, K entries, NULL: not
 * needed) and |cq|^2 (qq). */
static mct_status project_queries(mct_recognizer *r, const double *queries, size_t nq, double *cq,
                                  double *gq, double *qq) {
    mct_context *ctx = r->ctx;
    mct_status st = MCT_OK;
    size_t T = r->t, K = r->k, r3 = r->r[2], R = r3 + 1;
    cl_mem qb = NULL, pb = NULL;
    double *proj = malloc(nq * r3 * sizeof(double));
    MCT_CHECK(!proj, MCT_ERR_NOMEM, "mct_recognize: malloc for %zu queries failed", nq);
    if (r->o.products == MCT_PRODUCTS_HOST) {
        /* host products: the whole query stays on the host, and PoCL's worker threads
         * stay idle while the candidate loop's threads run */
        cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)nq, (int)r3, (int)T, 1.0,
                    queries, (int)T, r->u3, (int)r3, 0.0, proj, (int)r3);
    } else {
        MCT_TRY(mct_buffer(ctx, nq * T * sizeof(double), queries, &qb));
        MCT_TRY(mct_buffer(ctx, nq * r3 * sizeof(double), NULL, &pb));
        MCT_TRY(mct_dev_contract_nt(ctx, qb, nq, 0, r->u3t, r3, 0, T, 1, 0, pb, r3));
        MCT_TRY(mct_read(ctx, pb, nq * r3 * sizeof(double), proj));
    }
    for (size_t q = 0; q < nq; q++) {
        const double *d = queries + q * T;
        double *c = cq + q * R;
        double dd = 0, cc = 0;
        for (size_t s = 0; s < T; s++) dd += d[s] * d[s];
        for (size_t e = 0; e < r3; e++) {
            c[e] = proj[q * r3 + e];
            cc += c[e] * c[e];
        }
        double b2 = dd - cc;
        if (b2 < 1e-4 * dd) {
            /* d almost in span(U3): beta by cancellation would lose its digits, so form
             * rho = d - U3 c explicitly, with one re-orthogonalization (CGS2) */
            double *rho = malloc((T + r3) * sizeof(double)), *c2 = rho + T;
            MCT_CHECK(!rho, MCT_ERR_NOMEM, "mct_recognize: malloc failed");
            for (size_t s = 0; s < T; s++) {
                double v = d[s];
                for (size_t e = 0; e < r3; e++) v -= r->u3[s * r3 + e] * c[e];
                rho[s] = v;
            }
            for (size_t e = 0; e < r3; e++) c2[e] = 0;
            for (size_t s = 0; s < T; s++)
                for (size_t e = 0; e < r3; e++) c2[e] += r->u3[s * r3 + e] * rho[s];
            for (size_t s = 0; s < T; s++)
                for (size_t e = 0; e < r3; e++) rho[s] -= r->u3[s * r3 + e] * c2[e];
            for (size_t e = 0; e < r3; e++) c[e] += c2[e];
            double bb = 0;
            for (size_t s = 0; s < T; s++) bb += rho[s] * rho[s];
            free(rho);
            c[r3] = sqrt(bb);
        } else {
            c[r3] = sqrt(b2);
        }
        double n2 = 0;
        for (size_t e = 0; e < R; e++) n2 += c[e] * c[e];
        qq[q] = n2;
        if (gq)
            for (size_t cell = 0; cell < K; cell++) {
                double s = 0;
                for (size_t e = 0; e < r3; e++) s += r->c0[cell * r3 + e] * c[e];
                gq[q * K + cell] = s;
            }
    }
cleanup:
    free(proj);
    if (qb) clReleaseMemObject(qb);
    if (pb) clReleaseMemObject(pb);
    return st;
}

/* The svd path: per problem (query q, cell k), the three SVDs of the coordinate
 * tensor Y and the aligned, transposed factors U1t (r1 x M), U2t (r2 x N),
 * Pt (r3 x R). Scratch is per thread. */
typedef struct {
    double *y, *y2, *u, *s, *vt, *big;
} scratch;

static mct_status candidate_factors(const mct_recognizer *r, const double *cq, size_t k,
                                    double *u1t, double *u2t, double *pt, scratch *w) {
    size_t M = r->m, N = r->n, K = r->k, r1 = r->r[0], r2 = r->r[1], r3 = r->r[2], R = r3 + 1;
    double *y = w->y;
    for (size_t cell = 0; cell < K; cell++) {
        if (cell == k) {
            memcpy(y + cell * R, cq, R * sizeof(double));
        } else {
            memcpy(y + cell * R, r->c0 + cell * r3, r3 * sizeof(double));
            y[cell * R + r3] = 0.0;
        }
    }
    /* LAPACK errors are returned, not written to the shared context: this runs in threads */
    mct_status st = MCT_OK;
    /* mode 1: Y viewed as M x (N R) */
    size_t nr = N * R, k1 = M < nr ? M : nr;
    memcpy(w->y2, y, K * R * sizeof(double));
    st = mct_svd(NULL, w->y2, M, nr, w->u, w->s, w->big);
    if (st != MCT_OK) return st;
    for (size_t a = 0; a < r1; a++) {
        double sg = a < k1 ? align_sign(r->u1, r1, w->u, k1, M, a) : 0.0;
        for (size_t i = 0; i < M; i++) u1t[a * M + i] = a < k1 ? sg * w->u[i * k1 + a] : 0.0;
    }
    /* mode 2: N x (M R), numpy order */
    size_t mr = M * R, k2 = N < mr ? N : mr;
    for (size_t i = 0; i < M; i++)
        for (size_t j = 0; j < N; j++)
            memcpy(w->y2 + j * mr + i * R, y + (i * N + j) * R, R * sizeof(double));
    st = mct_svd(NULL, w->y2, N, mr, w->u, w->s, w->big);
    if (st != MCT_OK) return st;
    for (size_t b = 0; b < r2; b++) {
        double sg = b < k2 ? align_sign(r->u2, r2, w->u, k2, N, b) : 0.0;
        for (size_t j = 0; j < N; j++) u2t[b * N + j] = b < k2 ? sg * w->u[j * k2 + b] : 0.0;
    }
    /* mode 3: the R x K unfolding's left vectors are the right vectors of Y as K x R */
    size_t k3 = K < R ? K : R;
    memcpy(w->y2, y, K * R * sizeof(double));
    st = mct_svd(NULL, w->y2, K, R, w->big, w->s, w->vt);
    if (st != MCT_OK) return st;
    for (size_t c = 0; c < r3; c++) {
        /* <u3_c, U3' e_c> = P[c, c] = vt[c, c] because U3^T Q = [I 0] */
        double sg = c < k3 ? (w->vt[c * R + c] < 0 ? -1.0 : 1.0) : 0.0;
        for (size_t e = 0; e < R; e++) pt[c * R + e] = c < k3 ? sg * w->vt[c * R + e] : 0.0;
    }
    return MCT_OK;
}

/* [diag(d); z^T]'s singular values and right vectors (as the rows of vt) by the secular
 * equation; through the explicit Gram matrix and LAPACK when dlasd4 does not converge. 0 on
 * success. */
static int svd_rank1(size_t n, const double *d, const double *z, double *sigma, double *vt,
                     double *work, size_t *iwork) {
    if (mct_rank1_svd(n, d, z, sigma, vt, 1, work, iwork) == 0) return 0;
    for (size_t i = 0; i < n; i++)
        for (size_t j = 0; j < n; j++) vt[i * n + j] = (i == j ? d[i] * d[i] : 0.0) + z[i] * z[j];
    if (mct_syev_desc(NULL, vt, n, sigma) != MCT_OK) return -1;
    for (size_t i = 0; i < n; i++) sigma[i] = sqrt(fmax(sigma[i], 0.0));
    for (size_t i = 0; i < n; i++) /* columns to rows */
        for (size_t j = i + 1; j < n; j++) {
            double t = vt[i * n + j];
            vt[i * n + j] = vt[j * n + i];
            vt[j * n + i] = t;
        }
    return 0;
}

/* The fast path's database side. Removing cell k's fibre from the database
 * leaves C0 without its row k, C0_{-k} = U_k diag(lk) Q_k^T (singular values lk
 * zero-padded to r3). A candidate (cell k replaced by the query) appends one row
 * to diag(lk) in the basis Q_k: an SVD update by the secular equation
 * (candidate_update, secular.c). Q_k comes
 * from an SVD of C0_{-k}, not from a downdate of the Gram matrix: the downdate
 * cancels, and loses the small singular values' digits (about eps (s_1/s_c)^2
 * relative) that motion data, with its dominant mean motion, relies on. The
 * fibres in the basis Q_k, C0 Q_k, are what the device multiplies for every
 * candidate of cell k (the bases route: device products, or MCT_FAST_ROUTE=bases).
 * Memory: K r3 (r3 + K) doubles; past MCT_UPDATE_BYTES (or the
 * environment's MCT_FAST_MAX_BYTES) the recognizer takes the svd path instead (the same
 * scores, O(K^3) per candidate). */
#define MCT_UPDATE_BYTES ((size_t)1 << 30)

/* update_setup's loop over cells: the SVD of C0 without its row k, for every k */
typedef struct {
    mct_recognizer *r;
    size_t rows, ns;
    atomic_size_t next;
    atomic_int failed;
} setup_job;

static void setup_worker(void *arg, unsigned tid) {
    (void)tid;
    setup_job *j = arg;
    mct_recognizer *r = j->r;
    size_t K = r->k, r3 = r->r[2], rows = j->rows, ns = j->ns;
    double *a = malloc((rows * r3 + r3 * r3 + r3 + ns) * sizeof(double));
    if (!a) {
        atomic_store(&j->failed, 1);
        return;
    }
    double *vt = a + rows * r3, *sv = vt + r3 * r3, *superb = sv + r3;
    for (;;) {
        size_t k = atomic_fetch_add(&j->next, 1);
        if (k >= K || atomic_load(&j->failed)) break;
        for (size_t cell = 0, o = 0; cell < K; cell++)
            if (cell != k) memcpy(a + (o++) * r3, r->c0 + cell * r3, r3 * sizeof(double));
        lapack_int info =
            LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'N', 'A', (lapack_int)rows, (lapack_int)r3, a,
                           (lapack_int)r3, sv, NULL, 1, vt, (lapack_int)r3, superb);
        if (info != 0) {
            atomic_store(&j->failed, 1);
            break;
        }
        double *q = r->qk + k * r3 * r3, *l = r->lk + k * r3;
        for (size_t c = 0; c < r3; c++) {
            l[c] = c < ns ? sv[c] : 0.0;
            for (size_t i = 0; i < r3; i++) q[i * r3 + c] = vt[c * r3 + i];
        }
    }
    free(a);
}

/* The downdate route's database side: the SVD of C0 (K x r3) and, where r3 < K, the
 * norm of each row of its left null space's basis (u0: 1 - |row k of Vc|^2 would lose its
 * digits by cancellation when small). O(K r3^2) work and K (r3 + 1) + r3 (r3 + 1) doubles,
 * instead of the bases' O(K^4) and K r3 (r3 + K). */
static mct_status downdate_setup(mct_recognizer *r) {
    mct_context *ctx = r->ctx;
    mct_status st = MCT_OK;
    size_t K = r->k, r3 = r->r[2], ucols = r3 < K ? K : r3;
    double *a = malloc(K * r3 * sizeof(double)), *u = malloc(K * ucols * sizeof(double));
    double *vt = malloc(r3 * r3 * sizeof(double)), *superb = malloc(r3 * sizeof(double));
    r->vc = malloc(K * r3 * sizeof(double));
    r->sc = malloc(r3 * sizeof(double));
    r->wc = malloc(r3 * r3 * sizeof(double));
    r->u0 = calloc(K, sizeof(double));
    MCT_CHECK(!a || !u || !vt || !superb || !r->vc || !r->sc || !r->wc || !r->u0, MCT_ERR_NOMEM,
              "mct_recognizer_create: malloc for the fast path (K = %zu) failed", K);
    /* divide and conquer (all of U, for u0): with it the build at M=100, N=10, T=18000 went
     * from 18.9 s (dgesvd's QR iteration) to 17.5 s (machine A). dgesdd can fail to converge
     * (info > 0) where dgesvd does not; then dgesvd runs on a fresh copy. */
    memcpy(a, r->c0, K * r3 * sizeof(double));
    lapack_int info = LAPACKE_dgesdd(LAPACK_ROW_MAJOR, 'A', (lapack_int)K, (lapack_int)r3, a,
                                     (lapack_int)r3, r->sc, u, (lapack_int)ucols, vt,
                                     (lapack_int)r3);
    if (info > 0) {
        memcpy(a, r->c0, K * r3 * sizeof(double));
        info = LAPACKE_dgesvd(LAPACK_ROW_MAJOR, r3 < K ? 'A' : 'S', 'A', (lapack_int)K,
                              (lapack_int)r3, a, (lapack_int)r3, r->sc, u, (lapack_int)ucols, vt,
                              (lapack_int)r3, superb);
    }
    MCT_CHECK(info != 0, MCT_ERR_LAPACK,
              "mct_recognizer_create: the SVD (LAPACKE_dgesdd, then dgesvd) of the database's "
              "T-mode coordinates "
              "(%zu x %zu) failed (info %d)",
              K, r3, (int)info);
    for (size_t k = 0; k < K; k++) {
        memcpy(r->vc + k * r3, u + k * ucols, r3 * sizeof(double));
        double s = 0;
        for (size_t c = r3; c < ucols; c++) s += u[k * ucols + c] * u[k * ucols + c];
        r->u0[k] = sqrt(s);
    }
    for (size_t e = 0; e < r3; e++)
        for (size_t i = 0; i < r3; i++) r->wc[e * r3 + i] = vt[i * r3 + e];
cleanup:
    free(a);
    free(u);
    free(vt);
    free(superb);
    return st;
}

static mct_status update_setup(mct_recognizer *r) {
    mct_context *ctx = r->ctx;
    mct_status st = MCT_OK;
    size_t M = r->m, N = r->n, K = r->k, r3 = r->r[2];
    double *pk = NULL;
    /* host products take the downdate route; MCT_FAST_ROUTE=bases (a diagnostic, for
     * benchmarks) and device products, whose kernels read per-cell bases, take the bases */
    const char *route = getenv("MCT_FAST_ROUTE");
    r->downdate = r->o.products == MCT_PRODUCTS_HOST && !(route && strcmp(route, "bases") == 0);
    double cap = (double)MCT_UPDATE_BYTES;
    const char *env = getenv("MCT_FAST_MAX_BYTES"); /* a larger budget, for big benchmarks */
    if (env && *env && strtod(env, NULL) > 0) cap = strtod(env, NULL);
    if (!r->downdate && (double)K * (double)r3 * (double)(r3 + K) * sizeof(double) > cap) {
        r->o.path = MCT_PATH_SVD;
        return MCT_OK;
    }
    r->gf = malloc(K * K * sizeof(double));
    r->g1 = calloc(M * M, sizeof(double));
    r->g2 = calloc(N * N, sizeof(double));
    MCT_CHECK(!r->gf || !r->g1 || !r->g2, MCT_ERR_NOMEM,
              "mct_recognizer_create: malloc for the fast path's Gram matrices (K = %zu) failed",
              K);
    cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasTrans, (int)K, (int)K, (int)r3, 1.0, r->c0,
                (int)r3, r->c0, (int)r3, 0.0, r->gf, (int)K);
    for (size_t i = 0; i < M; i++)
        for (size_t i2 = 0; i2 < M; i2++)
            for (size_t j = 0; j < N; j++) r->g1[i * M + i2] += r->gf[(i * N + j) * K + i2 * N + j];
    for (size_t j = 0; j < N; j++)
        for (size_t j2 = 0; j2 < N; j2++)
            for (size_t i = 0; i < M; i++) r->g2[j * N + j2] += r->gf[(i * N + j) * K + i * N + j2];
    if (r->downdate) return downdate_setup(r);
    r->lk = calloc(K * r3, sizeof(double));
    r->qk = malloc(K * r3 * r3 * sizeof(double));
    pk = malloc(K * K * r3 * sizeof(double));
    MCT_CHECK(!r->lk || !r->qk || !pk, MCT_ERR_NOMEM,
              "mct_recognizer_create: malloc for the fast path's %zu bases failed", K);
    size_t rows = K - 1, ns = rows < r3 ? rows : r3;
    setup_job job = {r, rows, ns, 0, 0};
    if (rows == 0) {
        /* one cell: removing it leaves nothing, Q_k = I and lk = 0 */
        for (size_t i = 0; i < r3 * r3; i++) r->qk[i] = i % (r3 + 1) == 0;
    } else {
        mct_parallel(mct_num_threads(K), setup_worker, &job);
    }
    int failed = atomic_load(&job.failed);
    MCT_CHECK(failed, MCT_ERR_LAPACK,
              "mct_recognizer_create: LAPACKE_dgesvd of the database without one fibre failed");
    for (size_t k = 0; k < K; k++)
        cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)K, (int)r3, (int)r3, 1.0,
                    r->c0, (int)r3, r->qk + k * r3 * r3, (int)r3, 0.0, pk + k * K * r3, (int)r3);
    if (r->o.products == MCT_PRODUCTS_HOST) {
        r->pk = pk;
        pk = NULL;
    } else {
        MCT_TRY(mct_buffer(ctx, K * K * r3 * sizeof(double), pk, &r->pkb));
    }
cleanup:
    free(pk);
    return st;
}

typedef struct {
    double *b, *dg, *lam, *q2, *work, *gm, *wv, *l1;
    size_t *iwork;
} uscratch;

static int gram_factor(double *g, size_t n, double *w, const double *old, size_t rank,
                       double *ut);
static void gram_with_query(double *g, const double *g0, size_t n, size_t row, size_t base,
                            size_t step, const double *gq, const double *gf, double dkk);

/* Modes 1 and 2 of a candidate (cell k, the query's inner products gq and |cq|^2 qq):
 * the database's Grams with the substituted subject's (action's) row and column changed,
 * then their aligned eigenvectors. */
static int mode12_factors(const mct_recognizer *r, const double *gq, double qq, size_t k,
                          double *u1t, double *u2t, uscratch *w) {
    size_t M = r->m, N = r->n, K = r->k, ik = k / N, jk = k % N;
    const double *gf = r->gf + k * K;
    double *g = w->gm;
    gram_with_query(g, r->g1, M, ik, jk, N, gq, gf, qq - gf[k]);
    if (gram_factor(g, M, w->wv, r->u1, r->r[0], u1t) != 0) return -1;
    gram_with_query(g, r->g2, N, jk, ik * N, 1, gq, gf, qq - gf[k]);
    if (gram_factor(g, N, w->wv, r->u2, r->r[1], u2t) != 0) return -1;
    return 0;
}

/* Eigenvectors of the symmetric n x n g (destroyed) as sign-aligned transposed
 * factor rows: ut[a, i] = +-v_a[i] for a < rank, aligned with old (n x rank).
 * Column-major LAPACK on the symmetric g: no transposes, and vector a (ascending
 * order) lands in row a of g. */
static int gram_factor(double *g, size_t n, double *w, const double *old, size_t rank,
                       double *ut) {
    if (LAPACKE_dsyevd(LAPACK_COL_MAJOR, 'V', 'U', (lapack_int)n, g, (lapack_int)n, w) != 0)
        return -1;
    for (size_t a = 0; a < rank; a++) {
        const double *v = g + (n - 1 - a) * n; /* the a-th largest */
        double s = 0;
        for (size_t i = 0; i < n; i++) s += old[i * rank + a] * v[i];
        double sg = s < 0 ? -1.0 : 1.0;
        for (size_t i = 0; i < n; i++) ut[a * n + i] = sg * v[i];
    }
    return 0;
}

/* g = g0 (n x n, a mode-1 or mode-2 Gram matrix of the database) with row and column
 * `row` (the substituted subject or action) changed by the query: entry (row, i) gains
 * gq[c] - gf[c] for the cell c = base + i step of the same action (subject), and
 * (row, row) gains dkk = |c_query|^2 - |c0_k|^2. */
static void gram_with_query(double *g, const double *g0, size_t n, size_t row, size_t base,
                            size_t step, const double *gq, const double *gf, double dkk) {
    memcpy(g, g0, n * n * sizeof(double));
    for (size_t i = 0; i < n; i++) {
        if (i == row) continue;
        double dl = gq[base + i * step] - gf[base + i * step];
        g[row * n + i] += dl;
        g[i * n + row] += dl;
    }
    g[row * n + row] += dkk;
}

/* The fast path, per problem (query with coordinates cq, inner products gq and
 * |cq|^2 qq; cell k): the same outputs as candidate_factors, plus yk, the query's
 * fibre in the basis diag(Q_k, 1), from one rank-one update and two small
 * symmetric eigenproblems. */
static int candidate_update(const mct_recognizer *r, const double *cq, const double *gq, double qq,
                            size_t k, double *u1t, double *u2t, double *pt, double *yk,
                            uscratch *w) {
    size_t r3 = r->r[2], R = r3 + 1;
    const double *qk = r->qk + k * r3 * r3;
    /* T mode: the SVD of [diag(lk, 0); b^T] with b = [Q_k^T c; beta] */
    cblas_dgemv(CblasRowMajor, CblasTrans, (int)r3, (int)r3, 1.0, qk, (int)r3, cq, 1, 0.0, yk, 1);
    yk[r3] = cq[r3];
    memcpy(w->dg, r->lk + k * r3, r3 * sizeof(double));
    w->dg[r3] = 0.0;
    if (svd_rank1(R, w->dg, yk, w->lam, w->q2, w->work, w->iwork) != 0) return -1;
    /* the candidate's basis is diag(Q_k, 1) Q2; its column c against the database's
     * e_c: (Q_k Q2)[c, c] */
    for (size_t c = 0; c < r3; c++) { /* q2 holds the vectors as rows */
        const double *v = w->q2 + c * R;
        double s = 0;
        for (size_t i = 0; i < r3; i++) s += qk[c * r3 + i] * v[i];
        double sg = s < 0 ? -1.0 : 1.0;
        for (size_t e = 0; e < R; e++) pt[c * R + e] = sg * v[e];
    }
    return mode12_factors(r, gq, qq, k, u1t, u2t, w);
}

/* The downdate route's per-query side: the SVD of the database's T-mode coordinates
 * with the query appended as a (K+1)-th row, [C0 0; a^T beta] = G diag(s1) F^T, from
 * the SVD of C0 = Vc diag(sc) Wc^T and one update by the secular equation
 * ([diag(sc, 0); (Wc^T a, beta)^T] = L1 diag(s1) W1^T, F = diag(Wc, 1) W1,
 * G = diag(Vc, 1) L1). A candidate deletes the row of its cell k from that matrix
 * (candidate_downdate), which needs row k of G (ell), the norm of row k of G's
 * orthogonal complement (u0), and the fibres in the basis F (base = [C0 0] F,
 * y = F^T cq). nr = R coordinates, or r3 where beta is at rounding level (the query in
 * span(U3), as always when T < K): then beta is taken as 0, the update is
 * [diag(sc); (Wc^T a)^T], whose values are at least sc's, and G's complement gains the
 * update's left null vector (-diag(1/sc) Wc^T a, 1), known entry by entry, so u0
 * never comes from 1 - |ell|^2. Returns 0 when the query is left to the svd path (a
 * failed solve, or s1 with a zero, where the inverted downdate would divide by it). */
typedef struct {
    size_t nq;
    double *s1, *f, *base, *y, *ell, *u0;
    size_t *nr;
    unsigned char *ok;
} dprep;

static int prep_query(const mct_recognizer *r, const double *cq, size_t q, const dprep *dp,
                      uscratch *w) {
    size_t K = r->k, r3 = r->r[2], R = r3 + 1;
    double *s1 = dp->s1 + q * R, *f = dp->f + q * R * R, *y = dp->y + q * R;
    double *base = dp->base + q * K * R, *ell = dp->ell + q * K * R, *u0 = dp->u0 + q * K;
    double *d = w->dg, *z = w->b, *w1 = w->q2, *l1 = w->l1, c2 = 0;
    for (size_t e = 0; e < R; e++) c2 += cq[e] * cq[e];
    int flat = cq[r3] <= 32 * DBL_EPSILON * sqrt(c2);
    size_t nr = flat ? r3 : R;
    dp->nr[q] = nr;
    for (size_t i = 0; i < r3; i++) {
        double s = 0;
        for (size_t e = 0; e < r3; e++) s += r->wc[e * r3 + i] * cq[e];
        z[i] = s;
        d[i] = r->sc[i];
    }
    z[r3] = cq[r3];
    d[r3] = 0.0;
    if (mct_rank1_svd_ex(nr, d, z, 1.0, 0, s1, w1, 1, l1, w->work, w->iwork) != 0) return 0;
    if (!(s1[nr - 1] > 0)) return 0;
    /* F[:r3, :] = Wc W1[:r3, :] (w1 holds W1's columns as rows), F[r3, :] = W1[r3, :] */
    cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasTrans, (int)r3, (int)nr, (int)r3, 1.0, r->wc,
                (int)r3, w1, (int)nr, 0.0, f, (int)nr);
    if (!flat)
        for (size_t i = 0; i < R; i++) f[r3 * R + i] = w1[i * R + r3];
    cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)K, (int)nr, (int)r3, 1.0, r->c0,
                (int)r3, f, (int)nr, 0.0, base, (int)nr);
    cblas_dgemv(CblasRowMajor, CblasTrans, (int)nr, (int)nr, 1.0, f, (int)nr, cq, 1, 0.0, y, 1);
    y[r3] = flat ? 0.0 : y[r3];
    /* ell[k, i] = Vc[k, :] L1[:r3, i]; l1's rows are L1's columns (nr + 1 entries: the
     * diagonal rows (row r3, d = 0, is zero when nr = R), then the appended row) */
    cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasTrans, (int)K, (int)nr, (int)r3, 1.0, r->vc,
                (int)r3, l1, (int)(nr + 1), 0.0, ell, (int)nr);
    if (flat) {
        double n2 = 1.0;
        for (size_t i = 0; i < r3; i++) {
            z[i] = -z[i] / d[i];
            n2 += z[i] * z[i];
        }
        for (size_t k = 0; k < K; k++) {
            double v = 0;
            for (size_t i = 0; i < r3; i++) v += r->vc[k * r3 + i] * z[i];
            u0[k] = sqrt(r->u0[k] * r->u0[k] + v * v / n2);
        }
    } else {
        memcpy(u0, r->u0, K * sizeof(double));
    }
    return 1;
}

/* The downdate route, per problem (query q, cell k): deleting row k of G diag(s1) F^T
 * leaves the candidate's coordinates C' (K x nr) with C'^T C' = F diag(s1) (I - l l^T)
 * diag(s1) F^T, l = row k of G, |l|^2 = 1 - u0^2. Its eigenproblem is solved inverted,
 * as diag(1/s1)^2 + (diag(1/s1) l)(diag(1/s1) l)^T / u0^2 (Sherman-Morrison), an
 * update whose roots the secular equation gives to full relative accuracy; for u0 = 0
 * (r3 = K) in the limit u0 -> 0, where the largest root is the deleted dimension.
 * Deflation is relative to each 1/s1_j: small perturbations of l, not of the spectrum.
 * The candidate's T-mode basis is [U3, q] F X. */
static int candidate_downdate(const mct_recognizer *r, const dprep *dp, size_t q,
                              const double *gq, double qq, size_t k, double *u1t, double *u2t,
                              double *pt, uscratch *w) {
    size_t K = r->k, r3 = r->r[2], R = r3 + 1, nr = dp->nr[q];
    const double *s1 = dp->s1 + q * R, *f = dp->f + q * R * R, *l = dp->ell + q * K * R + k * nr;
    double *dd = w->dg, *zz = w->b, u0 = dp->u0[q * K + k], nl = 0;
    for (size_t i = 0; i < nr; i++) nl += l[i] * l[i];
    double sc = nl > 0 ? sqrt(fmax(0.0, 1.0 - u0 * u0) / nl) : 0.0; /* |l|^2 = 1 - u0^2 */
    for (size_t i = 0; i < nr; i++) {
        dd[i] = s1[0] / s1[i];
        zz[i] = l[i] * sc * dd[i];
    }
    double rho = u0 > 0 ? 1.0 / (u0 * u0) : INFINITY;
    if (mct_rank1_svd_ex(nr, dd, zz, rho, 1, w->lam, w->q2, 1, NULL, w->work, w->iwork) != 0)
        return -1;
    /* the c-th largest value is the c-th smallest root; its basis column F x against the
     * database's e_c: (F x)[c] */
    for (size_t c = 0; c < r3; c++) {
        const double *v = w->q2 + (nr - 1 - c) * nr;
        double s = 0;
        for (size_t i = 0; i < nr; i++) s += f[c * nr + i] * v[i];
        double sg = s < 0 ? -1.0 : 1.0;
        for (size_t e = 0; e < R; e++) pt[c * R + e] = e < nr ? sg * v[e] : 0.0;
    }
    return mode12_factors(r, gq, qq, k, u1t, u2t, w);
}

/* Phases 2 and 3: the cores of P problems and their comparison, batched on the
 * device. Problem p substitutes cell k = p % K; its other fibres are the rows of
 * base (K x r3; bsel = 1: base is K such matrices, the k-th for cell k), its fibre
 * k is yk[p] (R entries). */
static mct_status device_cores(mct_recognizer *r, cl_mem base, int bsel, size_t P,
                               const double *yk, const double *u1t, const double *u2t,
                               const double *pt, double *scores) {
    mct_context *ctx = r->ctx;
    mct_status st = MCT_OK;
    size_t M = r->m, N = r->n, K = r->k;
    size_t r1 = r->r[0], r2 = r->r[1], r3 = r->r[2], R = r3 + 1, L = r1 * r2 * r3;
    cl_mem ykb = NULL, u1b = NULL, u2b = NULL, ptb = NULL, t1b = NULL, t2b = NULL, zb = NULL,
           eb = NULL;
    double t2 = wall();
    cl_kernel k1, k2, k4;
    MCT_TRY(mct_get_kernel(ctx, MCT_PROG_CANDIDATES, "candidates_mode1", &k1));
    MCT_TRY(mct_get_kernel(ctx, MCT_PROG_CANDIDATES, "candidates_mode2", &k2));
    MCT_TRY(mct_get_kernel(ctx, MCT_PROG_CANDIDATES, "candidates_compare", &k4));
    MCT_TRY(mct_buffer(ctx, P * R * sizeof(double), yk, &ykb));
    MCT_TRY(mct_buffer(ctx, P * r1 * M * sizeof(double), u1t, &u1b));
    MCT_TRY(mct_buffer(ctx, P * r2 * N * sizeof(double), u2t, &u2b));
    MCT_TRY(mct_buffer(ctx, P * r3 * R * sizeof(double), pt, &ptb));
    MCT_TRY(mct_buffer(ctx, P * r1 * N * R * sizeof(double), NULL, &t1b));
    MCT_TRY(mct_buffer(ctx, P * r1 * r2 * R * sizeof(double), NULL, &t2b));
    MCT_TRY(mct_buffer(ctx, P * L * sizeof(double), NULL, &zb));
    MCT_TRY(mct_buffer(ctx, P * sizeof(double), NULL, &eb));
    {
        cl_ulong uM = M, uN = N, ur3 = r3, uR = R, ur1 = r1, ur2 = r2, uK = K, uP = P, uL = L;
        cl_int frob = r->o.criterion == MCT_CRITERION_FROBENIUS, sel = bsel;
        MCT_CL(clSetKernelArg(k1, 0, sizeof(cl_mem), &base));
        MCT_CL(clSetKernelArg(k1, 1, sizeof(cl_mem), &ykb));
        MCT_CL(clSetKernelArg(k1, 2, sizeof(cl_mem), &u1b));
        MCT_CL(clSetKernelArg(k1, 3, sizeof(cl_mem), &t1b));
        MCT_CL(clSetKernelArg(k1, 4, 8, &uM));
        MCT_CL(clSetKernelArg(k1, 5, 8, &uN));
        MCT_CL(clSetKernelArg(k1, 6, 8, &ur3));
        MCT_CL(clSetKernelArg(k1, 7, 8, &uR));
        MCT_CL(clSetKernelArg(k1, 8, 8, &ur1));
        MCT_CL(clSetKernelArg(k1, 9, 8, &uK));
        MCT_CL(clSetKernelArg(k1, 10, 8, &uP));
        MCT_CL(clSetKernelArg(k1, 11, sizeof sel, &sel));
        size_t g1[3] = {R, r1 * N, P};
        MCT_TRY(mct_launch(ctx, k1, 3, g1, NULL, "candidates_mode1"));
        MCT_CL(clSetKernelArg(k2, 0, sizeof(cl_mem), &t1b));
        MCT_CL(clSetKernelArg(k2, 1, sizeof(cl_mem), &u2b));
        MCT_CL(clSetKernelArg(k2, 2, sizeof(cl_mem), &t2b));
        MCT_CL(clSetKernelArg(k2, 3, 8, &uN));
        MCT_CL(clSetKernelArg(k2, 4, 8, &uR));
        MCT_CL(clSetKernelArg(k2, 5, 8, &ur1));
        MCT_CL(clSetKernelArg(k2, 6, 8, &ur2));
        MCT_CL(clSetKernelArg(k2, 7, 8, &uP));
        size_t g2[3] = {R, r1 * r2, P};
        MCT_TRY(mct_launch(ctx, k2, 3, g2, NULL, "candidates_mode2"));
        /* Z_p (r1 r2 x r3) = T2_p (r1 r2 x R) Pt_p^T: the register-blocked contraction,
         * batched over problems */
        MCT_TRY(mct_dev_contract_nt_batched(ctx, t2b, r1 * r2, 0, ptb, r3, 0, R, 1, 0, zb, r3, P,
                                            r1 * r2 * R, r3 * R, L));
        MCT_CL(clFinish(ctx->queue));
        double t3 = wall();
        r->timing[2] += t3 - t2;
        t2 = t3;
        MCT_CL(clSetKernelArg(k4, 0, sizeof(cl_mem), &r->zb));
        MCT_CL(clSetKernelArg(k4, 1, sizeof(cl_mem), &r->invb));
        MCT_CL(clSetKernelArg(k4, 2, sizeof(cl_mem), &zb));
        MCT_CL(clSetKernelArg(k4, 3, sizeof(cl_mem), &eb));
        MCT_CL(clSetKernelArg(k4, 4, 8, &uL));
        MCT_CL(clSetKernelArg(k4, 5, sizeof frob, &frob));
        MCT_CL(clSetKernelArg(k4, 6, 8, &uP));
        size_t g4[1] = {P};
        MCT_TRY(mct_launch(ctx, k4, 1, g4, NULL, "candidates_compare"));
    }
    MCT_TRY(mct_read(ctx, eb, P * sizeof(double), scores));
    r->timing[3] += wall() - t2;
cleanup:;
    cl_mem all[] = {ykb, u1b, u2b, ptb, t1b, t2b, zb, eb};
    for (size_t e = 0; e < sizeof all / sizeof all[0]; e++)
        if (all[e]) clReleaseMemObject(all[e]);
    return st;
}

/* The host's version of device_cores for one problem, by OpenBLAS, without forming
 * Y: T1 = U1t x (the K x bc base as M x N bc), then cell k's row as a correction;
 * T2 = T1 x2 U2t; Z = T2 Pt^T. bc = r3 (the bases route and the svd path: the R-th
 * coordinate is zero except in row k, a correction too) or R (the downdate route).
 * Scratch: t1 (r1 N R), t2 (r1 r2 R), zn (L). Then the comparison. */
static double host_core(const mct_recognizer *r, const double *base, size_t bc, size_t k,
                        const double *yk, const double *u1t, const double *u2t, const double *pt,
                        double *t1, double *t2, double *zn) {
    size_t M = r->m, N = r->n, r1 = r->r[0], r2 = r->r[1], r3 = r->r[2], R = r3 + 1;
    size_t ik = k / N, jk = k % N;
    int extra = bc == r3;
    double *t1x = t1 + r1 * N * bc, *t2x = t2 + r1 * r2 * bc;
    cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)r1, (int)(N * bc), (int)M, 1.0,
                u1t, (int)M, base, (int)(N * bc), 0.0, t1, (int)(N * bc));
    const double *bk = base + k * bc;
    for (size_t a = 0; a < r1; a++) {
        double u = u1t[a * M + ik];
        double *row = t1 + (a * N + jk) * bc;
        for (size_t c = 0; c < bc; c++) row[c] += u * (yk[c] - bk[c]);
        if (extra) t1x[a] = u * yk[r3]; /* T1[a, jk, r3]; zero for every other j */
    }
    for (size_t a = 0; a < r1; a++) {
        cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)r2, (int)bc, (int)N, 1.0, u2t,
                    (int)N, t1 + a * N * bc, (int)bc, 0.0, t2 + a * r2 * bc, (int)bc);
        if (extra)
            for (size_t b = 0; b < r2; b++) t2x[a * r2 + b] = u2t[b * N + jk] * t1x[a];
    }
    /* Z (r1 r2 x r3) = T2 Pt[:, :bc]^T (+ t2x Pt[:, r3]^T) */
    cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasTrans, (int)(r1 * r2), (int)r3, (int)bc, 1.0, t2,
                (int)bc, pt, (int)R, 0.0, zn, (int)r3);
    if (extra)
        cblas_dger(CblasRowMajor, (int)(r1 * r2), (int)r3, 1.0, t2x, 1, pt + r3, (int)R, zn,
                   (int)r3);
    return compare_host(r, zn);
}

/* fast_batch's loop over the P problems (query q, cell k), four at a time */
typedef struct {
    mct_recognizer *r;
    int upd;
    size_t P;
    const double *cq, *gq, *qq;
    double *u1t, *u2t, *pt, *yk, *scores;
    const dprep *dp; /* the downdate route's per-query data, else NULL */
    atomic_size_t next;
    atomic_int failed;
    double tfac[MCT_MAX_THREADS], tprod[MCT_MAX_THREADS];
} batch_job;

static void batch_worker(void *arg, unsigned tid) {
    batch_job *j = arg;
    const mct_recognizer *r = j->r;
    size_t M = r->m, N = r->n, K = r->k;
    size_t r1 = r->r[0], r2 = r->r[1], r3 = r->r[2], R = r3 + 1;
    int upd = j->upd, host = r->o.products == MCT_PRODUCTS_HOST, ok;
    const dprep *dp = j->dp; /* only with host products */
    scratch w = {0};
    uscratch u = {0};
    size_t fsz = r1 * M + r2 * N + r3 * R + R;
    size_t hsz = K * R + r1 * N * R + r1 * r2 * R + r1 * r2 * r3 + fsz;
    double *hw = host ? malloc(hsz * sizeof(double)) : NULL;
    double *hf = hw ? hw + (hsz - fsz) : NULL;
    if (upd) {
        u.b = malloc((4 * R + R * R + M * M + N * N + M + N + R * (R + 1)) * sizeof(double));
        u.work = malloc(mct_rank1_svd_work(R) * sizeof(double));
        u.iwork = malloc(3 * R * sizeof(size_t));
        ok = u.b && u.work && u.iwork;
        if (ok) {
            u.dg = u.b + R;
            u.lam = u.dg + R;
            u.q2 = u.lam + R;
            u.gm = u.q2 + R * R;
            u.wv = u.gm + (M * M > N * N ? M * M : N * N);
            u.l1 = u.wv + M + N;
        }
    }
    if (!upd || dp) { /* the svd path, also for the downdate route's left-over queries */
        size_t ysz = K * R, usz = K * R + M * M + N * N;
        w.y = malloc(ysz * sizeof(double));
        w.y2 = malloc(ysz * sizeof(double));
        w.u = malloc(usz * sizeof(double));
        w.s = malloc((K + M + N + R) * sizeof(double));
        w.vt = malloc(R * R * sizeof(double));
        w.big = malloc(usz * sizeof(double));
        ok = (!upd || ok) && w.y && w.y2 && w.u && w.s && w.vt && w.big;
    }
    if (host && !hw) ok = 0;
    if (!ok) atomic_store(&j->failed, 2);
    double tf = 0, tp = 0;
    while (ok) {
        size_t p0 = atomic_fetch_add(&j->next, 4);
        if (p0 >= j->P || atomic_load(&j->failed)) break;
        size_t p1 = p0 + 4 < j->P ? p0 + 4 : j->P;
        for (size_t p = p0; p < p1; p++) {
            size_t q = p / K, k = p % K, o = host ? 0 : p;
            double *f1 = host ? hf : j->u1t + o * r1 * M;
            double *f2 = host ? hf + r1 * M : j->u2t + o * r2 * N;
            double *f3 = host ? hf + r1 * M + r2 * N : j->pt + o * r3 * R;
            double *fy = host ? f3 + r3 * R : j->yk + o * R;
            int bad;
            const double *base = upd && !dp ? r->pk + k * K * r3 : r->c0;
            size_t bc = r3;
            double ta = wall();
            if (dp && dp->ok[q]) {
                bad = candidate_downdate(r, dp, q, j->gq + q * K, j->qq[q], k, f1, f2, f3, &u);
                base = dp->base + q * K * R;
                bc = dp->nr[q];
                fy = dp->y + q * R;
            } else if (dp) {
                bad = candidate_factors(r, j->cq + q * R, k, f1, f2, f3, &w) != MCT_OK;
                memcpy(fy, j->cq + q * R, R * sizeof(double));
            } else if (upd) {
                bad = candidate_update(r, j->cq + q * R, j->gq + q * K, j->qq[q], k, f1, f2, f3,
                                       fy, &u);
            } else {
                bad = candidate_factors(r, j->cq + q * R, k, f1, f2, f3, &w) != MCT_OK;
                memcpy(fy, j->cq + q * R, R * sizeof(double));
            }
            double tb = wall();
            tf += tb - ta;
            if (bad) {
                atomic_store(&j->failed, 1);
                break;
            }
            if (host) {
                double *t1 = hw, *t2 = t1 + r1 * N * R, *zn = t2 + r1 * r2 * R;
                j->scores[p] = host_core(r, base, bc, k, fy, f1, f2, f3, t1, t2, zn);
                tp += wall() - tb;
            }
        }
    }
    j->tfac[tid] = tf;
    j->tprod[tid] = tp;
    free(hw);
    free(u.b);
    free(u.work);
    free(u.iwork);
    free(w.y);
    free(w.y2);
    free(w.u);
    free(w.s);
    free(w.vt);
    free(w.big);
}

/* fast_batch's loop over queries for the downdate route's per-query side */
typedef struct {
    const mct_recognizer *r;
    const double *cq;
    const dprep *dp;
    atomic_size_t next;
    atomic_int failed;
} prep_job;

static void prep_worker(void *arg, unsigned tid) {
    (void)tid;
    prep_job *j = arg;
    size_t R = j->r->r[2] + 1;
    uscratch u = {0};
    double *buf = malloc((2 * R + R * R + R * (R + 1) + mct_rank1_svd_work(R)) * sizeof(double));
    u.iwork = malloc(3 * R * sizeof(size_t));
    if (!buf || !u.iwork) {
        atomic_store(&j->failed, 1);
    } else {
        u.b = buf;
        u.dg = u.b + R;
        u.q2 = u.dg + R;
        u.l1 = u.q2 + R * R;
        u.work = u.l1 + R * (R + 1);
        for (;;) {
            size_t q = atomic_fetch_add(&j->next, 1);
            if (q >= j->dp->nq) break;
            j->dp->ok[q] = (unsigned char)prep_query(j->r, j->cq + q * R, q, j->dp, &u);
        }
    }
    free(buf);
    free(u.iwork);
}

static mct_status fast_batch(mct_recognizer *r, const double *queries, size_t nq, double *scores) {
    mct_context *ctx = r->ctx;
    mct_status st = MCT_OK;
    size_t M = r->m, N = r->n, K = r->k;
    size_t r1 = r->r[0], r2 = r->r[1], r3 = r->r[2], R = r3 + 1;
    size_t P = nq * K;
    int upd = r->o.path == MCT_PATH_FAST;
    double *cq = malloc(nq * R * sizeof(double)), *qq = malloc(nq * sizeof(double));
    double *gq = upd ? malloc(nq * K * sizeof(double)) : NULL;
    dprep dp = {0};
    /* the factors of every problem, for the device; host products keep one problem's
     * factors per thread instead (no P-sized arrays, no page faults per batch) */
    int dev = r->o.products == MCT_PRODUCTS_DEVICE;
    size_t PD = dev ? P : 1;
    double *u1t = malloc(PD * r1 * M * sizeof(double)), *u2t = malloc(PD * r2 * N * sizeof(double));
    double *pt = malloc(PD * r3 * R * sizeof(double)), *yk = malloc(PD * R * sizeof(double));
    MCT_CHECK(!cq || !qq || (upd && !gq) || !u1t || !u2t || !pt || !yk, MCT_ERR_NOMEM,
              "mct_recognize: malloc for %zu candidates failed", P);
    double t0 = wall();
    MCT_TRY(project_queries(r, queries, nq, cq, gq, qq));
    double t1 = wall();
    r->timing[0] += t1 - t0;
    if (upd && r->downdate) {
        dp.nq = nq;
        dp.s1 = malloc(nq * R * sizeof(double));
        dp.f = malloc(nq * R * R * sizeof(double));
        dp.base = malloc(nq * K * R * sizeof(double));
        dp.y = malloc(nq * R * sizeof(double));
        dp.ell = malloc(nq * K * R * sizeof(double));
        dp.ok = malloc(nq);
        dp.u0 = malloc(nq * K * sizeof(double));
        dp.nr = malloc(nq * sizeof(size_t));
        MCT_CHECK(!dp.s1 || !dp.f || !dp.base || !dp.y || !dp.ell || !dp.ok || !dp.u0 || !dp.nr,
                  MCT_ERR_NOMEM,
                  "mct_recognize: malloc for %zu queries' downdate data failed", nq);
        prep_job pj = {r, cq, &dp, 0, 0};
        mct_parallel(mct_num_threads(nq), prep_worker, &pj);
        MCT_CHECK(atomic_load(&pj.failed), MCT_ERR_NOMEM, "mct_recognize: scratch malloc failed");
    }
    /* every candidate's factors (and, with host products, its core and score), in
     * parallel over candidates */
    batch_job job = {r,  upd, P, cq, gq, qq, u1t, u2t, pt, yk, scores, upd && r->downdate ? &dp : NULL,
                     0,  0,   {0}, {0}};
    mct_parallel(mct_num_threads((P + 3) / 4), batch_worker, &job);
    int failed = atomic_load(&job.failed);
    MCT_CHECK(failed == 2, MCT_ERR_NOMEM, "mct_recognize: scratch malloc failed");
    MCT_CHECK(failed == 1, MCT_ERR_LAPACK,
              "mct_recognize: a candidate's eigen/singular value decomposition failed");
    double tfac = 0, tprod = 0; /* thread-seconds in the factors and in the host products */
    for (unsigned t = 0; t < MCT_MAX_THREADS; t++) {
        tfac += job.tfac[t];
        tprod += job.tprod[t];
    }
    {
        double el = wall() - t1, sum = tfac + tprod;
        r->timing[1] += sum > 0 ? el * tfac / sum : el;
        r->timing[2] += sum > 0 ? el * tprod / sum : 0.0;
    }
    if (r->o.products == MCT_PRODUCTS_DEVICE)
        MCT_TRY(device_cores(r, upd ? r->pkb : r->c0b, upd, P, yk, u1t, u2t, pt, scores));
cleanup:
    free(dp.s1);
    free(dp.f);
    free(dp.base);
    free(dp.y);
    free(dp.ell);
    free(dp.ok);
    free(dp.u0);
    free(dp.nr);
    free(cq);
    free(qq);
    free(gq);
    free(u1t);
    free(u2t);
    free(pt);
    free(yk);
    return st;
}

mct_status mct_recognize(mct_recognizer *r, const double *queries, size_t q, double *scores,
                         size_t *best) {
    if (!r) return MCT_ERR_INVALID_ARG;
    mct_context *ctx = r->ctx;
    mct_clear_error(ctx);
    mct_status st = MCT_OK;
    size_t K = r->k, T = r->t;
    MCT_CHECK(!queries || !scores, MCT_ERR_INVALID_ARG, "mct_recognize: null array");
    MCT_CHECK(q == 0, MCT_ERR_INVALID_ARG, "mct_recognize: no queries (Q = 0)");
    for (size_t e = 0; e < q * T; e++)
        MCT_CHECK(!isfinite(queries[e]), MCT_ERR_INVALID_ARG,
                  "mct_recognize: queries[%zu, %zu] is not finite", e / T, e % T);
    if (r->o.path == MCT_PATH_LITERAL) {
        for (size_t i = 0; i < q; i++) MCT_TRY(literal_query(r, queries + i * T, scores + i * K));
    } else {
        /* chunks of queries keep the device intermediates under about 256 MiB */
        size_t R = r->r[2] + 1;
        size_t per = K * ((r->r[0] * r->n + r->r[0] * r->r[1] + r->r[2] + 1) * R +
                          r->r[0] * r->r[1] * r->r[2] + r->r[0] * r->m + r->r[1] * r->n);
        size_t chunk = per ? (32u << 20) / per : q;
        if (chunk == 0) chunk = 1;
        for (size_t i = 0; i < q; i += chunk) {
            size_t nq = q - i < chunk ? q - i : chunk;
            MCT_TRY(fast_batch(r, queries + i * T, nq, scores + i * K));
        }
    }
    if (best)
        for (size_t i = 0; i < q; i++) {
            size_t arg = 0;
            for (size_t k = 1; k < K; k++)
                if (scores[i * K + k] < scores[i * K + arg]) arg = k;
            best[2 * i] = arg / r->n;
            best[2 * i + 1] = arg % r->n;
        }
cleanup:
    return st;
}

mct_status mct_leave_one_subject_out(mct_context *ctx, const double *d, size_t m, size_t n,
                                     size_t t, const mct_recognizer_options *opts,
                                     double *accuracy, size_t *confusion, size_t *predicted) {
    if (!ctx) return MCT_ERR_INVALID_ARG;
    mct_clear_error(ctx);
    mct_status st = MCT_OK;
    const size_t shape[3] = {m, n, t};
    size_t total;
    double *sub = NULL, *sc = NULL;
    size_t *best = NULL, correct = 0;
    mct_recognizer *r = NULL;
    MCT_CHECK(!d || !accuracy, MCT_ERR_INVALID_ARG,
              "mct_leave_one_subject_out: D and accuracy must not be NULL");
    MCT_TRY(mct_check_shape(ctx, shape, 3, &total, "mct_leave_one_subject_out: D (M x N x T)"));
    MCT_CHECK(m < 2, MCT_ERR_INVALID_ARG,
              "mct_leave_one_subject_out: needs M >= 2 subjects, D is %zu x %zu x %zu", m, n, t);
    sub = malloc((m - 1) * n * t * sizeof(double));
    sc = malloc((m - 1) * n * n * sizeof(double));
    best = malloc(2 * n * sizeof(size_t));
    MCT_CHECK(!sub || !sc || !best, MCT_ERR_NOMEM, "mct_leave_one_subject_out: malloc failed");
    if (confusion) memset(confusion, 0, n * n * sizeof(size_t));
    for (size_t p = 0; p < m; p++) {
        for (size_t i = 0, o = 0; i < m; i++)
            if (i != p) memcpy(sub + (o++) * n * t, d + i * n * t, n * t * sizeof(double));
        MCT_TRY(mct_recognizer_create(ctx, sub, m - 1, n, t, opts, &r));
        MCT_TRY(mct_recognize(r, d + p * n * t, n, sc, best));
        for (size_t j = 0; j < n; j++) {
            size_t is = best[2 * j] >= p ? best[2 * j] + 1 : best[2 * j], js = best[2 * j + 1];
            correct += js == j;
            if (confusion) confusion[j * n + js]++;
            if (predicted) {
                predicted[(p * n + j) * 2] = is;
                predicted[(p * n + j) * 2 + 1] = js;
            }
        }
        mct_recognizer_destroy(r);
        r = NULL;
    }
    *accuracy = (double)correct / (double)(m * n);
cleanup:
    mct_recognizer_destroy(r);
    free(sub);
    free(sc);
    free(best);
    return st;
}
