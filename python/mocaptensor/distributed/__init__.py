"""Past one machine: leave-one-subject-out, recognition and featurizing on a Dask cluster.

The same answers as in one process, spread over the workers of a :class:`distributed.Client`
(a running ``dask scheduler`` with ``dask worker`` processes, or a :class:`distributed.LocalCluster`
made by :func:`cluster`):

:func:`evaluate`
    :func:`mocaptensor.leave_one_subject_out` on a cluster: the same accuracy, confusion and
    predictions, in the same order. The feature matrix goes to every worker once
    (``scatter(broadcast=True)``); each fold's recognizer is fitted by one task, and its fitted
    model is what the fold's query tasks depend on, so a worker fetches and builds a fold's
    recognizer once (the compiled recognizer is rebuilt lazily after a model is unpickled,
    then kept with the model in the worker's memory) and never gets the database with a task.
:func:`predict`
    A fitted :class:`~mocaptensor.MotionRecognizer` sent to every worker once, queried in chunks.
:func:`featurize`, :func:`load_corpus`
    Motion files read and turned into feature vectors on the workers, with a progress bar; the
    client holds only the feature matrix, never the motions. A bad file stops the run with the
    reader's message (it names the file and line) by default; ``skip_bad=True`` leaves such files
    out and says which.

**Chunks.** Queries (or files) go to the workers in chunks, one task each, sized so that the
overhead of a task stays under :data:`OVERHEAD_SHARE` (5%) of its time: one probe task of a
single item is timed on a worker first, and the chunk is ``ceil((TASK_OVERHEAD_S + b) /
(0.05 * t))`` items for a probe time ``t`` per item (at least 1, at most a fold's queries: a
chunk uses one fold's recognizer). :data:`TASK_OVERHEAD_S` is the scheduler's cost of one task
(scheduler, transfer of a small result, the worker's bookkeeping; measured by
``benchmarks/bench_distributed.py``); ``b`` is what a chunk of leave-one-subject-out may pay
before its queries, the fold's recognizer built on a worker that has not got it (timed by the
probe). For the paper's method a build costs a few queries, so a fold's queries usually make one
task, run in one batch as in one process; chunks that split a fold leave the scores bitwise
the same, since the C library's scores do not depend on which queries share a batch
(tests/python/test_determinism.py).

**Threads.** A task sets ``MCT_NUM_THREADS`` to its worker's thread count (the C library's
candidate loop reads it at every call) and OpenBLAS to one thread (a nanny-started worker already
has ``OPENBLAS_NUM_THREADS=1``; otherwise threadpoolctl sets it), and the C calls of one worker
process take turns (a lock), so that ``n`` worker threads keep ``n`` cores busy, not ``n * n``.

**Faults.** Every task is pure: a worker lost in the middle of a run has its tasks (and the fold
models it held) recomputed elsewhere by Dask, and the result is the same. The scattered feature
matrix is on every worker, so it survives the loss of any one.
"""

from .scheduling import (
    CONNECT_TIMEOUT_S,
    OVERHEAD_SHARE,
    TASK_OVERHEAD_S,
    add_cluster_arguments,
    chunk_size_for,
    cluster,
    cluster_of,
)
from .files import Featurized, featurize, load_corpus
from .queries import evaluate, predict, recognize_files

__all__ = [
    "CONNECT_TIMEOUT_S",
    "OVERHEAD_SHARE",
    "TASK_OVERHEAD_S",
    "Featurized",
    "add_cluster_arguments",
    "chunk_size_for",
    "cluster",
    "cluster_of",
    "evaluate",
    "featurize",
    "load_corpus",
    "predict",
    "recognize_files",
]
