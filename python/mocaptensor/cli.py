"""The ``mocaptensor`` command line: ``demo``, ``evaluate``, ``recognize``, ``synthesize``,
``view`` and ``info``.

Exit status: 0 success; 1 bad input (a file, folder or argument, named in a one-line message on
stderr) or a device failure; 2 a usage error (argparse). With ``--json``, ``evaluate`` and
``recognize`` write one JSON document on stdout and their text report on stderr.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import cli_auto
from .html_report.report import view_command, write_run_reports
from .recognition.statistics import per_class_recall, wilson_interval
from .reports import (
    PREDICTION_COLUMNS,
    check_outputs,
    confusion_text,
    plain,
    print_summary,
    report_to_stderr,
    result_document,
    write_csv,
    write_json,
)

if TYPE_CHECKING:
    from .corpus import Corpus
    from .features import FeatureNormalizer, FeatureSpec
    from .recognition.validation import LOSOResult

CORPORA = ("demo", "hdm05", "bandai")
# mocaptensor.recognition.METHODS, spelled out so that the CLI imports without the extension
METHODS = (
    "paper", "multilinear", "multilinear-projection", "nearest", "nearest-mean", "pca",
    "invariant", "invariant-mean", "discriminant",
)  # fmt: skip

DESCRIPTION = """Recognize human actions in motion capture by tensor decomposition (HOSVD):
synthesize a demo corpus, evaluate a corpus by leaving one subject out, recognize motion files,
synthesize a person's other actions, draw motion files in an HTML page, list the OpenCL devices."""
EPILOG = """exit status:
  0  success
  1  bad input (a file, folder or argument, named in a one-line message on stderr)
     or a device failure (one line on stderr)
  2  usage error (an unknown or missing option or argument)"""


def _spec(args: argparse.Namespace) -> FeatureSpec:
    """The FeatureSpec of the command line: the --features preset's, changed by the options
    given."""
    from .features import preset

    given = {
        "n_frames": args.frames,
        "representation": args.representation,
        "summary": None if args.summary == "none" else args.summary,
        "phase": None if args.phase == "none" else args.phase,
    }
    chosen = {k: v for k, v in given.items() if getattr(args, _OPT[k]) is not None}
    return preset(getattr(args, "features", None) or "paper", **chosen)[0]


# FeatureSpec field -> command-line option (dest)
_OPT = {"n_frames": "frames", "representation": "representation", "summary": "summary",
        "phase": "phase"}  # fmt: skip


def _normalizer(args: argparse.Namespace, corpus: Corpus) -> FeatureNormalizer | None:
    """A per-channel z-score fitted inside each training set (--normalize, or the preset's),
    or None."""
    from .features import FEATURE_PRESETS, FeatureNormalizer

    normalize = args.normalize
    if normalize is None:
        normalize = FEATURE_PRESETS[getattr(args, "features", None) or "paper"][1]
    return FeatureNormalizer(corpus.spec) if normalize else None


def _load(name: str, args: argparse.Namespace, workdir: Path) -> tuple[Corpus, Path | None]:
    """:func:`_load_corpus`, its skipped files listed (--skip-bad), a size that does not fit
    named by its option (mocaptensor.limits)."""
    from .limits import SizeLimitError, check_demo_corpus

    try:
        if name == "demo":
            frames = f" with --frames {args.frames}" if args.frames else ""
            check_demo_corpus(args.people, _spec(args), workdir, f"--people {args.people}{frames}")
        corpus, folder = _load_corpus(name, args, workdir)
    except SizeLimitError as e:
        frames = f"--frames {args.frames}: " if args.frames and not e.what.startswith("--") else ""
        raise SystemExit(f"mocaptensor: {frames}{e}") from None
    for path, reason in corpus.skipped:  # in the report (stdout, or stderr with --json)
        print(f"skipped {path}: {reason}")
    if corpus.skipped:
        print(f"--skip-bad: {len(corpus.skipped)} bad files left out; the results are over the "
              f"other {corpus.n_takes} takes")  # fmt: skip
    return corpus, folder


def _load_corpus(name: str, args: argparse.Namespace, workdir: Path) -> tuple[Corpus, Path | None]:
    """A named corpus ("demo", "hdm05", "bandai") or a folder with --pattern / --index."""
    from .corpus import load_bandai, load_corpus, load_hdm05
    from .mocap.gait_corpus import write_corpus

    spec = _spec(args)
    if name == "demo":
        folder = workdir / "demo-corpus"
        write_corpus(folder, n_people=args.people, seed=args.seed)
        return load_corpus(folder, pattern="{subject}_{action}.bvh", spec=spec), folder
    if name == "hdm05":
        return load_hdm05(spec=spec), None
    if name == "bandai":
        return load_bandai(spec=spec), None
    folder = Path(name)
    if not folder.is_dir():
        raise SystemExit(f"mocaptensor: corpus {name!r} is neither one of {CORPORA} nor a folder")
    if not args.pattern and not args.index:
        raise SystemExit("mocaptensor: a corpus folder needs --pattern or --index")
    index = args.index
    if index and Path(index).is_file():  # relative to the current folder, else to the corpus's
        index = Path(index).resolve()
    if getattr(args, "client", None) is not None:  # featurized on the cluster (--scheduler)
        from .distributed import load_corpus as load_on

        return load_on(args.client, folder, pattern=args.pattern, index_csv=index, spec=spec,
                       skip_bad=getattr(args, "skip_bad", False), progress=_bar(args)), folder
    corpus = load_corpus(folder, pattern=args.pattern, index_csv=index, spec=spec,
                         skip_bad=getattr(args, "skip_bad", False))  # fmt: skip
    return corpus, folder


def _rank(text: str) -> int:
    """An argparse type: an int >= 0 (a usage error otherwise, exit 2)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an int >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an int >= 0, got {value}")
    return value


def _settings(args: argparse.Namespace, corpus: Corpus, method: str) -> dict[str, Any]:
    """The exact settings of a run: enough to repeat it."""
    spec = {k: list(v) if isinstance(v, tuple) else v
            for k, v in dataclasses.asdict(corpus.spec).items()}  # fmt: skip
    settings: dict[str, Any] = {
        "corpus": args.corpus if hasattr(args, "corpus") else "demo",
        "method": method,
        "criterion": args.criterion,
        "path": args.path,
        "features": {"preset": args.features, **spec},
        "normalize": _normalizer(args, corpus) is not None,
        "frames": corpus.spec.n_frames,
        "command_line": ["mocaptensor", *args.argv],
    }
    if settings["corpus"] == "demo":
        settings.update(people=args.people, seed=args.seed)
    elif settings["corpus"] not in CORPORA:
        settings.update(pattern=args.pattern, index=args.index)
    return settings


def _evaluate(
    corpus: Corpus,
    args: argparse.Namespace,
    out: Path,
    title: str,
    method: str = "paper",
    png_name: str = "confusion.png",
) -> LOSOResult:
    from .distributed import evaluate
    from .render import plot_confusion

    labels = [corpus.actions[a] for a in corpus.take_actions]
    subjects = [corpus.subjects[s] for s in corpus.take_subjects]
    t0 = time.perf_counter()
    res = evaluate(
        getattr(args, "client", None),  # None: in this process; else on the Dask cluster
        corpus.take_vectors,
        subjects,
        labels,
        criterion=args.criterion,
        path=args.path,
        every_take=True,
        progress=_bar(args),
        method=method,
        normalizer=_normalizer(args, corpus),
    )
    seconds = time.perf_counter() - t0
    n = len(res.predictions)
    p = res.accuracy
    lo, hi = wilson_interval(round(p * n), n)
    print(
        f"{title}: {corpus.shape[0]} subjects x {corpus.shape[1]} actions, T = {corpus.shape[2]}, "
        f"method {method}"
    )
    print(
        f"leave-one-subject-out accuracy {100 * p:.1f}% ({round(p * n)}/{n} queries; "
        f"95% CI {100 * lo:.1f}-{100 * hi:.1f}, Wilson), chance {100 / len(res.classes):.1f}%, "
        f"{seconds:.2f} s"
    )
    print("confusion (rows: true action, columns: recognized action):")
    print(confusion_text(np.asarray(res.confusion), list(res.classes)))
    recall = per_class_recall(np.asarray(res.confusion))
    print("recall: " + ", ".join(f"{c} {100 * r:.0f}%" for c, r in zip(res.classes, recall)))
    out.mkdir(parents=True, exist_ok=True)
    png = out / png_name
    plot_confusion(np.asarray(res.confusion), list(res.classes), png, title=f"{title} ({method})")
    print(f"wrote {png}")
    return res


def cmd_demo(args: argparse.Namespace) -> int:
    from . import device_info
    from .corpus import read_motion
    from .render import render_side_by_side

    check_outputs(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    info = device_info()
    print(f"OpenCL device: {info.get('platform')} / {info.get('device')}")
    corpus, folder = _load("demo", args, out)
    print(f"synthesized {corpus.n_takes} BVH walks in {folder}")
    res = _evaluate(corpus, args, out, "demo corpus (synthetic gait, Unuma et al. 1995 style)")
    # one query and the known motion it was matched with, side by side (the paper's Figs. 2-3)
    subject, truth, predicted, nearest = res.predictions[0]
    query_path = Path(corpus.cell_takes[corpus.subjects.index(subject)][
        corpus.actions.index(truth)][0])
    match_path = Path(corpus.cell_takes[corpus.subjects.index(nearest)][
        corpus.actions.index(predicted)][0])
    png = out / "query_and_match.png"
    render_side_by_side(
        read_motion(query_path),
        read_motion(match_path),
        png,
        titles=(f"query: {subject} {truth} (held out)", f"match: {nearest} {predicted}"),
    )
    print(f"wrote {png}")
    report = _html_reports(args, corpus, [("paper", res, 0.0)], out / "report.html")[0]
    print(f"wrote {report}: open it in a browser (every take as 3D stick figures, no network)")
    return 0


def _html_reports(
    args: argparse.Namespace, corpus: Corpus, rows: list[tuple[str, LOSOResult, float]], path: Any
) -> list[Path]:
    """The HTML report of each evaluated method (--report; FILE_<method>.html for several)."""
    name, settings = getattr(args, "corpus", "demo"), lambda m: _settings(args, corpus, m)
    return write_run_reports(rows, corpus, path, name, ["mocaptensor", *args.argv], settings)


def _bar(args: argparse.Namespace) -> bool:
    return not args.quiet and importlib.util.find_spec("tqdm") is not None  # tqdm is an extra


def cmd_evaluate(args: argparse.Namespace) -> int:
    from .distributed import cluster_of

    check_outputs(args)
    if cli_auto.wants(args) or args.corpus is None:  # auto selection, or cross-corpus
        return cli_auto.cmd_evaluate(args)
    if not args.centring:  # only the auto grid has settings that centre: refused, not ignored
        return cli_auto._usage("--no-centring: only with --features auto (fixed features do not "
                               "centre)")  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp, report_to_stderr(args.json), \
            cluster_of(args) as args.client:  # fmt: skip
        corpus, _ = _load(args.corpus, args, Path(tmp))
        methods = METHODS if args.method == "all" else (args.method,)
        rows = []
        for method in methods:
            png = "confusion.png" if args.method != "all" else f"confusion_{method}.png"
            t0 = time.perf_counter()
            res = _evaluate(corpus, args, Path(args.out), args.corpus, method, png)
            seconds = time.perf_counter() - t0
            rows.append((method, res, seconds))
            if args.method == "all":
                print()
        if args.predictions:
            write_csv(
                args.predictions,
                PREDICTION_COLUMNS,
                [(m, *map(plain, pred)) for m, res, _ in rows for pred in res.predictions],
            )
            print(f"wrote {args.predictions}")
        if args.method == "all":
            print_summary(args, corpus, rows)
        if args.report:  # inside: the demo corpus's files are in tmp
            for path in _html_reports(args, corpus, rows, args.report):
                print(f"wrote {path}")
    if args.json:
        documents = [result_document(res, corpus, _settings(args, corpus, m), m, sec) for m, res, sec in rows]
        write_json(documents if args.method == "all" else documents[0])
    return 0


def cmd_recognize(args: argparse.Namespace) -> int:
    from .distributed import cluster_of

    if cli_auto.wants(args):  # auto selection on the corpus, or --map
        return cli_auto.cmd_recognize(args)
    with report_to_stderr(args.json), cluster_of(args) as args.client:
        corpus, rows = _recognize(args)
        if args.predictions:
            write_csv(args.predictions, ("file", "predicted", "nearest_subject"), rows)
            print(f"wrote {args.predictions}")
    if args.json:
        write_json({
            "labels": [plain(a) for a in corpus.actions],
            "predictions": [
                {"file": f, "predicted": p, "nearest_subject": s} for f, p, s in rows
            ],
            "settings": _settings(args, corpus, args.method),
            "skipped": [{"file": f, "reason": r} for f, r in corpus.skipped],
        })  # fmt: skip
    return 0


def _recognize(args: argparse.Namespace) -> tuple[Corpus, list[tuple[str, Any, Any]]]:
    """Fit the recognizer on the corpus, recognize args.files: (corpus, [(file, action,
    nearest subject)]), printing a line per file."""
    from .corpus import read_motion
    from .features import features
    from .recognition.estimator import MotionRecognizer

    check_outputs(args)
    with tempfile.TemporaryDirectory() as tmp:
        corpus, _ = _load(args.corpus, args, Path(tmp))
    model = MotionRecognizer(
        criterion=args.criterion,
        path=args.path,
        method=args.method,
        normalizer=_normalizer(args, corpus),
    )
    model.fit(
        corpus.take_vectors,
        [corpus.actions[a] for a in corpus.take_actions],
        subjects=[corpus.subjects[s] for s in corpus.take_subjects],
    )
    rows: list[tuple[str, Any, Any]] = []
    if getattr(args, "client", None) is not None:  # featurized, recognized on the cluster
        from .distributed import recognize_files

        for f, a, s in recognize_files(args.client, model, args.files, corpus.spec, args.asf):
            print(f"{f}: action {a} (nearest subject {s})")
            rows.append((f, plain(a), plain(s)))
        return corpus, rows
    for f in args.files:
        vec = features(read_motion(Path(f), asf=args.asf), corpus.spec)
        if vec.shape[0] != corpus.shape[2]:
            raise SystemExit(
                f"mocaptensor: {f}: {vec.shape[0]} features, the corpus has {corpus.shape[2]} "
                "(different skeleton or channels)"
            )
        r = model.recognize(vec)
        print(f"{f}: action {r.action} (nearest subject {r.subject})")
        rows.append((str(f), plain(r.action), plain(r.subject)))
    return corpus, rows


def cmd_synthesize(args: argparse.Namespace) -> int:
    from .corpus import read_motion
    from .features import features
    from .mocap.bvh import write_bvh
    from .render import render_side_by_side
    from .synthesis import MultilinearMotionModel, synthesize_motions

    check_outputs(args)
    with tempfile.TemporaryDirectory() as tmp:
        corpus, _ = _load(args.corpus, args, Path(tmp))
    keep = [i for i, s in enumerate(corpus.subjects) if s not in set(args.exclude)]
    if not keep:
        raise SystemExit("mocaptensor: --exclude leaves no subject in the corpus")
    for name in [args.action, *(args.to or [])]:
        if name not in corpus.actions:
            raise SystemExit(f"mocaptensor: unknown action {name!r} (corpus: {corpus.actions})")
    rank = None if args.rank is None else [None if r == 0 else r for r in args.rank]
    model = MultilinearMotionModel(rank=rank, ridge=args.ridge).fit(
        corpus.tensor[keep], people=[corpus.subjects[i] for i in keep], actions=corpus.actions
    )
    motion = read_motion(Path(args.file), asf=args.asf)
    if features(motion, corpus.spec).shape[0] != corpus.shape[2]:
        raise SystemExit(f"mocaptensor: {args.file}: its channels differ from the corpus's")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = Path(args.file).stem
    print(f"model: {len(keep)} subjects x {len(corpus.actions)} actions, core {model.core_.shape}")
    for target, synth in synthesize_motions(
        model, motion, args.action, corpus.spec, targets=args.to
    ).items():
        bvh = out / f"{stem}_as_{target}.bvh"
        try:
            write_bvh(bvh, synth)
        except ValueError as e:
            raise SystemExit(f"mocaptensor: {args.file}: cannot write BVH: {e}") from None
        png = bvh.with_suffix(".png")
        render_side_by_side(motion, synth, png, titles=(f"input: {args.action}", target))
        print(f"wrote {bvh} and {png}")
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    from . import device_info, list_devices

    for d in list_devices():
        print(f"{d['platform']} / {d['device']} / {d['version']} / {d['compute_units']} units")
    try:
        info = device_info()
        print(f"default device: {info['platform']} / {info['device']}")
    except Exception as e:  # noqa: BLE001 - report any device failure as text
        print(f"mocaptensor: no usable device: {e}", file=sys.stderr)
        return 1
    return 0


def _version() -> str:
    """``mocaptensor X.Y.Z``, and the C library's version when the extension imports."""
    from . import __version__, _core

    if _core is None:
        from . import _CORE_IMPORT_ERROR

        return f"mocaptensor {__version__} (C library not available: {_CORE_IMPORT_ERROR})"
    return f"mocaptensor {__version__} (C library {_core.__version__})"


def build_parser() -> argparse.ArgumentParser:
    """The parser of the command line: its verbs, options and help."""
    from . import scaling
    from .distributed.scheduling import add_cluster_arguments

    fmt = argparse.RawDescriptionHelpFormatter  # keeps the epilog's table of exit codes
    p = argparse.ArgumentParser(
        prog="mocaptensor", description=DESCRIPTION, epilog=EPILOG, formatter_class=fmt
    )
    p.add_argument("--version", action="version", version=_version(),
                   help="print the package's and the C library's versions and exit")  # fmt: skip
    sub = p.add_subparsers(dest="command", required=True, metavar="VERB",
                           help="what to do (mocaptensor VERB --help for its options)")  # fmt: skip

    def verb(name: str, help: str) -> argparse.ArgumentParser:
        return sub.add_parser(name, help=help, description=help[0].upper() + help[1:] + ".",
                              epilog=EPILOG, formatter_class=fmt)  # fmt: skip

    def common(sp: argparse.ArgumentParser) -> None:
        sp.add_argument(
            "--criterion",
            default="relative",
            choices=("relative", "frobenius"),
            help="the paper's core difference: relative to the core's norm, or absolute "
            "(default: relative)",
        )
        sp.add_argument(
            "--path",
            default="fast",
            choices=("fast", "svd", "literal"),
            help="how the paper's recognizer computes the substituted cores: secular-equation "
            "updates, an SVD per candidate, or a full HOSVD per candidate (default: fast)",
        )
        sp.add_argument(
            "--frames", type=int, help="frames after resampling (default: FeatureSpec's)"
        )
        sp.add_argument(
            "--representation",
            choices=("euler", "sincos", "rotvec", "quaternion", "positions", "quaternion+positions"),
            help="joint-angle representation, joint positions, or both per joint (default: "
            "FeatureSpec's)",
        )
        sp.add_argument(
            "--summary",
            choices=("none", "stats", "stats+velocity"),
            help="replace the frames by per-channel time statistics (default: FeatureSpec's)",
        )
        sp.add_argument(
            "--phase",
            # dtw needs a reference motion per query (Python API: features.dtw_warp)
            choices=("none", "harmonic", "xcorr"),
            help="phase alignment of cyclic clips (default: FeatureSpec's)",
        )
        sp.add_argument(
            "--features",
            choices=("paper", "recognition", "auto"),
            default="paper",
            help="feature preset: the paper's angle trajectories, or the setting chosen by "
            "nested leave-one-out (docs/results.md); the options above override its fields; "
            "auto (evaluate, recognize): chosen on the training subjects by leave-one-out, "
            "among them (evaluate only) settings that centre each person's takes on their offset",
        )
        sp.add_argument(
            "--normalize",
            action=argparse.BooleanOptionalAction,
            default=None,
            help="per-channel z-score with each training set's statistics (default: the "
            "preset's)",
        )
        sp.add_argument("--people", type=int, default=10, help="people in the demo corpus")
        sp.add_argument("--seed", type=int, default=0, help="seed of the demo corpus")
        sp.add_argument("--pattern", help='file name pattern, e.g. "{subject}_{action}.bvh"')
        sp.add_argument(
            "--index", help="index CSV with path,subject,action (paths relative to the folder)"
        )
        sp.add_argument(
            "--quiet",
            action="store_true",
            help="no progress bar (there is none without the optional tqdm)",
        )

    def machine_output(sp: argparse.ArgumentParser, what: str) -> None:
        sp.add_argument(
            "--json",
            action="store_true",
            help=f"write {what} as one JSON document on stdout (the text report goes to "
            "stderr)",
        )
        sp.add_argument(
            "--predictions",
            metavar="FILE.csv",
            help="write the per-take predictions to this CSV file (with a header row)",
        )

    def skip_bad(sp: argparse.ArgumentParser) -> None:
        sp.add_argument(
            "--skip-bad",
            action="store_true",
            help="leave out corpus files that cannot be read (listed with the reason, and in "
            "the JSON's skipped) instead of stopping at the first",
        )

    corpus_help = f"one of {', '.join(CORPORA)}, or a folder (with --pattern or --index)"
    d = verb("demo", "synthesize a corpus, evaluate it, draw a query and its match")
    common(d)
    d.add_argument("--out", default="demo-output",
                   help="folder for the corpus and the PNGs (default: demo-output)")  # fmt: skip
    d.set_defaults(func=cmd_demo)
    e = verb("evaluate", "leave-one-subject-out on a corpus")
    e.add_argument("corpus", nargs="?", help=corpus_help + " (or --train and --test)")
    common(e)
    e.add_argument(
        "--method",
        default="paper",
        choices=(*METHODS, "all", "auto"),
        help="recognizer (all: every one, with a summary table; auto: chosen on the training "
        "subjects by leave-one-out, scored by nested leave-one-subject-out)",
    )
    e.add_argument("--train", metavar="CORPUS", help="cross-corpus: fit on this corpus (a "
                   "name or folder, NAME:SUBJECT,... for some subjects) and score on --test")
    e.add_argument("--test", metavar="CORPUS", help="cross-corpus: the corpus to score")
    e.add_argument("--no-centring", dest="centring", action="store_false",
                   help="with --features auto: leave out the settings that centre each "
                   "person's takes on their offset (for test people who performed only a few "
                   "of the actions, docs/results.md)")  # fmt: skip
    e.add_argument("--map", nargs="+", metavar="TEST=TRAIN", help="cross-corpus: a test "
                   "label's name in the training corpus (labels match by name otherwise)")
    e.add_argument("--out", default="evaluate-output",
                   help="folder for the confusion PNGs (default: evaluate-output)")  # fmt: skip
    e.add_argument(
        "--markdown", help="with --method all: append the summary as a Markdown table to this file"
    )
    e.add_argument("--report", metavar="FILE.html", help="write a self-contained HTML report: "
                   "confusion, takes, 3D stick figures (with --method all FILE_<method>.html)")
    machine_output(e, "the accuracy, its Wilson interval, the confusion, the predictions and "
                      "the settings (with --method all a list, one per method)")  # fmt: skip
    skip_bad(e)
    add_cluster_arguments(e)
    e.set_defaults(func=cmd_evaluate)
    r = verb("recognize", "recognize motion files against a corpus")
    r.add_argument("files", nargs="+", help="motion files (BVH, or AMC with --asf)")
    r.add_argument("--corpus", required=True, help="the known motions: " + corpus_help)
    r.add_argument("--asf", help="ASF skeleton for AMC files")
    r.add_argument("--method", default="paper", choices=(*METHODS, "auto"),
                   help="recognizer (auto: chosen on the corpus by leave-one-subject-out)")
    r.add_argument("--map", nargs="+", metavar="FILE_LABEL=CORPUS_LABEL", help="the corpus "
                   "labels the files can have, and their names in the answers")
    common(r)
    machine_output(r, "the recognized action and nearest subject of each file, and the settings")
    skip_bad(r)
    add_cluster_arguments(r)
    r.set_defaults(func=cmd_recognize)
    y = verb("synthesize", "synthesize a new person's other actions from one motion file")
    y.add_argument("file", help="a motion (BVH, or AMC with --asf) of a person doing --action")
    y.add_argument("--corpus", required=True, help="the model's motions: " + corpus_help)
    y.add_argument("--action", required=True, help="the corpus action the file shows")
    y.add_argument("--to", nargs="+", help="actions to synthesize (default: all others)")
    y.add_argument("--exclude", nargs="+", default=[], help="corpus subjects to leave out")
    y.add_argument(
        "--rank", type=_rank, nargs=3, help="HOSVD ranks r1 r2 r3, each >= 0 (0: numerical)"
    )
    y.add_argument("--ridge", type=float, default=0.0, help="relative ridge of the signature")
    y.add_argument("--asf", help="ASF skeleton for an AMC file")
    common(y)
    y.add_argument("--out", default="synthesize-output",
                   help="folder for the BVH files and PNGs (default: synthesize-output)")  # fmt: skip
    y.set_defaults(func=cmd_synthesize)
    v = verb("view", "write motion files as animated 3D stick figures in one HTML file")
    v.add_argument("files", nargs="+", help="motion files (BVH, C3D, or AMC with --asf)")
    v.add_argument("--asf", help="ASF skeleton for AMC files")
    v.add_argument("--report", default="view.html", metavar="FILE.html",
                   help="the HTML file to write (default: view.html)")  # fmt: skip
    v.set_defaults(func=view_command)
    b = verb("benchmark", "time the recognizers over a scaling sweep (K, T, batch, workers, "
             "method): table, CSV, log-log plot with the fitted cost model")  # fmt: skip
    scaling.add_arguments(b)
    b.set_defaults(func=scaling.run)
    i = verb("info", "list the OpenCL platforms and devices")
    i.set_defaults(func=cmd_info)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line on ``argv`` (default: ``sys.argv[1:]``); returns the exit status
    (argparse exits with 2 on a usage error)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    args.argv = argv
    try:
        status: int = args.func(args)
        return status
    except _user_errors() as e:
        # a bad file, folder or argument (named in the message) or a device failure: no traceback
        where = f"{e.filename}: {e.strerror}" if isinstance(e, OSError) and e.filename else e
        print(f"mocaptensor: {where}", file=sys.stderr)
        return 1


def _user_errors() -> tuple[type[Exception], ...]:
    """Exceptions that report bad input or a device failure: ValueError, OSError, Error."""
    from . import _core

    return (ValueError, OSError) + (() if _core is None else (_core.Error,))


if __name__ == "__main__":
    sys.exit(main())
