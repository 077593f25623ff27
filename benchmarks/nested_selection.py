"""Nested leave-one-subject-out of ``--features auto --method auto`` (docs/results.md).

    OPENBLAS_NUM_THREADS=1 python benchmarks/nested_selection.py {hdm05|bandai} [--peers]
        [--methods multilinear,nearest,pca] [--features recognition,...]
        [--rules accuracy,vote-1se] [--subsets "multilinear,invariant,discriminant;..."]

The product's procedure (:mod:`mocaptensor.recognition.selection`): for each outer held-out
subject p, every (feature setting, method) of ``selection.GRID`` is scored by leave-one-subject-
out over the other subjects only (inner); the best inner accuracy picks the candidate (ties: the
earlier grid entry), and p's takes are recognized with it (outer). Prints the nested accuracy
with its Wilson 95% interval, the folds' inner accuracy and the fraction of it the outer test
kept, each fold's choice, the nested accuracy within each method, the plain (non-nested)
selection on all subjects, and the times: reading, featurizing (each take once per setting),
the plain selection and the nested run, as wall and CPU (process) seconds (the nested run within
each method reuses the models those fitted). ``--rules`` (default: every rule of
:data:`~mocaptensor.recognition.selection_rules.RULES`) scores the nested procedure under each
selection rule from the same fitted folds (one table row per rule: nested accuracy, its Wilson
interval, k/n, the folds' inner accuracy, the fraction kept, the mean number of voters), and
``--subsets`` repeats that for the candidates of the given methods only (one semicolon-separated
method list per subset: a smaller grid); where the grid has settings centred per subject
(``.../centred``), the rows are also given without them. ``--peers`` adds
scikit-learn's logistic regression and a 300-tree random forest on the ``recognition`` features
in the same leave-one-subject-out folds (z-scored per fold), in the same run, and on the same
features centred on each subject's own mean (no labels: simpler than the grid's centred
settings). The real corpora
come from MOCAPTENSOR_DATA (default ../shared/data); without them the script says so and exits.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

import mocaptensor as mt
from mocaptensor.features import FeatureSpec
from mocaptensor.features.subject_centering import center_by_subject
from mocaptensor.recognition import selection
from mocaptensor.recognition.selection import GRID, describe_nested
from mocaptensor.recognition.selection_rules import RULES
from mocaptensor.recognition.statistics import wilson_interval
from mocaptensor.recognition.takes import FeatureCache, named_takes


#: Feature options tried as extra grid entries (``--option``): the ``recognition`` preset without
#: the extremities (hands, fingers, thumbs, toes; hdm05's and bandai's joint names), the
#: noisiest rotations of optical capture and the least of a whole-body action or style.
_EXTREMITIES = ("*hand", "*Hand*", "*fingers", "*thumb", "*toes", "Toes_*")
#: Body-part subsets by the same two skeletons' names: the legs (hip joints down to the toes).
_LEGS = ("?hipjoint", "?femur", "?tibia", "?foot", "?toes", "*Leg_*", "Foot_*", "Toes_*")
OPTIONS = {
    "recognition/no-extremities": (
        {**GRID.features["recognition"][0], "exclude": _EXTREMITIES}, True),
    "recognition/upper-body": ({**GRID.features["recognition"][0], "exclude": _LEGS}, True),
    "recognition/legs": ({**GRID.features["recognition"][0], "include": _LEGS}, True),
    # speed normalization: cyclic clips cropped to whole periods (features/cycles.py)
    "recognition/cycles": ({**GRID.features["recognition"][0], "cycles": "whole"}, True),
    "positions/stats+velocity/z/cycles": (
        {**GRID.features["positions/stats+velocity/z"][0], "cycles": "whole"}, True),
    # the combined representation: per joint its quaternion and its position, the two blocks
    # weighted to equal shares after the z-score (FeatureSpec.position_share = 0.5)
    "quaternion+positions/stats+velocity/z": (
        {"n_frames": 32, "representation": "quaternion+positions", "summary": "stats+velocity"},
        True),
    # body size by the head-to-foot chain of bones instead of the total bone length
    "positions/stats+velocity/z/height": (
        {**GRID.features["positions/stats+velocity/z"][0], "body_size": "height"}, True),
}


def _clock() -> tuple[float, float]:
    return time.perf_counter(), time.process_time()


def _since(t: tuple[float, float]) -> str:
    wall, cpu = _clock()
    return f"{wall - t[0]:.1f} s wall, {cpu - t[1]:.1f} s CPU"


def _peers(X: np.ndarray, S: list, L: list) -> None:
    from sklearn.ensemble import RandomForestClassifier
    from sklearn.linear_model import LogisticRegression
    from sklearn.model_selection import LeaveOneGroupOut, cross_val_predict
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    peers = {
        "logistic regression": LogisticRegression(max_iter=5000),
        "random forest (300 trees)": RandomForestClassifier(300, random_state=0),
    }
    for centred in (False, True):  # the peers also on the subject-centred features
        V = center_by_subject(X, S) if centred else X
        what = "subject-centred recognition" if centred else "recognition"
        for name, clf in peers.items():
            t = _clock()
            pred = cross_val_predict(make_pipeline(StandardScaler(), clf), V, L, groups=S,
                                     cv=LeaveOneGroupOut())  # fmt: skip
            k, n = int(np.sum(pred == np.asarray(L))), len(L)
            lo, hi = wilson_interval(k, n)
            print(f"  peer {name} on {what} features: {100 * k / n:.1f}% [{100 * lo:.1f}, "
                  f"{100 * hi:.1f}] ({k}/{n}; {_since(t)})")  # fmt: skip


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("corpus", choices=("hdm05", "bandai"))
    p.add_argument("--methods", help="comma-separated methods of the grid (default: all)")
    p.add_argument("--features", help="comma-separated feature settings of the grid (default: all)")
    p.add_argument("--peers", action="store_true", help="also run the scikit-learn peers")
    p.add_argument("--rules", help="comma-separated selection rules (default: all)")
    p.add_argument("--subsets", help="semicolon-separated method lists: smaller grids to score")
    p.add_argument("--no-within", action="store_true", help="skip the nested runs per method")
    p.add_argument("--option", choices=sorted(OPTIONS), action="append", default=[],
                   help="add this feature option to the grid (repeatable); rows with and without")
    args = p.parse_args()
    if mt.corpus.data_root() is None:
        sys.exit("nested_selection: no real corpora (set MOCAPTENSOR_DATA); nothing to do")
    grid = GRID.restrict(
        features=args.features.split(",") if args.features else None,
        methods=args.methods.split(",") if args.methods else None,
    )
    if args.option:
        grid = selection.Grid({**grid.features, **{o: OPTIONS[o] for o in args.option}},
                              grid.methods, grid.rule)  # fmt: skip
    t = _clock()
    takes = named_takes(args.corpus)
    print(f"{args.corpus}: {len(takes)} takes of {len(set(takes.subjects))} subjects read "
          f"({_since(t)})")  # fmt: skip
    cache = FeatureCache(takes.motions)
    t = _clock()
    for kwargs, _ in grid.features.values():
        cache.vectors(FeatureSpec(**kwargs))
    print(f"featurized {len(grid.features)} settings ({_since(t)})")
    for option in args.option:
        names = [n for n in cache.names(FeatureSpec(**grid.features["recognition"][0]))
                 if n not in set(cache.names(FeatureSpec(**grid.features[option][0])))]
        print(f"  {option} drops {len(names)} features: {sorted({n.split('.')[0] for n in names})}")
    mt.MotionRecognizer(method="multilinear").fit(  # the OpenCL kernels, built once per process
        np.eye(4), [0, 1, 0, 1], subjects=[0, 0, 1, 1])  # fmt: skip
    S, L = takes.subjects, takes.labels
    search = selection._Search(cache, S, L, grid)  # one search: the runs below share its fits
    t = _clock()
    for m in grid.methods:  # the plain selection's fits, one method at a time (shared below)
        tm = _clock()
        search.select(sorted(set(S)), [c for c in grid.candidates() if c[1] == m])
        print(f"  plain selection's folds of method {m}: {_since(tm)}")
    plain = search.select(sorted(set(S)))
    print(f"plain selection on all subjects ({len(grid.candidates())} candidates, rule "
          f"{grid.rule}, {_since(t)}):")  # fmt: skip
    print("  " + plain.describe())
    t = _clock()
    res = selection._nested(search)
    print(f"nested, grid rule {grid.rule} ({_since(t)}):")
    for line in describe_nested(res):
        print("  " + line)
    for fold in res.folds:
        print(f"  outer {fold.subject}: {fold.correct}/{fold.queries}, {fold.selection.describe()}")
    rules = args.rules.split(",") if args.rules else list(RULES)
    plain_settings = set(grid.without_centring().features)
    subsets = [("all methods", None)] + [
        ("without the centred settings", [c for c in grid.candidates() if c[0] in plain_settings])
        for _ in ([1] if len(plain_settings) < len(grid.features) else [])] + [
        (f"without {', '.join(args.option)}",
         [c for c in grid.candidates() if c[0] not in args.option])
        for _ in ([1] if args.option else [])] + [
        (f"methods {ms}", [c for c in grid.candidates() if c[1] in ms.split(",")])
        for ms in (args.subsets.split(";") if args.subsets else [])
    ]
    print("| corpus | candidates | rule | nested accuracy [Wilson] | k/n | inner | kept "
          "| mean voters | CPU s |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for label, cands in subsets:
        for rule in rules:
            t = _clock()
            r = selection._nested(search, cands, rule=rule)
            cpu = time.process_time() - t[1]
            k, n = int(np.trace(r.confusion)), len(r.predictions)
            lo, hi = wilson_interval(k, n)
            voters = np.mean([len(f.selection.voters) for f in r.folds])
            print(f"| {args.corpus} | {label} ({len(cands or grid.candidates())}) | {rule} | "
                  f"{100 * r.accuracy:.1f}% [{100 * lo:.1f}, {100 * hi:.1f}] | {k}/{n} | "
                  f"{100 * r.inner_accuracy:.1f}% | {100 * r.kept:.1f}% | {voters:.1f} | "
                  f"{cpu:.1f} |")  # fmt: skip
    if len(grid.methods) > 1 and not args.no_within:
        for m in grid.methods:
            r = selection._nested(search, [c for c in grid.candidates() if c[1] == m])
            k = int(np.trace(r.confusion))
            lo, hi = wilson_interval(k, len(r.predictions))
            print(f"  nested within {m}: {100 * r.accuracy:.1f}% [{100 * lo:.1f}, {100 * hi:.1f}]"
                  f", inner {100 * r.inner_accuracy:.1f}%, kept {100 * r.kept:.1f}%")  # fmt: skip
    ranked = sorted(plain.scores.items(), key=lambda kv: -kv[1])[:5]
    print("  best plain (non-nested) candidates: " + "; ".join(
        f"{f} + {m} {100 * a:.1f}%" for (f, m), a in ranked))  # fmt: skip
    if args.peers:
        spec = FeatureSpec(**GRID.features["recognition"][0])
        _peers(cache.vectors(spec), S, L)


if __name__ == "__main__":
    main()
