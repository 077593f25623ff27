"""Past one machine: leave-one-subject-out of the paper's method on 1 and 2 Dask workers.

The workload is a synthetic corpus on disk (mocaptensor.mocap.large_corpus): M people x N
manners, one take per cell (K = M * N cells, default 30 x 10 = 300), featurized on the cluster.
In one run, on the same machine:

1. in-process `leave_one_subject_out` (the peer), then `mocaptensor.distributed.evaluate` on a
   LocalCluster of 1 and of 2 worker processes (one thread each), each after an untimed warm-up
   (worker start, OpenCL context); the results are checked identical; speed-up 1 -> 2 workers.
2. The overhead of one task: 2000 empty tasks on 2 workers (wall time per task), and the same
   query work as chunks of 1 against one task (the scheduling cost our chunks pay).
3. The database's transfer: scattering the feature matrix to every worker, and a fold's fitted
   model fetched by the other worker.
4. Memory per worker (resident set size after the run) against K.
5. The cost model T(W) = Q t_q / W + F t_fit / W + n_tasks s + W * bytes / bandwidth, with the
   numbers measured above, and what it predicts for every take of a K = 1000 corpus
   (100 people x 10 manners x 3 takes; t_q at K = 1000 from the measured K^4 growth).

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_distributed.py [--people 30] [--manners 10]

About 6 minutes on the 2-core machine when it is quiet (the 1-worker run is ~1.5 of them).
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np

import mocaptensor as mt
from mocaptensor import distributed as md
from mocaptensor.mocap.large_corpus import write_large_corpus
from mocaptensor.scaling import cost_model, machine, sweep


def _rss_mb(client) -> list[float]:
    import psutil

    rss = client.run(lambda: psutil.Process().memory_info().rss)
    return sorted(round(v / 2**20) for v in rss.values())


def _noop(x):
    return x


def evaluate_on(workers, X, subjects, labels, ref):
    with md.cluster(workers=workers) as client:
        few = [k for k, s in enumerate(subjects) if s in set(sorted(set(subjects))[:2])]
        md.evaluate(client, X[few], [subjects[k] for k in few], [labels[k] for k in few])  # warm up
        t0 = time.perf_counter()
        res = md.evaluate(client, X, subjects, labels)
        seconds = time.perf_counter() - t0
        assert res.predictions == ref.predictions and res.accuracy == ref.accuracy
        assert (res.confusion == ref.confusion).all()
        rss = _rss_mb(client)
    return seconds, rss


def overhead(X, subjects, labels):
    """(seconds per empty task, seconds per extra task of real queries, scatter s, fetch s)."""
    with md.cluster(workers=2) as client:
        client.gather(client.map(_noop, range(200)))  # warm up
        t0 = time.perf_counter()
        client.gather(client.map(_noop, range(2000)))
        empty = (time.perf_counter() - t0) / 2000 * 2  # per task, per worker (both busy)
        t0 = time.perf_counter()
        [data] = client.scatter([(X, subjects, labels)], broadcast=True, hash=False)
        scatter = time.perf_counter() - t0
        del data
        model = mt.MotionRecognizer(method="nearest-mean").fit(X, labels, subjects=subjects)
        Q = np.repeat(X[:50], 8, axis=0)  # 400 cheap queries
        md.predict(client, model, Q, chunk_size=400)  # warm up
        t = {}
        for chunk in (400, 1):
            t0 = time.perf_counter()
            md.predict(client, model, Q, chunk_size=chunk)
            t[chunk] = time.perf_counter() - t0
        per_task = (t[1] - t[400]) / (400 - 1) * 2  # the extra tasks' cost, per worker
        blob = np.ones(2**22)  # 32 MiB: a database of K = 1000 at T = 4200
        [fut] = client.scatter([blob], workers=[next(iter(client.scheduler_info()["workers"]))],
                               hash=False)
        t0 = time.perf_counter()
        client.replicate([fut], n=2)
        fetch = time.perf_counter() - t0
    return empty, per_task, scatter, fetch, blob.nbytes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--people", type=int, default=30)
    ap.add_argument("--manners", type=int, default=10)
    ap.add_argument("--memory-k", type=int, nargs="+", default=[30, 100, 300],
                    help="K values of the memory table (people = K / manners)")
    args = ap.parse_args()
    print(f"machine: {machine()}")
    K = args.people * args.manners
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        lc = write_large_corpus(tmp, args.people, args.manners, 1)
        print(f"wrote {len(lc.paths)} BVH files ({lc.n_bytes / 2**20:.1f} MiB) in "
              f"{time.perf_counter() - t0:.1f} s")
        with md.cluster(workers=2) as client:
            t0 = time.perf_counter()
            corpus = md.load_corpus(client, tmp, pattern=lc.pattern)
            sec = time.perf_counter() - t0
        print(f"featurized on 2 workers: {len(lc.paths) / sec:.0f} files/s ({sec:.1f} s)")
    X = corpus.take_vectors
    subjects = [corpus.subjects[s] for s in corpus.take_subjects]
    labels = [corpus.actions[a] for a in corpus.take_actions]
    print(f"corpus: M = {args.people}, N = {args.manners}, K = {K}, T = {X.shape[1]}, "
          f"{X.shape[0]} queries, {args.people} folds")

    few = [k for k, s in enumerate(subjects) if s in set(corpus.subjects[:2])]
    mt.leave_one_subject_out(X[few], [subjects[k] for k in few], [labels[k] for k in few])  # warm
    t0 = time.perf_counter()
    ref = mt.leave_one_subject_out(X, subjects, labels)
    local = time.perf_counter() - t0
    print(f"in process (MCT_NUM_THREADS default): {local:.1f} s, accuracy {ref.accuracy:.3f}")
    one, rss1 = evaluate_on(1, X, subjects, labels, ref)
    two, rss2 = evaluate_on(2, X, subjects, labels, ref)
    print(f"1 worker: {one:.1f} s; 2 workers: {two:.1f} s; speed-up {one / two:.2f}x "
          f"(identical predictions, accuracy, confusion)")
    print(f"worker RSS after the run at K = {K}: 1 worker {rss1} MiB, 2 workers {rss2} MiB")

    empty, per_task, scatter, fetch, db_bytes = overhead(X, subjects, labels)
    print(f"overhead per task: {1e3 * empty:.2f} ms (empty tasks), {1e3 * per_task:.2f} ms "
          "(a chunk of 1 query against one chunk of 400)")
    print(f"scatter of the feature matrix ({X.nbytes / 2**20:.1f} MiB) to 2 workers: "
          f"{scatter:.3f} s; {db_bytes / 2**20:.0f} MiB fetched by the other worker: "
          f"{fetch:.3f} s")

    # t_q(K): the paper's cost model t = c0 + a T K + b K^3 + c K^4 fitted to in-process
    # queries at K = N * (M/3, 2M/3, M) (mocaptensor.scaling), evaluated at K = 1000
    rows = sweep(people=sorted({max(2, args.people // 3), max(2, 2 * args.people // 3),
                                args.people}), manners=[args.manners], batches=[1],
                 methods=["paper"], queries=4)  # fmt: skip
    Ks = np.array([r["K"] for r in rows])
    coef = cost_model(Ks, np.array([r["T"] for r in rows]),
                      np.array([r["seconds_per_query"] for r in rows]))
    T = X.shape[1]
    def t_of(k):
        return coef[0] + coef[1] * T * k + coef[2] * k**3 + coef[3] * k**4
    print("\nper query in process: " + ", ".join(
        f"K = {r['K']}: {r['seconds_per_query']:.3f} s" for r in rows))
    print(f"fitted: t = {coef[0]:.3g} + {coef[1]:.3g} T K + {coef[2]:.3g} K^3 + {coef[3]:.3g} "
          f"K^4 s; t(1000) = {t_of(1000):.1f} s")
    t_q = one / X.shape[0]
    bandwidth = db_bytes / fetch if fetch > 0 else float("inf")
    print(f"cost model T(W) = Q t_q / W + n_tasks s + W * bytes / bandwidth: t_q(K={K}) = "
          f"{t_q:.3f} s on a worker (fit included), s = {1e3 * per_task:.2f} ms, bandwidth "
          f"{bandwidth / 2**20:.0f} MiB/s")
    t_q1000 = t_of(1000)
    Q = 3000
    x_bytes = Q * X.shape[1] * 8
    for W in (10, 100):
        compute = Q * t_q1000 / W
        sched = Q * per_task  # chunks of 1 query: one task each; the scheduler is serial
        transfer = W * x_bytes / bandwidth  # the feature matrix to every worker
        print(f"  K = 1000, every take (Q = {Q}), W = {W}: compute {compute / 3600:.2f} h, "
              f"scheduling {sched:.1f} s, feature matrix to the workers {transfer:.1f} s "
              f"-> {(compute + sched + transfer) / 3600:.2f} h")

    print("\nmemory per worker (RSS after a 1-worker LOSO) against K:")
    for k in args.memory_k:
        m = max(2, k // args.manners)
        if m * args.manners >= K:
            print(f"  K = {K}: {rss1[0]:.0f} MiB (the run above)")
            continue
        sel = [i for i, s in enumerate(subjects) if corpus.subjects.index(s) < m]
        with md.cluster(workers=1) as client:
            md.evaluate(client, X[sel], [subjects[i] for i in sel], [labels[i] for i in sel])
            print(f"  K = {m * args.manners}: {_rss_mb(client)[0]:.0f} MiB")


if __name__ == "__main__":
    main()
