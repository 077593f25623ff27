/* contract.cl - the blocked contractions behind mode products, Grams and fibre products.
 *
 * Two kernels serve every contraction of the library (CLBlast keeps one file
 * per family; here one family covers mode_product and gram because both are
 * the same two loop nests):
 *   contract_nn: Y[a, j, b] = sum_i U[j, i] X[a, i, b]          (mode-n product, B >= 2)
 *   contract_nt: C[r, c]    = sum_s sum_k P[s, r, k] Q[s, c, k]  (rows against rows:
 *                last-mode products, Gram matrices of unfoldings, fibre inner products)
 *
 * Written for the way PoCL makes CPU code: it vectorizes across work-items only
 * when the body is simple, and a work-item loop with indirect indexing stays
 * scalar. So each work-item computes a register block with explicit double8
 * vectors along the contiguous index (b for nn, k for nt): per step it loads
 * a few vectors and does TJ (nn) or TR*TC (nt) vector FMAs. Measured on
 * PoCL 3.1 / AVX-512 this is 5-20x faster than one output per work-item
 * (benchmarks/bench_kernels.c). Tile sizes are -D overridable, as in CLBlast.
 */
#ifndef NN_TJ
#define NN_TJ 4 /* rows of U per work-item  */
#endif
#ifndef NT_TR
#define NT_TR 4 /* rows of P per work-item  */
#endif
#ifndef NT_TC
#define NT_TC 4 /* rows of Q per work-item  */
#endif

/* Work-item (gid0, gid1, a) computes Y[a, j0 : j0+NN_TJ, b0 : b0+16] with
 * j0 = NN_TJ*gid0, b0 = 16*gid1; the last partial tile in b runs scalar. The
 * j-tiles are the fastest dimension and one work-group holds all of them: PoCL
 * runs a work-group's items in sequence on one thread, so the X panel
 * (I x 16) is read from memory once and from cache for every other j-tile.
 * (With j-tiles in separate work-groups, X was streamed J/NN_TJ times and the
 * 100 x 20 x 18000 mode-0 product ran 7x slower than OpenBLAS.) */
__kernel void contract_nn(__global const real *X, __global const real *U, __global real *Y, idx_t A,
                          idx_t I, idx_t B, idx_t J) {
    idx_t j0 = get_global_id(0) * NN_TJ, b0 = get_global_id(1) * 16, a = get_global_id(2);
    if (b0 >= B || j0 >= J || a >= A) return;
    __global const real *x = X + a * I * B;
    __global real *y = Y + a * J * B;
    idx_t jr[NN_TJ];
    for (int t = 0; t < NN_TJ; t++) jr[t] = min(j0 + (idx_t)t, J - 1); /* clamp: no branch inside */
    if (b0 + 16 <= B) {
        real8 acc0[NN_TJ], acc1[NN_TJ];
        for (int t = 0; t < NN_TJ; t++) acc0[t] = acc1[t] = (real8)(0.0);
        for (idx_t i = 0; i < I; i++) {
            real8 x0 = vload8(0, x + i * B + b0);
            real8 x1 = vload8(0, x + i * B + b0 + 8);
            for (int t = 0; t < NN_TJ; t++) {
                real u = U[jr[t] * I + i];
                acc0[t] = fma((real8)(u), x0, acc0[t]);
                acc1[t] = fma((real8)(u), x1, acc1[t]);
            }
        }
        for (int t = 0; t < NN_TJ; t++)
            if (j0 + t < J) {
                vstore8(acc0[t], 0, y + (j0 + t) * B + b0);
                vstore8(acc1[t], 0, y + (j0 + t) * B + b0 + 8);
            }
    } else {
        for (int t = 0; t < NN_TJ; t++) {
            if (j0 + t >= J) break;
            for (idx_t b = b0; b < B; b++) {
                real s = 0.0;
                for (idx_t i = 0; i < I; i++) s = fma(U[(j0 + t) * I + i], x[i * B + b], s);
                y[(j0 + t) * B + b] = s;
            }
        }
    }
}

/* Work-item (gid0, gid1, z) computes C_z[r0 : r0+NT_TR, c0 : c0+NT_TC] of batch
 * item z (P, Q and Out advanced by bp, bq, bo per item: the recognizer's batched
 * candidate products). With sym, P == Q and only tiles with c0 >= r0 work; they
 * write both halves. */
__kernel void contract_nt(__global const real *P, idx_t R, idx_t sp, __global const real *Q,
                          idx_t C, idx_t sq, idx_t L, idx_t S, int sym, __global real *Out,
                          idx_t ldc, idx_t bp, idx_t bq, idx_t bo) {
    idx_t c0 = get_global_id(0) * NT_TC, r0 = get_global_id(1) * NT_TR, z = get_global_id(2);
    if (r0 >= R || c0 >= C) return;
    P += z * bp;
    Q += z * bq;
    Out += z * bo;
    if (sym && c0 + NT_TC <= r0) return;
    idx_t rr[NT_TR], cc[NT_TC];
    for (int t = 0; t < NT_TR; t++) rr[t] = min(r0 + (idx_t)t, R - 1);
    for (int t = 0; t < NT_TC; t++) cc[t] = min(c0 + (idx_t)t, C - 1);
    real8 acc[NT_TR][NT_TC];
    real tail[NT_TR][NT_TC];
    for (int u = 0; u < NT_TR; u++)
        for (int v = 0; v < NT_TC; v++) {
            acc[u][v] = (real8)(0.0);
            tail[u][v] = 0.0;
        }
    idx_t L8 = L & ~(idx_t)7;
    for (idx_t s = 0; s < S; s++) {
        __global const real *p = P + s * sp;
        __global const real *q = Q + s * sq;
        for (idx_t k = 0; k < L8; k += 8) {
            real8 pv[NT_TR], qv[NT_TC];
            for (int u = 0; u < NT_TR; u++) pv[u] = vload8(0, p + rr[u] * L + k);
            for (int v = 0; v < NT_TC; v++) qv[v] = vload8(0, q + cc[v] * L + k);
            for (int u = 0; u < NT_TR; u++)
                for (int v = 0; v < NT_TC; v++) acc[u][v] = fma(pv[u], qv[v], acc[u][v]);
        }
        for (idx_t k = L8; k < L; k++)
            for (int u = 0; u < NT_TR; u++)
                for (int v = 0; v < NT_TC; v++)
                    tail[u][v] = fma(p[rr[u] * L + k], q[cc[v] * L + k], tail[u][v]);
    }
    for (int u = 0; u < NT_TR; u++)
        for (int v = 0; v < NT_TC; v++) {
            idx_t r = r0 + u, c = c0 + v;
            if (r >= R || c >= C) continue;
            real8 a = acc[u][v];
            real s = ((a.s0 + a.s1) + (a.s2 + a.s3)) + ((a.s4 + a.s5) + (a.s6 + a.s7)) + tail[u][v];
            if (!sym) {
                Out[r * ldc + c] = s;
            } else if (c >= r) {
                Out[r * ldc + c] = s;
                Out[c * ldc + r] = s;
            }
        }
}
