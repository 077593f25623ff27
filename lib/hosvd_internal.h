/* hosvd_internal.h - the HOSVD's handle, shared by hosvd.c (the API, the scaling, the device
 * route), hosvd_host.c (the host route) and hosvd_tall.c (its tall mode); not installed. */
#ifndef MCT_HOSVD_INTERNAL_H
#define MCT_HOSVD_INTERNAL_H

#include "internal.h"

struct mct_hosvd {
    size_t order;
    size_t shape[MCT_MAX_ORDER];
    size_t rank[MCT_MAX_ORDER];
    size_t nsv[MCT_MAX_ORDER];
    double *factor[MCT_MAX_ORDER]; /* shape[n] x rank[n] */
    double *sv[MCT_MAX_ORDER];     /* nsv[n] = min(I_n, J_n) values, descending */
    double *core;                  /* prod(rank) */
    /* the host route's compressed tensor x x_c U_c^T (shape with mode c at rank[c]), when it
     * factored the other modes on it (hosvd_host.c: compressible); NULL otherwise */
    double *coords;
    size_t coords_mode;
};

/* Whether mct_hosvd_compute takes the host route: a CPU device, or MCT_HOSVD_ROUTE=host
 * ("device" forces the OpenCL route; for tests and benchmarks). */
int mct_hosvd_use_host(const mct_context *ctx);
/* Every factor, singular value and the core of x (n values; h->order, shape, nsv and sv
 * set by the caller) by OpenBLAS on the host. */
mct_status mct_hosvd_host(mct_context *ctx, const double *x, size_t n, const mct_hosvd_options *o,
                          mct_hosvd *h);

/* ---- shared by the host route's files (hosvd_host.c, hosvd_tall.c) ---- */

/* AUTO refines a Gram factor whose sigma_1 / sigma_r exceeds this (hosvd_host.c's header) */
#define MCT_HOSVD_REFINE_SPREAD 3.0

/* One mode of the host route: x viewed as (a, i, b), j = a b; the factor u (i x r); for a
 * tall Gram factor also yn = (X x_n U^T)_(n) (r x j). */
typedef struct {
    size_t a, i, b, j, r;
    double *u, *yn;
    double *peak; /* r: each column's entry of largest magnitude, where the factor found it */
} mct_host_mode;

/* g (n x n): the lower triangle from the upper */
void mct_hosvd_mirror_upper(double *g, size_t n);
/* Whether a Gram's eigenvalues w (n, descending; each entry a sum of len products) resolve
 * the factor at threshold thr (or the requested rank want); its rank into *rank. */
int mct_hosvd_gram_trusted(const double *w, size_t n, size_t len, size_t want, double thr,
                           size_t *rank);
/* The first-order rotation of the nearly diagonal symmetric K (n x n) for its first r
 * columns into a (n x r); 0 where it does not apply. */
int mct_hosvd_first_order(const double *K, size_t n, size_t r, double *a);
/* Each column's entry of largest magnitude over the rows of u (m x k): mag and val, continued
 * from their values where more (hosvd_host.c). */
void mct_hosvd_column_peaks(const double *u, size_t m, size_t k, int more, double *mag,
                            double *val);
/* The sign convention: flip columns of u (m x k) so that each one's entry of largest magnitude
 * is positive (the first on ties); that entry is val[c] where peak (from
 * mct_hosvd_column_peaks), else found here; sign[c] = the factor applied to column c; val
 * holds k entries of scratch where not peak. Both routes' one implementation. */
void mct_hosvd_sign_columns(double *u, size_t m, size_t k, int peak, double *sign, double *val);
/* A tall mode (I > J) from H = X_(n)^T X_(n) into md (u, r, yn) and sv (hosvd_tall.c). */
mct_status mct_hosvd_factor_tall(mct_context *ctx, const double *x, mct_host_mode *md, double thr,
                                 size_t want, int force, double *sv, double *tmp, int *ok);

#endif
