"""The documentation: the Sphinx build passes with warnings as errors, the C API page documents
every function of lib/mocaptensor.h, the CLI page every verb, the results show their confusion
matrices and the benchmarks their growth plot, whose numbers are those of the benchmarks' table.
Also the error paths of the docs' own extensions (docs/_ext/) and of benchmarks/plot_growth.py.
"""

from __future__ import annotations

import csv
import importlib.util
import os
import pathlib
import re
import subprocess
import sys

import pytest

_ROOT = pathlib.Path(__file__).resolve().parents[2]
_DOCS = _ROOT / "docs"
_HEADER = _ROOT / "lib" / "mocaptensor.h"


def _load(path: pathlib.Path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _missing_sphinx() -> str | None:
    missing = [
        m for m in ("sphinx", "numpydoc", "myst_parser") if importlib.util.find_spec(m) is None
    ]
    if missing:
        return f"the docs need {', '.join(missing)} (scripts/setup.sh --test installs them)"
    return None


@pytest.fixture(scope="module")
def html(tmp_path_factory):
    """The built HTML folder: `sphinx-build -W -b html docs OUT` with the imported mocaptensor."""
    reason = _missing_sphinx()
    if reason:
        pytest.skip(reason)
    import mocaptensor

    if mocaptensor._core is None:
        pytest.skip("the API pages import mocaptensor._core, which is not built (pip install .)")
    out = tmp_path_factory.mktemp("docs")
    env = dict(os.environ)
    # the mocaptensor this test imports (installed, or python/ by conftest), for autodoc
    package_parent = str(pathlib.Path(mocaptensor.__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [package_parent, env.get("PYTHONPATH")]))
    cmd = [sys.executable, "-m", "sphinx", "-W", "-q", "-b", "html", "-d", str(out / ".doctrees")]
    proc = subprocess.run(
        [*cmd, str(_DOCS), str(out / "html")],
        check=False,
        cwd=_ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, f"sphinx-build -W failed:\n{proc.stdout}\n{proc.stderr}"
    return out / "html"


def _header_functions() -> list:
    """Every function the header declares (the names before '(' of its prototypes)."""
    text = re.sub(r"/\*.*?\*/", "", _HEADER.read_text(), flags=re.DOTALL)
    names = re.findall(
        r"^\s*(?:MCT_API\s+)?(?:const\s+)?\w+\s*\*?\s*(mct_\w+)\(", text, re.MULTILINE
    )
    return sorted(set(names))


def test_header_parse_finds_the_status_functions():
    status_functions = set(re.findall(r"\bmct_status (mct_\w+)\(", _HEADER.read_text()))
    assert len(status_functions) >= 25 and status_functions <= set(_header_functions())


def test_c_api_page_documents_every_public_function(html):
    page = (html / "c_api.html").read_text()
    missing = [name for name in _header_functions() if f'id="c.{name}"' not in page]
    assert not missing, f"c_api.html has no entry for {missing}"
    for name in ("mct_status", "mct_hosvd_options", "mct_status.MCT_ERR_RANK", "MCT_MAX_ORDER"):
        assert f'id="c.{name}"' in page


def test_cli_page_shows_the_help_of_every_verb(html):
    cli_help = _load(_DOCS / "_ext" / "cli_help.py")
    verbs = cli_help.verbs(cli_help.cli_parser())
    assert {"demo", "evaluate", "recognize", "synthesize", "info"} <= set(verbs)
    page = (html / "cli.html").read_text()
    for verb in verbs:
        assert f"mocaptensor {verb}" in page and f"usage: mocaptensor {verb}" in page
    assert "--markdown" in page


def test_api_pages_document_the_pipeline(html):
    for page, name in [
        ("mocap", "mocaptensor.mocap.bvh.read_bvh"),
        ("features", "mocaptensor.features.spec.FeatureSpec"),
        ("corpus", "mocaptensor.corpus.load_corpus"),
        ("tensor", "mocaptensor.tensor.hosvd"),
        ("recognition", "mocaptensor.recognition.estimator.MotionRecognizer"),
        ("synthesis", "mocaptensor.synthesis.MultilinearMotionModel"),
        ("render", "mocaptensor.render.plot_confusion"),
        ("options", "mocaptensor.errors.Error"),
    ]:
        assert f'id="{name}"' in (html / "api" / f"{page}.html").read_text(), (page, name)


def test_results_show_the_confusion_matrices_inline(html):
    images = re.findall(r"!\[[^\]]*\]\((results/[^)]+\.png)\)", (_DOCS / "results.md").read_text())
    assert len(images) >= 42 and all((_DOCS / src).is_file() for src in images)
    tags = re.findall(r'<img [^>]*src="([^"]+)"', (html / "results.html").read_text())
    assert len(tags) == len(images)
    assert all((html / src).is_file() for src in tags)
    bench = re.findall(r'<img [^>]*src="([^"]+)"', (html / "benchmarks.html").read_text())
    assert any("growth" in src and (html / src).is_file() for src in bench)


# -------------------------------------------------------------------- the growth plot's numbers


def _number(cell: str) -> float:
    cell = cell.replace("*", "").replace(" ", "").replace("(notinthefit)", "")
    if cell.endswith("ms"):
        return float(cell[:-2]) / 1000
    return float(cell.removesuffix("s"))


def test_growth_csv_is_the_benchmarks_table():
    text = (_DOCS / "benchmarks.md").read_text()
    table = text[text.index("Growth in K = M*N") :].split("\n\n")[1]
    rows = [line.strip("|").split("|") for line in table.splitlines()[2:]]
    plot_growth = _load(_ROOT / "benchmarks" / "plot_growth.py")
    data = plot_growth.read_growth(_DOCS / "benchmarks" / "growth.csv")
    with open(_DOCS / "benchmarks" / "growth.csv", newline="") as f:
        lines = [line for line in f if not line.startswith("#")]
    building_s = [float(row["building_s"]) for row in csv.DictReader(lines)]
    assert len(rows) == len(data["K"]) == len(building_s) == 8
    for k, row in enumerate(rows):
        k_cell, ms, pass_, updates, products, model, building = map(_number, row[1:])
        assert data["K"][k] == k_cell
        assert data["ms_per_query"][k] == ms and data["pass_ms"][k] == pass_
        assert data["updates_ms"][k] == updates and data["products_ms"][k] == products
        assert data["model_ms"][k] == model
        assert building_s[k] == building


def test_plot_growth_writes_the_png(tmp_path):
    pytest.importorskip("matplotlib")
    plot_growth = _load(_ROOT / "benchmarks" / "plot_growth.py")
    out = tmp_path / "growth.png"
    assert plot_growth.main(["--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_growth_errors_name_the_file_and_row(tmp_path):
    plot_growth = _load(_ROOT / "benchmarks" / "plot_growth.py")
    path = tmp_path / "g.csv"
    path.write_text("# only a comment\n")
    with pytest.raises(ValueError, match=re.escape(f"{path}: no rows")):
        plot_growth.read_growth(path)
    path.write_text("K,ms_per_query\n30,1.0\n")
    missing = "['pass_ms', 'updates_ms', 'products_ms', 'model_ms']"
    with pytest.raises(ValueError, match=re.escape(f"{path}: missing columns {missing}")):
        plot_growth.read_growth(path)
    path.write_text(
        "K,ms_per_query,pass_ms,updates_ms,products_ms,model_ms\n30,1,1,1,1,1\n60,x,1,1,1,1\n"
    )
    with pytest.raises(
        ValueError, match=re.escape(f"{path}: row 3: ms_per_query = 'x' is not a number")
    ):
        plot_growth.read_growth(path)


# --------------------------------------------------------------- the extensions' error paths


def _c_header():
    if _missing_sphinx():
        pytest.skip(_missing_sphinx())
    return _load(_DOCS / "_ext" / "c_header.py")


@pytest.mark.parametrize(
    "text, message",
    [
        ("int f(void)\n", "{path}:2: declaration without ';'"),
        ("/** a */\nint x;\n", "{path}:3: declaration of an unknown shape: 'int x;'"),
        ("\n/* never closed\n", "{path}:3: comment without its closing */"),
        ("typedef struct s {\n  int a; /* never closed\n", "{path}:3: comment without its closing */"),
        ("/* --------------- */\n/* Title */\nint f(void);\n", "{path}:4: a banner without its closing line"),
    ],
)  # fmt: skip
def test_c_header_rejects_what_it_does_not_know(tmp_path, text, message):
    c_header = _c_header()
    path = tmp_path / "h.h"
    path.write_text("/* h.h - the file's introduction */\n" + text)
    with pytest.raises(ValueError, match=re.escape(message.format(path=path))):
        c_header.header_rst(path)


def test_c_header_escapes_comment_markup(tmp_path):
    c_header = _c_header()
    path = tmp_path / "h.h"
    path.write_text("/* x.h - test */\n/** *out is |Z|, x_1 and `detail`. */\nint f(int *out);\n")
    rst = c_header.header_rst(path)
    assert ".. c:function:: int f(int *out)" in rst
    assert "   \\*out is \\|Z\\|, x\\_1 and ``detail``." in rst


def test_automodules_rejects_a_missing_module():
    if _missing_sphinx():
        pytest.skip(_missing_sphinx())
    automodules = _load(_DOCS / "_ext" / "automodules.py")
    assert automodules.submodules("mocaptensor.recognition", ["scores"])[0].endswith(".scores")
    with pytest.raises(
        ValueError, match=r"mct-automodules mocaptensor.recognition: no submodule \['nope'\]"
    ):
        automodules.submodules("mocaptensor.recognition", ["nope"])


def test_cli_help_needs_main_to_parse(monkeypatch):
    if _missing_sphinx():
        pytest.skip(_missing_sphinx())
    cli_help = _load(_DOCS / "_ext" / "cli_help.py")
    import mocaptensor.cli

    monkeypatch.delattr(mocaptensor.cli, "build_parser", raising=False)
    monkeypatch.setattr(mocaptensor.cli, "main", lambda argv=None: 0)
    with pytest.raises(
        RuntimeError, match="mocaptensor.cli.main returned without calling parse_args"
    ):
        cli_help.cli_parser()
