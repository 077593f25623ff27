"""Subject centring (features/subject_centering.py) on fixed settings, and what it assumes.

    OPENBLAS_NUM_THREADS=1 python benchmarks/subject_centring.py {hdm05|bandai} [--balance METHOD]

Part 1: leave one subject out on the ``recognition`` features, every method of ours but the
paper's, and scikit-learn's logistic regression in the same folds (z-score fitted on each fold's
training takes), each on the raw vectors and on the vectors centred per subject (every subject,
the held-out one included, on its own takes: no label read). Part 2 (``--balance METHOD``): the
same folds with each held-out subject's queries cut to a random part of the actions (all, two
thirds, one third; three draws per fold for the parts, seed 0), so the held-out person's mean
is over fewer actions than the training people's (the training side centred by the additive
fit with its labels, as the product does); raw against centred on the mean
(``center_by_subject``) and centred on the offset the recognizer's answers refine
(``center_by_prediction``, what ``AutoRecognizer`` and the selection do for a held-out person),
for METHOD. Prints
k/n and percentages; the real corpora come from MOCAPTENSOR_DATA (without them the script says
so and exits).
"""

from __future__ import annotations

import argparse
import sys
import warnings

import numpy as np

import mocaptensor as mt
from mocaptensor.features import FeatureNormalizer
from mocaptensor.features.subject_centering import (
    action_means,
    center_by_prediction,
    center_by_subject,
)
from mocaptensor.recognition.selection_rules import answers_of


def _logistic(X: np.ndarray, S: np.ndarray, L: np.ndarray, spec: mt.FeatureSpec) -> int:
    from sklearn.linear_model import LogisticRegression

    hits = 0
    for p in sorted(set(S)):
        tr, te = S != p, S == p
        z = FeatureNormalizer(spec).fit(X[tr])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            clf = LogisticRegression(max_iter=5000).fit(z.transform(X[tr]), L[tr])
        hits += int(np.sum(clf.predict(z.transform(X[te])) == L[te]))
    return hits


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("corpus", choices=("hdm05", "bandai"))
    ap.add_argument("--balance", metavar="METHOD", help="also part 2 for this method")
    args = ap.parse_args()
    if mt.corpus.data_root() is None:
        sys.exit("subject_centring: no real corpora (set MOCAPTENSOR_DATA); nothing to do")
    spec, norm = mt.preset("recognition")
    load = mt.corpus.load_hdm05 if args.corpus == "hdm05" else mt.corpus.load_bandai
    c = load(spec=spec)
    X = c.take_vectors
    S = np.array([c.subjects[s] for s in c.take_subjects])
    L = np.array([c.actions[a] for a in c.take_actions])
    C = center_by_subject(X, S.tolist())
    n = len(L)
    print(f"{args.corpus}, recognition features, leave one subject out, {n} queries")
    print("| recognizer | raw | centred per subject |")
    print("|---|---|---|")
    a, b = _logistic(X, S, L, spec), _logistic(C, S, L, spec)
    print(f"| scikit-learn logistic regression | {a}/{n} ({100 * a / n:.1f}%) | {b}/{n} "
          f"({100 * b / n:.1f}%) |")  # fmt: skip
    for m in [m for m in mt.METHODS if m != "paper"]:
        k = [int(np.trace(mt.leave_one_subject_out(V, S.tolist(), L.tolist(), method=m,
                                                   normalizer=norm).confusion)) for V in (X, C)]
        print(f"| {m} | {k[0]}/{n} ({100 * k[0] / n:.1f}%) | {k[1]}/{n} ({100 * k[1] / n:.1f}%) |",
              flush=True)  # fmt: skip
    if not args.balance:
        return
    actions, rng = sorted(set(L)), np.random.default_rng(0)
    print(f"\nheld-out subject with part of the actions, method {args.balance}:")
    print("| part of the actions | queries | raw | centred on the mean | centred, refined |")
    print("|---|---|---|---|---|")
    for part in (1.0, 2 / 3, 1 / 3):
        hits, q = {"raw": 0, "centred": 0, "refined": 0}, 0
        for _ in range(1 if part == 1.0 else 3):
            for p in sorted(set(S)):
                tr = S != p
                keep = rng.choice(actions, size=max(2, round(part * len(actions))), replace=False)
                te = np.flatnonzero((S == p) & np.isin(L, keep))
                for mode in hits:  # the training side as the product does: the additive fit
                    fit = X[tr] if mode == "raw" else center_by_subject(
                        X[tr], S[tr].tolist(), L[tr].tolist())  # fmt: skip
                    model = mt.MotionRecognizer(method=args.balance, normalizer=FeatureNormalizer(
                        spec)).fit(fit, L[tr].tolist(), subjects=S[tr].tolist())  # fmt: skip
                    ask = X[te]
                    if mode == "centred":
                        ask = center_by_subject(X[te], S[te].tolist())
                    elif mode == "refined":
                        means = action_means(fit, L[tr].tolist(), model.classes_.tolist())
                        ask = center_by_prediction(X[te], S[te].tolist(), means,
                                                   answers_of(model))  # fmt: skip
                    hits[mode] += int(np.sum(model.predict(ask) == L[te]))
                q += len(te)
        print(f"| {part:.2f} | {q} | " + " | ".join(f"{100 * h / q:.1f}%" for h in hits.values())
              + " |", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
