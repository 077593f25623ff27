/* secular_cl.h - the secular-equation SVD of many [diag(d); z^T] problems at once on the
 * OpenCL device (kernels/secular.cl: one work-item per root); private, beside internal.h.
 *
 * The same problems and outputs as secular.c's mct_rank1_svd_ex (relative as there, the
 * vectors transposed, no left vectors): the host deflates and normalizes each problem as
 * secular.c does, the device solves every root (and, when asked, the vectors from the roots),
 * the host undoes the deflation and sorts. A problem with a root that did not converge in the
 * kernel's 60 steps is solved again by mct_rank1_svd_ex (its dlasd4 fallback). */
#ifndef MCT_SECULAR_CL_H
#define MCT_SECULAR_CL_H

#include "internal.h"

/* One batch of nprob problems of size n, split in phases so that a benchmark can time the
 * kernels apart from the host work and the transfers. */
typedef struct mct_secular_batch mct_secular_batch;

/* Deflate and normalize problem p = (d + p n, z + p n, rho[p]) for every p (host, the
 * library's threads) and copy the deflated problems to the device. d >= 0, rho > 0 (INFINITY
 * allowed where relative). *out: NULL, or a batch from an earlier call, which is reused when
 * it has the same nprob and n (its host and device memory rewritten: chunk after chunk of one
 * size costs no new allocations) and freed otherwise. *out is NULL on failure. */
mct_status mct_secular_cl_prepare(mct_context *ctx, size_t nprob, size_t n, const double *d,
                                  const double *z, const double *rho, int relative,
                                  mct_secular_batch **out);
/* The kernels: every root, and the vectors when flags has MCT_SECULAR_VECTORS; the roots one
 * per work-item, or with MCT_SECULAR_WIDE eight per work-item in double8 lanes (the same
 * operations: the same roots, bitwise). Returns after clFinish. */
#define MCT_SECULAR_VECTORS 1
#define MCT_SECULAR_WIDE 2
mct_status mct_secular_cl_solve(mct_context *ctx, mct_secular_batch *b, int flags);
/* Read back and undo the deflation: sigma (nprob x n, each problem descending) and, when v is
 * not NULL (the solve made vectors), v (nprob x n x n, problem p's vectors as the rows of
 * v + p n n, as mct_rank1_svd_ex's transposed output). */
mct_status mct_secular_cl_finish(mct_context *ctx, mct_secular_batch *b, double *sigma, double *v);
/* Problems that the host solved again (a root the kernel did not converge on). */
size_t mct_secular_cl_fallbacks(const mct_secular_batch *b);
void mct_secular_cl_free(mct_secular_batch *b); /* accepts NULL */

/* All phases, in chunks of at most MCT_SECULAR_CHUNK problems; v may be NULL (values only).
 * The roots 8-wide on a CPU device, one per work-item on any other. */
#define MCT_SECULAR_CHUNK 4096
mct_status mct_secular_roots_cl(mct_context *ctx, size_t nprob, size_t n, const double *d,
                                const double *z, const double *rho, int relative, double *sigma,
                                double *v);

#endif
