"""Nested leave-one-subject-out selection of the feature setting and the method (docs/results.md).

    OPENBLAS_NUM_THREADS=1 python benchmarks/nested_selection.py {hdm05|bandai} [methods]

For each outer held-out subject p, every (feature setting, method) of the grid is scored by
leave-one-subject-out over the other subjects only (inner); the best inner accuracy picks the
setting (ties: the larger key), and p's queries are scored with it (outer). The outer results
over all p are the nested accuracy: an estimate that never looked at the test subject. Prints
it with its Wilson 95% interval, the setting each fold chose, the nested accuracy within each
method, and the five best plain (non-nested) LOSO settings for reference. Results are cached in
build/nested-<corpus>-<methods>.pkl. The real corpora come from MOCAPTENSOR_DATA (default
../shared/data); without them the script says so and exits.
"""

import json
import os
import pickle
import sys
import time

import mocaptensor as mt
from mocaptensor.features import FeatureNormalizer, FeatureSpec
from mocaptensor.recognition.statistics import wilson_interval

name = sys.argv[1]
if mt.corpus.data_root() is None:
    sys.exit("nested_selection: no real corpora (set MOCAPTENSOR_DATA); nothing to do")
methods = sys.argv[2].split(",") if len(sys.argv) > 2 else ["multilinear", "nearest", "pca"]
load = mt.corpus.load_hdm05 if name == "hdm05" else mt.corpus.load_bandai
GRID = []
for rep in ("euler", "quaternion", "positions"):  # 32 frames throughout
    for summ in (None, "stats", "stats+velocity"):
        for norm in (False, True):
            GRID.append({"representation": rep, "summary": summ, "normalize": norm})
os.makedirs("build", exist_ok=True)
cache = f"build/nested-{name}-{'_'.join(methods)}.pkl"
res = {}
if os.path.exists(cache):
    with open(cache, "rb") as fh:
        res = pickle.load(fh)
data = {}
t0 = time.time()
for g in GRID:
    spec = FeatureSpec(n_frames=32, representation=g["representation"], summary=g["summary"])
    sk = (g["representation"], g["summary"])
    if sk not in data:
        c = load(spec=spec)
        data = {
            sk: (
                c.take_vectors,
                [c.subjects[s] for s in c.take_subjects],
                [c.actions[a] for a in c.take_actions],
                spec,
            )
        }
    X, S, L, spec = data[sk]
    subs = sorted(set(S))
    for m in methods:
        key = json.dumps(g, sort_keys=True) + "|" + m
        if key in res:
            continue
        norm = FeatureNormalizer(spec) if g["normalize"] else None
        full = mt.leave_one_subject_out(X, S, L, method=m, normalizer=norm)
        outer = {
            p: [int(pr.true == pr.predicted) for pr in full.predictions if pr.subject == p]
            for p in subs
        }
        inner = {}
        for p in subs:
            keep = [i for i, s in enumerate(S) if s != p]
            r = mt.leave_one_subject_out(
                X[keep], [S[i] for i in keep], [L[i] for i in keep], method=m, normalizer=norm
            )
            inner[p] = r.accuracy
        res[key] = (outer, inner)
        with open(cache, "wb") as fh:
            pickle.dump(res, fh)
        print(f"{time.time() - t0:6.0f}s {key}: LOSO {full.accuracy:.3f}", flush=True)
# nested selection over (setting, method)
keys = sorted(res)
subs = sorted(next(iter(res.values()))[0])
C = N = 0
chosen = []
for p in subs:
    best = max(keys, key=lambda k: (res[k][1][p], k))
    o = res[best][0][p]
    C += sum(o)
    N += len(o)
    chosen.append((p, best))
lo, hi = wilson_interval(C, N)
print(f"NESTED {name}: {100 * C / N:.1f}% [{100 * lo:.1f}, {100 * hi:.1f}] ({C}/{N})")
for p, k in chosen:
    print("  ", p, k)
for m in methods:
    ks = [k for k in keys if k.endswith("|" + m)]
    C = N = 0
    for p in subs:
        b = max(ks, key=lambda k: (res[k][1][p], k))
        o = res[b][0][p]
        C += sum(o)
        N += len(o)
    print(f"  nested within {m}: {100 * C / N:.1f}%")
best_loso = sorted(keys, key=lambda k: -sum(sum(v) for v in res[k][0].values()))[:5]
for k in best_loso:
    o = res[k][0]
    print("  non-nested", k, f"{100 * sum(map(sum, o.values())) / sum(map(len, o.values())):.1f}")
