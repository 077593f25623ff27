"""Fitting on one corpus and recognizing another (``mocaptensor evaluate --train A --test B``).

The test corpus's labels are matched to the training corpus's by name, or by an explicit map
(``--map test_label=train_label``). The recognizer is fitted on the training takes of the shared
labels only, so every answer is a label the test corpus has; test takes whose label has no
counterpart are not scored, and are reported. With a grid of several candidates the feature
setting and the method are chosen on the training corpus alone (:func:`~.selection.select`).

**Skeletons.** Feature vectors are compared channel by channel, and every channel of every
:class:`~mocaptensor.features.FeatureSpec` representation of this version (Euler angles, their
sines and cosines, rotation vectors, quaternions, joint positions, and their summaries) belongs
to a named joint: none is skeleton-independent. Two corpora can be crossed under a feature
setting only where its channels have the same names on both (the same skeleton, or a common
subset of joints chosen with ``include``); settings that differ are dropped from the grid, and
when none is left the error names the first differing channel.

**Centring.** Under a setting that centres each subject (``.../centred``,
:mod:`~mocaptensor.features.subject_centering`) the training subjects are centred on their takes
of the shared labels (their labels are known) and every test subject on all its takes, whatever
their labels (none is read); with a test subject of a single take those settings are dropped.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..features import FeatureSpec
from .estimator import _label_array, _unique_sorted
from .selection import Grid, Selection, _normalizer, select
from .statistics import wilson_interval
from .takes import FeatureCache, Takes

__all__ = ["CrossCorpusResult", "compatible_features", "cross_corpus", "parse_label_map"]


def parse_label_map(items: Sequence[str] | None) -> dict[str, str]:
    """``["test=train", ...]`` as ``{test: train}``; ValueError naming a malformed entry."""
    out: dict[str, str] = {}
    for item in items or ():
        test, sep, train = item.partition("=")
        if not sep or not test or not train:
            raise ValueError(f"--map: expected TEST_LABEL=TRAIN_LABEL, got {item!r}")
        if test in out and out[test] != train:
            raise ValueError(f"--map: {test!r} mapped twice ({out[test]!r} and {train!r})")
        out[test] = train
    return out


@dataclass
class CrossCorpusResult:
    """Result of :func:`cross_corpus`.

    Attributes
    ----------
    accuracy : float
        Correct recognitions / scored test takes.
    correct, queries : int
    interval : (float, float)
        Wilson 95% interval of the accuracy.
    classes : ndarray, shape (N,)
        The shared labels (training names), sorted: the model's classes.
    confusion : ndarray of int64, shape (N, N)
        Rows: true label (mapped), columns: recognized label, both as ``classes``.
    unmatched_test : list
        Test labels with no counterpart in the training corpus (their takes are not scored).
    unmatched_train : list
        Training labels that no test label maps to (left out of the model).
    predictions : list of (str, hashable, hashable)
        ``(path, true label, recognized label)`` per scored test take.
    selection : Selection
        The feature setting and method (chosen on the training corpus when the grid had
        several), with its inner leave-one-subject-out accuracy.
    dropped : dict of str to str
        Feature settings left out because the two corpora's channels differ, and the first
        differing channel.
    """

    accuracy: float
    correct: int
    queries: int
    interval: tuple[float, float]
    classes: np.ndarray
    confusion: np.ndarray
    unmatched_test: list
    unmatched_train: list
    predictions: list[tuple[str, Hashable, Hashable]]
    selection: Selection
    dropped: dict[str, str] = field(default_factory=dict)


def _first_difference(a: list[str], b: list[str]) -> str:
    for k, (x, y) in enumerate(zip(a, b)):
        if x != y:
            return f"channel {k}: {x!r} in the training corpus, {y!r} in the test corpus"
    return f"{len(a)} channels in the training corpus, {len(b)} in the test corpus"


def compatible_features(
    train: FeatureCache, test: FeatureCache, grid: Grid
) -> tuple[Grid, dict[str, str]]:
    """The grid without the feature settings whose channels differ between the two corpora,
    and the dropped settings with their first difference.

    Raises
    ------
    ValueError
        When every setting differs (naming the first difference and that no feature setting of
        this version is skeleton-independent).
    """
    keep: dict = {}
    dropped: dict[str, str] = {}
    for name, entry in grid.features.items():
        spec = FeatureSpec(**entry[0])
        a, b = train.names(spec), test.names(spec)
        if a == b:
            keep[name] = entry
        else:
            dropped[name] = _first_difference(a, b)
    if not keep:
        name, why = next(iter(dropped.items()))
        raise ValueError(
            f"test corpus: its features differ from the training corpus's under features "
            f"{name!r} ({why}): different skeletons. No feature setting of this version is "
            "skeleton-independent (every channel belongs to a named joint); cross two corpora "
            "with the same joint names, or a common subset of joints (FeatureSpec include=)"
        )
    return Grid(keep, grid.methods, grid.rule), dropped


def _centrable(grid: Grid, subjects: Sequence[Hashable], dropped: dict[str, str]) -> Grid:
    """`grid` without its centred settings when a test subject has a single take (recorded in
    `dropped`, with why)."""
    counts: dict[Hashable, int] = {}
    for s in subjects:
        counts[s] = counts.get(s, 0) + 1
    lone = [s for s, n in counts.items() if n < 2]
    plain = grid.without_centring() if lone else grid
    for name in grid.features:
        if name not in plain.features:
            dropped[name] = (f"test subject {lone[0]!r} has 1 take; a setting that centres each "
                             "subject's takes needs at least 2")  # fmt: skip
    return plain


def cross_corpus(
    train: Takes,
    test: Takes,
    grid: Grid,
    label_map: Mapping[str, str] | None = None,
) -> CrossCorpusResult:
    """Fit on the `train` takes, recognize the `test` takes of the labels they share.

    Parameters
    ----------
    train, test : Takes
        The two corpora (:func:`~.takes.read_takes`, :func:`~.takes.named_takes`).
    grid : Grid
        Candidates: one entry each for a fixed setting and method, several to choose among them
        by leave-one-subject-out on `train` alone (:func:`~.selection.select`).
    label_map : mapping of str to str, optional
        Test label -> training label; a test label not in the map keeps its name.

    Returns
    -------
    CrossCorpusResult

    Raises
    ------
    ValueError
        A map entry naming a label neither corpus has, no shared label, or different skeletons
        (see the module docstring).
    """
    label_map = dict(label_map or {})
    train_labels, test_labels = set(train.labels), set(test.labels)
    for t, r in label_map.items():
        if t not in test_labels:
            raise ValueError(
                f"--map: {t!r} is not a label of the test corpus ({sorted(test_labels)})"
            )
        if r not in train_labels:
            raise ValueError(
                f"--map: {r!r} is not a label of the training corpus ({sorted(train_labels)})"
            )
    mapped = [label_map.get(lab, lab) for lab in test.labels]
    shared = sorted(set(mapped) & train_labels)
    if not shared:
        raise ValueError(
            f"test corpus: none of its labels {sorted(test_labels)} is a label of the training "
            f"corpus {sorted(train_labels)}; give --map TEST_LABEL=TRAIN_LABEL"
        )
    unmatched_test = sorted({lab for lab, m in zip(test.labels, mapped) if m not in train_labels})
    unmatched_train = sorted(train_labels - set(shared))
    fit_takes = [k for k, lab in enumerate(train.labels) if lab in set(shared)]
    query_takes = [k for k, m in enumerate(mapped) if m in set(shared)]
    fit_cache = FeatureCache([train.motions[k] for k in fit_takes])
    query_cache = FeatureCache([test.motions[k] for k in query_takes])
    grid, dropped = compatible_features(fit_cache, query_cache, grid)
    grid = _centrable(grid, test.subjects, dropped)
    fit_subjects = [train.subjects[k] for k in fit_takes]
    fit_labels = [train.labels[k] for k in fit_takes]
    if len(grid.candidates()) > 1:
        choice = select(fit_cache, fit_subjects, fit_labels, grid)
    else:
        (f, m), = grid.candidates()
        spec = FeatureSpec(**grid.features[f][0])
        choice = Selection(
            f, m, spec, _normalizer(grid.features[f][1], spec), dict(grid.methods[m]),
            float("nan"), 0, _unique_sorted(fit_subjects), grid=grid,
        )  # fmt: skip
    committee = choice.fit(fit_cache, fit_labels, fit_subjects)
    if any(committee.centred):  # each test subject centred on all its takes: no label read
        every = committee.predict(FeatureCache(test.motions), list(test.subjects)).tolist()
        predicted = [every[k] for k in query_takes]
    else:
        predicted = committee.predict(query_cache).tolist()
    truth = [mapped[k] for k in query_takes]
    classes = _label_array(_unique_sorted(shared))
    ci = {c: k for k, c in enumerate(classes.tolist())}
    confusion = np.zeros((len(classes), len(classes)), dtype=np.int64)
    for t, p in zip(truth, predicted):
        confusion[ci[t], ci[p]] += 1
    correct = int(np.trace(confusion))
    n = len(truth)
    return CrossCorpusResult(
        correct / n, correct, n, wilson_interval(correct, n), classes, confusion,
        unmatched_test, unmatched_train,
        [(test.paths[k], t, p) for k, t, p in zip(query_takes, truth, predicted)],
        choice, dropped,
    )  # fmt: skip
