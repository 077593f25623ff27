/* nearest.c - nearest neighbour, nearest class mean and PCA over labelled samples
 * (mct_nearest_*), beyond the paper.
 *
 * The prototypes (the samples, the class means, or the samples' PCA coefficients) live on the
 * device; a query's squared distances are ||d||^2 - 2 <d, x_p> + ||x_p||^2, the inner products
 * one contract_nt launch per chunk of queries (mct_dev_inner, kernels/contract.cl).
 * The NumPy references are in python/mocaptensor/reference.py.
 */
#include "internal.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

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

static mct_status check_options(mct_context *ctx, const mct_nearest_options *o, size_t s,
                                size_t t) {
    mct_status st = MCT_OK;
    MCT_CHECK(o->method != MCT_METHOD_NEAREST && o->method != MCT_METHOD_NEAREST_MEAN &&
                  o->method != MCT_METHOD_PCA,
              MCT_ERR_INVALID_ARG,
              "mct_nearest_create: method %d is not NEAREST, NEAREST_MEAN or PCA", (int)o->method);
    MCT_CHECK(o->method == MCT_METHOD_PCA && o->pca_rank == 0 &&
                  !(o->pca_energy > 0 && o->pca_energy <= 1),
              MCT_ERR_INVALID_ARG, "mct_nearest_create: pca_energy %g is not in (0, 1]",
              o->pca_energy);
    MCT_CHECK(o->method == MCT_METHOD_PCA && o->pca_rank > (s < t ? s : t), MCT_ERR_RANK,
              "mct_nearest_create: pca_rank %zu but x is %zu x %zu (at most %zu)", o->pca_rank, s,
              t, s < t ? s : t);
cleanup:
    return st;
}

/* The number of classes (max label + 1) into *nc, after checking the labels and that the
 * class means fit. */
static mct_status count_classes(mct_context *ctx, const size_t *labels, size_t s, size_t t,
                                size_t *nc) {
    mct_status st = MCT_OK;
    size_t c = 0, nct;
    for (size_t i = 0; i < s; i++) {
        MCT_CHECK(labels[i] == SIZE_MAX, MCT_ERR_INVALID_ARG,
                  "mct_nearest_create: labels[%zu] is SIZE_MAX", i);
        if (labels[i] + 1 > c) c = labels[i] + 1;
    }
    MCT_CHECK(mct_mul_overflows(c, t, &nct) || nct > SIZE_MAX / sizeof(double), MCT_ERR_OVERFLOW,
              "mct_nearest_create: %zu classes x T = %zu overflows", c, t);
    *nc = c;
cleanup:
    return st;
}

/* NEAREST_MEAN: the C class means (every class needs a sample), labelled 0 .. C-1. */
static mct_status class_means(mct_nearest *nn, const double *x, const size_t *labels,
                              double **proto) {
    mct_context *ctx = nn->ctx;
    mct_status st = MCT_OK;
    size_t s = nn->s, t = nn->t, nc = nn->c;
    size_t *count = calloc(nc, sizeof(size_t));
    MCT_CHECK(!count, MCT_ERR_NOMEM, "mct_nearest_create: calloc failed");
    for (size_t i = 0; i < s; i++) count[labels[i]]++;
    for (size_t k = 0; k < nc; k++)
        MCT_CHECK(count[k] == 0, MCT_ERR_INVALID_ARG,
                  "mct_nearest_create: labels: class %zu has no sample (the class mean needs "
                  "every class 0..%zu)",
                  k, nc - 1);
    nn->p = nc;
    nn->len = t;
    double *pr = *proto = calloc(nc * t, sizeof(double));
    nn->plabel = malloc(nc * sizeof(size_t));
    MCT_CHECK(!pr || !nn->plabel, MCT_ERR_NOMEM, "mct_nearest_create: malloc failed");
    for (size_t i = 0; i < s; i++)
        for (size_t e = 0; e < t; e++) pr[labels[i] * t + e] += x[i * t + e];
    for (size_t k = 0; k < nc; k++) {
        nn->plabel[k] = k;
        for (size_t e = 0; e < t; e++) pr[k * t + e] /= (double)count[k];
    }
cleanup:
    free(count);
    return st;
}

/* NEAREST: the samples themselves. */
static mct_status samples(mct_nearest *nn, const double *x, const size_t *labels, double **proto) {
    mct_context *ctx = nn->ctx;
    mct_status st = MCT_OK;
    size_t s = nn->s, t = nn->t;
    nn->p = s;
    nn->len = t;
    *proto = malloc(s * t * sizeof(double));
    nn->plabel = malloc(s * sizeof(size_t));
    MCT_CHECK(!*proto || !nn->plabel, MCT_ERR_NOMEM, "mct_nearest_create: malloc failed");
    memcpy(*proto, x, s * t * sizeof(double));
    memcpy(nn->plabel, labels, s * sizeof(size_t));
cleanup:
    return st;
}

/* The PCA rank: pca_rank, or the fewest leading components reaching pca_energy of the total
 * (at least one); never past the nr components with energy. sv: the kk singular values. */
static size_t pca_components(const mct_nearest_options *o, const double *sv, size_t kk, size_t nr) {
    size_t k = o->pca_rank;
    if (k == 0) {
        double tot = mct_sumsq(sv, kk), acc = sv[0] * sv[0];
        k = 1;
        while (k < kk && acc < o->pca_energy * tot) {
            acc += sv[k] * sv[k];
            k++;
        }
    }
    return k > nr ? nr : k;
}

/* PCA: the samples' coefficients (x_i - mean) V on the leading right singular vectors V of
 * the centred samples, each with its largest-magnitude entry positive; V^T on the device. */
static mct_status pca_prototypes(mct_nearest *nn, const double *x, const size_t *labels,
                                 const mct_nearest_options *o, double **proto) {
    mct_context *ctx = nn->ctx;
    mct_status st = MCT_OK;
    size_t s = nn->s, t = nn->t, kk = s < t ? s : t;
    double *mean = calloc(t, sizeof(double)), *xc = malloc(s * t * sizeof(double));
    double *u = malloc(s * kk * sizeof(double)), *sv = malloc(kk * sizeof(double));
    double *vt = malloc(kk * t * sizeof(double));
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
    size_t k = pca_components(o, sv, kk, nr);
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
    double *pr = *proto = malloc(s * k * sizeof(double));
    nn->plabel = malloc(s * sizeof(size_t));
    nn->muv = malloc(k * sizeof(double));
    MCT_CHECK(!pr || !nn->plabel || !nn->muv, MCT_ERR_NOMEM, "mct_nearest_create: malloc failed");
    memcpy(nn->plabel, labels, s * sizeof(size_t));
    /* the samples' coefficients (x_i - mean) V = U diag(s) */
    for (size_t i = 0; i < s; i++)
        for (size_t l = 0; l < k; l++) pr[i * k + l] = u[i * kk + l] * sv[l];
    for (size_t l = 0; l < k; l++) {
        double v = 0;
        for (size_t e = 0; e < t; e++) v += mean[e] * vt[l * t + e];
        nn->muv[l] = v;
    }
    MCT_TRY(mct_buffer(ctx, k * t * sizeof(double), vt, &nn->vt));
cleanup:
    free(mean);
    free(xc);
    free(u);
    free(sv);
    free(vt);
    return st;
}

mct_status mct_nearest_create(mct_context *ctx, const double *x, size_t s, size_t t,
                              const size_t *labels, const mct_nearest_options *opts,
                              mct_nearest **out) {
    if (!ctx) return MCT_ERR_INVALID_ARG;
    mct_clear_error(ctx);
    mct_status st = MCT_OK;
    mct_nearest *nn = NULL;
    double *proto = NULL;
    const size_t shape[2] = {s, t};
    size_t total, nc = 0;
    MCT_CHECK(!out, MCT_ERR_INVALID_ARG, "mct_nearest_create: out is NULL");
    *out = NULL;
    MCT_CHECK(!x || !labels, MCT_ERR_INVALID_ARG, "mct_nearest_create: %s is NULL",
              !x ? "x" : "labels");
    MCT_TRY(mct_check_shape(ctx, shape, 2, &total, "mct_nearest_create: x (S x T)"));
    mct_nearest_options o = opts ? *opts : mct_nearest_options_default();
    MCT_TRY(check_options(ctx, &o, s, t));
    for (size_t e = 0; e < total; e++)
        MCT_CHECK(!isfinite(x[e]), MCT_ERR_INVALID_ARG,
                  "mct_nearest_create: x[%zu, %zu] is not finite", e / t, e % t);
    MCT_TRY(count_classes(ctx, labels, s, t, &nc));
    nn = calloc(1, sizeof *nn);
    MCT_CHECK(!nn, MCT_ERR_NOMEM, "mct_nearest_create: calloc failed");
    nn->ctx = ctx;
    nn->method = o.method;
    nn->s = s;
    nn->t = t;
    nn->c = nc;
    if (o.method == MCT_METHOD_NEAREST_MEAN)
        MCT_TRY(class_means(nn, x, labels, &proto));
    else if (o.method == MCT_METHOD_NEAREST)
        MCT_TRY(samples(nn, x, labels, &proto));
    else
        MCT_TRY(pca_prototypes(nn, x, labels, &o, &proto));
    nn->pnorm = malloc(nn->p * sizeof(double));
    MCT_CHECK(!nn->pnorm, MCT_ERR_NOMEM, "mct_nearest_create: malloc failed");
    for (size_t k = 0; k < nn->p; k++) nn->pnorm[k] = mct_sumsq(proto + k * nn->len, nn->len);
    MCT_TRY(mct_buffer(ctx, nn->p * nn->len * sizeof(double), proto, &nn->protos));
    *out = nn;
    nn = NULL;
cleanup:
    free(proto);
    mct_nearest_destroy(nn);
    return st;
}

mct_status mct_nearest_classify(mct_nearest *nn, const double *queries, size_t q, double *distances,
                                size_t *nearest, size_t *label) {
    if (!nn) return MCT_ERR_INVALID_ARG;
    mct_context *ctx = nn->ctx;
    mct_clear_error(ctx);
    mct_status st = MCT_OK;
    size_t P = nn->p, L = nn->len, T = nn->t;
    double *coef = NULL, *ip = NULL;
    const double *a = queries;
    MCT_TRY(mct_check_queries(ctx, queries, q, T, NULL, "mct_nearest_classify"));
    ip = malloc(q * P * sizeof(double));
    MCT_CHECK(!ip, MCT_ERR_NOMEM, "mct_nearest_classify: malloc(%zu x %zu) failed", q, P);
    if (nn->method == MCT_METHOD_PCA) {
        coef = malloc(q * L * sizeof(double));
        MCT_CHECK(!coef, MCT_ERR_NOMEM, "mct_nearest_classify: malloc failed");
        /* (d - mean) V = d V - mean V: one device product over T */
        MCT_TRY(mct_dev_inner(ctx, queries, q, T, nn->vt, L, coef));
        for (size_t i = 0; i < q; i++)
            for (size_t l = 0; l < L; l++) coef[i * L + l] -= nn->muv[l];
        a = coef;
    }
    MCT_TRY(mct_dev_inner(ctx, a, q, L, nn->protos, P, ip));
    for (size_t i = 0; i < q; i++) {
        double dd = mct_sumsq(a + i * L, L);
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
