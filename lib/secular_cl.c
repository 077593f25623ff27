/* secular_cl.c - the secular-equation SVD of many problems on the OpenCL device.
 *
 * Problem p is secular.c's: the singular values (and right vectors) of [diag(d_p); z_p^T]
 * scaled to diag(d)^2 + rho_p z z^T. The host deflates each problem exactly as secular.c's
 * deflate (LAPACK dlasd2: tiny z, near-equal d rotated together; absolute or, relative, per
 * d_j tolerances), normalizes w = z / |z| and caps rs = rho |z|^2 as mct_rank1_svd_ex does;
 * kernels/secular.cl solves every root of every problem in one launch (one work-item per
 * root) and, when asked, the vectors from the roots in two more; the host undoes the
 * deflation and sorts. The roots' method and stopping rule are secular.c's (its largest root
 * always by largest_root's Newton iteration, where secular.c's absolute mode calls dlasd4), so
 * the values agree with it to a few eps (test_secular_cl.c). Unlike secular.c, each problem is
 * first scaled by a power of two (exact) as LAPACK's dlasd3 does, which keeps d^2 and rs finite
 * for |d|, |z| up to about 1e150 and down to 1e-150. Host loops run on the library's threads
 * (parallel.c); a batch can be reused chunk after chunk (no new allocations).
 */
#include "secular_cl.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define ROUNDUP(a, b) (((a) + (b)-1) / (b) * (b))
#define SEC_WG 64   /* work-items per group: the range is P n roots, flattened */
#define SEC_GRAB 16 /* problems a host thread takes at a time */

struct mct_secular_batch {
    size_t np, n, ld, ldv; /* ld: the stride of the device's per-problem arrays (vload8 past
                            * n); ldv: of the vectors' rows (vstore8) */
    int relative, vectors;
    double *d, *z, *rho;       /* copies of the inputs (the fallback solves from them) */
    double *dw, *dl, *wv, *w2; /* np x n: |d| ascending; np x ld: deflated d, w, w^2 */
    double *rs, *rot, *lam;    /* np; np x 4n rotations; np x ld roots */
    const double *vx;          /* np x n x ldv: the vectors, mapped during finish */
    double *sc;                /* np: the power of two each problem was scaled down by */
    size_t *perm, *nd, *nrot;  /* np x n, np x n, np */
    unsigned char *defl;       /* np x n flags */
    cl_int *kk;                /* np: the values left after deflation */
    cl_mem bdl, bw2, bwv, brs, bkk, blam, borg, btt, bzh, bvx, blast;
    atomic_size_t fallbacks;
};

/* Problem p: secular.c's deflate, normalization and cap, into the batch's arrays. */
static void prepare_one(mct_secular_batch *b, size_t p) {
    size_t n = b->n, ld = b->ld, *perm = b->perm + p * n, *nd = b->nd + p * n;
    double *d = b->d + p * n, *z = b->z + p * n;
    double *dw = b->dw + p * n, *zw = b->wv + p * ld, *dl = b->dl + p * ld,
           *rot = b->rot + p * 4 * n;
    unsigned char *defl = b->defl + p * n;
    int relative = b->relative;
    double mx = 0;
    for (size_t j = 0; j < n; j++) {
        if (fabs(d[j]) > mx) mx = fabs(d[j]);
        if (fabs(z[j]) > mx) mx = fabs(z[j]);
    }
    /* scaled by the power of two 2^-e that brings max(d_max, z_max) into [1/2, 1), as LAPACK's
     * dlasd3 scales before dlasd4: exact, so the deflation and the roots are those of the
     * unscaled problem, and d^2 and rs neither overflow nor underflow (the copies d, z are
     * scaled in place, for the fallback too) */
    int e = 0;
    if (mx > 0 && isfinite(mx)) frexp(mx, &e);
    b->sc[p] = ldexp(1.0, e);
    for (size_t j = 0; j < n; j++) {
        d[j] = ldexp(d[j], -e);
        z[j] = ldexp(z[j], -e);
    }
    /* secular.c's deflation and weight (one owner of their tolerances), on the scaled copies */
    mct_deflation f = {dw, zw, dl, zw, rot, perm, nd, defl}; /* wv compacts into zw in place */
    size_t nrot, k;
    double nw2;
    k = mct_secular_deflate(n, d, z, relative, &f, &nrot, &nw2);
    double rs = mct_secular_weight(b->rho[p], nw2, relative, k, dl);
    double nw = sqrt(nw2);
    for (size_t i = 0; i < k; i++) {
        if (k >= 2) zw[i] /= nw;
        b->w2[p * ld + i] = zw[i] * zw[i];
    }
    for (size_t i = k; i < ld; i++) dl[i] = zw[i] = b->w2[p * ld + i] = 0.0; /* defined bytes */
    b->rs[p] = rs;
    b->nrot[p] = nrot;
    b->kk[p] = (cl_int)k;
}

/* Problem p after the kernels: the values (the k roots, or the one value sqrt(d^2 + rs), then
 * the deflated d's) descending into sigma, and, when v, the vectors undeflated into v's rows;
 * or, where a root did not converge, mct_rank1_svd_ex on the problem (dlasd4 takes those). x
 * (n x n), lamw, order (n) and work, iwork (mct_rank1_svd_work(n), 3 n) are scratch. */
static int finish_one(mct_secular_batch *b, size_t p, double *sigma, double *v, double *x,
                      double *lamw, size_t *order, double *work, size_t *iwork) {
    size_t n = b->n, k = (size_t)b->kk[p];
    const double *lam = b->lam + p * b->ld, *dw = b->dw + p * n;
    const size_t *perm = b->perm + p * n, *nd = b->nd + p * n;
    const unsigned char *defl = b->defl + p * n;
    double *sg = sigma + p * n, *vp = v ? v + p * n * n : x;
    int bad = 0;
    for (size_t j = 0; k >= 2 && j < k; j++) bad |= !(lam[j] >= 0);
    if (bad) {
        atomic_fetch_add(&b->fallbacks, 1);
        int info = mct_rank1_svd_ex(n, b->d + p * n, b->z + p * n, b->rho[p], b->relative, sg, vp,
                                    1, NULL, work, iwork);
        for (size_t c = 0; c < n; c++) sg[c] *= b->sc[p];
        return info;
    }
    if (k >= 2)
        memcpy(lamw, lam, k * sizeof(double));
    else if (k == 1)
        lamw[0] = sqrt(b->dl[p * b->ld] * b->dl[p * b->ld] + b->rs[p]);
    if (v) memset(x, 0, n * n * sizeof(double));
    if (v && k >= 2)
        for (size_t j = 0; j < k; j++)
            for (size_t i = 0; i < k; i++) x[j * n + nd[i]] = b->vx[(p * n + j) * b->ldv + i];
    if (v && k == 1) x[nd[0]] = 1.0;
    /* the deflated pairs and the rotations undone: secular.c's, as its deflation */
    mct_secular_undeflate(n, k, defl, dw, b->rot + p * 4 * n, b->nrot[p], lamw, v ? x : NULL, NULL);
    mct_value_order(n, lamw, order);
    for (size_t c = 0; c < n; c++) sg[c] = lamw[order[c]] * b->sc[p];
    for (size_t c = 0; v && c < n; c++)
        for (size_t j = 0; j < n; j++) vp[c * n + perm[j]] = x[order[c] * n + j];
    return 0;
}

typedef struct {
    mct_secular_batch *b;
    double *sigma, *v;
    int finish;
    mct_loop loop;
} host_job;

static void host_worker(void *arg, unsigned tid) {
    host_job *j = arg;
    size_t n = j->b->n, np = j->b->np;
    double *x = NULL, *lamw = NULL, *work = NULL;
    size_t *order = NULL, *iwork = NULL;
    if (j->finish) {
        x = malloc(n * n * sizeof(double));
        lamw = malloc(n * sizeof(double));
        work = malloc(mct_rank1_svd_work(n) * sizeof(double));
        order = malloc(n * sizeof(size_t));
        iwork = malloc(3 * n * sizeof(size_t));
        if (!x || !lamw || !work || !order || !iwork) {
            atomic_store(&j->loop.failed, -1);
            goto cleanup;
        }
    }
    for (;;) {
        size_t p0 = atomic_fetch_add(&j->loop.next, SEC_GRAB);
        if (p0 >= np || atomic_load(&j->loop.failed)) break;
        size_t p1 = p0 + SEC_GRAB < np ? p0 + SEC_GRAB : np;
        for (size_t p = p0; p < p1; p++) {
            if (!j->finish) {
                prepare_one(j->b, p);
            } else {
                int info = finish_one(j->b, p, j->sigma, j->v, x, lamw, order, work, iwork);
                if (info != 0) atomic_store(&j->loop.failed, info);
            }
        }
    }
cleanup:
    free(x);
    free(lamw);
    free(work);
    free(order);
    free(iwork);
}

static int host_loop(mct_secular_batch *b, int finish, double *sigma, double *v) {
    host_job j = {b, sigma, v, finish, {0, 0}};
    atomic_init(&j.loop.next, 0);
    atomic_init(&j.loop.failed, 0);
    mct_parallel(mct_num_threads((b->np + SEC_GRAB - 1) / SEC_GRAB), host_worker, &j);
    return atomic_load(&j.loop.failed);
}

void mct_secular_cl_free(mct_secular_batch *b) {
    if (!b) return;
    cl_mem m[] = {b->bdl,  b->bw2, b->bwv, b->brs, b->bkk,  b->blam,
                  b->borg, b->btt, b->bzh, b->bvx, b->blast};
    for (size_t i = 0; i < sizeof m / sizeof m[0]; i++)
        if (m[i]) clReleaseMemObject(m[i]);
    void *h[] = {b->sc, b->d,   b->z,   b->rho,  b->dw, b->dl,   b->wv,   b->w2,
                 b->rs, b->rot, b->lam, b->perm, b->nd, b->nrot, b->defl, b->kk};
    for (size_t i = 0; i < sizeof h / sizeof h[0]; i++) free(h[i]);
    free(b);
}

size_t mct_secular_cl_fallbacks(const mct_secular_batch *b) {
    return b ? atomic_load(&((mct_secular_batch *)b)->fallbacks) : 0;
}

mct_status mct_secular_cl_prepare(mct_context *ctx, size_t nprob, size_t n, const double *d,
                                  const double *z, const double *rho, int relative,
                                  mct_secular_batch **out) {
    mct_status st = MCT_OK;
    mct_secular_batch *b = NULL;
    size_t pn = 0, pnn = 0, pl = 0;
    MCT_CHECK(!out, MCT_ERR_INVALID_ARG, "mct_secular_cl_prepare: out is NULL");
    b = *out; /* a batch of the same shape is reused (its memory already faulted in), else freed */
    *out = NULL;
    if (b && (b->np != nprob || b->n != n)) {
        mct_secular_cl_free(b);
        b = NULL;
    }
    MCT_CHECK(!d || !z || !rho, MCT_ERR_INVALID_ARG, "mct_secular_cl_prepare: d, z or rho is NULL");
    MCT_CHECK(nprob == 0 || n == 0 || n > 1u << 20, MCT_ERR_INVALID_ARG,
              "mct_secular_cl_prepare: nprob = %zu, n = %zu", nprob, n);
    MCT_CHECK(mct_mul_overflows(nprob, n, &pn) || mct_mul_overflows(pn, 4 * n, &pnn) ||
                  mct_mul_overflows(nprob, ROUNDUP(n, 8) + 8, &pl) ||
                  pnn > SIZE_MAX / sizeof(double),
              MCT_ERR_OVERFLOW, "mct_secular_cl_prepare: %zu problems of %zu overflow", nprob, n);
    if (b) goto fill;
    b = calloc(1, sizeof *b);
    MCT_CHECK(!b, MCT_ERR_NOMEM, "mct_secular_cl_prepare: malloc");
    b->np = nprob;
    b->n = n;
    b->ld = ROUNDUP(n, 8) + 8;
    b->ldv = ROUNDUP(n, 8);
    b->sc = malloc(nprob * sizeof(double));
    b->d = malloc(pn * sizeof(double));
    b->z = malloc(pn * sizeof(double));
    b->rho = malloc(nprob * sizeof(double));
    b->dw = malloc(pn * sizeof(double));
    b->dl = malloc(pl * sizeof(double));
    b->wv = malloc(pl * sizeof(double));
    b->w2 = malloc(pl * sizeof(double));
    b->rs = malloc(nprob * sizeof(double));
    b->rot = malloc(4 * pn * sizeof(double));
    b->lam = malloc(pl * sizeof(double));
    b->perm = malloc(pn * sizeof(size_t));
    b->nd = malloc(pn * sizeof(size_t));
    b->nrot = malloc(nprob * sizeof(size_t));
    b->defl = malloc(pn);
    b->kk = malloc(nprob * sizeof(cl_int));
    MCT_CHECK(!b->sc || !b->d || !b->z || !b->rho || !b->dw || !b->dl || !b->wv || !b->w2 ||
                  !b->rs || !b->rot || !b->lam || !b->perm || !b->nd || !b->nrot || !b->defl ||
                  !b->kk,
              MCT_ERR_NOMEM, "mct_secular_cl_prepare: malloc for %zu problems of %zu", nprob, n);
    MCT_TRY(mct_buffer(ctx, pl * sizeof(double), NULL, &b->bdl));
    MCT_TRY(mct_buffer(ctx, pl * sizeof(double), NULL, &b->bw2));
    MCT_TRY(mct_buffer(ctx, pl * sizeof(double), NULL, &b->bwv));
    MCT_TRY(mct_buffer(ctx, nprob * sizeof(double), NULL, &b->brs));
    MCT_TRY(mct_buffer(ctx, nprob * sizeof(cl_int), NULL, &b->bkk));
    MCT_TRY(mct_buffer(ctx, pl * sizeof(double), NULL, &b->blam));
    MCT_TRY(mct_buffer(ctx, pl * sizeof(double), NULL, &b->borg));
    MCT_TRY(mct_buffer(ctx, pl * sizeof(double), NULL, &b->btt));
fill:
    b->relative = relative & 1;
    b->vectors = 0;
    atomic_init(&b->fallbacks, 0);
    memcpy(b->d, d, pn * sizeof(double));
    memcpy(b->z, z, pn * sizeof(double));
    memcpy(b->rho, rho, nprob * sizeof(double));
    MCT_CHECK(host_loop(b, 0, NULL, NULL) != 0, MCT_ERR_NOMEM, "mct_secular_cl_prepare: threads");
    MCT_TRY(mct_write(ctx, b->bdl, pl * sizeof(double), b->dl));
    MCT_TRY(mct_write(ctx, b->bw2, pl * sizeof(double), b->w2));
    MCT_TRY(mct_write(ctx, b->bwv, pl * sizeof(double), b->wv));
    MCT_TRY(mct_write(ctx, b->brs, nprob * sizeof(double), b->rs));
    MCT_TRY(mct_write(ctx, b->bkk, nprob * sizeof(cl_int), b->kk));
    *out = b;
    b = NULL;
cleanup:
    mct_secular_cl_free(b);
    return st;
}

mct_status mct_secular_cl_solve(mct_context *ctx, mct_secular_batch *b, int flags) {
    mct_status st = MCT_OK;
    MCT_CHECK(!b, MCT_ERR_INVALID_ARG, "mct_secular_cl_solve: batch is NULL");
    int vectors = (flags & MCT_SECULAR_VECTORS) != 0, wide = (flags & MCT_SECULAR_WIDE) != 0;
    /* wide: a work-item per 8 consecutive roots of one problem (G of them per problem) */
    cl_ulong n = b->n, ld = b->ld, P = b->np, G = (b->n + 7) / 8;
    size_t g[1] = {ROUNDUP(b->np * b->n, SEC_WG)}, l[1] = {SEC_WG};
    size_t gw[1] = {ROUNDUP(b->np * (size_t)G, SEC_WG)};
    mct_kernel_arg ra[] = {
        MCT_ARG(b->bdl),  MCT_ARG(b->bw2),
        MCT_ARG(b->brs),  MCT_ARG(b->bkk),
        MCT_ARG(b->blam), MCT_ARG(b->borg),
        MCT_ARG(b->btt),  wide ? (mct_kernel_arg)MCT_ARG(G) : (mct_kernel_arg)MCT_ARG(n),
        MCT_ARG(ld),      MCT_ARG(P)};
    MCT_TRY(mct_run_kernel(ctx, MCT_PROG_SECULAR, wide ? "secular_roots8" : "secular_roots", ra,
                           MCT_NARGS(ra), 1, wide ? gw : g, l));
    if (vectors) {
        if (!b->bvx) {
            MCT_TRY(mct_buffer(ctx, b->np * b->ld * sizeof(double), NULL, &b->bzh));
            MCT_TRY(mct_buffer(ctx, b->np * b->ld * sizeof(double), NULL, &b->blast));
            MCT_TRY(mct_buffer(ctx, b->np * b->n * b->ldv * sizeof(double), NULL, &b->bvx));
        }
        cl_ulong ldv = b->ldv;
        mct_kernel_arg za[] = {MCT_ARG(b->bdl),
                               MCT_ARG(b->bwv),
                               MCT_ARG(b->bkk),
                               MCT_ARG(b->borg),
                               MCT_ARG(b->btt),
                               MCT_ARG(b->bzh),
                               wide ? (mct_kernel_arg)MCT_ARG(G) : (mct_kernel_arg)MCT_ARG(n),
                               MCT_ARG(ld),
                               MCT_ARG(P)};
        MCT_TRY(mct_run_kernel(ctx, MCT_PROG_SECULAR, wide ? "secular_zhat8" : "secular_zhat", za,
                               MCT_NARGS(za), 1, wide ? gw : g, l));
        mct_kernel_arg va[] = {MCT_ARG(b->bdl), MCT_ARG(b->bkk), MCT_ARG(b->borg),  MCT_ARG(b->btt),
                               MCT_ARG(b->bzh), MCT_ARG(b->bvx), MCT_ARG(b->blast), MCT_ARG(n),
                               MCT_ARG(ld),     MCT_ARG(ldv),    MCT_ARG(P)};
        MCT_TRY(mct_run_kernel(ctx, MCT_PROG_SECULAR, wide ? "secular_vectors8" : "secular_vectors",
                               va, MCT_NARGS(va), 1, g, l));
    }
    b->vectors = vectors;
    MCT_CL(clFinish(ctx->queue));
cleanup:
    return st;
}

mct_status mct_secular_cl_finish(mct_context *ctx, mct_secular_batch *b, double *sigma, double *v) {
    mct_status st = MCT_OK;
    void *map = NULL;
    MCT_CHECK(!b || !sigma, MCT_ERR_INVALID_ARG, "mct_secular_cl_finish: batch or sigma is NULL");
    MCT_CHECK(v && !b->vectors, MCT_ERR_INVALID_ARG,
              "mct_secular_cl_finish: v asked for but the solve made no vectors");
    MCT_TRY(mct_read(ctx, b->blam, b->np * b->ld * sizeof(double), b->lam));
    if (v) { /* mapped, not read: on a CPU device no copy of the P n ldv doubles */
        cl_int rc;
        map = clEnqueueMapBuffer(ctx->queue, b->bvx, CL_TRUE, CL_MAP_READ, 0,
                                 b->np * b->n * b->ldv * sizeof(double), 0, NULL, NULL, &rc);
        MCT_CHECK(rc != CL_SUCCESS, mct_cl_status(rc),
                  "clEnqueueMapBuffer(vectors): OpenCL error %d (%s)", (int)rc,
                  mct_cl_error_name(rc));
        b->vx = map;
    }
    int info = host_loop(b, 1, sigma, v);
    MCT_CHECK(info < 0, MCT_ERR_NOMEM, "mct_secular_cl_finish: malloc of the threads' scratch");
    MCT_CHECK(info > 0, MCT_ERR_LAPACK, "mct_secular_cl_finish: dlasd4 failed (info %d)", info);
cleanup:
    if (map) {
        cl_int rc = clEnqueueUnmapMemObject(ctx->queue, b->bvx, map, 0, NULL, NULL);
        if (rc != CL_SUCCESS && st == MCT_OK)
            st = mct_fail(ctx, mct_cl_status(rc), "clEnqueueUnmapMemObject(vectors): %d (%s)",
                          (int)rc, mct_cl_error_name(rc));
        b->vx = NULL;
    }
    return st;
}

mct_status mct_secular_roots_cl(mct_context *ctx, size_t nprob, size_t n, const double *d,
                                const double *z, const double *rho, int relative, double *sigma,
                                double *v) {
    mct_status st = MCT_OK;
    mct_secular_batch *b = NULL;
    MCT_CHECK(!d || !z || !rho || !sigma, MCT_ERR_INVALID_ARG,
              "mct_secular_roots_cl: d, z, rho or sigma is NULL");
    for (size_t p0 = 0; p0 < nprob || p0 == 0; p0 += MCT_SECULAR_CHUNK) {
        size_t np = nprob - p0 < MCT_SECULAR_CHUNK ? nprob - p0 : MCT_SECULAR_CHUNK;
        MCT_TRY(mct_secular_cl_prepare(ctx, np, n, d + p0 * n, z + p0 * n, rho + p0, relative, &b));
        /* on a CPU the 8-wide roots (PoCL does not vectorize the one-root work-items' loops);
         * elsewhere (a GPU) one root per work-item */
        int wide = ctx->info.is_cpu ? MCT_SECULAR_WIDE : 0;
        MCT_TRY(mct_secular_cl_solve(ctx, b, (v ? MCT_SECULAR_VECTORS : 0) | wide));
        MCT_TRY(mct_secular_cl_finish(ctx, b, sigma + p0 * n, v ? v + p0 * n * n : NULL));
        if (nprob == 0) break;
    }
cleanup:
    mct_secular_cl_free(b);
    return st;
}
