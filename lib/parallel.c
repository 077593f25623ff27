/* parallel.c - a blocking parallel loop for the recognizer's per-candidate work.
 *
 * Why not OpenMP: libgomp's workers spin at barriers and between parallel regions
 * (OMP_WAIT_POLICY is read once, from the environment, when libgomp loads, so a
 * library cannot choose). On a machine whose cores are shared with other
 * processes, a spinning worker keeps the master thread off a core: one query at
 * M=10, N=3 took 5 to 8 ms with 2 OpenMP threads against 1.3 ms with one (machine
 * A, docs/benchmarks.md). Threads here are created per loop (tens of microseconds,
 * small against a loop of candidates) and leave when the work runs out, so nothing
 * spins, and indices are handed out one chunk at a time from an atomic counter
 * (dynamic scheduling). MCT_NUM_THREADS caps the thread count; the default is the
 * number of online CPUs.
 *
 * OpenBLAS inside the loop: the workers call small LAPACK and BLAS routines. With
 * OpenBLAS's own thread pool left at its default (one thread per core), every such
 * call from a worker hands work to that pool as well: the cores are oversubscribed
 * and OpenBLAS's threads spin between calls. With OpenBLAS at its default, one
 * query at M=10, N=3, T=18000 took 2.6 ms against 0.9 ms with OPENBLAS_NUM_THREADS=1,
 * and a batch of 1000 ran at 134 against 1650 queries/s (machine A, 2026-12-15;
 * with the guard below, 0.9 ms and 1460 queries/s). So while a loop with more than
 * one worker runs, OpenBLAS is set to one thread and restored after it; a count of
 * the loops in flight makes this safe when several caller threads run loops at
 * once (the first sets, the last restores). Calls outside the loops (the pass over
 * D, a single large product) keep the caller's setting.
 */
#define _POSIX_C_SOURCE 200809L /* sysconf */
#include "internal.h"

#include <cblas.h> /* OpenBLAS's cblas.h: openblas_{get,set}_num_threads */
#include <pthread.h>
#include <stdlib.h>
#include <unistd.h>

unsigned mct_num_threads(size_t items) {
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    const char *env = getenv("MCT_NUM_THREADS");
    if (env && *env) {
        long e = strtol(env, NULL, 10);
        if (e >= 1) n = e;
    }
    if (n < 1) n = 1;
    if (n > MCT_MAX_THREADS) n = MCT_MAX_THREADS;
    if ((size_t)n > items) n = items ? (long)items : 1;
    return (unsigned)n;
}

typedef struct {
    void (*fn)(void *, unsigned);
    void *arg;
    unsigned tid;
} start_arg;

static void *start(void *p) {
    start_arg *s = p;
    mct_blas_worker(1); /* counted by the loop's region (headroom.c) */
    s->fn(s->arg, s->tid);
    return NULL;
}

static pthread_mutex_t blas_lock = PTHREAD_MUTEX_INITIALIZER;
static unsigned blas_loops; /* loops in flight, under blas_lock */
static int blas_saved = 1;  /* OpenBLAS's thread count before the first of them */

static void blas_single(int enter) {
    pthread_mutex_lock(&blas_lock);
    if (enter) {
        if (blas_loops++ == 0) {
            blas_saved = openblas_get_num_threads();
            if (blas_saved > 1) openblas_set_num_threads(1);
        }
    } else if (--blas_loops == 0 && blas_saved > 1) {
        openblas_set_num_threads(blas_saved);
    }
    pthread_mutex_unlock(&blas_lock);
}

void mct_parallel(unsigned nthreads, void (*fn)(void *arg, unsigned tid), void *arg) {
    if (nthreads > MCT_MAX_THREADS) nthreads = MCT_MAX_THREADS;
    if (nthreads > 1) blas_single(1);
    /* only as many threads as OpenBLAS's work buffers have room for (headroom.c); the ids
     * beyond run here, like those of threads that could not be created */
    mct_blas_region room = mct_blas_enter(nthreads);
    pthread_t th[MCT_MAX_THREADS];
    start_arg sa[MCT_MAX_THREADS];
    int made[MCT_MAX_THREADS] = {0};
    for (unsigned t = 1; t < nthreads; t++) {
        sa[t].fn = fn;
        sa[t].arg = arg;
        sa[t].tid = t;
        made[t] = t < room.granted && pthread_create(&th[t], NULL, start, &sa[t]) == 0;
    }
    fn(arg, 0);
    /* a thread that could not be created: its id runs here (the counter shares the work) */
    for (unsigned t = 1; t < nthreads; t++)
        if (!made[t]) fn(arg, t);
    for (unsigned t = 1; t < nthreads; t++)
        if (made[t]) pthread_join(th[t], NULL);
    mct_blas_leave(room);
    if (nthreads > 1) blas_single(0);
}
