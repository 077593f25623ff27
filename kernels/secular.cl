/* secular.cl - the roots of many independent secular equations, one work-item per root (or
 * eight, in double8 lanes), and the vectors from the roots.
 *
 * Problem p (already deflated and normalized on the host, as lib/secular.c does: k_p values
 * dl ascending, weights w2 = w_i^2 with |w| = 1, and rs = rho |z|^2) has the k_p roots s_j of
 *     f(s) = 1/rs + sum_i w2_i / (dl_i^2 - s^2) = 0,
 * s_j in (dl_j, dl_{j+1}) for j < k_p - 1 and s_{k-1} > dl_{k-1}. Work-item (p, j) solves
 * root j exactly as secular.c's interior_roots solves its lane j (the same origin shift, first
 * guess, Li's middle-way step inside a shrinking bracket, stopping rule and 60-step cap; the
 * same operations in the same order, no contraction into fma), and the largest root by
 * secular.c's largest_root (the monotone Newton iteration on psi(x) = 1 / sum_i w2_i / (a_i + x),
 * x = s^2 - dl_{k-1}^2). Outputs, per root: lam = s_j (-1 where 60 steps did not converge),
 * org = the origin d_o and t = s_j - d_o computed without cancellation, from which
 * d_i - s_j = (d_i - d_o) - t and d_i + s_j = (d_i + d_o) + t keep full relative accuracy.
 * Two more kernels make the vectors from the roots (secular.c's secular_vectors). Each
 * kernel has an 8-wide twin with the same operations per lane (the same bits): PoCL does not
 * vectorize the one-root work-items (their loops are data-dependent reductions), so on a CPU
 * the twins are 2.6-2.9x faster (bench_secular); a GPU runs the one-root kernels as they are.
 *
 * Layout: every per-problem array has stride ld (ld >= 8 ceil(n / 8) + 8) except the vectors
 * (P x n rows of stride ldv = 8 ceil(n / 8)); 1-D ranges over P n work-items (one per root,
 * entry or vector) or, for the 8-wide roots and zh, P ceil(n / 8).
 */
#pragma OPENCL FP_CONTRACT OFF

#define SEC_EPS 2.220446049250313e-16

/* The largest root (secular.c's largest_root): Newton on psi from x0 = rs w2_{k-1}, where
 * psi(x0) <= rs, climbs to the root monotonically (psi is increasing and concave). Into
 * entry k - 1 of lam, org and tt. */
static void largest_root(__global const real *d, __global const real *w, int k, real r,
                         __global real *lam, __global real *org, __global real *tt) {
    real dm = d[k - 1], xx = r * w[k - 1];
    for (int it = 0; it < 100; it++) {
        real ph = 0, dph = 0;
        for (int i = 0; i < k; i++) {
            real r1 = 1.0 / ((dm - d[i]) * (dm + d[i]) + xx), t = w[i] * r1;
            ph += t;
            dph += t * r1;
        }
        real step = (r - 1.0 / ph) * ph * ph / dph;
        if (!(step > 0)) break;
        xx += step;
        if (step <= 2.0 * SEC_EPS * xx) break;
    }
    real s = sqrt(dm * dm + xx);
    lam[k - 1] = s;
    org[k - 1] = dm;
    tt[k - 1] = xx / (dm + s);
}

/* One root per work-item: gid = p n + j. */
__kernel void secular_roots(__global const real *dl, __global const real *w2,
                            __global const real *rs, __global const int *kk, __global real *lam,
                            __global real *org, __global real *tt, idx_t n, idx_t ld, idx_t P) {
    idx_t gid = get_global_id(0);
    if (gid >= P * n) return;
    idx_t p = gid / n, j = gid % n;
    int k = kk[p];
    if ((idx_t)k < 2 || j >= (idx_t)k) return;
    __global const real *d = dl + p * ld, *w = w2 + p * ld;
    const real r = rs[p], rinv = 1.0 / r;
    if (j == (idx_t)k - 1) {
        largest_root(d, w, k, r, lam + p * ld, org + p * ld, tt + p * ld);
        return;
    }
    /* the midpoint from origin j, and f there */
    const real dj = d[j], dj1 = d[j + 1];
    real xm = 0.5 * (dj1 - dj) * (dj1 + dj), ft = rinv;
    for (int i = 0; i < k; i++) ft += w[i] / ((d[i] - dj) * (d[i] + dj) - xm);
    /* origin, bracket and the frozen two-pole model's root */
    real gap2 = 2.0 * xm, wj = w[j], wj1 = w[j + 1];
    int at_j = ft >= 0; /* the root is nearer d_j */
    real c = ft + wj / xm - wj1 / (gap2 - xm);
    real o = at_j ? dj : dj1, aj = at_j ? 0.0 : -gap2, aj1 = at_j ? gap2 : 0.0;
    real lo = at_j ? 0.0 : xm - gap2, hi = at_j ? xm : 0.0;
    real a = c * (aj + aj1) + wj + wj1, b = wj * aj1 + wj1 * aj;
    real disc = a * a - 4.0 * b * c;
    disc = disc > 0 ? disc : 0.0;
    real q = 0.5 * (a + copysign(sqrt(disc), a));
    real r1 = q / c, r2 = b / q, mid = 0.5 * (lo + hi);
    real x = (r1 > lo && r1 < hi) ? r1 : ((r2 > lo && r2 < hi) ? r2 : mid);
    int done = 0;
    for (int it = 0; it < 60; it++) {
        real fs = 0, fd = 0, fb = 0, err = 0;
        for (int i = 0; i < k; i++) {
            real ri = 1.0 / ((d[i] - o) * (d[i] + o) - x), ti = w[i] * ri, tr = ti * ri;
            fs += ti;
            err += fabs(ti);
            fd += tr;
            fb += ri < 0 ? tr : 0.0;
        }
        real f = rinv + fs, dq = fd - fb;
        real bound = 8.0 * err + rinv + fabs(x) * fd;
        if (fabs(f) <= SEC_EPS * bound || f == 0) {
            done = 1;
            break;
        }
        lo = f < 0 ? x : lo;
        hi = f > 0 ? x : hi;
        /* middle way: c + Dj^2 fb / (Dj - e) + Dj1^2 (fd - fb) / (Dj1 - e) = 0 */
        real ej = aj - x, ej1 = aj1 - x;
        real cc = f - ej * fb - ej1 * dq;
        real aa = f * (ej + ej1) - ej * ej1 * fd, bb = f * ej * ej1;
        real dsc = aa * aa - 4.0 * bb * cc;
        dsc = dsc > 0 ? dsc : 0.0;
        real qq = 0.5 * (aa + copysign(sqrt(dsc), aa));
        real x1 = x + qq / cc, x2 = x + bb / qq, md = 0.5 * (lo + hi);
        real xn = (x1 > lo && x1 < hi) ? x1 : ((x2 > lo && x2 < hi) ? x2 : md);
        if (xn == x) { /* a step that no longer moves x ends the root too */
            done = 1;
            break;
        }
        x = xn;
    }
    real t = x / (o + sqrt(o * o + x));
    lam[p * ld + j] = done ? o + t : -1.0;
    org[p * ld + j] = o;
    tt[p * ld + j] = t;
}

/* Eight roots per work-item, j = 8 g + lane, in double8 lanes: the same operations as
 * secular_roots on each lane (every comparison a lane mask, every branch a select), the
 * lanes of one problem sharing each term's d_i and w2_i; a lane stops (x frozen) where
 * secular_roots would break, the work-item when all its lanes have. This is the C loop's
 * vectorization (secular.c: lanes across one problem's roots), written out because PoCL does
 * not vectorize the data-dependent loops of secular_roots across work-items. The largest root
 * runs scalar in the work-item whose lanes hold it. gid = p G + g, G = ceil(n / 8); the
 * arrays' stride ld >= 8 G + 1 (the loads of d_{j+1} run one past). */
__kernel void secular_roots8(__global const real *dl, __global const real *w2,
                             __global const real *rs, __global const int *kk, __global real *lam,
                             __global real *org, __global real *tt, idx_t G, idx_t ld, idx_t P) {
    idx_t gid = get_global_id(0);
    if (gid >= P * G) return;
    idx_t p = gid / G;
    int k = kk[p], j0 = (int)(gid % G) * 8;
    if (k < 2 || j0 >= k) return;
    __global const real *d = dl + p * ld, *w = w2 + p * ld;
    const real r = rs[p], rinv = 1.0 / r;
    const long8 lane = (long8)(0, 1, 2, 3, 4, 5, 6, 7);
    const long8 live = (long8)(j0) + lane < (long8)(k - 1); /* the interior roots */
    if (any(live)) {
        const real8 dj = vload8(0, d + j0), dj1 = vload8(0, d + j0 + 1);
        real8 xm = 0.5 * (dj1 - dj) * (dj1 + dj), ft = (real8)(rinv);
        for (int i = 0; i < k; i++) ft += w[i] / ((d[i] - dj) * (d[i] + dj) - xm);
        real8 gap2 = 2.0 * xm, wj = vload8(0, w + j0), wj1 = vload8(0, w + j0 + 1);
        long8 at_j = ft >= 0.0;
        real8 c = ft + wj / xm - wj1 / (gap2 - xm);
        real8 o = select(dj1, dj, at_j), aj = select(-gap2, (real8)(0.0), at_j);
        real8 aj1 = select((real8)(0.0), gap2, at_j);
        real8 lo = select(xm - gap2, (real8)(0.0), at_j), hi = select((real8)(0.0), xm, at_j);
        real8 a = c * (aj + aj1) + wj + wj1, b = wj * aj1 + wj1 * aj;
        real8 disc = a * a - 4.0 * b * c;
        disc = select((real8)(0.0), disc, disc > 0.0);
        real8 q = 0.5 * (a + copysign(sqrt(disc), a));
        real8 r1 = q / c, r2 = b / q, mid = 0.5 * (lo + hi);
        real8 x = select(select(mid, r2, r2 > lo && r2 < hi), r1, r1 > lo && r1 < hi);
        long8 done = !live;
        for (int it = 0; it < 60; it++) {
            real8 fs = 0.0, fd = 0.0, fb = 0.0, err = 0.0;
            for (int i = 0; i < k; i++) {
                real8 ri = 1.0 / ((d[i] - o) * (d[i] + o) - x), ti = w[i] * ri, tr = ti * ri;
                fs += ti;
                err += fabs(ti);
                fd += tr;
                fb += select((real8)(0.0), tr, ri < 0.0);
            }
            real8 f = rinv + fs, dq = fd - fb;
            real8 bound = 8.0 * err + rinv + fabs(x) * fd;
            long8 conv = done | (fabs(f) <= SEC_EPS * bound) | (f == 0.0);
            lo = select(lo, x, f < 0.0);
            hi = select(hi, x, f > 0.0);
            real8 ej = aj - x, ej1 = aj1 - x;
            real8 cc = f - ej * fb - ej1 * dq;
            real8 aa = f * (ej + ej1) - ej * ej1 * fd, bb = f * ej * ej1;
            real8 dsc = aa * aa - 4.0 * bb * cc;
            dsc = select((real8)(0.0), dsc, dsc > 0.0);
            real8 qq = 0.5 * (aa + copysign(sqrt(dsc), aa));
            real8 x1 = x + qq / cc, x2 = x + bb / qq, md = 0.5 * (lo + hi);
            real8 xn = select(select(md, x2, x2 > lo && x2 < hi), x1, x1 > lo && x1 < hi);
            conv |= xn == x;
            x = select(xn, x, conv);
            done = conv;
            if (all(done)) break;
        }
        real8 t = x / (o + sqrt(o * o + x));
        /* lanes past k - 1 write padding that nothing reads; lane k - 1 is rewritten below */
        vstore8(select((real8)(-1.0), o + t, done & live), 0, lam + p * ld + j0);
        vstore8(o, 0, org + p * ld + j0);
        vstore8(t, 0, tt + p * ld + j0);
    }
    if (k - 1 < j0 + 8) largest_root(d, w, k, r, lam + p * ld, org + p * ld, tt + p * ld);
}

/* The vectors from the roots (secular.c's secular_vectors, after Gu and Eisenstat): work-item
 * (p, i) first makes zh_i = sign(w_i) sqrt|prod_j (d_i - s_j)(d_i + s_j) / prod_{j != i}
 * (d_i - d_j)(d_i + d_j)| (in the same order of factors as secular.c), then work-item (p, j)
 * (the second kernel) the unit vector v_j(i) = zh_i / ((d_i - s_j)(d_i + s_j)) into row j of
 * vx (P x n x ldv), and -1/|v_j unnormalized| into last (the z-row entry, as secular.c's). */
__kernel void secular_zhat(__global const real *dl, __global const real *wv, __global const int *kk,
                           __global const real *org, __global const real *tt, __global real *zh,
                           idx_t n, idx_t ld, idx_t P) {
    idx_t gid = get_global_id(0);
    if (gid >= P * n) return;
    idx_t p = gid / n, i = gid % n;
    int k = kk[p];
    if ((idx_t)k < 2 || i >= (idx_t)k) return;
    __global const real *d = dl + p * ld, *o = org + p * ld, *t = tt + p * ld;
    real di = d[i], z = 1.0;
    for (int j = 0; j < k; j++) {
        real dlt = (di - o[j]) - t[j], pls = (di + o[j]) + t[j];
        real den = (di - d[j]) * (di + d[j]);
        z *= dlt * pls / ((idx_t)j == i ? 1.0 : den);
    }
    zh[p * ld + i] = copysign(sqrt(fabs(z)), wv[p * ld + i]);
}

__kernel void secular_vectors(__global const real *dl, __global const int *kk,
                              __global const real *org, __global const real *tt,
                              __global const real *zh, __global real *vx, __global real *last,
                              idx_t n, idx_t ld, idx_t ldv, idx_t P) {
    idx_t gid = get_global_id(0);
    if (gid >= P * n) return;
    idx_t p = gid / n, j = gid % n;
    int k = kk[p];
    if ((idx_t)k < 2 || j >= (idx_t)k) return;
    __global const real *d = dl + p * ld, *z = zh + p * ld;
    __global real *v = vx + (p * n + j) * ldv;
    real o = org[p * ld + j], t = tt[p * ld + j], nrm = 0;
    for (int i = 0; i < k; i++) {
        real vv = z[i] / (((d[i] - o) - t) * ((d[i] + o) + t));
        v[i] = vv;
        nrm += vv * vv;
    }
    nrm = 1.0 / sqrt(nrm);
    for (int i = 0; i < k; i++) v[i] *= nrm;
    last[p * ld + j] = -nrm;
}

/* secular_zhat for eight entries i = 8 g + lane per work-item (the same operations per lane;
 * gid = p G + g), and secular_vectors with the quotients of a row 8 at a time (its norm summed
 * in the scalar kernel's order, so both give the same bits). vx rows have stride ldv >= 8 G. */
__kernel void secular_zhat8(__global const real *dl, __global const real *wv,
                            __global const int *kk, __global const real *org,
                            __global const real *tt, __global real *zh, idx_t G, idx_t ld,
                            idx_t P) {
    idx_t gid = get_global_id(0);
    if (gid >= P * G) return;
    idx_t p = gid / G;
    int k = kk[p], i0 = (int)(gid % G) * 8;
    if (k < 2 || i0 >= k) return;
    __global const real *d = dl + p * ld, *o = org + p * ld, *t = tt + p * ld;
    const long8 lane = (long8)(i0) + (long8)(0, 1, 2, 3, 4, 5, 6, 7);
    real8 di = vload8(0, d + i0), z = 1.0;
    for (int j = 0; j < k; j++) {
        real8 dlt = (di - o[j]) - t[j], pls = (di + o[j]) + t[j];
        real8 den = (di - d[j]) * (di + d[j]);
        z *= dlt * pls / select(den, (real8)(1.0), lane == (long8)(j));
    }
    vstore8(copysign(sqrt(fabs(z)), vload8(0, wv + p * ld + i0)), 0, zh + p * ld + i0);
}

__kernel void secular_vectors8(__global const real *dl, __global const int *kk,
                               __global const real *org, __global const real *tt,
                               __global const real *zh, __global real *vx, __global real *last,
                               idx_t n, idx_t ld, idx_t ldv, idx_t P) {
    idx_t gid = get_global_id(0);
    if (gid >= P * n) return;
    idx_t p = gid / n, j = gid % n;
    int k = kk[p];
    if ((idx_t)k < 2 || j >= (idx_t)k) return;
    __global const real *d = dl + p * ld, *z = zh + p * ld;
    __global real *v = vx + (p * n + j) * ldv;
    real o = org[p * ld + j], t = tt[p * ld + j], nrm = 0;
    for (int i0 = 0; i0 < k; i0 += 8) {
        real8 di = vload8(0, d + i0);
        vstore8(vload8(0, z + i0) / (((di - o) - t) * ((di + o) + t)), 0, v + i0);
    }
    for (int i = 0; i < k; i++) nrm += v[i] * v[i];
    nrm = 1.0 / sqrt(nrm);
    for (int i0 = 0; i0 < k; i0 += 8) vstore8(vload8(0, v + i0) * nrm, 0, v + i0);
    last[p * ld + j] = -nrm;
}
