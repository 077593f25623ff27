"""``mocaptensor benchmark``: a scaling sweep of the recognizers, for the people who run them.

For every combination of the sweep's axes (K = M * N database cells, T = frames * channels, the
batch of queries per call, the number of Dask workers, the method) a recognizer is fitted on a
synthetic gait database (:mod:`mocaptensor.mocap.large_corpus`: M people x N manners, features
computed in memory, no files) and timed on queries of people it does not know: in this process
(``workers`` 0, one ``MotionRecognizer._best`` call per batch) or on a local Dask cluster of
that many worker processes (:func:`mocaptensor.distributed.predict`, the batch as its chunk;
the timed call includes sending the fitted model to the workers), after one untimed warm-up
call. The table (printed and written as CSV) gives seconds per query;
the PNG draws them against K on log axes with the fitted cost model of each method:
``t(K) = c0 + a T K + b K^3 + c K^4`` (non-negative least squares over the sweep's points;
the paper's recognizer costs one pass over the data, K secular solves of O(K^2) and K cores of
O(K^3) per query, ``docs/design.md``), and states the machine.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import textwrap
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["COLUMNS", "add_arguments", "cost_model", "machine", "run", "sweep"]

COLUMNS = ("method", "M", "N", "K", "T", "batch", "workers", "queries", "seconds",
           "seconds_per_query")  # fmt: skip


def machine() -> str:
    """One line: CPU model and cores, OS, Python, NumPy, the OpenCL device, date (UTC)."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            cpu = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")),
                       cpu)  # fmt: skip
    except OSError:
        pass
    try:
        from . import device_info

        info = device_info()
        device = f"{info['platform']} / {info['device']}"
    except Exception as e:  # noqa: BLE001 - the table is still worth having without a device
        device = f"no device ({e})"
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    return (f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, Python "
            f"{platform.python_version()}, NumPy {np.__version__}, device {device}, "
            f"{now}")  # fmt: skip


def _features(
    people: range, n_manners: int, frames: int, seed: int
) -> tuple[np.ndarray, list, list]:
    """Feature vectors of take 1 of every (person, manner): X (K, T), subjects, manners."""
    from .features import FeatureSpec, features
    from .mocap.large_corpus import manner_names, synthesize_take

    spec = FeatureSpec(n_frames=frames)
    names = manner_names(n_manners)
    rows, subjects, labels = [], [], []
    for p in people:
        for m in range(n_manners):
            rows.append(features(synthesize_take(p, m, 1, seed=seed), spec))
            subjects.append(p)
            labels.append(names[m])
    return np.stack(rows), subjects, labels


def sweep(
    people: Sequence[int] = (5, 10, 20, 40, 100),
    manners: Sequence[int] = (3,),
    frames: Sequence[int] = (64,),
    batches: Sequence[int] = (1, 16),
    workers: Sequence[int] = (0,),
    methods: Sequence[str] = ("paper", "nearest"),
    queries: int = 16,
    seed: int = 0,
    progress: bool = False,
) -> list[dict[str, Any]]:
    """Time every combination of the axes; one row (a dict of :data:`COLUMNS`) each.

    ``queries`` is the least number of timed queries per row (at least one batch; on ``W``
    workers at least ``2 W`` batches, so that every worker has work).
    """
    from .recognition.estimator import MotionRecognizer

    rows: list[dict[str, Any]] = []
    for w in sorted(set(workers)):
        clients = _clients(w)
        with clients as client:
            for m_count in people:
                for n_count in manners:
                    for f in frames:
                        X, subj, lab = _features(range(m_count), n_count, f, seed)
                        nq = max([queries, *batches]) * max(1, 2 * w)
                        Q, _, _ = _features(range(m_count, m_count + -(-nq // n_count)), n_count,
                                            f, seed)  # fmt: skip
                        for method in methods:
                            model = MotionRecognizer(method=method).fit(X, lab, subjects=subj)
                            for b in batches:
                                n = max(queries, b) * max(1, 2 * w) // b * b
                                sec = _time(model, Q[:n], b, client)
                                rows.append(dict(zip(COLUMNS, (
                                    method, m_count, n_count, m_count * n_count, X.shape[1], b, w,
                                    n, sec, sec / n))))  # fmt: skip
                                if progress:
                                    _print_row(rows[-1])
    return rows


def _clients(w: int) -> Any:
    import contextlib

    if w == 0:
        return contextlib.nullcontext(None)
    from .distributed import cluster

    return cluster(workers=w)


def _time(model: Any, Q: np.ndarray, batch: int, client: Any) -> float:
    """Seconds for all queries Q, in batches (after an untimed warm-up call)."""
    if client is None:
        model._best(Q[:batch])
        t0 = time.perf_counter()
        for a in range(0, len(Q), batch):
            model._best(Q[a : a + batch])
        return time.perf_counter() - t0
    from .distributed import predict

    predict(client, model, Q[: 2 * batch], chunk_size=batch)  # the workers build the recognizer
    t0 = time.perf_counter()
    predict(client, model, Q, chunk_size=batch)
    return time.perf_counter() - t0


def cost_model(K: np.ndarray, T: np.ndarray, seconds: np.ndarray) -> np.ndarray:
    """Non-negative ``(c0, a, b, c)`` of ``t = c0 + a T K + b K^3 + c K^4``, fitted to the points
    in relative terms (each point weighted by 1 / t)."""
    from scipy.optimize import nnls

    K, T, t = (np.asarray(v, dtype=float) for v in (K, T, seconds))
    basis = np.stack([np.ones_like(K), T * K, K**3, K**4], axis=1)
    scale = basis.max(axis=0)
    coef, _ = nnls(basis / scale / t[:, None], np.ones_like(t))
    return np.asarray(coef / scale)


def _print_row(row: dict[str, Any]) -> None:
    print(f"{row['method']:>12} K={row['K']:>5} T={row['T']:>6} batch={row['batch']:>4} "
          f"workers={row['workers']:>2}: {1e3 * row['seconds_per_query']:10.3f} ms/query",
          flush=True)  # fmt: skip


def table(rows: list[dict[str, Any]]) -> str:
    """The rows as a fixed-width text table."""
    head = f"{'method':>22} {'K':>5} {'T':>6} {'batch':>5} {'workers':>7} {'ms/query':>11}"
    lines = [head] + [
        f"{r['method']:>22} {r['K']:>5} {r['T']:>6} {r['batch']:>5} {r['workers']:>7} "
        f"{1e3 * r['seconds_per_query']:>11.3f}"
        for r in rows
    ]
    return "\n".join(lines)


def plot(rows: list[dict[str, Any]], path: Path, title: str) -> None:
    """Seconds per query against K (log-log), a series per (method, T, batch, workers), each
    method's fitted cost model drawn at its series' T."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5.5))
    series: dict[tuple, list[dict[str, Any]]] = {}
    for r in rows:
        series.setdefault((r["method"], r["T"], r["batch"], r["workers"]), []).append(r)
    for key, pts in series.items():
        pts = sorted(pts, key=lambda r: r["K"])
        K = np.array([r["K"] for r in pts], dtype=float)
        t = np.array([r["seconds_per_query"] for r in pts])
        line = ax.loglog(K, t, "o", label=f"{key[0]}, T={key[1]}, batch {key[2]}, "
                         f"{key[3] or 'no'} workers")[0]  # fmt: skip
        if len(pts) >= 2:
            c0, a, b, c = cost_model(K, np.full_like(K, key[1]), t)
            k = np.geomspace(K.min(), K.max(), 50)
            ax.loglog(k, c0 + a * key[1] * k + b * k**3 + c * k**4, "-", color=line.get_color(),
                      lw=1, alpha=0.7)  # fmt: skip
    ax.set_xlabel("K = M x N database cells")
    ax.set_ylabel("seconds per query")
    ax.set_title("time per query (points) and fitted t = c0 + a T K + b K^3 + c K^4 (lines)",
                 fontsize=9)  # fmt: skip
    fig.text(0.01, 0.005, "\n".join(textwrap.wrap(title, 160)), fontsize=6)
    ax.legend(fontsize=6)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    fig.savefig(path, dpi=120)
    plt.close(fig)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``mocaptensor benchmark``."""
    ints: dict[str, Any] = {"type": int, "nargs": "+"}
    p.add_argument("--people", **ints, default=[5, 10, 20, 40, 100],
                   help="M values (default: 5 10 20 40 100)")  # fmt: skip
    p.add_argument("--manners", **ints, default=[3], help="N values (default: 3)")
    p.add_argument("--frames", **ints, default=[64],
                   help="frames per take; T = frames x 42 channels (default: 64)")  # fmt: skip
    p.add_argument("--batch", **ints, default=[1, 16],
                   help="queries per call, the chunk on a cluster (default: 1 16)")  # fmt: skip
    p.add_argument("--workers", **ints, default=[0],
                   help="0: in this process; W: a local Dask cluster of W processes (default: 0)")
    p.add_argument("--methods", nargs="+", default=["paper", "nearest"],
                   help="recognizers (default: paper nearest)")  # fmt: skip
    p.add_argument("--queries", type=int, default=16, help="timed queries per row (default: 16)")
    p.add_argument("--seed", type=int, default=0, help="seed of the synthetic corpus")
    p.add_argument("--out", default="benchmark-output",
                   help="folder for benchmark.csv and benchmark.png (default: benchmark-output)")


def _check_sizes(args: argparse.Namespace) -> None:
    """SizeLimitError (mocaptensor.limits) naming the largest row of the sweep that would not
    fit in memory: its takes and queries (twice each, as built) and the largest model."""
    from .features import FeatureSpec, feature_channels
    from .limits import check_bytes, model_bytes
    from .mocap.large_corpus import synthesize_take

    channels = len(feature_channels(synthesize_take(0, 0, 1, n_frames=2), FeatureSpec(n_frames=2)))
    nq = max([args.queries, *args.batch]) * max(1, 2 * max(args.workers))
    m, n, f = max(args.people), max(args.manners), max(args.frames)
    t = channels * f
    need = 16 * (m * n + nq) * t + max(model_bytes(x, m, n, t, m * n) for x in args.methods)
    check_bytes(f"--people {m} --manners {n} --frames {f} with {nq} queries", need,
                f" for T = {t} features")  # fmt: skip


def run(args: argparse.Namespace) -> int:
    """``mocaptensor benchmark``: the sweep, its table, CSV and plot."""
    from .reports import check_outputs, write_csv

    check_outputs(args)
    for name in ("people", "manners", "frames", "batch", "queries"):
        values = getattr(args, name)
        if min(values if isinstance(values, list) else [values]) < 1:
            raise ValueError(f"--{name}: expected ints >= 1, got {values}")
    if min(args.workers) < 0 or min(args.manners) < 2 or min(args.people) < 2:
        raise ValueError("--workers >= 0, --people >= 2 and --manners >= 2 are required")
    _check_sizes(args)
    stated = machine()
    print(f"machine: {stated}")
    rows = sweep(args.people, args.manners, args.frames, args.batch, args.workers, args.methods,
                 args.queries, args.seed, progress=True)  # fmt: skip
    print(table(rows))
    for key in dict.fromkeys((r["method"], r["batch"], r["workers"]) for r in rows):
        pts = [r for r in rows if (r["method"], r["batch"], r["workers"]) == key]
        c0, a, b, c = cost_model(*(np.array([r[k] for r in pts]) for k in
                                   ("K", "T", "seconds_per_query")))  # fmt: skip
        print(f"cost model {key[0]}, batch {key[1]}, {key[2]} workers: t = {c0:.3g} + {a:.3g} "
              f"T K + {b:.3g} K^3 + {c:.3g} K^4 s")  # fmt: skip
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(str(out / "benchmark.csv"), COLUMNS, [[r[k] for k in COLUMNS] for r in rows])
    plot(rows, out / "benchmark.png", stated)
    print(f"wrote {out / 'benchmark.csv'} and {out / 'benchmark.png'}")
    return 0
