"""The HTML report (mocaptensor.html_report): the stick figures' encoding against forward
kinematics, the page's data against the leave-one-subject-out result, the command line's
--report and view, and the page itself in headless Chromium (no console error, figures drawn and
moving, confusion cells filtering the takes, all with the network disabled; a screenshot is kept).

The browser tests need Debian's chromium and chromium-driver and selenium (scripts/setup.sh
--test installs them) and skip, saying which is missing, without them.
"""

from __future__ import annotations

import base64
import dataclasses
import importlib.util
import os
import pathlib
import re
import shutil

import numpy as np
import pytest

import mocaptensor as mt
from mocaptensor.cli import main
from mocaptensor.html_report import decode_points, encode_figure, figure_points
from mocaptensor.html_report.report import evaluation_document

_ROOT = pathlib.Path(__file__).resolve().parents[2]


def _shooter():
    path = _ROOT / "scripts" / "report_screenshot.py"
    spec = importlib.util.spec_from_file_location("report_screenshot", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _gait(seed: int = 3) -> mt.Motion:
    return mt.synthesize_gait_corpus(n_people=1, seed=seed)[0][2]


def _turned(motion: mt.Motion, angle: float) -> mt.Motion:
    """The motion turned by `angle` about the vertical (Y) axis, in its root's channels."""
    frames = motion.frames.copy()
    root = motion.skeleton.joints[0]
    cols = motion.skeleton.channel_slice(0)
    turn = mt.rotation_about(1, angle)
    pos = [k for k, c in enumerate(root.channels) if mt.channel_kind(c)[0] == "position"]
    rot = [k for k, c in enumerate(root.channels) if mt.channel_kind(c)[0] == "rotation"]
    values = frames[:, cols]
    values[:, pos] = values[:, pos] @ turn.T
    local = mt.euler_to_matrix(np.radians(values[:, rot]), root.rotation_order)
    values[:, rot] = np.degrees(mt.matrix_to_euler(turn @ local, root.rotation_order))
    frames[:, cols] = values
    return motion.with_frames(frames)


# ------------------------------------------------------------------------ the figures' encoding
def test_points_are_forward_kinematics_turned_by_the_mean_heading():
    motion = _gait()
    pts, segs, root, rate = figure_points(motion, fps=10.0)
    step = round(motion.frame_rate / 10.0)
    assert rate == pytest.approx(motion.frame_rate / step)
    assert pts.shape[0] == len(range(0, motion.n_frames, step))
    kept = motion.with_frames(motion.frames[::step])
    heading = mt.heading_angles(kept)  # per frame; the figure removes their circular mean
    mean = np.arctan2(np.sin(heading).mean(), np.cos(heading).mean())
    fk = kept.positions(end_sites=True)  # Hips is the root and the heading joint: nothing dropped
    expect = (fk - fk[0, 0]) @ mt.rotation_about(1, -mean).T
    expect[..., 1] -= expect[..., 1].min()
    assert root == 0 and sorted({k for s in segs for k in s}) == list(range(fk.shape[1]))
    np.testing.assert_allclose(pts, expect, atol=1e-9)


def test_a_turned_take_gives_the_same_figure():
    motion = _gait()
    a = figure_points(motion)[0]
    for angle in (0.7, -2.0, np.pi):
        np.testing.assert_allclose(figure_points(_turned(motion, angle))[0], a, atol=1e-8)


def _z_up(motion: mt.Motion) -> mt.Motion:
    """The same take in a Z-up world: every world point p becomes A p, A = (x, -z, y)."""
    A = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    sk = motion.skeleton
    joints = [
        mt.Joint(j.name, j.parent, A @ j.offset, list(j.channels), [A @ e for e in j.end_sites])
        for j in sk.joints
    ]
    local = sk.local_rotations(motion.frames)
    frames = motion.frames.copy()
    for i, joint in enumerate(sk.joints):
        cols = np.arange(sk.n_channels)[sk.channel_slice(i)]
        kinds = [mt.channel_kind(c)[0] for c in joint.channels]
        rot = cols[[k == "rotation" for k in kinds]]
        pos = cols[[k == "position" for k in kinds]]
        frames[:, rot] = np.degrees(
            mt.matrix_to_euler(A @ local[:, i] @ A.T, joint.rotation_order)
        )
        if len(pos):  # the root's X, Y, Z positions
            frames[:, pos] = frames[:, pos] @ A.T
    turned = mt.Motion(motion.channels, frames, motion.frame_rate, mt.Skeleton(joints))
    np.testing.assert_allclose(turned.positions(), motion.positions() @ A.T, atol=1e-9)
    return turned


def test_z_up_motions_are_drawn_y_up():
    motion = _gait()
    np.testing.assert_allclose(
        figure_points(_z_up(motion), mt.FeatureSpec(up_axis="z"))[0],
        figure_points(motion)[0],
        atol=1e-8,
    )


def test_markers_without_bones_are_all_drawn():
    # C3D takes: one root per marker, position channels only
    joints = [mt.Joint(f"m{k}", -1, np.zeros(3), ["Xposition", "Yposition", "Zposition"])
              for k in range(3)]  # fmt: skip
    xyz = np.random.default_rng(0).normal(size=(20, 3, 3)) + [0, 2, 0]
    motion = mt.Motion(
        [f"m{k}.{c}" for k in range(3) for c in ("Xposition", "Yposition", "Zposition")],
        xyz.reshape(20, 9),
        100.0,
        mt.Skeleton(joints),
    )
    pts, segs, root, _ = figure_points(motion, fps=100.0)
    expect = xyz - xyz[0, 0]
    expect[..., 1] -= expect[..., 1].min()
    assert segs == [] and root == 0
    np.testing.assert_allclose(pts, expect, atol=1e-12)


def test_encoding_round_trip_within_half_a_step():
    motion = _gait()
    fig = encode_figure(motion, name="walk")
    pts = figure_points(motion)[0]
    assert fig["name"] == "walk" and (fig["frames"], fig["points"]) == pts.shape[:2]
    assert len(base64.b64decode(fig["data"])) == 2 * pts.size  # int16 per coordinate
    assert np.abs(decode_points(fig) - pts).max() <= fig["scale"] / 2 + 1e-12
    assert fig["scale"] == pytest.approx(np.abs(pts).max() / 32767)
    assert len(fig["sides"]) == len(fig["segments"]) // 2 and set(fig["sides"]) == {-1, 0, 1}


def test_bad_fps_is_a_value_error():
    with pytest.raises(ValueError, match="fps must be positive, got 0"):
        figure_points(_gait(), fps=0)


# ------------------------------------------------------------------------ the report's data
@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    """A demo corpus of 3 people, its LOSO result (paper method) and its folder."""
    if mt._core is None:
        pytest.skip("leave_one_subject_out needs the compiled extension (pip install .)")
    folder = tmp_path_factory.mktemp("demo-corpus")
    mt.write_corpus(folder, n_people=3, seed=1)
    corpus = mt.load_corpus(folder, pattern="{subject}_{action}.bvh")
    res = mt.leave_one_subject_out(
        corpus.take_vectors,
        [corpus.subjects[s] for s in corpus.take_subjects],
        [corpus.actions[a] for a in corpus.take_actions],
    )
    return corpus, res


def test_document_holds_every_query_its_cells_and_margins(demo):
    corpus, res = demo
    doc = evaluation_document(res, corpus, method="paper", corpus_name="demo")
    assert doc["confusion"] == res.confusion.tolist() and doc["classes"] == list(res.classes)
    assert doc["summary"]["accuracy"] == pytest.approx(res.accuracy)
    assert len(doc["takes"]) == len(res.predictions) == corpus.n_takes
    names = [f["name"] for f in doc["figures"]]
    assert len(set(names)) == len(names) <= corpus.n_takes  # each file encoded once
    for take, pred in zip(doc["takes"], res.predictions):
        assert (take["subject"], take["true"], take["predicted"], take["nearest"]) == pred
        assert names[take["query"]] == f"{pred.subject}_{pred.true}.bvh"
        assert names[take["match"]] == f"{pred.nearest_subject}_{pred.predicted}.bvh"
        assert names[take["truecell"]] == f"{pred.nearest_subject}_{pred.true}.bvh"
        # the margin: best other action's score minus the true one's (smallest best)
        assert (take["margin"] > 0) == (pred.true == pred.predicted)


@pytest.fixture(scope="module")
def nearest_mean(demo, tmp_path_factory):
    """The demo corpus by method nearest-mean (no matched person) and its report."""
    corpus, _ = demo
    res = mt.leave_one_subject_out(
        corpus.take_vectors,
        [corpus.subjects[s] for s in corpus.take_subjects],
        [corpus.actions[a] for a in corpus.take_actions],
        method="nearest-mean",
    )
    page = tmp_path_factory.mktemp("nearest-mean") / "report.html"
    return res, mt.write_html_report(res, corpus, page, method="nearest-mean")


def test_a_class_mean_match_has_no_cells(demo, nearest_mean):
    res, _ = nearest_mean
    doc = evaluation_document(res, demo[0], method="nearest-mean")
    assert all(p.nearest_subject is None for p in res.predictions)
    assert all(t["match"] is None and t["truecell"] is None for t in doc["takes"])
    assert all(t["margin"] is not None for t in doc["takes"])


def test_a_result_of_another_corpus_is_refused(demo):
    corpus, res = demo
    other = dataclasses.replace(res, predictions=res.predictions[::-1], action_scores=None)
    with pytest.raises(ValueError, match="is not take 0 of the corpus"):
        evaluation_document(other, corpus)
    fewer = dataclasses.replace(res, predictions=res.predictions[:2], action_scores=None)
    with pytest.raises(ValueError, match="2 predictions, the corpus has 9 takes"):
        evaluation_document(fewer, corpus)


def test_page_is_self_contained(demo, tmp_path):
    corpus, res = demo
    page = mt.html_report.write_html_report(res, corpus, tmp_path / "r.html").read_text()
    assert "default-src 'none'" in page  # the page may not load anything
    assert not re.search(r"https?://|<link|\ssrc=|@import|url\(", page)
    assert "</script>" not in page.split('id="mct-data">', 1)[1].split("</script>", 1)[0]


@pytest.fixture(scope="module")
def pages(tmp_path_factory, demo):
    """The demo's report and a view of its first four takes, written from Python."""
    corpus, res = demo
    out = tmp_path_factory.mktemp("pages")
    report = mt.write_html_report(res, corpus, out / "report.html", "paper", "demo", "a command")
    view = mt.write_motion_view(corpus.take_paths[:4], out / "view.html")
    return report, view


# ------------------------------------------------------------------------ the command line
def test_cli_writes_the_report_and_the_view(demo, tmp_path, capsys):
    report = tmp_path / "report.html"
    argv = ["evaluate", "demo", "--people", "3", "--seed", "1", "--quiet", "--out", str(tmp_path)]
    assert main([*argv, "--report", str(report)]) == 0
    assert f"wrote {report}" in capsys.readouterr().out
    text = report.read_text()
    assert "mocaptensor evaluate demo --people 3" in text and '"kind":"evaluation"' in text
    corpus, res = demo  # the same corpus and settings: the same confusion
    assert '"confusion":' + str(res.confusion.tolist()).replace(" ", "") in text
    view = tmp_path / "view.html"
    assert main(["view", *corpus.take_paths[:2], "--report", str(view)]) == 0
    assert '"kind":"view"' in view.read_text() and f"wrote {view}" in capsys.readouterr().out


def test_one_report_per_method_with_method_all():
    from mocaptensor.html_report.report import report_paths

    assert report_paths("out/r.html", ["paper"]) == [pathlib.Path("out/r.html")]
    assert report_paths("out/r.html", ["paper", "pca"]) == [
        pathlib.Path("out/r_paper.html"), pathlib.Path("out/r_pca.html")
    ]  # fmt: skip
    assert report_paths("r", ["a", "b"])[1] == pathlib.Path("r_b.html")


def test_cli_checks_the_report_path_first(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    bad = str(blocker / "report.html")
    assert main(["evaluate", "demo", "--report", bad, "--out", str(tmp_path)]) == 1
    assert f"--report {bad}: {blocker} is a file, not a folder" in capsys.readouterr().err
    assert not (tmp_path / "confusion.png").exists()  # refused before any work
    assert main(["view", str(tmp_path / "none.bvh"), "--report", str(tmp_path)]) == 1
    assert "is a folder, expected a file" in capsys.readouterr().err


# ------------------------------------------------------------------------ in the browser
@pytest.fixture(scope="module")
def browser():
    shooter = _shooter()
    reason = shooter.missing_browser()
    if reason:
        pytest.skip(f"browser tests: {reason}")
    driver = shooter.chromium(1280, 1000)
    yield driver, shooter
    driver.quit()


def _severe(driver) -> list:
    return [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]


def _canvas_pixels(driver, index: int = 0) -> tuple[int, str]:
    """(number of drawn pixels, a digest of the image) of the index-th canvas."""
    return tuple(driver.execute_script(
        "const c = document.querySelectorAll('#panels canvas')[arguments[0]];"
        "const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;"
        "let n = 0, h = 0;"
        "for (let i = 0; i < d.length; i += 4) {"
        "  if (d[i + 3] > 0) n++;"
        "  h = (h * 31 + d[i] + 7 * d[i + 1] + 13 * d[i + 2] + d[i + 3]) % 2147483647; }"
        "return [n, String(h)];",
        index,
    ))  # fmt: skip


def _keep(driver, tmp_path: pathlib.Path, name: str) -> None:
    """A screenshot in the test's folder, and in $MOCAPTENSOR_ARTIFACTS when set."""
    png = tmp_path / name
    assert driver.save_screenshot(str(png)) and png.read_bytes()[:4] == b"\x89PNG"
    artifacts = os.environ.get("MOCAPTENSOR_ARTIFACTS")
    if artifacts:
        pathlib.Path(artifacts).mkdir(parents=True, exist_ok=True)
        shutil.copy(png, pathlib.Path(artifacts) / name)


def test_report_runs_offline_without_console_errors(browser, pages, tmp_path):
    driver, shooter = browser
    shooter.open_page(driver, pages[0])
    assert driver.execute_script("return navigator.onLine") is False  # the network is off
    assert driver.execute_script("return performance.getEntriesByType('resource').length") == 0
    assert len(driver.find_elements("css selector", "#panels canvas")) == 3
    assert len(driver.find_elements("css selector", "#takes tbody tr")) == 9
    _keep(driver, tmp_path, "html_report.png")
    assert _severe(driver) == []


def test_figures_are_drawn_and_move_while_playing(browser, pages):
    from selenium.webdriver.support.ui import WebDriverWait

    driver, shooter = browser
    shooter.open_page(driver, pages[0])
    for k in range(3):
        drawn, _ = _canvas_pixels(driver, k)
        assert drawn > 1000, f"canvas {k}: {drawn} drawn pixels"
    frame = driver.execute_script("return document.querySelector('#panels canvas').dataset.frame")
    _, before = _canvas_pixels(driver)
    WebDriverWait(driver, 15).until(lambda d: d.execute_script(
        "return document.querySelector('#panels canvas').dataset.frame") != frame)  # fmt: skip
    _, after = _canvas_pixels(driver)
    assert before != after
    shooter.pause_at(driver, 0.0)  # paused: the picture stays
    still = _canvas_pixels(driver)
    assert _canvas_pixels(driver) == still
    assert _severe(driver) == []


def test_a_confusion_cell_lists_exactly_its_takes(browser, pages, demo):
    driver, shooter = browser
    _, res = demo
    shooter.open_page(driver, pages[0])
    classes = list(res.classes)
    cells = driver.find_elements("css selector", "#confusion td.cell:not(.zero)")
    assert len(cells) == np.count_nonzero(res.confusion)
    for cell in cells:
        i, j = int(cell.get_attribute("data-true")), int(cell.get_attribute("data-pred"))
        cell.click()
        rows = driver.find_elements("css selector", "#takes tbody tr")
        got = sorted(int(r.get_attribute("data-take")) for r in rows)
        pair = (classes[i], classes[j])
        want = [q for q, p in enumerate(res.predictions) if (p.true, p.predicted) == pair]
        assert got == want and len(got) == res.confusion[i, j]
        cell.click()  # again: the filter is cleared
        assert len(driver.find_elements("css selector", "#takes tbody tr")) == len(res.predictions)
    assert _severe(driver) == []


def test_a_class_mean_match_says_so(browser, nearest_mean):
    driver, shooter = browser
    shooter.open_page(driver, nearest_mean[1])
    notes = driver.find_elements("css selector", "#panels .panel.empty .note")
    assert len(notes) == 2 and all("class mean" in n.text for n in notes)
    assert len(driver.find_elements("css selector", "#panels canvas")) == 1
    assert _severe(driver) == []


def test_view_page_draws_the_motions(browser, pages, demo, tmp_path):
    driver, shooter = browser
    names = [pathlib.Path(p).name for p in demo[0].take_paths[:4]]
    shooter.open_page(driver, pages[1])
    assert len(driver.find_elements("css selector", "#takes tbody tr")) == 4
    titles = [h.text for h in driver.find_elements("css selector", "#panels h3")]
    assert titles == names[:3] and _canvas_pixels(driver, 2)[0] > 1000
    driver.find_elements("css selector", "#takes tbody tr")[3].click()  # a fourth: the first goes
    titles = [h.text for h in driver.find_elements("css selector", "#panels h3")]
    assert titles == names[1:4]
    _keep(driver, tmp_path, "html_view.png")
    assert _severe(driver) == []


def test_screenshot_script_writes_a_png(pages, tmp_path, browser):
    shooter = browser[1]
    png = shooter.screenshot(pages[0], tmp_path / "shot.png", take=1, width=900, height=700)
    assert png.read_bytes()[:4] == b"\x89PNG"
