"""Packaging: type checking (mypy over the package), the typing marker, the wheel's metadata, and a
wheel built from a clean copy of the source tree.

The installed package (``scripts/test.sh`` installs it with pip before pytest) is what a user gets
from the wheel, so its ``py.typed`` and its distribution metadata are the wheel's. Building a wheel
from a clean copy takes minutes on a small machine, so that test runs only when asked for:

    MCT_TEST_WHEEL=1 python -m pytest tests/python/test_packaging.py

(it copies the files git knows of to a temporary folder and runs ``pip wheel .`` there with build
isolation, as a user would, then lists the wheel).
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import mocaptensor as mct

ROOT = Path(__file__).resolve().parents[2]
PYPROJECT = ROOT / "pyproject.toml"

needs_source = pytest.mark.skipif(
    not (PYPROJECT.is_file() and (ROOT / "python" / "mocaptensor").is_dir()),
    reason="needs the source tree (pyproject.toml and python/mocaptensor two folders up)",
)


def _pyproject() -> dict:
    tomllib = pytest.importorskip("tomllib", reason="tomllib is Python 3.11's")
    with open(PYPROJECT, "rb") as fh:
        return tomllib.load(fh)


# -------------------------------------------------------------------------------------- mypy
@needs_source
@pytest.mark.skipif(
    importlib.util.find_spec("mypy") is None,
    reason="mypy is not installed (scripts/setup.sh --test installs it)",
)
def test_mypy_passes_on_the_package(tmp_path):
    # the configuration is pyproject.toml's [tool.mypy]: files, strictness, missing stubs
    p = subprocess.run(
        [sys.executable, "-m", "mypy", "--cache-dir", str(tmp_path / "cache")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        stdin=subprocess.DEVNULL,
        timeout=600,
        check=False,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    assert re.search(r"^Success: no issues found in \d+ source files$", p.stdout, re.MULTILINE)


@needs_source
def test_mypy_configuration_checks_annotations():
    cfg = _pyproject()["tool"]["mypy"]
    assert cfg["files"] == ["python/mocaptensor"]
    assert cfg["disallow_untyped_defs"] is True
    # only the tests' NumPy oracle is allowed untyped definitions
    relaxed = [o["module"] for o in cfg["overrides"] if o.get("disallow_untyped_defs") is False]
    assert relaxed == [["mocaptensor.testing.*"]]
    # no module's errors are silenced
    assert not any(o.get("ignore_errors") for o in cfg["overrides"])


# ---------------------------------------------------------------------------------- metadata
def test_the_installed_package_is_marked_typed():
    assert (Path(mct.__file__).parent / "py.typed").is_file()


def test_the_wheel_metadata():
    meta = importlib.metadata.metadata("mocaptensor")
    assert meta["Name"] == "mocaptensor" and meta["Version"] == mct.__version__
    classifiers = meta.get_all("Classifier") or []
    for c in ("Operating System :: POSIX :: Linux", "Programming Language :: C",
              "Topic :: Scientific/Engineering", "Typing :: Typed"):  # fmt: skip
        assert c in classifiers, classifiers
    # the Python versions named are those that requires-python allows
    lowest = tuple(map(int, re.fullmatch(r">=(\d+)\.(\d+)", meta["Requires-Python"]).groups()))
    versions = [tuple(map(int, c.rsplit(" ", 1)[1].split(".")))
                for c in classifiers if re.fullmatch(r"Programming Language :: Python :: 3\.\d+", c)]  # fmt: skip
    assert versions and min(versions) == lowest
    assert "HOSVD" in (meta["Keywords"] or "")
    assert meta["Author"] or meta["Author-email"]
    # the repository states no license: the metadata must not invent one
    if not any((ROOT / name).exists() for name in ("LICENSE", "LICENSE.txt", "COPYING")):
        assert not meta.get("License") and not meta.get("License-Expression")
        assert not any(c.startswith("License ::") for c in classifiers)


@needs_source
def test_no_shared_build_folder_in_the_source_tree():
    # A build-dir shared by every pip build (build/{wheel_tag}) keeps a CMakeCache that points at
    # the previous build's temporary cmake/ninja; a clean `pip wheel .` then failed after it.
    assert "build-dir" not in _pyproject()["tool"]["scikit-build"]


# ------------------------------------------------------------------------------------- wheel
def _clean_copy(dest: Path) -> None:
    """The files git knows of (tracked, and untracked but not ignored), as a clean checkout has."""
    names = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT, capture_output=True, check=True,
    ).stdout.decode().split("\0")  # fmt: skip
    for name in filter(None, names):
        src = ROOT / name
        if src.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            (dest / name).write_bytes(src.read_bytes())


@needs_source
@pytest.mark.skipif(
    os.environ.get("MCT_TEST_WHEEL") != "1",
    reason="builds the C library and the extension (minutes): set MCT_TEST_WHEEL=1",
)
def test_pip_wheel_from_a_clean_copy(tmp_path):
    src, out = tmp_path / "src", tmp_path / "wheels"
    _clean_copy(src)
    # a stale build folder like the one a developer's tree has must not matter
    (src / "build" / "cp311-cp311-linux_x86_64").mkdir(parents=True)
    (src / "build" / "cp311-cp311-linux_x86_64" / "CMakeCache.txt").write_text("stale\n")
    p = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", ".", "-w", str(out), "--no-deps"],
        cwd=src, capture_output=True, text=True, stdin=subprocess.DEVNULL, timeout=1800,
        check=False,
    )  # fmt: skip
    assert p.returncode == 0, p.stdout[-4000:] + p.stderr[-4000:]
    (wheel,) = out.glob("mocaptensor-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "mocaptensor/py.typed" in names and "mocaptensor/cli.py" in names
    assert any(re.fullmatch(r"mocaptensor/_core\..*\.so", n) for n in names), names
