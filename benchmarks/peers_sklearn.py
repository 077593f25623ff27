"""The scikit-learn peers against the tensor recognizers, same folds, same features, same run.

    OPENBLAS_NUM_THREADS=1 python benchmarks/peers_sklearn.py {hdm05|bandai} [PRESET]

Features: the named preset (default ``recognition``) with its per-channel z-score fitted on each
fold's training subjects only (:class:`mocaptensor.features.FeatureNormalizer`, the same
transform for every recognizer). Folds: leave one subject out, every take a query. Peers:
logistic regression (``C=1``), linear SVM, a 300-tree random forest (seed 0) and 1-NN; ours:
every method of :data:`mocaptensor.recognition.METHODS` but the paper's (slow on bandai, and
far behind). Prints accuracy, Wilson 95% interval, seconds (the fold loop, features extracted),
and each of ours minus the best peer in points. The real corpora come from MOCAPTENSOR_DATA;
without them the script says so and exits.
"""

import sys
import time
import warnings

import numpy as np
from sklearn.ensemble import RandomForestClassifier
from sklearn.linear_model import LogisticRegression
from sklearn.neighbors import KNeighborsClassifier
from sklearn.svm import LinearSVC

import mocaptensor as mt
from mocaptensor.recognition.statistics import wilson_interval

if mt.corpus.data_root() is None:
    sys.exit("peers_sklearn: no real corpora (set MOCAPTENSOR_DATA); nothing to do")
name = sys.argv[1]
preset_name = sys.argv[2] if len(sys.argv) > 2 else "recognition"
spec, norm = mt.preset(preset_name)
load = mt.corpus.load_hdm05 if name == "hdm05" else mt.corpus.load_bandai
c = load(spec=spec)
X = c.take_vectors
S = np.array([c.subjects[s] for s in c.take_subjects])
L = np.array([c.actions[a] for a in c.take_actions])
PEERS = {
    "sklearn logistic regression": lambda: LogisticRegression(max_iter=5000),
    "sklearn linear SVM": lambda: LinearSVC(max_iter=20000),
    "sklearn random forest (300)": lambda: RandomForestClassifier(300, random_state=0, n_jobs=1),
    "sklearn 1-NN": lambda: KNeighborsClassifier(1),
}
OURS = [m for m in mt.METHODS if m != "paper"]


def peer_loso(make):
    hits = 0
    for p in sorted(set(S)):
        tr, te = S != p, S == p
        z = mt.features.FeatureNormalizer(spec).fit(X[tr]) if norm is not None else None
        f = (lambda A: z.transform(A)) if z is not None else (lambda A: A)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            pred = make().fit(f(X[tr]), L[tr]).predict(f(X[te]))
        hits += int(np.sum(pred == L[te]))
    return hits


rows = []
for label, make in PEERS.items():
    t = time.perf_counter()
    rows.append((label, peer_loso(make), time.perf_counter() - t))
for m in OURS:
    t = time.perf_counter()
    r = mt.leave_one_subject_out(X, S.tolist(), L.tolist(), method=m, normalizer=norm)
    rows.append((m, int(np.trace(r.confusion)), time.perf_counter() - t))
n = len(L)
best_peer = max(h for lab, h, _ in rows if lab.startswith("sklearn"))
print(f"{name}, --features {preset_name}: {n} queries, {len(set(S))} folds, T = {X.shape[1]}")
print("| recognizer | accuracy | 95% CI (Wilson) | seconds | minus best peer |")
print("|---|---|---|---|---|")
for label, hits, sec in rows:
    lo, hi = wilson_interval(hits, n)
    diff = "" if label.startswith("sklearn") else f"{100 * (hits - best_peer) / n:+.1f}"
    print(f"| {label} | {100 * hits / n:.1f}% ({hits}/{n}) | {100 * lo:.1f}-{100 * hi:.1f}% "
          f"| {sec:.1f} | {diff} |")  # fmt: skip
