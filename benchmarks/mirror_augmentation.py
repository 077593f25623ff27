"""Mirror augmentation of the training set (left and right swapped), leave one subject out.

    OPENBLAS_NUM_THREADS=1 python benchmarks/mirror_augmentation.py {hdm05|bandai}

Joint positions (32 frames, as trajectories and as the stats+velocity summary, z-scored with
each fold's training statistics). In every fold the training takes are used as they are, and
again with their mirror images added (:func:`mocaptensor.features.mirror.augment_with_mirror`,
same subject, same label; the lateral axis read from the training vectors); the test subject's
takes are never mirrored. Prints both accuracies with Wilson 95% intervals per method. The real
corpora come from MOCAPTENSOR_DATA; without them the script says so and exits.
"""

import sys

import numpy as np

import mocaptensor as mt
from mocaptensor.features import FeatureNormalizer, FeatureSpec, feature_channels
from mocaptensor.features.mirror import lateral_axis, mirror_vectors
from mocaptensor.recognition.statistics import wilson_interval
from mocaptensor.recognition.takes import FeatureCache, named_takes

if mt.corpus.data_root() is None:
    sys.exit("mirror_augmentation: no real corpora (set MOCAPTENSOR_DATA); nothing to do")
name = sys.argv[1]
takes = named_takes(name)
cache = FeatureCache(takes.motions)
S, L = np.array(takes.subjects), np.array(takes.labels)
n = len(L)


def ci(hits):
    lo, hi = wilson_interval(hits, n)
    return f"{100 * hits / n:.1f}% [{100 * lo:.1f}, {100 * hi:.1f}]"


print(f"{name}: {n} queries")
print("| features | method | as recorded | with mirror images |")
print("|---|---|---|---|")
for summary in ("stats+velocity", None):
    spec = FeatureSpec(n_frames=32, representation="positions", summary=summary)
    X = cache.vectors(spec)
    channels = feature_channels(takes.motions[0], spec)
    for method in ("multilinear", "invariant", "discriminant", "nearest"):
        hits = [0, 0]
        for p in sorted(set(S)):
            tr, te = S != p, S == p
            for aug in (0, 1):
                Xt, St, Lt = X[tr], list(S[tr]), list(L[tr])
                if aug:
                    lat = lateral_axis(Xt, channels, spec)
                    Xt = np.concatenate([Xt, mirror_vectors(Xt, channels, spec, lat)])
                    St, Lt = St * 2, Lt * 2
                rec = mt.MotionRecognizer(method=method, normalizer=FeatureNormalizer(spec))
                rec.fit(Xt, Lt, subjects=St)
                hits[aug] += int(np.sum(rec.predict(X[te]) == L[te]))
        label = f"positions/{summary or 'trajectory'}/z"
        print(f"| {label} | {method} | {ci(hits[0])} | {ci(hits[1])} |", flush=True)
