"""What the command line's results look like: text tables, JSON, CSV and Markdown.

The formats of ``mocaptensor evaluate`` and ``recognize`` (``--json``, ``--predictions``,
``--markdown``) and the checks of their output paths, which run before any work. The command
line (:mod:`mocaptensor.cli`) decides what to compute; this module only writes it.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import json
import os
import shlex
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .recognition.statistics import accuracy_interval, per_class_recall, wilson_interval

if TYPE_CHECKING:
    from .corpus import Corpus
    from .recognition.validation import LOSOResult


def confusion_text(confusion: np.ndarray, labels: Sequence[Any]) -> str:
    width = max(6, max(len(str(lab)) for lab in labels) + 1)
    head = " " * width + "".join(f"{str(lab)[:width - 1]:>{width}}" for lab in labels)
    rows = [head]
    for lab, row in zip(labels, confusion):
        rows.append(f"{str(lab)[:width - 1]:>{width}}" + "".join(f"{v:>{width}d}" for v in row))
    return "\n".join(rows)


# ------------------------------------------------------------------------ output paths
def check_output(path: str, option: str, folder: bool) -> None:
    """Raise ValueError unless ``path`` can be written: a folder (``folder``) or a file that
    exists and is writable, or whose nearest existing ancestor is a writable folder."""
    target = Path(path)
    what = "folder" if folder else "file"
    if target.exists():
        if folder != target.is_dir():
            kind = "a folder" if target.is_dir() else "a file"
            raise ValueError(f"{option} {path}: is {kind}, expected a {what}")
        if not os.access(target, os.W_OK):
            raise ValueError(f"{option} {path}: not writable")
        return
    above = target.absolute().parent
    while not above.exists():
        above = above.parent
    if not above.is_dir():
        raise ValueError(f"{option} {path}: {above} is a file, not a folder")
    if not os.access(above, os.W_OK | os.X_OK):
        raise ValueError(f"{option} {path}: folder {above} is not writable")


def check_outputs(args: argparse.Namespace) -> None:
    """Every output path of the command line, checked before the work starts."""
    if getattr(args, "out", None) is not None:
        check_output(args.out, "--out", folder=True)
    for option in ("predictions", "markdown", "report"):
        if getattr(args, option, None) is not None:
            check_output(getattr(args, option), f"--{option}", folder=False)


# ------------------------------------------------------------------------- JSON and CSV
def plain(value: Any) -> Any:
    """A label, subject or NumPy scalar as a JSON value."""
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, (str, int, float, bool)):
        return value
    return str(value)


def result_document(
    res: LOSOResult, corpus: Corpus, settings: dict[str, Any], method: str, seconds: float
) -> dict[str, Any]:
    """One evaluation as a JSON object (``evaluate --json``); `settings` as the CLI ran it."""
    n = len(res.predictions)
    correct = round(res.accuracy * n)
    lo, hi = wilson_interval(correct, n)
    confusion = np.asarray(res.confusion)
    return {
        "corpus": settings["corpus"],
        "method": method,
        "subjects": corpus.shape[0],
        "actions": corpus.shape[1],
        "feature_length": corpus.shape[2],
        "skipped": [{"file": f, "reason": r} for f, r in corpus.skipped],  # --skip-bad
        "accuracy": float(res.accuracy),
        "correct": int(correct),
        "queries": n,
        "interval": {"low": lo, "high": hi, "confidence": 0.95, "method": "wilson"},
        "chance": 1.0 / len(res.classes),
        "labels": [plain(c) for c in res.classes],
        "confusion": confusion.astype(int).tolist(),
        "recall": [float(r) for r in per_class_recall(confusion)],
        "predictions": [
            {
                "subject": plain(s),
                "true": plain(t),
                "predicted": plain(p),
                "nearest_subject": plain(ns),
            }
            for s, t, p, ns in res.predictions
        ],
        "seconds": seconds,
        "settings": settings,
    }


def write_json(document: Any) -> None:
    """The one document on stdout of a ``--json`` run."""
    json.dump(document, sys.stdout, indent=2)
    sys.stdout.write("\n")


@contextlib.contextmanager
def report_to_stderr(json_output: bool) -> Iterator[None]:
    """With --json the text report goes to stderr, so that stdout holds only the document."""
    if json_output:
        with contextlib.redirect_stdout(sys.stderr):
            yield
    else:
        yield


def write_csv(path: str, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
    """A CSV file with a header row; None is an empty field."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows([["" if v is None else v for v in row] for row in rows])


PREDICTION_COLUMNS = ("method", "subject", "true", "predicted", "nearest_subject")


def print_summary(
    args: argparse.Namespace, corpus: Corpus, rows: list[tuple[str, LOSOResult, float]]
) -> None:
    """The table of `evaluate --method all`, and its Markdown section with --markdown."""
    chance = 100 / corpus.shape[1]
    print(f"{args.corpus}: leave-one-subject-out, chance {chance:.1f}%")
    print(f"{'method':<24}{'accuracy':>10}{'95% CI':>14}{'queries':>9}{'seconds':>9}")
    for method, res, sec in rows:
        lo, hi = accuracy_interval(res)
        print(
            f"{method:<24}{100 * res.accuracy:>9.1f}%{100 * lo:>7.1f}-{100 * hi:<5.1f}"
            f"{len(res.predictions):>9d}{sec:>9.2f}"
        )
    if args.markdown:
        _write_markdown(Path(args.markdown), args, corpus, rows, chance)
        print(f"wrote {args.markdown}")


def _write_markdown(
    path: Path,
    args: argparse.Namespace,
    corpus: Corpus,
    rows: list[tuple[str, LOSOResult, float]],
    chance: float,
) -> None:
    """The summary of `evaluate --method all` as a Markdown section (docs/results.md)."""
    classes = list(rows[0][1].classes)
    cmd = "mocaptensor " + " ".join(shlex.quote(a) for a in args.argv)
    # links to the confusion PNGs, relative to the Markdown file
    png_dir = Path(os.path.relpath(Path(args.out).resolve(), path.resolve().parent)).as_posix()
    head = (
        f"### {args.corpus}: {corpus.shape[0]} subjects x {corpus.shape[1]} actions, "
        f"T = {corpus.shape[2]}, {len(rows[0][1].predictions)} queries, chance {chance:.1f}%"
    )
    lines = [head, ""]
    lines += [f"`{cmd}`", ""]
    lines += [
        "| method | accuracy | 95% CI (Wilson) | seconds | confusion |",
        "|---|---|---|---|---|",
    ]
    for method, res, sec in rows:
        lo, hi = accuracy_interval(res)
        lines.append(
            f"| {method} | {100 * res.accuracy:.1f}% | {100 * lo:.1f}-{100 * hi:.1f}% | "
            f"{sec:.1f} | ![confusion of {method}]({png_dir}/confusion_{method}.png) |"
        )
    lines += ["", "Per-class recall (%):", "", "| method | " + " | ".join(map(str, classes)) + " |"]
    lines.append("|---|" + "---|" * len(classes))
    for method, res, _ in rows:
        rec = per_class_recall(np.asarray(res.confusion))
        lines.append(f"| {method} | " + " | ".join(f"{100 * r:.0f}" for r in rec) + " |")
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n\n")
