/* testutil.h - tiny test harness shared by the C tests (header-only). */
#ifndef MCT_TESTUTIL_H
#define MCT_TESTUTIL_H

#include "mocaptensor.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int g_failures = 0, g_checks = 0;

#define CHECK(cond, ...)                                                                           \
    do {                                                                                           \
        g_checks++;                                                                                \
        if (!(cond)) {                                                                             \
            g_failures++;                                                                          \
            fprintf(stderr, "%s:%d: CHECK(%s) failed: ", __FILE__, __LINE__, #cond);               \
            fprintf(stderr, __VA_ARGS__);                                                          \
            fprintf(stderr, "\n");                                                                 \
        }                                                                                          \
    } while (0)

#define CHECK_OK(ctx, call)                                                                        \
    do {                                                                                           \
        mct_status s_ = (call);                                                                    \
        CHECK(s_ == MCT_OK, "%s -> %s: %s", #call, mct_status_string(s_),                          \
              mct_context_last_error(ctx));                                                        \
    } while (0)

/* call returns the status want; the message names the call and the context's detail (a
 * variable `ctx` must be in scope) */
#define EXPECT(call, want)                                                                         \
    do {                                                                                           \
        mct_status s_ = (call);                                                                    \
        CHECK(s_ == (want), "%s -> %s, want %s (%s)", #call, mct_status_string(s_),                \
              mct_status_string(want), mct_context_last_error(ctx));                               \
    } while (0)

static int test_report(const char *name) {
    printf("%s: %d checks, %d passed, %d failed\n", name, g_checks, g_checks - g_failures,
           g_failures);
    return g_failures ? 1 : 0;
}

/* xorshift64*: seeded, portable */
static uint64_t g_rng = 0x9E3779B97F4A7C15ull;
static void rng_seed(uint64_t s) { g_rng = s ? s : 1; }
static double rng_uniform(void) { /* in [-1, 1) */
    g_rng ^= g_rng >> 12;
    g_rng ^= g_rng << 25;
    g_rng ^= g_rng >> 27;
    uint64_t v = g_rng * 0x2545F4914F6CDD1Dull;
    return (double)(v >> 11) * (2.0 / 9007199254740992.0) - 1.0;
}
static double *rand_array(size_t n) {
    double *a = malloc((n ? n : 1) * sizeof(double));
    for (size_t k = 0; k < n; k++) a[k] = rng_uniform();
    return a;
}

/* max |a - b| / max(max |b|, tiny) */
static double rel_err(const double *a, const double *b, size_t n) {
    double num = 0, den = 0;
    for (size_t k = 0; k < n; k++) {
        double d = fabs(a[k] - b[k]);
        if (d > num || d != d) num = d != d ? INFINITY : d;
        if (fabs(b[k]) > den) den = fabs(b[k]);
    }
    return den > 0 ? num / den : num;
}

static mct_context *test_context(void) {
    mct_context *ctx = NULL;
    char detail[2048];
    mct_status s = mct_context_create(NULL, &ctx, detail, sizeof detail);
    if (s != MCT_OK) {
        fprintf(stderr, "cannot create a context: %s: %s\n", mct_status_string(s), detail);
        exit(1);
    }
    return ctx;
}

static double dot(const double *a, const double *b, size_t n) {
    double s = 0;
    for (size_t k = 0; k < n; k++) s += a[k] * b[k];
    return s;
}

static size_t prod(const size_t *s, size_t n) {
    size_t p = 1;
    for (size_t k = 0; k < n; k++) p *= s[k];
    return p;
}

#endif
