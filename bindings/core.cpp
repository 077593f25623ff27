// core.cpp - mocaptensor._core, the pybind11 extension over libmocaptensor.
//
// The bindings only marshal (bindings/marshal.hpp): check the shapes they need, allocate every
// output array while holding the GIL, release the GIL around the C call, and map the status to
// an exception. String options are turned into the mct_ enum values once, in Python
// (mocaptensor.options); ranks are parsed there too. Here every option is a plain number that
// goes to C unchecked: the C library is the last word on ranges, and its detail is the message
// (ValueError for MCT_ERR_INVALID_ARG / MCT_ERR_RANK / MCT_ERR_OVERFLOW, mocaptensor.Error for
// the rest). Inputs are py::array_t<double, c_style | forcecast>, so float64 C-contiguous arrays
// reach the library without a copy.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "marshal.hpp"
#include "mocaptensor.h"

namespace py = pybind11;
using namespace marshal;

namespace {

// ---------------------------------------------------------------------------
// tensor operations
// ---------------------------------------------------------------------------

py::array_t<double> unfold(const darray &x, const py::object &mode, const py::object &order,
                           const py::object &context) {
    auto s = tensor_shape(x, "x");
    size_t m = to_mode(mode, s.size(), "mode");
    auto uo = to_enum<mct_unfold_order>(order, "order");
    ContextPtr c = resolve(context);
    py::array_t<double> out(pyshape({s[m], product_except(s, m)}));
    const double *xp = x.data();
    double *op = out.mutable_data();
    call(*c, [&](mct_context *ctx) { return mct_unfold(ctx, xp, s.data(), s.size(), m, uo, op); });
    return out;
}

py::array_t<double> fold(const darray &mat, const py::object &mode, const py::object &shape,
                         const py::object &order, const py::object &context) {
    std::vector<size_t> s = to_sizes(shape, "shape");
    size_t total = 0;
    if (s.empty() || s.size() > MCT_MAX_ORDER)
        raise_value("shape: expected 1 to " + std::to_string(MCT_MAX_ORDER) + " sizes, got " +
                    std::to_string(s.size()));
    if (std::count(s.begin(), s.end(), size_t{0}))
        raise_value("shape: expected sizes >= 1, got " + shape_str(s));
    if (mct_shape_size(s.data(), s.size(), &total) != MCT_OK)
        raise_value("shape: the product of the sizes " + shape_str(s) + " overflows");
    size_t m = to_mode(mode, s.size(), "mode");
    auto uo = to_enum<mct_unfold_order>(order, "order");
    std::vector<size_t> want = {s[m], product_except(s, m)};
    if (shape_of(mat) != want)
        raise_value("mat: expected shape " + shape_str(want) + " (the mode-" + std::to_string(m) +
                    " unfolding of a tensor of shape " + shape_str(s) + "), got " +
                    shape_str(shape_of(mat)));
    ContextPtr c = resolve(context);
    py::array_t<double> out(pyshape(s));
    const double *mp = mat.data();
    double *op = out.mutable_data();
    call(*c, [&](mct_context *ctx) { return mct_fold(ctx, mp, s.data(), s.size(), m, uo, op); });
    return out;
}

py::array_t<double> mode_dot(const darray &x, const darray &u, const py::object &mode,
                             bool transpose, const py::object &context) {
    auto s = tensor_shape(x, "x");
    size_t m = to_mode(mode, s.size(), "mode");
    size_t rows = factor_rows(u, s, m, transpose, "matrix");
    ContextPtr c = resolve(context);
    auto ys = s;
    ys[m] = rows;
    py::array_t<double> out(pyshape(ys));
    const double *xp = x.data(), *up = u.data();
    double *op = out.mutable_data();
    call(*c, [&](mct_context *ctx) {
        return mct_mode_dot(ctx, xp, s.data(), s.size(), m, up, rows, transpose ? 1 : 0, op);
    });
    return out;
}

// Distinct modes are C's to check (mct_multi_mode_dot); here each mode must only index x.
py::array_t<double> multi_mode_dot(const darray &x, const std::vector<darray> &matrices,
                                   const py::object &modes, bool transpose,
                                   const py::object &context) {
    auto s = tensor_shape(x, "x");
    std::vector<size_t> ms;
    if (!modes.is_none()) {
        auto seq = py::reinterpret_borrow<py::sequence>(modes);
        if (seq.size() != matrices.size())
            raise_value("modes: expected one mode per matrix (" + std::to_string(matrices.size()) +
                        "), got " + std::to_string(seq.size()));
        for (size_t k = 0; k < seq.size(); k++)
            ms.push_back(to_mode(seq[k], s.size(), "modes[" + std::to_string(k) + "]"));
    } else {
        if (matrices.size() > s.size())
            raise_value("matrices: expected at most " + std::to_string(s.size()) +
                        " matrices for a tensor of shape " + shape_str(s) + ", got " +
                        std::to_string(matrices.size()));
        for (size_t k = 0; k < matrices.size(); k++) ms.push_back(k);
    }
    if (matrices.empty()) { // no product: C takes at least one factor
        py::array_t<double> out(pyshape(s));
        std::copy(x.data(), x.data() + x.size(), out.mutable_data());
        return out;
    }
    std::vector<size_t> rows;
    std::vector<const double *> ptrs;
    auto ys = s;
    for (size_t k = 0; k < matrices.size(); k++) {
        rows.push_back(
            factor_rows(matrices[k], s, ms[k], transpose, "matrices[" + std::to_string(k) + "]"));
        ptrs.push_back(matrices[k].data());
        ys[ms[k]] = rows.back();
    }
    ContextPtr c = resolve(context);
    py::array_t<double> out(pyshape(ys));
    const double *xp = x.data();
    double *op = out.mutable_data();
    call(*c, [&](mct_context *ctx) {
        return mct_multi_mode_dot(ctx, xp, s.data(), s.size(), ms.data(), ms.size(), ptrs.data(),
                                  rows.data(), transpose ? 1 : 0, op, nullptr);
    });
    return out;
}

py::array_t<double> unfolding_gram(const darray &x, const py::object &mode,
                                   const py::object &context) {
    auto s = tensor_shape(x, "x");
    size_t m = to_mode(mode, s.size(), "mode");
    ContextPtr c = resolve(context);
    py::array_t<double> out(pyshape({s[m], s[m]}));
    const double *xp = x.data();
    double *op = out.mutable_data();
    call(*c,
         [&](mct_context *ctx) { return mct_unfolding_gram(ctx, xp, s.data(), s.size(), m, op); });
    return out;
}

py::array_t<double> fibre_gram(const darray &x, const py::object &mode, const py::object &context) {
    auto s = tensor_shape(x, "x");
    size_t m = to_mode(mode, s.size(), "mode");
    size_t f = product_except(s, m);
    checked_mul(f, f, "fibre_gram of x of shape " + shape_str(s));
    ContextPtr c = resolve(context);
    py::array_t<double> out(pyshape({f, f}));
    const double *xp = x.data();
    double *op = out.mutable_data();
    call(*c, [&](mct_context *ctx) { return mct_fibre_gram(ctx, xp, s.data(), s.size(), m, op); });
    return out;
}

// ---------------------------------------------------------------------------
// HOSVD
// ---------------------------------------------------------------------------

struct HosvdDeleter {
    void operator()(mct_hosvd *h) const { mct_hosvd_destroy(h); }
};

// rank: None, or one size per mode (0 = numerical rank); tol: None (C's default) or a number.
py::tuple hosvd(const darray &x, const py::object &rank, const std::optional<double> &tol,
                const py::object &method, const py::object &context) {
    auto s = tensor_shape(x, "x");
    const size_t order = s.size();
    std::vector<size_t> ranks;
    if (!rank.is_none()) ranks = to_sizes(rank, "rank", order, " for x of shape " + shape_str(s));
    mct_hosvd_options o = mct_hosvd_options_default();
    o.rank = rank.is_none() ? nullptr : ranks.data();
    if (tol) o.tol = *tol;
    o.method = to_enum<mct_factor_method>(method, "method");
    ContextPtr c = resolve(context);
    mct_hosvd *raw = nullptr;
    const double *xp = x.data();
    call(*c,
         [&](mct_context *ctx) { return mct_hosvd_compute(ctx, xp, s.data(), order, &o, &raw); });
    std::unique_ptr<mct_hosvd, HosvdDeleter> h(raw);

    std::vector<size_t> r(order);
    mct_hosvd_ranks(h.get(), r.data());
    py::array_t<double> core(pyshape(r));
    py::list factors, svals;
    mct_status st = mct_hosvd_core(h.get(), core.mutable_data());
    for (size_t m = 0; st == MCT_OK && m < order; m++) {
        double *up = nullptr; // the factor's own buffer, handed over: no copy of a T x r3 factor
        st = mct_hosvd_take_factor(h.get(), m, &up);
        if (st != MCT_OK) break;
        py::capsule owner(up, [](void *p) { mct_free(p); });
        py::array_t<double> u(pyshape({s[m], r[m]}), up, owner);
        size_t count = 0;
        std::vector<double> sv(std::min(s[m], product_except(s, m)));
        st = mct_hosvd_singular_values(h.get(), m, sv.data(), &count);
        if (st != MCT_OK) break;
        py::array_t<double> sa(static_cast<py::ssize_t>(count));
        std::copy(sv.begin(), sv.begin() + static_cast<std::ptrdiff_t>(count), sa.mutable_data());
        factors.append(u);
        svals.append(sa);
    }
    if (st != MCT_OK) raise_status(st, "reading the HOSVD result");
    return py::make_tuple(core, factors, svals);
}

// ---------------------------------------------------------------------------
// the paper's recognizer
// ---------------------------------------------------------------------------

mct_recognizer_options recognizer_options(const py::object &criterion, const py::object &path,
                                          double floor, double rank_tol,
                                          const py::object &products) {
    mct_recognizer_options o = mct_recognizer_options_default();
    o.criterion = to_enum<mct_criterion>(criterion, "criterion");
    o.path = to_enum<mct_path>(path, "path");
    o.products = to_enum<mct_products>(products, "products");
    o.floor = floor;
    o.rank_tol = rank_tol;
    return o;
}

struct Recognizer {
    ContextPtr ctx;
    mct_recognizer *r = nullptr;
    size_t m = 0, n = 0, t = 0;
    mct_recognizer_options o;

    Recognizer(const darray &d, const py::object &criterion, const py::object &path, double floor,
               double rank_tol, const py::object &context, const py::object &products)
        : o(recognizer_options(criterion, path, floor, rank_tol, products)) {
        auto s = array_shape(d, 3, "D", "(M, N, T)");
        m = s[0], n = s[1], t = s[2];
        ctx = resolve(context);
        const double *dp = d.data();
        call(*ctx, [&](mct_context *c) { return mct_recognizer_create(c, dp, m, n, t, &o, &r); });
    }
    Recognizer(const Recognizer &) = delete;
    Recognizer &operator=(const Recognizer &) = delete;
    ~Recognizer() {
        if (!r) return;
        std::lock_guard<std::mutex> lock(ctx->mu);
        mct_recognizer_destroy(r);
    }

    py::tuple ranks() const {
        size_t rk[3];
        mct_recognizer_ranks(r, rk);
        return py::make_tuple(rk[0], rk[1], rk[2]);
    }

    py::tuple recognize(const darray &queries) {
        bool single;
        size_t q = query_rows(queries, t, single);
        py::array_t<double> scores(pyshape(out_shape(single, q, {m, n})));
        std::vector<size_t> best(2 * q);
        const double *qp = queries.data();
        double *sp = scores.mutable_data();
        size_t *bp = best.data();
        call(*ctx, [&](mct_context *) { return mct_recognize(r, qp, q, sp, bp); });
        return py::make_tuple(scores, to_int64(best, out_shape(single, q, {2})));
    }
};

py::tuple leave_one_subject_out(const darray &d, const py::object &criterion,
                                const py::object &path, double floor, double rank_tol,
                                const py::object &context) {
    auto s = array_shape(d, 3, "D", "(M, N, T)");
    size_t m = s[0], n = s[1], t = s[2];
    mct_recognizer_options o = recognizer_options(criterion, path, floor, rank_tol, py::int_(0));
    ContextPtr c = resolve(context);
    double accuracy = 0;
    std::vector<size_t> confusion(n * n), predicted(m * n * 2);
    const double *dp = d.data();
    call(*c, [&](mct_context *ctx) {
        return mct_leave_one_subject_out(ctx, dp, m, n, t, &o, &accuracy, confusion.data(),
                                         predicted.data());
    });
    return py::make_tuple(accuracy, to_int64(confusion, {n, n}), to_int64(predicted, {m, n, 2}));
}

// ---------------------------------------------------------------------------
// beyond the paper: multilinear, nearest neighbour, PCA (lib/multilinear.c, lib/nearest.c)
// ---------------------------------------------------------------------------

struct Multilinear {
    ContextPtr ctx;
    mct_multilinear *ml = nullptr;
    size_t m = 0, n = 0, t = 0, r[3] = {0, 0, 0};
    double rank_tol = 0, ridge = 0;

    // ranks: 3 sizes (0 = numerical rank), parsed in Python (mocaptensor.options.ranks3).
    Multilinear(const darray &d, const py::object &ranks, double rank_tol_, double ridge_,
                const py::object &context)
        : rank_tol(rank_tol_), ridge(ridge_) {
        auto s = array_shape(d, 3, "D", "(M, N, T)");
        m = s[0], n = s[1], t = s[2];
        mct_multilinear_options o = mct_multilinear_options_default();
        auto rk = to_sizes(ranks, "ranks", 3, " (r1, r2, r3)");
        std::copy(rk.begin(), rk.end(), o.rank);
        o.tol = rank_tol;
        o.ridge = ridge;
        ctx = resolve(context);
        const double *dp = d.data();
        call(*ctx, [&](mct_context *c) { return mct_multilinear_create(c, dp, m, n, t, &o, &ml); });
        mct_multilinear_ranks(ml, r);
    }
    Multilinear(const Multilinear &) = delete;
    Multilinear &operator=(const Multilinear &) = delete;
    ~Multilinear() {
        if (!ml) return;
        std::lock_guard<std::mutex> lock(ctx->mu);
        mct_multilinear_destroy(ml);
    }

    py::tuple ranks() const { return py::make_tuple(r[0], r[1], r[2]); }

    py::list factors() const {
        py::list out;
        const size_t rows[3] = {m, n, t};
        for (size_t k = 0; k < 3; k++) {
            py::array_t<double> u(pyshape({rows[k], r[k]}));
            mct_multilinear_factor(ml, k, u.mutable_data());
            out.append(u);
        }
        return out;
    }

    py::array_t<double> core() const {
        py::array_t<double> z(pyshape({r[0], r[1], r[2]}));
        mct_multilinear_core(ml, z.mutable_data());
        return z;
    }

    py::tuple recognize(const darray &queries) {
        bool single;
        size_t q = query_rows(queries, t, single);
        py::array_t<double> res(pyshape(out_shape(single, q, {n})));
        py::array_t<double> sig(pyshape(out_shape(single, q, {n, r[0]})));
        std::vector<size_t> best(2 * q);
        const double *qp = queries.data();
        double *rp = res.mutable_data(), *sp = sig.mutable_data();
        size_t *bp = best.data();
        call(*ctx, [&](mct_context *) { return mct_multilinear_recognize(ml, qp, q, rp, sp, bp); });
        return py::make_tuple(res, sig, to_int64(best, out_shape(single, q, {2})));
    }

    py::tuple project(const darray &queries) {
        bool single;
        size_t q = query_rows(queries, t, single);
        py::array_t<double> as(pyshape(out_shape(single, q, {n})));
        py::array_t<double> ps(pyshape(out_shape(single, q, {m})));
        py::array_t<double> pv(pyshape(out_shape(single, q, {r[0]})));
        py::array_t<double> av(pyshape(out_shape(single, q, {r[1]})));
        std::vector<size_t> best(2 * q);
        const double *qp = queries.data();
        double *a1 = as.mutable_data(), *a2 = ps.mutable_data(), *a3 = pv.mutable_data(),
               *a4 = av.mutable_data();
        size_t *bp = best.data();
        call(*ctx,
             [&](mct_context *) { return mct_multilinear_project(ml, qp, q, a1, a2, a3, a4, bp); });
        return py::make_tuple(as, ps, pv, av, to_int64(best, out_shape(single, q, {2})));
    }

    // actions: one per signature, each >= 0 (below N is C's to check).
    py::array_t<double> synthesize(const darray &signatures, const larray &actions) {
        bool single;
        size_t q = query_rows(signatures, r[0], single, "signatures");
        auto as = shape_of(actions);
        bool ok =
            single ? as.empty() || (as.size() == 1 && as[0] == 1) : as.size() == 1 && as[0] == q;
        if (!ok)
            raise_value("actions: expected " +
                        std::string(single ? "one action" : "shape (" + std::to_string(q) + ",)") +
                        " for signatures of shape " + shape_str(shape_of(signatures)) + ", got " +
                        shape_str(as));
        std::vector<size_t> a = to_indices(actions.data(), q, "actions");
        py::array_t<double> out(pyshape(out_shape(single, q, {t})));
        const double *sp = signatures.data();
        double *op = out.mutable_data();
        call(*ctx,
             [&](mct_context *) { return mct_multilinear_synthesize(ml, sp, a.data(), q, op); });
        return out;
    }
};

struct Nearest {
    ContextPtr ctx;
    mct_nearest *nn = nullptr;
    size_t s = 0, t = 0, p = 0, c = 0, len = 0;
    int method = 0;

    // method: the mct_method value (NEAREST, NEAREST_MEAN or PCA: C says which it accepts).
    Nearest(const darray &x, const larray &labels, const py::object &method_,
            const py::object &pca_rank, double pca_energy, const py::object &context) {
        auto xs = array_shape(x, 2, "X", "(S, T) with S, T >= 1");
        s = xs[0], t = xs[1];
        std::vector<size_t> lab = index_vector(labels, s, "labels");
        mct_nearest_options o = mct_nearest_options_default();
        o.method = to_enum<mct_method>(method_, "method");
        o.pca_rank = to_size(pca_rank, "pca_rank");
        o.pca_energy = pca_energy;
        method = static_cast<int>(o.method);
        ctx = resolve(context);
        const double *xp = x.data();
        call(*ctx, [&](mct_context *cc) {
            return mct_nearest_create(cc, xp, s, t, lab.data(), &o, &nn);
        });
        mct_nearest_sizes(nn, &p, &c, &len);
    }
    Nearest(const Nearest &) = delete;
    Nearest &operator=(const Nearest &) = delete;
    ~Nearest() {
        if (!nn) return;
        std::lock_guard<std::mutex> lock(ctx->mu);
        mct_nearest_destroy(nn);
    }

    py::tuple classify(const darray &queries) {
        bool single;
        size_t q = query_rows(queries, t, single);
        py::array_t<double> dist(pyshape(out_shape(single, q, {p})));
        std::vector<size_t> near(q), lab(q);
        const double *qp = queries.data();
        double *dp = dist.mutable_data();
        call(*ctx, [&](mct_context *) {
            return mct_nearest_classify(nn, qp, q, dp, near.data(), lab.data());
        });
        auto sh = out_shape(single, q, {});
        return py::make_tuple(dist, to_int64(near, sh), to_int64(lab, sh));
    }
};

py::list list_devices() {
    size_t count = 0;
    mct_status st = mct_list_devices(nullptr, 0, &count);
    if (st != MCT_OK) raise_status(st, "mct_list_devices");
    std::vector<mct_device_info> infos(count);
    if (count) st = mct_list_devices(infos.data(), count, &count);
    if (st != MCT_OK) raise_status(st, "mct_list_devices");
    py::list out;
    for (size_t k = 0; k < std::min(count, infos.size()); k++) out.append(info_dict(infos[k]));
    return out;
}

} // namespace

PYBIND11_MODULE(_core, mod) {
    mod.doc() = "Compiled core of mocaptensor (OpenCL tensor kernels, HOSVD, recognizers); "
                "use the functions of the mocaptensor package instead. Options are the integer "
                "values of the C enums (mocaptensor.options maps the names).";

    // The one Error class is Python's (mocaptensor/errors.py); keep a reference for raising.
    py::object error = py::module_::import("mocaptensor.errors").attr("Error");
    error_class() = error.inc_ref().ptr();
    py::object overflow = py::module_::import("mocaptensor.errors").attr("SizeOverflowError");
    overflow_class() = overflow.inc_ref().ptr();
    mod.attr("Error") = error;

    py::dict statuses;
    for (int s = 0; s >= -10; s--)
        statuses[py::int_(s)] = mct_status_string(static_cast<mct_status>(s));
    mod.attr("STATUS_NAMES") = statuses;
    mod.attr("ENUMS") = enums();
    mod.attr("__version__") = mct_version_string();
    mod.attr("MAX_ORDER") = MCT_MAX_ORDER;
    mod.def(
        "status_string",
        [](int s) { return std::string(mct_status_string(static_cast<mct_status>(s))); },
        py::arg("status"), "Fixed text of an mct_status code.");

    // -- devices --------------------------------------------------------------
    py::class_<Context, ContextPtr>(mod, "Context",
                                    "An OpenCL device with fp64, its queue and its built programs.")
        .def(py::init(&make_context), py::arg("platform") = py::none(),
             py::arg("device") = py::none(), py::arg("kernel_dir") = py::none(),
             "Open the first OpenCL device with fp64 whose platform and device names contain the "
             "given substrings (case-insensitive; None accepts any, then MCT_DEVICE applies). "
             "kernel_dir: a folder of .cl sources to use instead of the embedded ones.")
        .def(
            "info",
            [](const Context &c) {
                mct_device_info i;
                mct_context_device_info(c.ctx, &i);
                return info_dict(i);
            },
            "dict with platform, device, version, driver, compute_units, global_mem_bytes, "
            "is_cpu.")
        .def("__repr__", [](const Context &c) {
            mct_device_info i;
            mct_context_device_info(c.ctx, &i);
            return "<mocaptensor.Context " + std::string(i.platform) + " / " +
                   std::string(i.device) + ">";
        });
    mod.def("default_context", &default_context,
            "The process-wide context, created on first use (honours MCT_DEVICE).");
    mod.def("list_devices", &list_devices,
            "Every OpenCL device of every platform (also those without fp64), as info dicts.");

    // -- tensor operations and HOSVD -------------------------------------------
    const auto ctx_arg = py::arg("context") = py::none();
    mod.def("unfold", &unfold, py::arg("x"), py::arg("mode"), py::arg("order"), ctx_arg,
            "order: mct_unfold_order (int).");
    mod.def("fold", &fold, py::arg("mat"), py::arg("mode"), py::arg("shape"), py::arg("order"),
            ctx_arg, "shape: sequence of int; order: mct_unfold_order (int).");
    mod.def("mode_dot", &mode_dot, py::arg("x"), py::arg("matrix"), py::arg("mode"),
            py::arg("transpose") = false, ctx_arg);
    mod.def("multi_mode_dot", &multi_mode_dot, py::arg("x"), py::arg("matrices"),
            py::arg("modes") = py::none(), py::arg("transpose") = false, ctx_arg);
    mod.def("unfolding_gram", &unfolding_gram, py::arg("x"), py::arg("mode"), ctx_arg);
    mod.def("fibre_gram", &fibre_gram, py::arg("x"), py::arg("mode"), ctx_arg);
    mod.def("hosvd", &hosvd, py::arg("x"), py::arg("rank"), py::arg("tol"), py::arg("method"),
            ctx_arg,
            "rank: None or one int per mode (0 = numerical rank); tol: float or None; "
            "method: mct_factor_method (int). Returns (core, factors, singular_values).");

    // -- the paper's recognizer ------------------------------------------------
    py::class_<Recognizer>(mod, "Recognizer",
                           "The paper's recognizer over a database D (M, N, T). criterion, path, "
                           "products: mct_criterion, mct_path, mct_products (int).")
        .def(py::init<const darray &, const py::object &, const py::object &, double, double,
                      const py::object &, const py::object &>(),
             py::arg("D"), py::arg("criterion"), py::arg("path"), py::arg("floor"),
             py::arg("rank_tol"), ctx_arg, py::arg("products") = 0)
        .def_property_readonly("ranks", &Recognizer::ranks,
                               "The database core's shape (r1, r2, r3).")
        .def_property_readonly("shape",
                               [](const Recognizer &r) { return py::make_tuple(r.m, r.n, r.t); })
        .def_property_readonly("criterion",
                               [](const Recognizer &r) { return static_cast<int>(r.o.criterion); })
        .def_property_readonly("path",
                               [](const Recognizer &r) { return static_cast<int>(r.o.path); })
        .def_property_readonly("products",
                               [](const Recognizer &r) { return static_cast<int>(r.o.products); })
        .def_property_readonly("floor", [](const Recognizer &r) { return r.o.floor; })
        .def_property_readonly("rank_tol", [](const Recognizer &r) { return r.o.rank_tol; })
        .def_property_readonly(
            "timings",
            [](const Recognizer &r) {
                double s[4];
                mct_recognizer_timings(r.r, s);
                return py::make_tuple(s[0], s[1], s[2], s[3]);
            },
            "Seconds by phase since creation: (pass over T, candidate factors, core products, "
            "comparison).")
        .def("recognize", &Recognizer::recognize, py::arg("queries"),
             "queries (Q, T) -> (scores (Q, M, N), best (Q, 2) int64); (T,) -> ((M, N), (2,)).");
    mod.def("leave_one_subject_out", &leave_one_subject_out, py::arg("D"), py::arg("criterion"),
            py::arg("path"), py::arg("floor"), py::arg("rank_tol"), ctx_arg,
            "Returns (accuracy, confusion (N, N) int64, predicted (M, N, 2) int64).");

    // -- beyond the paper --------------------------------------------------------
    py::class_<Multilinear>(mod, "Multilinear",
                            "Multilinear model (Vasilescu 2002) of a database D (M, N, T). "
                            "ranks: 3 ints (0 = numerical rank).")
        .def(py::init<const darray &, const py::object &, double, double, const py::object &>(),
             py::arg("D"), py::arg("ranks"), py::arg("rank_tol"), py::arg("ridge"), ctx_arg)
        .def_property_readonly("ranks", &Multilinear::ranks, "The core's shape (r1, r2, r3).")
        .def_property_readonly(
            "shape", [](const Multilinear &ml) { return py::make_tuple(ml.m, ml.n, ml.t); })
        .def_property_readonly("factors", &Multilinear::factors,
                               "[U1 (M, r1), U2 (N, r2), U3 (T, r3)].")
        .def_property_readonly("core", &Multilinear::core, "Z (r1, r2, r3).")
        .def_readonly("rank_tol", &Multilinear::rank_tol)
        .def_readonly("ridge", &Multilinear::ridge)
        .def("recognize", &Multilinear::recognize, py::arg("queries"),
             "queries (Q, T) -> (residuals (Q, N), signatures (Q, N, r1), best (Q, 2) int64).")
        .def("project", &Multilinear::project, py::arg("queries"),
             "queries (Q, T) -> (action_sim (Q, N), person_sim (Q, M), person (Q, r1), "
             "action (Q, r2), best (Q, 2) int64).")
        .def("synthesize", &Multilinear::synthesize, py::arg("signatures"), py::arg("actions"),
             "signatures (Q, r1), actions (Q,) int -> motions (Q, T).");
    py::class_<Nearest>(mod, "Nearest",
                        "1-NN, nearest class mean or PCA 1-NN over samples X (S, T). method: "
                        "mct_method (int: NEAREST, NEAREST_MEAN or PCA); pca_rank 0: by energy.")
        .def(py::init<const darray &, const larray &, const py::object &, const py::object &,
                      double, const py::object &>(),
             py::arg("X"), py::arg("labels"), py::arg("method"), py::arg("pca_rank"),
             py::arg("pca_energy"), ctx_arg)
        .def_readonly("method", &Nearest::method)
        .def_property_readonly("n_prototypes", [](const Nearest &nn) { return nn.p; })
        .def_property_readonly("n_classes", [](const Nearest &nn) { return nn.c; })
        .def_property_readonly(
            "length", [](const Nearest &nn) { return nn.len; },
            "T, or the number of PCA components kept.")
        .def("classify", &Nearest::classify, py::arg("queries"),
             "queries (Q, T) -> (distances (Q, P), nearest (Q,) int64, label (Q,) int64).");
}
