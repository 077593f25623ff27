"""The hostile-input census (``benchmarks/hostile_census.py``) counts what it runs, and can fail.

A reader replaced by a faulty one (a segfault, an exit, a hang, the wrong exception) is counted as
crash, hang or unclean, the inputs after it in the same batch still run, and the exit status says
so; the command itself, on a tiny budget, runs every hostile case with every count adding up.
"""

import faulthandler
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from _helpers import SMALL_BVH

_ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(_ROOT / "benchmarks"))

import hostile_census as hc  # noqa: E402

_REAL_BVH = hc.READERS["bvh"]
# SMALL_BVH with three rotation channels at the root, so that its features exist (the heading)
GOOD_BVH = (SMALL_BVH.replace("CHANNELS 3 Xposition Yposition Zrotation",
                              "CHANNELS 5 Xposition Yposition Zrotation Xrotation Yrotation")
            .replace("1 2 3 4", "1 2 3 0 0 4").replace("5 6 7 8", "5 6 7 0 0 8"))  # fmt: skip


def faulty_bvh(path, **kwargs):
    """The BVH reader, except for inputs whose file name asks for a fault."""
    name = Path(path).name
    if name.startswith("segv"):
        faulthandler.disable()  # pytest's, inherited by the child: no dump in the test log
        os.kill(os.getpid(), signal.SIGSEGV)
    if name.startswith("exit"):
        os._exit(3)
    if name.startswith("sleep"):
        time.sleep(60)
    if name.startswith("runtime"):
        raise RuntimeError("boom")
    if name.startswith("anonymous"):
        raise ValueError("a message that names no file")
    return _REAL_BVH(path, **kwargs)


FAULTS = [  # (file name, expected outcome)
    ("good1", hc.ACCEPTED), ("segv", hc.CRASH), ("good2", hc.ACCEPTED), ("sleep", hc.HANG),
    ("good3", hc.ACCEPTED), ("exit", hc.CRASH), ("runtime", hc.UNCLEAN),
    ("anonymous", hc.UNCLEAN), ("frames0", hc.CLEAN), ("good4", hc.ACCEPTED),
]  # fmt: skip


def test_crashes_hangs_and_unclean_errors_are_counted(tmp_path, monkeypatch):
    monkeypatch.setitem(hc.READERS, "bvh", faulty_bvh)
    jobs = []
    for name, _ in FAULTS:
        text = GOOD_BVH.replace("Frames: 2", "Frames: 0") if name == "frames0" else GOOD_BVH
        path = tmp_path / f"{name}.bvh"
        path.write_text(text)
        expect = hc.ACCEPTED if name.startswith("good") else None
        jobs.append(hc.Job("faults", name, "bvh", str(path), expect=expect))
    jobs.append(hc.Job("faults", "unexpected", "bvh", str(tmp_path / "frames0.bvh"),
                       expect=hc.ACCEPTED))  # fmt: skip
    work = tmp_path / "work"
    work.mkdir()
    runner = hc.Runner(work, limit=2.0, memory=0)
    try:
        tally = hc.run_category(runner, jobs)
    finally:
        runner.close()
    results = [f.split(": ")[1] for f in tally.failures]
    assert tally.counts == {hc.ACCEPTED: 4, hc.CLEAN: 2, hc.UNCLEAN: 2, hc.CRASH: 2, hc.HANG: 1}
    assert tally.tried == len(jobs) and tally.unexpected == 1
    assert results == [hc.CRASH, hc.HANG, hc.CRASH, hc.UNCLEAN, hc.UNCLEAN, hc.CLEAN]
    assert "killed by SIGSEGV" in tally.failures[0]
    assert "no answer in 2 s" in tally.failures[1]
    assert "exited with status 3" in tally.failures[2]
    assert "RuntimeError: boom" in tally.failures[3]
    assert "ValueError not naming the file" in tally.failures[4]
    assert "frame count must be at least 1, got 0 (expected 'accepted')" in tally.failures[5]
    assert hc.exit_status({"faults": tally}) == 1
    row = next(r for r in hc.table({"faults": tally}).splitlines() if r.startswith("faults"))
    assert row.split()[1:8] == ["11", "4", "2", "2", "2", "1", "1"]


@pytest.mark.parametrize(
    ("message", "outcome"),
    [
        ("{p}:3: invalid number 'nan' in frame 1", hc.CLEAN),
        ("{p}: not a regular file (a FIFO)", hc.CLEAN),
        ("{p}: expected 3 frames", hc.UNCLEAN),  # about content, without its line
        ("{p}x:3: a message about another file", hc.UNCLEAN),
        ("invalid number 'nan'", hc.UNCLEAN),
    ],
)
def test_error_messages_are_judged_by_the_file_and_line(message, outcome):
    assert hc._error_outcome(message.format(p="/d/a.bvh"), "/d/a.bvh")[0] == outcome


def test_the_census_runs_every_hostile_case_and_its_counts_add_up():
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    proc = subprocess.run(
        [sys.executable, str(_ROOT / "benchmarks" / "hostile_census.py"), "--fuzz-seconds",
         "0.5", "--no-real", "--no-cli"],
        capture_output=True, text=True, timeout=120, env=env, stdin=subprocess.DEVNULL,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    rows = {m.group(1): [int(v) for v in m.group(2).split()]
            for m in re.finditer(r"^(hostile corpus|fuzz \w+|total)\s+((?:\d+\s+){7})",
                                 proc.stdout, re.MULTILINE)}  # fmt: skip
    assert set(rows) == {"hostile corpus", "fuzz bvh", "fuzz asf", "fuzz amc", "total"}
    for name, (tried, accepted, clean, unclean, crash, hang, unexpected) in rows.items():
        assert tried == accepted + clean + unclean + crash + hang, name
        assert unclean == crash == hang == unexpected == 0, name
        assert tried > 0, name
    assert rows["total"][0] == sum(r[0] for n, r in rows.items() if n != "total")
    assert rows["hostile corpus"][1] > 0 and rows["hostile corpus"][2] > 0
