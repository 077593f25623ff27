"""The command line's ``--features auto`` / ``--method auto`` and cross-corpus evaluation.

``mocaptensor evaluate CORPUS --features auto --method auto`` runs the nested
leave-one-subject-out of the selection
(:func:`~.recognition.selection.nested_leave_one_subject_out`);
``evaluate --train A --test B [--map TEST=TRAIN ...]`` fits on A (choosing on A alone with
``auto``) and scores on B (:func:`~.recognition.cross_corpus.cross_corpus`); ``recognize --corpus
A --features auto`` chooses on A, then recognizes the files. :mod:`mocaptensor.cli` hands these
cases here. A corpus is a name (``demo``, ``hdm05``, ``bandai``) or a folder (with ``--pattern``
or ``--index``), optionally followed by ``:SUBJECT,SUBJECT,...`` to keep only those subjects
(``bandai:walk,run`` is two of bandai's contents).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .reports import confusion_text, plain, report_to_stderr, write_csv, write_json

if TYPE_CHECKING:
    from .recognition.selection import Grid
    from .recognition.takes import Takes

__all__ = ["cmd_evaluate", "cmd_recognize", "wants"]

_NAMED = ("demo", "hdm05", "bandai")
# FeatureSpec options of the command line (dest names), which --features auto chooses itself
_SPEC_OPTIONS = ("frames", "representation", "summary", "phase", "normalize")


def wants(args: argparse.Namespace) -> bool:
    """Whether the command needs this module (auto, --train / --test, or --map)."""
    return bool(
        getattr(args, "features", None) == "auto"
        or getattr(args, "method", None) == "auto"
        or getattr(args, "train", None)
        or getattr(args, "test", None)
        or getattr(args, "map", None)
    )


def _takes(text: str, args: argparse.Namespace, workdir: Path) -> Takes:
    """The takes of a corpus argument: NAME or FOLDER, optionally ``:SUBJECT,SUBJECT,...``."""
    from .mocap.gait_corpus import write_corpus
    from .recognition.takes import named_takes, read_takes

    name, subjects = text, None
    head, sep, tail = text.rpartition(":")
    if sep and (head in _NAMED or Path(head).is_dir()) and not Path(text).is_dir():
        name, subjects = head, [s for s in tail.split(",") if s]
        if not subjects:
            raise ValueError(f"corpus {text!r}: no subject after ':'")
    if name == "demo":
        from .features import FeatureSpec
        from .limits import check_demo_corpus

        folder = workdir / f"demo-{len(list(workdir.iterdir()))}"
        check_demo_corpus(args.people, FeatureSpec(), workdir)  # before the files (issue 14.3)
        write_corpus(folder, n_people=args.people, seed=args.seed)
        takes = read_takes(folder, pattern="{subject}_{action}.bvh")
    elif name in _NAMED:
        takes = named_takes(name)
    elif Path(name).is_dir():
        if not args.pattern and not args.index:
            raise ValueError(f"corpus {name!r}: a corpus folder needs --pattern or --index")
        index = args.index
        if index and Path(index).is_file():  # relative to the current folder, else the corpus's
            index = Path(index).resolve()
        takes = read_takes(name, pattern=args.pattern, index_csv=index)
    else:
        raise ValueError(f"corpus {name!r} is neither one of {_NAMED} nor a folder")
    return takes if subjects is None else takes.subset(subjects)


def _grid(args: argparse.Namespace) -> Grid:
    """The candidates of the command line: every grid entry for ``auto``, else the one given."""
    from .features import FEATURE_PRESETS
    from .recognition.selection import GRID, Grid

    if args.features == "auto":
        given = [o for o in _SPEC_OPTIONS if getattr(args, o, None) is not None]
        if given:
            raise ValueError(f"--features auto chooses the features itself; drop --{given[0]}")
        features = dict(GRID.features)
    else:
        from .cli import _spec

        spec = _spec(args)
        normalize = args.normalize
        if normalize is None:
            normalize = FEATURE_PRESETS[args.features][1]
        fields = {f: getattr(spec, f) for f in spec.__dataclass_fields__}
        features = {args.features: (fields, bool(normalize))}
    if args.method == "auto":
        methods = dict(GRID.methods)
    else:
        methods = {args.method: {"method": args.method, "criterion": args.criterion,
                                 "path": args.path}}  # fmt: skip
    grid = Grid(features, methods, GRID.rule)
    return grid if getattr(args, "centring", True) else grid.without_centring()


def _names(labels: list) -> str:
    return ", ".join(map(str, labels)) or "none"


def _seconds(t0: float) -> str:
    return f"{time.perf_counter() - t0:.1f} s"


def cmd_evaluate(args: argparse.Namespace) -> int:
    """``evaluate`` with auto (nested selection) or --train / --test (cross-corpus)."""
    given = [flag for flag, value in (("--report", args.report), ("--markdown", args.markdown),
             ("--scheduler", getattr(args, "scheduler", None)),
             ("--workers", getattr(args, "workers", None))) if value is not None]  # fmt: skip
    if given:  # refused, not ignored: these modes do not write or distribute them yet
        return _usage(f"{', '.join(given)}: not available with --features auto, --method auto "
                      "or --train/--test")  # fmt: skip
    if not getattr(args, "centring", True) and args.features != "auto":
        return _usage("--no-centring: only with --features auto (fixed features do not centre)")
    if args.train or args.test:
        if not (args.train and args.test) or args.corpus:
            return _usage("give --train CORPUS and --test CORPUS, and no CORPUS")
        return _cross(args)
    if args.map:
        return _usage("--map needs --train and --test")
    if not args.corpus:
        return _usage("the following arguments are required: corpus (or --train and --test)")
    return _nested(args)


def _usage(message: str) -> int:
    """A usage error of ``evaluate``: argparse's form, exit status 2."""
    print(f"usage: mocaptensor evaluate [CORPUS | --train CORPUS --test CORPUS] ...\n"
          f"mocaptensor evaluate: error: {message}", file=sys.stderr)  # fmt: skip
    return 2


def _nested(args: argparse.Namespace) -> int:
    from .recognition.selection import describe_nested, nested_leave_one_subject_out
    from .recognition.takes import FeatureCache

    with tempfile.TemporaryDirectory() as tmp, report_to_stderr(args.json):
        t0 = time.perf_counter()
        takes = _takes(args.corpus, args, Path(tmp))
        grid = _grid(args)
        cache = FeatureCache(takes.motions)
        print(f"{args.corpus}: {len(takes)} takes read in {_seconds(t0)}; "
              f"{len(grid.candidates())} candidates")  # fmt: skip
        t0 = time.perf_counter()
        res = nested_leave_one_subject_out(cache, takes.subjects, takes.labels, grid,
                                           progress=not args.quiet)  # fmt: skip
        print(f"{args.corpus}: {len(set(takes.subjects))} subjects, {len(res.classes)} actions, "
              f"selection inside every outer fold ({_seconds(t0)} with featurizing)")  # fmt: skip
        for line in describe_nested(res):
            print(line)
        print("confusion (rows: true action, columns: recognized action):")
        print(confusion_text(np.asarray(res.confusion), list(res.classes)))
        if args.predictions:
            write_csv(args.predictions, ("subject", "true", "predicted", "nearest_subject"),
                      [tuple(map(plain, p)) for p in res.predictions])  # fmt: skip
    if args.json:
        write_json(_nested_document(args, res))
    return 0


def _nested_document(args: argparse.Namespace, res: Any) -> dict[str, Any]:
    from .recognition.statistics import wilson_interval

    n = len(res.predictions)
    k = int(np.trace(res.confusion))
    lo, hi = wilson_interval(k, n)
    return {
        "corpus": args.corpus,
        "protocol": "nested leave-one-subject-out",
        "accuracy": res.accuracy, "correct": k, "queries": n,
        "interval": {"low": lo, "high": hi, "confidence": 0.95, "method": "wilson"},
        "inner_accuracy": res.inner_accuracy, "kept": res.kept,
        "labels": [plain(c) for c in res.classes],
        "confusion": np.asarray(res.confusion).astype(int).tolist(),
        "folds": [{"subject": plain(f.subject), "features": f.selection.features,
                   "method": f.selection.method, "inner_accuracy": f.selection.inner_accuracy,
                   "correct": f.correct, "queries": f.queries} for f in res.folds],
        "command_line": ["mocaptensor", *args.argv],
    }  # fmt: skip


def _cross(args: argparse.Namespace) -> int:
    from .recognition.cross_corpus import cross_corpus, parse_label_map

    with tempfile.TemporaryDirectory() as tmp, report_to_stderr(args.json):
        t0 = time.perf_counter()
        train = _takes(args.train, args, Path(tmp))
        test = _takes(args.test, args, Path(tmp))
        res = cross_corpus(train, test, _grid(args), parse_label_map(args.map))
        s = res.selection
        print(f"fitted on {args.train} ({len(train)} takes), scored on {args.test}: "
              f"features {s.features}, method {s.method} ({_seconds(t0)})")  # fmt: skip
        if s.inner_queries:
            print("chosen on the training corpus alone: " + s.describe())
        lo, hi = res.interval
        print(f"cross-corpus accuracy {100 * res.accuracy:.1f}% ({res.correct}/{res.queries}; "
              f"95% CI {100 * lo:.1f}-{100 * hi:.1f}, Wilson), chance "
              f"{100 / len(res.classes):.1f}% over {len(res.classes)} shared labels")  # fmt: skip
        print("test labels without counterpart (not scored): " + _names(res.unmatched_test))
        print("training labels without counterpart (left out): " + _names(res.unmatched_train))
        for name, why in res.dropped.items():
            print(f"features {name} left out: {why}")
        print("confusion over the shared labels (rows: true, columns: recognized):")
        print(confusion_text(res.confusion, list(res.classes)))
        if args.predictions:
            write_csv(args.predictions, ("file", "true", "predicted"),
                      [tuple(map(plain, p)) for p in res.predictions])  # fmt: skip
    if args.json:
        write_json({
            "train": args.train, "test": args.test, "protocol": "cross-corpus",
            "features": s.features, "method": s.method,
            "inner_accuracy": s.inner_accuracy if s.inner_queries else None,
            "accuracy": res.accuracy, "correct": res.correct, "queries": res.queries,
            "interval": {"low": lo, "high": hi, "confidence": 0.95, "method": "wilson"},
            "labels": [plain(c) for c in res.classes],
            "confusion": res.confusion.astype(int).tolist(),
            "unmatched_test": [plain(x) for x in res.unmatched_test],
            "unmatched_train": [plain(x) for x in res.unmatched_train],
            "dropped_features": res.dropped,
            "command_line": ["mocaptensor", *args.argv],
        })  # fmt: skip
    return 0


def cmd_recognize(args: argparse.Namespace) -> int:
    """``recognize`` with auto (chosen on the corpus) or --map (answers in the files' names)."""
    from .corpus import read_motion
    from .recognition.cross_corpus import compatible_features, parse_label_map
    from .recognition.selection import AutoRecognizer
    from .recognition.takes import FeatureCache, Takes

    label_map = parse_label_map(args.map)
    back: dict[str, list[str]] = {}
    for test, train in label_map.items():
        back.setdefault(train, []).append(test)
    with tempfile.TemporaryDirectory() as tmp, report_to_stderr(args.json):
        known = _takes(args.corpus, args, Path(tmp))
        if label_map:  # only the labels the files can have
            unknown = sorted(set(label_map.values()) - set(known.labels))
            if unknown:
                raise ValueError(f"--map: {unknown[0]!r} is not a label of the corpus")
            keep = [k for k, lab in enumerate(known.labels) if lab in back]
            known = Takes(
                [known.motions[k] for k in keep], [known.subjects[k] for k in keep],
                [known.labels[k] for k in keep], [known.paths[k] for k in keep],
            )  # fmt: skip
        files = [read_motion(Path(f), asf=args.asf) for f in args.files]
        grid, _ = compatible_features(FeatureCache(known.motions), FeatureCache(files), _grid(args))
        # the files' performers are unknown: no setting that centres each subject's takes
        grid = grid.without_centring()
        model = AutoRecognizer(grid, centring=False).fit(
            known.motions, known.labels, subjects=known.subjects)  # fmt: skip
        chosen = "chosen on the corpus: " if len(grid.candidates()) > 1 else ""
        print(chosen + model.selection_.describe())
        rows = []
        for f, action in zip(args.files, model.predict(files).tolist()):
            shown = "/".join(back.get(action, [])) or action
            print(f"{f}: action {shown}" + (f" (corpus label {action})" if shown != action else ""))
            rows.append((str(f), plain(shown), plain(action)))
        if args.predictions:
            write_csv(args.predictions, ("file", "predicted", "corpus_label"), rows)
    if args.json:
        write_json({"features": model.selection_.features, "method": model.selection_.method,
                    "inner_accuracy": model.selection_.inner_accuracy,
                    "predictions": [{"file": f, "predicted": p, "corpus_label": c}
                                    for f, p, c in rows],
                    "command_line": ["mocaptensor", *args.argv]})  # fmt: skip
    return 0
