/* candidates.cl - the M*N (times Q queries) candidate cores of the fast recognizer, batched.
 *
 * Problem p substitutes cell k = p % K (K = M*N, cell = i*N + j). In an
 * R-dimensional basis (R = r3 + 1) of the T-mode span the substituted tensor is
 * Y_p (M x N x R):
 *   Y_p[i, j, c] = B_p[cell, c]  (c < r3, cell != k),  0 (c = r3, cell != k),
 *   Y_p[i, j, :] = Yk[p, :]      (cell == k),
 * where B_p is one K x r3 matrix shared by every problem (bsel = 0: the svd path's
 * C0, the fibres in U3) or the k-th of K of them (bsel = 1: the fast path's C0 Q_k,
 * the fibres in the eigenbasis of cell k's downdated Gram). Its core is
 * Z_p = Y_p x1 U1t_p x2 U2t_p x3 Pt_p with the per-problem factors (sign-aligned
 * and transposed: U1t r1 x M, U2t r2 x N, Pt r3 x R) that the host computed.
 * Three batched products (the third is contract_nt) and one comparison, each a
 * single launch over every problem of the batch.
 */

/* T1[p, a, j, c] = sum_i U1t[p, a, i] Y_p[i, j, c]; range (R, r1*N, P) */
__kernel void candidates_mode1(__global const real *B, __global const real *Yk,
                               __global const real *U1t, __global real *T1, idx_t M, idx_t N,
                               idx_t r3, idx_t R, idx_t r1, idx_t K, idx_t P, int bsel) {
    idx_t c = get_global_id(0), aj = get_global_id(1), p = get_global_id(2);
    if (c >= R || aj >= r1 * N || p >= P) return;
    idx_t a = aj / N, j = aj % N, k = p % K;
    __global const real *u = U1t + (p * r1 + a) * M;
    __global const real *b = B + (bsel ? k * K * r3 : 0);
    real s = 0.0;
    for (idx_t i = 0; i < M; i++) {
        idx_t cell = i * N + j;
        real y = cell == k ? Yk[p * R + c] : (c < r3 ? b[cell * r3 + c] : 0.0);
        s = fma(u[i], y, s);
    }
    T1[((p * r1 + a) * N + j) * R + c] = s;
}

/* T2[p, a, b, c] = sum_j U2t[p, b, j] T1[p, a, j, c]; range (R, r1*r2, P) */
__kernel void candidates_mode2(__global const real *T1, __global const real *U2t, __global real *T2,
                               idx_t N, idx_t R, idx_t r1, idx_t r2, idx_t P) {
    idx_t c = get_global_id(0), ab = get_global_id(1), p = get_global_id(2);
    if (c >= R || ab >= r1 * r2 || p >= P) return;
    idx_t a = ab / r2, b = ab % r2;
    __global const real *u = U2t + (p * r2 + b) * N;
    __global const real *t = T1 + (p * r1 + a) * N * R + c;
    real s = 0.0;
    for (idx_t j = 0; j < N; j++) s = fma(u[j], t[j * R], s);
    T2[((p * r1 + a) * r2 + b) * R + c] = s;
}

/* Z[p] = T2[p] Pt[p]^T (r1 r2 x r3) runs as the batched contract_nt of contract.cl. */

/* E[p] = sum_e |Z0[e] - Z[p, e]| * inv[e]  (relative: inv = 1/|Z0| or 0 below the floor)
 *      = sqrt(sum_e (Z0[e] - Z[p, e])^2) * inv[0]  (frobenius: inv[0] = 1/||Z0||_F)
 * one work-item per problem, a fixed summation order. */
__kernel void candidates_compare(__global const real *Z0, __global const real *inv,
                                 __global const real *Z, __global real *E, idx_t L, int frobenius,
                                 idx_t P) {
    idx_t p = get_global_id(0);
    if (p >= P) return;
    __global const real *z = Z + p * L;
    real s = 0.0;
    if (frobenius) {
        for (idx_t e = 0; e < L; e++) {
            real d = Z0[e] - z[e];
            s = fma(d, d, s);
        }
        s = sqrt(s) * inv[0];
    } else {
        for (idx_t e = 0; e < L; e++) s = fma(fabs(Z0[e] - z[e]), inv[e], s);
    }
    E[p] = s;
}
