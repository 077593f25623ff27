"""Leave-one-subject-out and recognition of many queries on a Dask cluster."""

from __future__ import annotations

import operator
import os
import time
from collections.abc import Hashable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .scheduling import _C_LOCK, _map_chunks, _worker_threads
from .files import featurize

if TYPE_CHECKING:
    from distributed import Client, Future

    from ..features import FeatureSpec
    from ..recognition.estimator import MotionRecognizer
    from ..recognition.validation import LOSOResult


def _fit_fold(data: tuple, p: Hashable, params: dict) -> MotionRecognizer:
    """Task: the recognizer of fold ``p``, fitted on the other subjects' takes."""
    from ..recognition.estimator import MotionRecognizer

    _worker_threads()
    X, subjects, labels = data
    train = [k for k, s in enumerate(subjects) if s != p]
    with _C_LOCK:
        return MotionRecognizer(**params).fit(
            X[train], [labels[k] for k in train], subjects=[subjects[k] for k in train]
        )


def _query(
    model: MotionRecognizer,
    data: Any,
    rows: np.ndarray | None,
    scores: bool = False,
    probe: bool = False,
) -> tuple[tuple[np.ndarray, list, list | None, np.ndarray | None], Any]:
    """Task: ``(best (Q, 2), classes, subjects, action scores (Q, N) or None)`` of the queries
    ``data[0][rows]`` (or ``data`` itself with ``rows=None``), and the seconds they took (the
    recognizer built before the clock starts); a probe rebuilds the recognizer and returns
    ``(seconds, build seconds)``: what a chunk pays on a worker that fetches the fold's model."""
    _worker_threads()
    queries = data if rows is None else data[0][rows]
    with _C_LOCK:
        t0 = time.perf_counter()
        if probe:
            model.__dict__.pop("_recognizer", None)
        model._get_recognizer()
        t1 = time.perf_counter()
        raw, best = model._best(queries)
        seconds: Any = time.perf_counter() - t1
        if probe:
            seconds = (seconds, t1 - t0)
        actions = model._adapter.action_scores(raw, model) if scores else None
    subjects = model.__dict__.get("subjects_")
    people = None if subjects is None else subjects.tolist()
    return (best, model.classes_.tolist(), people, actions), seconds


def evaluate(
    client: Client | None,
    motions: ArrayLike,
    subjects: Sequence[Hashable],
    labels: Sequence[Hashable],
    *,
    every_take: bool = True,
    takes: str = "mean",
    chunk_size: int | None = None,
    progress: bool = False,
    **params: Any,
) -> LOSOResult:
    """Leave-one-subject-out validation on a Dask cluster, identical to the in-process run.

    Parameters
    ----------
    client : distributed.Client or None
        The cluster; None runs :func:`mocaptensor.leave_one_subject_out` in this process.
    motions, subjects, labels, every_take, takes
        As in :func:`mocaptensor.leave_one_subject_out`.
    chunk_size : int, optional
        Queries per task; default: chosen from a probe query (the Chunks note of
        :mod:`mocaptensor.distributed`).
    progress : bool
        A :mod:`tqdm` bar over the queries.
    **params
        The recognizer's parameters (``method``, ``criterion``, ``path``, ``normalizer``, ...),
        as in :func:`mocaptensor.leave_one_subject_out`.

    Returns
    -------
    LOSOResult
        The same accuracy, confusion, classes and predictions (same order) as in one process.
    """
    from ..recognition.estimator import MotionRecognizer
    from ..recognition.validation import (
        Prediction,
        _fold,
        _loso_inputs,
        _loso_result,
        _tally,
        leave_one_subject_out,
    )

    if client is None:
        return leave_one_subject_out(
            motions, subjects, labels, every_take=every_take, takes=takes, progress=progress,
            **params,
        )  # fmt: skip
    params = {**params, "takes": takes}
    MotionRecognizer(**params)._check_params()  # bad options fail here, not on a worker
    X, subjects, labels, subj, classes = _loso_inputs(motions, subjects, labels)
    folds = [_fold(X, subjects, labels, p, every_take, takes) for p in subj]
    test = [np.flatnonzero([s == p for s in subjects]) for p in subj]
    [data] = client.scatter([(X, list(subjects), list(labels))], broadcast=True, hash=False)
    models = [client.submit(_fit_fold, data, p, params) for p in subj]
    best: list[list[tuple[int, Any]]] = [[] for _ in subj]

    def submit(f: int, a: int, b: int, probe: bool) -> Future:
        if every_take:
            return client.submit(_query, models[f], data, test[f][a:b], True, probe)
        return client.submit(_query, models[f], folds[f][1][a:b], None, True, probe)  # small

    _map_chunks(
        client, submit, [len(t) for _, _, t in folds], chunk_size, progress,
        "leave one subject out", "query", lambda f, a, res: best[f].append((a, res)),
    )  # fmt: skip
    ci = {c: k for k, c in enumerate(classes.tolist())}
    confusion = np.zeros((len(classes), len(classes)), dtype=np.int64)
    predictions: list[Prediction] = []
    scores = []
    for f, p in enumerate(subj):
        parts = [res for _, res in sorted(best[f], key=operator.itemgetter(0))]
        if not parts:
            continue
        _, own, model_subjects, _ = parts[0]
        _tally(p, folds[f][2], np.concatenate([part[0] for part in parts]), own,
               model_subjects or [], ci, confusion, predictions)  # fmt: skip
        columns = [own.index(c) for c in classes.tolist()]  # as validation._class_scores
        scores.append(np.concatenate([part[3] for part in parts])[:, columns])
    return _loso_result(confusion, classes, predictions, np.vstack(scores))


def predict(
    client: Client,
    model: MotionRecognizer,
    X: ArrayLike,
    *,
    chunk_size: int | None = None,
    progress: bool = False,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Recognize many feature vectors on a Dask cluster with a fitted recognizer.

    Parameters
    ----------
    client : distributed.Client
    model : MotionRecognizer
        Fitted; sent to every worker once.
    X : array_like, shape (Q, T)
        Feature vectors.
    chunk_size : int, optional
        Queries per task (default: from a probe query, the Chunks note of
        :mod:`mocaptensor.distributed`).
    progress : bool
        A :mod:`tqdm` bar over the queries.

    Returns
    -------
    actions : ndarray, shape (Q,)
        As ``model.predict(X)``.
    subjects : ndarray, shape (Q,), or None
        The nearest subject of each query (as :meth:`~MotionRecognizer.recognize` names it:
        None entries where the method names none); None when the model has no subjects.
    """
    from ..recognition.estimator import _as_motions

    model._check_fitted()
    q = _as_motions(X, "X")
    if q.shape[1] != model.n_features_in_:
        raise ValueError(
            f"X: expected {model.n_features_in_} features per row, got shape {q.shape}"
        )
    [mf] = client.scatter([model], broadcast=True, hash=False)
    best = np.empty((q.shape[0], 2), dtype=np.int64)

    def submit(_: int, a: int, b: int, probe: bool) -> Future:
        return client.submit(_query, mf, q[a:b], None)  # the model is on every worker

    def keep(_: int, a: int, res: Any) -> None:
        best[a : a + len(res[0])] = res[0]

    _map_chunks(client, submit, [q.shape[0]], chunk_size, progress, "recognize", "query", keep)
    actions = np.asarray(model.classes_[best[:, 1]])
    people = model.__dict__.get("subjects_")
    if people is None:
        return actions, None
    names = np.empty(len(best), dtype=object)
    names[:] = [people[i] if i >= 0 else None for i in best[:, 0].tolist()]
    return actions, names


def recognize_files(
    client: Client,
    model: MotionRecognizer,
    files: Sequence[str | os.PathLike],
    spec: FeatureSpec,
    asf: str | os.PathLike | None = None,
    *,
    skip_bad: bool = False,
    progress: bool = False,
) -> list[tuple[str, Any, Any]]:
    """Motion files recognized on the cluster: ``[(file, action, nearest subject)]`` in order.

    The files are featurized on the workers (:func:`featurize`) and recognized there
    (:func:`predict`); a file whose features differ in number from the model's is a ValueError
    naming it.
    """
    feats = featurize(client, files, spec, asf=asf, skip_bad=skip_bad, progress=progress)
    if feats.matrix.shape[1] != model.n_features_in_:
        raise ValueError(
            f"{feats.paths[0]}: {feats.matrix.shape[1]} features, the corpus has "
            f"{model.n_features_in_} (different skeleton or channels)"
        )
    actions, subjects = predict(client, model, feats.matrix, progress=progress)
    names = [None] * len(actions) if subjects is None else subjects.tolist()
    return list(zip(feats.paths, actions.tolist(), names))


