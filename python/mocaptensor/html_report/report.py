"""The self-contained HTML report: an evaluation's summary, confusion, takes and stick figures.

:func:`write_html_report` writes one HTML file for a leave-one-subject-out result and its
corpus; :func:`write_motion_view` one for a few motion files. The page is ``template.html`` with
``report.css`` and ``report.js`` inline and the data as one JSON document in a
``<script type="application/json">`` element: no network access, no library, one file to open.
"""

from __future__ import annotations

import dataclasses
import html
import json
import os
import re
import shlex
from collections.abc import Callable, Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..features import FeatureSpec
from ..recognition.statistics import per_class_recall, wilson_interval
from .figures import DEFAULT_FPS, encode_figure

if TYPE_CHECKING:
    from ..corpus import Corpus
    from ..mocap.motion import Motion
    from ..recognition.validation import LOSOResult

__all__ = [
    "report_paths",
    "view_command",
    "write_html_report",
    "write_motion_view",
    "write_run_reports",
]


def _asset(name: str) -> str:
    return resources.files(__package__).joinpath(name).read_text(encoding="utf-8")


def _page(document: dict[str, Any], title: str) -> str:
    """The HTML text: the template with the CSS, the JS and the JSON document inline."""
    data = json.dumps(document, separators=(",", ":"), allow_nan=False)
    # nothing in the JSON may close the script element or open a comment inside it
    data = data.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
    parts = {
        "/*MCT-CSS*/": _asset("report.css"),
        "/*MCT-JS*/": _asset("report.js"),
        "/*MCT-DATA*/": data,
        "MCT-TITLE": html.escape(title),
    }
    template = _asset("template.html")
    # one pass over the template, so that no inserted text is searched for markers
    return re.sub("|".join(map(re.escape, parts)), lambda m: parts[m.group(0)], template)


def _write(path: str | os.PathLike, page: str) -> Path:
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(page, encoding="utf-8")
    return out


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, (str, int, float, bool)):
        return value
    return str(value)


def _number(x: float) -> float | None:
    """A finite float, or None (JSON has no infinity)."""
    return float(x) if np.isfinite(x) else None


def _spec_text(spec: FeatureSpec) -> str:
    """The feature settings that differ from ``FeatureSpec()``'s, as ``name=value`` pairs."""
    default = FeatureSpec()
    changed = [
        f"{f.name}={getattr(spec, f.name)!r}"
        for f in dataclasses.fields(spec)
        if getattr(spec, f.name) != getattr(default, f.name)
    ]
    return "FeatureSpec(" + ", ".join(changed) + ")"


def _margins(result: LOSOResult) -> list[float | None]:
    """Per query: the best score of any other action minus the true action's score (scores:
    smallest best), so positive when recognized, negative when not; None when not recorded."""
    scores = getattr(result, "action_scores", None)
    if scores is None or len(scores) != len(result.predictions):
        return [None] * len(result.predictions)
    ci = {c: k for k, c in enumerate(np.asarray(result.classes).tolist())}
    out: list[float | None] = []
    for row, pred in zip(np.asarray(scores, dtype=np.float64), result.predictions):
        t = ci[pred.true]
        others = np.delete(row, t)
        out.append(_number(others.min() - row[t]) if others.size else None)
    return out


def _query_takes(result: LOSOResult, corpus: Corpus) -> list[int]:
    """The corpus take of every query, in the result's documented order (subjects sorted, each
    subject's takes in corpus order), checked against the predictions' subjects and labels."""
    subjects = [corpus.subjects[s] for s in corpus.take_subjects]
    order = [k for p in sorted(set(subjects)) for k in range(corpus.n_takes) if subjects[k] == p]
    if len(order) != len(result.predictions):
        raise ValueError(
            f"result: {len(result.predictions)} predictions, the corpus has {corpus.n_takes} "
            "takes (the report needs every_take=True on this corpus)"
        )
    for k, pred in zip(order, result.predictions):
        if (subjects[k], corpus.actions[corpus.take_actions[k]]) != (pred.subject, pred.true):
            raise ValueError(
                f"result: prediction ({pred.subject!r}, {pred.true!r}) is not take {k} of the "
                "corpus (the result is of another corpus)"
            )
    return order


class _Figures:
    """The figures of a report, one per motion file, read once each."""

    def __init__(self, spec: FeatureSpec, fps: float, frame_rate: float) -> None:
        self.spec, self.fps, self.frame_rate = spec, fps, frame_rate
        self.items: list[dict[str, Any]] = []
        self.index: dict[str, int] = {}

    def add(self, path: str, asf: str | None) -> int:
        from ..corpus import read_motion

        if path not in self.index:
            motion = read_motion(path, asf=asf, frame_rate=self.frame_rate)
            self.index[path] = len(self.items)
            self.items.append(encode_figure(motion, self.spec, self.fps, os.path.basename(path)))
        return self.index[path]


def _cell(corpus: Corpus, subject: Any, action: Any, what: str) -> str:
    """The first take of a database cell."""
    try:
        return corpus.cell_takes[corpus.subjects.index(subject)][corpus.actions.index(action)][0]
    except ValueError:
        raise ValueError(
            f"result: {what} ({subject!r}, {action!r}) is not a cell of the corpus"
        ) from None


def evaluation_document(
    result: LOSOResult,
    corpus: Corpus,
    method: str = "",
    corpus_name: str = "",
    command: str = "",
    settings: Mapping[str, Any] | None = None,
    fps: float = DEFAULT_FPS,
    frame_rate: float = 120.0,
) -> dict[str, Any]:
    """The JSON document of :func:`write_html_report` (its arguments)."""
    queries = _query_takes(result, corpus)  # first: it checks that the result is the corpus's
    classes = [_plain(c) for c in np.asarray(result.classes).tolist()]
    confusion = np.asarray(result.confusion, dtype=np.int64)
    n = len(result.predictions)
    correct = int(np.trace(confusion))
    lo, hi = wilson_interval(correct, n)
    asf = dict(zip(corpus.take_paths, corpus.take_asf or [None] * corpus.n_takes))
    figures = _Figures(corpus.spec, fps, frame_rate)
    takes = []
    for q, (k, margin) in enumerate(zip(queries, _margins(result))):
        subject, true, predicted, nearest = result.predictions[q]
        path = corpus.take_paths[k]
        take = {
            "subject": _plain(subject),
            "true": _plain(true),
            "predicted": _plain(predicted),
            "nearest": _plain(nearest),
            "margin": margin,
            "file": os.path.basename(path),
            "query": figures.add(path, asf.get(path)),
            "match": None,
            "truecell": None,
        }
        if nearest is not None:  # nearest-mean matches a class mean, no one person's cell
            cell = _cell(corpus, nearest, predicted, "matched cell")
            take["match"] = figures.add(cell, asf.get(cell))
            cell = _cell(corpus, nearest, true, "true cell")
            take["truecell"] = figures.add(cell, asf.get(cell))
        takes.append(take)
    return {
        "kind": "evaluation",
        "summary": {
            "corpus": corpus_name,
            "method": method,
            "subjects": corpus.shape[0],
            "actions": corpus.shape[1],
            "feature_length": corpus.shape[2],
            "features": _spec_text(corpus.spec),
            "accuracy": correct / n if n else 0.0,
            "correct": correct,
            "queries": n,
            "interval": [lo, hi],
            "chance": 1.0 / len(classes) if classes else 0.0,
            "command": command,
        },
        "settings": dict(settings or {}),
        "classes": classes,
        "confusion": confusion.tolist(),
        "recall": [float(r) for r in per_class_recall(confusion)],
        "takes": takes,
        "figures": figures.items,
    }


def write_html_report(
    result: LOSOResult,
    corpus: Corpus,
    path: str | os.PathLike,
    method: str = "",
    corpus_name: str = "",
    command: str = "",
    settings: Mapping[str, Any] | None = None,
    fps: float = DEFAULT_FPS,
    frame_rate: float = 120.0,
) -> Path:
    """Write an evaluation as one self-contained HTML file (no network access, no library).

    The page holds the summary (corpus, method, features, accuracy with its 95% Wilson
    interval, chance, the command), the confusion matrix (click a cell to list its takes),
    per-class recall, the list of takes (true and recognized action, matched person, score
    margin) and, for the chosen take, animated 3D stick figures of the query, of the database
    cell it matched and of the same person's cell of the true action (each cell drawn by its
    first take), with one camera for the three. The figures are encoded as in
    :mod:`mocaptensor.html_report.figures`.

    Parameters
    ----------
    result : LOSOResult
        Of :func:`~mocaptensor.recognition.leave_one_subject_out` on this corpus's takes, with
        ``every_take=True`` (labels and subjects the corpus's names).
    corpus : Corpus
        The corpus evaluated; its takes are read again from their files.
    path : str or path-like
        The HTML file to write.
    method, corpus_name, command : str, optional
        Shown in the summary.
    settings : mapping, optional
        JSON-serializable settings shown under the summary (the CLI's ``--json`` settings).
    fps : float
        Frames per second kept of each motion, about.
    frame_rate : float
        Frames per second of AMC files (they do not store it).

    Returns
    -------
    Path
        `path`.

    Raises
    ------
    ValueError
        When the result's predictions are not the corpus's takes.
    """
    doc = evaluation_document(
        result, corpus, method, corpus_name, command, settings, fps, frame_rate
    )
    title = f"mocaptensor: {corpus_name or 'corpus'} {method}".strip()
    return _write(path, _page(doc, title))


def report_paths(path: str | os.PathLike, methods: Sequence[str]) -> list[Path]:
    """`path` for one method; ``<stem>_<method><suffix>`` beside it for each of several."""
    path = Path(path)
    if len(methods) == 1:
        return [path]
    return [path.with_name(f"{path.stem}_{m}{path.suffix or '.html'}") for m in methods]


def write_run_reports(
    rows: Sequence[tuple[str, LOSOResult, float]],
    corpus: Corpus,
    path: str | os.PathLike,
    corpus_name: str,
    argv: Sequence[str],
    settings: Callable[[str], Mapping[str, Any]],
) -> list[Path]:
    """The command line's reports: one per ``(method, result, seconds)`` row, at
    :func:`report_paths`; `argv` is the command, `settings(method)` its settings."""
    command = shlex.join(argv)
    paths = report_paths(path, [m for m, _, _ in rows])
    for (method, res, _), out in zip(rows, paths):
        write_html_report(res, corpus, out, method, corpus_name, command, settings(method))
    return paths


def view_command(args: Any) -> int:
    """``mocaptensor view FILE... [--asf ASF] [--report FILE.html]`` (`args` from its parser)."""
    from ..reports import check_outputs

    check_outputs(args)
    command = shlex.join(["mocaptensor", *args.argv])
    path = write_motion_view(args.files, args.report, asf=args.asf, command=command)
    print(f"wrote {path}: open it in a browser")
    return 0


def write_motion_view(
    motions: Sequence[str | os.PathLike | Motion],
    path: str | os.PathLike,
    asf: str | os.PathLike | None = None,
    spec: FeatureSpec | None = None,
    fps: float = DEFAULT_FPS,
    frame_rate: float = 120.0,
    command: str = "",
) -> Path:
    """Write motions as one self-contained HTML page of animated 3D stick figures.

    Parameters
    ----------
    motions : sequence of path-like or Motion
        Motion files (BVH, C3D, or AMC with `asf`) or motions; the first three are shown
        side by side, and the page's list chooses others.
    path : str or path-like
        The HTML file to write.
    asf : path-like, optional
        The ASF skeleton of AMC files.
    spec : FeatureSpec, optional
        Supplies the up axis and the heading joint (default ``FeatureSpec()``).
    fps, frame_rate : float
        As in :func:`write_html_report`.
    command : str, optional
        Shown in the page.

    Returns
    -------
    Path
        `path`.
    """
    from ..corpus import read_motion
    from ..mocap.motion import Motion

    if not motions:
        raise ValueError("motions: at least one motion is needed")
    spec = FeatureSpec() if spec is None else spec
    figures = []
    for k, m in enumerate(motions):
        if isinstance(m, Motion):
            name = os.path.basename(m.source) if m.source else f"motion {k + 1}"
        else:
            name, m = os.path.basename(m), read_motion(m, asf=asf, frame_rate=frame_rate)
        figures.append(encode_figure(m, spec, fps, name))
    doc = {"kind": "view", "summary": {"command": command}, "figures": figures}
    return _write(path, _page(doc, f"mocaptensor: {len(figures)} motions"))
