"""Limits (issue 14.3): sizes are checked against what they would allocate before they are
allocated, and an allocation that fails anywhere, OpenBLAS's included, is an error, not a hang.

The address-space runs start a child Python under ``prlimit --as`` (skipped without prlimit):
each must end within its timeout, with success or with a clean out-of-memory error.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap

import pytest

from mocaptensor import limits
from mocaptensor.corpus import load_corpus
from mocaptensor.limits import SizeLimitError, check_bytes, corpus_bytes, format_bytes
from mocaptensor.mocap.gait_corpus import write_corpus

PATTERN = "{subject}_{action}.bvh"


def _cli(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mocaptensor", *args], capture_output=True,
                          text=True, timeout=300, env=env)  # fmt: skip


def test_available_bytes_follows_the_environment(monkeypatch):
    monkeypatch.setenv(limits.MAX_BYTES_ENV, "12345")
    assert limits.available_bytes() == 12345
    monkeypatch.setenv(limits.MAX_BYTES_ENV, "lots")
    with pytest.raises(ValueError, match="MOCAPTENSOR_MAX_BYTES: expected an int"):
        limits.available_bytes()
    monkeypatch.delenv(limits.MAX_BYTES_ENV)
    phys = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    assert 0 < limits.available_bytes() <= phys


def test_check_bytes_states_the_estimate(monkeypatch):
    monkeypatch.setenv(limits.MAX_BYTES_ENV, str(2 * 10**9))
    check_bytes("fits", 2 * 10**9)
    with pytest.raises(SizeLimitError) as e:
        check_bytes("--frames 7", 3_400_000_000, " for x")
    assert str(e.value).startswith("--frames 7 needs about 3.4 GB of memory for x (available 2.0 GB")
    assert isinstance(e.value, ValueError) and e.value.needed == 3_400_000_000
    assert format_bytes(999) == "999 B" and format_bytes(1.5e12) == "1.5 TB"


def test_corpus_estimate_grows_with_every_size():
    base = corpus_bytes(30, (10, 3), 64, 42)
    assert base > 8 * 30 * 64 * 42  # at least the take vectors
    for bigger in (corpus_bytes(60, (10, 3), 64, 42), corpus_bytes(30, (20, 3), 64, 42),
                   corpus_bytes(30, (10, 3), 128, 42), corpus_bytes(30, (10, 3), 64, 84),
                   corpus_bytes(30, (10, 3), 2, 42, 10**6)):  # fmt: skip
        assert bigger > base or bigger > corpus_bytes(30, (10, 3), 2, 42)


@pytest.fixture(scope="module")
def small_corpus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("limits-corpus")
    write_corpus(folder, n_people=3, seed=1)
    return folder


def test_load_corpus_refuses_before_computing_features(small_corpus, monkeypatch):
    monkeypatch.setenv(limits.MAX_BYTES_ENV, str(10**6))
    with pytest.raises(SizeLimitError, match=r"9 takes of 64 frames x 42 channels needs about"):
        load_corpus(small_corpus, pattern=PATTERN)
    monkeypatch.setenv(limits.MAX_BYTES_ENV, str(10**9))
    assert load_corpus(small_corpus, pattern=PATTERN).shape == (3, 3, 64 * 42)


def test_cli_frames_too_large_is_one_line_before_the_work(tmp_path):
    r = _cli("evaluate", "demo", "--frames", "1000000000", "--out", str(tmp_path / "o"))
    assert r.returncode == 1, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert lines[0].startswith("mocaptensor: --people 10 with --frames 1000000000 needs about ")
    assert "TB of memory" in lines[0] and "(available " in lines[0]


def test_cli_corpus_folder_frames_too_large(small_corpus, tmp_path):
    r = _cli("evaluate", str(small_corpus), "--pattern", PATTERN, "--frames", "1000000000",
             "--out", str(tmp_path / "o"))  # fmt: skip
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    assert r.stderr.startswith("mocaptensor: --frames 1000000000: "), r.stderr
    assert "9 takes of 1000000000 frames x 42 channels needs about" in r.stderr


def test_cli_people_too_many(tmp_path):
    r = _cli("evaluate", "demo", "--people", "100000", "--out", str(tmp_path / "o"))
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    assert r.stderr.startswith("mocaptensor: --people 100000 needs about "), r.stderr
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())
    r = _cli("evaluate", "demo", "--people", "0", "--out", str(tmp_path / "o"))
    assert r.returncode == 1 and "--people: expected an int >= 1, got 0" in r.stderr, r.stderr


# ---- allocation failure under an address-space limit ------------------------------------------

RECOGNIZE = textwrap.dedent(
    """
    import numpy as np, mocaptensor as mct
    from mocaptensor.limits import SizeLimitError
    rng = np.random.default_rng(0)
    d = rng.standard_normal((10, 3, 4000))
    try:
        s = mct.recognition_scores(d, d[:, 1] + 0.01 * rng.standard_normal((10, 4000)))
        print("ok", [int(np.argmin(x)) for x in s])
    except (mct.Error, MemoryError, SizeLimitError) as e:  # refused before or while allocating
        print("nomem", type(e).__name__, e)
    """
)


def _peak_kib() -> int:
    """VmPeak of the recognition script without a limit."""
    code = RECOGNIZE + "\nprint(open('/proc/self/status').read())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    line = next(x for x in out.stdout.splitlines() if x.startswith("VmPeak"))
    return int(line.split()[1])


@pytest.mark.skipif(shutil.which("prlimit") is None, reason="prlimit (util-linux) not installed")
def test_recognition_under_an_address_space_limit_never_hangs():
    peak = _peak_kib() * 1024
    outcomes = []
    # from well below the peak (the first OpenBLAS buffer cannot be had) to above it, densest
    # where the loop's second buffer is at stake (the old hangs were at 0.97 to 0.99 of it)
    for fraction in (0.6, 0.8, 0.9, 0.94, 0.96, 0.97, 0.98, 0.99, 1.0, 1.1):
        limit = int(peak * fraction)
        try:
            r = subprocess.run(["prlimit", f"--as={limit}", sys.executable, "-c", RECOGNIZE],
                               capture_output=True, text=True, timeout=120)  # fmt: skip
        except subprocess.TimeoutExpired:
            pytest.fail(f"hung under prlimit --as={limit} (peak {peak})")
        text = r.stdout + r.stderr
        assert r.returncode in (0, 1), f"--as={limit}: rc {r.returncode}: {text[-2000:]}"
        ok = r.returncode == 0 and (text.startswith("ok") or text.startswith("nomem"))
        clean = "MemoryError" in text or "out of memory" in text or "cannot allocate" in text
        assert ok or clean, f"--as={limit}: {text[-2000:]}"
        outcomes.append(text.split()[0] if text else "")
    assert outcomes[-1] == "ok", outcomes  # above the peak it runs
