"""The cluster: connecting to it, the workers' threads, and work cut in timed chunks."""

from __future__ import annotations

import argparse
import contextlib
import logging
import math
import os
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from distributed import Client, Future

#: Cost of one task in seconds on the cluster (scheduler, worker and a small result's transfer),
#: as benchmarks/bench_distributed.py measured it on the idle 2-core machine on 2026-12-17: 7.3 ms
#: for an empty task, 15.5 ms for a chunk of one query against one chunk of 400 (this value; a
#: larger value only makes larger chunks).
TASK_OVERHEAD_S = 15.5e-3
#: Largest share of a task's time that scheduling may take (the chunks are sized for it).
OVERHEAD_SHARE = 0.05
#: Seconds to wait for a scheduler before :func:`cluster` gives up.
CONNECT_TIMEOUT_S = 10.0

_C_LOCK = threading.Lock()  # the C calls of one worker process take turns (the Threads note)
_BLAS_LIMITED = False


@contextlib.contextmanager
def cluster(
    scheduler: str | None = None, workers: int | None = None, timeout: float | None = None
) -> Iterator[Client]:
    """A Dask client: of a running scheduler, or of a local cluster of worker processes.

    Parameters
    ----------
    scheduler : str, optional
        Address of a running ``dask scheduler`` (``tcp://host:port``).
    workers : int, optional
        Without ``scheduler``: start a :class:`distributed.LocalCluster` of this many worker
        processes, one thread each (closed on exit).
    timeout : float, optional
        Seconds to wait for the scheduler (default :data:`CONNECT_TIMEOUT_S`).

    Yields
    ------
    distributed.Client

    Raises
    ------
    ConnectionError
        The scheduler does not answer within ``timeout`` (the message names it).
    ValueError
        Both or neither of ``scheduler`` and ``workers``, or ``workers < 1``.
    """
    from distributed import Client, LocalCluster

    if (scheduler is None) == (workers is None):
        raise ValueError("cluster: give exactly one of scheduler and workers")
    if scheduler is not None:
        timeout = CONNECT_TIMEOUT_S if timeout is None else timeout
        try:
            client = Client(scheduler, timeout=timeout, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as e:
            raise ConnectionError(
                f"scheduler {scheduler}: no answer within {timeout:g} s ({e})"
            ) from None
        with client:
            yield client
        return
    if workers is None or workers < 1:
        raise ValueError(f"workers: expected an int >= 1, got {workers}")
    from ..limits import check_workers

    check_workers(workers)  # before any process starts
    with LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",  # any free port (the default 8787 may be taken: a warning)
        silence_logs=logging.ERROR,
    ) as local, Client(local, set_as_default=False) as client:
        yield client


def add_cluster_arguments(parser: argparse.ArgumentParser) -> None:
    """The command line's ``--scheduler`` and ``--workers`` options."""
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on the Dask cluster of this scheduler, tcp://host:port (started with: dask "
        "scheduler; its workers with: dask worker ADDRESS)",
    )
    where.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="run on a local Dask cluster of N worker processes",
    )


def cluster_of(args: argparse.Namespace) -> contextlib.AbstractContextManager[Client | None]:
    """:func:`cluster` for the command line's options, or ``None`` without them."""
    scheduler, workers = getattr(args, "scheduler", None), getattr(args, "workers", None)
    if scheduler is None and workers is None:
        return contextlib.nullcontext(None)
    return cluster(scheduler, workers)


def _worker_threads() -> None:
    """``MCT_NUM_THREADS`` = this worker's threads, OpenBLAS at one thread (the Threads note of
    :mod:`mocaptensor.distributed`)."""
    global _BLAS_LIMITED
    try:
        from distributed import get_worker

        n = get_worker().state.nthreads
    except ValueError:  # not on a worker (a local scheduler): leave the settings alone
        return
    os.environ["MCT_NUM_THREADS"] = str(max(1, n))
    if not _BLAS_LIMITED:
        if os.environ.get("OPENBLAS_NUM_THREADS") != "1":
            from threadpoolctl import threadpool_limits

            os.environ["OPENBLAS_NUM_THREADS"] = "1"  # for a library not loaded yet
            threadpool_limits(1, user_api="blas")  # and for those loaded
        _BLAS_LIMITED = True


def chunk_size_for(seconds_per_item: float, overhead: float = TASK_OVERHEAD_S) -> int:
    """Items per task so that ``overhead`` is at most :data:`OVERHEAD_SHARE` of a task's time.

    Parameters
    ----------
    seconds_per_item : float
        Measured time of one item (query or file) on a worker.
    overhead : float
        Cost of one task, seconds.

    Returns
    -------
    int
        ``ceil(overhead / (OVERHEAD_SHARE * seconds_per_item))``, at least 1.
    """
    if not seconds_per_item > 0:
        return 1
    return max(1, math.ceil(overhead / (OVERHEAD_SHARE * seconds_per_item)))


def _map_chunks(
    client: Client,
    submit: Callable[[int, int, int, bool], Future],
    sizes: Sequence[int],
    chunk: int | None,
    progress: bool,
    desc: str,
    unit: str,
    on_result: Callable[[int, int, Any], None],
) -> None:
    """Run ``submit(segment, start, stop, probe)`` over every segment of ``sizes``, in chunks.

    Each task returns ``(payload, seconds)``; ``on_result(segment, start, payload)`` is called
    as results come in (any order). Without ``chunk``, the first item runs alone first (``probe``
    True) and its time sets the chunk (:func:`chunk_size_for`); a probe's ``seconds`` may be
    ``(seconds, setup)``, ``setup`` being what a task may pay before its items on a worker that
    has not run the segment yet (a fold's recognizer built there), counted as overhead.
    """
    from distributed import as_completed

    if chunk is not None and (isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1):
        raise ValueError(f"chunk_size: expected an int >= 1 or None, got {chunk!r}")
    bar = _bar(sum(sizes), progress, desc, unit)
    pending: dict[Future, tuple[int, int, int]] = {}
    start = [0] * len(sizes)
    try:
        if chunk is None:
            seg = next((s for s, n in enumerate(sizes) if n > 0), None)
            if seg is None:
                return
            probe = submit(seg, 0, 1, True)
            payload, seconds = probe.result()
            seconds, setup = seconds if isinstance(seconds, tuple) else (seconds, 0.0)
            on_result(seg, 0, payload)
            bar.update(1)
            start[seg] = 1
            chunk = chunk_size_for(seconds, TASK_OVERHEAD_S + setup)
        for s, n in enumerate(sizes):
            for a in range(start[s], n, chunk):
                b = min(n, a + chunk)
                pending[submit(s, a, b, False)] = (s, a, b)
        for fut in as_completed(list(pending), loop=client.loop):
            s, a, b = pending.pop(fut)
            payload, _ = fut.result()
            fut.release()
            on_result(s, a, payload)
            bar.update(b - a)
    finally:
        if pending:
            client.cancel(list(pending))
        bar.close()


class _NoBar:
    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


def _bar(total: int, progress: bool, desc: str, unit: str) -> Any:
    if not progress:
        return _NoBar()
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit=unit)


