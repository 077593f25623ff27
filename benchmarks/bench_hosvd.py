"""The HOSVD: mocaptensor against TensorLy's tucker(init="svd", n_iter_max=0), in one run.

TensorLy's Tucker with the SVD initialisation and no iteration is the HOSVD: a truncated SVD of
each unfolding (here at full multilinear rank) and the core by mode products. Ours runs each
method: "auto" (the Gram of the smaller side of each unfolding, refined to the SVD's accuracy,
LAPACK's SVD where a Gram cannot be trusted; the default), "gram" (the Gram alone) and "svd"
(LAPACK's SVD of every unfolding). Before timing, the run checks that ours and TensorLy's
agree (singular values, reconstruction). Prints the best time of each and the ratio
ours / TensorLy (below 1: we are faster), with the route (host BLAS on a CPU device, or
MCT_HOSVD_ROUTE=device for the OpenCL kernels).

    python benchmarks/bench_hosvd.py [--small-only] [--reps N]

Threads: OpenBLAS's (OPENBLAS_NUM_THREADS), the same for TensorLy's NumPy and for us.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
import tensorly as tl
from tensorly.decomposition import tucker

import mocaptensor as mt


def best_of(fn, reps):
    best, out = float("inf"), None
    for _ in range(reps):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def case(shape, reps, peer_reps, methods):
    rng = np.random.default_rng(5)
    x = rng.standard_normal(shape)
    rank = [min(s, x.size // s) for s in shape]
    tl.set_backend("numpy")
    t_tl, (tl_core, tl_factors) = best_of(
        lambda: tucker(x, rank=rank, init="svd", n_iter_max=0), peer_reps
    )
    line = f"{'x'.join(map(str, shape))} ({x.nbytes / 1e6:.1f} MB): TensorLy {t_tl * 1e3:.1f} ms"
    tl_rec = tl.tucker_to_tensor((tl_core, tl_factors))
    for method in methods:
        mt.hosvd(x, method=method)  # warm-up (kernel builds on the device route)
        t, res = best_of(lambda: mt.hosvd(x, method=method), reps)
        rec = res.to_tensor()
        err = float(np.max(np.abs(rec - tl_rec)) / np.max(np.abs(x)))
        sv = max(
            float(np.max(np.abs(np.linalg.norm(tl.unfold(tl_core, n), axis=1) - s[: rank[n]])))
            / float(s[0])
            for n, s in enumerate(res.singular_values)
        )
        line += (
            f" | {method} {t * 1e3:.1f} ms, ours/TensorLy {t / t_tl:.3g} ({t_tl / t:.1f}x faster),"
            f" rank {res.rank}, reconstruction vs TensorLy {err:.1e}, singular values {sv:.1e}"
        )
    print(line, flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--small-only", action="store_true", help="skip 100x20x18000 (TensorLy: ~1 min)")
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args()
    info = mt.device_info()
    route = os.environ.get("MCT_HOSVD_ROUTE", "host" if info.get("is_cpu", True) else "device")
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs,"
        f" device {info['device']}, route {route},"
        f" OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', '(unset)')}"
    )
    case((10, 3, 18000), args.reps, 3, ["auto", "gram", "svd"])
    if not args.small_only:
        case((100, 20, 18000), max(1, args.reps // 3), 1, ["auto", "gram"])


if __name__ == "__main__":
    main()
