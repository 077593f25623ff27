/* recognize.c - the paper's recognizer: core substitution over all M*N cells. This file: the
 * API, the dispatch over paths and the literal path (recognize_internal.h lists the others).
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
 *           the M x M and N x N Grams changed in one row (recognize_fast.c).
 *           Two routes:
 *             downdate (host products, the default on a CPU device): the query
 *               appended to C0 once per query (an update), then each candidate
 *               deletes its cell's row (an inverted downdate); the database side
 *               is one SVD of C0: O(K r3^2) to build, O(K^2) memory;
 *             bases (device products): the SVD of C0 without row k precomputed
 *               for every k (O(K^4) to build, K r3 (r3 + K) doubles), each
 *               candidate one update; past a memory budget, the svd path.
 *           Then the cores: three products per candidate (OpenBLAS on the host,
 *           or batched OpenCL kernels: recognize_batch.c) and the comparison.
 *           Nothing is squared (no Gram matrix of the T mode), so small singular
 *           values keep the accuracy of the literal path.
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
#include "recognize_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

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
    double *host[] = {r->d,  r->u1, r->u2, r->u3, r->c0, r->z,  r->inv, r->lk, r->qk,
                      r->gf, r->g1, r->g2, r->pk, r->vc, r->sc, r->wc,  r->u0};
    for (size_t e = 0; e < sizeof host / sizeof host[0]; e++) free(host[e]);
    cl_mem dev[] = {r->pkb, r->u3t, r->c0b, r->zb, r->invb};
    for (size_t e = 0; e < sizeof dev / sizeof dev[0]; e++)
        if (dev[e]) clReleaseMemObject(dev[e]);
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

/* The criterion's weights: 1/|Z| over the entries above floor * max|Z| (relative), or
 * 1/||Z||_F (frobenius). */
static void criterion_weights(mct_recognizer *r) {
    size_t L = r->r[0] * r->r[1] * r->r[2];
    double zmax = 0, zf = 0;
    for (size_t e = 0; e < L; e++) {
        if (fabs(r->z[e]) > zmax) zmax = fabs(r->z[e]);
        zf += r->z[e] * r->z[e];
    }
    if (r->o.criterion == MCT_CRITERION_FROBENIUS) {
        r->inv[0] = 1.0 / sqrt(zf);
    } else {
        for (size_t e = 0; e < L; e++)
            r->inv[e] = fabs(r->z[e]) > r->o.floor * zmax ? 1.0 / fabs(r->z[e]) : 0.0;
    }
}

/* C0 = D x3 U3^T (rows of D against rows of U3^T: on the host with host products, where the
 * HOSVD has not made it (have_c0), else on the device, with U3^T, the core and the weights
 * kept there. */
static mct_status device_side(mct_recognizer *r, const double *d, int have_c0) {
    mct_context *ctx = r->ctx;
    mct_status st = MCT_OK;
    size_t t = r->t, K = r->k, r3 = r->r[2], L = r->r[0] * r->r[1] * r3;
    double *u3t = NULL;
    cl_mem db = NULL;
    if (r->o.products == MCT_PRODUCTS_HOST && have_c0) return MCT_OK;
    if (r->o.products == MCT_PRODUCTS_HOST) /* nothing on the device: C0 by the queries' pass */
        return mct_pass_over_t(r->u3, t, r3, d, K, r->c0) == 0
                   ? MCT_OK
                   : mct_fail(ctx, MCT_ERR_NOMEM, "mct_recognizer_create: malloc failed");
    u3t = malloc(t * r3 * sizeof(double));
    MCT_CHECK(!u3t, MCT_ERR_NOMEM, "mct_recognizer_create: malloc failed");
    mct_transpose(r->u3, t, r3, u3t);
    MCT_TRY(mct_buffer(ctx, K * t * sizeof(double), d, &db));
    MCT_TRY(mct_buffer(ctx, t * r3 * sizeof(double), u3t, &r->u3t));
    MCT_TRY(mct_buffer(ctx, K * r3 * sizeof(double), NULL, &r->c0b));
    MCT_TRY(mct_dev_contract_nt(ctx, db, K, 0, r->u3t, r3, 0, t, 1, 0, r->c0b, r3));
    MCT_TRY(mct_read(ctx, r->c0b, K * r3 * sizeof(double), r->c0));
    MCT_TRY(mct_buffer(ctx, L * sizeof(double), r->z, &r->zb));
    MCT_TRY(mct_buffer(ctx, L * sizeof(double), r->inv, &r->invb));
cleanup:
    if (db) clReleaseMemObject(db);
    free(u3t);
    return st;
}

/* 1, or the power of two 2^-e that brings big = max|x| (2^e <= big < 2^(e+1)) to [1, 2) where
 * big is outside [2^-200, 2^200]: exact (only exponents change), so results at ordinary scales
 * are bitwise those of no scaling. */
static double magnitude_scale(double big) {
    if (big == 0 || (big >= 0x1p-200 && big <= 0x1p200)) return 1.0;
    int e = ilogb(big); /* a subnormal big: 2^-e is past DBL_MAX, 2^1022 brings it to [2^-52, 1) */
    return ldexp(1.0, e < -1022 ? 1022 : -e);
}

mct_status mct_recognizer_create(mct_context *ctx, const double *d, size_t m, size_t n, size_t t,
                                 const mct_recognizer_options *opts, mct_recognizer **out) {
    if (!ctx) return MCT_ERR_INVALID_ARG;
    mct_clear_error(ctx);
    mct_status st = MCT_OK;
    mct_recognizer *r = NULL;
    double *scaled = NULL; /* D scaled by r->scale, or the literal path's copy */
    size_t total;
    if (out) *out = NULL;
    MCT_TRY(mct_check_create(ctx, out != NULL, d, m, n, t, &total, "mct_recognizer_create"));
    mct_recognizer_options o = opts ? *opts : mct_recognizer_options_default();
    MCT_TRY(check_options(ctx, &o));
    if (o.products == MCT_PRODUCTS_AUTO)
        o.products = ctx->info.is_cpu ? MCT_PRODUCTS_HOST : MCT_PRODUCTS_DEVICE;
    double dmax = 0;
    MCT_TRY(mct_check_database(ctx, d, m, n, t, &dmax, "mct_recognizer_create"));
    r = calloc(1, sizeof *r);
    MCT_CHECK(!r, MCT_ERR_NOMEM, "mct_recognizer_create: calloc failed");
    r->ctx = ctx;
    r->m = m;
    r->n = n;
    r->t = t;
    r->k = m * n;
    r->o = o;
    r->route = MCT_ROUTE_SVD;
    /* The scores are ratios of cores, unchanged by a common scale of D and the queries: work at
     * max|D| near 1 so that no Gram, product or secular function under- or overflows. Only the
     * literal path reads D after the build, so only it keeps a copy; the others read the
     * caller's D (or, scaled, a copy freed at the end of the build): no pass and no fresh
     * pages for it where the build is one-shot. */
    r->scale = magnitude_scale(dmax);
    if (r->scale != 1.0 || o.path == MCT_PATH_LITERAL) {
        scaled = malloc(total * sizeof(double));
        MCT_CHECK(!scaled, MCT_ERR_NOMEM, "mct_recognizer_create: malloc of D failed");
        for (size_t e = 0; e < total; e++) scaled[e] = d[e] * r->scale;
        d = scaled;
    }
    if (o.path == MCT_PATH_LITERAL) {
        r->d = scaled;
        scaled = NULL;
    }

    mct_tucker3 f;
    MCT_TRY(mct_tucker3_compute(ctx, d, m, n, t, dmax * r->scale, NULL,
                                o.rank_tol > 0 ? o.rank_tol : 0, &f));
    memcpy(r->r, f.r, sizeof r->r);
    r->u1 = f.u1;
    r->u2 = f.u2;
    r->u3 = f.u3;
    r->z = f.z;
    r->c0 = f.c0; /* the HOSVD's own D x3 U3^T where it made one (else device_side) */
    r->inv = malloc(r->r[0] * r->r[1] * r->r[2] * sizeof(double));
    if (!r->c0) r->c0 = malloc(r->k * r->r[2] * sizeof(double));
    MCT_CHECK(!r->inv || !r->c0, MCT_ERR_NOMEM, "mct_recognizer_create: malloc failed");
    int have_c0 = f.c0 != NULL;
    criterion_weights(r);
    MCT_TRY(device_side(r, d, have_c0));
    if (o.path == MCT_PATH_FAST) MCT_TRY(mct_fast_setup(r));
    *out = r;
    r = NULL;
cleanup:
    free(scaled);
    mct_recognizer_destroy(r);
    return st;
}

/* ---- the literal path ------------------------------------------------------------------------ */

static mct_status literal_query(mct_recognizer *r, const double *q, double *scores) {
    mct_context *ctx = r->ctx;
    mct_status st = MCT_OK;
    size_t K = r->k, T = r->t, L = r->r[0] * r->r[1] * r->r[2];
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
        MCT_TRY(mct_hosvd_compute(ctx, dp, dims, 3, &ho, &h));
        MCT_TRY(mct_hosvd_core(h, zn));
        for (int n = 0; n < 3; n++) {
            MCT_TRY(mct_hosvd_factor(h, (size_t)n, f[n]));
            for (size_t c = 0; c < r->r[n]; c++)
                sign[n][c] = mct_align_sign(old[n], r->r[n], f[n], r->r[n], dims[n], c);
        }
        for (size_t a = 0, e = 0; a < r->r[0]; a++)
            for (size_t b = 0; b < r->r[1]; b++)
                for (size_t c = 0; c < r->r[2]; c++, e++)
                    zn[e] *= sign[0][a] * sign[1][b] * sign[2][c];
        scores[k] = mct_compare_host(r, zn);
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

mct_status mct_recognize(mct_recognizer *r, const double *queries, size_t q, double *scores,
                         size_t *best) {
    if (!r) return MCT_ERR_INVALID_ARG;
    mct_context *ctx = r->ctx;
    mct_clear_error(ctx);
    mct_status st = MCT_OK;
    size_t K = r->k, T = r->t;
    double *scaled = NULL;
    MCT_CHECK(!scores, MCT_ERR_INVALID_ARG, "mct_recognize: scores is NULL");
    double big = 0;
    MCT_TRY(mct_check_queries(ctx, queries, q, T, &big, "mct_recognize"));
    MCT_CHECK(K > SIZE_MAX / q || q * K > SIZE_MAX / sizeof(double), MCT_ERR_OVERFLOW,
              "mct_recognize: scores (%zu x %zu) overflow", q, K);
    /* the database's scale (magnitude_scale); a query whose scaled magnitude is past 2^400 has
     * no meaningful score against this database (its cores would overflow): refused. The
     * check pass gave the largest magnitude of all; only past the limit is the first such
     * query looked for, to name it. */
    for (size_t i = 0; big * r->scale > 0x1p400 && i < q; i++) {
        double bi = 0;
        for (size_t e = 0; e < T; e++)
            if (fabs(queries[i * T + e]) > bi) bi = fabs(queries[i * T + e]);
        MCT_CHECK(bi * r->scale > 0x1p400, MCT_ERR_INVALID_ARG,
                  "mct_recognize: queries[%zu] has magnitude %g, 2^%d times the database's; "
                  "its scores would overflow",
                  i, bi, ilogb(bi * r->scale));
    }
    if (r->scale != 1.0) {
        scaled = malloc(q * T * sizeof(double));
        MCT_CHECK(!scaled, MCT_ERR_NOMEM, "mct_recognize: malloc of the scaled queries failed");
        for (size_t e = 0; e < q * T; e++) scaled[e] = queries[e] * r->scale;
        queries = scaled;
    }
    if (r->o.path == MCT_PATH_LITERAL) {
        for (size_t i = 0; i < q; i++) MCT_TRY(literal_query(r, queries + i * T, scores + i * K));
    } else {
        MCT_TRY(mct_compressed_scores(r, queries, q, scores));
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
    free(scaled);
    return st;
}
