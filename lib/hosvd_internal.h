/* hosvd_internal.h - the HOSVD's handle, shared by hosvd.c (the API, the scaling, the device
 * route) and hosvd_host.c (the host route); not installed. */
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

#endif
