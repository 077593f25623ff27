/* headroom.c - room in the address space for OpenBLAS's work buffers, checked before the
 * library calls OpenBLAS, so that a shortage is MCT_ERR_NOMEM and not a hang.
 *
 * Why: OpenBLAS (0.3.x, driver/others/memory.c) gives every thread inside a BLAS or LAPACK call
 * a work buffer of BUFFER_SIZE (128 MiB on x86-64 builds) from a process-wide pool. The pool only
 * grows: a buffer, once made, is reused by whichever thread calls next, so it holds as many
 * buffers as there were callers at once. When it needs a new one and both mmap and malloc fail
 * (an address-space limit, `prlimit --as`, or strict overcommit), blas_memory_alloc does not
 * fail: it retries with the next base address for ever (do { ... } while (map_address == -1)).
 * Under `prlimit --as=700000000` a recognition hung there (issue 14).
 *
 * What: the library counts the buffers the pool must already hold (the most threads that have
 * called OpenBLAS from here at once). Before calling OpenBLAS from `threads` threads, when that is
 * more than the count, it maps (and at once unmaps) the missing buffers, each with a thread stack
 * beside it, exactly as OpenBLAS would (private, anonymous, read-write: the same address-space
 * and commit charge). If that fails the caller gets MCT_ERR_NOMEM (one thread) or runs its loop on
 * fewer threads (parallel.c: the work is shared by a counter, so the result is the same). Pages
 * are never touched, so the check costs two system calls, once per new high-water mark; then the
 * calling thread makes OpenBLAS take its buffer at once (a tiny gemv), before anything else can
 * use the room. mct_context_create does this first of all, so that the pool has a buffer before
 * the caller's arrays fill the address space (OpenBLAS calls outside a region then reuse it).
 * Conservative: buffers that the application's own OpenBLAS calls made are not counted, so the
 * check may ask for room that is not needed, never the other way round.
 */
#define _DEFAULT_SOURCE /* MAP_ANONYMOUS */
#include "internal.h"

#include <cblas.h>
#include <pthread.h>
#include <stdlib.h>
#include <sys/mman.h>

static pthread_mutex_t room_lock = PTHREAD_MUTEX_INITIALIZER;
static unsigned buffers_known;   /* the most threads inside OpenBLAS at once so far (room_lock) */
static unsigned threads_busy;    /* threads inside a counted region now (room_lock) */
static _Thread_local int inside; /* this thread is counted already (a region or a loop worker) */

/* 1 when `buffers` more buffers and the stacks and arenas of `threads` new threads can be
 * mapped now. */
static int can_map(unsigned buffers, unsigned threads) {
    size_t a, b, bytes;
    if (mct_mul_overflows(buffers, MCT_BLAS_BUFFER_BYTES, &a) ||
        mct_mul_overflows(threads, MCT_THREAD_STACK_BYTES, &b) || a > SIZE_MAX - b)
        return 0;
    bytes = a + b;
    void *p = mmap(NULL, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) return 0;
    munmap(p, bytes);
    return 1;
}

/* Make OpenBLAS take a buffer now, on this thread, while the room is there: a product of a
 * 1 x 4096 row with a vector is past OpenBLAS's on-stack limit, so gemv takes its buffer
 * (a no-op when the pool has a free one already). */
static void take_buffer_now(void) {
    enum { LEN = 4096 };
    double *a = calloc(2 * LEN + 1, sizeof(double));
    if (!a) return;
    cblas_dgemv(CblasRowMajor, CblasNoTrans, 1, LEN, 1.0, a, LEN, a + LEN, 1, 0.0, a + 2 * LEN, 1);
    free(a);
}

mct_blas_region mct_blas_enter(unsigned threads) {
    mct_blas_region r = {threads, 0, 0};
    /* a thread inside a region is counted by it: a region of its own adds only the other
     * threads (a loop started from inside, e.g. the HOSVD's striped passes) */
    unsigned self = inside ? 1 : 0;
    if (threads <= self) return r;
    pthread_mutex_lock(&room_lock);
    int grows = threads_busy + threads - self > buffers_known;
    /* the caller is one of the threads: only the others are new (stack, arena) */
    while (r.granted > self && threads_busy + r.granted - self > buffers_known &&
           !can_map(threads_busy + r.granted - self - buffers_known, r.granted - 1))
        r.granted--;
    if (grows && r.granted > 0 && !self) take_buffer_now(); /* this thread's exists now */
    r.counted = r.granted - self;
    threads_busy += r.counted;
    if (threads_busy > buffers_known) buffers_known = threads_busy;
    pthread_mutex_unlock(&room_lock);
    r.owns = !self && r.counted > 0;
    if (r.owns) inside = 1;
    return r;
}

void mct_blas_leave(mct_blas_region r) {
    if (!r.counted) return;
    pthread_mutex_lock(&room_lock);
    threads_busy -= r.counted;
    pthread_mutex_unlock(&room_lock);
    if (r.owns) inside = 0;
}

void mct_blas_worker(int on) { inside = on; }

mct_status mct_blas_nomem(mct_context *ctx, const char *fn) {
    return mct_fail(ctx, MCT_ERR_NOMEM,
                    "%s: no room in the address space for OpenBLAS's %zu MiB work buffer "
                    "(OpenBLAS would wait for it for ever): raise the limit (ulimit -v) or "
                    "free memory",
                    fn, (size_t)(MCT_BLAS_BUFFER_BYTES >> 20));
}
