"""Reading speed: BVH files per second and MB/s, against NumPy's text parser on the same bytes.

The workload is a synthetic corpus on disk (mocaptensor.mocap.large_corpus, default 20 people x
10 manners x 1 take = 200 files of 64 frames). In one run: the bytes read raw (the floor), the
motion section of every file parsed by `numpy.loadtxt` (the peer: the same numbers, with the
header lines skipped, their count found beforehand and not timed), `mocaptensor.read_bvh`
(hierarchy, channels, numbers, checks), and read_bvh plus the paper's feature vector; best of
--repeat runs each. Prints files/s, MB/s and the ratio ours / numpy (time; below 1 is faster).

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_reading.py [--people 20] [--manners 10]
        [--frames 64] [--repeat 3]

About 30 s on the 2-core machine when it is quiet.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np

import mocaptensor as mt
from mocaptensor.mocap.large_corpus import write_large_corpus
from mocaptensor.scaling import machine


def best_of(fn, repeat):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def header_lines(path) -> int:
    with open(path, encoding="utf-8") as fh:
        for n, line in enumerate(fh, start=1):
            if line.strip().lower().startswith("frame time"):
                return n
    raise ValueError(f"{path}: no 'Frame Time' line")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--people", type=int, default=20)
    ap.add_argument("--manners", type=int, default=10)
    ap.add_argument("--takes", type=int, default=1)
    ap.add_argument("--frames", type=int, default=64)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    print(f"machine: {machine()}")
    with tempfile.TemporaryDirectory() as tmp:
        lc = write_large_corpus(tmp, args.people, args.manners, args.takes, n_frames=args.frames)
        paths = lc.paths
        mb = lc.n_bytes / 1e6
        skip = [header_lines(p) for p in paths]
        # the same numbers both ways, before timing
        for p, s in zip(paths[:3], skip[:3]):
            assert np.array_equal(np.loadtxt(p, skiprows=s, ndmin=2), mt.read_bvh(p).frames)
        spec = mt.FeatureSpec()
        runs = {
            "raw bytes (open + read)": lambda: [open(p, "rb").read() for p in paths],
            "numpy.loadtxt (motion section)": lambda: [
                np.loadtxt(p, skiprows=s, ndmin=2) for p, s in zip(paths, skip)],
            "mocaptensor.read_bvh": lambda: [mt.read_bvh(p) for p in paths],
            "read_bvh + features": lambda: [mt.features(mt.read_bvh(p), spec) for p in paths],
        }
        seconds = {name: best_of(fn, args.repeat) for name, fn in runs.items()}
    print(f"{len(paths)} BVH files, {args.frames} frames, {mb:.1f} MB "
          f"({lc.n_bytes / len(paths) / 1e3:.0f} kB each), best of {args.repeat}:")
    peer = seconds["numpy.loadtxt (motion section)"]
    for name, sec in seconds.items():
        print(f"  {name:32s} {len(paths) / sec:9.0f} files/s {mb / sec:8.1f} MB/s   "
              f"ours/numpy {sec / peer:5.2f}")


if __name__ == "__main__":
    main()
