/* recognize_fast.c - the compressed paths' routes (recognize_internal.h): the fast routes'
 * database side, built once by mct_fast_setup, and every route's factors of one candidate
 * (query q with cell k substituted), called by the batched loop of recognize_batch.c.
 *
 *   svd       three LAPACK SVDs of the coordinate tensor Y (the svd path, and the downdate
 *             route's left-over queries): O(K^3) per candidate;
 *   bases     C0 without row k has a precomputed SVD; the candidate appends the query's row,
 *             an SVD update by the secular equation (secular.c): O(K^2);
 *   downdate  the query appended to C0 once per query (mct_downdate_prepare), then each
 *             candidate deletes its cell's row, an inverted downdate: O(K^2).
 * Both fast routes take modes 1 and 2 from the database's M x M and N x N Gram matrices,
 * changed in the substituted row and column (mode12_factors).
 */
#include "recognize_internal.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <cblas.h>
#include <lapacke.h>

/* ---- the fast routes' database side ---------------------------------------------------------- */

/* The bases route's database side. Removing cell k's fibre from the database
 * leaves C0 without its row k, C0_{-k} = U_k diag(lk) Q_k^T (singular values lk
 * zero-padded to r3). A candidate (cell k replaced by the query) appends one row
 * to diag(lk) in the basis Q_k: an SVD update by the secular equation
 * (mct_route_bases, secular.c). Q_k comes from an SVD of C0_{-k}, not from a
 * downdate of the Gram matrix: the downdate cancels, and loses the small singular
 * values' digits (about eps (s_1/s_c)^2 relative) that motion data, with its
 * dominant mean motion, relies on. The fibres in the basis Q_k, C0 Q_k, are what
 * the device multiplies for every candidate of cell k (the bases route: device
 * products, or MCT_FAST_ROUTE=bases). Memory: K r3 (r3 + K) doubles; past
 * MCT_UPDATE_BYTES (or the environment's MCT_FAST_MAX_BYTES) the recognizer takes
 * the svd path instead (the same scores, O(K^3) per candidate). */
#define MCT_UPDATE_BYTES ((size_t)1 << 30)

/* bases_setup's loop over cells: the SVD of C0 without its row k, for every k */
typedef struct {
    mct_loop loop;
    mct_recognizer *r;
    size_t rows, ns;
} setup_job;

static void setup_worker(void *arg, unsigned tid) {
    (void)tid;
    setup_job *j = arg;
    mct_recognizer *r = j->r;
    size_t K = r->k, r3 = r->r[2], rows = j->rows, ns = j->ns;
    double *a = malloc((rows * r3 + r3 * r3 + r3 + ns) * sizeof(double));
    if (!a) {
        atomic_store(&j->loop.failed, 1);
        return;
    }
    double *vt = a + rows * r3, *sv = vt + r3 * r3, *superb = sv + r3;
    for (;;) {
        size_t k = atomic_fetch_add(&j->loop.next, 1);
        if (k >= K || atomic_load(&j->loop.failed)) break;
        for (size_t cell = 0, o = 0; cell < K; cell++)
            if (cell != k) memcpy(a + (o++) * r3, r->c0 + cell * r3, r3 * sizeof(double));
        lapack_int info =
            LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'N', 'A', (lapack_int)rows, (lapack_int)r3, a,
                           (lapack_int)r3, sv, NULL, 1, vt, (lapack_int)r3, superb);
        if (info != 0) {
            atomic_store(&j->loop.failed, 1);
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
    size_t K = r->k, r3 = r->r[2], ucols = r3 < K ? K : r3, ubytes;
    mct_blas_region region = {0, 0, 0};
    double *a = NULL, *u = NULL, *vt = NULL, *superb = NULL;
    MCT_CHECK(mct_bytes_overflow(K, ucols, sizeof(double), &ubytes), MCT_ERR_OVERFLOW,
              "mct_recognizer_create: the fast path's %zu x %zu left vectors overflow", K, ucols);
    a = malloc(K * r3 * sizeof(double));
    u = malloc(ubytes);
    vt = malloc(r3 * r3 * sizeof(double));
    superb = malloc(r3 * sizeof(double));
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
    region = mct_blas_enter(1); /* room for OpenBLAS's buffer (headroom.c) */
    if (!region.granted) {
        st = mct_blas_nomem(ctx, "mct_recognizer_create");
        goto cleanup;
    }
    lapack_int info =
        LAPACKE_dgesdd(LAPACK_ROW_MAJOR, 'A', (lapack_int)K, (lapack_int)r3, a, (lapack_int)r3,
                       r->sc, u, (lapack_int)ucols, vt, (lapack_int)r3);
    if (info > 0) {
        memcpy(a, r->c0, K * r3 * sizeof(double));
        info = LAPACKE_dgesvd(LAPACK_ROW_MAJOR, r3 < K ? 'A' : 'S', 'A', (lapack_int)K,
                              (lapack_int)r3, a, (lapack_int)r3, r->sc, u, (lapack_int)ucols, vt,
                              (lapack_int)r3, superb);
    }
    mct_blas_leave(region);
    region.counted = 0;
    MCT_CHECK(info != 0, MCT_ERR_LAPACK,
              "mct_recognizer_create: the SVD (LAPACKE_dgesdd, then dgesvd) of the database's "
              "T-mode coordinates (%zu x %zu) failed (info %d)",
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
    mct_blas_leave(region);
    free(a);
    free(u);
    free(vt);
    free(superb);
    return st;
}

/* The fast path's Gram matrices: C0 C0^T and the database's mode-1 and mode-2 Grams. */
static mct_status fast_grams(mct_recognizer *r) {
    mct_context *ctx = r->ctx;
    mct_status st = MCT_OK;
    size_t M = r->m, N = r->n, K = r->k, r3 = r->r[2], bytes;
    MCT_CHECK(mct_bytes_overflow(K, K, sizeof(double), &bytes), MCT_ERR_OVERFLOW,
              "mct_recognizer_create: the fast path's K x K Gram (K = %zu) overflows", K);
    r->gf = malloc(bytes);
    r->g1 = calloc(M * M, sizeof(double));
    r->g2 = calloc(N * N, sizeof(double));
    MCT_CHECK(!r->gf || !r->g1 || !r->g2, MCT_ERR_NOMEM,
              "mct_recognizer_create: malloc for the fast path's Gram matrices (K = %zu) failed",
              K);
    mct_blas_region region = mct_blas_enter(1); /* room for OpenBLAS's buffer (headroom.c) */
    if (!region.granted) {
        st = mct_blas_nomem(ctx, "mct_recognizer_create");
        goto cleanup;
    }
    cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasTrans, (int)K, (int)K, (int)r3, 1.0, r->c0,
                (int)r3, r->c0, (int)r3, 0.0, r->gf, (int)K);
    mct_blas_leave(region);
    for (size_t i = 0; i < M; i++)
        for (size_t i2 = 0; i2 < M; i2++)
            for (size_t j = 0; j < N; j++) r->g1[i * M + i2] += r->gf[(i * N + j) * K + i2 * N + j];
    for (size_t j = 0; j < N; j++)
        for (size_t j2 = 0; j2 < N; j2++)
            for (size_t i = 0; i < M; i++) r->g2[j * N + j2] += r->gf[(i * N + j) * K + i * N + j2];
cleanup:
    return st;
}

/* The bases route's database side: the SVD of C0 without row k for every k, and C0 Q_k on
 * the host (host products) or the device. */
static mct_status bases_setup(mct_recognizer *r) {
    mct_context *ctx = r->ctx;
    mct_status st = MCT_OK;
    size_t K = r->k, r3 = r->r[2], kk, qbytes, pbytes;
    double *pk = NULL;
    MCT_CHECK(mct_mul_overflows(K, K, &kk) || mct_bytes_overflow(kk, r3, sizeof(double), &pbytes) ||
                  mct_bytes_overflow(K * r3, r3, sizeof(double), &qbytes),
              MCT_ERR_OVERFLOW,
              "mct_recognizer_create: the fast path's %zu bases (r3 = %zu) overflow", K, r3);
    r->lk = calloc(K * r3, sizeof(double));
    r->qk = malloc(qbytes);
    pk = malloc(pbytes);
    MCT_CHECK(!r->lk || !r->qk || !pk, MCT_ERR_NOMEM,
              "mct_recognizer_create: malloc for the fast path's %zu bases failed", K);
    size_t rows = K - 1, ns = rows < r3 ? rows : r3;
    setup_job job = {{0, 0}, r, rows, ns};
    if (rows == 0) {
        /* one cell: removing it leaves nothing, Q_k = I and lk = 0 */
        for (size_t i = 0; i < r3 * r3; i++) r->qk[i] = i % (r3 + 1) == 0;
    } else {
        mct_parallel(mct_num_threads(K), setup_worker, &job);
    }
    int failed = atomic_load(&job.loop.failed);
    MCT_CHECK(failed, MCT_ERR_LAPACK,
              "mct_recognizer_create: LAPACKE_dgesvd of the database without one fibre failed");
    mct_blas_region region = mct_blas_enter(1); /* room for OpenBLAS's buffer (headroom.c) */
    if (!region.granted) {
        st = mct_blas_nomem(ctx, "mct_recognizer_create");
        goto cleanup;
    }
    for (size_t k = 0; k < K; k++)
        cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)K, (int)r3, (int)r3, 1.0, r->c0,
                    (int)r3, r->qk + k * r3 * r3, (int)r3, 0.0, pk + k * K * r3, (int)r3);
    mct_blas_leave(region);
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

mct_status mct_fast_setup(mct_recognizer *r) {
    size_t K = r->k, r3 = r->r[2];
    /* host products take the downdate route; MCT_FAST_ROUTE=bases (a diagnostic, for
     * benchmarks) and device products, whose kernels read per-cell bases, take the bases */
    const char *route = getenv("MCT_FAST_ROUTE");
    int downdate = r->o.products == MCT_PRODUCTS_HOST && !(route && strcmp(route, "bases") == 0);
    double cap = (double)MCT_UPDATE_BYTES;
    const char *env = getenv("MCT_FAST_MAX_BYTES"); /* a larger budget, for big benchmarks */
    if (env && *env && strtod(env, NULL) > 0) cap = strtod(env, NULL);
    if (!downdate && (double)K * (double)r3 * (double)(r3 + K) * sizeof(double) > cap) {
        r->o.path = MCT_PATH_SVD;
        r->route = MCT_ROUTE_SVD;
        return MCT_OK;
    }
    r->route = downdate ? MCT_ROUTE_DOWNDATE : MCT_ROUTE_BASES;
    mct_status st = fast_grams(r);
    if (st != MCT_OK) return st;
    return downdate ? downdate_setup(r) : bases_setup(r);
}

/* ---- scratch --------------------------------------------------------------------------------- */

int mct_cand_scratch_init(const mct_recognizer *r, int svd, int update, mct_cand_scratch *w) {
    size_t M = r->m, N = r->n, K = r->k, R = r->r[2] + 1;
    int ok = 1;
    memset(w, 0, sizeof *w);
    if (update) { /* b, dg, lam (R each), q2 (R x R), gm (the larger Gram), wv (M + N), l1 */
        w->b = malloc((4 * R + R * R + M * M + N * N + M + N + R * (R + 1)) * sizeof(double));
        w->work = malloc(mct_rank1_svd_work(R) * sizeof(double));
        w->iwork = malloc(3 * R * sizeof(size_t));
        ok = w->b && w->work && w->iwork;
        if (ok) {
            w->dg = w->b + R;
            w->lam = w->dg + R;
            w->q2 = w->lam + R;
            w->gm = w->q2 + R * R;
            w->wv = w->gm + (M * M > N * N ? M * M : N * N);
            w->l1 = w->wv + M + N;
        }
    }
    if (svd) {
        size_t ysz = K * R, usz = K * R + M * M + N * N;
        w->y = malloc(ysz * sizeof(double));
        w->y2 = malloc(ysz * sizeof(double));
        w->u = malloc(usz * sizeof(double));
        w->s = malloc((K + M + N + R) * sizeof(double));
        w->vt = malloc(R * R * sizeof(double));
        w->big = malloc(usz * sizeof(double));
        ok = ok && w->y && w->y2 && w->u && w->s && w->vt && w->big;
    }
    return ok;
}

void mct_cand_scratch_free(mct_cand_scratch *w) {
    double *all[] = {w->y, w->y2, w->u, w->s, w->vt, w->big, w->b, w->work};
    for (size_t e = 0; e < sizeof all / sizeof all[0]; e++) free(all[e]);
    free(w->iwork);
    memset(w, 0, sizeof *w);
}

/* ---- the svd route --------------------------------------------------------------------------- */

double mct_align_sign(const double *old, size_t ko, const double *nw, size_t kn, size_t rows,
                      size_t c) {
    double s = 0;
    for (size_t i = 0; i < rows; i++) s += old[i * ko + c] * nw[i * kn + c];
    return s < 0 ? -1.0 : 1.0;
}

/* The svd route (the svd path, and the downdate route's left-over queries): per problem
 * (query q, cell k), the three SVDs of the coordinate tensor Y and the aligned, transposed
 * factors U1t (r1 x M), U2t (r2 x N), Pt (r3 x R). Scratch is per thread. */
static mct_status candidate_factors(const mct_recognizer *r, const double *cq, size_t k,
                                    double *u1t, double *u2t, double *pt, mct_cand_scratch *w) {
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
        double sg = a < k1 ? mct_align_sign(r->u1, r1, w->u, k1, M, a) : 0.0;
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
        double sg = b < k2 ? mct_align_sign(r->u2, r2, w->u, k2, N, b) : 0.0;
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

int mct_route_svd(const mct_recognizer *r, const mct_query_batch *qb, size_t q, size_t k,
                  mct_candidate *c, mct_cand_scratch *w) {
    size_t R = r->r[2] + 1;
    const double *cq = qb->cq + q * R;
    mct_status st = candidate_factors(r, cq, k, c->u1t, c->u2t, c->pt, w);
    memcpy(c->ybuf, cq, R * sizeof(double));
    c->yk = c->ybuf;
    c->base = r->c0;
    c->bc = r->r[2];
    return st != MCT_OK;
}

/* ---- the bases route ------------------------------------------------------------------------- */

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

/* Eigenvectors of the symmetric n x n g (destroyed) as sign-aligned transposed
 * factor rows: ut[a, i] = +-v_a[i] for a < rank, aligned with old (n x rank).
 * Up to 24 rows small_eigen.c (2-3x faster there), else column-major LAPACK on the
 * symmetric g: no transposes; either way vector a (ascending order) lands in row a of g. */
static int gram_factor(double *g, size_t n, double *w, const double *old, size_t rank, double *ut) {
    double e[24], g0[24 * 24];
    int bad = -1;
    if (n <= 24) { /* small_eigen.c, or LAPACK where it gives up (its refusals, mct_small_syev) */
        memcpy(g0, g, n * n * sizeof(double));
        bad = mct_small_syev(g, n, w, e);
        if (bad) memcpy(g, g0, n * n * sizeof(double));
    }
    if (bad)
        bad = LAPACKE_dsyevd(LAPACK_COL_MAJOR, 'V', 'U', (lapack_int)n, g, (lapack_int)n, w);
    if (bad != 0) return -1;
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

/* Modes 1 and 2 of a candidate (cell k, the query's inner products gq and |cq|^2 qq):
 * the database's Grams with the substituted subject's (action's) row and column changed,
 * then their aligned eigenvectors. */
static int mode12_factors(const mct_recognizer *r, const double *gq, double qq, size_t k,
                          double *u1t, double *u2t, mct_cand_scratch *w) {
    size_t M = r->m, N = r->n, K = r->k, ik = k / N, jk = k % N;
    const double *gf = r->gf + k * K;
    double *g = w->gm;
    gram_with_query(g, r->g1, M, ik, jk, N, gq, gf, qq - gf[k]);
    if (gram_factor(g, M, w->wv, r->u1, r->r[0], u1t) != 0) return -1;
    gram_with_query(g, r->g2, N, jk, ik * N, 1, gq, gf, qq - gf[k]);
    if (gram_factor(g, N, w->wv, r->u2, r->r[1], u2t) != 0) return -1;
    return 0;
}

/* The bases route, per problem (query with coordinates cq, inner products gq and
 * |cq|^2 qq; cell k): the same outputs as candidate_factors, plus yk, the query's
 * fibre in the basis diag(Q_k, 1), from one rank-one update and two small
 * symmetric eigenproblems. */
static int candidate_update(const mct_recognizer *r, const double *cq, const double *gq, double qq,
                            size_t k, double *u1t, double *u2t, double *pt, double *yk,
                            mct_cand_scratch *w) {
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

int mct_route_bases(const mct_recognizer *r, const mct_query_batch *qb, size_t q, size_t k,
                    mct_candidate *c, mct_cand_scratch *w) {
    size_t K = r->k, r3 = r->r[2], R = r3 + 1;
    c->yk = c->ybuf;
    c->base = r->pk ? r->pk + k * K * r3 : NULL; /* the device keeps its own copy */
    c->bc = r3;
    return candidate_update(r, qb->cq + q * R, qb->gq + q * K, qb->qq[q], k, c->u1t, c->u2t, c->pt,
                            c->ybuf, w);
}

/* ---- the downdate route ---------------------------------------------------------------------- */

/* The downdate route's per-query side: the SVD of the database's T-mode coordinates
 * with the query appended as a (K+1)-th row, [C0 0; a^T beta] = G diag(s1) F^T, from
 * the SVD of C0 = Vc diag(sc) Wc^T and one update by the secular equation
 * ([diag(sc, 0); (Wc^T a, beta)^T] = L1 diag(s1) W1^T, F = diag(Wc, 1) W1,
 * G = diag(Vc, 1) L1). A candidate deletes the row of its cell k from that matrix
 * (mct_route_downdate), which needs row k of G (ell), the norm of row k of G's
 * orthogonal complement (u0), and the fibres in the basis F (base = [C0 0] F,
 * y = F^T cq). nr = R coordinates, or r3 where beta is at rounding level (the query in
 * span(U3), as always when T < K): then beta is taken as 0, the update is
 * [diag(sc); (Wc^T a)^T], whose values are at least sc's, and G's complement gains the
 * update's left null vector (-diag(1/sc) Wc^T a, 1), known entry by entry, so u0
 * never comes from 1 - |ell|^2. Returns 0 when the query is left to the svd path (a
 * failed solve, or s1 with a zero, where the inverted downdate would divide by it). */
static int prep_query(const mct_recognizer *r, mct_query_batch *dp, size_t q, mct_cand_scratch *w) {
    size_t K = r->k, r3 = r->r[2], R = r3 + 1;
    const double *cq = dp->cq + q * R;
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

void mct_downdate_prepare(const mct_recognizer *r, mct_query_batch *qb, size_t q,
                          mct_cand_scratch *w) {
    qb->ok[q] = (unsigned char)prep_query(r, qb, q, w);
}

/* The downdate route, per problem (query q, cell k): deleting row k of G diag(s1) F^T
 * leaves the candidate's coordinates C' (K x nr) with C'^T C' = F diag(s1) (I - l l^T)
 * diag(s1) F^T, l = row k of G, |l|^2 = 1 - u0^2. Its eigenproblem is solved inverted,
 * as diag(1/s1)^2 + (diag(1/s1) l)(diag(1/s1) l)^T / u0^2 (Sherman-Morrison), an
 * update whose roots the secular equation gives to full relative accuracy; for u0 = 0
 * (r3 = K) in the limit u0 -> 0, where the largest root is the deleted dimension.
 * Deflation is relative to each 1/s1_j: small perturbations of l, not of the spectrum.
 * The candidate's T-mode basis is [U3, q] F X. */
static int candidate_downdate(const mct_recognizer *r, const mct_query_batch *dp, size_t q,
                              const double *gq, double qq, size_t k, double *u1t, double *u2t,
                              double *pt, mct_cand_scratch *w) {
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

int mct_route_downdate(const mct_recognizer *r, const mct_query_batch *qb, size_t q, size_t k,
                       mct_candidate *c, mct_cand_scratch *w) {
    size_t K = r->k, R = r->r[2] + 1;
    c->yk = qb->y + q * R;
    c->base = qb->base + q * K * R;
    c->bc = qb->nr[q];
    return candidate_downdate(r, qb, q, qb->gq + q * K, qb->qq[q], k, c->u1t, c->u2t, c->pt, w);
}
