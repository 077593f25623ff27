"""Data makers and comparisons shared by the recognition tests (not a test module)."""

from __future__ import annotations

import os
import pathlib

import numpy as np

# PoCL reads its cache folder when the first context is created (lazily, in a test).
_ROOT = pathlib.Path(__file__).resolve().parents[2]
os.environ.setdefault("POCL_CACHE_DIR", str(_ROOT / "build" / "pocl-cache-python"))


def entrywise_close(a, b, tol=1e-8):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape
    # An exact zero (the query equals a cell) is compared absolutely, against the largest score.
    scale = np.where(b == 0, np.max(np.abs(b)), np.abs(b))
    err = np.max(np.abs(a - b) / scale)
    assert err <= tol, f"max entrywise relative error {err:.3g} > {tol:g}"


def database(rng, shape):
    return rng.standard_normal(shape)


def clustered_database(rng, M, N, T, noise):
    """Each action a smooth prototype; each subject a small offset plus noise."""
    t = np.linspace(0, 1, T)
    protos = np.stack([np.sin(2 * np.pi * (j + 1) * t + j) for j in range(N)])
    style = 0.1 * rng.standard_normal((M, 1, T))
    return protos[None] + style + noise * rng.standard_normal((M, N, T))

def samples(rng, subjects, actions, T, takes, noise=0.05):
    """Feature vectors: one prototype per action, a style per subject, noise per take."""
    t = np.linspace(0, 1, T)
    protos = {a: np.sin(2 * np.pi * (k + 1) * t + k) for k, a in enumerate(actions)}
    styles = {s: 0.1 * rng.standard_normal(T) for s in subjects}
    X, S, L = [], [], []
    for s in subjects:
        for a in actions:
            for _ in range(takes):
                X.append(protos[a] + styles[s] + noise * rng.standard_normal(T))
                S.append(s)
                L.append(a)
    return np.array(X), S, L


def people_takes(rng, M, N, T, takes, noise, offset):
    """Takes (X, S, L) of M people doing N actions (integer labels): person i scales every
    action's base signal by 1 + 0.2 i and adds an own offset (`offset` x normal), each take
    adds noise. The fixture of the people-aware recognizers' tests and of LOSO in C."""
    base = rng.standard_normal((N, T))
    X, S, L = [], [], []
    for i in range(M):
        off = offset * rng.standard_normal(T)
        for _ in range(takes):
            for j in range(N):
                X.append((1 + 0.2 * i) * base[j] + off + noise * rng.standard_normal(T))
                S.append(i)
                L.append(j)
    return np.array(X), np.array(S), np.array(L)



def recognizer(D, criterion="relative", path="fast", floor=1e-12, rank_tol=1e-10,
               products="auto"):  # fmt: skip
    """The paper's compiled recognizer, its options spelled as users spell them."""
    from mocaptensor import _core, options

    return _core.Recognizer(
        D,
        options.choose(options.CRITERIA, criterion, "criterion"),
        options.choose(options.PATHS, path, "path"),
        floor,
        rank_tol,
        None,
        options.choose(options.PRODUCTS, products, "products"),
    )


# Small files of each reader's format, written by the reader tests (hostile cases, fuzz seeds).
SMALL_BVH = """HIERARCHY
ROOT Hips
{
OFFSET 0 0 0
CHANNELS 3 Xposition Yposition Zrotation
JOINT Leg
{
OFFSET 3 -2 0
CHANNELS 1 Xrotation
End Site
{
OFFSET 0 -40 1
}
}
}
MOTION
Frames: 2
Frame Time: 0.5
1 2 3 4
5 6 7 8
"""

SMALL_ASF = """:version 1.10
:units
  angle deg
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     name upper
     direction 1 0 0
     length 2
     axis 0 0 90  XYZ
    dof rx ry rz
  end
  begin
     name lower
     direction 0 -1 0
     length 3
     axis 0 0 0 XYZ
    dof rx
  end
:hierarchy
  begin
    root upper
    upper lower
  end
"""

SMALL_AMC = """:FULLY-SPECIFIED
:DEGREES
1
root 1 2 3 0 0 0
upper 0 0 0
lower 0
2
root 1 2 3 0 0 0
upper 90 0 0
lower 90
"""
