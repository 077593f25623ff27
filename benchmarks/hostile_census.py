"""Hostile-input census: every hostile, real and fuzzed input of the readers, counted by outcome.

    OPENBLAS_NUM_THREADS=1 python benchmarks/hostile_census.py [--fuzz-seconds 60] [--limit 10]
        [--no-real] [--no-cli] [--keep DIR]

Inputs, by category (built by ``benchmarks/hostile_inputs.py``):

- ``hostile corpus``: every case of ``tests/python/test_hostile_readers.py`` (its tables, imported,
  and the special files its tests build: ``/dev/zero``, a FIFO, a folder, a missing file, a 50 MB
  line, a 10,000-level hierarchy, ``Frames: 100000000``, the size cap ...), the fuzzer's kept
  inputs (``test_fuzz_readers.KEPT``) and a few more; each with its expected outcome.
- ``real files``: every ``.bvh``, ``.asf`` and ``.amc`` under ``$MOCAPTENSOR_DATA`` (default
  ``../shared/data``), read in place (an AMC with the ASF of its folder whose name its own starts
  with).
- ``fuzz bvh/asf/amc``: the input sequence of ``tests/python/test_fuzz_readers.py`` (its seeds, its
  ``mutate`` and its ``random.Random(1234)``) for ``--fuzz-seconds`` per reader.
- ``CLI``: ``mocaptensor evaluate`` on a folder of good and hostile BVH files, with and without
  ``--skip-bad``, and ``mocaptensor recognize`` of each hostile file.

Every input that parses goes on to :func:`mocaptensor.features.features` (the paper's Euler
angles, and joint positions without heading removal; an ASF as its rest pose, one frame of
zeros). An input is

- ``accepted``: parsed, finite geometry and frames, finite features;
- ``clean``: a reader's ``ValueError`` that starts ``"<file>:<line>: "``, or ``"<file>: "`` for a
  whole-file problem (not a regular file, over the size cap); the ``OSError`` of a file that
  cannot be opened, naming it (the readers' documented contract); or a ``ValueError`` of the
  features of a motion the reader accepted (it names what is wrong with the motion, not a place
  in the file; these are counted apart in the notes, and the CLI runs check that the file is
  named where a user sees the error);
- ``unclean``: any other exception, a ``ValueError`` not naming the file (or a content error
  without its line), or an accepted result with non-finite values;
- ``crash``: the process running it died by a signal or exited;
- ``hang``: no answer within ``--limit`` seconds (the process is then killed).

Inputs run in batches in a forked child process, results streamed back one by one, so the input
in flight when a child dies or stops answering is known; it is then re-run alone in a fresh child
(its outcome there is the one counted) and the batch goes on in another. CLI runs are subprocesses.
A CLI run is ``accepted`` when it behaves as specified (no traceback; one line naming the bad file
and exit 1, or with ``--skip-bad`` exit 0 and every bad file listed), ``unclean`` otherwise.

Prints one table (tried, accepted, clean, unclean, crash, hang, unexpected outcomes of the hostile
corpus, the slowest input, executions per second of the fuzz), the first failures and the
machine. Exit status 1 if any input is unclean, crashed, hung or had an unexpected outcome.
"""

from __future__ import annotations

import argparse
import collections
import multiprocessing
import multiprocessing.connection
import os
import random
import re
import resource
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hostile_inputs import ACCEPTED, CLI_PATTERN, Job, cli_folders, fuzz, hostile_jobs, real_jobs

from mocaptensor.corpus import data_root
from mocaptensor.features import FeatureSpec, features
from mocaptensor.mocap.asfamc import read_amc, read_asf
from mocaptensor.mocap.bvh import read_bvh
from mocaptensor.mocap.motion import Motion, Skeleton

CLEAN, UNCLEAN, CRASH, HANG = "clean", "unclean", "crash", "hang"
OUTCOMES = (ACCEPTED, CLEAN, UNCLEAN, CRASH, HANG)
__all__ = ["OUTCOMES", "READERS", "Job", "Result", "Runner", "Tally", "census", "main", "table"]

#: The readers the child calls, by kind (the test of this tool replaces one with a faulty reader).
READERS: dict[str, Callable[..., Any]] = {"bvh": read_bvh, "asf": read_asf, "amc": read_amc}
#: The features computed of every parsed input: the paper's, and joint positions without the
#: heading (which needs three rotation channels at the heading joint, often missing in small files).
FEATURE_SPECS = (FeatureSpec(), FeatureSpec(representation="positions", heading=None))
_WHOLE_FILE = ("not a regular file (", "file is ")  # the errors that have no line
_FEATURES = "features"  # how the detail of a feature error starts


@dataclass(frozen=True)
class Result:
    outcome: str
    detail: str
    seconds: float


# ------------------------------------------------------------------------ in the child process
def _error_outcome(message: str, path: str) -> tuple[str, str]:
    """A reader's ValueError: clean if it starts with the file and line (or the file, for a
    problem of the whole file)."""
    if re.match(re.escape(path) + r":[1-9][0-9]*: \S", message):
        return CLEAN, message
    if message.startswith(f"{path}: ") and message[len(path) + 2 :].startswith(_WHOLE_FILE):
        return CLEAN, message
    return UNCLEAN, f"ValueError not naming the file and line: {message}"


def _rest_pose(skeleton: Skeleton, path: str) -> Motion:
    """One frame of zeros: the motion whose features show an ASF's geometry."""
    return Motion(skeleton.channel_names, np.zeros((1, skeleton.n_channels)), 120.0, skeleton, path)


def _judge(job: Job, path: str, skeletons: dict[str, Skeleton]) -> tuple[str, str]:
    kwargs = {} if job.max_bytes is None else {"max_bytes": job.max_bytes}
    try:
        if job.kind == "amc":
            assert job.skeleton is not None, "an AMC job needs its skeleton"
            if job.skeleton not in skeletons:
                skeletons[job.skeleton] = read_asf(job.skeleton)
            result = READERS["amc"](path, skeletons[job.skeleton], **kwargs)
        else:
            result = READERS[job.kind](path, **kwargs)
    except ValueError as e:
        return _error_outcome(str(e), path)
    except OSError as e:
        if e.filename == path:
            return CLEAN, f"OSError ({type(e).__name__}): {e}"
        return UNCLEAN, f"{type(e).__name__} not naming the file: {e}"
    except BaseException as e:  # noqa: BLE001 - anything else is what the census counts
        return UNCLEAN, f"{type(e).__name__}: {e}"
    problem = fuzz._check_result(result)
    if problem:
        return UNCLEAN, problem
    refused = ""  # the first feature ValueError; every spec runs, to see all of the geometry
    try:
        motion = result if isinstance(result, Motion) else _rest_pose(result, path)
        for spec in FEATURE_SPECS:
            try:
                vector = features(motion, spec)
            except ValueError as e:  # about the motion, not a place in the file
                refused = refused or f"{_FEATURES} ({spec.representation}): {e}"
                continue
            if not np.all(np.isfinite(vector)):
                return UNCLEAN, f"non-finite features ({spec.representation})"
    except BaseException as e:  # noqa: BLE001
        return UNCLEAN, f"features: {type(e).__name__}: {e}"
    return (CLEAN, refused) if refused else (ACCEPTED, "")


def run_input(job: Job, folder: Path, skeletons: dict[str, Skeleton]) -> Result:
    """Read, check and featurize one input (in the child); its outcome."""
    t0 = time.perf_counter()
    path = job.path
    if job.data is not None:
        path = str(folder / f"input.{job.kind}")
        Path(path).write_bytes(job.data)
    outcome, detail = _judge(job, path, skeletons)
    return Result(outcome, detail[:300], time.perf_counter() - t0)


def _address_space() -> int:
    """Bytes of address space this process has mapped (0 where /proc is not there)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            return next(int(ln.split()[1]) * 1024 for ln in fh if ln.startswith("VmSize:"))
    except (OSError, StopIteration, ValueError):
        return 0


def _child_main(conn: multiprocessing.connection.Connection, workdir: str, memory: int) -> None:
    if memory > 0:  # runaway allocation becomes a MemoryError, not the machine's OOM killer
        limit = _address_space() + memory  # `memory` more than the fork inherited
        resource.setrlimit(resource.RLIMIT_AS, (limit, resource.getrlimit(resource.RLIMIT_AS)[1]))
    folder = Path(workdir) / f"child-{os.getpid()}"
    folder.mkdir()
    skeletons: dict[str, Skeleton] = {}
    while True:
        try:
            batch = conn.recv()
        except EOFError:
            return
        if batch is None:
            return
        for job in batch:
            conn.send(run_input(job, folder, skeletons))


# ---------------------------------------------------------------------- in the parent process
def _how(code: int | None) -> str:
    """How a process ended, from its exit code (negative: the signal)."""
    if code is not None and code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exited with status {code}"


class Runner:
    """Runs jobs in forked children with a watchdog of `limit` seconds an input."""

    def __init__(self, workdir: Path, limit: float, memory: int) -> None:
        self.workdir, self.limit, self.memory = workdir, limit, memory
        self.ctx = multiprocessing.get_context("fork")
        self.proc: Any = None
        self.conn: multiprocessing.connection.Connection | None = None
        self.solo_differs = 0  # inputs that killed a batch child and then behaved alone

    def _start(self) -> multiprocessing.connection.Connection:
        ours, theirs = self.ctx.Pipe()
        self.proc = self.ctx.Process(
            target=_child_main, args=(theirs, str(self.workdir), self.memory), daemon=True
        )
        self.proc.start()
        theirs.close()
        self.conn = ours
        return ours

    def _kill(self) -> str:
        """Stop the child; how it ended (for a child that died by itself)."""
        assert self.proc is not None and self.conn is not None
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join()
        code = self.proc.exitcode
        self.conn.close()
        self.proc, self.conn = None, None
        return _how(code)

    def close(self) -> None:
        if self.proc is not None:
            assert self.conn is not None
            try:
                self.conn.send(None)
            except OSError:
                pass
            self.proc.join(5)
            self._kill()

    def _stream(self, jobs: Sequence[Job]) -> tuple[list[Result], str | None]:
        """Results of the jobs in order, up to the first that crashed or hung (and what it did)."""
        conn = self.conn or self._start()
        try:
            conn.send(list(jobs))
        except OSError:
            return [], CRASH
        results: list[Result] = []
        for _ in jobs:
            if not conn.poll(self.limit):
                return results, HANG
            try:
                results.append(conn.recv())
            except (EOFError, OSError):
                return results, CRASH
        return results, None

    def run(self, jobs: Sequence[Job]) -> list[Result]:
        """The result of every job; one that kills its child or hangs is re-run alone."""
        out: list[Result] = []
        while len(out) < len(jobs):
            results, failure = self._stream(jobs[len(out) :])
            out += results
            if failure is None:
                continue
            t0 = time.perf_counter()
            how = self._kill()
            solo, solo_failure = self._stream(jobs[len(out) : len(out) + 1])
            if solo_failure is None:  # behaved alone: counted as it behaved
                self.solo_differs += 1
                out.append(solo[0])
                continue
            how = self._kill()
            seconds = time.perf_counter() - t0
            if solo_failure == HANG:
                out.append(Result(HANG, f"no answer in {self.limit:g} s", seconds))
            else:
                out.append(Result(CRASH, how, seconds))
        return out


@dataclass
class Tally:
    """Counts of one category, its slowest input, its first failures."""

    counts: collections.Counter = field(default_factory=collections.Counter)
    unexpected: int = 0
    slowest: float = 0.0
    seconds: float = 0.0
    failures: list[str] = field(default_factory=list)
    feature_errors: collections.Counter = field(default_factory=collections.Counter)

    @property
    def tried(self) -> int:
        return sum(self.counts.values())

    @property
    def bad(self) -> int:
        return self.counts[UNCLEAN] + self.counts[CRASH] + self.counts[HANG] + self.unexpected

    def add(self, job: Job, result: Result, keep: Path | None = None) -> None:
        self.counts[result.outcome] += 1
        if result.outcome == CLEAN and result.detail.startswith(_FEATURES):
            self.feature_errors[result.detail.split(": ", 1)[1]] += 1
        self.slowest = max(self.slowest, result.seconds)
        wrong = result.outcome in (UNCLEAN, CRASH, HANG)
        if not wrong and not _as_expected(job, result):
            self.unexpected += 1
            wrong = True
        if wrong:
            what = f"{job.name}: {result.outcome}: {result.detail}"
            what += "" if job.expect is None else f" (expected {job.expect!r})"
            if keep is not None and job.data is not None:
                keep.mkdir(parents=True, exist_ok=True)
                kept = keep / f"{job.category.replace(' ', '-')}-{len(self.failures)}.{job.kind}"
                kept.write_bytes(job.data)
                what += f" [kept in {kept}]"
            self.failures.append(what)


def _as_expected(job: Job, result: Result) -> bool:
    if job.expect is None:
        return True
    if job.expect == ACCEPTED:  # by the reader: its features may still raise a ValueError
        return result.outcome == ACCEPTED or (
            result.outcome == CLEAN and result.detail.startswith(_FEATURES)
        )
    if job.expect == "OSError":
        return result.outcome == CLEAN and result.detail.startswith("OSError")
    return result.outcome == CLEAN and result.detail.endswith(job.expect)


def run_category(runner: Runner, jobs: Sequence[Job], keep: Path | None = None) -> Tally:
    """Run `jobs` and count their outcomes."""
    tally = Tally()
    t0 = time.perf_counter()
    for job, result in zip(jobs, runner.run(jobs)):
        tally.add(job, result, keep)
    tally.seconds = time.perf_counter() - t0
    return tally


def fuzz_category(runner: Runner, kind: str, seconds: float, seeds: dict[str, list[bytes]],
                  skeleton: Path, keep: Path | None, batch: int = 32) -> Tally:  # fmt: skip
    """The fuzzer's inputs for `kind`, in its order (``random.Random(1234)``), for `seconds`."""
    rng = random.Random(1234)  # the seed of test_fuzz_readers.test_fuzz_reader
    tally = Tally()
    t0 = time.perf_counter()
    end = time.monotonic() + seconds
    n = 0
    while time.monotonic() < end:
        jobs = [Job(f"fuzz {kind}", f"fuzz {kind} #{n + k}", kind,
                    data=fuzz.mutate(rng, rng.choice(seeds[kind])), skeleton=str(skeleton))
                for k in range(batch)]  # fmt: skip
        n += batch
        for job, result in zip(jobs, runner.run(jobs)):
            tally.add(job, result, keep)
    tally.seconds = time.perf_counter() - t0
    return tally


# ---------------------------------------------------------------------------------------- CLI
def _cli_verdict(proc: subprocess.CompletedProcess, bad: list[Path], shown: Path) -> str:
    """'' if the run behaved as specified, else what was wrong: with --skip-bad (`bad` the files
    to skip) exit 0 and each listed once, else exit 1 and one line naming `shown`."""
    if "Traceback" in proc.stdout + proc.stderr:
        return "a traceback"
    if bad:
        if proc.returncode != 0:
            return f"exit {proc.returncode} with --skip-bad: {proc.stderr.strip()[-200:]}"
        listed = [ln for ln in proc.stdout.splitlines() if ln.startswith("skipped ")]
        for p in bad:
            if sum(ln.startswith(f"skipped {p}: ") for ln in listed) != 1:
                return f"{p} is not listed once as skipped, with its reason"
        if len(listed) != len(bad):
            return f"{len(listed)} files listed as skipped, {len(bad)} are bad"
        if f"--skip-bad: {len(bad)} bad files left out" not in proc.stdout:
            return "no '--skip-bad: N bad files left out' line"
        return ""
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    if proc.returncode != 1:
        return f"exit {proc.returncode}, expected 1"
    if len(lines) != 1 or not lines[0].startswith(f"mocaptensor: {shown}"):
        return f"stderr {lines[:3]} is not one line naming {shown}"
    return ""


def cli_category(folder: Path, timeout: float) -> Tally:
    """`evaluate` with and without --skip-bad on good and bad takes; `recognize` of each bad."""
    tally = Tally()
    t0 = time.perf_counter()
    good, mixed, unfit, bad = cli_folders(folder)
    in_mixed = [p for p in bad if p.parent == mixed]
    common = ["--pattern", CLI_PATTERN, "--quiet"]
    runs = [(f"evaluate {mixed.name}", ["evaluate", str(mixed), *common], [], bad[0]),
            (f"evaluate {mixed.name} --skip-bad", ["evaluate", str(mixed), *common, "--skip-bad"],
             in_mixed, bad[0]),
            (f"evaluate {unfit.name}", ["evaluate", str(unfit), *common], [], bad[-1])]
    runs += [(f"recognize {p.name}", ["recognize", str(p), "--corpus", str(good), *common], [], p)
             for p in in_mixed]  # fmt: skip
    for k, (name, argv, skipped, shown) in enumerate(runs):
        if argv[0] == "evaluate":
            argv += ["--out", str(folder / f"out{k}")]
        job = Job("CLI", name, "bvh")
        start = time.perf_counter()
        try:
            proc = subprocess.run([sys.executable, "-m", "mocaptensor", *argv], capture_output=True,
                                  text=True, timeout=timeout, stdin=subprocess.DEVNULL)  # fmt: skip
        except subprocess.TimeoutExpired:
            tally.add(job, Result(HANG, f"no answer in {timeout:g} s", timeout))
            continue
        seconds = time.perf_counter() - start
        if proc.returncode < 0:
            tally.add(job, Result(CRASH, _how(proc.returncode), seconds))
            continue
        wrong = _cli_verdict(proc, skipped, shown)
        tally.add(job, Result(UNCLEAN if wrong else ACCEPTED, wrong, seconds))
    tally.seconds = time.perf_counter() - t0
    return tally


# -------------------------------------------------------------------------------------- main
def census(args: argparse.Namespace, workdir: Path) -> tuple[dict[str, Tally], list[str]]:
    """Run every category asked for: ({category: Tally}, notes)."""
    runner = Runner(workdir, args.limit, args.memory_mb * 2**20)
    tallies: dict[str, Tally] = {}
    notes: list[str] = []
    keep = Path(args.keep) if args.keep else None
    try:
        hostile_dir = workdir / "hostile"
        hostile_dir.mkdir()
        tallies["hostile corpus"] = run_category(runner, hostile_jobs(hostile_dir))
        root = data_root()
        if args.no_real:
            notes.append("real files: not run (--no-real)")
        elif root is None or not root.is_dir():
            notes.append(f"real files: skipped, no data folder ({root or 'MOCAPTENSOR_DATA unset'})")
        else:
            jobs, orphans = real_jobs(root)
            tallies["real files"] = run_category(runner, jobs)
            notes.append(f"real files: {root}" + (f"; {len(orphans)} AMC files without an ASF "
                                                  "left out" if orphans else ""))  # fmt: skip
        fuzz_dir = workdir / "fuzz"
        fuzz_dir.mkdir()
        seeds, skeleton = fuzz._seeds(fuzz_dir)
        for kind in ("bvh", "asf", "amc"):
            tallies[f"fuzz {kind}"] = fuzz_category(runner, kind, args.fuzz_seconds, seeds,
                                                    skeleton, keep)  # fmt: skip
        notes.append("fuzz seeds: " + ", ".join(f"{k} {len(v)}" for k, v in seeds.items()))
    finally:
        runner.close()
    if runner.solo_differs:
        notes.append(f"{runner.solo_differs} input(s) killed a batch child but behaved alone")
    if args.no_cli:
        notes.append("CLI: not run (--no-cli)")
    else:
        cli_dir = workdir / "cli"
        cli_dir.mkdir()
        tallies["CLI"] = cli_category(cli_dir, args.cli_timeout)
    return tallies, notes


def table(tallies: dict[str, Tally]) -> str:
    """The census as a fixed-width table with a total row."""
    head = (f"{'category':<15} {'tried':>7} {'accepted':>8} {'clean':>7} {'unclean':>7} "
            f"{'crash':>5} {'hang':>4} {'unexpected':>10} {'max s':>6} {'exec/s':>7}")  # fmt: skip
    rows = [head, "-" * len(head)]
    total = Tally()
    for name, t in tallies.items():
        rate = f"{t.tried / t.seconds:7.1f}" if name.startswith("fuzz") and t.seconds else " " * 7
        rows.append(f"{name:<15} {t.tried:>7} {t.counts[ACCEPTED]:>8} {t.counts[CLEAN]:>7} "
                    f"{t.counts[UNCLEAN]:>7} {t.counts[CRASH]:>5} {t.counts[HANG]:>4} "
                    f"{t.unexpected:>10} {t.slowest:>6.2f} {rate}")  # fmt: skip
        total.counts.update(t.counts)
        total.unexpected += t.unexpected
        total.slowest = max(total.slowest, t.slowest)
    rows.append("-" * len(head))
    rows.append(f"{'total':<15} {total.tried:>7} {total.counts[ACCEPTED]:>8} "
                f"{total.counts[CLEAN]:>7} {total.counts[UNCLEAN]:>7} {total.counts[CRASH]:>5} "
                f"{total.counts[HANG]:>4} {total.unexpected:>10} {total.slowest:>6.2f}")  # fmt: skip
    return "\n".join(rows)


def exit_status(tallies: dict[str, Tally]) -> int:
    """1 if any input was unclean, crashed, hung or had an unexpected outcome, else 0."""
    return int(any(t.bad for t in tallies.values()))


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--fuzz-seconds", type=float, default=60.0, help="per reader (default 60)")
    p.add_argument("--limit", type=float, default=10.0, help="seconds an input (default 10)")
    p.add_argument("--memory-mb", type=int, default=4096,
                   help="address space a child may map past what it inherits, MiB (0: no limit; "
                   "default 4096)")
    p.add_argument("--cli-timeout", type=float, default=300.0, help="seconds a CLI run")
    p.add_argument("--no-real", action="store_true", help="leave out the real files")
    p.add_argument("--no-cli", action="store_true", help="leave out the CLI runs")
    p.add_argument("--keep", metavar="DIR", help="write failing fuzz inputs into DIR")
    return p.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    import mocaptensor
    from mocaptensor.scaling import machine

    with tempfile.TemporaryDirectory(prefix="hostile-census-") as tmp:
        tallies, notes = census(args, Path(tmp))
    print(f"hostile-input census: fuzz {args.fuzz_seconds:g} s per reader, limit "
          f"{args.limit:g} s an input, mocaptensor {mocaptensor.__version__} from "
          f"{Path(mocaptensor.__file__).parent}")  # fmt: skip
    print(table(tallies))
    for note in notes:
        print(note)
    for name, t in tallies.items():
        if t.feature_errors:
            common = "; ".join(f"{n}x {m}" for m, n in t.feature_errors.most_common(3))
            print(f"{name}: {sum(t.feature_errors.values())} of the clean errors are the features' "
                  f"of a motion the reader accepted: {common}")  # fmt: skip
    for name, t in tallies.items():
        for what in t.failures[:5]:
            print(f"{name}: {what}")
        if len(t.failures) > 5:
            print(f"{name}: ... and {len(t.failures) - 5} more")
    print(f"machine: {machine()}")
    return exit_status(tallies)


if __name__ == "__main__":
    sys.exit(main())
