/* internal.h - shared by the library's source files; not installed.
 *
 * Sections follow the files that define them. The calls between files run one way: status.c
 * (errors) <- kernels.c (program cache, buffers, launches) <- context.c (device, queue) and
 * tensor.c (device primitives) <- hosvd.c <- database.c <- the recognizers (recognize.c ->
 * recognize_batch.c -> recognize_fast.c, multilinear.c, nearest.c) <- loso.c; linalg.c,
 * secular.c and parallel.c are leaves beside them.
 */
#ifndef MCT_INTERNAL_H
#define MCT_INTERNAL_H

#include "mocaptensor.h"

/* For a loop of compares and selects that GCC vectorizes only when a compare may become a
 * select (no floating-point exception flags are read anywhere in the library, so none can
 * be lost): the same results, bit for bit. */
#if defined(__GNUC__) && !defined(__clang__)
#define MCT_NO_TRAPPING_MATH __attribute__((optimize("no-trapping-math")))
#else
#define MCT_NO_TRAPPING_MATH
#endif

/* Clones of a function for AVX-512 and AVX2 beside the baseline x86-64 the library is built
 * for (GCC picks one at load time), for its loops that vectorize: 8 or 4 doubles at a time
 * where the CPU has them. */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define MCT_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define MCT_CLONES
#endif

#ifndef CL_TARGET_OPENCL_VERSION
#define CL_TARGET_OPENCL_VERSION 120
#endif
#include <CL/cl.h>

#include <stdarg.h>
#include <stdatomic.h>
#include <stdint.h>

#define MCT_ERRBUF 8192
#define MCT_MAX_KERNELS 32

typedef enum {
    MCT_PROG_UNFOLD,
    MCT_PROG_CONTRACT,
    MCT_PROG_CANDIDATES,
    MCT_PROG_SECULAR,
    MCT_PROG_COUNT
} mct_prog_id;

/* The context: context.c creates it, kernels.c keeps the program cache in it, status.c the
 * last error. */
struct mct_context {
    cl_platform_id platform;
    cl_device_id device;
    cl_context cl;
    cl_command_queue queue;
    cl_program programs[MCT_PROG_COUNT];
    struct {
        const char *name; /* static string */
        cl_kernel kernel;
    } kernels[MCT_MAX_KERNELS];
    size_t nkernels;
    char kernel_dir[1024];
    mct_device_info info;
    char err[MCT_ERRBUF];
};

/* ---- status.c: the last error and the one-line failure paths --------------------------------- */

/* Record the detail of a failure on ctx (printf style) and return `status`. */
mct_status mct_fail(mct_context *ctx, mct_status status, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
void mct_clear_error(mct_context *ctx);
/* The name of an OpenCL error code ("CL_INVALID_VALUE"); never NULL. */
const char *mct_cl_error_name(cl_int code);
/* The status of a failed OpenCL call: MCT_ERR_NOMEM for the out-of-memory codes, else
 * MCT_ERR_OPENCL. */
mct_status mct_cl_status(cl_int code);

/* One-line failure paths (after zstd's RETURN_ERROR_IF). Both jump to the
 * function's `cleanup:` label with `st` set, so every resource is freed. */
#define MCT_CHECK(cond, status, ...)                                                               \
    do {                                                                                           \
        if (cond) {                                                                                \
            st = mct_fail(ctx, (status), __VA_ARGS__);                                             \
            goto cleanup;                                                                          \
        }                                                                                          \
    } while (0)
#define MCT_TRY(expr)                                                                              \
    do {                                                                                           \
        st = (expr);                                                                               \
        if (st != MCT_OK) goto cleanup;                                                            \
    } while (0)
/* Every OpenCL call: records the call's text and its error code. */
#define MCT_CL(call)                                                                               \
    do {                                                                                           \
        cl_int cl_rc_ = (call);                                                                    \
        if (cl_rc_ != CL_SUCCESS) {                                                                \
            st = mct_fail(ctx, mct_cl_status(cl_rc_), "%s: OpenCL error %d (%s)", #call,           \
                          (int)cl_rc_, mct_cl_error_name(cl_rc_));                                 \
            goto cleanup;                                                                          \
        }                                                                                          \
    } while (0)

/* size helpers: products that report overflow (status.c). Every size multiplied from a
 * caller's input goes through one of them before it sizes an allocation or a loop. */
int mct_mul_overflows(size_t a, size_t b, size_t *out);
/* *bytes = rows * cols * elem; 1 (and *bytes untouched) when that does not fit a size_t */
int mct_bytes_overflow(size_t rows, size_t cols, size_t elem, size_t *bytes);

/* ---- kernels.c: programs, kernels, buffers and launches -------------------------------------- */

/* Get a cached kernel by name, building its program on first use. */
mct_status mct_get_kernel(mct_context *ctx, mct_prog_id prog, const char *name, cl_kernel *out);
void mct_release_programs(mct_context *ctx);

/* Device buffers */
mct_status mct_buffer(mct_context *ctx, size_t bytes, const void *host, cl_mem *out);
mct_status mct_read(mct_context *ctx, cl_mem buf, size_t bytes, void *host);
mct_status mct_write(mct_context *ctx, cl_mem buf, size_t bytes, const void *host);
/* Launch with up to 3 dims; local may be NULL. */
mct_status mct_launch(mct_context *ctx, cl_kernel k, cl_uint dims, const size_t *global,
                      const size_t *local, const char *name);

/* One kernel argument: MCT_ARG(v) passes the variable v (a cl_mem, cl_ulong or cl_int). */
typedef struct {
    size_t size;
    const void *value;
} mct_kernel_arg;
// clang-format off
#define MCT_ARG(v) {sizeof(v), &(v)}
// clang-format on
#define MCT_NARGS(a) (sizeof(a) / sizeof((a)[0]))
/* Kernel `name` of program `prog` with args[0..nargs-1] set in order, launched over `global`
 * (dims entries; local may be NULL). */
mct_status mct_run_kernel(mct_context *ctx, mct_prog_id prog, const char *name,
                          const mct_kernel_arg *args, size_t nargs, cl_uint dims,
                          const size_t *global, const size_t *local);

/* ---- tensor.c: shapes and device-level primitives on cl_mem ---------------------------------- */

/* Validation of a shape: order in 1..MCT_MAX_ORDER, nonzero sizes, no overflow. */
mct_status mct_check_shape(mct_context *ctx, const size_t *shape, size_t order, size_t *size,
                           const char *what);
/* (A, I, B) view of a C-order tensor around `mode`. */
void mct_view3(const size_t *shape, size_t order, size_t mode, size_t *a, size_t *i, size_t *b);

typedef enum { MCT_LAYOUT_NUMPY = 0, MCT_LAYOUT_CYCLIC = 1, MCT_LAYOUT_FIBRES = 2 } mct_layout;
/* dst = permuted copy of src viewed as (A, I, B); inverse=1 reads the layout and writes
 * (A, I, B). */
mct_status mct_dev_permute(mct_context *ctx, cl_mem src, cl_mem dst, size_t a, size_t i, size_t b,
                           mct_layout layout, int inverse);
/* Y[a, j, b] = sum_i U[j, i] X[a, i, b]; U is J x I row-major on the device. */
mct_status mct_dev_mode_product(mct_context *ctx, cl_mem x, size_t a, size_t i, size_t b, cl_mem u,
                                size_t j, cl_mem y);
/* C[r, c] (ldc) = sum_{s<S} sum_{k<L} P[s*sp + r*L + k] Q[s*sq + c*L + k]; sym: P == Q and
 * C symmetric (only half is computed, then mirrored). */
mct_status mct_dev_contract_nt(mct_context *ctx, cl_mem p, size_t rows, size_t sp, cl_mem q,
                               size_t cols, size_t sq, size_t len, size_t nsum, int sym, cl_mem c,
                               size_t ldc);
/* The same for `batch` independent items, item z using P + z*bp, Q + z*bq, C + z*bo. */
mct_status mct_dev_contract_nt_batched(mct_context *ctx, cl_mem p, size_t rows, size_t sp, cl_mem q,
                                       size_t cols, size_t sq, size_t len, size_t nsum, int sym,
                                       cl_mem c, size_t ldc, size_t batch, size_t bp, size_t bq,
                                       size_t bo);
/* gram (I x I) of the mode unfolding of a device tensor viewed as (A, I, B). */
mct_status mct_dev_unfolding_gram(mct_context *ctx, cl_mem x, size_t a, size_t i, size_t b,
                                  cl_mem gram);
/* out (n x rows) = inner products of the host rows a (n x len) with the device rows mat
 * (rows x len): one contract_nt launch per chunk of at most ~16 Mi doubles of a. */
mct_status mct_dev_inner(mct_context *ctx, const double *a, size_t n, size_t len, cl_mem mat,
                         size_t rows, double *out);

/* ---- linalg.c: LAPACK wrappers and small host matrix helpers --------------------------------- */

/* Thin SVD of the row-major m x n matrix a (destroyed): u (m x k), s (k), k = min(m, n);
 * vt (k x n) may be NULL when not needed. */
mct_status mct_svd(mct_context *ctx, double *a, size_t m, size_t n, double *u, double *s,
                   double *vt);
/* Eigen of symmetric n x n g (row-major, destroyed; eigenvectors written into it as columns),
 * eigenvalues descending into w; eigenvectors reordered to match. */
mct_status mct_syev_desc(mct_context *ctx, double *g, size_t n, double *w);
/* sum_k v[k]^2, summed in index order. */
double mct_sumsq(const double *v, size_t n);
/* max |x| over n entries into *amax and the index of the first entry that is not finite (n:
 * none; *amax is then not set), in one pass. */
size_t mct_max_finite(const double *x, size_t n, double *amax);
/* 0 where big (a largest magnitude) is 0 or lies within [2^-lim, 2^lim]; else the e that
 * brings it to [1, 2) as ldexp(big, e): the scaling of the secular solves and the small
 * eigenproblems, exact (only exponents change) and by ldexp, since below 2^-1023 the factor
 * 2^e itself would overflow. */
int mct_pow2_exponent(double big, int lim);
/* t (n x m) = the transpose of the row-major m x n matrix a. */
void mct_transpose(const double *a, size_t m, size_t n, double *t);

/* ---- secular.c: the SVD of a diagonal matrix with one row appended --------------------------- */

/* Singular values and right singular vectors of [diag(d); z^T] (d >= 0, any order), i.e. the
 * eigenpairs of diag(d)^2 + z z^T, by the secular equation: sigma descending, v row-major
 * n x n with the vectors as columns (transposed: as rows). work holds mct_rank1_svd_work(n)
 * doubles, iwork 3 n entries. Returns 0, or the LAPACK dlasd4 failure (> 0). */
size_t mct_rank1_svd_work(size_t n);
/* The same for diag(d)^2 + rho z z^T (rho > 0), and, when u is not NULL (rho = 1,
 * relative = 0 only), the left singular vectors of [diag(d); z^T] as the rows of u
 * (n x (n + 1); entry n is the z row). relative (the recognizer's inverted downdate, d > 0):
 * deflation tolerances relative to each d_j instead of LAPACK's absolute ones, the largest
 * root by a monotone Newton iteration (dlasd4 may not converge on it when rho is large),
 * and rho = INFINITY allowed: the limit, whose largest root is then about |z| d_max / eps. */
int mct_rank1_svd_ex(size_t n, const double *d, const double *z, double rho, int relative,
                     double *sigma, double *v, int transposed, double *u, double *work,
                     size_t *iwork);
int mct_rank1_svd(size_t n, const double *d, const double *z, double *sigma, double *v,
                  int transposed, double *work, size_t *iwork);
/* idx sorted by key[idx], ascending (or descending), equal keys by ascending index, so that
 * the result does not depend on idx's starting order (an insertion sort: O(n) when idx starts
 * close to sorted) */
void mct_sort_index(size_t *idx, const double *key, size_t n, int descending);
/* order: the indices of the n values lam by descending value (equal ones by index), sorted
 * from the reversed indices: the secular roots come ascending, so without deflation that is
 * already the order (O(n), where the identity would take O(n^2) moves) */
void mct_value_order(size_t n, const double *lam, size_t *order);
/* The deflation of one problem (dlasd2), the one owner of its decisions for the C loop and
 * the device (secular_cl.c): sorted by |d| (perm, dw = |d|, zw = z in that order), a tiny z_j
 * leaves (d_j, e_j) a singular pair (defl[j] = 1), two d's closer than the tolerance are
 * rotated so that one of them gets a zero z (rot: 4 per rotation, (p, q, c, s), *nrot of
 * them). The tolerance is absolute, 8 eps max(|d|, |z|), or with relative 8 eps d_j (the
 * downdate's inverted problem, whose d span many decades). Returns k, the values left: dl and
 * their z in wv (which may be zw itself), |wv|^2 in *nw2. */
typedef struct {
    double *dw, *zw, *dl, *wv, *rot; /* n, n, k, k, 4 (n - 1) */
    size_t *perm, *nd;               /* n, k */
    unsigned char *defl;             /* n */
} mct_deflation;
size_t mct_secular_deflate(size_t n, const double *d, const double *z, int relative,
                           const mct_deflation *f, size_t *nrot, double *nw2);
/* After the k computed pairs: the deflated ones (lam[c] = dw[j] for each defl[j], row c of x =
 * e_j, last[c] = 0) for c = k .. n - 1, then the deflation's rotations undone on the rows of x (n x
 * n, the vectors as rows in the order of perm), last first; x or last may be NULL (values only). */
void mct_secular_undeflate(size_t n, size_t k, const unsigned char *defl, const double *dw,
                           const double *rot, size_t nrot, double *lam, double *x, double *last);
/* rho z z^T = rs w w^T with |w| = 1: rs = rho |z|^2 of the deflated problem; relative, rho =
 * inf (the downdate of a full-rank matrix, whose smallest value becomes 0) is capped where
 * 1 / rs is below eps^2 / d_max^2 (d_max = dl[k - 1]), under which it cannot change a finite
 * root (the secular terms sum to at least 1 / d_max^2 there). */
double mct_secular_weight(double rho, double nw2, int relative, size_t k, const double *dl);

/* ---- parallel.c: a blocking parallel loop ---------------------------------------------------- */

/* fn(arg, tid) runs on nthreads threads, tid 0 on the caller's; the callee hands out work
 * itself (an atomic counter). mct_num_threads(items): MCT_NUM_THREADS or the online CPUs, at
 * most items and MCT_MAX_THREADS. */
#define MCT_MAX_THREADS 64
unsigned mct_num_threads(size_t items);
/* The counters a loop's workers share: the next index to hand out, and a failure code. */
typedef struct {
    atomic_size_t next;
    atomic_int failed;
} mct_loop;
void mct_parallel(unsigned nthreads, void (*fn)(void *arg, unsigned tid), void *arg);

/* ---- headroom.c: room for OpenBLAS's work buffers (else OpenBLAS spins for ever) ----------- */

/* OpenBLAS's work buffer per thread inside a call (BUFFER_SIZE + a page on x86-64 builds; a
 * little over, to be safe), and what else a new thread (not the caller) maps before its first
 * BLAS call: its
 * stack (glibc's default, 8 MiB) and its malloc arena (glibc reserves 2 x HEAP_MAX_SIZE =
 * 128 MiB of address space for it, then trims it to 64 MiB) */
#define MCT_BLAS_BUFFER_BYTES (((size_t)128 << 20) + ((size_t)64 << 10))
#define MCT_THREAD_STACK_BYTES (((size_t)8 << 20) + ((size_t)128 << 20))
/* A region of code in which `granted` threads call OpenBLAS at once. mct_blas_enter(threads)
 * grants as many of `threads` as the address space has room for (0: not even one); a thread
 * already inside a region (or a loop's worker) counts as one granted, and only the others are
 * checked (at least the caller is granted). Every enter is paired with mct_blas_leave. */
typedef struct {
    unsigned granted, counted; /* counted: the threads this region added to the count */
    int owns;                  /* this region marked its thread as inside */
} mct_blas_region;
mct_blas_region mct_blas_enter(unsigned threads);
void mct_blas_leave(mct_blas_region r);
/* parallel.c's workers: on = 1 while running a loop's work (counted by the loop's region) */
void mct_blas_worker(int on);
/* MCT_ERR_NOMEM with the detail "fn: no room ... for OpenBLAS's work buffer" */
mct_status mct_blas_nomem(mct_context *ctx, const char *fn);

/* ---- database.c: the M x N x T database and the queries against it --------------------------- */

/* The first checks of a database model's create (the caller has set *out to NULL when out is
 * not NULL): has_out, D not NULL, D's shape m x n x t valid with *total = m n t; the errors
 * name fn. */
mct_status mct_check_create(mct_context *ctx, int has_out, const double *d, size_t m, size_t n,
                            size_t t, size_t *total, const char *fn);
/* The database D (m x n x t, shape already checked) is finite and not all zero; the error
 * names fn and the first bad entry. *max_abs (when not NULL) is the largest |entry|. */
mct_status mct_check_database(mct_context *ctx, const double *d, size_t m, size_t n, size_t t,
                              double *max_abs, const char *fn);
/* Q queries of length t: not NULL, Q > 0, Q t doubles fit, every entry finite; the error
 * names fn. *max_abs (when not NULL) is the largest |entry|, from the same pass. */
mct_status mct_check_queries(mct_context *ctx, const double *queries, size_t q, size_t t,
                             double *max_abs, const char *fn);

/* mct_hosvd_compute for an x already checked (every entry finite, amax = max |x|): no pass
 * over x of its own. */
mct_status mct_hosvd_compute_checked(mct_context *ctx, const double *x, const size_t *shape,
                                     size_t order, const mct_hosvd_options *opts, double amax,
                                     mct_hosvd **out);
/* Moves h's factors (order of them), core and compressed tensor (NULL when it has none; its
 * mode in *coords_mode, else order) to the caller, who frees them. */
void mct_hosvd_release(mct_hosvd *h, double **factor, double **core, double **coords,
                       size_t *coords_mode);

/* The truncated HOSVD of a database, D ~ Z x1 U1 x2 U2 x3 U3 (SVD route). */
typedef struct {
    size_t r[3];              /* the core's shape (r1, r2, r3) */
    double *u1, *u2, *u3, *z; /* M x r1, N x r2, T x r3, r1 x r2 x r3 */
    double *c0; /* K x r3: c0[k, c] = <D_k, u3_c>, where the HOSVD made it (else NULL) */
} mct_tucker3;
/* rank (3 entries; NULL or 0 entries: the numerical rank) and tol as in mct_hosvd_options;
 * d already checked by mct_check_database, which gave dmax = max |d|. */
mct_status mct_tucker3_compute(mct_context *ctx, const double *d, size_t m, size_t n, size_t t,
                               double dmax, const size_t *rank, double tol, mct_tucker3 *out);
void mct_tucker3_free(mct_tucker3 *f);

/* |d - U3 c|^2 for the query d (t entries) and c = U3^T d (r3): |d|^2 - |c|^2, unless that is
 * below 1e-4 |d|^2 (d almost in span(U3), where the cancellation loses its digits); then
 * rho = d - U3 c is formed explicitly with one re-orthogonalization (CGS2), c gains U3^T rho
 * and the result is |rho|^2. *scratch (t + r3 doubles) is allocated on first need and freed
 * by the caller; -1 when that allocation fails. */
double mct_residual_sq(const double *u3, size_t t, size_t r3, const double *d, double *c,
                       double **scratch);

#endif
