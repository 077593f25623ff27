/* test_nearest.c - nearest neighbour, nearest class mean and PCA (lib/nearest.c): each
 * against a naive loop on random data, and every error path. */
#include "testutil.h"

static mct_context *ctx;

/* ---- naive helpers --------------------------------------------------------------------------- */

/* Cyclic Jacobi eigen-decomposition of the symmetric n x n a (destroyed): eigenvalues w,
 * eigenvectors as the columns of v, descending. */
static void jacobi_eig(double *a, size_t n, double *w, double *v) {
    for (size_t i = 0; i < n; i++)
        for (size_t j = 0; j < n; j++) v[i * n + j] = i == j;
    for (int sweep = 0; sweep < 100; sweep++) {
        double off = 0, tot = 0;
        for (size_t i = 0; i < n; i++)
            for (size_t j = 0; j < n; j++) {
                tot += a[i * n + j] * a[i * n + j];
                if (i != j) off += a[i * n + j] * a[i * n + j];
            }
        if (off <= 1e-32 * tot) break;
        for (size_t p = 0; p < n; p++)
            for (size_t q = p + 1; q < n; q++) {
                double apq = a[p * n + q];
                if (apq == 0) continue;
                double th = (a[q * n + q] - a[p * n + p]) / (2 * apq);
                double t = (th >= 0 ? 1.0 : -1.0) / (fabs(th) + sqrt(th * th + 1));
                double c = 1 / sqrt(t * t + 1), s = t * c;
                for (size_t k = 0; k < n; k++) {
                    double akp = a[k * n + p], akq = a[k * n + q];
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for (size_t k = 0; k < n; k++) {
                    double apk = a[p * n + k], aqk = a[q * n + k];
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
                for (size_t k = 0; k < n; k++) {
                    double vkp = v[k * n + p], vkq = v[k * n + q];
                    v[k * n + p] = c * vkp - s * vkq;
                    v[k * n + q] = s * vkp + c * vkq;
                }
            }
    }
    /* descending: out of the pairs not taken yet, the largest value (the first on ties) and
     * its column, from copies */
    double *w0 = malloc(n * sizeof(double)), *v0 = malloc(n * n * sizeof(double));
    unsigned char *taken = calloc(n, 1);
    for (size_t i = 0; i < n; i++) w0[i] = a[i * n + i];
    memcpy(v0, v, n * n * sizeof(double));
    for (size_t i = 0; i < n; i++) {
        size_t b = n;
        for (size_t j = 0; j < n; j++)
            if (!taken[j] && (b == n || w0[j] > w0[b])) b = j;
        taken[b] = 1;
        w[i] = w0[b];
        for (size_t k = 0; k < n; k++) v[k * n + i] = v0[k * n + b];
    }
    free(w0);
    free(v0);
    free(taken);
}

/* ---- nearest, class mean, PCA vs naive ------------------------------------------------------- */

/* Random samples x (s x t) with labels i % nc, queries q (nq x t), and the outputs of
 * mct_nearest_classify. */
typedef struct {
    size_t s, t, nc, nq;
    double *x, *q, *dist;
    size_t *lab, *near, *pl;
} samples;

/* A model of the samples with options o (NULL: 1-NN), and its classification of the
 * queries into sm's outputs. */
static mct_nearest *fit(const samples *sm, const mct_nearest_options *o) {
    mct_nearest *nn = NULL;
    CHECK_OK(ctx, mct_nearest_create(ctx, sm->x, sm->s, sm->t, sm->lab, o, &nn));
    if (nn) CHECK_OK(ctx, mct_nearest_classify(nn, sm->q, sm->nq, sm->dist, sm->near, sm->pl));
    return nn;
}

static void check_1nn(const samples *sm) {
    size_t s = sm->s, t = sm->t;
    const double *x = sm->x, *q = sm->q;
    double *dist = sm->dist;
    mct_nearest *nn = fit(sm, NULL);
    if (!nn) return;
    double werr = 0;
    for (size_t k = 0; k < sm->nq; k++) {
        size_t arg = 0;
        double bd = INFINITY, scale = 0;
        for (size_t i = 0; i < s; i++) {
            double v = 0;
            for (size_t e = 0; e < t; e++) {
                double w = q[k * t + e] - x[i * t + e];
                v += w * w;
            }
            scale = fmax(scale, dot(q + k * t, q + k * t, t) + dot(x + i * t, x + i * t, t));
            if (v < bd) bd = v, arg = i;
            werr = fmax(werr, fabs(v - dist[k * s + i]));
        }
        werr /= scale;
        CHECK(sm->near[k] == arg && sm->pl[k] == sm->lab[arg], "1-NN: %zu vs naive %zu",
              sm->near[k], arg);
    }
    CHECK(werr < 1e-12, "1-NN distances vs naive %.3g", werr);
    printf("%-44s 1-NN distances %.1e\n", "nearest (random)", werr);
    size_t P = 0, C = 0, L = 0;
    mct_nearest_sizes(nn, &P, &C, &L);
    CHECK(P == s && C == sm->nc && L == t, "sizes %zu %zu %zu", P, C, L);
    /* a sample is its own nearest neighbour */
    CHECK_OK(ctx, mct_nearest_classify(nn, x + 5 * t, 1, dist, sm->near, sm->pl));
    CHECK(sm->near[0] == 5 && dist[5] < 1e-12 * dot(x + 5 * t, x + 5 * t, t),
          "own sample: %zu %.3g", sm->near[0], dist[5]);
    mct_nearest_destroy(nn);
}

static void check_class_mean(const samples *sm) {
    size_t s = sm->s, t = sm->t, nc = sm->nc;
    const double *x = sm->x, *q = sm->q;
    const size_t *lab = sm->lab;
    mct_nearest_options o = mct_nearest_options_default();
    o.method = MCT_METHOD_NEAREST_MEAN;
    mct_nearest *nn = fit(sm, &o);
    if (!nn) return;
    double *mean = calloc(nc * t, sizeof(double));
    for (size_t i = 0; i < s; i++)
        for (size_t e = 0; e < t; e++) mean[lab[i] * t + e] += x[i * t + e];
    for (size_t c = 0; c < nc; c++) {
        size_t cnt = 0;
        for (size_t i = 0; i < s; i++) cnt += lab[i] == c;
        for (size_t e = 0; e < t; e++) mean[c * t + e] /= (double)cnt;
    }
    double werr = 0;
    for (size_t k = 0; k < sm->nq; k++) {
        size_t arg = 0;
        double bd = INFINITY;
        for (size_t c = 0; c < nc; c++) {
            double v = 0;
            for (size_t e = 0; e < t; e++)
                v += (q[k * t + e] - mean[c * t + e]) * (q[k * t + e] - mean[c * t + e]);
            if (v < bd) bd = v, arg = c;
            werr = fmax(werr, fabs(v - sm->dist[k * nc + c]) / dot(q + k * t, q + k * t, t));
        }
        CHECK(sm->near[k] == arg && sm->pl[k] == arg, "class mean: %zu vs naive %zu", sm->pl[k],
              arg);
    }
    CHECK(werr < 1e-12, "class-mean distances vs naive %.3g", werr);
    printf("%-44s class-mean distances %.1e\n", "nearest mean (random)", werr);
    CHECK_OK(ctx, mct_nearest_classify(nn, mean + 2 * t, 1, sm->dist, sm->near, sm->pl));
    CHECK(sm->pl[0] == 2, "a class mean is its own class (%zu)", sm->pl[0]);
    mct_nearest_destroy(nn);
    free(mean);
}

/* The naive PCA: mu (t) = the samples' mean, xc (s x t) the centred samples, and the
 * eigenpairs (w, v: s x s) of their Gram matrix by Jacobi. */
static void naive_pca(const samples *sm, double *mu, double *xc, double *w, double *v) {
    size_t s = sm->s, t = sm->t;
    const double *x = sm->x;
    double *g = malloc(s * s * sizeof(double));
    for (size_t i = 0; i < s; i++)
        for (size_t e = 0; e < t; e++) mu[e] += x[i * t + e] / (double)s;
    for (size_t i = 0; i < s; i++)
        for (size_t e = 0; e < t; e++) xc[i * t + e] = x[i * t + e] - mu[e];
    for (size_t i = 0; i < s; i++)
        for (size_t j = 0; j < s; j++) g[i * s + j] = dot(xc + i * t, xc + j * t, t);
    jacobi_eig(g, s, w, v);
    free(g);
}

/* PCA with rank kr vs a Jacobi eigen-decomposition of the centred Gram matrix; span: the
 * dimensions the centred samples span. */
static void check_pca_rank(const samples *sm, size_t kr, size_t span) {
    size_t s = sm->s, t = sm->t, nq = sm->nq;
    const double *q = sm->q;
    double *dist = sm->dist;
    size_t *near = sm->near;
    mct_nearest_options o = mct_nearest_options_default();
    o.method = MCT_METHOD_PCA;
    o.pca_rank = kr;
    mct_nearest *nn = fit(sm, &o);
    if (!nn) return;
    size_t kept = 0;
    mct_nearest_sizes(nn, NULL, NULL, &kept);
    size_t want = kr < span ? kr : span, k = kept;
    CHECK(kept == want, "PCA rank %zu keeps %zu components, want %zu", kr, kept, want);
    double *mu = calloc(t, sizeof(double)), *xc = malloc(s * t * sizeof(double));
    double *w = malloc(s * sizeof(double)), *v = malloc(s * s * sizeof(double));
    double *cs = malloc(s * k * sizeof(double)), *cq = malloc(k * sizeof(double));
    naive_pca(sm, mu, xc, w, v);
    /* coefficient of sample i on component l: sqrt(w_l) v[i, l] (up to a sign per l) */
    for (size_t i = 0; i < s; i++)
        for (size_t l = 0; l < k; l++) cs[i * k + l] = sqrt(fmax(w[l], 0)) * v[i * s + l];
    double werr = 0;
    for (size_t kq = 0; kq < nq; kq++) {
        /* query coefficient: (q - mu) . Xc^T v_l / sqrt(w_l) */
        for (size_t l = 0; l < k; l++) {
            double c = 0;
            for (size_t i = 0; i < s; i++) {
                double qi = 0;
                for (size_t e = 0; e < t; e++) qi += (q[kq * t + e] - mu[e]) * xc[i * t + e];
                c += qi * v[i * s + l];
            }
            cq[l] = w[l] > 1e-12 * w[0] ? c / sqrt(w[l]) : 0.0;
        }
        size_t arg = 0;
        double bd = INFINITY, scale = dot(cq, cq, k);
        for (size_t i = 0; i < s; i++) {
            double dd = 0;
            for (size_t l = 0; l < k; l++) {
                double d = cq[l] - cs[i * k + l];
                dd += d * d;
            }
            scale = fmax(scale, dot(cs + i * k, cs + i * k, k));
            if (dd < bd) bd = dd, arg = i;
            werr = fmax(werr, fabs(dd - dist[kq * s + i]));
        }
        werr /= scale;
        CHECK(near[kq] == arg, "PCA rank %zu: nearest %zu vs naive %zu", k, near[kq], arg);
    }
    CHECK(werr < 1e-10, "PCA rank %zu distances vs naive %.3g", k, werr);
    printf("PCA rank %-35zu distances %.1e\n", k, werr);
    CHECK_OK(ctx, mct_nearest_classify(nn, sm->x + 3 * t, 1, dist, near, sm->pl));
    if (k == span) CHECK(near[0] == 3, "PCA rank %zu: own sample (%zu)", k, near[0]);
    free(mu);
    free(xc);
    free(w);
    free(v);
    free(cs);
    free(cq);
    mct_nearest_destroy(nn);
}

/* energy: 1.0 keeps every component with energy; a tiny fraction keeps one */
static void check_pca_energy(const samples *sm, size_t span) {
    mct_nearest *nn = NULL;
    size_t L = 0;
    mct_nearest_options o = mct_nearest_options_default();
    o.method = MCT_METHOD_PCA;
    o.pca_rank = 0;
    o.pca_energy = 1e-9;
    CHECK_OK(ctx, mct_nearest_create(ctx, sm->x, sm->s, sm->t, sm->lab, &o, &nn));
    mct_nearest_sizes(nn, NULL, NULL, &L);
    CHECK(L == 1, "energy 1e-9 keeps 1 component, got %zu", L);
    mct_nearest_destroy(nn);
    nn = NULL;
    o.pca_energy = 1.0;
    CHECK_OK(ctx, mct_nearest_create(ctx, sm->x, sm->s, sm->t, sm->lab, &o, &nn));
    mct_nearest_sizes(nn, NULL, NULL, &L);
    CHECK(L == span, "energy 1 keeps %zu components, the centred samples span %zu", L, span);
    mct_nearest_destroy(nn);
}

static void nearest_naive(size_t s, size_t t, size_t nc, size_t nq) {
    samples sm = {s, t, nc, nq, NULL, NULL, NULL, NULL, NULL, NULL};
    sm.x = rand_array(s * t); /* x first, then q: the order the random numbers are drawn in */
    sm.q = rand_array(nq * t);
    sm.dist = malloc(nq * s * sizeof(double));
    sm.lab = malloc(s * sizeof(size_t));
    sm.near = malloc(nq * sizeof(size_t));
    sm.pl = malloc(nq * sizeof(size_t));
    for (size_t i = 0; i < s; i++) sm.lab[i] = i % nc;
    check_1nn(&sm);
    check_class_mean(&sm);
    size_t span = s - 1 < t ? s - 1 : t; /* dimensions the centred samples span */
    for (size_t kr = 1; kr <= (s < t ? s : t); kr += (kr < 4 ? 1 : s / 3))
        check_pca_rank(&sm, kr, span);
    check_pca_energy(&sm, span);
    free(sm.x);
    free(sm.q);
    free(sm.dist);
    free(sm.lab);
    free(sm.near);
    free(sm.pl);
}

/* ---- error paths ----------------------------------------------------------------------------- */

static void errors(void) {
    size_t t = 8;
    double *d = rand_array(6 * t), q[16], out[64];
    size_t best[8], lab[6] = {0, 1, 0, 1, 0, 1};
    for (int k = 0; k < 16; k++) q[k] = rng_uniform();
    mct_nearest *nn = (mct_nearest *)&nn;
    mct_nearest_options no = mct_nearest_options_default();
    EXPECT(mct_nearest_create(NULL, d, 6, t, lab, NULL, &nn), MCT_ERR_INVALID_ARG);
    EXPECT(mct_nearest_create(ctx, d, 6, t, lab, NULL, NULL), MCT_ERR_INVALID_ARG);
    EXPECT(mct_nearest_create(ctx, NULL, 6, t, lab, NULL, &nn), MCT_ERR_INVALID_ARG);
    CHECK(nn == NULL, "out is NULL after a failure");
    EXPECT(mct_nearest_create(ctx, d, 6, t, NULL, NULL, &nn), MCT_ERR_INVALID_ARG);
    CHECK(strstr(mct_context_last_error(ctx), "labels") != NULL, "names labels: %s",
          mct_context_last_error(ctx));
    EXPECT(mct_nearest_create(ctx, d, 0, t, lab, NULL, &nn), MCT_ERR_INVALID_ARG);
    no.method = MCT_METHOD_MULTILINEAR;
    EXPECT(mct_nearest_create(ctx, d, 6, t, lab, &no, &nn), MCT_ERR_INVALID_ARG);
    no.method = MCT_METHOD_PCA;
    no.pca_rank = 7;
    EXPECT(mct_nearest_create(ctx, d, 6, t, lab, &no, &nn), MCT_ERR_RANK);
    no.pca_rank = 0;
    no.pca_energy = 0;
    EXPECT(mct_nearest_create(ctx, d, 6, t, lab, &no, &nn), MCT_ERR_INVALID_ARG);
    no.pca_energy = 1.5;
    EXPECT(mct_nearest_create(ctx, d, 6, t, lab, &no, &nn), MCT_ERR_INVALID_ARG);
    CHECK(strstr(mct_context_last_error(ctx), "pca_energy") != NULL, "names pca_energy: %s",
          mct_context_last_error(ctx));
    no.method = MCT_METHOD_NEAREST_MEAN;
    size_t gap[6] = {0, 2, 0, 2, 0, 2}; /* class 1 has no sample */
    EXPECT(mct_nearest_create(ctx, d, 6, t, gap, &no, &nn), MCT_ERR_INVALID_ARG);
    CHECK(strstr(mct_context_last_error(ctx), "class 1") != NULL, "names the class: %s",
          mct_context_last_error(ctx));
    size_t huge[6] = {0, SIZE_MAX, 0, 1, 0, 1};
    EXPECT(mct_nearest_create(ctx, d, 6, t, huge, NULL, &nn), MCT_ERR_INVALID_ARG);
    d[9] = NAN;
    EXPECT(mct_nearest_create(ctx, d, 6, t, lab, NULL, &nn), MCT_ERR_INVALID_ARG);
    d[9] = 0.25;
    CHECK_OK(ctx, mct_nearest_create(ctx, d, 6, t, gap, NULL, &nn)); /* 1-NN: gaps are fine */
    EXPECT(mct_nearest_classify(NULL, q, 1, out, best, best + 1), MCT_ERR_INVALID_ARG);
    EXPECT(mct_nearest_classify(nn, NULL, 1, out, best, best + 1), MCT_ERR_INVALID_ARG);
    EXPECT(mct_nearest_classify(nn, q, 0, out, best, best + 1), MCT_ERR_INVALID_ARG);
    q[2] = NAN;
    EXPECT(mct_nearest_classify(nn, q, 1, out, best, best + 1), MCT_ERR_INVALID_ARG);
    q[2] = 0;
    EXPECT(mct_nearest_classify(nn, q, 2, NULL, NULL, NULL), MCT_OK);
    mct_nearest_destroy(nn);
    mct_nearest_destroy(NULL);

    free(d);
}

int main(void) {
    ctx = test_context();
    rng_seed(2024);
    nearest_naive(24, 70, 4, 6);
    nearest_naive(9, 5, 3, 4); /* T < S */
    errors();
    mct_context_destroy(ctx);
    return test_report("test_nearest");
}
