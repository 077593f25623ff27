/* unfold.cl - unfoldings and folds as one permutation kernel.
 *
 * A C-order tensor viewed around mode n is X[a, i, b] with A = prod(shape[:n]),
 * I = shape[n], B = prod(shape[n+1:]). Every layout we need is a map of (a, i, b):
 *   layout 0 (NumPy/TensorLy):  M[i, a*B + b]        np.moveaxis(x, n, 0).reshape(I, -1)
 *   layout 1 (cyclic, De Lathauwer / the paper's Fig. 1): M[i, b*A + a]
 *   layout 2 (fibres):          F[a*B + b, i]        each mode-n fibre contiguous
 * inverse = 0 reads X and writes the layout (unfold); inverse = 1 reads the
 * layout and writes X (fold). One launch per operation over a 1-D range of A*I*B
 * with a fixed work-group size: PoCL compiles one variant per local size, and a
 * fixed one keeps that to one compilation per kernel.
 */
__kernel void unfold_permute(__global const real *src, __global real *dst, idx_t A, idx_t I,
                             idx_t B, int layout, int inverse) {
    idx_t x = get_global_id(0);
    if (x >= A * I * B) return;
    idx_t b = x % B, i = (x / B) % I, a = x / (I * B), m;
    if (layout == 0)
        m = i * (A * B) + a * B + b;
    else if (layout == 1)
        m = i * (A * B) + b * A + a;
    else
        m = (a * B + b) * I + i;
    if (inverse)
        dst[x] = src[m];
    else
        dst[m] = src[x];
}
