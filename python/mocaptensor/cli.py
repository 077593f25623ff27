"""The ``mocaptensor`` command line: ``demo``, ``evaluate``, ``recognize``, ``synthesize`` and
``info``."""

from __future__ import annotations

import argparse
import importlib.util
import os
import shlex
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .recognition.statistics import accuracy_interval, per_class_recall, wilson_interval

CORPORA = ("demo", "hdm05", "bandai")
# mocaptensor.recognition.METHODS, spelled out so that the CLI imports without the extension
METHODS = ("paper", "multilinear", "multilinear-projection", "nearest", "nearest-mean", "pca")


def _spec(args):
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


def _normalizer(args, corpus):
    """A per-channel z-score fitted inside each training set (--normalize, or the preset's),
    or None."""
    from .features import FEATURE_PRESETS, FeatureNormalizer

    normalize = args.normalize
    if normalize is None:
        normalize = FEATURE_PRESETS[getattr(args, "features", None) or "paper"][1]
    return FeatureNormalizer(corpus.spec) if normalize else None


def _load(name: str, args, workdir: Path):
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
    corpus = load_corpus(folder, pattern=args.pattern, index_csv=index, spec=spec)
    return corpus, folder


def _confusion_text(confusion: np.ndarray, labels) -> str:
    width = max(6, max(len(str(lab)) for lab in labels) + 1)
    head = " " * width + "".join(f"{str(lab)[:width - 1]:>{width}}" for lab in labels)
    rows = [head]
    for lab, row in zip(labels, confusion):
        rows.append(f"{str(lab)[:width - 1]:>{width}}" + "".join(f"{v:>{width}d}" for v in row))
    return "\n".join(rows)


def _evaluate(corpus, args, out: Path, title: str, method: str = "paper", png_name="confusion.png"):
    from . import leave_one_subject_out
    from .render import plot_confusion

    labels = [corpus.actions[a] for a in corpus.take_actions]
    subjects = [corpus.subjects[s] for s in corpus.take_subjects]
    t0 = time.perf_counter()
    res = leave_one_subject_out(
        corpus.take_vectors,
        subjects,
        labels,
        criterion=args.criterion,
        path=args.path,
        every_take=True,
        progress=not args.quiet and importlib.util.find_spec("tqdm") is not None,  # an extra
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
    print(_confusion_text(np.asarray(res.confusion), list(res.classes)))
    recall = per_class_recall(np.asarray(res.confusion))
    print("recall: " + ", ".join(f"{c} {100 * r:.0f}%" for c, r in zip(res.classes, recall)))
    out.mkdir(parents=True, exist_ok=True)
    png = out / png_name
    plot_confusion(np.asarray(res.confusion), list(res.classes), png, title=f"{title} ({method})")
    print(f"wrote {png}")
    return res


def cmd_demo(args) -> int:
    from . import device_info
    from .corpus import read_motion
    from .render import render_side_by_side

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
    return 0


def cmd_evaluate(args) -> int:
    with tempfile.TemporaryDirectory() as tmp:
        corpus, _ = _load(args.corpus, args, Path(tmp))
        if args.method != "all":
            _evaluate(corpus, args, Path(args.out), args.corpus, args.method)
            return 0
        rows = []
        for method in METHODS:
            t0 = time.perf_counter()
            res = _evaluate(
                corpus, args, Path(args.out), args.corpus, method, f"confusion_{method}.png"
            )
            seconds = time.perf_counter() - t0
            rows.append((method, res, seconds))
            print()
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
    return 0


def _write_markdown(path: Path, args, corpus, rows, chance: float) -> None:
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
            f"{sec:.1f} | [png]({png_dir}/confusion_{method}.png) |"
        )
    lines += ["", "Per-class recall (%):", "", "| method | " + " | ".join(map(str, classes)) + " |"]
    lines.append("|---|" + "---|" * len(classes))
    for method, res, _ in rows:
        rec = per_class_recall(np.asarray(res.confusion))
        lines.append(f"| {method} | " + " | ".join(f"{100 * r:.0f}" for r in rec) + " |")
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n\n")


def cmd_recognize(args) -> int:
    from . import MotionRecognizer
    from .corpus import read_motion
    from .features import features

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
        [corpus.subjects[s] for s in corpus.take_subjects],
        [corpus.actions[a] for a in corpus.take_actions],
    )
    for f in args.files:
        vec = features(read_motion(Path(f), asf=args.asf), corpus.spec)
        if vec.shape[0] != corpus.shape[2]:
            raise SystemExit(
                f"mocaptensor: {f}: {vec.shape[0]} features, the corpus has {corpus.shape[2]} "
                "(different skeleton or channels)"
            )
        r = model.recognize(vec)
        print(f"{f}: action {r.action} (nearest subject {r.subject})")
    return 0


def cmd_synthesize(args) -> int:
    from .corpus import read_motion
    from .features import features
    from .mocap.bvh import write_bvh
    from .render import render_side_by_side
    from .synthesis import MultilinearMotionModel, synthesize_motions

    with tempfile.TemporaryDirectory() as tmp:
        corpus, _ = _load(args.corpus, args, Path(tmp))
    keep = [i for i, s in enumerate(corpus.subjects) if s not in set(args.exclude)]
    if not keep:
        raise SystemExit("mocaptensor: --exclude leaves no subject in the corpus")
    for name in [args.action, *(args.to or [])]:
        if name not in corpus.actions:
            raise SystemExit(f"mocaptensor: unknown action {name!r} (corpus: {corpus.actions})")
    rank = None if args.rank is None else [None if r <= 0 else r for r in args.rank]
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


def cmd_info(args) -> int:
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


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="mocaptensor", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)

    def common(sp):
        sp.add_argument("--criterion", default="relative", choices=("relative", "frobenius"))
        sp.add_argument("--path", default="fast", choices=("fast", "svd", "literal"))
        sp.add_argument(
            "--frames", type=int, help="frames after resampling (default: FeatureSpec's)"
        )
        sp.add_argument(
            "--representation",
            choices=("euler", "sincos", "rotvec", "quaternion", "positions"),
            help="joint-angle representation, or joint positions (default: FeatureSpec's)",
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
            choices=("paper", "recognition"),
            default="paper",
            help="feature preset: the paper's angle trajectories, or the setting chosen by "
            "nested leave-one-out (docs/results.md); the options below override its fields",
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
        sp.add_argument("--quiet", action="store_true", help="no progress bar (there is none without the optional tqdm)")

    d = sub.add_parser("demo", help="synthesize a corpus, evaluate it, draw a query and its match")
    common(d)
    d.add_argument("--out", default="demo-output")
    d.set_defaults(func=cmd_demo)
    e = sub.add_parser("evaluate", help="leave-one-subject-out on a corpus")
    e.add_argument("corpus", help=f"one of {CORPORA} or a folder (with --pattern or --index)")
    common(e)
    e.add_argument(
        "--method",
        default="paper",
        choices=(*METHODS, "all"),
        help="recognizer (all: every one, with a summary table)",
    )
    e.add_argument("--out", default="evaluate-output")
    e.add_argument(
        "--markdown", help="with --method all: append the summary as a Markdown table to this file"
    )
    e.set_defaults(func=cmd_evaluate)
    r = sub.add_parser("recognize", help="recognize motion files against a corpus")
    r.add_argument("files", nargs="+")
    r.add_argument("--corpus", required=True)
    r.add_argument("--asf", help="ASF skeleton for AMC files")
    r.add_argument("--method", default="paper", choices=METHODS, help="recognizer")
    common(r)
    r.set_defaults(func=cmd_recognize)
    y = sub.add_parser(
        "synthesize", help="synthesize a new person's other actions from one motion file"
    )
    y.add_argument("file", help="a motion (BVH, or AMC with --asf) of a person doing --action")
    y.add_argument("--corpus", required=True)
    y.add_argument("--action", required=True, help="the corpus action the file shows")
    y.add_argument("--to", nargs="+", help="actions to synthesize (default: all others)")
    y.add_argument("--exclude", nargs="+", default=[], help="corpus subjects to leave out")
    y.add_argument("--rank", type=int, nargs=3, help="HOSVD ranks r1 r2 r3 (0: numerical)")
    y.add_argument("--ridge", type=float, default=0.0, help="relative ridge of the signature")
    y.add_argument("--asf", help="ASF skeleton for an AMC file")
    common(y)
    y.add_argument("--out", default="synthesize-output")
    y.set_defaults(func=cmd_synthesize)
    i = sub.add_parser("info", help="OpenCL platforms and devices")
    i.set_defaults(func=cmd_info)
    argv = list(sys.argv[1:] if argv is None else argv)
    args = p.parse_args(argv)
    args.argv = argv
    try:
        return args.func(args)
    except _user_errors() as e:
        # a bad file, folder or argument (named in the message) or a device failure: no traceback
        where = f"{e.filename}: {e.strerror}" if isinstance(e, OSError) and e.filename else e
        print(f"mocaptensor: {where}", file=sys.stderr)
        return 1


def _user_errors() -> tuple:
    """Exceptions that report bad input or a device failure: ValueError, OSError, Error."""
    from . import _core

    return (ValueError, OSError) + (() if _core is None else (_core.Error,))


if __name__ == "__main__":
    sys.exit(main())
