/* recognize_cauchy.c - the downdate route's mode-3 core product by a fast multipole method
 * (recognize_internal.h; issue 12, goal 4). A candidate's T-mode rotation X has the columns
 * v_c(i) = g_i h_c / ((d_i - s_c)(d_i + s_c)), the eigenvectors of the inverted downdate
 * diag(d)^2 + rho z z^T (secular.c): a Cauchy-like matrix with poles d_i (the same for every
 * candidate of a query) and targets s_c (the candidate's roots, interlaced with d). The
 * product Z = A X (A: the L x n core after modes 1 and 2, L = r1 r2) costs L n^2 as a dgemm,
 * the O(K^3) step per candidate that makes a query O(K^4). Here, with p Chebyshev nodes and
 * leaves of b poles, it costs about L n (2 p + 3..5 b) plus L p^2 per tree node:
 *
 *   - a balanced binary tree over the poles' indices (sorted ascending), each node the value
 *     interval [d_lo, d_hi] that holds its poles and the targets between them;
 *   - two nodes of one level are far when their intervals are apart by at least the larger
 *     width; then the kernel 1/(x^2 - y^2) is interpolated at p Chebyshev nodes on each side
 *     (black-box FMM, Fong and Darve 2009), every far entry to a relative error of about
 *     (3 + sqrt 8)^-p; near pairs (neighbouring leaves) multiply X's explicit entries, which
 *     secular.c computed to full relative accuracy from the accurate differences d_i - s_c;
 *   - the generators g and h are read back from X itself (g from the largest and smallest
 *     roots' vectors, h_c from column c at its best separated pole), and every far entry is
 *     checked against them (|v_c(i) (d_i^2 - s_c^2) - g_i h_c| <= 1e-11 |g_i h_c|,
 *     multiplications only) before they are used: a deflated or rotated entry, a tight
 *     cluster or unsorted poles send the product to one dgemm instead.
 * Everything is stored transposed (A^T, the expansions and Z^T with the L rows as the
 * contiguous dimension): OpenBLAS runs the small products (p x L by p x p, b x L by b x 3b)
 * at most of its large-dgemm rate in that layout and at a fifth of it in the other.
 * Memory: 2 (2^(depth+1)) p L doubles of expansions per call.
 */
#include "recognize_internal.h"

#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include <cblas.h>

#ifndef CP
#define CP 14 /* Chebyshev nodes per tree node (16: 1.7e-14, 14: 7e-13, 12: 3e-11 of max |Z|) */
#endif
#ifndef CLEAF
#define CLEAF 32 /* at most this many poles per leaf */
#endif
#ifndef CETA
#define CETA 1.0 /* far: gap >= CETA * the larger width */
#endif
#define CCHECK 1e-11 /* a far entry's generator form must hold to this relative error */
#define CTIGHT 1e-6  /* intervals narrower than this times their magnitude are never far */
/* Poles from which the product site uses it. bench_large_k on the 2-core VM under load
 * (2026-12-17): the product alone (L = n - 1) at 0.69-1.26 of one dgemm's time for n = 401..1001
 * and 0.49-0.67 at n = 2001; whole queries at K = 400 1.24 (products 1.46), at K = 1000 0.88
 * (products 0.91). Break-even is near K = 1000; 2000 keeps it where it clearly wins. */
#define CMIN_DEFAULT 2000
#define CPI 3.14159265358979323846

static _Atomic size_t g_products; /* products done by the multipole method (the tests read it) */

size_t mct_cauchy_products_done(void) { return atomic_load(&g_products); }

size_t mct_cauchy_min_poles(void) {
    const char *e = getenv("MCT_CAUCHY_MIN");
    if (e && *e) {
        char *end;
        unsigned long v = strtoul(e, &end, 10);
        if (!*end) return (size_t)v;
    }
    return CMIN_DEFAULT;
}

/* node (level l, index j) of the balanced tree over n poles */
typedef struct {
    size_t lo, hi; /* poles [lo, hi); targets [lo, min(hi, nf)) */
    double a, b;   /* value interval */
    double xi[CP]; /* Chebyshev nodes on [a, b] */
} cnode;

typedef struct {
    size_t n, depth, count; /* levels 0..depth, 2^l nodes each; count = 2^(depth+1) - 1 */
    cnode *nd;              /* node (l, j) at (2^l - 1) + j */
    unsigned char *far;     /* per level l at faroff[l]: 2^l x 2^l, [target][source] = 1 when */
    size_t *faroff;         /* far and its parents are not: the pair is handled at level l */
} ctree;

static size_t nid(size_t l, size_t j) { return ((size_t)1 << l) - 1 + j; }

static int far_pair(const cnode *s, const cnode *t) {
    double ws = s->b - s->a, wt = t->b - t->a, w = ws > wt ? ws : wt;
    double gap = s->a > t->b ? s->a - t->b : t->a - s->b;
    if (!(ws > CTIGHT * fabs(s->b)) || !(wt > CTIGHT * fabs(t->b))) return 0;
    return gap > 0 && gap >= CETA * w;
}

/* Lagrange basis of node c's Chebyshev nodes at x (barycentric, first kind) */
static void lagrange(const cnode *c, double x, double *l) {
    double sum = 0;
    for (int m = 0; m < CP; m++) {
        double dx = x - c->xi[m];
        if (dx == 0) {
            for (int q = 0; q < CP; q++) l[q] = q == m;
            return;
        }
        l[m] = ((m & 1) ? -1.0 : 1.0) * sin((2.0 * m + 1.0) * CPI / (2.0 * CP)) / dx;
        sum += l[m];
    }
    for (int m = 0; m < CP; m++) l[m] /= sum;
}

/* The tree and, per level, which pairs (source s, target t) are far and handled there: far
 * and their parents not far (the dual traversal of a balanced tree). At the leaves, near[t *
 * nleaf + s] marks the pairs left to the explicit entries. 0 on success. */
static int tree_build(ctree *t, const double *d, size_t n, unsigned char **nearp) {
    size_t depth = 0;
    while ((n >> depth) > CLEAF) depth++;
    if (((n + ((size_t)1 << depth) - 1) >> depth) > CLEAF) depth++;
    t->n = n;
    t->depth = depth;
    t->count = ((size_t)2 << depth) - 1;
    t->nd = malloc(t->count * sizeof(cnode));
    t->faroff = malloc((depth + 2) * sizeof(size_t));
    if (!t->nd || !t->faroff) return -1;
    size_t tot = 0;
    for (size_t l = 0; l <= depth; l++) {
        t->faroff[l] = tot;
        tot += ((size_t)1 << l) << l;
    }
    t->far = calloc(tot, 1);
    size_t nleaf = (size_t)1 << depth;
    *nearp = calloc(nleaf * nleaf, 1);
    if (!t->far || !*nearp) return -1;
    for (size_t l = 0; l <= depth; l++)
        for (size_t j = 0; j < ((size_t)1 << l); j++) {
            cnode *c = &t->nd[nid(l, j)];
            c->lo = (j * n) >> l;
            c->hi = ((j + 1) * n) >> l;
            c->a = d[c->lo];
            c->b = d[c->hi < n ? c->hi : n - 1];
            for (int m = 0; m < CP; m++)
                c->xi[m] = 0.5 * (c->a + c->b) +
                           0.5 * (c->b - c->a) * cos((2.0 * m + 1.0) * CPI / (2.0 * CP));
        }
    /* "open" pairs: neither far nor under a far pair; children of open pairs are examined */
    unsigned char *open = calloc(nleaf * nleaf, 1), *nxt = calloc(nleaf * nleaf, 1);
    if (!open || !nxt) {
        free(open);
        free(nxt);
        return -1;
    }
    open[0] = 1;
    for (size_t l = 0;; l++) {
        size_t w = (size_t)1 << l;
        unsigned char *far = t->far + t->faroff[l];
        for (size_t s = 0; s < w; s++)
            for (size_t g = 0; g < w; g++) {
                if (!open[s * w + g]) continue;
                if (s != g && far_pair(&t->nd[nid(l, s)], &t->nd[nid(l, g)])) {
                    far[g * w + s] = 1;
                    open[s * w + g] = 0;
                }
            }
        if (l == depth) {
            for (size_t s = 0; s < w; s++)
                for (size_t g = 0; g < w; g++) (*nearp)[g * w + s] = open[s * w + g];
            break;
        }
        memset(nxt, 0, (2 * w) * (2 * w));
        for (size_t s = 0; s < w; s++)
            for (size_t g = 0; g < w; g++)
                if (open[s * w + g])
                    for (size_t a = 0; a < 2; a++)
                        for (size_t b = 0; b < 2; b++) nxt[(2 * s + a) * 2 * w + 2 * g + b] = 1;
        unsigned char *tmp = open;
        open = nxt;
        nxt = tmp;
    }
    free(open);
    free(nxt);
    return 0;
}

/* The generators read back from X and checked on every far entry; 0 when they hold. */
static int generators(size_t n, size_t nf, const double *d, const double *s, const double *v,
                      size_t ldv, const double *vtop, double stop, const unsigned char *near,
                      size_t nleaf, const int *leaf_of, const size_t *lo_of, double *g, double *h) {
    /* g_i = zh_i up to a scale: from the largest root's vector, or, where a pole is closer to
     * that root than to the smallest (cancellation in d_i^2 - s^2), from the smallest root's
     * vector, rescaled at the pole best separated from both */
    size_t best = 0;
    double bsep = -1;
    for (size_t i = 0; i < n; i++) {
        double st = fabs(d[i] - stop) / (d[i] + stop), sb = fabs(d[i] - s[0]) / (d[i] + s[0]);
        double m = st < sb ? st : sb;
        if (m > bsep && vtop[i] != 0 && v[i] != 0) bsep = m, best = i;
    }
    double gb = v[best] * ((d[best] - s[0]) * (d[best] + s[0]));
    double ratio = gb != 0 ? vtop[best] * ((d[best] - stop) * (d[best] + stop)) / gb : 0;
    for (size_t i = 0; i < n; i++) {
        double st = fabs(d[i] - stop) / (d[i] + stop), sb = fabs(d[i] - s[0]) / (d[i] + s[0]);
        g[i] = st >= sb || ratio == 0 ? vtop[i] * ((d[i] - stop) * (d[i] + stop))
                                      : ratio * v[i] * ((d[i] - s[0]) * (d[i] + s[0]));
    }
    for (size_t c = 0; c < nf; c++) {
        double s0 = fabs(d[0] - s[c]) / (d[0] + s[c]);
        double s1 = fabs(d[n - 1] - s[c]) / (d[n - 1] + s[c]);
        size_t i = s0 >= s1 ? 0 : n - 1;
        if (g[i] == 0) i = n - 1 - i;
        if (g[i] == 0) return -1;
        h[c] = v[c * ldv + i] * ((d[i] - s[c]) * (d[i] + s[c])) / g[i];
    }
    /* the check, over the far leaves' poles of each target's leaf (runs of leaves) */
    int bad = 0;
    for (size_t c = 0; c < nf && !bad; c++) {
        const unsigned char *nm = near + (size_t)leaf_of[c] * nleaf;
        const double *vc = v + c * ldv;
        double sc = s[c], hc = h[c];
        for (size_t j0 = 0; j0 < nleaf;) {
            if (nm[j0]) {
                j0++;
                continue;
            }
            size_t j1 = j0;
            while (j1 < nleaf && !nm[j1]) j1++;
            for (size_t i = lo_of[j0]; i < lo_of[j1]; i++) {
                double gh = g[i] * hc, e = vc[i] * ((d[i] - sc) * (d[i] + sc)) - gh;
                bad |= !(fabs(e) <= CCHECK * fabs(gh));
            }
            j0 = j1;
        }
    }
    return bad ? -1 : 0;
}

static void dense(size_t L, size_t n, size_t nt, const double *at, size_t lda, const double *v,
                  size_t ldv, double *zt, size_t ldz) {
    cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)nt, (int)L, (int)n, 1.0, v,
                (int)ldv, at, (int)lda, 0.0, zt, (int)ldz);
}

/* C (m x L) = op (m x k) B (k x L) + beta C, row-major, L contiguous */
static void mm(size_t m, size_t L, size_t k, const double *op, const double *b, size_t ldb,
               double beta, double *c, size_t ldc) {
    cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)m, (int)L, (int)k, 1.0, op, (int)k,
                b, (int)ldb, beta, c, (int)ldc);
}

int mct_cauchy_product(size_t L, size_t n, size_t nt, const double *at, size_t lda, const double *d,
                       const double *s, const double *v, size_t ldv, const double *vtop,
                       double stop, double *zt, size_t ldz) {
    size_t nf =
        nt < n ? nt : n - 1; /* targets by the tree; target n - 1 (the largest root) direct */
    int ok = n >= 4 * CLEAF && L > 0 && nt > 0 && nt <= n;
    for (size_t i = 0; ok && i + 1 < n; i++) ok = d[i] > 0 && d[i] < d[i + 1];
    for (size_t c = 0; ok && c < nf; c++) ok = s[c] > d[c] && s[c] < d[c + 1];
    if (ok && nt == n) ok = stop > d[n - 1];
    if (!ok) {
        dense(L, n, nt, at, lda, v, ldv, zt, ldz);
        return 0;
    }
    int ret = -1;
    ctree t = {0};
    unsigned char *near = NULL, *has = NULL;
    int *leaf_of = malloc(n * sizeof(int));
    size_t *lo_of = malloc((n + 1) * sizeof(size_t));
    double *g = malloc(n * sizeof(double)), *h = malloc(n * sizeof(double)), *buf = NULL;
    double *op = malloc(2 * CLEAF * CP * sizeof(double) + 16 * CP * CP * sizeof(double));
    if (!leaf_of || !lo_of || !g || !h || !op || tree_build(&t, d, n, &near) != 0) goto cleanup;
    size_t D = t.depth, nleaf = (size_t)1 << D;
    for (size_t j = 0; j < nleaf; j++) {
        const cnode *c = &t.nd[nid(D, j)];
        for (size_t i = c->lo; i < c->hi; i++) leaf_of[i] = (int)j;
        lo_of[j] = c->lo;
    }
    lo_of[nleaf] = n;
    if (generators(n, nf, d, s, v, ldv, vtop, stop, near, nleaf, leaf_of, lo_of, g, h) != 0) {
        dense(L, n, nt, at, lda, v, ldv, zt, ldz);
        ret = 0;
        goto cleanup;
    }
    has = calloc(t.count, 1);
    buf = malloc(2 * t.count * CP * L * sizeof(double));
    if (!has || !buf) goto cleanup;
    double *mp = buf, *loc = buf + t.count * CP * L, lb[CP];
#define MP(id) (mp + (id)*CP * L)
#define LOC(id) (loc + (id)*CP * L)
    /* upward: P2M at the leaves (S^T, p x b, times the leaf's rows of A^T), M2M above */
    for (size_t j = 0; j < nleaf; j++) {
        const cnode *c = &t.nd[nid(D, j)];
        size_t b = c->hi - c->lo;
        for (size_t i = 0; i < b; i++) {
            lagrange(c, d[c->lo + i], lb);
            for (int m = 0; m < CP; m++) op[m * b + i] = g[c->lo + i] * lb[m];
        }
        mm(CP, L, b, op, at + c->lo * lda, lda, 0.0, MP(nid(D, j)), L);
    }
    for (size_t l = D; l-- > 1;)
        for (size_t j = 0; j < ((size_t)1 << l); j++) {
            const cnode *c = &t.nd[nid(l, j)];
            for (size_t k = 0; k < 2; k++) {
                const cnode *ch = &t.nd[nid(l + 1, 2 * j + k)];
                for (int q = 0; q < CP; q++) {
                    lagrange(c, ch->xi[q], lb);
                    for (int m = 0; m < CP; m++) op[m * 2 * CP + k * CP + q] = lb[m];
                }
            }
            mm(CP, L, 2 * CP, op, MP(nid(l + 1, 2 * j)), L, 0.0, MP(nid(l, j)), L);
        }
    /* M2L: per target node, its far sources of the level on each side as one product over
     * their range (zero blocks where a node of the range is not far) */
    for (size_t l = 1; l <= D; l++) {
        size_t w = (size_t)1 << l;
        const unsigned char *far = t.far + t.faroff[l];
        for (size_t gg = 0; gg < w; gg++) {
            const cnode *ct = &t.nd[nid(l, gg)];
            size_t id = nid(l, gg);
            for (int side = 0; side < 2; side++) {
                size_t lo = side ? gg + 1 : 0, hi = side ? w : gg, s0 = hi, s1 = lo;
                for (size_t ss = lo; ss < hi; ss++)
                    if (far[gg * w + ss]) {
                        if (s0 == hi) s0 = ss;
                        s1 = ss + 1;
                    }
                if (s0 >= s1) continue;
                size_t kk = (s1 - s0) * CP;
                double *kop = kk <= 16 * CP ? op : malloc(CP * kk * sizeof(double));
                if (!kop) goto cleanup;
                for (size_t ss = s0; ss < s1; ss++) {
                    const cnode *cs = &t.nd[nid(l, ss)];
                    int f = far[gg * w + ss];
                    for (int q = 0; q < CP; q++)
                        for (int m = 0; m < CP; m++)
                            kop[q * kk + (ss - s0) * CP + m] =
                                f ? 1.0 / ((cs->xi[m] - ct->xi[q]) * (cs->xi[m] + ct->xi[q])) : 0.0;
                }
                mm(CP, L, kk, kop, MP(nid(l, s0)), L, has[id] ? 1.0 : 0.0, LOC(id), L);
                has[id] = 1;
                if (kop != op) free(kop);
            }
        }
    }
    /* L2L down to the leaves */
    for (size_t l = 1; l < D; l++)
        for (size_t j = 0; j < ((size_t)1 << l); j++) {
            size_t id = nid(l, j);
            if (!has[id]) continue;
            const cnode *c = &t.nd[id];
            for (size_t k = 0; k < 2; k++) {
                size_t cid = nid(l + 1, 2 * j + k);
                const cnode *ch = &t.nd[cid];
                for (int q = 0; q < CP; q++) lagrange(c, ch->xi[q], op + q * CP);
                mm(CP, L, CP, op, LOC(id), L, has[cid] ? 1.0 : 0.0, LOC(cid), L);
                has[cid] = 1;
            }
        }
    /* L2P at the leaves (h_t L_m(s_t), b x p), then the near pairs' explicit entries */
    for (size_t j = 0; j < nleaf; j++) {
        size_t id = nid(D, j);
        const cnode *c = &t.nd[id];
        size_t t1 = c->hi < nf ? c->hi : nf;
        if (c->lo >= t1) continue;
        size_t m = t1 - c->lo;
        if (has[id]) {
            for (size_t i = 0; i < m; i++) {
                lagrange(c, s[c->lo + i], lb);
                for (int q = 0; q < CP; q++) op[i * CP + q] = h[c->lo + i] * lb[q];
            }
            mm(m, L, CP, op, LOC(id), L, 0.0, zt + c->lo * ldz, ldz);
        } else {
            for (size_t i = 0; i < m; i++) memset(zt + (c->lo + i) * ldz, 0, L * sizeof(double));
        }
    }
    for (size_t j = 0; j < nleaf; j++) {
        const cnode *c = &t.nd[nid(D, j)];
        size_t t1 = c->hi < nf ? c->hi : nf;
        if (c->lo >= t1) continue;
        const unsigned char *nm = near + j * nleaf;
        for (size_t s0 = 0; s0 < nleaf;) {
            if (!nm[s0]) {
                s0++;
                continue;
            }
            size_t s1 = s0;
            while (s1 < nleaf && nm[s1]) s1++;
            size_t i0 = t.nd[nid(D, s0)].lo, i1 = t.nd[nid(D, s1 - 1)].hi;
            cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)(t1 - c->lo), (int)L,
                        (int)(i1 - i0), 1.0, v + c->lo * ldv + i0, (int)ldv, at + i0 * lda,
                        (int)lda, 1.0, zt + c->lo * ldz, (int)ldz);
            s0 = s1;
        }
    }
    if (nt == n) /* the largest root's row */
        cblas_dgemv(CblasRowMajor, CblasTrans, (int)n, (int)L, 1.0, at, (int)lda, v + (n - 1) * ldv,
                    1, 0.0, zt + (n - 1) * ldz, 1);
#undef MP
#undef LOC
    ret = 1;
    atomic_fetch_add(&g_products, 1);
cleanup:
    free(t.nd);
    free(t.far);
    free(t.faroff);
    free(near);
    free(has);
    free(leaf_of);
    free(lo_of);
    free(g);
    free(h);
    free(op);
    free(buf);
    return ret;
}

/* ---- the product site: the downdate route's candidate with the multipole mode-3 product -- */

/* mct_compare_host on the transposed core zt (r3 x L, L = r1 r2), in 32 x 32 tiles */
static double compare_t(const mct_recognizer *r, const double *zt) {
    size_t L = r->r[0] * r->r[1], r3 = r->r[2];
    int frob = r->o.criterion == MCT_CRITERION_FROBENIUS;
    const double *z = r->z, *inv = r->inv;
    double s = 0;
    for (size_t a0 = 0; a0 < L; a0 += 32)
        for (size_t c0 = 0; c0 < r3; c0 += 32) {
            size_t a1 = a0 + 32 < L ? a0 + 32 : L, c1 = c0 + 32 < r3 ? c0 + 32 : r3;
            for (size_t a = a0; a < a1; a++)
                for (size_t c = c0; c < c1; c++) {
                    double e = z[a * r3 + c] - zt[c * L + a];
                    s += frob ? e * e : fabs(e) * inv[a * r3 + c];
                }
        }
    return frob ? sqrt(s) * inv[0] : s;
}

double mct_cauchy_core(const mct_recognizer *r, const mct_candidate *cand, size_t k,
                       const mct_cand_scratch *w, double *t1, double *t2, double *zn) {
    size_t M = r->m, N = r->n, r1 = r->r[0], r2 = r->r[1], r3 = r->r[2], R = r3 + 1;
    size_t L = r1 * r2, nr = cand->bc, ik = k / N, jk = k % N;
    const double *base = cand->base, *yk = cand->yk, *u1t = cand->u1t, *u2t = cand->u2t;
    /* T1 = U1t x1 base' (base' = base with row k the query's fibre yk), as recognize_batch.c's
     * host_core; then T2^T (nr x L) directly, T2^T[:, a r2 + b] = T1_a^T U2t^T. The downdate
     * route's base has nr columns and the candidate's rotation is zero past them, so nothing
     * is added for an (r3+1)-th column. */
    cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)r1, (int)(N * nr), (int)M, 1.0, u1t,
                (int)M, base, (int)(N * nr), 0.0, t1, (int)(N * nr));
    const double *bk = base + k * nr;
    for (size_t a = 0; a < r1; a++) {
        double u = u1t[a * M + ik], *row = t1 + (a * N + jk) * nr;
        for (size_t c = 0; c < nr; c++) row[c] += u * (yk[c] - bk[c]);
    }
    for (size_t a = 0; a < r1; a++)
        cblas_dgemm(CblasRowMajor, CblasTrans, CblasTrans, (int)nr, (int)r2, (int)N, 1.0,
                    t1 + a * N * nr, (int)nr, u2t, (int)N, 0.0, t2 + a * r2, (int)L);
    /* Z^T (r3 x L) = Pt[:, :nr] T2^T into zn. The rows of Pt are the sign-aligned vectors of
     * the roots in ascending order; the poles are w->dg and the roots w->lam (descending), the
     * largest root's vector row 0 of w->q2 (mct_route_downdate) */
    double *s = malloc(nr * sizeof(double));
    int how = -1;
    if (s) {
        for (size_t c = 0; c < nr; c++) s[c] = w->lam[nr - 1 - c];
        how = mct_cauchy_product(L, nr, r3 < nr ? r3 : nr, t2, L, w->dg, s, cand->pt, R, w->q2,
                                 w->lam[0], zn, L);
        free(s);
    }
    if (how < 0) /* no memory for the tree: the plain product */
        cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)r3, (int)L, (int)nr, 1.0,
                    cand->pt, (int)R, t2, (int)L, 0.0, zn, (int)L);
    return compare_t(r, zn);
}
