"""A deterministic mutation fuzzer for the BVH, ASF and AMC readers, and the replay of its finds.

Each input must parse or raise ``ValueError("<file>:...")``: any other exception, a ValueError not
naming the file, or a run past the per-input budget fails the test. Seeds are small real files
(``$MOCAPTENSOR_DATA`` or ../shared/data, truncated to a few frames; the data is read, never copied into the
project) or, without the data, synthetic ones. Mutations come from ``random.Random(seed)``, so the
inputs are a fixed sequence; the time budget (``$MOCAPTENSOR_FUZZ_SECONDS`` per reader, default
20) only decides how far along it a run gets. Executions and outcomes are printed (``pytest -s``).

An input that ever failed is kept in ``tests/python/hostile/`` (set ``MOCAPTENSOR_FUZZ_KEEP=1`` to
have a run write its failures there) with its exact outcome in ``hostile/outcomes.txt``, and
:func:`test_replay_kept_inputs` replays them.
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

from mocaptensor.corpus import data_root
from mocaptensor.mocap.asfamc import read_amc, read_asf
from mocaptensor.mocap.bvh import read_bvh

HOSTILE = Path(__file__).parent / "hostile"
PER_INPUT_SECONDS = 5.0

SYNTHETIC_ASF = """:version 1.10
:name FUZZ
:units
  length 1.0
  angle deg
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name upper
     direction 1 0 0
     length 2
     axis 0 0 90  XYZ
    dof rx ry rz
    limits (-160.0 20.0)
           (-70.0 70.0)
           (-60.0 70.0)
  end
  begin
     id 2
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
    seeds = {"bvh": [], "asf": [SYNTHETIC_ASF.encode()], "amc": [SYNTHETIC_AMC.encode()]}
    skeleton = tmp_path / "skeleton.asf"
    skeleton.write_text(SYNTHETIC_ASF)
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
        for data, _ in failures:
            name = f"fuzz-{kind}-{hashlib.sha1(data).hexdigest()[:8]}.{kind}"
            (HOSTILE / name).write_bytes(data)  # then add its outcome to outcomes.txt
    assert sum(outcomes.values()) > 0
    assert not failures, f"{len(failures)} failing inputs, first: {failures[0][1]}"


def _kept():
    lines = (HOSTILE / "outcomes.txt").read_text(encoding="utf-8").splitlines()
    return [tuple(line.split("\t", 1)) for line in lines if line and not line.startswith("#")]


def test_every_kept_input_has_an_outcome():
    names = {name for name, _ in _kept()}
    files = {p.name for p in HOSTILE.iterdir() if p.suffix in (".bvh", ".asf", ".amc")}
    assert files == names


@pytest.mark.parametrize(("name", "expected"), _kept())
def test_replay_kept_inputs(tmp_path, name, expected):
    """Each kept input gives its exact outcome: 'parsed' or the message after '<file>:'."""
    path = HOSTILE / name
    skeleton = tmp_path / "skeleton.asf"
    skeleton.write_text(SYNTHETIC_ASF)
    reader = _readers(skeleton)[path.suffix[1:]]
    if expected == "parsed":
        reader(path)
        return
    with pytest.raises(ValueError) as info:
        reader(path)
    assert str(info.value) == f"{path}:{expected}"
