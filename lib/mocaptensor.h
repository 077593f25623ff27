/*
 * mocaptensor.h - the one public header of libmocaptensor.
 *
 * Tensor decomposition (N-mode SVD / HOSVD) and the core-substitution motion
 * recognizer of Kalanov, Ohya, Ogata and Takada, with the tensor work running
 * as OpenCL kernels (PoCL on the CPU, or any OpenCL device with fp64) and the
 * SVDs and symmetric eigendecompositions in LAPACKE.
 *
 * Conventions (see README.md and docs/design.md):
 *  - every numeric array is float64, C order (last index fastest), owned by
 *    the caller; the library keeps no caller pointer after a call returns;
 *  - the library owns its handles: mct_<object>_create / mct_<object>_destroy,
 *    and destroy accepts NULL;
 *  - every fallible call returns mct_status: MCT_OK (0) or a negative error.
 *    mct_status_string() gives fixed text, mct_context_last_error() the
 *    detail of the last failed call on that context (OpenCL codes, build logs);
 *  - the library never prints and has no global state.
 */
#ifndef MOCAPTENSOR_H
#define MOCAPTENSOR_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Marks the public functions: the library is built with -fvisibility=hidden, so only these are
 * exported from libmocaptensor.so. Harmless for the static library and for the caller. */
#ifndef MCT_API
#if defined(__GNUC__) || defined(__clang__)
#define MCT_API __attribute__((visibility("default")))
#else
#define MCT_API
#endif
#endif

#define MCT_VERSION_MAJOR 0
#define MCT_VERSION_MINOR 1
#define MCT_VERSION_PATCH 0

/** Largest tensor order the library accepts. */
#define MCT_MAX_ORDER 8

typedef enum mct_status {
    MCT_OK = 0,
    MCT_ERR_INVALID_ARG = -1, /* null pointer, zero size, bad mode, bad option   */
    MCT_ERR_NOMEM = -2,       /* host or device allocation failed                */
    MCT_ERR_OVERFLOW = -3,    /* a size product does not fit in size_t / memory  */
    MCT_ERR_NO_DEVICE = -4,   /* no OpenCL platform/device matches the request   */
    MCT_ERR_NO_FP64 = -5,     /* the chosen device has no cl_khr_fp64            */
    MCT_ERR_BUILD = -6,       /* an OpenCL program failed to build (log in detail) */
    MCT_ERR_OPENCL = -7,      /* any other OpenCL call failed (code in detail)   */
    MCT_ERR_LAPACK = -8,      /* a LAPACKE routine reported failure              */
    MCT_ERR_RANK = -9,        /* a requested rank is larger than the mode allows */
    MCT_ERR_IO = -10          /* a kernel source folder could not be read        */
} mct_status;

/** Fixed text for a status; never NULL (unknown codes give "unknown status"). */
MCT_API const char *mct_status_string(mct_status s);

/** "MAJOR.MINOR.PATCH" of the library that is linked. */
MCT_API const char *mct_version_string(void);

/* ------------------------------------------------------------------------ */
/* Context: OpenCL platform, device, queue, built programs, last error.      */
/* ------------------------------------------------------------------------ */

typedef struct mct_context mct_context;

typedef struct mct_context_options {
    /* Substrings (case-insensitive) that the platform name and the device
     * name must contain; NULL or "" accepts any. They override the
     * environment variable MCT_DEVICE ("platform:device" or "device"). */
    const char *platform;
    const char *device;
    /* Folder with the .cl sources to use instead of the embedded ones; NULL
     * uses the environment variable MCT_KERNEL_DIR, or the embedded sources. */
    const char *kernel_dir;
} mct_context_options;

/** Options with every field at its default (all NULL). */
MCT_API mct_context_options mct_context_options_default(void);

/**
 * Create a context on the first OpenCL device with fp64 that matches the
 * options (or MCT_DEVICE). On failure *out is NULL and, when `detail` is not
 * NULL, up to detail_size bytes of the reason are written there (a context
 * that could not be created has no last error of its own).
 */
MCT_API mct_status mct_context_create(const mct_context_options *opts, mct_context **out,
                                      char *detail, size_t detail_size);
MCT_API void mct_context_destroy(mct_context *ctx);

/** Detail of the last failed call on ctx ("" after a success); never NULL. */
MCT_API const char *mct_context_last_error(const mct_context *ctx);

typedef struct mct_device_info {
    char platform[256];      /* platform name                  */
    char device[256];        /* device name                    */
    char version[256];       /* device's CL_DEVICE_VERSION      */
    char driver[256];        /* CL_DRIVER_VERSION               */
    unsigned compute_units;  /* CL_DEVICE_MAX_COMPUTE_UNITS     */
    size_t global_mem_bytes; /* CL_DEVICE_GLOBAL_MEM_SIZE       */
    int is_cpu;              /* 1 for a CPU device, 0 otherwise */
} mct_device_info;

MCT_API mct_status mct_context_device_info(const mct_context *ctx, mct_device_info *info);

/**
 * List every OpenCL device of every platform (for `mocaptensor info`):
 * writes up to `cap` entries to `infos` (which may be NULL when cap is 0)
 * and the total number to *count. Devices without fp64 are listed too.
 */
MCT_API mct_status mct_list_devices(mct_device_info *infos, size_t cap, size_t *count);

/* ------------------------------------------------------------------------ */
/* Tensor operations (float64, C order, order 1..MCT_MAX_ORDER).             */
/* ------------------------------------------------------------------------ */

typedef enum mct_unfold_order {
    /* NumPy / TensorLy: np.moveaxis(x, n, 0).reshape(x.shape[n], -1); the
     * remaining modes in increasing order, the last fastest. */
    MCT_UNFOLD_NUMPY = 0,
    /* De Lathauwer et al. (2000) and the seed paper's Fig. 1: A_(n) is
     * I_n x (I_{n+1} ... I_N I_1 ... I_{n-1}), the cyclic successor of n
     * slowest and its predecessor fastest. */
    MCT_UNFOLD_CYCLIC = 1
} mct_unfold_order;

/** Number of elements of a shape; MCT_ERR_OVERFLOW if it does not fit. */
MCT_API mct_status mct_shape_size(const size_t *shape, size_t order, size_t *size);

/** out (shape[mode] x size/shape[mode]) = the mode-`mode` unfolding of x. */
MCT_API mct_status mct_unfold(mct_context *ctx, const double *x, const size_t *shape, size_t order,
                              size_t mode, mct_unfold_order uorder, double *out);

/** Inverse of mct_unfold: x (shape) from its unfolding `mat`. */
MCT_API mct_status mct_fold(mct_context *ctx, const double *mat, const size_t *shape, size_t order,
                            size_t mode, mct_unfold_order uorder, double *x);

/**
 * Mode-n product y = x x_n U. U is rows x shape[mode] (C order) when
 * transpose is 0, and shape[mode] x rows when transpose is 1 (then y =
 * x x_n U^T, rows being U's column count). y has x's shape with
 * shape[mode] replaced by `rows`.
 */
MCT_API mct_status mct_mode_dot(mct_context *ctx, const double *x, const size_t *shape,
                                size_t order, size_t mode, const double *u, size_t rows,
                                int transpose, double *y);

/**
 * Multi-mode product y = x x_{modes[0]} U_0 x_{modes[1]} U_1 ... with the
 * same transpose flag for every factor; `rows[k]` is the new size of mode
 * modes[k]. Modes must be distinct. Intermediates stay on the device.
 * out_shape (order entries) receives y's shape when not NULL.
 */
MCT_API mct_status mct_multi_mode_dot(mct_context *ctx, const double *x, const size_t *shape,
                                      size_t order, const size_t *modes, size_t nfactors,
                                      const double *const *u, const size_t *rows, int transpose,
                                      double *y, size_t *out_shape);

/** gram (shape[mode] x shape[mode]) = X_(n) X_(n)^T (independent of the unfolding order). */
MCT_API mct_status mct_unfolding_gram(mct_context *ctx, const double *x, const size_t *shape,
                                      size_t order, size_t mode, double *gram);

/**
 * Inner products of all mode-n fibres: with F = size/shape[mode] fibres
 * x[i_1..:..i_N] numbered in C order of the remaining indices, out (F x F)
 * holds <fibre_p, fibre_q> = (X_(n)^T X_(n))[p, q] in NumPy unfolding order.
 */
MCT_API mct_status mct_fibre_gram(mct_context *ctx, const double *x, const size_t *shape,
                                  size_t order, size_t mode, double *out);

/* ------------------------------------------------------------------------ */
/* N-mode SVD (HOSVD).                                                        */
/* ------------------------------------------------------------------------ */

typedef enum mct_factor_method {
    /* by cost: on a CPU device the Gram of the smaller side of X_(n), refined to
     * the SVD's accuracy (the SVD where a Gram cannot be trusted); on other
     * devices the Gram when the unfolding is wide (J >= 4 I), else the SVD */
    MCT_FACTOR_AUTO = 0,
    MCT_FACTOR_GRAM = 1, /* eigenvectors of a Gram (LAPACKE_dsyevd), no refinement */
    MCT_FACTOR_SVD = 2   /* thin SVD of X_(n) (LAPACKE_dgesdd)                   */
} mct_factor_method;

typedef struct mct_hosvd_options {
    /* Per-mode ranks (order entries) or NULL. A 0 entry, or NULL, means
     * "numerical rank": singular values above tol * sigma_1 when tol > 0,
     * else above max(I_n, J_n) * DBL_EPSILON * sigma_1 (SVD route) or
     * sqrt(I_n * DBL_EPSILON) * sigma_1 (Gram route, which cannot resolve
     * smaller values). A rank larger than min(I_n, J_n) is MCT_ERR_RANK. */
    const size_t *rank;
    double tol;
    mct_factor_method method;
} mct_hosvd_options;

MCT_API mct_hosvd_options mct_hosvd_options_default(void);

typedef struct mct_hosvd mct_hosvd;

/**
 * HOSVD of x: U_n = leading left singular vectors of X_(n), thin (shape[n] x
 * rank[n]); core Z = x x_1 U_1^T ... x_N U_N^T. Column signs: the entry of
 * largest magnitude of every factor column is positive (ties: the first).
 */
MCT_API mct_status mct_hosvd_compute(mct_context *ctx, const double *x, const size_t *shape,
                                     size_t order, const mct_hosvd_options *opts, mct_hosvd **out);
MCT_API void mct_hosvd_destroy(mct_hosvd *h);

MCT_API size_t mct_hosvd_order(const mct_hosvd *h);
/** rank (order entries) receives the core's shape. */
MCT_API void mct_hosvd_ranks(const mct_hosvd *h, size_t *rank);
/** Copy the core (prod(rank) values). */
MCT_API mct_status mct_hosvd_core(const mct_hosvd *h, double *core);
/** Copy factor n (shape[n] x rank[n], C order). */
MCT_API mct_status mct_hosvd_factor(const mct_hosvd *h, size_t mode, double *u);
/**
 * Hand factor n's storage (shape[n] x rank[n], C order) over to the caller without a copy:
 * *u receives it, to be released with mct_free. The HOSVD no longer holds that factor:
 * mct_hosvd_factor of that mode, a second take and mct_hosvd_reconstruct then fail with
 * MCT_ERR_INVALID_ARG. For a large tensor this saves a copy the size of the factor (the
 * Python binding's factors are these buffers).
 */
MCT_API mct_status mct_hosvd_take_factor(mct_hosvd *h, size_t mode, double **u);
/** Release memory the library handed over (mct_hosvd_take_factor); NULL does nothing. */
MCT_API void mct_free(void *p);
/** Copy the singular values of X_(n), all min(I_n, J_n) of them, descending. */
MCT_API mct_status mct_hosvd_singular_values(const mct_hosvd *h, size_t mode, double *s,
                                             size_t *count);
/** x_hat = Z x_1 U_1 ... x_N U_N (the tensor's shape). */
MCT_API mct_status mct_hosvd_reconstruct(mct_context *ctx, const mct_hosvd *h, double *x_hat);

/* ------------------------------------------------------------------------ */
/* The paper's recognizer (core substitution), see docs/design.md.           */
/* ------------------------------------------------------------------------ */

typedef enum mct_criterion {
    MCT_CRITERION_RELATIVE = 0, /* sum |(Z - Z_new) / Z| over entries with |Z| > floor */
    MCT_CRITERION_FROBENIUS = 1 /* ||Z - Z_new||_F / ||Z||_F                             */
} mct_criterion;

typedef enum mct_path {
    /* exact compression to the (r3 + 1)-dimensional span of U3 and the query; each
     * candidate's T mode by an SVD update and downdate of the database's coordinates solved
     * by the secular equation in the singular-value domain (O(K^2) each, no squaring), its
     * modes 1 and 2 from the M x M and N x N Grams changed in one row, then its core (see
     * mct_products). Building it costs one SVD of the K x r3 coordinates (host products), or
     * K of them, O(K^4), with device products (docs/design.md). The default. */
    MCT_PATH_FAST = 0,
    /* a full HOSVD (LAPACK SVD of each unfolding) of every substituted tensor: the reference */
    MCT_PATH_LITERAL = 1,
    /* the same compression, but three small SVDs per candidate (no Gram matrix is formed, so
     * no singular value is squared; O(K^3) each): the accuracy reference of the fast path */
    MCT_PATH_SVD = 2
} mct_path;

/* Where the fast and svd paths run a query's products: the pass over length T and the
 * candidates' cores. (Building the recognizer always uses the device.) */
typedef enum mct_products {
    /* host when the context's device is a CPU (PoCL's threads and the candidate loop's
     * threads would share its cores, and OpenBLAS's dgemm is the faster of the two there,
     * see docs/benchmarks.md), the device otherwise (a GPU) */
    MCT_PRODUCTS_AUTO = 0,
    MCT_PRODUCTS_DEVICE = 1, /* batched OpenCL kernels (kernels/candidates.cl, contract.cl) */
    MCT_PRODUCTS_HOST = 2    /* OpenBLAS dgemm, per candidate, in parallel (MCT_NUM_THREADS) */
} mct_products;

typedef struct mct_recognizer_options {
    mct_criterion criterion;
    mct_path path;
    mct_products products;
    /* Relative criterion: entries with |Z| <= floor * max|Z| are left out
     * of the sum (they would divide by about zero). Default 1e-12. */
    double floor;
    /* Singular values of each unfolding below tol * sigma_1 are dropped
     * from the database's ranks (numerical rank). Default 1e-10. */
    double rank_tol;
} mct_recognizer_options;

MCT_API mct_recognizer_options mct_recognizer_options_default(void);

typedef struct mct_recognizer mct_recognizer;

/** Build a recognizer from the database D (M x N x T); D is copied. */
MCT_API mct_status mct_recognizer_create(mct_context *ctx, const double *d, size_t m, size_t n,
                                         size_t t, const mct_recognizer_options *opts,
                                         mct_recognizer **out);
MCT_API void mct_recognizer_destroy(mct_recognizer *r);

/** The database core's shape (3 entries). */
MCT_API void mct_recognizer_ranks(const mct_recognizer *r, size_t *rank);

/**
 * Score Q queries (Q x T): scores (Q x M x N) receives E_ij for every query,
 * best (Q x 2, may be NULL) the argmin (i*, j*) of each; ties go to the
 * smallest flat index i * N + j.
 */
MCT_API mct_status mct_recognize(mct_recognizer *r, const double *queries, size_t q, double *scores,
                                 size_t *best);

/**
 * Seconds spent by the fast and svd paths since the recognizer was created, by
 * phase: [0] the pass over length T (U3^T d for every query), [1] the candidates'
 * factors (secular-equation SVD updates and small eigenproblems; LAPACK SVDs on
 * the svd path), [2] the candidates' core products (with the comparison when they
 * run on the host), [3] the batched comparison and the read-back of the scores
 * (device products only). Parallel host phases are split in proportion to their
 * thread time.
 */
MCT_API void mct_recognizer_timings(const mct_recognizer *r, double seconds[4]);

/**
 * Leave-one-subject-out on D (M x N x T): for each subject p, a recognizer
 * built from the other M - 1 subjects is queried with p's N motions.
 * confusion (N x N, may be NULL) counts true action (row) against predicted
 * action (column); predicted (M x N x 2, may be NULL) receives (i*, j*) of
 * each query, i* numbered among all M subjects. Needs M >= 2.
 */
MCT_API mct_status mct_leave_one_subject_out(mct_context *ctx, const double *d, size_t m, size_t n,
                                             size_t t, const mct_recognizer_options *opts,
                                             double *accuracy, size_t *confusion,
                                             size_t *predicted);

/* ------------------------------------------------------------------------ */
/* Beyond the paper: multilinear, nearest-neighbour and PCA recognizers      */
/* (lib/multilinear.c, lib/nearest.c; leave-one-subject-out in lib/loso.c).  */
/* The same feature vectors as the paper's recognizer.                       */
/* ------------------------------------------------------------------------ */

/** Every recognition method; mct_leave_one_subject_out_samples takes one. */
typedef enum mct_method {
    MCT_METHOD_PAPER = 0,                  /* core substitution (mct_recognizer)              */
    MCT_METHOD_MULTILINEAR = 1,            /* per-action ridge least squares                 */
    MCT_METHOD_MULTILINEAR_PROJECTION = 2, /* multilinear projection, rank-1 person x action */
    MCT_METHOD_NEAREST = 3,                /* Euclidean 1-NN over the training samples       */
    MCT_METHOD_NEAREST_MEAN = 4,           /* nearest class mean                             */
    MCT_METHOD_PCA = 5                     /* 1-NN in the training samples' PCA coefficients */
} mct_method;

/** A predicted subject that the method does not name (the nearest class mean). */
#define MCT_NO_SUBJECT ((size_t)-1)

/*
 * Multilinear model (Vasilescu, "Human Motion Signatures", ICPR 2002;
 * Vasilescu and Terzopoulos, multilinear projection, 2007) of a database
 * D (M people x N actions x T): D ~ Z x1 U1 x2 U2 x3 U3 (HOSVD truncated to
 * ranks r1, r2, r3). For action a, B_a = Z x2 U2[a,:] x3 U3 = U3 W_a (T x r1,
 * W_a = Z x2 U2[a,:] as r3 x r1) spans that action's motions over people:
 * D[i, a, :] = B_a U1[i, :]^T, so the signature of database person i is row i
 * of U1.
 */
typedef struct mct_multilinear_options {
    /* Per-mode ranks (r1, r2, r3); a 0 entry keeps the singular values of
     * that unfolding above tol * sigma_1. A rank above min(I_n, J_n) is
     * MCT_ERR_RANK. Default {0, 0, 0}. */
    size_t rank[3];
    /* [0, 1); 0 uses the HOSVD's numerical rank. Default 1e-10. */
    double tol;
    /* lambda of the ridge, relative: the absolute weight is
     * ridge * ||Z||_F^2 / (N r1), the mean eigenvalue of B_a^T B_a over the
     * actions, so it does not change with the scale of the data. >= 0;
     * 0 is the minimum-norm least-squares solution. Default 1e-6. */
    double ridge;
} mct_multilinear_options;

MCT_API mct_multilinear_options mct_multilinear_options_default(void);

typedef struct mct_multilinear mct_multilinear;

/**
 * Build the model of D (M x N x T; finite, not all zero; D is not kept).
 * Precomputes W_a (r3 x r1) and the ridge operators S_a = (W_a^T W_a +
 * lambda I)^+ W_a^T (r1 x r3, from the SVD of W_a) for every action, and
 * pinv(Z_(3)) ((r1 r2) x r3), so a query costs one pass over T (U3^T d on
 * the device) plus products with these small matrices.
 */
MCT_API mct_status mct_multilinear_create(mct_context *ctx, const double *d, size_t m, size_t n,
                                          size_t t, const mct_multilinear_options *opts,
                                          mct_multilinear **out);
MCT_API void mct_multilinear_destroy(mct_multilinear *ml);

/** The core's shape (r1, r2, r3). */
MCT_API void mct_multilinear_ranks(const mct_multilinear *ml, size_t *rank);
/** Copy U_{mode+1}: U1 (M x r1), U2 (N x r2) or U3 (T x r3), C order. */
MCT_API mct_status mct_multilinear_factor(const mct_multilinear *ml, size_t mode, double *u);
/** Copy the core Z (r1 x r2 x r3). */
MCT_API mct_status mct_multilinear_core(const mct_multilinear *ml, double *core);

/**
 * Per-action least squares for Q queries d (Q x T):
 *   p_a = argmin_p ||d - B_a p||^2 + lambda ||p||^2 = S_a U3^T d,
 *   residuals[q, a] = ||d - B_a p_a||^2 (the penalty is not added);
 * the action of least residual wins (ties: the smallest index), and the
 * person is the row i of U1 nearest (Euclidean) to that action's p_a.
 * residuals (Q x N), signatures (Q x N x r1: p_a for every action) and best
 * (Q x 2: person i*, action j*) may each be NULL.
 */
MCT_API mct_status mct_multilinear_recognize(mct_multilinear *ml, const double *queries, size_t q,
                                             double *residuals, double *signatures, size_t *best);

/**
 * Multilinear projection: simultaneous person and action of Q queries.
 * y = U3^T d; R = pinv(Z_(3)) y reshaped to r1 x r2 (row-major: R[b, k] is
 * entry b * r2 + k; Z_(3) is the r3 x (r1 r2) numpy-order unfolding, pinv
 * drops singular values <= max(r3, r1 r2) * DBL_EPSILON * sigma_1); the best
 * rank-1 approximation R ~ s u v^T (leading singular triple, |u| = |v| = 1).
 * action_sim[q, j] = |<U2[j,:], v>| / |U2[j,:]| and person_sim[q, i] =
 * |<U1[i,:], u>| / |U1[i,:]| (cosines, sign-invariant; 0 for a zero row);
 * best (Q x 2) = the argmax of each (ties: the smallest index). person
 * (Q x r1) = s u and action (Q x r2) = v, with the sign making
 * <U2[j*,:], v> >= 0, so R ~ person action^T. Every output may be NULL.
 */
MCT_API mct_status mct_multilinear_project(mct_multilinear *ml, const double *queries, size_t q,
                                           double *action_sim, double *person_sim, double *person,
                                           double *action, size_t *best);

/**
 * Synthesis: motions[q] (T) = Z x1 p_q x2 U2[a_q,:] x3 U3 = B_{a_q} p_q for
 * the signatures p (Q x r1) and actions a (Q entries below N).
 */
MCT_API mct_status mct_multilinear_synthesize(mct_multilinear *ml, const double *signatures,
                                              const size_t *actions, size_t q, double *motions);

/* Nearest neighbour, nearest class mean and PCA over labelled samples. */
typedef struct mct_nearest_options {
    /* MCT_METHOD_NEAREST (default), MCT_METHOD_NEAREST_MEAN or MCT_METHOD_PCA. */
    mct_method method;
    /* PCA: components kept; 0 chooses them by pca_energy. At most min(S, T)
     * (else MCT_ERR_RANK); components whose singular value is <= max(S, T) *
     * DBL_EPSILON * s_1 are never kept (their directions are arbitrary; S
     * centred samples span at most S - 1), mct_nearest_sizes says how many are. */
    size_t pca_rank;
    /* PCA with pca_rank 0: the fewest leading components whose squared
     * singular values reach this fraction of the centred samples' total, in
     * (0, 1]. Default 0.99. */
    double pca_energy;
} mct_nearest_options;

MCT_API mct_nearest_options mct_nearest_options_default(void);

typedef struct mct_nearest mct_nearest;

/**
 * Build from S samples x (S x T) with labels (S entries; the classes are
 * 0 .. C-1, C = max label + 1, and for the class mean every class needs a
 * sample). The prototypes are the samples (NEAREST), the C class means
 * (NEAREST_MEAN), or the samples' PCA coefficients (PCA: centred by the
 * samples' mean; components = the leading right singular vectors of the
 * centred S x T matrix, each with its largest-magnitude entry positive).
 */
MCT_API mct_status mct_nearest_create(mct_context *ctx, const double *x, size_t s, size_t t,
                                      const size_t *labels, const mct_nearest_options *opts,
                                      mct_nearest **out);
MCT_API void mct_nearest_destroy(mct_nearest *nn);

/** Number of prototypes P (S, or C for the class mean), classes C, and the
 * length of a prototype (T, or the PCA rank). Any pointer may be NULL. */
MCT_API void mct_nearest_sizes(const mct_nearest *nn, size_t *prototypes, size_t *classes,
                               size_t *length);

/**
 * Classify Q queries (Q x T): distances (Q x P) = squared Euclidean distance
 * to every prototype in the prototype space, as ||d||^2 - 2 <d, x_p> +
 * ||x_p||^2 with the inner products one device matrix product (clamped at
 * 0); nearest (Q) = the index of the least (ties: the smallest), label (Q) =
 * its label. Each output may be NULL.
 */
MCT_API mct_status mct_nearest_classify(mct_nearest *nn, const double *queries, size_t q,
                                        double *distances, size_t *nearest, size_t *label);

/** Options of every method, for mct_leave_one_subject_out_samples. */
typedef struct mct_method_options {
    mct_method method; /* default MCT_METHOD_PAPER */
    mct_recognizer_options paper;
    mct_multilinear_options multilinear;
    mct_nearest_options nearest; /* its `method` is ignored: the field above decides */
} mct_method_options;

MCT_API mct_method_options mct_method_options_default(void);

/**
 * Leave-one-subject-out over S labelled takes x (S x T), every take a query
 * (the protocol of issue 5). subjects and labels (S entries each) number
 * subjects 0 .. M-1 and actions 0 .. N-1 (M, N = max + 1; at least 2
 * subjects must have takes). For each subject p with takes, a model of the
 * method is built from the other subjects' takes and queried with all of
 * p's takes. The tensor methods (paper, multilinear, projection) use the
 * database D[i', j] = mean of subject i's takes of action j over the
 * training subjects i in increasing order (renumbered i'); each such cell
 * needs a take. The sample methods use the training takes themselves.
 * accuracy = correct actions / queries; confusion (N x N, may be NULL)
 * counts true action (row) against predicted (column); predicted (S x 2,
 * may be NULL) = (subject, action) predicted for every take, the subject
 * numbered as in `subjects` (the nearest sample's subject for nearest and
 * PCA; MCT_NO_SUBJECT for the class mean).
 */
MCT_API mct_status mct_leave_one_subject_out_samples(mct_context *ctx, const double *x, size_t s,
                                                     size_t t, const size_t *subjects,
                                                     const size_t *labels,
                                                     const mct_method_options *opts,
                                                     double *accuracy, size_t *confusion,
                                                     size_t *predicted);

#ifdef __cplusplus
}
#endif

#endif /* MOCAPTENSOR_H */
