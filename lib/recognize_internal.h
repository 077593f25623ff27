/* recognize_internal.h - the paper's recognizer: its state and what its files share; private.
 *
 *   recognize.c        the API, the dispatch over paths, the literal path
 *   recognize_batch.c  the batched loop over candidates, the two product sites (host, device)
 *                      and the comparison
 *   recognize_fast.c   the fast routes' setup and every route's per-candidate factors, with
 *                      their sign alignment
 *   small_eigen.c      the candidates' small symmetric eigenproblems (modes 1 and 2)
 *   small_gemm.c       the small matrix products of the host's candidate cores
 * The calls run one way: recognize.c -> recognize_batch.c -> recognize_fast.c -> small_eigen.c,
 * and recognize_batch.c -> small_gemm.c.
 *
 * Paths and routes (docs/design.md): the literal path decomposes every substituted tensor
 * again; the compressed paths (fast and svd) work in the (r3 + 1)-dimensional coordinates of
 * span(U3) + span(query), where a route gives each candidate its factors: svd (the svd path,
 * and the downdate route's left-over queries), bases or downdate (the fast path).
 */
#ifndef MCT_RECOGNIZE_INTERNAL_H
#define MCT_RECOGNIZE_INTERNAL_H

#include "internal.h"

/* How a compressed path gets a candidate's factors; one function each (recognize_fast.c). */
typedef enum {
    MCT_ROUTE_SVD = 0,      /* three LAPACK SVDs of the coordinate tensor (the svd path) */
    MCT_ROUTE_BASES = 1,    /* one SVD update of C0 without row k, whose SVD is precomputed */
    MCT_ROUTE_DOWNDATE = 2, /* the query appended to C0 once, then row k deleted */
    MCT_ROUTE_COUNT = 3
} mct_route;

struct mct_recognizer {
    mct_context *ctx;
    size_t m, n, t, k;        /* K = M N cells */
    mct_recognizer_options o; /* products never AUTO; path SVD where the bases exceed budget */
    mct_route route;          /* the compressed paths' route (recognize_fast.c chooses) */
    double timing[4];         /* mct_recognizer_timings */
    double scale;             /* D and every query are multiplied by it (a power of two) */

    /* every path: the database's HOSVD and the comparison (recognize.c) */
    size_t r[3];
    double *u1;      /* M x r1 */
    double *u2;      /* N x r2 */
    double *u3;      /* T x r3 */
    double *z;       /* r1 x r2 x r3 */
    double *inv;     /* r1*r2*r3 weights of the relative criterion, or 1/||Z||_F */
    cl_mem zb, invb; /* Z and inv on the device (device products' comparison) */

    /* the literal path */
    double *d; /* K x T, the database */

    /* the compressed paths (fast and svd): the database's T-mode coordinates */
    double *c0; /* K x r3: c0[k, c] = <D_k, u3_c> */
    cl_mem u3t; /* r3 x T on the device (the pass over T with device products) */
    cl_mem c0b; /* C0 on the device (the svd route's device products) */

    /* the fast path, both routes: Gram matrices, changed in one row per candidate */
    double *gf;      /* K x K: C0 C0^T, the fibres' inner products */
    double *g1, *g2; /* M x M, N x N: the database's mode-1 and mode-2 Gram matrices */

    /* the bases route (device products, or MCT_FAST_ROUTE=bases) */
    double *lk; /* K x r3: singular values of C0 without its row k (zero-padded) */
    double *qk; /* K x r3 x r3: its right singular vectors Q_k (columns) */
    double *pk; /* K x K x r3: C0 Q_k, every fibre in the basis of cell k's Q_k (host) */
    cl_mem pkb; /* the same on the device (device products) */

    /* the downdate route (host products; no per-cell bases) */
    double *vc; /* K x r3: C0 = Vc diag(sc) Wc^T */
    double *sc; /* r3 */
    double *wc; /* r3 x r3, row-major */
    double *u0; /* K: |row k of an orthonormal basis of C0's left null space| (0 if r3 = K) */
};

/* A chunk of queries as the candidates see them. Phase 0 (recognize_batch.c) fills cq, gq
 * and qq; the downdate route's per-query side (mct_downdate_prepare) the rest. */
typedef struct {
    size_t nq;
    double *cq; /* nq x R: coordinates in [U3, rho/beta], R = r3 + 1, cq[r3] = beta */
    double *gq; /* nq x K: C0 cq, inner products with the database's fibres (fast path) */
    double *qq; /* nq: |cq|^2 */
    /* the downdate route: [C0 0; cq^T] = G diag(s1) F^T (see mct_downdate_prepare) */
    double *s1, *f, *base, *y, *ell, *u0;
    size_t *nr;        /* nq: coordinates kept, R or r3 (the query in span(U3)) */
    unsigned char *ok; /* nq: 0 where the query is left to the svd route */
} mct_query_batch;

/* One problem's (query q, cell k) factors, written by a route, read by a product site. */
typedef struct {
    double *u1t, *u2t, *pt; /* r1 x M, r2 x N, r3 x R: aligned, transposed factors */
    double *ybuf;           /* R doubles where a route may write yk */
    const double *yk;       /* R: the query's fibre in the candidate's T-mode coordinates */
    const double *base;     /* K x bc: every fibre in those coordinates (row k: corrected) */
    size_t bc;              /* r3, or the downdate route's nr */
} mct_candidate;

/* Per-thread scratch of the routes: the svd route's, and the update routes' (bases,
 * downdate and its per-query side). */
typedef struct {
    double *y, *y2, *u, *s, *vt, *big;               /* svd */
    double *b, *dg, *lam, *q2, *work, *gm, *wv, *l1; /* bases, downdate (b holds them all) */
    size_t *iwork;
} mct_cand_scratch;

/* secular.c: a flag of mct_rank1_svd_ex's `relative` argument (bit 0: relative): every root by
 * LAPACK's dlasd4 one at a time, instead of the vectorized interior roots (the reference that
 * tests and benchmarks compare against). */
#define MCT_RANK1_REFERENCE 2

/* small_eigen.c: the eigenvalues (w, ascending) and eigenvectors (the rows of a, in w's order)
 * of the symmetric n x n a (destroyed); e: n doubles of scratch. 0, or -1 when an entry is
 * not finite, the QL iteration did not converge (30 n steps) or its results are not finite
 * (entries spanning more than about 2^1000: LAPACK's dsyevd is the fallback). Any finite
 * scale. */
int mct_small_syev(double *a, size_t n, double *w, double *e);

/* small_gemm.c: C = A B, row-major (A m x k, B k x n, C m x n, leading dimensions lda, ldb, ldc;
 * C overwritten, not read). Below m n k = 32768, where dgemm's call overhead dominates, its own
 * kernel (each entry summed in the order of k); from there on, dgemm. */
void mct_small_gemm(size_t m, size_t n, size_t k, const double *a, size_t lda, const double *b,
                    size_t ldb, double *c, size_t ldc);

/* recognize_fast.c */
/* For factor column c of the new decomposition (nw: rows x kn), the sign that aligns it with
 * old[:, c] (old: rows x ko). */
double mct_align_sign(const double *old, size_t ko, const double *nw, size_t kn, size_t rows,
                      size_t c);
/* The fast path's database side: chooses r->route (downdate for host products, else bases),
 * or the svd path past the bases' memory budget. */
mct_status mct_fast_setup(mct_recognizer *r);
/* Scratch for the svd route and/or the update routes; 0 when an allocation failed (free it
 * all the same). */
int mct_cand_scratch_init(const mct_recognizer *r, int svd, int update, mct_cand_scratch *w);
void mct_cand_scratch_free(mct_cand_scratch *w);
/* The downdate route's side of query q: qb->ok[q] = 0 when it is left to the svd route. */
void mct_downdate_prepare(const mct_recognizer *r, mct_query_batch *qb, size_t q,
                          mct_cand_scratch *w);
/* The routes: candidate (q, k)'s factors into c; 0 on success. */
int mct_route_svd(const mct_recognizer *r, const mct_query_batch *qb, size_t q, size_t k,
                  mct_candidate *c, mct_cand_scratch *w);
int mct_route_bases(const mct_recognizer *r, const mct_query_batch *qb, size_t q, size_t k,
                    mct_candidate *c, mct_cand_scratch *w);
int mct_route_downdate(const mct_recognizer *r, const mct_query_batch *qb, size_t q, size_t k,
                       mct_candidate *c, mct_cand_scratch *w);

/* recognize_cauchy.c: the downdate route's mode-3 product by a fast multipole method */
/* Poles (nr) from which the product runs by it: MCT_CAUCHY_MIN, else the measured default. */
size_t mct_cauchy_min_poles(void);
/* How many products the multipole method has done in this process (for the tests). */
size_t mct_cauchy_products_done(void);
/* zt (nt x L, row stride ldz) = v at: Z^T for Z = A V^T, with at = A^T (n x L, lda) and v's
 * rows (ldv) the inverted downdate's vectors for its nt smallest roots s (ascending, s_c in
 * (d_c, d_c+1)), poles d (n, ascending); vtop the vector of the largest root stop (row n - 1
 * of v when nt = n). Returns 1: by the multipole method, 0: by one dgemm (the structure is not
 * there, or a far entry failed its check), -1: a malloc failed (zt not written). */
int mct_cauchy_product(size_t L, size_t n, size_t nt, const double *at, size_t lda, const double *d,
                       const double *s, const double *v, size_t ldv, const double *vtop,
                       double stop, double *zt, size_t ldz);
/* The host product site for a downdate-route candidate (cand from mct_route_downdate, w its
 * scratch right after): recognize_batch.c's host_core with the mode-3 product by
 * mct_cauchy_product, in transposed layout; the same scratch t1 (r1 N R), t2 (r1 r2 R), zn
 * (r1 r2 r3, here the core transposed). Returns the criterion. */
double mct_cauchy_core(const mct_recognizer *r, const mct_candidate *cand, size_t k,
                       const mct_cand_scratch *w, double *t1, double *t2, double *zn);

/* recognize_batch.c */
/* proj (n x r3) = rows (n x T) U3 (T x r3), each row by the same fixed-order sums whatever n
 * and the thread count (the queries' pass over T, and the database's C0 with host products
 * where the HOSVD did not give it). 0, or -1: a malloc failed. */
int mct_pass_over_t(const double *u3, size_t T, size_t r3, const double *rows, size_t n,
                    double *proj);
/* The criterion between the database's core and a candidate's core zn (r1 x r2 x r3). */
double mct_compare_host(const mct_recognizer *r, const double *zn);
/* The compressed paths' scores of nq queries (nq x K), in chunks that keep the device
 * intermediates under about 256 MiB. */
mct_status mct_compressed_scores(mct_recognizer *r, const double *queries, size_t nq,
                                 double *scores);

#endif
