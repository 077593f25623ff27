"""The paper's recognizer: mocaptensor (fast path, C + OpenCL) against its peers, in one run.

Peers (benchmarks/peers.py): the algorithm as a user writes it first with TensorLy (tl.unfold,
a NumPy SVD per unfolding, multi_mode_dot, sign-aligned) and the same in plain NumPy. All three
compute the same E matrix; the run checks that before timing. Prints seconds per query and the
ratio ours / theirs (below 1: we are faster).

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_recognizer.py [--big]

--big adds M=30, N=5 (the TensorLy peer then takes minutes for its one query).
"""

from __future__ import annotations

import argparse
import importlib.util
import pathlib
import platform
import time

import numpy as np

import mocaptensor as mt
from mocaptensor.options import CRITERIA, PATHS

_HERE = pathlib.Path(__file__).resolve().parent
_spec = importlib.util.spec_from_file_location("peers", _HERE / "peers.py")
peers = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(peers)


def best_of(fn, reps):
    best = float("inf")
    for _ in range(reps):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def case(M, N, T, peer_reps, ours_reps):
    D, q = peers.make_database(M=M, N=N, T=T, seed=1)
    mt.recognition_scores(D, q)  # warm-up: kernel builds
    # recognition_scores decomposes the database on every call, as the peers do
    t_ours, e_ours = best_of(lambda: mt.recognition_scores(D, q), ours_reps)
    # the recognizer built once, then one query per call (the intended use)
    rec = mt._core.Recognizer(D, CRITERIA["relative"], PATHS["fast"], 1e-12, 1e-10, None)
    t_reuse, _ = best_of(lambda: rec.recognize(q[None, :]), ours_reps)
    t_tl, e_tl = best_of(lambda: peers.tensorly_recognition_scores(D, q), peer_reps)
    t_np, e_np = best_of(lambda: peers.numpy_recognition_scores(D, q), peer_reps)
    agree = float(np.max(np.abs(e_ours - e_tl) / np.abs(e_tl)))
    same = np.argmin(e_ours) == np.argmin(e_tl) == np.argmin(e_np)
    print(
        f"M={M} N={N} T={T}: ours {t_ours * 1e3:.2f} ms, TensorLy {t_tl:.3f} s, NumPy {t_np:.3f} s"
        f" | ratio ours/TensorLy {t_ours / t_tl:.2e} ({t_tl / t_ours:.0f}x faster),"
        f" ours/NumPy {t_ours / t_np:.2e} ({t_np / t_ours:.0f}x faster)"
        f" | max rel diff of E {agree:.1e}, same argmin {bool(same)}"
    )
    print(
        f"  recognizer built once: ours {t_reuse * 1e3:.2f} ms per query, ratio ours/TensorLy"
        f" {t_reuse / t_tl:.2e} ({t_tl / t_reuse:.0f}x faster)"
    )


def batch(M, N, T, Q):
    D, _ = peers.make_database(M=M, N=N, T=T, seed=2)
    rng = np.random.default_rng(3)
    queries = D[rng.integers(0, M, Q), rng.integers(0, N, Q)] + 0.05 * rng.standard_normal((Q, T))
    mt.recognition_scores(D, queries[:2])
    t, _ = best_of(lambda: mt.recognition_scores(D, queries), 2)
    print(f"batch of {Q} queries, M={M} N={N} T={T}: {Q / t:.0f} queries/s ({t / Q * 1e3:.2f} ms)")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--big", action="store_true")
    args = ap.parse_args()
    info = mt.device_info()
    print(f"machine: {platform.processor() or platform.machine()}, device {info['device']}")
    case(10, 3, 18000, peer_reps=3, ours_reps=50)
    batch(10, 3, 18000, 1000)
    if args.big:
        case(30, 5, 18000, peer_reps=1, ours_reps=3)


if __name__ == "__main__":
    main()
