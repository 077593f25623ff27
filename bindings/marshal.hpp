// marshal.hpp - the marshalling helpers of mocaptensor._core (bindings/core.cpp).
//
// Everything here moves values between Python and C and checks only what is needed to do that
// safely: the ndim and sizes of arrays (they size the output arrays that the bindings allocate),
// Python ints that must fit a size_t or a C enum (a too-large one is SizeOverflowError, a
// ValueError and an OverflowError, naming the
// argument, a negative size ValueError), and mode indices (they pick the output's shape). The
// ranges of options (floor, tol, ridge, ranks, enum values...) are the C library's to check; its
// MCT_ERR_INVALID_ARG, MCT_ERR_RANK and MCT_ERR_OVERFLOW come back as ValueError with the
// context's detail, every other status as mocaptensor.Error(status, status_name, detail).
//
// A context's OpenCL queue, kernels and last-error buffer are not safe to use from two threads
// at once, so every call on a context holds that context's mutex (taken after the GIL is
// released, never the other way round).
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <climits>
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "mocaptensor.h"

namespace marshal {

namespace py = pybind11;

using darray = py::array_t<double, py::array::c_style | py::array::forcecast>;
using larray = py::array_t<int64_t, py::array::c_style | py::array::forcecast>;

// ---------------------------------------------------------------------------
// errors
// ---------------------------------------------------------------------------

// mocaptensor.errors.Error, taken at module init and intentionally never released (it lives
// as long as the interpreter).
inline PyObject *&error_class() {
    static PyObject *cls = nullptr;
    return cls;
}

[[noreturn]] inline void raise_value(const std::string &msg) { throw py::value_error(msg); }

// mocaptensor.errors.SizeOverflowError (a ValueError and an OverflowError), taken at module
// init like error_class().
inline PyObject *&overflow_class() {
    static PyObject *cls = nullptr;
    return cls;
}

[[noreturn]] inline void raise_overflow(const std::string &msg) {
    PyErr_SetString(overflow_class() ? overflow_class() : PyExc_OverflowError, msg.c_str());
    throw py::error_already_set();
}

[[noreturn]] inline void raise_status(mct_status st, const std::string &detail) {
    const char *name = mct_status_string(st);
    if (st == MCT_ERR_INVALID_ARG || st == MCT_ERR_RANK || st == MCT_ERR_OVERFLOW)
        raise_value(detail.empty() ? std::string(name) : detail);
    py::object cls = py::reinterpret_borrow<py::object>(error_class());
    py::object exc = cls(static_cast<int>(st), name, detail);
    PyErr_SetObject(error_class(), exc.ptr());
    throw py::error_already_set();
}

// ---------------------------------------------------------------------------
// Python ints -> C integers
// ---------------------------------------------------------------------------

inline std::string text(py::handle h) { return std::string(py::str(h)); }

// operator.index(h): an int (np.int64 too), TypeError naming the argument otherwise.
inline py::object as_int(py::handle h, const std::string &name) {
    PyObject *i = PyNumber_Index(h.ptr());
    if (!i) {
        PyErr_Clear();
        throw py::type_error(name + ": expected an int, got " +
                             std::string(py::str(py::type::of(h).attr("__name__"))));
    }
    return py::reinterpret_steal<py::object>(i);
}

// A size: ValueError when negative, OverflowError when it does not fit a size_t.
inline size_t to_size(py::handle h, const std::string &name) {
    py::object i = as_int(h, name);
    if (PyObject_RichCompareBool(i.ptr(), py::int_(0).ptr(), Py_LT) == 1)
        raise_value(name + ": expected an int >= 0, got " + text(i));
    size_t v = PyLong_AsSize_t(i.ptr());
    if (v == static_cast<size_t>(-1) && PyErr_Occurred()) {
        PyErr_Clear();
        raise_overflow(name + ": " + text(i) + " does not fit in a C size_t");
    }
    return v;
}

// The integer value of a C enum; the C function says whether it is one of the enum's values.
template <class E> E to_enum(py::handle h, const std::string &name) {
    py::object i = as_int(h, name);
    int overflow = 0;
    long v = PyLong_AsLongAndOverflow(i.ptr(), &overflow);
    if (overflow || v < INT_MIN || v > INT_MAX)
        raise_overflow(name + ": " + text(i) + " does not fit in a C int (an mct_ enum value)");
    return static_cast<E>(v);
}

// The C enums, for tests/python/test_options.py to compare with mocaptensor.options.
using Names = std::initializer_list<std::pair<const char *, int>>;
inline py::dict names(Names items) {
    py::dict d;
    for (const auto &kv : items) d[kv.first] = kv.second;
    return d;
}
#define MCT_E(v) std::make_pair(#v, static_cast<int>(v))
inline py::dict enums() {
    py::dict all;
    all["mct_status"] = names({MCT_E(MCT_OK), MCT_E(MCT_ERR_INVALID_ARG), MCT_E(MCT_ERR_NOMEM),
                               MCT_E(MCT_ERR_OVERFLOW), MCT_E(MCT_ERR_NO_DEVICE),
                               MCT_E(MCT_ERR_NO_FP64), MCT_E(MCT_ERR_BUILD), MCT_E(MCT_ERR_OPENCL),
                               MCT_E(MCT_ERR_LAPACK), MCT_E(MCT_ERR_RANK), MCT_E(MCT_ERR_IO)});
    all["mct_unfold_order"] = names({MCT_E(MCT_UNFOLD_NUMPY), MCT_E(MCT_UNFOLD_CYCLIC)});
    all["mct_factor_method"] =
        names({MCT_E(MCT_FACTOR_AUTO), MCT_E(MCT_FACTOR_GRAM), MCT_E(MCT_FACTOR_SVD)});
    all["mct_criterion"] = names({MCT_E(MCT_CRITERION_RELATIVE), MCT_E(MCT_CRITERION_FROBENIUS)});
    all["mct_path"] = names({MCT_E(MCT_PATH_FAST), MCT_E(MCT_PATH_LITERAL), MCT_E(MCT_PATH_SVD)});
    all["mct_products"] =
        names({MCT_E(MCT_PRODUCTS_AUTO), MCT_E(MCT_PRODUCTS_DEVICE), MCT_E(MCT_PRODUCTS_HOST)});
    all["mct_method"] = names({MCT_E(MCT_METHOD_PAPER), MCT_E(MCT_METHOD_MULTILINEAR),
                               MCT_E(MCT_METHOD_MULTILINEAR_PROJECTION), MCT_E(MCT_METHOD_NEAREST),
                               MCT_E(MCT_METHOD_NEAREST_MEAN), MCT_E(MCT_METHOD_PCA)});
    return all;
}
#undef MCT_E

// A sequence of sizes (0 = numerical rank where they are ranks); `count` entries when given.
inline std::vector<size_t> to_sizes(py::handle seq, const std::string &name,
                                    std::optional<size_t> count = std::nullopt,
                                    const std::string &what = "") {
    if (!py::isinstance<py::sequence>(seq) || py::isinstance<py::str>(seq))
        throw py::type_error(name + ": expected a sequence of ints, got " +
                             std::string(py::str(py::type::of(seq).attr("__name__"))));
    auto items = py::reinterpret_borrow<py::sequence>(seq);
    if (count && items.size() != *count)
        raise_value(name + ": expected " + std::to_string(*count) + " entries" + what + ", got " +
                    std::to_string(items.size()));
    std::vector<size_t> out;
    for (size_t k = 0; k < items.size(); k++)
        out.push_back(to_size(items[k], name + "[" + std::to_string(k) + "]"));
    return out;
}

// A mode of a tensor of order `order`, negative counting from the end (NumPy's convention).
inline size_t to_mode(py::handle h, size_t order, const std::string &name) {
    py::object i = as_int(h, name);
    int overflow = 0;
    long long v = PyLong_AsLongLongAndOverflow(i.ptr(), &overflow);
    long long n = static_cast<long long>(order);
    if (overflow || v < -n || v >= n)
        raise_value(name + ": " + text(i) + " is out of range for a tensor of order " +
                    std::to_string(order));
    return static_cast<size_t>(v < 0 ? v + n : v);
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

inline ContextPtr make_context(const std::optional<std::string> &platform,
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

// The process-wide default context, created on first use (under the GIL, so once) and never
// destroyed: tearing OpenCL down from a static destructor at exit can run after the ICD has
// unloaded.
inline ContextPtr default_context() {
    static ContextPtr *def = nullptr;
    if (!def) def = new ContextPtr(make_context(std::nullopt, std::nullopt, std::nullopt));
    return *def;
}

inline ContextPtr resolve(const py::object &context) {
    if (context.is_none()) return default_context();
    try {
        return context.cast<ContextPtr>();
    } catch (const py::cast_error &) {
        throw py::type_error("context: expected a mocaptensor.Context or None, got " +
                             std::string(py::str(py::type::of(context).attr("__name__"))));
    }
}

// Run f(mct_context *) without the GIL and under the context's mutex; raise on failure.
template <class F> void call(Context &c, F &&f) {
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

inline py::dict info_dict(const mct_device_info &i) {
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

inline std::string shape_str(const std::vector<size_t> &s) {
    std::ostringstream o;
    o << "(";
    for (size_t k = 0; k < s.size(); k++) o << (k ? ", " : "") << s[k];
    o << (s.size() == 1 ? ",)" : ")");
    return o.str();
}

inline std::vector<size_t> shape_of(const py::array &a) {
    std::vector<size_t> s(static_cast<size_t>(a.ndim()));
    for (size_t k = 0; k < s.size(); k++)
        s[k] = static_cast<size_t>(a.shape(static_cast<py::ssize_t>(k)));
    return s;
}

inline std::vector<py::ssize_t> pyshape(const std::vector<size_t> &s) {
    return std::vector<py::ssize_t>(s.begin(), s.end());
}

// A tensor argument: order 1..MCT_MAX_ORDER, no empty mode.
inline std::vector<size_t> tensor_shape(const darray &x, const char *name) {
    std::vector<size_t> s = shape_of(x);
    if (s.empty() || s.size() > MCT_MAX_ORDER)
        raise_value(std::string(name) + ": expected a tensor of order 1 to " +
                    std::to_string(MCT_MAX_ORDER) + ", got shape " + shape_str(s));
    for (size_t v : s)
        if (v == 0)
            raise_value(std::string(name) + ": expected no empty mode, got shape " + shape_str(s));
    return s;
}

// a * b, or ValueError naming `what` when it (or its bytes as doubles) does not fit a size_t
inline size_t checked_mul(size_t a, size_t b, const std::string &what) {
    if (a != 0 && b > SIZE_MAX / sizeof(double) / a)
        raise_value(what + ": " + std::to_string(a) + " x " + std::to_string(b) +
                    " doubles do not fit in memory (size_t overflow)");
    return a * b;
}

inline size_t product_except(const std::vector<size_t> &s, size_t mode) {
    size_t p = 1;
    for (size_t k = 0; k < s.size(); k++)
        if (k != mode) p = checked_mul(p, s[k], "shape " + shape_str(s));
    return p;
}

// Rows of the factor after checking that it fits mode `m` of shape `s`.
inline size_t factor_rows(const darray &u, const std::vector<size_t> &s, size_t m, bool transpose,
                          const std::string &name) {
    auto us = shape_of(u);
    size_t axis = transpose ? 0 : 1;
    if (us.size() != 2 || us[axis] != s[m] || us[1 - axis] == 0)
        raise_value(name + ": expected shape " +
                    (transpose ? "(" + std::to_string(s[m]) + ", R)"
                               : "(R, " + std::to_string(s[m]) + ")") +
                    " with R >= 1 for mode " + std::to_string(m) + " of a tensor of shape " +
                    shape_str(s) + (transpose ? " (transpose=True)" : "") + ", got " +
                    shape_str(us));
    return us[1 - axis];
}

// A database D (M, N, T) or samples X (S, T): `ndim` modes, none empty.
inline std::vector<size_t> array_shape(const darray &d, size_t ndim, const char *name,
                                       const char *want) {
    std::vector<size_t> s = shape_of(d);
    bool ok = s.size() == ndim;
    for (size_t v : s) ok = ok && v > 0;
    if (!ok) raise_value(std::string(name) + ": expected shape " + want + ", got " + shape_str(s));
    return s;
}

// Rows of a (Q, T) or (T,) query argument; `single` tells which it was. (Q = 0 is C's to
// refuse.)
inline size_t query_rows(const darray &queries, size_t t, bool &single,
                         const char *name = "queries") {
    auto qs = shape_of(queries);
    single = qs.size() == 1;
    if (!((qs.size() == 1 || qs.size() == 2) && qs.back() == t))
        raise_value(std::string(name) + ": expected shape (Q, " + std::to_string(t) + ") or (" +
                    std::to_string(t) + ",), got " + shape_str(qs));
    return single ? 1 : qs[0];
}

// The shape of a per-query output: `rest`, with Q in front unless the query was 1-d.
inline std::vector<size_t> out_shape(bool single, size_t q, std::vector<size_t> rest) {
    if (!single) rest.insert(rest.begin(), q);
    return rest;
}

// n indices (labels, actions) as size_t: each must be >= 0 (its upper bound is C's to check).
inline std::vector<size_t> to_indices(const int64_t *p, size_t n, const char *name) {
    std::vector<size_t> v(n);
    for (size_t k = 0; k < n; k++) {
        if (p[k] < 0)
            raise_value(std::string(name) + "[" + std::to_string(k) +
                        "]: expected an index >= 0, got " + std::to_string(p[k]));
        v[k] = static_cast<size_t>(p[k]);
    }
    return v;
}

// A 1-d array of n indices.
inline std::vector<size_t> index_vector(const larray &a, size_t n, const char *name) {
    auto s = shape_of(a);
    if (s.size() != 1 || s[0] != n)
        raise_value(std::string(name) + ": expected shape (" + std::to_string(n) + ",), got " +
                    shape_str(s));
    return to_indices(a.data(), n, name);
}

// size_t results as an int64 array of the given shape.
inline py::array_t<int64_t> to_int64(const std::vector<size_t> &v,
                                     const std::vector<size_t> &shape) {
    py::array_t<int64_t> out(pyshape(shape));
    int64_t *p = out.mutable_data();
    for (size_t k = 0; k < v.size(); k++) p[k] = static_cast<int64_t>(v[k]);
    return out;
}

} // namespace marshal
