"""Memory limits: what a requested size would allocate, checked before it is allocated.

A size that a user can ask for (the frames of a feature vector, the people of a synthesized
corpus, the takes and cells of a corpus) is turned into an estimate of the bytes it needs, and
refused with a :class:`SizeLimitError` (a ``ValueError``) stating the estimate when that exceeds
:func:`available_bytes`: ``MOCAPTENSOR_MAX_BYTES`` when set, else the machine's physical memory,
or less when the process has an address-space limit (``ulimit -v``, ``prlimit --as``). The
estimates are upper bounds of the peak within a small factor (they count the float64 arrays of
the corpus, the per-take work of the features and the recognizer's database, coordinates and
K x K matrices, K = M N); they are there to refuse what cannot fit, long before it is tried,
not to predict the peak exactly.

The recognizers' sizes are checked where they enter: :meth:`MotionRecognizer.fit
<mocaptensor.MotionRecognizer.fit>` (:func:`check_model`: the database, and the fast path's bases
where the C library would build them, up to its budget ``MCT_FAST_MAX_BYTES``), a batch of
queries (:func:`query_chunk`: one call when it fits, else chunks of queries that fit, the
results of all kept; refused where one query a call does not fit),
:func:`mocaptensor.recognition_scores` (:func:`check_queries`) and ``mocaptensor benchmark``.
The C library cuts a batch into chunks of its own (about 256 MiB of candidates' arrays); the
estimates count one such chunk.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .features import FeatureSpec

__all__ = [
    "FAST_BUDGET_DEFAULT",
    "FAST_BUDGET_ENV",
    "MAX_BYTES_ENV",
    "WORKER_BYTES",
    "SizeLimitError",
    "available_bytes",
    "bases_bytes",
    "check_bytes",
    "check_demo_corpus",
    "check_model",
    "check_queries",
    "check_workers",
    "corpus_bytes",
    "fast_budget",
    "format_bytes",
    "model_bytes",
    "query_chunk",
    "query_sizes",
    "recognition_bytes",
]

#: Environment variable: the most bytes one request may need (an int, e.g. ``8000000000``).
MAX_BYTES_ENV = "MOCAPTENSOR_MAX_BYTES"

_DOUBLE = 8
_NAME_BYTES = 80  # a feature name "<joint>.<channel>@<row>" and its list slot


class SizeLimitError(ValueError):
    """A requested size that would need more memory than is available.

    Attributes
    ----------
    what : str
        What was asked for (e.g. ``"--frames 1000000000"`` or a corpus folder).
    needed, available : int
        The estimate and the limit, bytes.
    """

    def __init__(
        self, what: str, needed: int, available: int, detail: str = "", disk: bool = False
    ) -> None:
        self.what, self.needed, self.available = what, needed, available
        if disk:
            text = f"{what} needs about {format_bytes(needed)}{detail} (free {format_bytes(available)})"
        else:
            source = MAX_BYTES_ENV if os.environ.get(MAX_BYTES_ENV) else "physical memory"
            text = (f"{what} needs about {format_bytes(needed)} of memory{detail} (available "
                    f"{format_bytes(available)}: {source}; {MAX_BYTES_ENV} sets the limit)")  # fmt: skip
        super().__init__(text)


def format_bytes(n: int | float) -> str:
    """``n`` bytes as ``"1.2 GB"`` (decimal units, 2 significant digits at least)."""
    for unit, scale in (("PB", 1e15), ("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{int(n)} B"


def _address_space_room() -> int | None:
    """Bytes the address-space limit leaves beside what the process maps now, or None."""
    try:
        import resource

        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    except (ImportError, OSError, ValueError):
        return None
    if soft == resource.RLIM_INFINITY:
        return None
    mapped = 0
    try:
        with open("/proc/self/statm", encoding="ascii") as fh:
            mapped = int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        pass
    return max(soft - mapped, 0)


def available_bytes() -> int:
    """The most bytes one request may need.

    Returns
    -------
    int
        ``$MOCAPTENSOR_MAX_BYTES`` if set (a non-negative int, else ValueError naming it);
        otherwise the physical memory (``os.sysconf``), lowered to the room an address-space
        limit leaves. Without either (an unusual platform): no limit (a very large int).
    """
    env = os.environ.get(MAX_BYTES_ENV)
    if env:
        try:
            value = int(env)
        except ValueError:
            raise ValueError(f"{MAX_BYTES_ENV}: expected an int of bytes, got {env!r}") from None
        if value < 0:
            raise ValueError(f"{MAX_BYTES_ENV}: expected an int of bytes >= 0, got {value}")
        return value
    try:
        limit = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        limit = 1 << 62
    room = _address_space_room()
    return limit if room is None else min(limit, room)


def check_bytes(what: str, needed: int, detail: str = "") -> None:
    """Raise :class:`SizeLimitError` when ``needed`` bytes exceed :func:`available_bytes`.

    Parameters
    ----------
    what : str
        What was asked for, the start of the message (``"--frames 1000000000"``).
    needed : int
        The estimate, bytes.
    detail : str
        Inserted after the estimate (e.g. ``" for 30 takes x 62 channels"``).
    """
    available = available_bytes()
    if needed > available:
        raise SizeLimitError(what, int(needed), available, detail)


def recognition_bytes(m: int, n: int, t: int) -> int:
    """Upper estimate of a recognizer over a database of shape (m, n, t), bytes.

    K = M N: one scaled copy of the database (the estimator's or the library's, K T doubles),
    the T-mode basis U3 (K T at most), and at most three more K T where the build takes another
    route than the Gram one (LAPACK's SVD of the T-mode unfolding: a copy and its vectors; the
    literal path's copy; device products: D and U3^T on the device and U3^T on the host); the
    fast path's K x K matrices (4 K^2). The host HOSVD no longer copies U3 nor makes C0 by a
    pass of its own (lib/hosvd_host.c), so 5 K T, where it was 8.
    """
    k = m * n
    return _DOUBLE * (5 * k * t + 4 * k * k)


def corpus_bytes(
    n_takes: int, n_cells: tuple[int, int], n_rows: int, n_channels: int, n_frames: int = 0
) -> int:
    """Upper estimate of loading a corpus and fitting a recognizer on it, bytes.

    Parameters
    ----------
    n_takes : int
        K, the takes read.
    n_cells : (int, int)
        (M, N): subjects and actions of the tensor.
    n_rows, n_channels : int
        Rows of a feature matrix (the frames, or 2 / 3 with a summary) and its channels D:
        T = n_rows D.
    n_frames : int
        Frames a take is resampled to (even with a summary); default `n_rows`.

    Returns
    -------
    int
        The take vectors (K T doubles) and their copies in the evaluation (two more), one take's
        work while its features are computed (about 8 arrays of n_frames x D), the feature names
        (one string each) and :func:`recognition_bytes` of (M, N, T).
    """
    t = n_rows * n_channels
    work = 8 * max(n_frames, n_rows) * n_channels
    m, n = n_cells
    return _DOUBLE * (3 * n_takes * t + work) + _NAME_BYTES * t + recognition_bytes(m, n, t)


_DEMO_FILE_BYTES = 60_000  # one synthesized walk as BVH (64 frames: 58 kB)


def check_demo_corpus(
    n_people: int, spec: FeatureSpec, folder: str | os.PathLike, what: str = ""
) -> None:
    """Refuse a synthesized gait corpus (``demo``, 3 walks a person) that would not fit.

    Parameters
    ----------
    n_people : int
        People asked for (``--people``); below 1 is a ValueError.
    spec : FeatureSpec
        The features it will be loaded with.
    folder : str or path-like
        Where its BVH files go: their disk space (about 60 kB a file) is checked too.
    what : str
        The start of the message; default ``"--people <n_people>"``.

    Raises
    ------
    SizeLimitError
        Memory (:func:`corpus_bytes` of its 3 n_people takes) or disk space short, stating the
        estimate.
    """
    from .features import feature_channels
    from .mocap.gait_corpus import synthesize_gait_corpus

    if n_people < 1:
        raise ValueError(f"--people: expected an int >= 1, got {n_people}")
    takes = 3 * n_people
    what = what or f"--people {n_people}"
    motion = synthesize_gait_corpus(1, n_frames=2)[0][2]  # its channels, cheaply
    channels = len(feature_channels(motion, spec))
    rows = spec.n_frames if spec.summary is None else (2 if spec.summary == "stats" else 3)
    need = corpus_bytes(takes, (n_people, 3), rows, channels, spec.n_frames)
    check_bytes(what, need, f" for {takes} takes of {rows * channels} features")
    place = Path(folder)
    while not place.exists() and place != place.parent:
        place = place.parent
    free = shutil.disk_usage(place).free
    if takes * _DEMO_FILE_BYTES > free:
        raise SizeLimitError(what, takes * _DEMO_FILE_BYTES, free,
                             f" of disk in {place} for {takes} BVH files", disk=True)  # fmt: skip


# ---- the recognizers: a database, its fast path's bases, a batch of queries ---------------------

#: Environment variable of the C library: the fast path's budget for the bases route, bytes
#: (``lib/recognize_fast.c``; past it the recognizer takes the svd path, the same scores).
FAST_BUDGET_ENV = "MCT_FAST_MAX_BYTES"
#: The C library's default of that budget (``MCT_UPDATE_BYTES``, 1 GiB).
FAST_BUDGET_DEFAULT = 1 << 30
_C_CHUNK_DOUBLES = 32 << 20  # lib/recognize_batch.c: a chunk of queries' arrays, doubles


def fast_budget() -> float:
    """The bases route's budget as the C library reads it: ``$MCT_FAST_MAX_BYTES`` when it
    is a positive number, else :data:`FAST_BUDGET_DEFAULT` (bytes)."""
    env = os.environ.get(FAST_BUDGET_ENV, "").strip()
    try:
        value = float(env) if env else 0.0
    except ValueError:
        value = 0.0  # C's strtod reads no number: the default
    return value if value > 0 else float(FAST_BUDGET_DEFAULT)


def _device_products() -> bool:
    """Whether the fast path takes the bases route: device products (a device that is not a
    CPU), or ``MCT_FAST_ROUTE=bases``; True (the larger estimate) when the device is unknown."""
    if os.environ.get("MCT_FAST_ROUTE") == "bases":
        return True
    try:
        from .device import device_info

        return not bool(device_info().get("is_cpu", False))
    except Exception:  # noqa: BLE001 - no device: the recognizer will say so itself
        return True


def bases_bytes(k: int, r3: int) -> int:
    """The bases route's arrays for K cells and T-mode rank r3, bytes: the singular values and
    vectors of C0 without each row (K r3 + K r3^2), and C0 in every basis with its device copy
    (2 K^2 r3). The C library's budget compares K r3 (r3 + K) doubles with it."""
    return _DOUBLE * (k * r3 + k * r3 * r3 + 2 * k * k * r3)


def model_bytes(method: str, m: int, n: int, t: int, n_samples: int, path: str = "fast") -> int:
    """Upper estimate of fitting recognizer `method` on (m, n, t) cells or n_samples takes of
    length t, bytes: the tensor methods :func:`recognition_bytes` (and :func:`bases_bytes` where
    the paper's fast path would build the bases, r3 <= min(K, T)); the others the takes and
    their copies (the estimator's, the C library's or the NumPy model's, the PCA's: 6 S T)."""
    if method in ("paper", "multilinear", "multilinear-projection"):
        need = recognition_bytes(m, n, t)
        k = m * n
        if method == "paper" and path == "fast" and _bases_route(k, min(k, t)):
            need += bases_bytes(k, min(k, t))
        return need
    return _DOUBLE * 6 * n_samples * t


def _bases_route(k: int, r3: int) -> bool:
    """Whether the C library's fast path would build the bases (lib/recognize_fast.c)."""
    return _device_products() and _DOUBLE * k * r3 * (r3 + k) <= fast_budget()


def check_model(method: str, m: int, n: int, t: int, n_samples: int, path: str = "fast") -> None:
    """Refuse a recognizer whose fit would not fit in memory, before it is built.

    Parameters
    ----------
    method, path : str
        The recognizer (:data:`mocaptensor.recognition.METHODS`) and the paper's path.
    m, n, t : int
        Subjects, actions and the length T of a feature vector (the database's shape).
    n_samples : int
        Training takes.

    Raises
    ------
    SizeLimitError
        Naming the database's shape and the estimate; where the fast path's bases alone do not
        fit, naming :data:`FAST_BUDGET_ENV` (lower it, or use ``path="svd"``: the same scores).
    """
    need, available = model_bytes(method, m, n, t, n_samples, path), available_bytes()
    if need <= available:
        return
    k = m * n
    without = model_bytes(method, m, n, t, n_samples, "svd")
    if without <= available < need:
        budget = fast_budget()
        raise SizeLimitError(
            f"{FAST_BUDGET_ENV} {budget:.0f} (the fast path's bases budget)", need, available,
            f" for the bases of K = {k} cells (r3 <= {min(k, t)}); lower it below "
            f"{format_bytes(8 * k * min(k, t) * (min(k, t) + k))} or pass path='svd' (the same "
            "scores)",
        )
    shape = f"({m}, {n}, {t})" if method in ("paper", "multilinear", "multilinear-projection") \
        else f"({n_samples}, {t})"  # fmt: skip
    raise SizeLimitError(f"method={method!r} on X of shape {shape}", need, available,
                         f" for T = {t} features")  # fmt: skip


def _paper_chunk(m: int, n: int, ranks: tuple[int, ...], n_queries: int, device: bool) -> int:
    """Bytes of the C library's chunk of queries (lib/recognize_batch.c mct_compressed_scores:
    the queries whose candidates' device arrays, ``per`` doubles a query, take 32 Mi doubles):
    its query arrays (query_batch_alloc, downdate_alloc: R + 1 + K + 2 R + R^2 + 2 K R + K + 1
    a query), with device products every candidate's factors on the host and the device
    (about 2 per), with host products each thread's scratch (a candidate's, and the routes')."""
    k = m * n
    r1, r2, r3 = (int(r) for r in ranks)
    big_r = r3 + 1
    per = k * ((r1 * n + r1 * r2 + big_r) * big_r + r1 * r2 * r3 + r1 * m + r2 * n)
    chunk = max(1, min(n_queries, _C_CHUNK_DOUBLES // per if per else n_queries))
    batch = 3 * big_r + 2 + 2 * k + big_r * big_r + 2 * k * big_r
    if device:
        return _DOUBLE * chunk * (batch + 2 * per)
    thread = 4 * k * big_r + (r1 * n + r1 * r2) * big_r + r1 * r2 * r3 + m * m + n * n
    thread += 3 * big_r * big_r + r1 * m + r2 * n
    return _DOUBLE * (chunk * batch + (os.cpu_count() or 1) * thread)


def _inner_chunk(n_queries: int, length: int, rows: int) -> int:
    """Bytes of the device buffers of the C library's inner products of n_queries vectors of
    `length` with `rows` rows (lib/tensor.c mct_dev_inner: 16 Mi doubles of queries a chunk)."""
    chunk = max(1, min(n_queries, (16 << 20) // max(length, 1)))
    return _DOUBLE * chunk * (length + rows)


def query_sizes(est: Any, n_queries: int, t: int) -> tuple[int, int, int]:
    """What a batch of queries costs a fitted MotionRecognizer `est`, bytes: (its results a
    query, which every query keeps; its work a query, which only a chunk's queries hold at
    once; the work of a call whatever its size).

    The results: the method's scores (S a query: M N, N, or the S training takes), the best
    indices and the per-action scores; the work: the queries' copies (normalized: 3 T, scaled to
    unit magnitude: T; a query that is not float64 in C order is one more) and the C library's
    per-query arrays;
    per call: the paper's chunk of candidates (:func:`_paper_chunk`) or the literal path's copy
    of the database and its HOSVD (6 K T).
    """
    method = est.method
    copies = 3 * t if est.__dict__.get("normalizer_") is not None else 0
    if est.__dict__.get("scale_", 1.0) != 1.0:
        copies += t
    classes = len(est.classes_)
    fixed = 0
    if method == "paper":
        m, n, _ = est.database_.shape
        out, work = m * n + classes, 0
        if est.path == "literal":
            fixed = _DOUBLE * 6 * m * n * t
        else:
            fixed = _paper_chunk(m, n, est.ranks_, n_queries, _device_products())
    elif method in ("multilinear", "multilinear-projection"):
        m, n, _ = est.database_.shape
        r1, r2, r3 = est.ranks_
        out = classes * (2 + r1) if method == "multilinear" else m + n + r1 + r2 + classes
        work, fixed = r3 + 1, _inner_chunk(n_queries, t, r3)
    elif method in ("nearest", "nearest-mean", "pca"):
        s = classes if method == "nearest-mean" else est.samples_.shape[0]
        length = est.ranks_[0] if method == "pca" else t
        out, work = s + classes, s + (length if method == "pca" else 0) + 2
        fixed = _inner_chunk(n_queries, length, s) + (_inner_chunk(n_queries, t, length)
                                                       if method == "pca" else 0)  # fmt: skip
    else:  # the NumPy models: projections (2 T), the differences to the means (N T, or N k)
        out, work = 2 * classes, 2 * t + (classes * t if method == "invariant-mean" else classes)
    return _DOUBLE * (out + 6), _DOUBLE * (work + copies), fixed


def query_chunk(est: Any, n_queries: int, t: int, what: str = "X") -> int:
    """Queries per call so that a batch of `n_queries` fits in memory: all of them when they
    fit, else the most that do (the results of all are kept); SizeLimitError stating the
    estimate when even one query per call does not fit.

    Parameters
    ----------
    est : MotionRecognizer
        Fitted.
    n_queries, t : int
        The batch's shape (Q, T).
    what : str
        The argument's name, for the message.
    """
    keep, work, fixed = query_sizes(est, n_queries, t)
    available = available_bytes()
    if n_queries * (keep + work) + fixed <= available:
        return max(n_queries, 1)
    room = available - n_queries * keep - fixed
    if room < work:
        raise SizeLimitError(f"{what} of {n_queries} queries (shape ({n_queries}, {t}))",
                             n_queries * keep + work + fixed, available,
                             f" for method={est.method!r}, even one query a call")  # fmt: skip
    return max(1, min(n_queries, room // work))


def check_queries(what: str, m: int, n: int, t: int, n_queries: int) -> None:
    """Refuse :func:`mocaptensor.recognition_scores` of a database (m, n, t) and n_queries
    queries that would not fit (the fast path's database side, the scores, the C chunk)."""
    k = m * n
    need = model_bytes("paper", m, n, t, k) + _DOUBLE * n_queries * (k + 6)
    need += _paper_chunk(m, n, (min(m, n * t), min(n, m * t), min(k, t)), n_queries,
                         _device_products())
    check_bytes(f"{what} of {n_queries} queries (D of shape ({m}, {n}, {t}))", need)


#: A local Dask worker process with the package loaded (Python, NumPy, SciPy, scikit-learn,
#: the extension and PoCL), resident bytes: 0.22 GB measured after a small predict, rounded up.
WORKER_BYTES = 250_000_000


def check_workers(n_workers: int, what: str = "") -> None:
    """Refuse a local cluster of `n_workers` processes that would not fit in memory
    (:data:`WORKER_BYTES` each), before any is started; `what` starts the message (default
    ``"workers <n>"``)."""
    detail = f" for {n_workers} worker processes of about {format_bytes(WORKER_BYTES)}"
    check_bytes(what or f"workers {n_workers}", n_workers * WORKER_BYTES, detail)
