/* test_sizes.c - sizes from a caller's input: checked products (no wrap-around reaches an
 * allocation), and OpenBLAS's work buffers checked against the address space (headroom.c), so
 * that a shortage is MCT_ERR_NOMEM, not a hang. The address-space cases run in a forked child
 * under setrlimit(RLIMIT_AS), with an alarm as the hang detector. */
#define _DEFAULT_SOURCE
#include "testutil.h"

#include "internal.h"

#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

static void products(void) {
    mct_context *ctx = NULL; /* EXPECT names it */
    size_t out = 7;
    CHECK(mct_mul_overflows(SIZE_MAX / 2, 3, &out) == 1 && out == 7, "wraps: refused, untouched");
    CHECK(mct_mul_overflows(SIZE_MAX, 1, &out) == 0 && out == SIZE_MAX, "exact fit");
    CHECK(mct_mul_overflows(0, SIZE_MAX, &out) == 0 && out == 0, "zero");
    CHECK(mct_bytes_overflow((size_t)1 << 31, (size_t)1 << 30, 8, &out) == 1, "2^61 x 8 wraps");
    CHECK(mct_bytes_overflow(1000, 1000, 8, &out) == 0 && out == 8000000, "1000 x 1000 x 8");
    CHECK(mct_bytes_overflow(SIZE_MAX / 8 + 1, 1, 8, &out) == 1, "bytes wrap, count does not");
    size_t sh[3] = {(size_t)1 << 22, (size_t)1 << 22, (size_t)1 << 18}; /* 2^62 elements */
    EXPECT(mct_shape_size(sh, 3, &out), MCT_ERR_OVERFLOW);              /* 2^65 bytes */
    sh[2] = (size_t)1 << 17; /* 2^61 elements: 2^64 bytes, one past */
    EXPECT(mct_shape_size(sh, 3, &out), MCT_ERR_OVERFLOW);
    sh[2] = ((size_t)1 << 16) - 1;
    EXPECT(mct_shape_size(sh, 3, &out), MCT_OK);
    CHECK(out == ((size_t)1 << 44) * (((size_t)1 << 16) - 1), "size %zu", out);
}

static void calls(mct_context *ctx) {
    double x[8] = {1, 2, 3, 4, 5, 6, 7, 8}, y[64], u[8] = {1};
    const double *us[1] = {u};
    /* a factor rows x I_mode that wraps although the result would fit: (2^20, 1, 1) x rows 2^45 */
    const size_t tall[3] = {(size_t)1 << 20, 1, 1};
    size_t mode = 0, rows = (size_t)1 << 45;
    EXPECT(mct_multi_mode_dot(ctx, x, tall, 3, &mode, 1, us, &rows, 0, y, NULL), MCT_ERR_OVERFLOW);
    CHECK(strstr(mct_context_last_error(ctx), "factor 0") != NULL, "names the factor: %s",
          mct_context_last_error(ctx));
    /* fold's shape: its product wraps to a small number (2^63 * 2 = 0, 2^62 * 4 = 0) */
    const size_t wrap0[2] = {(size_t)1 << 63, 2}, wrap1[3] = {2, (size_t)1 << 62, 4};
    EXPECT(mct_fold(ctx, x, wrap0, 2, 0, MCT_UNFOLD_NUMPY, y), MCT_ERR_OVERFLOW);
    EXPECT(mct_fold(ctx, x, wrap1, 3, 1, MCT_UNFOLD_NUMPY, y), MCT_ERR_OVERFLOW);
    EXPECT(mct_unfold(ctx, x, wrap1, 3, 1, MCT_UNFOLD_CYCLIC, y), MCT_ERR_OVERFLOW);
    /* Gram and fibre Gram outputs that wrap */
    const size_t wide[2] = {(size_t)1 << 33, 1};
    EXPECT(mct_unfolding_gram(ctx, x, wide, 2, 0, y), MCT_ERR_OVERFLOW);
    EXPECT(mct_fibre_gram(ctx, x, wide, 2, 1, y), MCT_ERR_OVERFLOW);
    /* databases and queries */
    mct_recognizer *r = NULL;
    EXPECT(mct_recognizer_create(ctx, x, (size_t)1 << 32, (size_t)1 << 32, 2, NULL, &r),
           MCT_ERR_OVERFLOW);
    CHECK(r == NULL, "no recognizer");
    mct_multilinear *ml = NULL;
    EXPECT(mct_multilinear_create(ctx, x, SIZE_MAX, 2, 2, NULL, &ml), MCT_ERR_OVERFLOW);
    EXPECT(mct_check_queries(ctx, x, SIZE_MAX / 4, 8, NULL, "test"), MCT_ERR_OVERFLOW);
}

/* In a child with `extra` bytes of address space beside what it maps now: the OpenBLAS
 * work-buffer check must refuse (NOMEM) without hanging; exit 0 when it behaved. */
static int child_under_limit(size_t extra) {
    FILE *f = fopen("/proc/self/statm", "r");
    unsigned long pages = 0;
    if (!f || fscanf(f, "%lu", &pages) != 1) return 10;
    fclose(f);
    struct rlimit rl, was;
    if (getrlimit(RLIMIT_AS, &was) != 0) return 11;
    rl.rlim_max = was.rlim_max; /* the soft limit only, so that it can be lifted again */
    rl.rlim_cur = (rlim_t)pages * (rlim_t)sysconf(_SC_PAGESIZE) + extra;
    if (setrlimit(RLIMIT_AS, &rl) != 0) return 11;
    alarm(60); /* a hang ends as SIGALRM: the parent reports it */
    mct_blas_region r = mct_blas_enter(4);
    if (r.granted != 0) return 12; /* there is no room for even one buffer */
    mct_blas_leave(r);
    double a[16] = {4, 1, 0, 0, 1, 3, 0, 0, 0, 0, 2, 0, 0, 0, 0, 1}, uu[16], s[4];
    if (mct_svd(NULL, a, 4, 4, uu, s, NULL) != MCT_ERR_NOMEM) return 13;
    if (mct_syev_desc(NULL, a, 4, s) != MCT_ERR_NOMEM) return 14;
    /* the limit lifted for one buffer and no thread: inside that region, a loop of 4 gets the
     * caller only (its 3 new threads and their buffers are checked, not assumed) */
    rl.rlim_cur =
        (rlim_t)pages * (rlim_t)sysconf(_SC_PAGESIZE) + MCT_BLAS_BUFFER_BYTES + ((size_t)16 << 20);
    if (setrlimit(RLIMIT_AS, &rl) != 0) return 18;
    r = mct_blas_enter(1);
    mct_blas_region loop = mct_blas_enter(4);
    int nested_ok = r.granted == 1 && loop.granted == 1 && loop.counted == 0;
    mct_blas_leave(loop);
    mct_blas_leave(r);
    if (!nested_ok) return 19;
    /* the limit lifted: granted, and the SVD runs */
    if (setrlimit(RLIMIT_AS, &was) != 0) return 17;
    r = mct_blas_enter(2);
    if (r.granted != 2) return 15;
    mct_blas_leave(r);
    return mct_svd(NULL, a, 4, 4, uu, s, NULL) == MCT_OK ? 0 : 16;
}

static void headroom(void) {
    pid_t pid = fork();
    if (pid == 0) _exit(child_under_limit((size_t)32 << 20)); /* 32 MiB: under one buffer */
    int status = 0;
    CHECK(pid > 0 && waitpid(pid, &status, 0) == pid, "fork/wait");
    CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 0, "child: %s %d",
          WIFEXITED(status) ? "exit" : "signal",
          WIFEXITED(status) ? WEXITSTATUS(status) : WTERMSIG(status));
    /* unlimited: regions nest and pair up; a thread inside one counts as one of an inner
     * region's threads, whose others are counted (a loop started from inside a region) */
    mct_blas_region outer = mct_blas_enter(2), inner = mct_blas_enter(3), one = mct_blas_enter(1);
    CHECK(outer.granted == 2 && inner.granted == 3 && inner.counted == 2 && one.granted == 1 &&
              one.counted == 0,
          "nested: %u %u %u, %u %u", outer.granted, inner.granted, inner.counted, one.granted,
          one.counted);
    mct_blas_leave(one);
    mct_blas_leave(inner);
    mct_blas_leave(outer);
}

int main(void) {
    products();
    headroom(); /* before this process calls OpenBLAS: the child starts with no buffer */
    mct_context *ctx = NULL;
    char detail[512];
    mct_status st = mct_context_create(NULL, &ctx, detail, sizeof detail);
    CHECK(st == MCT_OK, "context: %s", detail);
    if (ctx) calls(ctx);
    mct_context_destroy(ctx);
    return test_report("test_sizes");
}
