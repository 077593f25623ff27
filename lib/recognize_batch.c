#define _POSIX_C_SOURCE 200809L /* clock_gettime */
/* recognize_batch.c - the compressed paths' batched loop (recognize_internal.h): phase 0, the
 * one pass over length T for a chunk of queries; phase 1, every candidate's factors by its
 * route (recognize_fast.c), in parallel over candidates; phases 2 and 3, the candidates' cores
 * and their comparison at one of two product sites: the host (OpenBLAS, per candidate, inside
 * the parallel loop) or the device (batched OpenCL kernels after it). The host's comparison,
 * mct_compare_host, serves the literal path too. */
#include "recognize_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <cblas.h> /* OpenBLAS's: openblas_get_num_threads */

static double wall(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The routes, one function each (recognize_fast.c). */
typedef int (*route_fn)(const mct_recognizer *r, const mct_query_batch *qb, size_t q, size_t k,
                        mct_candidate *c, mct_cand_scratch *w);
static const route_fn route_factors[MCT_ROUTE_COUNT] = {mct_route_svd, mct_route_bases,
                                                        mct_route_downdate};

/* mct_parallel over at least two workers where OpenBLAS runs more than one thread, so that
 * parallel.c's guard sets it to one while the loop runs: with a single worker OpenBLAS would
 * keep its threads, and the small BLAS and LAPACK calls inside would round differently, so a
 * query's scores would depend on MCT_NUM_THREADS and on the batch (issue 14.4). A worker that
 * finds no work left returns at once. */
static void run_loop(size_t items, void (*fn)(void *, unsigned), void *arg) {
    unsigned n = mct_num_threads(items);
    if (n < 2 && openblas_get_num_threads() > 1) n = 2;
    mct_parallel(n, fn, arg);
}

/* Query q's route: the recognizer's, except for the downdate route's left-over queries. */
static mct_route query_route(const mct_recognizer *r, const mct_query_batch *qb, size_t q) {
    if (r->route == MCT_ROUTE_DOWNDATE && !qb->ok[q]) return MCT_ROUTE_SVD;
    return r->route;
}

/* ---- phase 0 --------------------------------------------------------------------------------- */

/* Clones for AVX-512 and AVX2 with FMA (as secular.c's): the pass's loop runs 8 or 4 products
 * at a time. It calls fma(), which rounds once in every clone (the instruction, or libm's on
 * the baseline), so every clone gives the same bits, and as accurate as dgemm's. */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define MCT_PASS_CLONES                                                                            \
    __attribute__((target_clones("arch=skylake-avx512", "arch=haswell", "default")))
#else
#define MCT_PASS_CLONES
#endif

/* The host's pass over T for nq queries (nq x T): proj[q, e] = sum_t queries[q, t] u3[t, e]
 * (T x r3), every entry summed in the order of t, whatever the block, the thread count or the
 * other queries in the batch, so that a query's scores depend on none of them (issue 14.4:
 * OpenBLAS's dgemm takes other kernels, which round differently, for other shapes, e.g. its
 * small-matrix kernel for one query). U3 is copied in chunks of rows (MCT_PASS_CHUNK doubles,
 * in L1) padded to r3p, a multiple of 32 columns, into buf; then two queries at a time sum 32
 * columns each in registers (a lone last query computes the same sums). */
#define MCT_PASS_COLS 32
#define MCT_PASS_CHUNK 16384
MCT_PASS_CLONES
static void pass_block(const double *restrict u3, size_t T, size_t r3,
                       const double *restrict queries, size_t nq, double *restrict proj,
                       double *restrict buf) {
    const size_t W = MCT_PASS_COLS, r3p = (r3 + W - 1) / W * W;
    size_t tc = MCT_PASS_CHUNK / r3p > 0 ? MCT_PASS_CHUNK / r3p : 1;
    for (size_t e = 0; e < nq * r3; e++) proj[e] = 0.0;
    for (size_t t0 = 0; t0 < T; t0 += tc) {
        size_t t1 = t0 + tc < T ? t0 + tc : T;
        for (size_t t = t0; t < t1; t++)
            for (size_t e = 0; e < r3p; e++)
                buf[(t - t0) * r3p + e] = e < r3 ? u3[t * r3 + e] : 0.0;
        for (size_t q = 0; q < nq; q += 2) {
            int two = q + 1 < nq;
            const double *restrict qa = queries + q * T, *restrict qb = two ? qa + T : qa;
            for (size_t e0 = 0; e0 < r3p; e0 += W) {
                double a[MCT_PASS_COLS], b[MCT_PASS_COLS];
                for (size_t e = 0; e < W; e++) {
                    a[e] = e0 + e < r3 ? proj[q * r3 + e0 + e] : 0.0;
                    b[e] = e0 + e < r3 && two ? proj[(q + 1) * r3 + e0 + e] : 0.0;
                }
                for (size_t t = t0; t < t1; t++) {
                    const double xa = qa[t], xb = qb[t], *restrict row = buf + (t - t0) * r3p + e0;
                    for (size_t e = 0; e < W; e++) {
                        a[e] = fma(xa, row[e], a[e]);
                        b[e] = fma(xb, row[e], b[e]);
                    }
                }
                for (size_t e = 0; e < W && e0 + e < r3; e++) {
                    proj[q * r3 + e0 + e] = a[e];
                    if (two) proj[(q + 1) * r3 + e0 + e] = b[e];
                }
            }
        }
    }
}

/* pass_block over blocks of 16 queries, in parallel */
typedef struct {
    const double *u3, *queries;
    size_t t, r3, nq;
    double *proj;
    mct_loop loop;
} pass_job;

static void pass_worker(void *arg, unsigned tid) {
    (void)tid;
    pass_job *j = arg;
    size_t r3p = (j->r3 + MCT_PASS_COLS - 1) / MCT_PASS_COLS * MCT_PASS_COLS;
    size_t tc = MCT_PASS_CHUNK / r3p > 0 ? MCT_PASS_CHUNK / r3p : 1;
    double *buf = malloc(tc * r3p * sizeof(double));
    if (!buf) atomic_store(&j->loop.failed, 1);
    while (buf) {
        size_t q0 = atomic_fetch_add(&j->loop.next, 16);
        if (q0 >= j->nq) break;
        size_t n = j->nq - q0 < 16 ? j->nq - q0 : 16;
        pass_block(j->u3, j->t, j->r3, j->queries + q0 * j->t, n, j->proj + q0 * j->r3, buf);
    }
    free(buf);
}

int mct_pass_over_t(const double *u3, size_t T, size_t r3, const double *rows, size_t n,
                    double *proj) {
    pass_job pj = {u3, rows, T, r3, n, proj, {0, 0}}; /* no BLAS: no run_loop */
    mct_parallel(mct_num_threads((n + 15) / 16), pass_worker, &pj);
    return atomic_load(&pj.loop.failed) ? -1 : 0;
}

/* The one pass over length T: for every query, its coordinates in [U3, rho/beta] (cq, R =
 * r3 + 1 entries, cq[r3] = beta), its inner products with the database's fibres in those
 * coordinates (gq = C0 cq, K entries; NULL: not needed) and |cq|^2 (qq). */
static mct_status project_queries(mct_recognizer *r, const double *queries, mct_query_batch *qb) {
    mct_context *ctx = r->ctx;
    mct_status st = MCT_OK;
    size_t nq = qb->nq, T = r->t, K = r->k, r3 = r->r[2], R = r3 + 1;
    cl_mem qbuf = NULL, pb = NULL;
    double *rho = NULL, *proj = malloc(nq * r3 * sizeof(double));
    MCT_CHECK(!proj, MCT_ERR_NOMEM, "mct_recognize: malloc for %zu queries failed", nq);
    if (r->o.products == MCT_PRODUCTS_HOST) {
        /* host products: the whole query stays on the host, and PoCL's worker threads
         * stay idle while the candidate loop's threads run */
        MCT_CHECK(mct_pass_over_t(r->u3, T, r3, queries, nq, proj), MCT_ERR_NOMEM,
                  "mct_recognize: malloc failed");
    } else {
        MCT_TRY(mct_buffer(ctx, nq * T * sizeof(double), queries, &qbuf));
        MCT_TRY(mct_buffer(ctx, nq * r3 * sizeof(double), NULL, &pb));
        MCT_TRY(mct_dev_contract_nt(ctx, qbuf, nq, 0, r->u3t, r3, 0, T, 1, 0, pb, r3));
        MCT_TRY(mct_read(ctx, pb, nq * r3 * sizeof(double), proj));
    }
    for (size_t q = 0; q < nq; q++) {
        double *c = qb->cq + q * R;
        memcpy(c, proj + q * r3, r3 * sizeof(double));
        double b2 = mct_residual_sq(r->u3, T, r3, queries + q * T, c, &rho);
        MCT_CHECK(b2 < 0, MCT_ERR_NOMEM, "mct_recognize: malloc failed");
        c[r3] = sqrt(b2);
        qb->qq[q] = mct_sumsq(c, R);
        if (qb->gq)
            for (size_t cell = 0; cell < K; cell++) {
                double s = 0;
                for (size_t e = 0; e < r3; e++) s += r->c0[cell * r3 + e] * c[e];
                qb->gq[q * K + cell] = s;
            }
    }
cleanup:
    free(rho);
    free(proj);
    if (qbuf) clReleaseMemObject(qbuf);
    if (pb) clReleaseMemObject(pb);
    return st;
}

/* ---- the product sites ----------------------------------------------------------------------- */

double mct_compare_host(const mct_recognizer *r, const double *zn) {
    size_t L = r->r[0] * r->r[1] * r->r[2];
    double s = 0;
    if (r->o.criterion == MCT_CRITERION_FROBENIUS) {
        for (size_t e = 0; e < L; e++) s += (r->z[e] - zn[e]) * (r->z[e] - zn[e]);
        return sqrt(s) * r->inv[0];
    }
    for (size_t e = 0; e < L; e++) s += fabs(r->z[e] - zn[e]) * r->inv[e];
    return s;
}

/* Phases 2 and 3: the cores of P problems and their comparison, batched on the
 * device. Problem p substitutes cell k = p % K; its other fibres are the rows of
 * base (K x r3; bsel = 1: base is K such matrices, the k-th for cell k), its fibre
 * k is yk[p] (R entries). */
static mct_status device_cores(mct_recognizer *r, cl_mem base, int bsel, size_t P, const double *yk,
                               const double *u1t, const double *u2t, const double *pt,
                               double *scores) {
    mct_context *ctx = r->ctx;
    mct_status st = MCT_OK;
    size_t M = r->m, N = r->n, K = r->k;
    size_t r1 = r->r[0], r2 = r->r[1], r3 = r->r[2], R = r3 + 1, L = r1 * r2 * r3;
    cl_mem ykb = NULL, u1b = NULL, u2b = NULL, ptb = NULL, t1b = NULL, t2b = NULL, zb = NULL,
           eb = NULL;
    double t2 = wall();
    MCT_TRY(mct_buffer(ctx, P * R * sizeof(double), yk, &ykb));
    MCT_TRY(mct_buffer(ctx, P * r1 * M * sizeof(double), u1t, &u1b));
    MCT_TRY(mct_buffer(ctx, P * r2 * N * sizeof(double), u2t, &u2b));
    MCT_TRY(mct_buffer(ctx, P * r3 * R * sizeof(double), pt, &ptb));
    MCT_TRY(mct_buffer(ctx, P * r1 * N * R * sizeof(double), NULL, &t1b));
    MCT_TRY(mct_buffer(ctx, P * r1 * r2 * R * sizeof(double), NULL, &t2b));
    MCT_TRY(mct_buffer(ctx, P * L * sizeof(double), NULL, &zb));
    MCT_TRY(mct_buffer(ctx, P * sizeof(double), NULL, &eb));
    cl_ulong uM = M, uN = N, ur3 = r3, uR = R, ur1 = r1, ur2 = r2, uK = K, uP = P, uL = L;
    cl_int frob = r->o.criterion == MCT_CRITERION_FROBENIUS, sel = bsel;
    mct_kernel_arg a1[] = {MCT_ARG(base), MCT_ARG(ykb), MCT_ARG(u1b), MCT_ARG(t1b),
                           MCT_ARG(uM),   MCT_ARG(uN),  MCT_ARG(ur3), MCT_ARG(uR),
                           MCT_ARG(ur1),  MCT_ARG(uK),  MCT_ARG(uP),  MCT_ARG(sel)};
    size_t g1[3] = {R, r1 * N, P};
    MCT_TRY(mct_run_kernel(ctx, MCT_PROG_CANDIDATES, "candidates_mode1", a1, MCT_NARGS(a1), 3, g1,
                           NULL));
    mct_kernel_arg a2[] = {MCT_ARG(t1b), MCT_ARG(u2b), MCT_ARG(t2b), MCT_ARG(uN),
                           MCT_ARG(uR),  MCT_ARG(ur1), MCT_ARG(ur2), MCT_ARG(uP)};
    size_t g2[3] = {R, r1 * r2, P};
    MCT_TRY(mct_run_kernel(ctx, MCT_PROG_CANDIDATES, "candidates_mode2", a2, MCT_NARGS(a2), 3, g2,
                           NULL));
    /* Z_p (r1 r2 x r3) = T2_p (r1 r2 x R) Pt_p^T: the register-blocked contraction,
     * batched over problems */
    MCT_TRY(mct_dev_contract_nt_batched(ctx, t2b, r1 * r2, 0, ptb, r3, 0, R, 1, 0, zb, r3, P,
                                        r1 * r2 * R, r3 * R, L));
    MCT_CL(clFinish(ctx->queue));
    double t3 = wall();
    r->timing[2] += t3 - t2;
    t2 = t3;
    mct_kernel_arg a4[] = {MCT_ARG(r->zb), MCT_ARG(r->invb), MCT_ARG(zb), MCT_ARG(eb),
                           MCT_ARG(uL),    MCT_ARG(frob),    MCT_ARG(uP)};
    size_t g4[1] = {P};
    MCT_TRY(mct_run_kernel(ctx, MCT_PROG_CANDIDATES, "candidates_compare", a4, MCT_NARGS(a4), 1, g4,
                           NULL));
    MCT_TRY(mct_read(ctx, eb, P * sizeof(double), scores));
    r->timing[3] += wall() - t2;
cleanup:;
    cl_mem all[] = {ykb, u1b, u2b, ptb, t1b, t2b, zb, eb};
    for (size_t e = 0; e < sizeof all / sizeof all[0]; e++)
        if (all[e]) clReleaseMemObject(all[e]);
    return st;
}

/* The host's version of device_cores for one problem (small_gemm.c), without forming
 * Y: T1 = U1t x (the K x bc base as M x N bc), then cell k's row as a correction;
 * T2 = T1 x2 U2t; Z = T2 Pt^T. bc = r3 (the bases route and the svd path: the R-th
 * coordinate is zero except in row k, a correction too) or R (the downdate route).
 * Scratch: t1 (r1 N R), t2 (r1 r2 R), zn (L), ptt (R r3). Then the comparison. */
static double host_core(const mct_recognizer *r, const mct_candidate *cand, size_t k, double *t1,
                        double *t2, double *zn, double *ptt) {
    size_t M = r->m, N = r->n, r1 = r->r[0], r2 = r->r[1], r3 = r->r[2], R = r3 + 1;
    const double *base = cand->base, *yk = cand->yk, *u1t = cand->u1t, *u2t = cand->u2t;
    const double *pt = cand->pt;
    size_t bc = cand->bc;
    size_t ik = k / N, jk = k % N;
    int extra = bc == r3;
    double *t1x = t1 + r1 * N * bc, *t2x = t2 + r1 * r2 * bc;
    mct_small_gemm(r1, N * bc, M, u1t, M, base, N * bc, t1, N * bc);
    const double *bk = base + k * bc;
    for (size_t a = 0; a < r1; a++) {
        double u = u1t[a * M + ik];
        double *row = t1 + (a * N + jk) * bc;
        for (size_t c = 0; c < bc; c++) row[c] += u * (yk[c] - bk[c]);
        if (extra) t1x[a] = u * yk[r3]; /* T1[a, jk, r3]; zero for every other j */
    }
    for (size_t a = 0; a < r1; a++) {
        mct_small_gemm(r2, bc, N, u2t, N, t1 + a * N * bc, bc, t2 + a * r2 * bc, bc);
        if (extra)
            for (size_t b = 0; b < r2; b++) t2x[a * r2 + b] = u2t[b * N + jk] * t1x[a];
    }
    /* Z (r1 r2 x r3) = T2 Pt[:, :bc]^T (+ t2x Pt[:, r3]^T), Pt^T formed in ptt (bc x r3) */
    for (size_t e = 0; e < bc; e++)
        for (size_t c = 0; c < r3; c++) ptt[e * r3 + c] = pt[c * R + e];
    mct_small_gemm(r1 * r2, r3, bc, t2, bc, ptt, r3, zn, r3);
    if (extra)
        cblas_dger(CblasRowMajor, (int)(r1 * r2), (int)r3, 1.0, t2x, 1, pt + r3, (int)R, zn,
                   (int)r3);
    return mct_compare_host(r, zn);
}

/* ---- phase 1: the loop over candidates ------------------------------------------------------- */

/* batch_scores' loop over the P problems (query q, cell k), four at a time */
typedef struct {
    mct_recognizer *r;
    const mct_query_batch *qb;
    size_t P;
    double *u1t, *u2t, *pt, *yk; /* every problem's factors (device products) */
    double *scores;
    mct_loop loop; /* failed: 1 a route failed, 2 a scratch malloc failed */
    double tfac[MCT_MAX_THREADS], tprod[MCT_MAX_THREADS];
} batch_job;

/* Problem p's factor slots: the thread's own (host products), or the p-th of the job's. */
static mct_candidate candidate_slots(const batch_job *j, double *own, size_t p) {
    const mct_recognizer *r = j->r;
    size_t M = r->m, N = r->n, r1 = r->r[0], r2 = r->r[1], r3 = r->r[2], R = r3 + 1;
    mct_candidate c = {0};
    if (own) {
        c.u1t = own;
        c.u2t = own + r1 * M;
        c.pt = own + r1 * M + r2 * N;
        c.ybuf = c.pt + r3 * R;
    } else {
        c.u1t = j->u1t + p * r1 * M;
        c.u2t = j->u2t + p * r2 * N;
        c.pt = j->pt + p * r3 * R;
        c.ybuf = j->yk + p * R;
    }
    return c;
}

static void batch_worker(void *arg, unsigned tid) {
    batch_job *j = arg;
    const mct_recognizer *r = j->r;
    size_t M = r->m, N = r->n, K = r->k;
    size_t r1 = r->r[0], r2 = r->r[1], r3 = r->r[2], R = r3 + 1;
    int host = r->o.products == MCT_PRODUCTS_HOST;
    mct_cand_scratch w;
    /* the svd route serves the downdate route's left-over queries too */
    int ok = mct_cand_scratch_init(r, r->route != MCT_ROUTE_BASES, r->route != MCT_ROUTE_SVD, &w);
    /* host products per thread: T1, T2, the core, Pt^T and one problem's factors */
    size_t fsz = r1 * M + r2 * N + r3 * R + R;
    size_t hsz = r1 * N * R + r1 * r2 * R + r1 * r2 * r3 + R * r3 + fsz;
    double *hw = host ? malloc(hsz * sizeof(double)) : NULL;
    double *hf = hw ? hw + (hsz - fsz) : NULL, *ptt = hf ? hf - R * r3 : NULL;
    if (host && !hw) ok = 0;
    if (!ok) atomic_store(&j->loop.failed, 2);
    double tf = 0, tp = 0;
    while (ok) {
        size_t p0 = atomic_fetch_add(&j->loop.next, 4);
        if (p0 >= j->P || atomic_load(&j->loop.failed)) break;
        size_t p1 = p0 + 4 < j->P ? p0 + 4 : j->P;
        for (size_t p = p0; p < p1; p++) {
            size_t q = p / K, k = p % K;
            mct_candidate c = candidate_slots(j, hf, p);
            double ta = wall();
            int bad = route_factors[query_route(r, j->qb, q)](r, j->qb, q, k, &c, &w);
            double tb = wall();
            tf += tb - ta;
            if (bad) {
                atomic_store(&j->loop.failed, 1);
                break;
            }
            if (host) {
                double *t1 = hw, *t2 = t1 + r1 * N * R, *zn = t2 + r1 * r2 * R;
                /* the downdate route's mode-3 product by the multipole method past
                 * MCT_CAUCHY_MIN poles (recognize_cauchy.c), else dense */
                j->scores[p] = query_route(r, j->qb, q) == MCT_ROUTE_DOWNDATE &&
                                       c.bc >= mct_cauchy_min_poles()
                                   ? mct_cauchy_core(r, &c, k, &w, t1, t2, zn)
                                   : host_core(r, &c, k, t1, t2, zn, ptt);
                tp += wall() - tb;
            }
        }
    }
    j->tfac[tid] = tf;
    j->tprod[tid] = tp;
    free(hw);
    mct_cand_scratch_free(&w);
}

/* The downdate route's per-query side, in parallel over queries */
typedef struct {
    const mct_recognizer *r;
    mct_query_batch *qb;
    mct_loop loop;
} prep_job;

static void prep_worker(void *arg, unsigned tid) {
    (void)tid;
    prep_job *j = arg;
    mct_cand_scratch w;
    if (!mct_cand_scratch_init(j->r, 0, 1, &w)) {
        atomic_store(&j->loop.failed, 1);
    } else {
        for (;;) {
            size_t q = atomic_fetch_add(&j->loop.next, 1);
            if (q >= j->qb->nq) break;
            mct_downdate_prepare(j->r, j->qb, q, &w);
        }
    }
    mct_cand_scratch_free(&w);
}

/* ---- one chunk of queries -------------------------------------------------------------------- */

static void query_batch_free(mct_query_batch *qb) {
    double *all[] = {qb->cq, qb->gq, qb->qq, qb->s1, qb->f, qb->base, qb->y, qb->ell, qb->u0};
    for (size_t e = 0; e < sizeof all / sizeof all[0]; e++) free(all[e]);
    free(qb->nr);
    free(qb->ok);
}

/* Phase 0's per-query arrays of nq queries (gq only for the fast path); 0: a malloc failed. */
static int query_batch_alloc(const mct_recognizer *r, size_t nq, mct_query_batch *qb) {
    size_t K = r->k, R = r->r[2] + 1;
    memset(qb, 0, sizeof *qb);
    qb->nq = nq;
    qb->cq = malloc(nq * R * sizeof(double));
    qb->qq = malloc(nq * sizeof(double));
    if (r->route != MCT_ROUTE_SVD) qb->gq = malloc(nq * K * sizeof(double));
    return qb->cq && qb->qq && (r->route == MCT_ROUTE_SVD || qb->gq);
}

/* The downdate route's per-query arrays; 0: a malloc failed. */
static int downdate_alloc(const mct_recognizer *r, mct_query_batch *qb) {
    size_t nq = qb->nq, K = r->k, R = r->r[2] + 1;
    qb->s1 = malloc(nq * R * sizeof(double));
    qb->f = malloc(nq * R * R * sizeof(double));
    qb->base = malloc(nq * K * R * sizeof(double));
    qb->y = malloc(nq * R * sizeof(double));
    qb->ell = malloc(nq * K * R * sizeof(double));
    qb->ok = malloc(nq);
    qb->u0 = malloc(nq * K * sizeof(double));
    qb->nr = malloc(nq * sizeof(size_t));
    return qb->s1 && qb->f && qb->base && qb->y && qb->ell && qb->ok && qb->u0 && qb->nr;
}

/* Phase 1's elapsed time split between the factors and the host products in proportion to
 * their thread-seconds. */
static void add_loop_time(mct_recognizer *r, const batch_job *job, double elapsed) {
    double tfac = 0, tprod = 0;
    for (unsigned t = 0; t < MCT_MAX_THREADS; t++) {
        tfac += job->tfac[t];
        tprod += job->tprod[t];
    }
    double sum = tfac + tprod;
    r->timing[1] += sum > 0 ? elapsed * tfac / sum : elapsed;
    r->timing[2] += sum > 0 ? elapsed * tprod / sum : 0.0;
}

static mct_status batch_scores(mct_recognizer *r, const double *queries, size_t nq,
                               double *scores) {
    mct_context *ctx = r->ctx;
    mct_status st = MCT_OK;
    size_t M = r->m, N = r->n, K = r->k;
    size_t r1 = r->r[0], r2 = r->r[1], r3 = r->r[2], R = r3 + 1;
    size_t P = nq * K;
    mct_query_batch qb;
    int qb_ok = query_batch_alloc(r, nq, &qb);
    /* the factors of every problem, for the device; host products keep one problem's
     * factors per thread instead (no P-sized arrays, no page faults per batch) */
    int dev = r->o.products == MCT_PRODUCTS_DEVICE;
    size_t PD = dev ? P : 1;
    double *u1t = malloc(PD * r1 * M * sizeof(double)), *u2t = malloc(PD * r2 * N * sizeof(double));
    double *pt = malloc(PD * r3 * R * sizeof(double)), *yk = malloc(PD * R * sizeof(double));
    MCT_CHECK(!qb_ok || !u1t || !u2t || !pt || !yk, MCT_ERR_NOMEM,
              "mct_recognize: malloc for %zu candidates failed", P);
    double t0 = wall();
    MCT_TRY(project_queries(r, queries, &qb));
    double t1 = wall();
    r->timing[0] += t1 - t0;
    if (r->route == MCT_ROUTE_DOWNDATE) {
        MCT_CHECK(!downdate_alloc(r, &qb), MCT_ERR_NOMEM,
                  "mct_recognize: malloc for %zu queries' downdate data failed", nq);
        prep_job pj = {r, &qb, {0, 0}};
        run_loop(nq, prep_worker, &pj);
        MCT_CHECK(atomic_load(&pj.loop.failed), MCT_ERR_NOMEM,
                  "mct_recognize: scratch malloc failed");
    }
    /* every candidate's factors (and, with host products, its core and score), in
     * parallel over candidates */
    batch_job job = {r, &qb, P, u1t, u2t, pt, yk, scores, {0, 0}, {0}, {0}};
    run_loop((P + 3) / 4, batch_worker, &job);
    int failed = atomic_load(&job.loop.failed);
    MCT_CHECK(failed == 2, MCT_ERR_NOMEM, "mct_recognize: scratch malloc failed");
    MCT_CHECK(failed == 1, MCT_ERR_LAPACK,
              "mct_recognize: a candidate's eigen/singular value decomposition failed");
    add_loop_time(r, &job, wall() - t1);
    if (dev) {
        int bases = r->route == MCT_ROUTE_BASES;
        MCT_TRY(device_cores(r, bases ? r->pkb : r->c0b, bases, P, yk, u1t, u2t, pt, scores));
    }
cleanup:
    query_batch_free(&qb);
    free(u1t);
    free(u2t);
    free(pt);
    free(yk);
    return st;
}

mct_status mct_compressed_scores(mct_recognizer *r, const double *queries, size_t nq,
                                 double *scores) {
    mct_status st = MCT_OK;
    size_t K = r->k, T = r->t;
    /* doubles per query (in floating point: no product can wrap), and so the chunk of queries
     * whose arrays take about 32 MiB; every size of batch_scores is at most a chunk's (nq K
     * R < 32 Mi, or one query's, whose arrays are a few times the recognizer's own) */
    double r1 = (double)r->r[0], r2 = (double)r->r[1], r3 = (double)r->r[2], R = r3 + 1;
    double per = (double)K * ((r1 * (double)r->n + r1 * r2 + R) * R + r1 * r2 * r3 +
                              r1 * (double)r->m + r2 * (double)r->n);
    double fit = per > 0 ? floor((double)(32u << 20) / per) : (double)nq;
    size_t chunk = fit < 1 ? 1 : fit >= (double)nq ? nq : (size_t)fit;
    for (size_t i = 0; i < nq && st == MCT_OK; i += chunk) {
        size_t n = nq - i < chunk ? nq - i : chunk;
        st = batch_scores(r, queries + i * T, n, scores + i * K);
    }
    return st;
}
