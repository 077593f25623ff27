"""The inputs of the hostile-input census (benchmarks/hostile_census.py): the hostile corpus, the
real files and the CLI's folders.

The hostile corpus is every case of ``tests/python/test_hostile_readers.py`` (its tables,
imported, and the special files its tests build), the fuzzer's kept inputs
(``test_fuzz_readers.KEPT``) and a few more built here (CR and CRLF line ends, a 3,000-bone ASF
chain, 3,000 sibling BVH joints, a huge channel count, a BVH with position channels only); each
with its expected outcome.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

_ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(_ROOT / "tests" / "python"))  # the hostile tables and the fuzzer

import _helpers  # noqa: E402
import test_fuzz_readers as fuzz  # noqa: E402
import test_hostile_readers as hostile  # noqa: E402

from mocaptensor.mocap import text as mtext  # noqa: E402

ACCEPTED = "accepted"
KINDS = ("bvh", "asf", "amc")


@dataclass(frozen=True)
class Job:
    """One input: a file to read, or bytes the child writes to a file of its own first."""

    category: str
    name: str
    kind: str  # "bvh", "asf" or "amc"
    path: str = ""
    data: bytes | None = None
    skeleton: str | None = None  # the ASF of an AMC
    max_bytes: int | None = None
    expect: str | None = None  # "accepted", "OSError", the error's ending, or None: any


def _param_values(test: Callable[..., Any]) -> list[Any]:
    """The values of a test's one-argument ``pytest.mark.parametrize``."""
    marks = getattr(test, "pytestmark", [])
    return [mark.args[1] for mark in marks if mark.name == "parametrize"][0]


def _deep_asf(depth: int) -> str:
    head = _helpers.SMALL_ASF[: _helpers.SMALL_ASF.index(":bonedata")] + ":bonedata\n"
    bones = [f"  begin\n     name b{i}\n     direction 0 1 0\n     length 1\n"
             f"     axis 0 0 0 XYZ\n    dof rx\n  end\n" for i in range(1, depth + 1)]  # fmt: skip
    links = "".join(f"    b{i} b{i + 1}\n" for i in range(1, depth))
    return head + "".join(bones) + f":hierarchy\n  begin\n    root b1\n{links}  end\n"


def _deep_bvh(depth: int) -> str:  # as test_bvh_deep_hierarchy_has_no_recursion_limit builds it
    head = ["HIERARCHY", "ROOT j0", "{", "OFFSET 0 0 0", "CHANNELS 1 Xrotation"]
    for i in range(1, depth + 1):
        head += [f"JOINT j{i}", "{", "OFFSET 0 1 0"]
    head += ["End Site", "{", "OFFSET 0 2 0", "}"] + ["}"] * (depth + 1)
    return "\n".join(head + ["MOTION", "Frames: 1", "Frame Time: 0.1", "7"]) + "\n"


def _wide_bvh(width: int) -> str:
    head = ["HIERARCHY", "ROOT r", "{", "OFFSET 0 0 0", "CHANNELS 3 Xposition Yposition Zrotation"]
    head += [f"JOINT k{i}\n{{\nOFFSET 1 0 0\nCHANNELS 1 Zrotation\n}}" for i in range(width)]
    frame = " ".join(["1"] * (3 + width))
    return "\n".join(head + ["}", "MOTION", "Frames: 2", "Frame Time: 0.1", frame, frame]) + "\n"


def positions_only_bvh() -> str:
    """A good BVH file whose joints have position channels only (no angle features)."""
    bvh = hostile.edit(_helpers.SMALL_BVH, "Zrotation", "Zposition")
    return hostile.edit(bvh, "CHANNELS 1 Xrotation", "CHANNELS 1 Xposition")


def hostile_jobs(folder: Path) -> list[Job]:
    """The hostile corpus, its files written into `folder`."""
    cat = "hostile corpus"
    bvh, asf, amc = _helpers.SMALL_BVH, _helpers.SMALL_ASF, _helpers.SMALL_AMC
    skeleton = hostile.write(folder, "small.asf", asf)
    jobs: list[Job] = []

    def add(name: str, kind: str, text: str | bytes, expect: str | None, **kw: Any) -> None:
        path = hostile.write(folder, f"{name}.{kind}", text)
        sk = str(skeleton) if kind == "amc" else None
        jobs.append(Job(cat, name, kind, str(path), skeleton=sk, expect=expect, **kw))

    for kind, table in (("bvh", hostile.BVH_ERRORS), ("asf", hostile.ASF_ERRORS),
                        ("amc", hostile.AMC_ERRORS)):  # fmt: skip
        for name, text, _needle, message in table:
            add(f"{kind}-{name}", kind, text, f": {message}")
    for k, (kind, old, new, expected) in enumerate(fuzz.KEPT):
        add(f"kept-{k}", kind, {"asf": asf, "bvh": bvh}[kind].replace(old, new), f":{expected}")
    for kind, text in (("bvh", bvh), ("asf", asf), ("amc", amc)):
        add(f"small-{kind}", kind, text, ACCEPTED)
        add(f"small-{kind}-crlf", kind, text.replace("\n", "\r\n"), ACCEPTED)
        add(f"small-{kind}-cr", kind, text.replace("\n", "\r"), ACCEPTED)
    for k, site in enumerate(_param_values(hostile.test_bvh_end_site_variants_are_accepted)):
        add(f"end-site-{k}", "bvh", hostile.edit(bvh, "End Site", site), ACCEPTED)
    for k, (value, _) in enumerate(_param_values(hostile.test_bvh_number_forms_accepted)):
        add(f"number-form-{k}", "bvh", hostile.edit(bvh, "1 2 3 4", f"1 2 {value} 4"), ACCEPTED)
    add("deep-10000", "bvh", _deep_bvh(10_000), ACCEPTED)
    add("deep-asf-3000", "asf", _deep_asf(3_000), ACCEPTED)
    add("wide-3000", "bvh", _wide_bvh(3_000), ACCEPTED)
    cap = mtext.DEFAULT_MAX_LINE_CHARS
    longer = f": line is longer than {cap} characters"
    add("line-at-cap", "bvh", hostile.edit(bvh, "MOTION\n", "MOTION\n" + " " * cap + "\n"), ACCEPTED)
    add("line-past-cap", "bvh", hostile.edit(bvh, "MOTION\n", "MOTION\n" + " " * (cap + 1) + "\n"),
        longer)  # fmt: skip
    add("one-line", "bvh", "HIERARCHY " + "1 " * (cap // 2), longer)
    add("fifty-mb-line", "bvh", b"HIERARCHY\nROOT a\n{ OFFSET" + b" 1" * 25_000_000, longer)
    add("empty", "bvh", "", ": no MOTION section")
    add("binary", "bvh", bytes(range(256)), None)
    add("bom-latin", "bvh", "\ufeff" + bvh.replace("Leg", "Bein\u00e9"), ACCEPTED)
    add("frames-from-41", "amc", amc.replace("\n1\n", "\n41\n").replace("\n2\n", "\n42\n"),
        ACCEPTED)  # fmt: skip
    add("channels-huge", "bvh", hostile.edit(bvh, "CHANNELS 1 X", "CHANNELS 100000000 X"), None)
    add("positions-only", "bvh", positions_only_bvh(), None)
    add("size-cap", "bvh", bvh, f": file is {len(bvh)} bytes, larger than the cap of 100 bytes "
        "(MOCAPTENSOR_MAX_FILE_BYTES)", max_bytes=100)  # fmt: skip
    fifo = folder / "pipe.bvh"
    os.mkfifo(fifo)
    specials = [("dev-zero", "bvh", "/dev/zero", "(a character device)"),
                ("dev-zero-amc", "amc", "/dev/zero", "(a character device)"),
                ("folder", "bvh", str(folder), "(a directory)"),
                ("fifo", "bvh", str(fifo), "(a FIFO)"), ("fifo-asf", "asf", str(fifo), "(a FIFO)")]
    for name, kind, path, what in specials:  # fmt: skip
        sk = str(skeleton) if kind == "amc" else None
        jobs.append(Job(cat, name, kind, path, skeleton=sk, expect=f": not a regular file {what}"))
    jobs.append(Job(cat, "missing", "bvh", str(folder / "missing.bvh"), expect="OSError"))
    return jobs


def _skeleton_of(amc: Path) -> Path | None:
    """The ASF of the AMC's folder whose name the AMC's starts with (the longest), or the only
    ASF there."""
    asfs = sorted(p for p in amc.parent.iterdir() if p.suffix.lower() == ".asf")
    match = [p for p in asfs if amc.stem.startswith(p.stem)]
    if match:
        return max(match, key=lambda p: len(p.stem))
    return asfs[0] if len(asfs) == 1 else None


def real_jobs(root: Path) -> tuple[list[Job], list[str]]:
    """Every BVH, ASF and AMC file under `root`, and the AMC files without a skeleton."""
    jobs, orphans = [], []
    for path in sorted(p for p in root.rglob("*") if p.is_file()):
        kind = path.suffix.lower()[1:]
        if kind not in KINDS:
            continue
        skeleton = _skeleton_of(path) if kind == "amc" else None
        if kind == "amc" and skeleton is None:
            orphans.append(str(path))
            continue
        name = str(path.relative_to(root))
        sk = None if skeleton is None else str(skeleton)
        jobs.append(Job("real files", name, kind, str(path), skeleton=sk))
    return jobs, orphans


# ---------------------------------------------------------------------------------- CLI folders
CLI_BAD = ["frames-huge", "offset-nan", "value-count", "no-motion"]  # BVH_ERRORS cases
CLI_PATTERN = "{subject}_{action}_{take}.bvh"


def cli_folders(folder: Path) -> tuple[Path, Path, Path, list[Path]]:
    """A folder of good takes; the same with bad takes added; the same with one take that reads
    but has no angle features; the bad takes of the second and the third."""
    from mocaptensor.mocap import write_corpus

    good, mixed, unfit = folder / "good", folder / "mixed", folder / "unfit"
    for path in write_corpus(folder / "written", n_people=3, emotions=("normal", "sad"), seed=5):
        for target in (good, mixed, unfit):
            target.mkdir(exist_ok=True)
            (target / f"{path.stem}_1.bvh").write_bytes(path.read_bytes())
    no_angles = hostile.write(unfit, "person01_sad_bad-positions-only.bvh", positions_only_bvh())
    cases = {name: text for name, text, _, _ in hostile.BVH_ERRORS}
    bad = [hostile.write(mixed, f"person0{k % 3 + 1}_sad_bad-{name}.bvh", cases[name])
           for k, name in enumerate(CLI_BAD)]  # fmt: skip
    bad.append(hostile.write(mixed, "person02_normal_bad-deep.bvh", _deep_bvh(50)))
    bad.append(hostile.write(mixed, "person03_normal_bad-binary.bvh", bytes(range(256))))
    bad.append(hostile.write(mixed, no_angles.name, positions_only_bvh()))
    return good, mixed, unfit, sorted(bad) + [no_angles]
