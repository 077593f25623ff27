/* bench_secular.c - the secular solves of a batch on the OpenCL device (kernels/secular.cl, one
 * work-item per root) against the SIMD C loop (secular.c) and LAPACK's dlasd4 per root.
 *
 * Usage: bench_secular [queries [chunk]] (default 2000 queries, chunks of MCT_SECULAR_CHUNK
 * problems for the device). The shape of work is the batch of issue 12
 * goal 2 at M=10 N=3 T=18000: the downdate route solves, per query and candidate (K = 30),
 * one inverted downdate of n = r3 + 1 = 31 (relative, rho = inf: r3 = K there), values over
 * about 3 decades (the problem family of bench_recognize's secular line, with a new random
 * direction per problem). Each method solves the same queries x 30 problems, values and
 * vectors (the C loop on the library's threads, a thread's vectors into its own scratch as the
 * recognizer does; the device in chunks of MCT_SECULAR_CHUNK problems): microseconds per
 * problem, best of 3, the methods interleaved in each round. The device's time is given
 * whole (host deflation, transfers, kernels, read-back and undeflation) and by phase, and
 * for the values alone.
 */
#define _POSIX_C_SOURCE 200809L
#include "bench_util.h"
#include "recognize_internal.h" /* MCT_RANK1_REFERENCE */
#include "secular_cl.h"

#include <math.h>
#include <string.h>
#include <unistd.h>

static size_t g_chunk = MCT_SECULAR_CHUNK; /* problems per device batch */

typedef struct {
    size_t np, n;
    const double *d, *z, *rho;
    double *sigma;
    int flags;
    mct_loop loop;
} c_job;

static void c_worker(void *arg, unsigned tid) {
    c_job *j = arg;
    size_t n = j->n;
    double *v = malloc(n * n * sizeof(double));
    double *work = malloc(mct_rank1_svd_work(n) * sizeof(double));
    size_t *iwork = malloc(3 * n * sizeof(size_t));
    for (;;) {
        size_t p0 = atomic_fetch_add(&j->loop.next, 16);
        if (p0 >= j->np) break;
        for (size_t p = p0; p < p0 + 16 && p < j->np; p++)
            if (mct_rank1_svd_ex(n, j->d + p * n, j->z + p * n, j->rho[p], j->flags,
                                 j->sigma + p * n, v, 1, NULL, work, iwork) != 0)
                atomic_store(&j->loop.failed, 1);
    }
    free(v);
    free(work);
    free(iwork);
}

/* seconds for the host loop over every problem (flags: 1, or 1 | MCT_RANK1_REFERENCE) */
static double c_loop(size_t np, size_t n, const double *d, const double *z, const double *rho,
                     int flags, double *sigma) {
    c_job j = {np, n, d, z, rho, sigma, flags, {0, 0}};
    atomic_init(&j.loop.next, 0);
    atomic_init(&j.loop.failed, 0);
    double t0 = now();
    mct_parallel(mct_num_threads((np + 15) / 16), c_worker, &j);
    double dt = now() - t0;
    if (atomic_load(&j.loop.failed)) fprintf(stderr, "mct_rank1_svd_ex failed\n");
    return dt;
}

/* seconds for the device path, whole, and its phases into ph[3] (prepare: deflation and
 * upload; solve: the kernels; finish: read-back and undeflation); vectors into vbuf (one
 * chunk's worth, reused) when `vectors` */
static double cl_path(mct_context *ctx, size_t np, size_t n, const double *d, const double *z,
                      const double *rho, int flags, double *sigma, double *vbuf, double ph[3],
                      size_t *fallbacks) {
    ph[0] = ph[1] = ph[2] = 0;
    *fallbacks = 0;
    double t0 = now();
    mct_secular_batch *b = NULL; /* reused from chunk to chunk (the last may be smaller) */
    for (size_t p0 = 0; p0 < np; p0 += g_chunk) {
        size_t c = np - p0 < g_chunk ? np - p0 : g_chunk;
        double ta = now();
        mct_status s = mct_secular_cl_prepare(ctx, c, n, d + p0 * n, z + p0 * n, rho + p0, 1, &b);
        double tb = now();
        if (s == MCT_OK) s = mct_secular_cl_solve(ctx, b, flags);
        double tc = now();
        if (s == MCT_OK)
            s = mct_secular_cl_finish(ctx, b, sigma + p0 * n,
                                      (flags & MCT_SECULAR_VECTORS) ? vbuf : NULL);
        double td = now();
        if (s != MCT_OK) {
            fprintf(stderr, "device path: %s: %s\n", mct_status_string(s),
                    mct_context_last_error(ctx));
            exit(1);
        }
        *fallbacks += mct_secular_cl_fallbacks(b);
        ph[0] += tb - ta;
        ph[1] += tc - tb;
        ph[2] += td - tc;
    }
    mct_secular_cl_free(b);
    return now() - t0;
}

static double max_rel(const double *a, const double *b, size_t m) {
    double e = 0;
    for (size_t i = 0; i < m; i++) e = fmax(e, fabs(a[i] - b[i]) / (b[i] > 0 ? b[i] : 1.0));
    return e;
}

int main(int argc, char **argv) {
    long nqa = 2000, ch = MCT_SECULAR_CHUNK;
    if ((argc > 1 && !parse_count(argv[1], 1, 100000, &nqa)) ||
        (argc > 2 && !parse_count(argv[2], 1, 1 << 20, &ch)) || argc > 3) {
        fprintf(stderr, "usage: bench_secular [queries 1..100000 [chunk 1..1048576]]\n");
        return 2;
    }
    g_chunk = (size_t)ch;
    size_t nq = (size_t)nqa, K = 30, n = 31, np = nq * K;
    uint64_t seed = 0x5ec11a7ull;
    double *d = malloc(np * n * sizeof(double)), *z = malloc(np * n * sizeof(double));
    double *rho = malloc(np * sizeof(double)), *s[6];
    for (int a = 0; a < 6; a++) s[a] = malloc(np * n * sizeof(double));
    double *vbuf = malloc(g_chunk * n * n * sizeof(double));
    for (size_t p = 0; p < np; p++) {
        double nrm = 0, *zp = z + p * n, *dp = d + p * n;
        for (size_t i = 0; i < n; i++) {
            zp[i] = xorshift(&seed);
            nrm += zp[i] * zp[i];
        }
        for (size_t i = 0; i < n; i++) {
            dp[i] = pow(10.0, 3.0 * (double)i / (double)(n - 1)); /* s_1 / s_i */
            zp[i] = zp[i] / sqrt(nrm) * dp[i];
        }
        rho[p] = INFINITY;
    }
    mct_context *ctx = bench_context();
    mct_device_info info;
    mct_context_device_info(ctx, &info);
    char host[256] = "?";
    gethostname(host, sizeof host);
    printf("bench_secular: %zu queries x %zu candidates = %zu problems, n = %zu (inverted "
           "downdate, rho = inf), device chunks of %zu; device %s; %u host threads, %ld online "
           "CPUs (%s)\n",
           nq, K, np, n, g_chunk, info.device, mct_num_threads(np), sysconf(_SC_NPROCESSORS_ONLN),
           host);
    /* the device's variants: the roots one per work-item or 8-wide, with or without vectors */
    const int flags[4] = {MCT_SECULAR_VECTORS, MCT_SECULAR_VECTORS | MCT_SECULAR_WIDE, 0,
                          MCT_SECULAR_WIDE};
    const char *what[4] = {
        "one root per work-item, values and vectors", "8 roots per work-item,  values and vectors",
        "one root per work-item, values only", "8 roots per work-item,  values only"};
    double ph[3], best[2] = {1e30, 1e30}, dbest[4], dker[4], bph[4][3], tfirst;
    size_t fb[4] = {0, 0, 0, 0};
    for (int a = 0; a < 4; a++) dbest[a] = dker[a] = 1e30;
    /* the first run builds the program (PoCL caches the binary on disk: POCL_CACHE_DIR) */
    double t0 = now();
    for (int a = 0; a < 4; a++) cl_path(ctx, K, n, d, z, rho, flags[a], s[2], vbuf, ph, &fb[a]);
    tfirst = now() - t0;
    for (int rep = 0; rep < 3; rep++) {
        best[0] = fmin(best[0], c_loop(np, n, d, z, rho, 1, s[0]));
        best[1] = fmin(best[1], c_loop(np, n, d, z, rho, 1 | MCT_RANK1_REFERENCE, s[1]));
        for (int a = 0; a < 4; a++) {
            double t = cl_path(ctx, np, n, d, z, rho, flags[a], s[2 + a], vbuf, ph, &fb[a]);
            if (t < dbest[a]) {
                dbest[a] = t;
                memcpy(bph[a], ph, sizeof ph);
            }
            dker[a] = fmin(dker[a], ph[1]);
        }
    }
    double us = 1e6 / (double)np, c = best[0] * us;
    printf("first device runs (program build or PoCL cache, 4 x %zu problems): %.3f s\n", K,
           tfirst);
    printf("SIMD C loop (secular.c, values and vectors): %.2f us per problem\n", c);
    printf("dlasd4 per root (values and vectors):        %.2f us per problem, C loop / dlasd4 "
           "%.2f\n",
           best[1] * us, best[0] / best[1]);
    for (int a = 0; a < 4; a++) {
        printf("device, %s: whole %.2f us per problem (deflate+upload %.2f, kernels %.2f, "
               "read-back+undeflate %.2f); kernels alone best %.2f\n",
               what[a], dbest[a] * us, bph[a][0] * us, bph[a][1] * us, bph[a][2] * us,
               dker[a] * us);
        printf("  ratio device / C loop: whole %.2f, kernels alone %.2f; problems sent back to "
               "the host: %zu\n",
               dbest[a] / best[0], dker[a] / best[0], fb[a]);
    }
    printf("values: device vs C loop within %.2g, device vs dlasd4 %.2g, C loop vs dlasd4 %.2g "
           "(relative); 8-wide vs one-root %.2g, values-only vs vectors call %.2g\n",
           max_rel(s[3], s[0], np * n), max_rel(s[3], s[1], np * n), max_rel(s[0], s[1], np * n),
           max_rel(s[3], s[2], np * n), max_rel(s[5], s[3], np * n));
    mct_context_destroy(ctx);
    free(d);
    free(z);
    free(rho);
    for (int a = 0; a < 6; a++) free(s[a]);
    free(vbuf);
    return 0;
}
