/* multilinear.c - the multilinear model of Vasilescu (mct_multilinear_*), beyond the paper.
 *
 * recognize   D (M x N x T) ~ Z x1 U1 x2 U2 x3 U3 (mct_tucker3_compute, SVD route). For
 *             action a, W_a = Z x2 U2[a,:] (r3 x r1, W_a[c, b] = sum_k Z[b, k, c] U2[a, k])
 *             and B_a = U3 W_a. Because U3 has orthonormal columns, with y = U3^T d,
 *               ||d - B_a p||^2 = (||d||^2 - ||y||^2) + ||y - W_a p||^2,
 *             so the ridge solution p_a = S_a y with S_a = V diag(s/(s^2 + lambda)) P^T
 *             (W_a = P diag(s) V^T, s <= max(r3, r1) eps s_1 dropped) is precomputed, and a
 *             query is one device product with U3 (all queries at once) plus r1 x r3 work
 *             per action. When d lies almost in span(U3) (||d||^2 - ||y||^2 < 1e-4 ||d||^2)
 *             the first term is formed as ||d - U3 y||^2 with one re-orthogonalization
 *             (mct_residual_sq, shared with the paper's recognizer), so exact recoveries give
 *             residuals ~ eps.
 * project     R = pinv(Z_(3)) y as r1 x r2; its leading singular triple (s, u, v) is the
 *             rank-1 person x action estimate; the cosines of u and v with the rows of U1
 *             and U2 name the person and the action.
 * The NumPy references are in python/mocaptensor/reference.py (multilinear_recognize, ...).
 */
#include "internal.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

struct mct_multilinear {
    mct_context *ctx;
    size_t m, n, t, r[3];
    double ridge;             /* absolute lambda */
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

/* W_a (r3 x r1) and its ridge operator S_a (r1 x r3) for every action a; tmp holds
 * r3 x r1 doubles. */
static mct_status action_operators(mct_multilinear *ml, double *tmp) {
    mct_status st = MCT_OK;
    size_t r1 = ml->r[0], r2 = ml->r[1], r3 = ml->r[2];
    for (size_t a = 0; a < ml->n && st == MCT_OK; a++) {
        double *w = ml->w + a * r3 * r1;
        for (size_t c = 0; c < r3; c++)
            for (size_t b = 0; b < r1; b++) {
                double v = 0;
                for (size_t k = 0; k < r2; k++)
                    v += ml->z[(b * r2 + k) * r3 + c] * ml->u2[a * r2 + k];
                w[c * r1 + b] = v;
            }
        memcpy(tmp, w, r3 * r1 * sizeof(double));
        st = ridge_pinv(ml->ctx, tmp, r3, r1, ml->ridge, ml->s + a * r1 * r3);
    }
    return st;
}

mct_status mct_multilinear_create(mct_context *ctx, const double *d, size_t m, size_t n, size_t t,
                                  const mct_multilinear_options *opts, mct_multilinear **out) {
    if (!ctx) return MCT_ERR_INVALID_ARG;
    mct_clear_error(ctx);
    mct_status st = MCT_OK;
    mct_multilinear *ml = NULL;
    mct_tucker3 f = {{0, 0, 0}, NULL, NULL, NULL, NULL, NULL};
    double *tmp = NULL;
    size_t total;
    if (out) *out = NULL;
    MCT_TRY(mct_check_create(ctx, out != NULL, d, m, n, t, &total, "mct_multilinear_create"));
    mct_multilinear_options o = opts ? *opts : mct_multilinear_options_default();
    MCT_CHECK(!(o.tol >= 0 && o.tol < 1), MCT_ERR_INVALID_ARG,
              "mct_multilinear_create: tol %g is not in [0, 1)", o.tol);
    MCT_CHECK(!(isfinite(o.ridge) && o.ridge >= 0), MCT_ERR_INVALID_ARG,
              "mct_multilinear_create: ridge %g is not a finite number >= 0", o.ridge);
    double dmax = 0;
    MCT_TRY(mct_check_database(ctx, d, m, n, t, &dmax, "mct_multilinear_create"));
    MCT_TRY(mct_tucker3_compute(ctx, d, m, n, t, dmax, o.rank, o.tol, &f));

    ml = calloc(1, sizeof *ml);
    MCT_CHECK(!ml, MCT_ERR_NOMEM, "mct_multilinear_create: calloc failed");
    ml->ctx = ctx;
    ml->m = m;
    ml->n = n;
    ml->t = t;
    memcpy(ml->r, f.r, sizeof ml->r);
    ml->u1 = f.u1;
    ml->u2 = f.u2;
    ml->u3 = f.u3;
    ml->z = f.z;
    f.u1 = f.u2 = f.u3 = f.z = NULL; /* owned by ml now */
    size_t r1 = ml->r[0], r2 = ml->r[1], r3 = ml->r[2], L = r1 * r2 * r3;
    ml->w = malloc(n * r3 * r1 * sizeof(double));
    ml->s = malloc(n * r1 * r3 * sizeof(double));
    ml->zp = malloc(L * sizeof(double));
    tmp = malloc((t * r3 > L ? t * r3 : L) * sizeof(double));
    MCT_CHECK(!ml->w || !ml->s || !ml->zp || !tmp, MCT_ERR_NOMEM,
              "mct_multilinear_create: malloc failed");
    ml->ridge = o.ridge * mct_sumsq(ml->z, L) / ((double)n * (double)r1);
    MCT_TRY(action_operators(ml, tmp));
    /* Z_(3) (r3 x r1 r2, numpy order) = the transpose of Z viewed as (r1 r2) x r3 */
    mct_transpose(ml->z, r1 * r2, r3, tmp);
    MCT_TRY(ridge_pinv(ctx, tmp, r3, r1 * r2, 0.0, ml->zp));
    mct_transpose(ml->u3, t, r3, tmp);
    MCT_TRY(mct_buffer(ctx, t * r3 * sizeof(double), tmp, &ml->u3t));
    MCT_TRY(mct_buffer(ctx, t * r3 * sizeof(double), ml->u3, &ml->u3b));
    *out = ml;
    ml = NULL;
cleanup:
    free(tmp);
    mct_tucker3_free(&f);
    mct_multilinear_destroy(ml);
    return st;
}

/* The queries checked (the errors name fn), then y (Q x r3) = U3^T d for every query and
 * off (Q) = ||d - U3 y||^2 (see the file comment), both malloc'd for the caller. */
static mct_status project_queries(mct_multilinear *ml, const double *queries, size_t q,
                                  const char *fn, double **y_out, double **off_out) {
    mct_context *ctx = ml->ctx;
    mct_status st = MCT_OK;
    size_t T = ml->t, r3 = ml->r[2];
    double *rho = NULL, *y, *off;
    MCT_TRY(mct_check_queries(ctx, queries, q, T, NULL, fn));
    y = *y_out = malloc(q * r3 * sizeof(double));
    off = *off_out = malloc(q * sizeof(double));
    MCT_CHECK(!y || !off, MCT_ERR_NOMEM, "%s: malloc for %zu queries failed", fn, q);
    MCT_TRY(mct_dev_inner(ctx, queries, q, T, ml->u3t, r3, y));
    for (size_t i = 0; i < q; i++) {
        off[i] = mct_residual_sq(ml->u3, T, r3, queries + i * T, y + i * r3, &rho);
        MCT_CHECK(off[i] < 0, MCT_ERR_NOMEM, "multilinear: malloc(%zu) failed", T + r3);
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
    MCT_TRY(project_queries(ml, queries, q, "mct_multilinear_recognize", &y, &off));
    p = malloc(N * r1 * sizeof(double));
    res = malloc(N * sizeof(double));
    e = malloc(r3 * sizeof(double));
    MCT_CHECK(!p || !res || !e, MCT_ERR_NOMEM,
              "mct_multilinear_recognize: malloc for %zu queries failed", q);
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
            res[a] = off[i] + mct_sumsq(e, r3);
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
    MCT_TRY(project_queries(ml, queries, q, "mct_multilinear_project", &y, &off));
    rm = malloc(r1 * r2 * sizeof(double));
    u = malloc(r1 * k * sizeof(double));
    sv = malloc(k * sizeof(double));
    vt = malloc(k * r2 * sizeof(double));
    as = malloc(N * sizeof(double));
    ps = malloc(M * sizeof(double));
    ul = malloc((r1 + r2) * sizeof(double));
    MCT_CHECK(!rm || !u || !sv || !vt || !as || !ps || !ul, MCT_ERR_NOMEM,
              "mct_multilinear_project: malloc for %zu queries failed", q);
    double *vl = ul + r1;
    for (size_t i = 0; i < q; i++) {
        const double *yi = y + i * r3;
        for (size_t e = 0; e < r1 * r2; e++) {
            double v = 0;
            for (size_t c = 0; c < r3; c++) v += ml->zp[e * r3 + c] * yi[c];
            rm[e] = v;
        }
        double s0 = 0;
        if (mct_sumsq(rm, r1 * r2) > 0) {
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
    MCT_TRY(mct_dev_inner(ctx, coef, q, r3, ml->u3b, ml->t, motions));
cleanup:
    free(coef);
    return st;
}
