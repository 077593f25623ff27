"""Each new feature option against the ``recognition`` preset, by plain and nested leave-one-out.

    OPENBLAS_NUM_THREADS=1 python benchmarks/feature_options.py {hdm05|bandai} [OPTION ...]

OPTION is a name of :data:`OPTIONS` (default: all). For each option, the ``recognition`` preset
with the option's FeatureSpec fields replaced is scored by plain leave-one-subject-out with every
method of :data:`METHODS`, next to the preset itself; then the nested estimate
(:func:`mocaptensor.recognition.selection.nested_leave_one_subject_out`: the choice among
{preset, preset + option} x METHODS made on the training subjects only) is compared with the
nested estimate over {preset} x METHODS. Prints accuracies with Wilson 95% intervals. An option
is kept when it helps somewhere and hurts nowhere by more than its interval (docs/results.md).
The real corpora come from MOCAPTENSOR_DATA; without them the script says so and exits.
"""

import sys
import time

import mocaptensor as mt
from mocaptensor.features import FeatureSpec
from mocaptensor.features.presets import FEATURE_PRESETS
from mocaptensor.recognition.selection import Grid, nested_leave_one_subject_out
from mocaptensor.recognition.statistics import wilson_interval
from mocaptensor.recognition.takes import FeatureCache, named_takes

if mt.corpus.data_root() is None:
    sys.exit("feature_options: no real corpora (set MOCAPTENSOR_DATA); nothing to do")
OPTIONS = {
    "pyramid 2 (whole, halves)": {"pyramid": 2},
    "pyramid 3 (whole, halves, thirds)": {"pyramid": 3},
    "positions instead of quaternions": {"representation": "positions"},
    "cycles whole (crop cyclic clips to whole periods)": {"cycles": "whole"},
    "positions, cycles whole": {"representation": "positions", "cycles": "whole"},
    "quaternion+positions (both per joint, equal block shares)": {
        "representation": "quaternion+positions"},
    "positions, body size by height": {"representation": "positions", "body_size": "height"},
    "quaternion+positions, body size by height": {
        "representation": "quaternion+positions", "body_size": "height"},
    # body-part subsets by hdm05's and bandai's joint names (hip joints down to the toes)
    "upper body (legs excluded)": {"exclude": ("?hipjoint", "?femur", "?tibia", "?foot", "?toes",
                                               "*Leg_*", "Foot_*", "Toes_*")},
    "legs only": {"include": ("?hipjoint", "?femur", "?tibia", "?foot", "?toes", "*Leg_*",
                              "Foot_*", "Toes_*")},
}
METHODS = ("multilinear", "invariant", "discriminant")
name = sys.argv[1]
wanted = [o for o in OPTIONS if not sys.argv[2:] or any(a in o for a in sys.argv[2:])]
takes = named_takes(name)
cache = FeatureCache(takes.motions)
base_kwargs, base_norm = FEATURE_PRESETS["recognition"]
n = len(takes.labels)


def ci(hits):
    lo, hi = wilson_interval(hits, n)
    return f"{100 * hits / n:.1f}% [{100 * lo:.1f}, {100 * hi:.1f}]"


def plain(kwargs):
    spec = FeatureSpec(**kwargs)
    X = cache.vectors(spec)
    out = {}
    for m in METHODS:
        norm = mt.features.FeatureNormalizer(spec) if base_norm else None
        r = mt.leave_one_subject_out(X, takes.subjects, takes.labels, method=m, normalizer=norm)
        out[m] = int(r.confusion.trace())
    return out


def nested(features):
    grid = Grid(features=features, methods={m: {"method": m} for m in METHODS})
    r = nested_leave_one_subject_out(cache, takes.subjects, takes.labels, grid=grid)
    return int(r.confusion.trace()), r.choices()


t0 = time.perf_counter()
base = plain(base_kwargs)
base_nested, _ = nested({"recognition": (base_kwargs, base_norm)})
print(f"{name}: {n} queries; recognition preset: "
      + ", ".join(f"{m} {ci(h)}" for m, h in base.items())
      + f"; nested over the methods {ci(base_nested)}", flush=True)  # fmt: skip
print("| option | " + " | ".join(METHODS) + " | nested {preset, +option} | its choices |")
print("|---|" + "---|" * (len(METHODS) + 2))
for opt in wanted:
    kwargs = {**base_kwargs, **OPTIONS[opt]}
    res = plain(kwargs)
    hits, choices = nested({"recognition": (base_kwargs, base_norm), opt: (kwargs, base_norm)})
    chosen = "; ".join(f"{f} + {m}: {len(s)}" for (f, m), s in choices.items())
    print(f"| {opt} | " + " | ".join(f"{ci(res[m])} ({res[m] - base[m]:+d})" for m in METHODS)
          + f" | {ci(hits)} ({hits - base_nested:+d}) | {chosen} |", flush=True)  # fmt: skip
print(f"({time.perf_counter() - t0:.0f} s)")
