/* small_gemm.c - C = A B (row-major, C overwritten) for the products of every candidate's
 * core (recognize_batch.c, host_core): at the paper's scale 30 x 31 times 31 x 30, 10 x 10
 * times 10 x 93 and ten of 3 x 3 times 3 x 31, sixty thousand of each in a batch of 2000
 * queries. At such sizes OpenBLAS's dgemm spends more on its call, its checks and its packing
 * than on the arithmetic (3 x 31 x 3: 0.13 us a call against 0.05 here, one core of machine A);
 * from m n k = MCT_SMALL_GEMM_MAX up, where its packed kernels win (60 x 60 x 61 and larger:
 * 1.3-2.2x faster than the kernel below, measured 2026-12-18), the product goes to dgemm.
 *
 * Where the CPU has AVX-512, a kernel holds a block of 4 rows x 16 columns of C in eight
 * registers while it runs down k (masked loads and stores at the right edge; the rows past the
 * bottom edge repeat the last row and are not stored). Elsewhere a loop over j that the
 * compiler vectorizes, in clones (MCT_CLONES). Every C[i, j] is summed in the order of k, one
 * product at a time: the AVX-512 kernel rounds each step once (FMA), the loop's clones twice
 * (the library is compiled as ISO C, where GCC does not contract a product and a sum into an
 * FMA), so results differ by CPU in the last bits, as dgemm's own kernels do. */
#include "recognize_internal.h"

#include <cblas.h>

/* m n k at and above which dgemm runs the product (30 x 30 x 31 = 27900 stays here) */
#define MCT_SMALL_GEMM_MAX 32768.0

#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#define MCT_GEMM_AVX512 1
#else
#define MCT_GEMM_AVX512 0
#endif

MCT_CLONES
static void gemm_loop(size_t m, size_t n, size_t k, const double *restrict a, size_t lda,
                      const double *restrict b, size_t ldb, double *restrict c, size_t ldc) {
    for (size_t i = 0; i < m; i++) {
        double *restrict ci = c + i * ldc;
        for (size_t j = 0; j < n; j++) ci[j] = 0.0;
        for (size_t p = 0; p < k; p++) {
            const double aip = a[i * lda + p], *restrict bp = b + p * ldb;
            for (size_t j = 0; j < n; j++) ci[j] += aip * bp[j];
        }
    }
}

#if MCT_GEMM_AVX512
__attribute__((target("avx512f"))) static void gemm_avx512(size_t m, size_t n, size_t k,
                                                           const double *a, size_t lda,
                                                           const double *b, size_t ldb, double *c,
                                                           size_t ldc) {
    for (size_t i0 = 0; i0 < m; i0 += 4) {
        /* rows i0 .. i0 + 3, those past the bottom edge computed from the last row */
        const double *a0 = a + i0 * lda;
        const double *a1 = a + (i0 + 1 < m ? i0 + 1 : m - 1) * lda;
        const double *a2 = a + (i0 + 2 < m ? i0 + 2 : m - 1) * lda;
        const double *a3 = a + (i0 + 3 < m ? i0 + 3 : m - 1) * lda;
        for (size_t j0 = 0; j0 < n; j0 += 16) {
            size_t w0 = n - j0 < 8 ? n - j0 : 8, w1 = n - j0 > 8 ? (n - j0 - 8 < 8 ? n - j0 - 8 : 8) : 0;
            __mmask8 m0 = (__mmask8)((1u << w0) - 1u), m1 = (__mmask8)((1u << w1) - 1u);
            __m512d c00 = _mm512_setzero_pd(), c01 = c00, c10 = c00, c11 = c00;
            __m512d c20 = c00, c21 = c00, c30 = c00, c31 = c00;
            for (size_t p = 0; p < k; p++) {
                const double *bp = b + p * ldb + j0;
                __m512d b0 = _mm512_maskz_loadu_pd(m0, bp), b1 = _mm512_maskz_loadu_pd(m1, bp + 8);
                __m512d x = _mm512_set1_pd(a0[p]);
                c00 = _mm512_fmadd_pd(x, b0, c00);
                c01 = _mm512_fmadd_pd(x, b1, c01);
                x = _mm512_set1_pd(a1[p]);
                c10 = _mm512_fmadd_pd(x, b0, c10);
                c11 = _mm512_fmadd_pd(x, b1, c11);
                x = _mm512_set1_pd(a2[p]);
                c20 = _mm512_fmadd_pd(x, b0, c20);
                c21 = _mm512_fmadd_pd(x, b1, c21);
                x = _mm512_set1_pd(a3[p]);
                c30 = _mm512_fmadd_pd(x, b0, c30);
                c31 = _mm512_fmadd_pd(x, b1, c31);
            }
            double *ci = c + i0 * ldc + j0;
            _mm512_mask_storeu_pd(ci, m0, c00);
            _mm512_mask_storeu_pd(ci + 8, m1, c01);
            if (i0 + 1 < m) {
                _mm512_mask_storeu_pd(ci + ldc, m0, c10);
                _mm512_mask_storeu_pd(ci + ldc + 8, m1, c11);
            }
            if (i0 + 2 < m) {
                _mm512_mask_storeu_pd(ci + 2 * ldc, m0, c20);
                _mm512_mask_storeu_pd(ci + 2 * ldc + 8, m1, c21);
            }
            if (i0 + 3 < m) {
                _mm512_mask_storeu_pd(ci + 3 * ldc, m0, c30);
                _mm512_mask_storeu_pd(ci + 3 * ldc + 8, m1, c31);
            }
        }
    }
}
#endif

void mct_small_gemm(size_t m, size_t n, size_t k, const double *a, size_t lda, const double *b,
                    size_t ldb, double *c, size_t ldc) {
    if ((double)m * (double)n * (double)k >= MCT_SMALL_GEMM_MAX) {
        cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)m, (int)n, (int)k, 1.0, a,
                    (int)lda, b, (int)ldb, 0.0, c, (int)ldc);
        return;
    }
#if MCT_GEMM_AVX512
    if (__builtin_cpu_supports("avx512f")) {
        gemm_avx512(m, n, k, a, lda, b, ldb, c, ldc);
        return;
    }
#endif
    gemm_loop(m, n, k, a, lda, b, ldb, c, ldc);
}
