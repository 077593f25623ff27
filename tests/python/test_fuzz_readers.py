"""A deterministic mutation fuzzer for the BVH, ASF and AMC readers, and the replay of its finds.

Each input must parse or raise ``ValueError("<file>:...")``: any other exception, a ValueError not
naming the file, or a run past the per-input budget fails the test. Seeds are small real files
(``$MOCAPTENSOR_DATA`` or ../shared/data, truncated to a few frames; the data is read, never copied into the
project) or, without the data, synthetic ones. Mutations come from ``random.Random(seed)``, so the
inputs are a fixed sequence; the time budget (``$MOCAPTENSOR_FUZZ_SECONDS`` per reader, default
20) only decides how far along it a run gets. Executions and outcomes are printed (``pytest -s``).

An input that ever failed is kept as the smallest edit of one of the small files this project
writes itself (``_helpers.SMALL_*``) that reproduces it, with its exact outcome, in :data:`KEPT`;
:func:`test_replay_kept_inputs` replays them. (``MOCAPTENSOR_FUZZ_KEEP=1`` writes a run's failing
inputs into the test's tmp folder and prints where, to be reduced to such an edit.)
"""

import collections
import hashlib
import os
import random
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from _helpers import SMALL_ASF, SMALL_BVH

from mocaptensor.corpus import data_root
from mocaptensor.mocap.asfamc import read_amc, read_asf
from mocaptensor.mocap.bvh import read_bvh

PER_INPUT_SECONDS = 5.0


SYNTHETIC_AMC = """:FULLY-SPECIFIED
:DEGREES
1
root 1 2 3 0 0 0
upper 0 0 0
lower 0
2
lower 90
root 1.5 2 3e-1 0 -0 0
upper 90 .5 7.
"""

TOKENS = [
    "nan", "inf", "-Infinity", "1e999", "1e-400", "1_0", "\u00b2", "\u0661", "0x1f", "-", "+",
    ".", "0", "-1", "1", "2", "100000000", "{", "}", "{ }", "End", "Site", "Site4", "JOINT",
    "ROOT", "OFFSET", "CHANNELS", "MOTION", "HIERARCHY", "Frames:", "Frame Time:", "Xrotation",
    "Yposition", "begin", "end", "name", "direction", "length", "axis", "dof", ":root",
    ":bonedata", ":hierarchy", "order", "TX", "RX", "rx", "l", "XYZ", "XXY", "root", "\x00",
    "\r", "\t", "\n", "\xff", "\ufeff", "#", ":DEGREES", ":RADIANS", "9" * 30,
]  # fmt: skip


class _Hang(Exception):
    pass


def _alarm(signum, frame):
    raise _Hang


def _truncate_bvh(text, frames=12):
    lines = text.splitlines()
    m = next(i for i, s in enumerate(lines) if s.strip().upper() == "MOTION")
    body = [s for s in lines[m + 3 :] if s.strip()][:frames]
    return "\n".join(lines[:m] + ["MOTION", f"Frames: {len(body)}", lines[m + 2]] + body) + "\n"


def _truncate_amc(text, frames=4):
    out, seen = [], 0
    for line in text.splitlines():
        if line.strip().isdigit():
            seen += 1
            if seen > frames:
                break
        out.append(line)
    return "\n".join(out) + "\n"


def _seeds(tmp_path):
    """{reader: [seed bytes]} and the AMC skeleton's ASF path."""
    data = data_root() or Path("/nonexistent")
    bvh_files = sorted((data / "bandai_dataset1" / "data").glob("*.bvh"))[:3]
    asf_files = sorted((data / "hdm05_subset").glob("*/*/*.asf"))[:1]
    seeds = {"bvh": [], "asf": [SMALL_ASF.encode()], "amc": [SYNTHETIC_AMC.encode()]}
    skeleton = tmp_path / "skeleton.asf"
    skeleton.write_text(SMALL_ASF)
    for f in bvh_files:
        seeds["bvh"].append(_truncate_bvh(f.read_text("latin-1")).encode("latin-1"))
    if asf_files:
        asf = asf_files[0]
        amcs = sorted(asf.parent.glob(asf.stem + "_*.amc"))[:2]
        if amcs:
            seeds["asf"].append(asf.read_bytes())
            skeleton.write_bytes(asf.read_bytes())
            seeds["amc"] = [_truncate_amc(a.read_text("latin-1")).encode("latin-1") for a in amcs]
    if not seeds["bvh"]:
        from mocaptensor.mocap import write_corpus

        for f in write_corpus(tmp_path / "synthetic", n_people=1, n_frames=8, seed=3):
            seeds["bvh"].append(_truncate_bvh(f.read_text("latin-1")).encode("latin-1"))
    return seeds, skeleton


def mutate(rng, data):
    """One to four byte, token or line mutations of `data`."""
    for _ in range(rng.randint(1, 4)):
        op = rng.randrange(8)
        n = len(data)
        i = rng.randrange(n + 1)
        if op == 0 and n:  # flip a byte
            data = data[: min(i, n - 1)] + bytes([rng.randrange(256)]) + data[min(i, n - 1) + 1 :]
        elif op == 1:  # insert an interesting token
            data = data[:i] + rng.choice(TOKENS).encode("utf-8") + data[i:]
        elif op == 2:  # delete a range
            data = data[:i] + data[i + rng.randint(1, 64) :]
        elif op == 3:  # duplicate a range
            j = min(n, i + rng.randint(1, 256))
            data = data[:j] + data[i:j] + data[j:]
        elif op == 4:  # truncate
            data = data[:i]
        elif op in (5, 6):  # replace a whitespace-separated token
            parts = data.split(b" ")
            k = rng.randrange(len(parts))
            parts[k] = rng.choice(TOKENS).encode("utf-8")
            data = b" ".join(parts)
        else:  # delete, duplicate or swap lines
            lines = data.split(b"\n")
            a, b = rng.randrange(len(lines)), rng.randrange(len(lines))
            what = rng.randrange(3)
            if what == 0:
                del lines[a]
            elif what == 1:
                lines.insert(a, lines[b])
            else:
                lines[a], lines[b] = lines[b], lines[a]
            data = b"\n".join(lines)
    return data


def _check_result(result):
    """What is wrong with a parsed result ('' if nothing): frames and geometry must be finite."""
    skeleton = getattr(result, "skeleton", result)
    if hasattr(result, "frames"):
        if result.frames.shape[0] < 1:
            return "accepted a motion without frames"
        if not np.all(np.isfinite(result.frames)):
            return "accepted non-finite frames"
    for j in skeleton.joints:
        arrays = [j.offset, *j.end_sites] + ([] if j.axis is None else [j.axis])
        if not all(np.all(np.isfinite(a)) for a in arrays):
            return f"accepted non-finite geometry in joint {j.name!r}"
    return ""


def run_one(reader, path):
    """'parsed', 'error' (a ValueError naming the file), or the failure as text."""
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, PER_INPUT_SECONDS)
    try:
        problem = _check_result(reader(path))
        if problem:
            return problem
    except _Hang:
        return "hang"
    except ValueError as e:
        if str(e).startswith(f"{path}:"):
            return "error"
        return f"ValueError not naming the file: {e}"
    except Exception as e:  # noqa: BLE001 (any other exception is what the fuzzer looks for)
        return f"{type(e).__name__}: {e}"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    return "parsed"


def _readers(skeleton_path):
    sk = read_asf(skeleton_path)
    return {"bvh": read_bvh, "asf": read_asf, "amc": lambda p: read_amc(p, sk)}


@pytest.mark.parametrize("kind", ["bvh", "asf", "amc"])
def test_fuzz_reader(tmp_path, kind):
    budget = float(os.environ.get("MOCAPTENSOR_FUZZ_SECONDS", "20"))
    seeds, skeleton = _seeds(tmp_path)
    reader = _readers(skeleton)[kind]
    for seed in seeds[kind]:  # the seeds themselves parse
        path = tmp_path / f"seed.{kind}"
        path.write_bytes(seed)
        assert run_one(reader, path) == "parsed"
    rng = random.Random(1234)
    outcomes = collections.Counter()
    failures = []
    path = tmp_path / f"input.{kind}"
    end = time.monotonic() + budget
    while time.monotonic() < end:
        data = mutate(rng, rng.choice(seeds[kind]))
        path.write_bytes(data)
        outcome = run_one(reader, path)
        outcomes[outcome if outcome in ("parsed", "error", "hang") else "crash"] += 1
        if outcome not in ("parsed", "error"):
            failures.append((data, outcome))
    print(f"\nfuzz {kind}: {sum(outcomes.values())} executions, {dict(outcomes)}")
    if failures and os.environ.get("MOCAPTENSOR_FUZZ_KEEP") == "1":
        for data, outcome in failures:
            kept = tmp_path / f"fuzz-{kind}-{hashlib.sha1(data).hexdigest()[:8]}.{kind}"
            kept.write_bytes(data)
            print(f"kept {kept}: {outcome}")
    assert sum(outcomes.values()) > 0
    assert not failures, f"{len(failures)} failing inputs, first: {failures[0][1]}"


#: (reader, the line edited in its small file, the edited line, the exact outcome after '<file>:').
#: Found by this fuzzer: the readers before issue 14 accepted each of these (non-finite geometry).
KEPT = [
    ("asf", "   orientation 0 0 0", "   orientation 0 1e999 0",
     "8: non-finite number '1e999' in root orientation"),
    ("asf", "axis 0 0 90  XYZ", "axis 0 inf 90  XYZ", "14: invalid number 'inf' in axis"),
    ("asf", "axis 0 0 0 XYZ", "axis 0 0 inf XYZ", "21: invalid number 'inf' in axis"),
    ("bvh", "OFFSET 3 -2 0", "OFFSET 3 inf 0", "8: invalid number 'inf' in OFFSET of Leg"),
]  # fmt: skip


@pytest.mark.parametrize(("kind", "old", "new", "expected"), KEPT)
def test_replay_kept_inputs(tmp_path, kind, old, new, expected):
    """Each kept input gives its exact outcome: the message after '<file>:'."""
    small = {"asf": SMALL_ASF, "bvh": SMALL_BVH}[kind]
    assert small.count(old) == 1, f"{old!r} must stand once in the small {kind} file"
    path = tmp_path / f"kept.{kind}"
    path.write_text(small.replace(old, new))
    skeleton = tmp_path / "skeleton.asf"
    skeleton.write_text(SMALL_ASF)
    with pytest.raises(ValueError) as info:
        _readers(skeleton)[kind](path)
    assert str(info.value) == f"{path}:{expected}"
