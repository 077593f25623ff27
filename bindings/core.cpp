// core.cpp - mocaptensor._core, the pybind11 extension over libmocaptensor.
//
// The bindings only marshal: they validate shapes (ValueError naming the
// argument and its shape), allocate every output array while holding the GIL,
// release the GIL around the C call, and map the status to an exception:
// MCT_ERR_INVALID_ARG / MCT_ERR_RANK / MCT_ERR_OVERFLOW -> ValueError with the
// context's detail, everything else -> mocaptensor.Error (status, status_name,
// detail). Inputs are py::array_t<double, c_style | forcecast>, so float64
// C-contiguous arrays reach the library without a copy.
//
// A context's OpenCL queue, kernels and last-error buffer are not safe to use
// from two threads at once, so every call on a context holds that context's
// mutex (taken after the GIL is released, never the other way round).

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/eval.h>
#include <pybind11/stl.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "mocaptensor.h"

namespace py = pybind11;

namespace {

using darray = py::array_t<double, py::array::c_style | py::array::forcecast>;

// The Python class mocaptensor.Error; created once in the module init and
// intentionally never released (it lives as long as the interpreter).
PyObject *g_error = nullptr;

// ---------------------------------------------------------------------------
// errors
// ---------------------------------------------------------------------------

[[noreturn]] void raise_value(const std::string &msg) { throw py::value_error(msg); }

[[noreturn]] void raise_status(mct_status st, const std::string &detail) {
    const char *name = mct_status_string(st);
    if (st == MCT_ERR_INVALID_ARG || st == MCT_ERR_RANK || st == MCT_ERR_OVERFLOW)
        raise_value(detail.empty() ? std::string(name) : detail);
    py::object cls = py::reinterpret_borrow<py::object>(g_error);
    py::object exc = cls(static_cast<int>(st), name, detail);
    PyErr_SetObject(g_error, exc.ptr());
    throw py::error_already_set();
}

// ---------------------------------------------------------------------------
// contexts
// ---------------------------------------------------------------------------

struct Context {
    mct_context *ctx = nullptr;
    std::mutex mu;
    Context() = default;
    Context(const Context &) = delete;
    Context &operator=(const Context &) = delete;
    ~Context() { mct_context_destroy(ctx); }
};
using ContextPtr = std::shared_ptr<Context>;

ContextPtr make_context(const std::optional<std::string> &platform,
                        const std::optional<std::string> &device,
                        const std::optional<std::string> &kernel_dir) {
    auto c = std::make_shared<Context>();
    mct_context_options o = mct_context_options_default();
    o.platform = platform ? platform->c_str() : nullptr;
    o.device = device ? device->c_str() : nullptr;
    o.kernel_dir = kernel_dir ? kernel_dir->c_str() : nullptr;
    char detail[2048] = {0};
    mct_status st;
    {
        py::gil_scoped_release nogil;
        st = mct_context_create(&o, &c->ctx, detail, sizeof detail);
    }
    if (st != MCT_OK) raise_status(st, detail);
    return c;
}

// The process-wide default context, created on first use (under the GIL, so
// once) and never destroyed: tearing OpenCL down from a static destructor at
// exit can run after the ICD has unloaded.
ContextPtr default_context() {
    static ContextPtr *def = nullptr;
    if (!def) def = new ContextPtr(make_context(std::nullopt, std::nullopt, std::nullopt));
    return *def;
}

ContextPtr resolve(const py::object &context) {
    if (context.is_none()) return default_context();
    try {
        return context.cast<ContextPtr>();
    } catch (const py::cast_error &) {
        throw py::type_error("context: expected a mocaptensor.Context or None, got " +
                             std::string(py::str(py::type::of(context).attr("__name__"))));
    }
}

// Run f(mct_context *) without the GIL and under the context's mutex; raise on failure.
template <class F>
void call(Context &c, F &&f) {
    mct_status st;
    std::string detail;
    {
        py::gil_scoped_release nogil;
        std::lock_guard<std::mutex> lock(c.mu);
        st = f(c.ctx);
        if (st != MCT_OK) detail = mct_context_last_error(c.ctx);
    }
    if (st != MCT_OK) raise_status(st, detail);
}

py::dict info_dict(const mct_device_info &i) {
    py::dict d;
    d["platform"] = std::string(i.platform);
    d["device"] = std::string(i.device);
    d["version"] = std::string(i.version);
    d["driver"] = std::string(i.driver);
    d["compute_units"] = i.compute_units;
    d["global_mem_bytes"] = i.global_mem_bytes;
    d["is_cpu"] = static_cast<bool>(i.is_cpu);
    return d;
}

// ---------------------------------------------------------------------------
// shapes
// ---------------------------------------------------------------------------

std::string shape_str(const std::vector<size_t> &s) {
    std::ostringstream o;
    o << "(";
    for (size_t k = 0; k < s.size(); k++) o << (k ? ", " : "") << s[k];
    o << (s.size() == 1 ? ",)" : ")");
    return o.str();
}

std::vector<size_t> shape_of(const py::array &a) {
    std::vector<size_t> s(static_cast<size_t>(a.ndim()));
    for (size_t k = 0; k < s.size(); k++) s[k] = static_cast<size_t>(a.shape(static_cast<py::ssize_t>(k)));
    return s;
}

std::vector<py::ssize_t> pyshape(const std::vector<size_t> &s) {
    return std::vector<py::ssize_t>(s.begin(), s.end());
}

// A tensor argument: order 1..MCT_MAX_ORDER, no empty mode.
std::vector<size_t> tensor_shape(const darray &x, const char *name) {
    std::vector<size_t> s = shape_of(x);
    if (s.empty() || s.size() > MCT_MAX_ORDER)
        raise_value(std::string(name) + ": expected a tensor of order 1 to " +
                    std::to_string(MCT_MAX_ORDER) + ", got shape " + shape_str(s));
    for (size_t v : s)
        if (v == 0) raise_value(std::string(name) + ": expected no empty mode, got shape " + shape_str(s));
    return s;
}

size_t check_mode(long long mode, size_t order, const std::string &name) {
    long long n = static_cast<long long>(order);
    if (mode < -n || mode >= n)
        raise_value(name + ": " + std::to_string(mode) + " is out of range for a tensor of order " +
                    std::to_string(order));
    return static_cast<size_t>(mode < 0 ? mode + n : mode);
}

size_t product_except(const std::vector<size_t> &s, size_t mode) {
    size_t p = 1;
    for (size_t k = 0; k < s.size(); k++)
        if (k != mode) p *= s[k];
    return p;
}

mct_unfold_order parse_order(const std::string &order) {
    if (order == "numpy") return MCT_UNFOLD_NUMPY;
    if (order == "cyclic") return MCT_UNFOLD_CYCLIC;
    raise_value("order: expected 'numpy' or 'cyclic', got '" + order + "'");
}

mct_recognizer_options recognizer_options(const std::string &criterion, const std::string &path,
                                          double floor, double rank_tol) {
    mct_recognizer_options o = mct_recognizer_options_default();
    if (criterion == "relative")
        o.criterion = MCT_CRITERION_RELATIVE;
    else if (criterion == "frobenius")
        o.criterion = MCT_CRITERION_FROBENIUS;
    else
        raise_value("criterion: expected 'relative' or 'frobenius', got '" + criterion + "'");
    if (path == "fast")
        o.path = MCT_PATH_FAST;
    else if (path == "literal")
        o.path = MCT_PATH_LITERAL;
    else if (path == "svd")
        o.path = MCT_PATH_SVD;
    else
        raise_value("path: expected 'fast', 'svd' or 'literal', got '" + path + "'");
    if (!(std::isfinite(floor) && floor >= 0))
        raise_value("floor: expected a finite number >= 0, got " + std::string(py::str(py::float_(floor))));
    if (!(rank_tol >= 0 && rank_tol < 1))
        raise_value("rank_tol: expected a number in [0, 1), got " +
                    std::string(py::str(py::float_(rank_tol))));
    o.floor = floor;
    o.rank_tol = rank_tol;
    return o;
}

std::vector<size_t> database_shape(const darray &d, size_t min_m) {
    std::vector<size_t> s = shape_of(d);
    bool ok = s.size() == 3 && s[0] >= min_m && s[1] > 0 && s[2] > 0;
    if (!ok)
        raise_value(std::string("D: expected shape (M, N, T)") +
                    (min_m > 1 ? " with M >= " + std::to_string(min_m) + " subjects" : "") +
                    ", got " + shape_str(s));
    return s;
}

py::array_t<int64_t> to_int64(const std::vector<size_t> &v, const std::vector<size_t> &shape) {
    py::array_t<int64_t> out(pyshape(shape));
    int64_t *p = out.mutable_data();
    for (size_t k = 0; k < v.size(); k++) p[k] = static_cast<int64_t>(v[k]);
    return out;
}

// ---------------------------------------------------------------------------
// tensor operations
// ---------------------------------------------------------------------------

py::array_t<double> unfold(const darray &x, long long mode, const std::string &order,
                           const py::object &context) {
    auto s = tensor_shape(x, "x");
    size_t m = check_mode(mode, s.size(), "mode");
    mct_unfold_order uo = parse_order(order);
    ContextPtr c = resolve(context);
    py::array_t<double> out(pyshape({s[m], product_except(s, m)}));
    const double *xp = x.data();
    double *op = out.mutable_data();
    call(*c, [&](mct_context *ctx) { return mct_unfold(ctx, xp, s.data(), s.size(), m, uo, op); });
    return out;
}

py::array_t<double> fold(const darray &mat, long long mode, const std::vector<long long> &shape,
                         const std::string &order, const py::object &context) {
    if (shape.empty() || shape.size() > MCT_MAX_ORDER)
        raise_value("shape: expected 1 to " + std::to_string(MCT_MAX_ORDER) + " sizes, got " +
                    std::to_string(shape.size()));
    std::vector<size_t> s;
    for (long long v : shape) {
        if (v < 1) {
            std::ostringstream o;
            o << "shape: expected sizes >= 1, got (";
            for (size_t k = 0; k < shape.size(); k++) o << (k ? ", " : "") << shape[k];
            o << (shape.size() == 1 ? ",)" : ")");
            raise_value(o.str());
        }
        s.push_back(static_cast<size_t>(v));
    }
    size_t m = check_mode(mode, s.size(), "mode");
    mct_unfold_order uo = parse_order(order);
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

// Rows of the factor after checking that it fits mode `m` of shape `s`.
size_t factor_rows(const darray &u, const std::vector<size_t> &s, size_t m, bool transpose,
                   const std::string &name) {
    auto us = shape_of(u);
    size_t axis = transpose ? 0 : 1;
    if (us.size() != 2 || us[axis] != s[m] || us[1 - axis] == 0)
        raise_value(name + ": expected shape " +
                    (transpose ? "(" + std::to_string(s[m]) + ", R)" : "(R, " + std::to_string(s[m]) + ")") +
                    " with R >= 1 for mode " + std::to_string(m) + " of a tensor of shape " +
                    shape_str(s) + (transpose ? " (transpose=True)" : "") + ", got " + shape_str(us));
    return us[1 - axis];
}

py::array_t<double> mode_dot(const darray &x, const darray &u, long long mode, bool transpose,
                             const py::object &context) {
    auto s = tensor_shape(x, "x");
    size_t m = check_mode(mode, s.size(), "mode");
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

py::array_t<double> multi_mode_dot(const darray &x, const std::vector<darray> &matrices,
                                   const std::optional<std::vector<long long>> &modes, bool transpose,
                                   const py::object &context) {
    auto s = tensor_shape(x, "x");
    std::vector<size_t> ms;
    if (modes) {
        if (modes->size() != matrices.size())
            raise_value("modes: expected one mode per matrix (" + std::to_string(matrices.size()) +
                        "), got " + std::to_string(modes->size()));
        for (size_t k = 0; k < modes->size(); k++)
            ms.push_back(check_mode((*modes)[k], s.size(), "modes[" + std::to_string(k) + "]"));
    } else {
        if (matrices.size() > s.size())
            raise_value("matrices: expected at most " + std::to_string(s.size()) +
                        " matrices for a tensor of shape " + shape_str(s) + ", got " +
                        std::to_string(matrices.size()));
        for (size_t k = 0; k < matrices.size(); k++) ms.push_back(k);
    }
    for (size_t a = 0; a < ms.size(); a++)
        for (size_t b = a + 1; b < ms.size(); b++)
            if (ms[a] == ms[b])
                raise_value("modes: expected distinct modes, mode " + std::to_string(ms[a]) +
                            " appears twice");
    if (matrices.empty()) {
        py::array_t<double> out(pyshape(s));
        std::copy(x.data(), x.data() + x.size(), out.mutable_data());
        return out;
    }
    std::vector<size_t> rows;
    std::vector<const double *> ptrs;
    auto ys = s;
    for (size_t k = 0; k < matrices.size(); k++) {
        rows.push_back(factor_rows(matrices[k], s, ms[k], transpose,
                                   "matrices[" + std::to_string(k) + "]"));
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

py::array_t<double> unfolding_gram(const darray &x, long long mode, const py::object &context) {
    auto s = tensor_shape(x, "x");
    size_t m = check_mode(mode, s.size(), "mode");
    ContextPtr c = resolve(context);
    py::array_t<double> out(pyshape({s[m], s[m]}));
    const double *xp = x.data();
    double *op = out.mutable_data();
    call(*c, [&](mct_context *ctx) { return mct_unfolding_gram(ctx, xp, s.data(), s.size(), m, op); });
    return out;
}

py::array_t<double> fibre_gram(const darray &x, long long mode, const py::object &context) {
    auto s = tensor_shape(x, "x");
    size_t m = check_mode(mode, s.size(), "mode");
    size_t f = product_except(s, m);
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

py::tuple hosvd(const darray &x, const py::object &rank, const std::optional<double> &tol,
                const std::string &method, const py::object &context) {
    auto s = tensor_shape(x, "x");
    const size_t order = s.size();
    std::vector<size_t> ranks(order, 0);
    bool have_rank = !rank.is_none();
    if (have_rank) {
        std::vector<py::object> items;
        if (py::isinstance<py::int_>(rank) || py::hasattr(rank, "__index__")) {
            items.assign(order, rank);
        } else {
            for (py::handle h : rank) items.push_back(py::reinterpret_borrow<py::object>(h));
            if (items.size() != order)
                raise_value("rank: expected " + std::to_string(order) + " entries for x of shape " +
                            shape_str(s) + ", got " + std::to_string(items.size()));
        }
        for (size_t k = 0; k < order; k++) {
            if (items[k].is_none()) continue;
            long long r = items[k].cast<long long>();
            if (r < 1)
                raise_value("rank[" + std::to_string(k) + "]: expected an int >= 1 or None, got " +
                            std::to_string(r));
            ranks[k] = static_cast<size_t>(r);
        }
    }
    mct_hosvd_options o = mct_hosvd_options_default();
    o.rank = have_rank ? ranks.data() : nullptr;
    if (tol) {
        if (!(*tol > 0 && *tol < 1))
            raise_value("tol: expected a number in (0, 1) or None, got " +
                        std::string(py::str(py::float_(*tol))));
        o.tol = *tol;
    }
    if (method == "auto")
        o.method = MCT_FACTOR_AUTO;
    else if (method == "gram")
        o.method = MCT_FACTOR_GRAM;
    else if (method == "svd")
        o.method = MCT_FACTOR_SVD;
    else
        raise_value("method: expected 'auto', 'gram' or 'svd', got '" + method + "'");
    ContextPtr c = resolve(context);
    mct_hosvd *raw = nullptr;
    const double *xp = x.data();
    call(*c, [&](mct_context *ctx) { return mct_hosvd_compute(ctx, xp, s.data(), order, &o, &raw); });
    std::unique_ptr<mct_hosvd, HosvdDeleter> h(raw);

    std::vector<size_t> r(order);
    mct_hosvd_ranks(h.get(), r.data());
    py::array_t<double> core(pyshape(r));
    py::list factors, svals;
    mct_status st = mct_hosvd_core(h.get(), core.mutable_data());
    for (size_t m = 0; st == MCT_OK && m < order; m++) {
        py::array_t<double> u(pyshape({s[m], r[m]}));
        st = mct_hosvd_factor(h.get(), m, u.mutable_data());
        if (st != MCT_OK) break;
        size_t j = product_except(s, m), count = 0;
        std::vector<double> sv(std::min(s[m], j));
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
// recognizer
// ---------------------------------------------------------------------------

struct Recognizer {
    ContextPtr ctx;
    mct_recognizer *r = nullptr;
    size_t m = 0, n = 0, t = 0;
    std::string criterion, path, products;
    double floor = 0, rank_tol = 0;

    Recognizer(const darray &d, const std::string &criterion_, const std::string &path_,
               double floor_, double rank_tol_, const py::object &context,
               const std::string &products_)
        : criterion(criterion_), path(path_), products(products_), floor(floor_),
          rank_tol(rank_tol_) {
        auto s = database_shape(d, 1);
        m = s[0];
        n = s[1];
        t = s[2];
        mct_recognizer_options o = recognizer_options(criterion, path, floor, rank_tol);
        if (products == "auto")
            o.products = MCT_PRODUCTS_AUTO;
        else if (products == "device")
            o.products = MCT_PRODUCTS_DEVICE;
        else if (products == "host")
            o.products = MCT_PRODUCTS_HOST;
        else
            raise_value("products: expected 'auto', 'device' or 'host', got '" + products + "'");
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
        auto qs = shape_of(queries);
        bool single = qs.size() == 1;
        if (!((qs.size() == 1 || qs.size() == 2) && qs.back() == t && (single || qs[0] > 0)))
            raise_value("queries: expected shape (Q, " + std::to_string(t) + ") or (" +
                        std::to_string(t) + ",), got " + shape_str(qs));
        size_t q = single ? 1 : qs[0];
        std::vector<size_t> ss = single ? std::vector<size_t>{m, n} : std::vector<size_t>{q, m, n};
        py::array_t<double> scores(pyshape(ss));
        std::vector<size_t> best(2 * q);
        const double *qp = queries.data();
        double *sp = scores.mutable_data();
        size_t *bp = best.data();
        call(*ctx, [&](mct_context *) { return mct_recognize(r, qp, q, sp, bp); });
        auto bs = single ? std::vector<size_t>{2} : std::vector<size_t>{q, 2};
        return py::make_tuple(scores, to_int64(best, bs));
    }
};

py::tuple leave_one_subject_out(const darray &d, const std::string &criterion,
                                const std::string &path, double floor, double rank_tol,
                                const py::object &context) {
    auto s = database_shape(d, 2);
    size_t m = s[0], n = s[1], t = s[2];
    mct_recognizer_options o = recognizer_options(criterion, path, floor, rank_tol);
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

const char *kErrorClass = R"PY(
class Error(RuntimeError):
    """A failure of the OpenCL device or of the C library (not of the arguments).

    Attributes
    ----------
    status : int
        The negative ``mct_status`` code.
    status_name : str
        Its fixed text (``mct_status_string``), e.g. ``"no matching OpenCL device"``.
    detail : str
        The library's detail of the failed call (OpenCL error codes, build logs).
    """

    def __init__(self, status, status_name, detail):
        super().__init__(status, status_name, detail)
        self.status = status
        self.status_name = status_name
        self.detail = detail

    def __str__(self):
        if self.detail:
            return f"{self.status_name} (status {self.status}): {self.detail}"
        return f"{self.status_name} (status {self.status})"
)PY";

}  // namespace

void register_methods(py::module_ &mod);  // appended at the end of this file

PYBIND11_MODULE(_core, mod) {
    mod.doc() = "Compiled core of mocaptensor (OpenCL tensor kernels, HOSVD, recognizer); "
                "use the functions of the mocaptensor package instead.";

    py::dict ns;
    ns["__builtins__"] = py::module_::import("builtins");
    ns["__name__"] = "mocaptensor";
    py::exec(kErrorClass, ns);
    g_error = ns["Error"].ptr();
    Py_INCREF(g_error);
    mod.attr("Error") = ns["Error"];

    py::dict statuses;
    for (int s = 0; s >= -10; s--) statuses[py::int_(s)] = mct_status_string(static_cast<mct_status>(s));
    mod.attr("STATUS_NAMES") = statuses;
    mod.attr("__version__") = mct_version_string();
    mod.attr("MAX_ORDER") = MCT_MAX_ORDER;
    mod.def("status_string", [](int s) { return std::string(mct_status_string(static_cast<mct_status>(s))); },
            py::arg("status"), "Fixed text of an mct_status code.");

    py::class_<Context, ContextPtr>(mod, "Context",
                                    "An OpenCL device with fp64, its queue and its built programs.")
        .def(py::init(&make_context), py::arg("platform") = py::none(),
             py::arg("device") = py::none(), py::arg("kernel_dir") = py::none(),
             "Open the first OpenCL device with fp64 whose platform and device names contain the "
             "given substrings (case-insensitive; None accepts any, then MCT_DEVICE applies). "
             "kernel_dir: a folder of .cl sources to use instead of the embedded ones.")
        .def("info", [](const Context &c) {
            mct_device_info i;
            mct_context_device_info(c.ctx, &i);
            return info_dict(i);
        }, "dict with platform, device, version, driver, compute_units, global_mem_bytes, is_cpu.")
        .def("__repr__", [](const Context &c) {
            mct_device_info i;
            mct_context_device_info(c.ctx, &i);
            return "<mocaptensor.Context " + std::string(i.platform) + " / " + std::string(i.device) + ">";
        });

    mod.def("default_context", &default_context,
            "The process-wide context, created on first use (honours MCT_DEVICE).");
    mod.def("list_devices", []() {
        size_t count = 0;
        mct_status st = mct_list_devices(nullptr, 0, &count);
        if (st != MCT_OK) raise_status(st, "mct_list_devices");
        std::vector<mct_device_info> infos(count);
        if (count) st = mct_list_devices(infos.data(), count, &count);
        if (st != MCT_OK) raise_status(st, "mct_list_devices");
        py::list out;
        for (size_t k = 0; k < std::min(count, infos.size()); k++) out.append(info_dict(infos[k]));
        return out;
    }, "Every OpenCL device of every platform (also those without fp64), as info dicts.");

    const auto ctx_arg = py::arg("context") = py::none();
    mod.def("unfold", &unfold, py::arg("x"), py::arg("mode"), py::arg("order") = "numpy", ctx_arg);
    mod.def("fold", &fold, py::arg("mat"), py::arg("mode"), py::arg("shape"),
            py::arg("order") = "numpy", ctx_arg);
    mod.def("mode_dot", &mode_dot, py::arg("x"), py::arg("matrix"), py::arg("mode"),
            py::arg("transpose") = false, ctx_arg);
    mod.def("multi_mode_dot", &multi_mode_dot, py::arg("x"), py::arg("matrices"),
            py::arg("modes") = py::none(), py::arg("transpose") = false, ctx_arg);
    mod.def("unfolding_gram", &unfolding_gram, py::arg("x"), py::arg("mode"), ctx_arg);
    mod.def("fibre_gram", &fibre_gram, py::arg("x"), py::arg("mode"), ctx_arg);
    mod.def("hosvd", &hosvd, py::arg("x"), py::arg("rank") = py::none(), py::arg("tol") = py::none(),
            py::arg("method") = "auto", ctx_arg,
            "Returns (core, factors, singular_values).");

    py::class_<Recognizer>(mod, "Recognizer", "The paper's recognizer over a database D (M, N, T).")
        .def(py::init<const darray &, const std::string &, const std::string &, double, double,
                      const py::object &, const std::string &>(),
             py::arg("D"), py::arg("criterion") = "relative", py::arg("path") = "fast",
             py::arg("floor") = 1e-12, py::arg("rank_tol") = 1e-10, ctx_arg,
             py::arg("products") = "auto")
        .def_property_readonly("ranks", &Recognizer::ranks, "The database core's shape (r1, r2, r3).")
        .def_property_readonly("shape", [](const Recognizer &r) { return py::make_tuple(r.m, r.n, r.t); })
        .def_readonly("criterion", &Recognizer::criterion)
        .def_readonly("path", &Recognizer::path)
        .def_readonly("floor", &Recognizer::floor)
        .def_readonly("rank_tol", &Recognizer::rank_tol)
        .def_readonly("products", &Recognizer::products)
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

    mod.def("leave_one_subject_out", &leave_one_subject_out, py::arg("D"),
            py::arg("criterion") = "relative", py::arg("path") = "fast", py::arg("floor") = 1e-12,
            py::arg("rank_tol") = 1e-10, ctx_arg,
            "Returns (accuracy, confusion (N, N) int64, predicted (M, N, 2) int64).");
    register_methods(mod);
}

// ---------------------------------------------------------------------------
// beyond the paper: multilinear, nearest neighbour, PCA (lib/methods.c)
// ---------------------------------------------------------------------------

namespace {

using larray = py::array_t<int64_t, py::array::c_style | py::array::forcecast>;

std::string num_str(double v) { return std::string(py::str(py::float_(v))); }

// ranks: None (numerical ranks), or 3 entries, each an int >= 1 or None.
void parse_ranks(const py::object &ranks, size_t out[3]) {
    out[0] = out[1] = out[2] = 0;
    if (ranks.is_none()) return;
    std::vector<py::object> items;
    for (py::handle h : ranks) items.push_back(py::reinterpret_borrow<py::object>(h));
    if (items.size() != 3)
        raise_value("ranks: expected 3 entries (r1, r2, r3), got " + std::to_string(items.size()));
    for (size_t k = 0; k < 3; k++) {
        if (items[k].is_none()) continue;
        long long r = items[k].cast<long long>();
        if (r < 1)
            raise_value("ranks[" + std::to_string(k) + "]: expected an int >= 1 or None, got " +
                        std::to_string(r));
        out[k] = static_cast<size_t>(r);
    }
}

mct_multilinear_options multilinear_options(const py::object &ranks, double tol, double ridge) {
    mct_multilinear_options o = mct_multilinear_options_default();
    parse_ranks(ranks, o.rank);
    if (!(tol >= 0 && tol < 1))
        raise_value("rank_tol: expected a number in [0, 1), got " + num_str(tol));
    if (!(std::isfinite(ridge) && ridge >= 0))
        raise_value("ridge: expected a finite number >= 0, got " + num_str(ridge));
    o.tol = tol;
    o.ridge = ridge;
    return o;
}

mct_method parse_method(const std::string &m) {
    if (m == "paper") return MCT_METHOD_PAPER;
    if (m == "multilinear") return MCT_METHOD_MULTILINEAR;
    if (m == "multilinear-projection") return MCT_METHOD_MULTILINEAR_PROJECTION;
    if (m == "nearest") return MCT_METHOD_NEAREST;
    if (m == "nearest-mean") return MCT_METHOD_NEAREST_MEAN;
    if (m == "pca") return MCT_METHOD_PCA;
    raise_value("method: expected 'paper', 'multilinear', 'multilinear-projection', 'nearest', "
                "'nearest-mean' or 'pca', got '" + m + "'");
}

mct_nearest_options nearest_options(const std::string &method, long long pca_rank,
                                    double pca_energy) {
    mct_nearest_options o = mct_nearest_options_default();
    o.method = parse_method(method);
    if (o.method != MCT_METHOD_NEAREST && o.method != MCT_METHOD_NEAREST_MEAN &&
        o.method != MCT_METHOD_PCA)
        raise_value("method: expected 'nearest', 'nearest-mean' or 'pca', got '" + method + "'");
    if (pca_rank < 0) raise_value("pca_rank: expected an int >= 1 or 0 (by energy), got " +
                                  std::to_string(pca_rank));
    if (!(pca_energy > 0 && pca_energy <= 1))
        raise_value("pca_energy: expected a number in (0, 1], got " + num_str(pca_energy));
    o.pca_rank = static_cast<size_t>(pca_rank);
    o.pca_energy = pca_energy;
    return o;
}

// Rows of a (Q, T) or (T,) query argument; `single` tells which it was.
size_t query_rows(const darray &queries, size_t t, bool &single, const char *name = "queries") {
    auto qs = shape_of(queries);
    single = qs.size() == 1;
    if (!((qs.size() == 1 || qs.size() == 2) && qs.back() == t && (single || qs[0] > 0)))
        raise_value(std::string(name) + ": expected shape (Q, " + std::to_string(t) + ") or (" +
                    std::to_string(t) + ",), got " + shape_str(qs));
    return single ? 1 : qs[0];
}

std::vector<size_t> out_shape(bool single, size_t q, std::vector<size_t> rest) {
    if (!single) rest.insert(rest.begin(), q);
    return rest;
}

// A 1-d array of non-negative int labels with n entries.
std::vector<size_t> index_vector(const larray &a, size_t n, const char *name) {
    auto s = shape_of(a);
    if (s.size() != 1 || s[0] != n)
        raise_value(std::string(name) + ": expected shape (" + std::to_string(n) + ",), got " +
                    shape_str(s));
    std::vector<size_t> v(n);
    const int64_t *p = a.data();
    for (size_t k = 0; k < n; k++) {
        if (p[k] < 0)
            raise_value(std::string(name) + "[" + std::to_string(k) +
                        "]: expected an index >= 0, got " + std::to_string(p[k]));
        v[k] = static_cast<size_t>(p[k]);
    }
    return v;
}

struct Multilinear {
    ContextPtr ctx;
    mct_multilinear *ml = nullptr;
    size_t m = 0, n = 0, t = 0, r[3] = {0, 0, 0};
    double rank_tol = 0, ridge = 0;

    Multilinear(const darray &d, const py::object &ranks, double rank_tol_, double ridge_,
                const py::object &context)
        : rank_tol(rank_tol_), ridge(ridge_) {
        auto s = database_shape(d, 1);
        m = s[0];
        n = s[1];
        t = s[2];
        mct_multilinear_options o = multilinear_options(ranks, rank_tol, ridge);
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
        call(*ctx, [&](mct_context *) {
            return mct_multilinear_project(ml, qp, q, a1, a2, a3, a4, bp);
        });
        return py::make_tuple(as, ps, pv, av, to_int64(best, out_shape(single, q, {2})));
    }

    py::array_t<double> synthesize(const darray &signatures, const larray &actions) {
        bool single;
        size_t q = query_rows(signatures, r[0], single, "signatures");
        auto as = shape_of(actions);
        bool ok = single ? as.empty() || (as.size() == 1 && as[0] == 1)
                         : as.size() == 1 && as[0] == q;
        if (!ok)
            raise_value("actions: expected " +
                        std::string(single ? "one action" : "shape (" + std::to_string(q) + ",)") +
                        " for signatures of shape " + shape_str(shape_of(signatures)) + ", got " +
                        shape_str(as));
        std::vector<size_t> a(q);
        const int64_t *ap = actions.data();
        for (size_t k = 0; k < q; k++) {
            if (ap[k] < 0 || static_cast<size_t>(ap[k]) >= n)
                raise_value("actions[" + std::to_string(k) + "]: expected an action in 0.." +
                            std::to_string(n - 1) + ", got " + std::to_string(ap[k]));
            a[k] = static_cast<size_t>(ap[k]);
        }
        py::array_t<double> out(pyshape(out_shape(single, q, {t})));
        const double *sp = signatures.data();
        double *op = out.mutable_data();
        call(*ctx, [&](mct_context *) {
            return mct_multilinear_synthesize(ml, sp, a.data(), q, op);
        });
        return out;
    }
};

struct Nearest {
    ContextPtr ctx;
    mct_nearest *nn = nullptr;
    size_t s = 0, t = 0, p = 0, c = 0, len = 0;
    std::string method;

    Nearest(const darray &x, const larray &labels, const std::string &method_, long long pca_rank,
            double pca_energy, const py::object &context)
        : method(method_) {
        auto xs = shape_of(x);
        if (xs.size() != 2 || xs[0] == 0 || xs[1] == 0)
            raise_value("X: expected shape (S, T) with S, T >= 1, got " + shape_str(xs));
        s = xs[0];
        t = xs[1];
        std::vector<size_t> lab = index_vector(labels, s, "labels");
        mct_nearest_options o = nearest_options(method, pca_rank, pca_energy);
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

py::tuple loso_samples(const darray &x, const larray &subjects, const larray &labels,
                       const std::string &method, const std::string &criterion,
                       const std::string &path, double floor, double rank_tol,
                       const py::object &ranks, double ridge, long long pca_rank,
                       double pca_energy, const py::object &context) {
    auto xs = shape_of(x);
    if (xs.size() != 2 || xs[0] == 0 || xs[1] == 0)
        raise_value("X: expected shape (S, T) with S, T >= 1, got " + shape_str(xs));
    size_t s = xs[0], t = xs[1];
    std::vector<size_t> sub = index_vector(subjects, s, "subjects");
    std::vector<size_t> lab = index_vector(labels, s, "labels");
    mct_method_options o = mct_method_options_default();
    o.method = parse_method(method);
    o.paper = recognizer_options(criterion, path, floor, rank_tol);
    o.multilinear = multilinear_options(ranks, rank_tol, ridge);
    o.nearest = nearest_options("nearest", pca_rank, pca_energy);
    size_t n = 0;
    for (size_t v : lab) n = std::max(n, v + 1);
    ContextPtr c = resolve(context);
    double accuracy = 0;
    std::vector<size_t> confusion(n * n), predicted(2 * s);
    const double *xp = x.data();
    call(*c, [&](mct_context *ctx) {
        return mct_leave_one_subject_out_samples(ctx, xp, s, t, sub.data(), lab.data(), &o,
                                                 &accuracy, confusion.data(), predicted.data());
    });
    py::array_t<int64_t> pred(pyshape({s, 2}));
    int64_t *pp = pred.mutable_data();
    for (size_t k = 0; k < 2 * s; k++)
        pp[k] = predicted[k] == MCT_NO_SUBJECT ? -1 : static_cast<int64_t>(predicted[k]);
    return py::make_tuple(accuracy, to_int64(confusion, {n, n}), pred);
}

}  // namespace

void register_methods(py::module_ &mod) {
    const auto ctx_arg = py::arg("context") = py::none();
    py::class_<Multilinear>(mod, "Multilinear",
                            "Multilinear model (Vasilescu 2002) of a database D (M, N, T).")
        .def(py::init<const darray &, const py::object &, double, double, const py::object &>(),
             py::arg("D"), py::arg("ranks") = py::none(), py::arg("rank_tol") = 1e-10,
             py::arg("ridge") = 1e-6, ctx_arg)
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
    py::class_<Nearest>(mod, "Nearest", "1-NN, nearest class mean or PCA 1-NN over samples (S, T).")
        .def(py::init<const darray &, const larray &, const std::string &, long long, double,
                      const py::object &>(),
             py::arg("X"), py::arg("labels"), py::arg("method") = "nearest",
             py::arg("pca_rank") = 0, py::arg("pca_energy") = 0.99, ctx_arg)
        .def_readonly("method", &Nearest::method)
        .def_property_readonly("n_prototypes", [](const Nearest &nn) { return nn.p; })
        .def_property_readonly("n_classes", [](const Nearest &nn) { return nn.c; })
        .def_property_readonly("length", [](const Nearest &nn) { return nn.len; },
                               "T, or the number of PCA components kept.")
        .def("classify", &Nearest::classify, py::arg("queries"),
             "queries (Q, T) -> (distances (Q, P), nearest (Q,) int64, label (Q,) int64).");
    mod.def("leave_one_subject_out_samples", &loso_samples, py::arg("X"), py::arg("subjects"),
            py::arg("labels"), py::arg("method") = "paper", py::arg("criterion") = "relative",
            py::arg("path") = "fast", py::arg("floor") = 1e-12, py::arg("rank_tol") = 1e-10,
            py::arg("ranks") = py::none(), py::arg("ridge") = 1e-6, py::arg("pca_rank") = 0,
            py::arg("pca_energy") = 0.99, ctx_arg,
            "Returns (accuracy, confusion (N, N) int64, predicted (S, 2) int64; -1: no subject).");
}
