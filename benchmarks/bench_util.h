/* bench_util.h - what the C benchmarks share (header-only): a monotonic clock, a seeded
 * xorshift generator, the command line's one number, and a context on the default device. */
#ifndef MCT_BENCH_UTIL_H
#define MCT_BENCH_UTIL_H

#include "mocaptensor.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* xorshift64 (13, 7, 17): the next value of *s, uniform in [-0.5, 0.5) */
static double xorshift(uint64_t *s) {
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return (double)(*s >> 11) / 9007199254740992.0 - 0.5;
}

/* arg as a whole number in lo..hi into *out; 0 when it is not one */
static int parse_count(const char *arg, long lo, long hi, long *out) {
    char *end;
    long v = strtol(arg, &end, 10);
    if (*end || end == arg || v < lo || v > hi) return 0;
    *out = v;
    return 1;
}

/* A context on the default device (MCT_DEVICE), or exit(1) with the reason. */
static mct_context *bench_context(void) {
    mct_context *ctx = NULL;
    char detail[1024];
    if (mct_context_create(NULL, &ctx, detail, sizeof detail) != MCT_OK) {
        fprintf(stderr, "no context: %s\n", detail);
        exit(1);
    }
    return ctx;
}

#endif
