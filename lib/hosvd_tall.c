/* hosvd_tall.c - the host route's tall mode (I > J, the T mode of a database): its factor
 * from the J x J Gram H = X_(n)^T X_(n), refined to the SVD's accuracy (hosvd_host.c's
 * header), in striped passes over X_(n) on the library's threads. */
#include "hosvd_internal.h"

#include <cblas.h>
#include <float.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define SHORTCUT_MAX_ERROR 1e-12 /* a tall mode's U^T X from its eigenpairs up to this */

/* The tall mode's passes over X_(n) = op(M) (I x J), a block of TALL_BLOCK rows at a time,
 * in `stripes` fixed stripes of rows that run in parallel (mct_parallel: OpenBLAS at one
 * thread inside), each stripe's sum kept apart and the stripes added in their order: the same
 * bits whatever the thread count. TALL_STRIPES stripes where their partial sums are small (J up
 * to TALL_STRIPED_MAX: a database's T mode, J = M N); for larger J one stripe, summed in place,
 * whose large products OpenBLAS threads itself.
 *   pass 0: H = X_(n)^T X_(n) (J x J, the upper triangle read);
 *   pass 1: K = B^T B (r x r, upper) with B = X_(n) V (V: J x r, ld ldv), B kept in u (I x r,
 *           the factor's own storage);
 *   pass 2: U = X_(n) V into u (I x r), or B rot with rot set (B from pass 1's u, in place, a
 *           block at a time: the rotation fitted to it); with yn set, also yn = U^T X_(n)
 *           (r x J); with peaks, U's column peaks for the sign convention. */
#define TALL_BLOCK 512
#define TALL_STRIPES 8
#define TALL_STRIPED_MAX 256
typedef struct {
    mct_loop loop;
    const double *m, *v;
    size_t ldm, ldv, i, j, r;
    int trans, pass, yn;
    double *u, *part; /* part: `stripes` sums of psize doubles */
    size_t psize, stripes;
    double *peaks;     /* pass 2, where not NULL: stripes x 2 r, each stripe's column peaks
                        * of U (magnitude -1: an empty stripe), then its entries */
    const double *rot; /* pass 2 with rot: U = (X_(n) V) rot, X_(n) V as in pass 1 */
} tall_job;

static void tall_worker(void *arg, unsigned tid) {
    (void)tid;
    tall_job *t = arg;
    size_t r = t->r, j = t->j;
    CBLAS_TRANSPOSE opx = t->trans ? CblasTrans : CblasNoTrans;
    int need_blk = t->pass == 2 && t->rot; /* U's block = B's block rot, through scratch */
    double *blk = need_blk ? malloc(TALL_BLOCK * r * sizeof(double)) : NULL;
    if (need_blk && !blk) {
        atomic_store(&t->loop.failed, 1);
        return;
    }
    for (;;) {
        size_t sidx = atomic_fetch_add(&t->loop.next, 1);
        if (sidx >= t->stripes) break;
        size_t s0 = t->i * sidx / t->stripes, s1 = t->i * (sidx + 1) / t->stripes;
        double *sum = t->part + sidx * t->psize;
        double *mag = t->peaks ? t->peaks + sidx * 2 * r : NULL, *val = mag ? mag + r : NULL;
        if (s0 == s1 && t->psize) memset(sum, 0, t->psize * sizeof(double));
        for (size_t c = 0; mag && s0 == s1 && c < r; c++) mag[c] = -1.0;
        for (size_t r0 = s0; r0 < s1; r0 += TALL_BLOCK) {
            size_t nr = s1 - r0 < TALL_BLOCK ? s1 - r0 : TALL_BLOCK;
            const double *xr = t->trans ? t->m + r0 : t->m + r0 * t->ldm;
            double beta = r0 > s0 ? 1.0 : 0.0;
            /* in the striped passes (J, r <= TALL_STRIPED_MAX) the Grams of a block by dgemm, the
             * whole square: twice syrk's flops, but OpenBLAS's small-matrix kernels instead of
             * its packing (at 10 x 3 x 18000 on one thread, 7% less time for the HOSVD) */
            if (t->pass == 0 && t->stripes > 1) {
                cblas_dgemm(CblasRowMajor, t->trans ? CblasNoTrans : CblasTrans,
                            t->trans ? CblasTrans : CblasNoTrans, (int)j, (int)j, (int)nr, 1.0, xr,
                            (int)t->ldm, xr, (int)t->ldm, beta, sum, (int)j);
            } else if (t->pass == 0) {
                cblas_dsyrk(CblasRowMajor, CblasUpper, t->trans ? CblasNoTrans : CblasTrans, (int)j,
                            (int)nr, 1.0, xr, (int)t->ldm, beta, sum, (int)j);
            } else if (t->pass == 1) {
                double *bb = t->u + r0 * r; /* B's block, kept in U's storage */
                cblas_dgemm(CblasRowMajor, opx, CblasNoTrans, (int)nr, (int)r, (int)j, 1.0, xr,
                            (int)t->ldm, t->v, (int)t->ldv, 0.0, bb, (int)r);
                if (t->stripes > 1)
                    cblas_dgemm(CblasRowMajor, CblasTrans, CblasNoTrans, (int)r, (int)r, (int)nr,
                                1.0, bb, (int)r, bb, (int)r, beta, sum, (int)r);
                else
                    cblas_dsyrk(CblasRowMajor, CblasUpper, CblasTrans, (int)r, (int)nr, 1.0, bb,
                                (int)r, beta, sum, (int)r);
            } else {
                double *ub = t->u + r0 * r;
                if (t->rot) { /* B's block (pass 1) times rot, back into its place */
                    cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)nr, (int)r, (int)r,
                                1.0, ub, (int)r, t->rot, (int)r, 0.0, blk, (int)r);
                    memcpy(ub, blk, nr * r * sizeof(double));
                } else {
                    cblas_dgemm(CblasRowMajor, opx, CblasNoTrans, (int)nr, (int)r, (int)j, 1.0, xr,
                                (int)t->ldm, t->v, (int)t->ldv, 0.0, ub, (int)r);
                }
                if (t->yn)
                    cblas_dgemm(CblasRowMajor, CblasTrans, opx, (int)r, (int)j, (int)nr, 1.0, ub,
                                (int)r, xr, (int)t->ldm, beta, sum, (int)j);
                if (mag) mct_hosvd_column_peaks(ub, nr, r, r0 > s0, mag, val);
            }
        }
    }
    free(blk);
}

/* One striped pass (see tall_job) with the stripes' sums added into out (psize doubles);
 * pass 2 with peak not NULL: U's column peaks (r entries, mct_hosvd_column_peaks over all
 * rows, first on ties: the stripes in order) into peak. -1 when a malloc failed. */
static int tall_pass(tall_job *t, double *out, double *peak) {
    size_t ns = t->stripes;
    int in_place = ns == 1; /* one stripe sums into out itself */
    t->part = !t->psize ? NULL : in_place ? out : malloc(ns * t->psize * sizeof(double));
    t->peaks = peak ? malloc(ns * 2 * t->r * sizeof(double)) : NULL;
    if ((t->psize && !t->part) || (peak && !t->peaks)) {
        if (!in_place) free(t->part);
        free(t->peaks);
        t->part = t->peaks = NULL;
        return -1;
    }
    atomic_store(&t->loop.next, 0);
    atomic_store(&t->loop.failed, 0);
    mct_parallel(mct_num_threads(ns), tall_worker, t);
    int failed = atomic_load(&t->loop.failed);
    if (!failed && out && !in_place) {
        memcpy(out, t->part, t->psize * sizeof(double));
        for (size_t sidx = 1; sidx < ns; sidx++)
            for (size_t e = 0; e < t->psize; e++) out[e] += t->part[sidx * t->psize + e];
    }
    if (!failed && peak) {
        size_t r = t->r;
        for (size_t c = 0; c < r; c++) {
            double best = -1.0;
            for (size_t sidx = 0; sidx < ns; sidx++) {
                const double *mag = t->peaks + sidx * 2 * r;
                if (mag[c] > best) {
                    best = mag[c];
                    peak[c] = mag[r + c];
                }
            }
        }
    }
    if (!in_place) free(t->part);
    free(t->peaks);
    t->part = t->peaks = NULL;
    return failed ? -1 : 0;
}

/* A tall mode (I > J) from H = X_(n)^T X_(n) into md (u, r, yn) and sv; refined unless force
 * (then one Cholesky-QR step makes U orthonormal). *ok = 0 when it cannot be trusted.
 * tmp: A I B doubles. */
mct_status mct_hosvd_factor_tall(mct_context *ctx, const double *x, mct_host_mode *md, double thr,
                                 size_t want, int force, double *sv, double *tmp, int *ok) {
    mct_status st = MCT_OK;
    size_t a = md->a, i = md->i, b = md->b, j = md->j, r = 0;
    double *h = malloc(j * j * sizeof(double)), *w = malloc(j * sizeof(double));
    double *u = NULL, *yn = NULL, *km = NULL, *rot = NULL, *peak = NULL;
    MCT_CHECK(!h || !w, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc(%zu x %zu) failed", j, j);
    /* X_(n) = op(M): M^T when b == 1 (M = x, A x I), M when a == 1 (M = x, I x B), else the
     * fibres F (J x I) transposed */
    const double *m = x;
    int trans = 1;
    size_t ldm = i;
    if (b != 1 && a == 1) {
        trans = 0;
        ldm = b;
    } else if (b != 1) {
        for (size_t p = 0; p < a; p++) mct_transpose(x + p * i * b, i, b, tmp + p * b * i);
        m = tmp;
    }
    tall_job tj = {{0, 0}, m,    NULL, ldm,   0,
                   i,      j,    0,    trans, 0,
                   0,      NULL, NULL, j * j, j <= TALL_STRIPED_MAX ? TALL_STRIPES : 1,
                   NULL,   NULL};
    MCT_CHECK(tall_pass(&tj, h, NULL), MCT_ERR_NOMEM, "mct_hosvd_compute: malloc failed");
    mct_hosvd_mirror_upper(h, j);
    MCT_TRY(mct_syev_desc(ctx, h, j, w));
    for (size_t c = 0; c < j; c++) sv[c] = w[c] > 0 ? sqrt(w[c]) : 0.0;
    if (force) {
        while (r < j && sv[r] > thr * sv[0]) r++;
        if (want) r = want;
        *ok = r > 0 && sv[r - 1] > 0;
    } else {
        *ok = mct_hosvd_gram_trusted(w, j, i, want, thr, &r);
    }
    if (!*ok) goto cleanup;
    u = malloc(i * r * sizeof(double));
    yn = malloc(r * j * sizeof(double));
    km = malloc(r * r * sizeof(double));
    rot = malloc(r * r * sizeof(double));
    MCT_CHECK(!u || !yn || !km || !rot, MCT_ERR_NOMEM,
              "mct_hosvd_compute: malloc(%zu x %zu) failed", i, r);
    if (force || sv[0] <= MCT_HOSVD_REFINE_SPREAD * sv[r - 1]) {
        /* U = X_(n) (V_r L^-1/2) by pass 2, then U^T U = R^T R, U <- U R^-1,
         * yn = R^-T L^1/2 V_r^T. U's columns are orthogonal to about eps (sigma_1 / sigma_r)^2
         * sqrt(J): the Cholesky-QR step only where that shows (R = I otherwise), and only
         * without it do pass 2's column peaks hold for U. */
        double spread = sv[0] / sv[r - 1];
        int step = spread * spread * sqrt((double)j) * DBL_EPSILON > SHORTCUT_MAX_ERROR;
        double *vs = malloc(j * r * sizeof(double));
        peak = step ? NULL : malloc(r * sizeof(double));
        int bad = !vs || (!step && !peak);
        for (size_t e = 0; e < j && !bad; e++)
            for (size_t c = 0; c < r; c++) vs[e * r + c] = h[e * j + c] / sv[c];
        tj.pass = 2;
        tj.v = vs;
        tj.ldv = r;
        tj.r = r;
        tj.u = u;
        tj.psize = 0;
        bad = bad || tall_pass(&tj, NULL, peak);
        free(vs);
        MCT_CHECK(bad, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc failed");
        if (step) {
            cblas_dsyrk(CblasRowMajor, CblasUpper, CblasTrans, (int)r, (int)i, 1.0, u, (int)r, 0.0,
                        km, (int)r);
            if (!(*ok =
                      LAPACKE_dpotrf(LAPACK_ROW_MAJOR, 'U', (lapack_int)r, km, (lapack_int)r) == 0))
                goto cleanup;
            for (size_t q = 1; q < r; q++)
                for (size_t c = 0; c < q; c++) km[q * r + c] = 0.0;
        }
        if (step)
            cblas_dtrsm(CblasRowMajor, CblasRight, CblasUpper, CblasNoTrans, CblasNonUnit, (int)i,
                        (int)r, 1.0, km, (int)r, u, (int)r);
        for (size_t c = 0; c < r; c++)
            for (size_t e = 0; e < j; e++) yn[c * j + e] = sv[c] * h[e * j + c];
        if (step)
            cblas_dtrsm(CblasRowMajor, CblasLeft, CblasUpper, CblasTrans, CblasNonUnit, (int)r,
                        (int)j, 1.0, km, (int)r, yn, (int)j);
    } else {
        /* K = B^T B with B = X_(n) V_r, U = B (I + A) S^-1 with S = diag(K)^1/2. The first
         * pass over X_(n), a block of rows at a time (in cache), writes B into U's storage and
         * sums K over its blocks; the second turns each block of B into U = B (I + A) S^-1 in
         * place (not X_(n) (V_r (I + A) S^-1): the rotation is fitted to B's rounding, so U stays
         * orthonormal to working precision) and, where the eigenpairs' shortcut could show an
         * error (yn_direct), sums yn = U^T X_(n), its only read of X_(n). */
        tj.pass = 1;
        tj.v = h;
        tj.ldv = j;
        tj.r = r;
        tj.u = u;
        tj.psize = r * r;
        MCT_CHECK(tall_pass(&tj, km, NULL), MCT_ERR_NOMEM, "mct_hosvd_compute: malloc failed");
        mct_hosvd_mirror_upper(km, r);
        if (!(*ok = mct_hosvd_first_order(km, r, r, rot))) goto cleanup;
        for (size_t c = 0; c < r; c++) sv[c] = sqrt(km[c * r + c]);
        for (size_t c = r; c < j; c++) sv[c] = fmin(sv[c], sv[r - 1]);
        for (size_t q = 0; q < r; q++)
            for (size_t c = 0; c < r; c++) rot[q * r + c] /= sv[c];
        /* yn = U^T X_(n): S^-1 (I + A)^T L_r V_r^T from the eigenpairs, whose rows carry an
         * error of about eps sqrt(J) sigma_1 / sigma_k relative to the direct product's;
         * summed in the second pass where that could show (above 1e-12) */
        int yn_direct = sv[0] / sv[r - 1] * sqrt((double)j) * DBL_EPSILON > SHORTCUT_MAX_ERROR;
        tj.pass = 2; /* U = B rot, B from pass 1 in u */
        tj.rot = rot;
        tj.yn = yn_direct;
        tj.psize = yn_direct ? r * j : 0;
        peak = malloc(r * sizeof(double));
        MCT_CHECK(!peak || tall_pass(&tj, yn_direct ? yn : NULL, peak), MCT_ERR_NOMEM,
                  "mct_hosvd_compute: malloc failed");
        if (!yn_direct) {
            double *lv = malloc(r * j * sizeof(double));
            MCT_CHECK(!lv, MCT_ERR_NOMEM, "mct_hosvd_compute: malloc(%zu x %zu) failed", r, j);
            for (size_t c = 0; c < r; c++)
                for (size_t e = 0; e < j; e++) lv[c * j + e] = w[c] * h[e * j + c];
            cblas_dgemm(CblasRowMajor, CblasTrans, CblasNoTrans, (int)r, (int)j, (int)r, 1.0, rot,
                        (int)r, lv, (int)j, 0.0, yn, (int)j);
            free(lv);
        }
    }
    md->u = u;
    md->yn = yn;
    md->r = r;
    md->peak = peak;
    u = yn = peak = NULL;
cleanup:
    free(peak);
    free(h);
    free(w);
    free(u);
    free(yn);
    free(km);
    free(rot);
    return st;
}
