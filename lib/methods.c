/* methods.c - recognizers beyond the paper: multilinear (Vasilescu), nearest neighbour, PCA.
 *
 * multilinear  D (M x N x T) ~ Z x1 U1 x2 U2 x3 U3 (mct_hosvd_compute, SVD route). For action
 *              a, W_a = Z x2 U2[a,:] (r3 x r1, W_a[c, b] = sum_k Z[b, k, c] U2[a, k]) and
 *              B_a = U3 W_a. Because U3 has orthonormal columns, with y = U3^T d,
 *                ||d - B_a p||^2 = (||d||^2 - ||y||^2) + ||y - W_a p||^2,
 *              so the ridge solution p_a = S_a y with S_a = V diag(s/(s^2 + lambda)) P^T
 *              (W_a = P diag(s) V^T, s <= max(r3, r1) eps s_1 dropped) is precomputed, and a
 *              query is one device product with U3 (all queries at once) plus r1 x r3 work
 *              per action. When d lies almost in span(U3) (||d||^2 - ||y||^2 < 1e-4 ||d||^2)
 *              the first term is formed as ||d - U3 y||^2 with one re-orthogonalization, as
 *              the fast path of recognize.c does, so exact recoveries give residuals ~ eps.
 *  projection  R = pinv(Z_(3)) y as r1 x r2; its leading singular triple (s, u, v) is the
 *              rank-1 person x action estimate; the cosines of u and v with the rows of U1
 *              and U2 name the person and the action.
 *  nearest     prototypes (samples, class means, or PCA coefficients of the samples) on the
 *              device; squared distances ||d||^2 - 2 <d, x_p> + ||x_p||^2, the inner products
 *              one contract_nt launch per chunk of queries (kernels/contract.cl).
 * The NumPy references are in python/mocaptensor/reference.py (multilinear_recognize, ...).
 */
#include "internal.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---- shared ---------------------------------------------------------------- */

static mct_status check_queries(mct_context *ctx, const double *queries, size_t q, size_t t,
                                const char *fn) {
    if (!queries) return mct_fail(ctx, MCT_ERR_INVALID_ARG, "%s: queries is NULL", fn);
    if (q == 0) return mct_fail(ctx, MCT_ERR_INVALID_ARG, "%s: no queries (Q = 0)", fn);
    size_t n;
    if (mct_mul_overflows(q, t, &n) || n > SIZE_MAX / sizeof(double))
        return mct_fail(ctx, MCT_ERR_OVERFLOW, "%s: queries (%zu x %zu) overflow", fn, q, t);
    for (size_t e = 0; e < n; e++)
        if (!isfinite(queries[e]))
            return mct_fail(ctx, MCT_ERR_INVALID_ARG, "%s: queries[%zu, %zu] is not finite", fn,
                            e / t, e % t);
    return MCT_OK;
}

/* out (n x rows) = inner products of the host rows a (n x len) with the device rows mat
 * (rows x len): one contract_nt launch per chunk of at most ~16 Mi doubles of a. */
static mct_status dev_inner(mct_context *ctx, const double *a, size_t n, size_t len, cl_mem mat,
                            size_t rows, double *out) {
    mct_status st = MCT_OK;
    cl_mem ab = NULL, ob = NULL;
    size_t chunk = (16u << 20) / (len ? len : 1);
    if (chunk == 0) chunk = 1;
    if (chunk > n) chunk = n;
    MCT_TRY(mct_buffer(ctx, chunk * len * sizeof(double), NULL, &ab));
    MCT_TRY(mct_buffer(ctx, chunk * rows * sizeof(double), NULL, &ob));
    for (size_t i = 0; i < n; i += chunk) {
        size_t c = n - i < chunk ? n - i : chunk;
        MCT_TRY(mct_write(ctx, ab, c * len * sizeof(double), a + i * len));
        MCT_TRY(mct_dev_contract_nt(ctx, ab, c, 0, mat, rows, 0, len, 1, 0, ob, rows));
        MCT_TRY(mct_read(ctx, ob, c * rows * sizeof(double), out + i * rows));
    }
cleanup:
    if (ab) clReleaseMemObject(ab);
    if (ob) clReleaseMemObject(ob);
    return st;
}

static double sumsq(const double *v, size_t n) {
    double s = 0;
    for (size_t k = 0; k < n; k++) s += v[k] * v[k];
    return s;
}

/* Row c of the n x m transpose of the row-major m x n matrix a, into t (n x m). */
static void transpose(const double *a, size_t m, size_t n, double *t) {
    for (size_t i = 0; i < m; i++)
        for (size_t j = 0; j < n; j++) t[j * m + i] = a[i * n + j];
}

/* ---- multilinear ------------------------------------------------------------- */

struct mct_multilinear {
    mct_context *ctx;
    size_t m, n, t, r[3];
    double ridge; /* absolute lambda */
    double *u1, *u2, *u3, *z; /* M x r1, N x r2, T x r3, r1 x r2 x r3 */
    double *w;                /* N x (r3 x r1): W_a */
    double *s;                /* N x (r1 x r3): S_a */
    double *zp;               /* (r1 r2) x r3: pinv(Z_(3)) */
    cl_mem u3t;               /* r3 x T */
    cl_mem u3b;               /* T x r3 */
};

mct_multilinear_options mct_multilinear_options_default(void) {
    mct_multilinear_options o = {{0, 0, 0}, 1e-10, 1e-6};
    return o;
}

void mct_multilinear_destroy(mct_multilinear *ml) {
    if (!ml) return;
    free(ml->u1);
    free(ml->u2);
    free(ml->u3);
    free(ml->z);
    free(ml->w);
    free(ml->s);
    free(ml->zp);
    if (ml->u3t) clReleaseMemObject(ml->u3t);
    if (ml->u3b) clReleaseMemObject(ml->u3b);
    free(ml);
}

void mct_multilinear_ranks(const mct_multilinear *ml, size_t *rank) {
    if (ml && rank) memcpy(rank, ml->r, sizeof ml->r);
}

mct_status mct_multilinear_factor(const mct_multilinear *ml, size_t mode, double *u) {
    if (!ml || !u || mode > 2) return MCT_ERR_INVALID_ARG;
    const double *f[3] = {ml->u1, ml->u2, ml->u3};
    const size_t rows[3] = {ml->m, ml->n, ml->t};
    memcpy(u, f[mode], rows[mode] * ml->r[mode] * sizeof(double));
    return MCT_OK;
}

mct_status mct_multilinear_core(const mct_multilinear *ml, double *core) {
    if (!ml || !core) return MCT_ERR_INVALID_ARG;
    memcpy(core, ml->z, ml->r[0] * ml->r[1] * ml->r[2] * sizeof(double));
    return MCT_OK;
}

/* pinv (cols x rows) of the row-major rows x cols matrix a (destroyed), or its ridge
 * regularization: V diag(f(s)) U^T with f(s) = s / (s^2 + lambda) (1/s when lambda is 0) and
 * f = 0 for s <= max(rows, cols) * eps * s_1. */
static mct_status ridge_pinv(mct_context *ctx, double *a, size_t rows, size_t cols, double lambda,
                             double *out) {
    mct_status st = MCT_OK;
    size_t k = rows < cols ? rows : cols;
    double *u = malloc(rows * k * sizeof(double)), *s = malloc(k * sizeof(double));
    double *vt = malloc(k * cols * sizeof(double));
    MCT_CHECK(!u || !s || !vt, MCT_ERR_NOMEM, "ridge_pinv: malloc(%zu x %zu) failed", rows, cols);
    MCT_TRY(mct_svd(ctx, a, rows, cols, u, s, vt));
    double thr = (double)(rows > cols ? rows : cols) * DBL_EPSILON * s[0];
    for (size_t l = 0; l < k; l++) s[l] = s[l] > thr ? s[l] / (s[l] * s[l] + lambda) : 0.0;
    for (size_t b = 0; b < cols; b++)
        for (size_t c = 0; c < rows; c++) {
            double v = 0;
            for (size_t l = 0; l < k; l++) v += vt[l * cols + b] * s[l] * u[c * k + l];
            out[b * rows + c] = v;
        }
cleanup:
    free(u);
    free(s);
    free(vt);
    return st;
}

mct_status mct_multilinear_create(mct_context *ctx, const double *d, size_t m, size_t n, size_t t,
                                  const mct_multilinear_options *opts, mct_multilinear **out) {
    if (!ctx) return MCT_ERR_INVALID_ARG;
    mct_clear_error(ctx);
    mct_status st = MCT_OK;
    mct_multilinear *ml = NULL;
    mct_hosvd *h = NULL;
    double *tmp = NULL;
    const size_t shape[3] = {m, n, t};
    size_t total;
    MCT_CHECK(!out, MCT_ERR_INVALID_ARG, "mct_multilinear_create: out is NULL");
    *out = NULL;
    MCT_CHECK(!d, MCT_ERR_INVALID_ARG, "mct_multilinear_create: D is NULL");
    MCT_TRY(mct_check_shape(ctx, shape, 3, &total, "mct_multilinear_create: D (M x N x T)"));
    mct_multilinear_options o = opts ? *opts : mct_multilinear_options_default();
    MCT_CHECK(!(o.tol >= 0 && o.tol < 1), MCT_ERR_INVALID_ARG,
              "mct_multilinear_create: tol %g is not in [0, 1)", o.tol);
    MCT_CHECK(!(isfinite(o.ridge) && o.ridge >= 0), MCT_ERR_INVALID_ARG,
              "mct_multilinear_create: ridge %g is not a finite number >= 0", o.ridge);
    MCT_TRY(mct_check_database(ctx, d, m, n, t, "mct_multilinear_create"));
    mct_hosvd_options ho = mct_hosvd_options_default();
    ho.method = MCT_FACTOR_SVD;
    ho.rank = o.rank;
    ho.tol = o.tol;
    MCT_TRY(mct_hosvd_compute(ctx, d, shape, 3, &ho, &h));

    ml = calloc(1, sizeof *ml);
    MCT_CHECK(!ml, MCT_ERR_NOMEM, "mct_multilinear_create: calloc failed");
    ml->ctx = ctx;
    ml->m = m;
    ml->n = n;
    ml->t = t;
    mct_hosvd_ranks(h, ml->r);
    size_t r1 = ml->r[0], r2 = ml->r[1], r3 = ml->r[2], L = r1 * r2 * r3;
    ml->u1 = malloc(m * r1 * sizeof(double));
    ml->u2 = malloc(n * r2 * sizeof(double));
    ml->u3 = malloc(t * r3 * sizeof(double));
    ml->z = malloc(L * sizeof(double));
    ml->w = malloc(n * r3 * r1 * sizeof(double));
    ml->s = malloc(n * r1 * r3 * sizeof(double));
    ml->zp = malloc(L * sizeof(double));
    tmp = malloc((t * r3 > L ? t * r3 : L) * sizeof(double));
    MCT_CHECK(!ml->u1 || !ml->u2 || !ml->u3 || !ml->z || !ml->w || !ml->s || !ml->zp || !tmp,
              MCT_ERR_NOMEM, "mct_multilinear_create: malloc failed");
    MCT_TRY(mct_hosvd_factor(h, 0, ml->u1));
    MCT_TRY(mct_hosvd_factor(h, 1, ml->u2));
    MCT_TRY(mct_hosvd_factor(h, 2, ml->u3));
    MCT_TRY(mct_hosvd_core(h, ml->z));
    ml->ridge = o.ridge * sumsq(ml->z, L) / ((double)n * (double)r1);
    for (size_t a = 0; a < n; a++) {
        double *w = ml->w + a * r3 * r1;
        for (size_t c = 0; c < r3; c++)
            for (size_t b = 0; b < r1; b++) {
                double v = 0;
                for (size_t k = 0; k < r2; k++)
                    v += ml->z[(b * r2 + k) * r3 + c] * ml->u2[a * r2 + k];
                w[c * r1 + b] = v;
            }
        memcpy(tmp, w, r3 * r1 * sizeof(double));
        MCT_TRY(ridge_pinv(ctx, tmp, r3, r1, ml->ridge, ml->s + a * r1 * r3));
    }
    /* Z_(3) (r3 x r1 r2, numpy order) = the transpose of Z viewed as (r1 r2) x r3 */
    transpose(ml->z, r1 * r2, r3, tmp);
    MCT_TRY(ridge_pinv(ctx, tmp, r3, r1 * r2, 0.0, ml->zp));
    transpose(ml->u3, t, r3, tmp);
    MCT_TRY(mct_buffer(ctx, t * r3 * sizeof(double), tmp, &ml->u3t));
    MCT_TRY(mct_buffer(ctx, t * r3 * sizeof(double), ml->u3, &ml->u3b));
    *out = ml;
    ml = NULL;
cleanup:
    free(tmp);
    mct_hosvd_destroy(h);
    mct_multilinear_destroy(ml);
    return st;
}

/* y (Q x r3) = U3^T d for every query, and off (Q) = ||d - U3 y||^2 (see the file comment). */
static mct_status project_queries(mct_multilinear *ml, const double *queries, size_t q, double *y,
                                  double *off) {
    mct_context *ctx = ml->ctx;
    mct_status st = MCT_OK;
    size_t T = ml->t, r3 = ml->r[2];
    double *rho = NULL;
    MCT_TRY(dev_inner(ctx, queries, q, T, ml->u3t, r3, y));
    for (size_t i = 0; i < q; i++) {
        const double *d = queries + i * T;
        double *c = y + i * r3;
        double dd = sumsq(d, T), b2 = dd - sumsq(c, r3);
        if (b2 >= 1e-4 * dd) {
            off[i] = b2;
            continue;
        }
        if (!rho) {
            rho = malloc((T + r3) * sizeof(double));
            MCT_CHECK(!rho, MCT_ERR_NOMEM, "multilinear: malloc(%zu) failed", T + r3);
        }
        double *c2 = rho + T;
        for (size_t s = 0; s < T; s++) {
            double v = d[s];
            for (size_t e = 0; e < r3; e++) v -= ml->u3[s * r3 + e] * c[e];
            rho[s] = v;
        }
        for (size_t e = 0; e < r3; e++) c2[e] = 0;
        for (size_t s = 0; s < T; s++)
            for (size_t e = 0; e < r3; e++) c2[e] += ml->u3[s * r3 + e] * rho[s];
        for (size_t s = 0; s < T; s++)
            for (size_t e = 0; e < r3; e++) rho[s] -= ml->u3[s * r3 + e] * c2[e];
        for (size_t e = 0; e < r3; e++) c[e] += c2[e];
        off[i] = sumsq(rho, T);
    }
cleanup:
    free(rho);
    return st;
}

mct_status mct_multilinear_recognize(mct_multilinear *ml, const double *queries, size_t q,
                                     double *residuals, double *signatures, size_t *best) {
    if (!ml) return MCT_ERR_INVALID_ARG;
    mct_context *ctx = ml->ctx;
    mct_clear_error(ctx);
    mct_status st = MCT_OK;
    size_t M = ml->m, N = ml->n, r1 = ml->r[0], r3 = ml->r[2];
    double *y = NULL, *off = NULL, *p = NULL, *res = NULL, *e = NULL;
    MCT_TRY(check_queries(ctx, queries, q, ml->t, "mct_multilinear_recognize"));
    y = malloc(q * r3 * sizeof(double));
    off = malloc(q * sizeof(double));
    p = malloc(N * r1 * sizeof(double));
    res = malloc(N * sizeof(double));
    e = malloc(r3 * sizeof(double));
    MCT_CHECK(!y || !off || !p || !res || !e, MCT_ERR_NOMEM,
              "mct_multilinear_recognize: malloc for %zu queries failed", q);
    MCT_TRY(project_queries(ml, queries, q, y, off));
    for (size_t i = 0; i < q; i++) {
        const double *yi = y + i * r3;
        size_t ja = 0;
        for (size_t a = 0; a < N; a++) {
            const double *s = ml->s + a * r1 * r3, *w = ml->w + a * r3 * r1;
            double *pa = p + a * r1;
            for (size_t b = 0; b < r1; b++) {
                double v = 0;
                for (size_t c = 0; c < r3; c++) v += s[b * r3 + c] * yi[c];
                pa[b] = v;
            }
            for (size_t c = 0; c < r3; c++) {
                double v = yi[c];
                for (size_t b = 0; b < r1; b++) v -= w[c * r1 + b] * pa[b];
                e[c] = v;
            }
            res[a] = off[i] + sumsq(e, r3);
            if (res[a] < res[ja]) ja = a;
        }
        if (residuals) memcpy(residuals + i * N, res, N * sizeof(double));
        if (signatures) memcpy(signatures + i * N * r1, p, N * r1 * sizeof(double));
        if (best) {
            size_t ip = 0;
            double bd = INFINITY;
            for (size_t k = 0; k < M; k++) {
                double dist = 0;
                for (size_t b = 0; b < r1; b++) {
                    double v = p[ja * r1 + b] - ml->u1[k * r1 + b];
                    dist += v * v;
                }
                if (dist < bd) {
                    bd = dist;
                    ip = k;
                }
            }
            best[2 * i] = ip;
            best[2 * i + 1] = ja;
        }
    }
cleanup:
    free(y);
    free(off);
    free(p);
    free(res);
    free(e);
    return st;
}

/* |<rows[k,:], v>| / |rows[k,:]| for the n x r row-major rows; returns the argmax (first). */
static size_t cosines(const double *rows, size_t n, size_t r, const double *v, double *out) {
    size_t arg = 0;
    double bv = -1;
    for (size_t k = 0; k < n; k++) {
        double dot = 0, nn = 0;
        for (size_t b = 0; b < r; b++) {
            dot += rows[k * r + b] * v[b];
            nn += rows[k * r + b] * rows[k * r + b];
        }
        double c = nn > 0 ? fabs(dot) / sqrt(nn) : 0.0;
        out[k] = c;
        if (c > bv) {
            bv = c;
            arg = k;
        }
    }
    return arg;
}

mct_status mct_multilinear_project(mct_multilinear *ml, const double *queries, size_t q,
                                   double *action_sim, double *person_sim, double *person,
                                   double *action, size_t *best) {
    if (!ml) return MCT_ERR_INVALID_ARG;
    mct_context *ctx = ml->ctx;
    mct_clear_error(ctx);
    mct_status st = MCT_OK;
    size_t M = ml->m, N = ml->n, r1 = ml->r[0], r2 = ml->r[1], r3 = ml->r[2];
    size_t k = r1 < r2 ? r1 : r2;
    double *y = NULL, *off = NULL, *rm = NULL, *u = NULL, *sv = NULL, *vt = NULL, *as = NULL,
           *ps = NULL, *ul = NULL;
    MCT_TRY(check_queries(ctx, queries, q, ml->t, "mct_multilinear_project"));
    y = malloc(q * r3 * sizeof(double));
    off = malloc(q * sizeof(double));
    rm = malloc(r1 * r2 * sizeof(double));
    u = malloc(r1 * k * sizeof(double));
    sv = malloc(k * sizeof(double));
    vt = malloc(k * r2 * sizeof(double));
    as = malloc(N * sizeof(double));
    ps = malloc(M * sizeof(double));
    ul = malloc((r1 + r2) * sizeof(double));
    MCT_CHECK(!y || !off || !rm || !u || !sv || !vt || !as || !ps || !ul, MCT_ERR_NOMEM,
              "mct_multilinear_project: malloc for %zu queries failed", q);
    MCT_TRY(project_queries(ml, queries, q, y, off));
    double *vl = ul + r1;
    for (size_t i = 0; i < q; i++) {
        const double *yi = y + i * r3;
        for (size_t e = 0; e < r1 * r2; e++) {
            double v = 0;
            for (size_t c = 0; c < r3; c++) v += ml->zp[e * r3 + c] * yi[c];
            rm[e] = v;
        }
        double s0 = 0;
        if (sumsq(rm, r1 * r2) > 0) {
            MCT_TRY(mct_svd(ctx, rm, r1, r2, u, sv, vt));
            s0 = sv[0];
        } else { /* d orthogonal to span(U3): no direction, every cosine 0 */
            memset(u, 0, r1 * k * sizeof(double));
            memset(vt, 0, k * r2 * sizeof(double));
        }
        for (size_t b = 0; b < r1; b++) ul[b] = u[b * k]; /* leading left singular vector */
        memcpy(vl, vt, r2 * sizeof(double));
        size_t ja = cosines(ml->u2, N, r2, vl, as);
        size_t ip = cosines(ml->u1, M, r1, ul, ps);
        double dot = 0;
        for (size_t b = 0; b < r2; b++) dot += ml->u2[ja * r2 + b] * vl[b];
        double sg = dot < 0 ? -1.0 : 1.0;
        if (action_sim) memcpy(action_sim + i * N, as, N * sizeof(double));
        if (person_sim) memcpy(person_sim + i * M, ps, M * sizeof(double));
        if (person)
            for (size_t b = 0; b < r1; b++) person[i * r1 + b] = sg * s0 * ul[b];
        if (action)
            for (size_t b = 0; b < r2; b++) action[i * r2 + b] = sg * vl[b];
        if (best) {
            best[2 * i] = ip;
            best[2 * i + 1] = ja;
        }
    }
cleanup:
    free(y);
    free(off);
    free(rm);
    free(u);
    free(sv);
    free(vt);
    free(as);
    free(ps);
    free(ul);
    return st;
}

mct_status mct_multilinear_synthesize(mct_multilinear *ml, const double *signatures,
                                      const size_t *actions, size_t q, double *motions) {
    if (!ml) return MCT_ERR_INVALID_ARG;
    mct_context *ctx = ml->ctx;
    mct_clear_error(ctx);
    mct_status st = MCT_OK;
    size_t r1 = ml->r[0], r3 = ml->r[2];
    double *coef = NULL;
    MCT_CHECK(!signatures || !actions || !motions, MCT_ERR_INVALID_ARG,
              "mct_multilinear_synthesize: null array");
    MCT_CHECK(q == 0, MCT_ERR_INVALID_ARG, "mct_multilinear_synthesize: no signatures (Q = 0)");
    for (size_t i = 0; i < q; i++) {
        MCT_CHECK(actions[i] >= ml->n, MCT_ERR_INVALID_ARG,
                  "mct_multilinear_synthesize: actions[%zu] = %zu is not below N = %zu", i,
                  actions[i], ml->n);
        for (size_t b = 0; b < r1; b++)
            MCT_CHECK(!isfinite(signatures[i * r1 + b]), MCT_ERR_INVALID_ARG,
                      "mct_multilinear_synthesize: signatures[%zu, %zu] is not finite", i, b);
    }
    coef = malloc(q * r3 * sizeof(double));
    MCT_CHECK(!coef, MCT_ERR_NOMEM, "mct_multilinear_synthesize: malloc failed");
    for (size_t i = 0; i < q; i++) {
        const double *w = ml->w + actions[i] * r3 * r1, *p = signatures + i * r1;
        for (size_t c = 0; c < r3; c++) {
            double v = 0;
            for (size_t b = 0; b < r1; b++) v += w[c * r1 + b] * p[b];
            coef[i * r3 + c] = v;
        }
    }
    /* motions (Q x T) = coef (Q x r3) against the rows of U3 (T x r3) */
    MCT_TRY(dev_inner(ctx, coef, q, r3, ml->u3b, ml->t, motions));
cleanup:
    free(coef);
    return st;
}

/* ---- nearest neighbour, class mean, PCA ------------------------------------------ */

struct mct_nearest {
    mct_context *ctx;
    mct_method method;
    size_t s, t, c, p, len; /* samples, T, classes, prototypes, prototype length */
    size_t *plabel;         /* P labels */
    double *pnorm;          /* P squared norms */
    double *muv;            /* len: mean^T V (PCA) */
    cl_mem protos;          /* P x len */
    cl_mem vt;              /* len x T (PCA) */
};

mct_nearest_options mct_nearest_options_default(void) {
    mct_nearest_options o = {MCT_METHOD_NEAREST, 0, 0.99};
    return o;
}

void mct_nearest_destroy(mct_nearest *nn) {
    if (!nn) return;
    free(nn->plabel);
    free(nn->pnorm);
    free(nn->muv);
    if (nn->protos) clReleaseMemObject(nn->protos);
    if (nn->vt) clReleaseMemObject(nn->vt);
    free(nn);
}

void mct_nearest_sizes(const mct_nearest *nn, size_t *prototypes, size_t *classes, size_t *length) {
    if (!nn) return;
    if (prototypes) *prototypes = nn->p;
    if (classes) *classes = nn->c;
    if (length) *length = nn->len;
}

mct_status mct_nearest_create(mct_context *ctx, const double *x, size_t s, size_t t,
                              const size_t *labels, const mct_nearest_options *opts,
                              mct_nearest **out) {
    if (!ctx) return MCT_ERR_INVALID_ARG;
    mct_clear_error(ctx);
    mct_status st = MCT_OK;
    mct_nearest *nn = NULL;
    double *proto = NULL, *xc = NULL, *u = NULL, *sv = NULL, *vt = NULL, *mean = NULL;
    size_t *count = NULL;
    const size_t shape[2] = {s, t};
    size_t total;
    MCT_CHECK(!out, MCT_ERR_INVALID_ARG, "mct_nearest_create: out is NULL");
    *out = NULL;
    MCT_CHECK(!x || !labels, MCT_ERR_INVALID_ARG, "mct_nearest_create: %s is NULL",
              !x ? "x" : "labels");
    MCT_TRY(mct_check_shape(ctx, shape, 2, &total, "mct_nearest_create: x (S x T)"));
    mct_nearest_options o = opts ? *opts : mct_nearest_options_default();
    MCT_CHECK(o.method != MCT_METHOD_NEAREST && o.method != MCT_METHOD_NEAREST_MEAN &&
                  o.method != MCT_METHOD_PCA,
              MCT_ERR_INVALID_ARG,
              "mct_nearest_create: method %d is not NEAREST, NEAREST_MEAN or PCA", (int)o.method);
    MCT_CHECK(o.method == MCT_METHOD_PCA && o.pca_rank == 0 &&
                  !(o.pca_energy > 0 && o.pca_energy <= 1),
              MCT_ERR_INVALID_ARG, "mct_nearest_create: pca_energy %g is not in (0, 1]",
              o.pca_energy);
    MCT_CHECK(o.method == MCT_METHOD_PCA && o.pca_rank > (s < t ? s : t), MCT_ERR_RANK,
              "mct_nearest_create: pca_rank %zu but x is %zu x %zu (at most %zu)", o.pca_rank, s,
              t, s < t ? s : t);
    for (size_t e = 0; e < total; e++)
        MCT_CHECK(!isfinite(x[e]), MCT_ERR_INVALID_ARG,
                  "mct_nearest_create: x[%zu, %zu] is not finite", e / t, e % t);
    size_t nc = 0;
    for (size_t i = 0; i < s; i++) {
        MCT_CHECK(labels[i] == SIZE_MAX, MCT_ERR_INVALID_ARG,
                  "mct_nearest_create: labels[%zu] is SIZE_MAX", i);
        if (labels[i] + 1 > nc) nc = labels[i] + 1;
    }
    size_t nct;
    MCT_CHECK(mct_mul_overflows(nc, t, &nct) || nct > SIZE_MAX / sizeof(double), MCT_ERR_OVERFLOW,
              "mct_nearest_create: %zu classes x T = %zu overflows", nc, t);
    count = calloc(nc, sizeof(size_t));
    MCT_CHECK(!count, MCT_ERR_NOMEM, "mct_nearest_create: calloc failed");
    for (size_t i = 0; i < s; i++) count[labels[i]]++;
    nn = calloc(1, sizeof *nn);
    MCT_CHECK(!nn, MCT_ERR_NOMEM, "mct_nearest_create: calloc failed");
    nn->ctx = ctx;
    nn->method = o.method;
    nn->s = s;
    nn->t = t;
    nn->c = nc;
    if (o.method == MCT_METHOD_NEAREST_MEAN) {
        for (size_t k = 0; k < nc; k++)
            MCT_CHECK(count[k] == 0, MCT_ERR_INVALID_ARG,
                      "mct_nearest_create: labels: class %zu has no sample (the class mean needs "
                      "every class 0..%zu)",
                      k, nc - 1);
        nn->p = nc;
        nn->len = t;
        proto = calloc(nc * t, sizeof(double));
        nn->plabel = malloc(nc * sizeof(size_t));
        MCT_CHECK(!proto || !nn->plabel, MCT_ERR_NOMEM, "mct_nearest_create: malloc failed");
        for (size_t i = 0; i < s; i++)
            for (size_t e = 0; e < t; e++) proto[labels[i] * t + e] += x[i * t + e];
        for (size_t k = 0; k < nc; k++) {
            nn->plabel[k] = k;
            for (size_t e = 0; e < t; e++) proto[k * t + e] /= (double)count[k];
        }
    } else if (o.method == MCT_METHOD_NEAREST) {
        nn->p = s;
        nn->len = t;
        proto = malloc(total * sizeof(double));
        nn->plabel = malloc(s * sizeof(size_t));
        MCT_CHECK(!proto || !nn->plabel, MCT_ERR_NOMEM, "mct_nearest_create: malloc failed");
        memcpy(proto, x, total * sizeof(double));
        memcpy(nn->plabel, labels, s * sizeof(size_t));
    } else {
        size_t kk = s < t ? s : t;
        mean = calloc(t, sizeof(double));
        xc = malloc(total * sizeof(double));
        u = malloc(s * kk * sizeof(double));
        sv = malloc(kk * sizeof(double));
        vt = malloc(kk * t * sizeof(double));
        MCT_CHECK(!mean || !xc || !u || !sv || !vt, MCT_ERR_NOMEM,
                  "mct_nearest_create: malloc(%zu x %zu) failed", s, t);
        for (size_t i = 0; i < s; i++)
            for (size_t e = 0; e < t; e++) mean[e] += x[i * t + e];
        for (size_t e = 0; e < t; e++) mean[e] /= (double)s;
        for (size_t i = 0; i < s; i++)
            for (size_t e = 0; e < t; e++) xc[i * t + e] = x[i * t + e] - mean[e];
        MCT_TRY(mct_svd(ctx, xc, s, t, u, sv, vt));
        /* components without energy (s <= max(S, T) eps s_1; one at least: S centred samples
         * span at most S - 1 dimensions) are never kept: their directions are arbitrary */
        size_t nr = 1;
        while (nr < kk && sv[nr] > (double)(s > t ? s : t) * DBL_EPSILON * sv[0]) nr++;
        size_t k = o.pca_rank;
        if (k == 0) { /* the fewest components reaching the energy fraction (at least one) */
            double tot = sumsq(sv, kk), acc = sv[0] * sv[0];
            k = 1;
            while (k < kk && acc < o.pca_energy * tot) {
                acc += sv[k] * sv[k];
                k++;
            }
        }
        if (k > nr) k = nr;
        /* signs: the largest-magnitude entry of every component positive (first on ties) */
        for (size_t l = 0; l < k; l++) {
            size_t arg = 0;
            for (size_t e = 1; e < t; e++)
                if (fabs(vt[l * t + e]) > fabs(vt[l * t + arg])) arg = e;
            if (vt[l * t + arg] < 0) {
                for (size_t e = 0; e < t; e++) vt[l * t + e] = -vt[l * t + e];
                for (size_t i = 0; i < s; i++) u[i * kk + l] = -u[i * kk + l];
            }
        }
        nn->p = s;
        nn->len = k;
        proto = malloc(s * k * sizeof(double));
        nn->plabel = malloc(s * sizeof(size_t));
        nn->muv = malloc(k * sizeof(double));
        MCT_CHECK(!proto || !nn->plabel || !nn->muv, MCT_ERR_NOMEM,
                  "mct_nearest_create: malloc failed");
        memcpy(nn->plabel, labels, s * sizeof(size_t));
        /* the samples' coefficients (x_i - mean) V = U diag(s) */
        for (size_t i = 0; i < s; i++)
            for (size_t l = 0; l < k; l++) proto[i * k + l] = u[i * kk + l] * sv[l];
        for (size_t l = 0; l < k; l++) {
            double v = 0;
            for (size_t e = 0; e < t; e++) v += mean[e] * vt[l * t + e];
            nn->muv[l] = v;
        }
        MCT_TRY(mct_buffer(ctx, k * t * sizeof(double), vt, &nn->vt));
    }
    nn->pnorm = malloc(nn->p * sizeof(double));
    MCT_CHECK(!nn->pnorm, MCT_ERR_NOMEM, "mct_nearest_create: malloc failed");
    for (size_t k = 0; k < nn->p; k++) nn->pnorm[k] = sumsq(proto + k * nn->len, nn->len);
    MCT_TRY(mct_buffer(ctx, nn->p * nn->len * sizeof(double), proto, &nn->protos));
    *out = nn;
    nn = NULL;
cleanup:
    free(proto);
    free(xc);
    free(u);
    free(sv);
    free(vt);
    free(mean);
    free(count);
    mct_nearest_destroy(nn);
    return st;
}

mct_status mct_nearest_classify(mct_nearest *nn, const double *queries, size_t q,
                                double *distances, size_t *nearest, size_t *label) {
    if (!nn) return MCT_ERR_INVALID_ARG;
    mct_context *ctx = nn->ctx;
    mct_clear_error(ctx);
    mct_status st = MCT_OK;
    size_t P = nn->p, L = nn->len, T = nn->t;
    double *coef = NULL, *ip = NULL;
    const double *a = queries;
    MCT_TRY(check_queries(ctx, queries, q, T, "mct_nearest_classify"));
    ip = malloc(q * P * sizeof(double));
    MCT_CHECK(!ip, MCT_ERR_NOMEM, "mct_nearest_classify: malloc(%zu x %zu) failed", q, P);
    if (nn->method == MCT_METHOD_PCA) {
        coef = malloc(q * L * sizeof(double));
        MCT_CHECK(!coef, MCT_ERR_NOMEM, "mct_nearest_classify: malloc failed");
        /* (d - mean) V = d V - mean V: one device product over T */
        MCT_TRY(dev_inner(ctx, queries, q, T, nn->vt, L, coef));
        for (size_t i = 0; i < q; i++)
            for (size_t l = 0; l < L; l++) coef[i * L + l] -= nn->muv[l];
        a = coef;
    }
    MCT_TRY(dev_inner(ctx, a, q, L, nn->protos, P, ip));
    for (size_t i = 0; i < q; i++) {
        double dd = sumsq(a + i * L, L);
        size_t arg = 0;
        for (size_t k = 0; k < P; k++) {
            double v = dd - 2 * ip[i * P + k] + nn->pnorm[k];
            ip[i * P + k] = v > 0 ? v : 0.0;
            if (ip[i * P + k] < ip[i * P + arg]) arg = k;
        }
        if (nearest) nearest[i] = arg;
        if (label) label[i] = nn->plabel[arg];
    }
    if (distances) memcpy(distances, ip, q * P * sizeof(double));
cleanup:
    free(coef);
    free(ip);
    return st;
}

/* ---- leave one subject out, any method ----------------------------------------------- */

mct_method_options mct_method_options_default(void) {
    mct_method_options o;
    o.method = MCT_METHOD_PAPER;
    o.paper = mct_recognizer_options_default();
    o.multilinear = mct_multilinear_options_default();
    o.nearest = mct_nearest_options_default();
    return o;
}

mct_status mct_leave_one_subject_out_samples(mct_context *ctx, const double *x, size_t s, size_t t,
                                             const size_t *subjects, const size_t *labels,
                                             const mct_method_options *opts, double *accuracy,
                                             size_t *confusion, size_t *predicted) {
    if (!ctx) return MCT_ERR_INVALID_ARG;
    mct_clear_error(ctx);
    mct_status st = MCT_OK;
    const char *fn = "mct_leave_one_subject_out_samples";
    const size_t shape[2] = {s, t};
    size_t total, m = 0, n = 0, present = 0, correct = 0, nqueries = 0;
    size_t *has = NULL, *ren = NULL, *rowsub = NULL, *tlab = NULL, *order = NULL, *qidx = NULL;
    size_t *cnt = NULL, *best = NULL, *near = NULL, *lab = NULL;
    double *tx = NULL, *qx = NULL, *db = NULL, *sc = NULL;
    mct_recognizer *rec = NULL;
    mct_multilinear *ml = NULL;
    mct_nearest *nn = NULL;
    MCT_CHECK(!x || !subjects || !labels || !accuracy, MCT_ERR_INVALID_ARG,
              "%s: x, subjects, labels and accuracy must not be NULL", fn);
    MCT_TRY(mct_check_shape(ctx, shape, 2, &total, "mct_leave_one_subject_out_samples: x (S x T)"));
    mct_method_options o = opts ? *opts : mct_method_options_default();
    MCT_CHECK(o.method < MCT_METHOD_PAPER || o.method > MCT_METHOD_PCA, MCT_ERR_INVALID_ARG,
              "%s: unknown method %d", fn, (int)o.method);
    for (size_t i = 0; i < s; i++) {
        MCT_CHECK(subjects[i] == SIZE_MAX || labels[i] == SIZE_MAX, MCT_ERR_INVALID_ARG,
                  "%s: subjects[%zu] or labels[%zu] is SIZE_MAX", fn, i, i);
        if (subjects[i] + 1 > m) m = subjects[i] + 1;
        if (labels[i] + 1 > n) n = labels[i] + 1;
    }
    has = calloc(m, sizeof(size_t));
    ren = malloc(m * sizeof(size_t));
    rowsub = malloc(m * sizeof(size_t));
    MCT_CHECK(!has || !ren || !rowsub, MCT_ERR_NOMEM, "%s: %zu subjects: malloc failed", fn, m);
    for (size_t i = 0; i < s; i++) has[subjects[i]]++;
    for (size_t k = 0; k < m; k++) present += has[k] > 0;
    MCT_CHECK(present < 2, MCT_ERR_INVALID_ARG, "%s: needs takes of >= 2 subjects, got %zu", fn,
              present);
    int tensor = o.method == MCT_METHOD_PAPER || o.method == MCT_METHOD_MULTILINEAR ||
                 o.method == MCT_METHOD_MULTILINEAR_PROJECTION;
    tx = malloc(total * sizeof(double));
    qx = malloc(total * sizeof(double));
    tlab = malloc(s * sizeof(size_t));
    order = malloc(s * sizeof(size_t));
    qidx = malloc(s * sizeof(size_t));
    best = malloc(2 * s * sizeof(size_t));
    near = malloc(s * sizeof(size_t));
    lab = malloc(s * sizeof(size_t));
    MCT_CHECK(!tx || !qx || !tlab || !order || !qidx || !best || !near || !lab, MCT_ERR_NOMEM,
              "%s: malloc failed", fn);
    if (tensor) {
        size_t cells, dsz, ssz;
        MCT_CHECK(mct_mul_overflows(present, n, &cells) || mct_mul_overflows(cells, t, &dsz) ||
                      mct_mul_overflows(cells, s, &ssz) || dsz > SIZE_MAX / sizeof(double) ||
                      ssz > SIZE_MAX / sizeof(double),
                  MCT_ERR_OVERFLOW, "%s: %zu subjects x %zu actions overflow", fn, present, n);
        db = malloc(dsz * sizeof(double));
        cnt = malloc(cells * sizeof(size_t));
        sc = malloc(ssz * sizeof(double));
        MCT_CHECK(!db || !cnt || !sc, MCT_ERR_NOMEM, "%s: malloc failed", fn);
    }
    if (confusion) memset(confusion, 0, n * n * sizeof(size_t));
    for (size_t p = 0; p < m; p++) {
        if (!has[p]) continue;
        size_t nt = 0, nq = 0;
        for (size_t i = 0; i < s; i++) {
            if (subjects[i] == p) {
                memcpy(qx + nq * t, x + i * t, t * sizeof(double));
                qidx[nq++] = i;
            } else {
                memcpy(tx + nt * t, x + i * t, t * sizeof(double));
                tlab[nt] = labels[i];
                order[nt++] = i; /* the take behind training row nt */
            }
        }
        if (tensor) {
            /* the training subjects in increasing order are the database rows 0..mt-1 */
            size_t mt = 0;
            for (size_t k = 0; k < m; k++) {
                ren[k] = MCT_NO_SUBJECT;
                if (k != p && has[k]) {
                    rowsub[mt] = k;
                    ren[k] = mt++;
                }
            }
            memset(db, 0, mt * n * t * sizeof(double));
            memset(cnt, 0, mt * n * sizeof(size_t));
            for (size_t r = 0; r < nt; r++) {
                size_t cell = ren[subjects[order[r]]] * n + tlab[r];
                cnt[cell]++;
                for (size_t e = 0; e < t; e++) db[cell * t + e] += tx[r * t + e];
            }
            for (size_t cell = 0; cell < mt * n; cell++) {
                MCT_CHECK(cnt[cell] == 0, MCT_ERR_INVALID_ARG,
                          "%s: subject %zu has no take of action %zu (a database cell when "
                          "subject %zu is left out)",
                          fn, rowsub[cell / n], cell % n, p);
                for (size_t e = 0; e < t; e++) db[cell * t + e] /= (double)cnt[cell];
            }
            if (o.method == MCT_METHOD_PAPER) {
                MCT_TRY(mct_recognizer_create(ctx, db, mt, n, t, &o.paper, &rec));
                MCT_TRY(mct_recognize(rec, qx, nq, sc, best));
                mct_recognizer_destroy(rec);
                rec = NULL;
            } else {
                MCT_TRY(mct_multilinear_create(ctx, db, mt, n, t, &o.multilinear, &ml));
                if (o.method == MCT_METHOD_MULTILINEAR)
                    MCT_TRY(mct_multilinear_recognize(ml, qx, nq, NULL, NULL, best));
                else
                    MCT_TRY(mct_multilinear_project(ml, qx, nq, NULL, NULL, NULL, NULL, best));
                mct_multilinear_destroy(ml);
                ml = NULL;
            }
            for (size_t k = 0; k < nq; k++) best[2 * k] = rowsub[best[2 * k]];
        } else {
            mct_nearest_options no = o.nearest;
            no.method = o.method;
            MCT_TRY(mct_nearest_create(ctx, tx, nt, t, tlab, &no, &nn));
            MCT_TRY(mct_nearest_classify(nn, qx, nq, NULL, near, lab));
            mct_nearest_destroy(nn);
            nn = NULL;
            for (size_t k = 0; k < nq; k++) {
                best[2 * k] = o.method == MCT_METHOD_NEAREST_MEAN ? MCT_NO_SUBJECT
                                                                  : subjects[order[near[k]]];
                best[2 * k + 1] = lab[k];
            }
        }
        for (size_t k = 0; k < nq; k++) {
            size_t i = qidx[k], js = best[2 * k + 1];
            correct += js == labels[i];
            nqueries++;
            if (confusion) confusion[labels[i] * n + js]++;
            if (predicted) {
                predicted[2 * i] = best[2 * k];
                predicted[2 * i + 1] = js;
            }
        }
    }
    *accuracy = (double)correct / (double)nqueries;
cleanup:
    mct_recognizer_destroy(rec);
    mct_multilinear_destroy(ml);
    mct_nearest_destroy(nn);
    free(has);
    free(ren);
    free(rowsub);
    free(tlab);
    free(order);
    free(qidx);
    free(cnt);
    free(best);
    free(near);
    free(lab);
    free(tx);
    free(qx);
    free(db);
    free(sc);
    return st;
}
