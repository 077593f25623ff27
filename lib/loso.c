/* loso.c - leave-one-subject-out: mct_leave_one_subject_out on a database tensor (the paper's
 * recognizer) and mct_leave_one_subject_out_samples on labelled takes (any method, the
 * protocol of issue 5). Both build one model per left-out subject from the others
 * (tensor_fold, nearest_fold), query it with the subject's motions, and count the
 * predictions (tally).
 */
#include "internal.h"

#include <stdlib.h>
#include <string.h>

mct_method_options mct_method_options_default(void) {
    mct_method_options o;
    o.method = MCT_METHOD_PAPER;
    o.paper = mct_recognizer_options_default();
    o.multilinear = mct_multilinear_options_default();
    o.nearest = mct_nearest_options_default();
    return o;
}

/* ---- shared by both drivers ------------------------------------------------------------------ */

/* The counts of a run: correct actions, queries, the confusion (n x n, true action against
 * predicted, may be NULL) and the prediction of every query row (2 each, may be NULL). */
typedef struct {
    size_t n, correct, queries;
    size_t *confusion, *predicted;
} tally;

static tally tally_start(size_t n, size_t *confusion, size_t *predicted) {
    tally t = {n, 0, 0, confusion, predicted};
    if (confusion) memset(confusion, 0, n * n * sizeof(size_t));
    return t;
}

static void tally_add(tally *t, size_t row, size_t truth, size_t subject, size_t action) {
    t->correct += action == truth;
    t->queries++;
    if (t->confusion) t->confusion[truth * t->n + action]++;
    if (t->predicted) {
        t->predicted[2 * row] = subject;
        t->predicted[2 * row + 1] = action;
    }
}

static int is_tensor_method(mct_method m) {
    return m == MCT_METHOD_PAPER || m == MCT_METHOD_MULTILINEAR ||
           m == MCT_METHOD_MULTILINEAR_PROJECTION;
}

/* A tensor method's model of the database db (mt x n x t) queried with qx (nq x t): best
 * (nq x 2) = (database row, action) of each query; sc holds nq mt n scores. */
static mct_status tensor_fold(mct_context *ctx, const mct_method_options *o, const double *db,
                              size_t mt, size_t n, size_t t, const double *qx, size_t nq,
                              double *sc, size_t *best) {
    mct_status st = MCT_OK;
    mct_recognizer *rec = NULL;
    mct_multilinear *ml = NULL;
    if (o->method == MCT_METHOD_PAPER) {
        MCT_TRY(mct_recognizer_create(ctx, db, mt, n, t, &o->paper, &rec));
        MCT_TRY(mct_recognize(rec, qx, nq, sc, best));
    } else {
        MCT_TRY(mct_multilinear_create(ctx, db, mt, n, t, &o->multilinear, &ml));
        if (o->method == MCT_METHOD_MULTILINEAR)
            MCT_TRY(mct_multilinear_recognize(ml, qx, nq, NULL, NULL, best));
        else
            MCT_TRY(mct_multilinear_project(ml, qx, nq, NULL, NULL, NULL, NULL, best));
    }
cleanup:
    mct_recognizer_destroy(rec);
    mct_multilinear_destroy(ml);
    return st;
}

/* A sample method's model of the training takes tx (nt x t, labels tlab) queried with qx
 * (nq x t): near (nq) = the nearest prototype, lab (nq) = its label. */
static mct_status nearest_fold(mct_context *ctx, const mct_method_options *o, const double *tx,
                               size_t nt, size_t t, const size_t *tlab, const double *qx, size_t nq,
                               size_t *near, size_t *lab) {
    mct_status st = MCT_OK;
    mct_nearest *nn = NULL;
    mct_nearest_options no = o->nearest;
    no.method = o->method;
    MCT_TRY(mct_nearest_create(ctx, tx, nt, t, tlab, &no, &nn));
    MCT_TRY(mct_nearest_classify(nn, qx, nq, NULL, near, lab));
cleanup:
    mct_nearest_destroy(nn);
    return st;
}

/* ---- on a database tensor -------------------------------------------------------------------- */

mct_status mct_leave_one_subject_out(mct_context *ctx, const double *d, size_t m, size_t n,
                                     size_t t, const mct_recognizer_options *opts, double *accuracy,
                                     size_t *confusion, size_t *predicted) {
    if (!ctx) return MCT_ERR_INVALID_ARG;
    mct_clear_error(ctx);
    mct_status st = MCT_OK;
    const size_t shape[3] = {m, n, t};
    size_t total;
    double *sub = NULL, *sc = NULL;
    size_t *best = NULL;
    mct_method_options o = mct_method_options_default();
    if (opts) o.paper = *opts;
    MCT_CHECK(!d || !accuracy, MCT_ERR_INVALID_ARG,
              "mct_leave_one_subject_out: D and accuracy must not be NULL");
    MCT_TRY(mct_check_shape(ctx, shape, 3, &total, "mct_leave_one_subject_out: D (M x N x T)"));
    MCT_CHECK(m < 2, MCT_ERR_INVALID_ARG,
              "mct_leave_one_subject_out: needs M >= 2 subjects, D is %zu x %zu x %zu", m, n, t);
    sub = malloc((m - 1) * n * t * sizeof(double));
    sc = malloc((m - 1) * n * n * sizeof(double));
    best = malloc(2 * n * sizeof(size_t));
    MCT_CHECK(!sub || !sc || !best, MCT_ERR_NOMEM, "mct_leave_one_subject_out: malloc failed");
    tally tl = tally_start(n, confusion, predicted);
    for (size_t p = 0; p < m; p++) {
        for (size_t i = 0, o2 = 0; i < m; i++)
            if (i != p) memcpy(sub + (o2++) * n * t, d + i * n * t, n * t * sizeof(double));
        MCT_TRY(tensor_fold(ctx, &o, sub, m - 1, n, t, d + p * n * t, n, sc, best));
        for (size_t j = 0; j < n; j++) /* the subject numbered among all M */
            tally_add(&tl, p * n + j, j, best[2 * j] >= p ? best[2 * j] + 1 : best[2 * j],
                      best[2 * j + 1]);
    }
    *accuracy = (double)tl.correct / (double)(m * n);
cleanup:
    free(sub);
    free(sc);
    free(best);
    return st;
}

/* ---- on labelled takes ----------------------------------------------------------------------- */

/* A run over S takes of M subjects and N actions, and the arrays of one fold. */
typedef struct {
    const double *x;
    const size_t *subjects, *labels;
    size_t s, t, m, n;
    size_t *has; /* m: the takes of each subject */
    /* the fold: queries (the left-out subject's takes) and training takes */
    double *qx, *tx;
    size_t *qidx, *tlab, *order; /* query -> take; training labels; training row -> take */
    size_t nq, nt;
    size_t *best, *near, *lab; /* per query: (subject, action); nearest prototype, its label */
    /* tensor methods: the mean database of the training subjects (rows renumbered) */
    double *db, *sc;
    size_t *cnt, *ren, *rowsub; /* per cell: takes; subject -> row; row -> subject */
} loso_run;

static void run_free(loso_run *r) {
    size_t *idx[] = {r->has,  r->qidx, r->tlab, r->order, r->best,
                     r->near, r->lab,  r->cnt,  r->ren,   r->rowsub};
    for (size_t e = 0; e < sizeof idx / sizeof idx[0]; e++) free(idx[e]);
    free(r->qx);
    free(r->tx);
    free(r->db);
    free(r->sc);
}

/* M, N (max + 1 of subjects and labels) and the takes of every subject; at least two
 * subjects must have takes. */
static mct_status run_counts(mct_context *ctx, loso_run *r, const char *fn) {
    mct_status st = MCT_OK;
    size_t present = 0;
    for (size_t i = 0; i < r->s; i++) {
        MCT_CHECK(r->subjects[i] == SIZE_MAX || r->labels[i] == SIZE_MAX, MCT_ERR_INVALID_ARG,
                  "%s: subjects[%zu] or labels[%zu] is SIZE_MAX", fn, i, i);
        if (r->subjects[i] + 1 > r->m) r->m = r->subjects[i] + 1;
        if (r->labels[i] + 1 > r->n) r->n = r->labels[i] + 1;
    }
    r->has = calloc(r->m, sizeof(size_t));
    r->ren = malloc(r->m * sizeof(size_t));
    r->rowsub = malloc(r->m * sizeof(size_t));
    MCT_CHECK(!r->has || !r->ren || !r->rowsub, MCT_ERR_NOMEM, "%s: %zu subjects: malloc failed",
              fn, r->m);
    for (size_t i = 0; i < r->s; i++) r->has[r->subjects[i]]++;
    for (size_t k = 0; k < r->m; k++) present += r->has[k] > 0;
    MCT_CHECK(present < 2, MCT_ERR_INVALID_ARG, "%s: needs takes of >= 2 subjects, got %zu", fn,
              present);
cleanup:
    return st;
}

/* The per-take arrays, and for a tensor method the database of the training subjects. */
static mct_status run_alloc(mct_context *ctx, loso_run *r, int tensor, const char *fn) {
    mct_status st = MCT_OK;
    size_t s = r->s, total = s * r->t;
    r->tx = malloc(total * sizeof(double));
    r->qx = malloc(total * sizeof(double));
    r->tlab = malloc(s * sizeof(size_t));
    r->order = malloc(s * sizeof(size_t));
    r->qidx = malloc(s * sizeof(size_t));
    r->best = malloc(2 * s * sizeof(size_t));
    r->near = malloc(s * sizeof(size_t));
    r->lab = malloc(s * sizeof(size_t));
    MCT_CHECK(!r->tx || !r->qx || !r->tlab || !r->order || !r->qidx || !r->best || !r->near ||
                  !r->lab,
              MCT_ERR_NOMEM, "%s: malloc failed", fn);
    if (!tensor) goto cleanup;
    size_t present = 0, cells, dsz, ssz;
    for (size_t k = 0; k < r->m; k++) present += r->has[k] > 0;
    MCT_CHECK(mct_mul_overflows(present, r->n, &cells) || mct_mul_overflows(cells, r->t, &dsz) ||
                  mct_mul_overflows(cells, s, &ssz) || dsz > SIZE_MAX / sizeof(double) ||
                  ssz > SIZE_MAX / sizeof(double),
              MCT_ERR_OVERFLOW, "%s: %zu subjects x %zu actions overflow", fn, present, r->n);
    r->db = malloc(dsz * sizeof(double));
    r->cnt = malloc(cells * sizeof(size_t));
    r->sc = malloc(ssz * sizeof(double));
    MCT_CHECK(!r->db || !r->cnt || !r->sc, MCT_ERR_NOMEM, "%s: malloc failed", fn);
cleanup:
    return st;
}

/* Subject p's takes as the queries, every other take as training (in take order). */
static void fold_split(loso_run *r, size_t p) {
    size_t t = r->t;
    r->nt = r->nq = 0;
    for (size_t i = 0; i < r->s; i++) {
        if (r->subjects[i] == p) {
            memcpy(r->qx + r->nq * t, r->x + i * t, t * sizeof(double));
            r->qidx[r->nq++] = i;
        } else {
            memcpy(r->tx + r->nt * t, r->x + i * t, t * sizeof(double));
            r->tlab[r->nt] = r->labels[i];
            r->order[r->nt++] = i; /* the take behind training row nt */
        }
    }
}

/* db[i', j] = the mean of subject i's training takes of action j, the training subjects in
 * increasing order renumbered i' = 0 .. *mt - 1; every cell needs a take. */
static mct_status fold_database(mct_context *ctx, loso_run *r, size_t p, size_t *mt,
                                const char *fn) {
    mct_status st = MCT_OK;
    size_t n = r->n, t = r->t, rows = 0;
    for (size_t k = 0; k < r->m; k++) {
        r->ren[k] = MCT_NO_SUBJECT;
        if (k != p && r->has[k]) {
            r->rowsub[rows] = k;
            r->ren[k] = rows++;
        }
    }
    memset(r->db, 0, rows * n * t * sizeof(double));
    memset(r->cnt, 0, rows * n * sizeof(size_t));
    for (size_t row = 0; row < r->nt; row++) {
        size_t cell = r->ren[r->subjects[r->order[row]]] * n + r->tlab[row];
        r->cnt[cell]++;
        for (size_t e = 0; e < t; e++) r->db[cell * t + e] += r->tx[row * t + e];
    }
    for (size_t cell = 0; cell < rows * n; cell++) {
        MCT_CHECK(r->cnt[cell] == 0, MCT_ERR_INVALID_ARG,
                  "%s: subject %zu has no take of action %zu (a database cell when "
                  "subject %zu is left out)",
                  fn, r->rowsub[cell / n], cell % n, p);
        for (size_t e = 0; e < t; e++) r->db[cell * t + e] /= (double)r->cnt[cell];
    }
    *mt = rows;
cleanup:
    return st;
}

/* The fold of subject p: r->best (nq x 2) = (subject, action) of every query, the subject
 * numbered as in `subjects`. */
static mct_status fold_predict(mct_context *ctx, loso_run *r, const mct_method_options *o, size_t p,
                               const char *fn) {
    mct_status st = MCT_OK;
    size_t nq = r->nq, *best = r->best;
    if (is_tensor_method(o->method)) {
        size_t mt = 0;
        MCT_TRY(fold_database(ctx, r, p, &mt, fn));
        MCT_TRY(tensor_fold(ctx, o, r->db, mt, r->n, r->t, r->qx, nq, r->sc, best));
        for (size_t k = 0; k < nq; k++) best[2 * k] = r->rowsub[best[2 * k]];
    } else {
        MCT_TRY(nearest_fold(ctx, o, r->tx, r->nt, r->t, r->tlab, r->qx, nq, r->near, r->lab));
        for (size_t k = 0; k < nq; k++) {
            best[2 * k] = o->method == MCT_METHOD_NEAREST_MEAN ? MCT_NO_SUBJECT
                                                               : r->subjects[r->order[r->near[k]]];
            best[2 * k + 1] = r->lab[k];
        }
    }
cleanup:
    return st;
}

mct_status mct_leave_one_subject_out_samples(mct_context *ctx, const double *x, size_t s, size_t t,
                                             const size_t *subjects, const size_t *labels,
                                             const mct_method_options *opts, double *accuracy,
                                             size_t *confusion, size_t *predicted) {
    if (!ctx) return MCT_ERR_INVALID_ARG;
    mct_clear_error(ctx);
    mct_status st = MCT_OK;
    const char *fn = "mct_leave_one_subject_out_samples";
    const size_t shape[2] = {s, t};
    size_t total;
    loso_run r;
    memset(&r, 0, sizeof r);
    MCT_CHECK(!x || !subjects || !labels || !accuracy, MCT_ERR_INVALID_ARG,
              "%s: x, subjects, labels and accuracy must not be NULL", fn);
    MCT_TRY(mct_check_shape(ctx, shape, 2, &total, "mct_leave_one_subject_out_samples: x (S x T)"));
    mct_method_options o = opts ? *opts : mct_method_options_default();
    MCT_CHECK(o.method < MCT_METHOD_PAPER || o.method > MCT_METHOD_PCA, MCT_ERR_INVALID_ARG,
              "%s: unknown method %d", fn, (int)o.method);
    r.x = x;
    r.subjects = subjects;
    r.labels = labels;
    r.s = s;
    r.t = t;
    MCT_TRY(run_counts(ctx, &r, fn));
    MCT_TRY(run_alloc(ctx, &r, is_tensor_method(o.method), fn));
    tally tl = tally_start(r.n, confusion, predicted);
    for (size_t p = 0; p < r.m; p++) {
        if (!r.has[p]) continue;
        fold_split(&r, p);
        MCT_TRY(fold_predict(ctx, &r, &o, p, fn));
        for (size_t k = 0; k < r.nq; k++) {
            size_t i = r.qidx[k];
            tally_add(&tl, i, labels[i], r.best[2 * k], r.best[2 * k + 1]);
        }
    }
    *accuracy = (double)tl.correct / (double)tl.queries;
cleanup:
    run_free(&r);
    return st;
}
