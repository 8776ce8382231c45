"""The interactive view and the shaded figures: the HTML is self-contained, loads in headless
Chromium without console errors, shows the scene (not blank, the hand's colours present) and
plays the search; figures are checked for size and content."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest
from browser import chromium_path, load_page

from handgrasp.cli import main

SKIN = np.array([0.91, 0.74, 0.62]) * 255


def _skin_share(img: np.ndarray) -> float:
    """Share of pixels with the hand's hue (skin, shaded: red > green > blue, warm)."""
    rgb = img[..., :3].astype(float)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    warm = (r > 90) & (r - b > 35) & (r > g) & (g > b) & (r - g < 0.45 * (r - b) + 25)
    return float(warm.mean())


def _blue_share(img: np.ndarray) -> float:
    rgb = img[..., :3].astype(float)
    return float(((rgb[..., 2] - rgb[..., 0] > 25) & (rgb[..., 2] > 110)).mean())


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    d = tmp_path_factory.mktemp("view")
    out, view = d / "r.json", d / "r.html"
    assert main(["solve", "--scenario", "paper-block", "--steps", "120", "--noise", "0.1",
                 "--out", str(out), "--view", str(view), "--quiet"]) == 0
    return out, view


def test_view_is_one_self_contained_file(solved):
    out, view = solved
    text = view.read_text()
    assert text.startswith("<!DOCTYPE html>")
    assert not re.search(r"<script[^>]+src=", text), "plotly.js must be embedded"
    assert not re.search(r"https?://[^\"' ]*\.js", text.split("<script", 2)[1][:2000])
    doc = json.loads(out.read_text())
    frames = doc["history"]["frames"]
    assert 10 <= len(frames) <= 40 and frames[-1]["step"] == 120
    assert text.count('"name":"') >= len(frames)  # one named animation frame per record


def test_view_command_writes_the_same_page(solved, tmp_path):
    out, view = solved
    again = tmp_path / "v.html"
    assert main(["view", str(out), "--out", str(again)]) == 0
    assert again.read_text() == view.read_text()


@pytest.mark.parametrize(("args", "needle"), [
    (["view", "{d}/missing.json", "--out", "{d}/v.html"], "not found"),
    (["view", "{d}/bad.json", "--out", "{d}/v.html"], "not a result file"),
    (["view", "{d}/bad.json", "--out", "{d}/no/v.html"], "does not exist"),
])
def test_view_bad_input(tmp_path, args, needle):
    (tmp_path / "bad.json").write_text(json.dumps({"contacts": {"thumb": [0, 0, 0]}}))
    before = set(tmp_path.iterdir())
    r = subprocess.run([sys.executable, "-m", "handgrasp.cli",
                        *[a.format(d=tmp_path) for a in args]],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], r.stderr
    assert set(tmp_path.iterdir()) == before


needs_chromium = pytest.mark.skipif(
    chromium_path() is None,
    reason="no Chromium on this machine (Debian's 'chromium' package; .ci/run installs it)")


@needs_chromium
def test_view_loads_in_chromium_without_errors_and_shows_the_scene(solved):
    _, view = solved
    page = load_page(view, ready_js="document.querySelector('#grasp canvas') !== null")
    assert page.errors == [], page.errors
    img = page.screenshot
    assert img.shape[0] > 500 and img.shape[1] > 800
    assert img.std() > 20, "the screenshot is blank"
    assert _skin_share(img) > 0.002, "the hand's colours are missing"
    assert _blue_share(img) > 0.002, "the object is missing"


@needs_chromium
def test_view_plays_the_search_without_errors(solved, tmp_path):
    _, view = solved
    # a page that plays the animation to its last frame once loaded
    text = view.read_text().replace(
        "</body>", "<script>window.addEventListener('load', () => setTimeout(() => "
        "Plotly.animate('grasp', null, {frame: {duration: 5, redraw: true}, "
        "transition: {duration: 0}}).then(() => { window.played = true; }), 500));"
        "</script></body>")
    played = tmp_path / "play.html"
    played.write_text(text)
    page = load_page(played, ready_js="window.played === true", wait_s=1.0)
    assert page.errors == [], page.errors
    assert _skin_share(page.screenshot) > 0.002


def test_fig8_and_html_of_reproduce(tmp_path):
    out = tmp_path / "rep"
    assert main(["reproduce", "--out", str(out), "--seeds", "2", "--steps", "60", "--quiet"]) == 0
    from PIL import Image

    img = np.asarray(Image.open(out / "fig8.png").convert("RGB"))
    assert img.shape[1] > 1000 and img.shape[0] > 500  # two views side by side
    assert img.std() > 20 and _skin_share(img) > 0.01 and _blue_share(img) > 0.01
    assert (out / "fig8.html").read_text().startswith("<!DOCTYPE html>")


@needs_chromium
def test_the_browser_harness_reports_console_errors(tmp_path):
    page = tmp_path / "bad.html"
    page.write_text("<!DOCTYPE html><html><body><p>x</p><script>console.error('broken');"
                    "undefinedFunction();</script></body></html>")
    errors = load_page(page, wait_s=0.5).errors
    assert any("broken" in e for e in errors) and any("undefinedFunction" in e for e in errors)


@pytest.fixture(scope="module")
def mug_result(tmp_path_factory):
    d = tmp_path_factory.mktemp("mug")
    out, report = d / "mug.json", d / "report.json"
    assert main(["solve", "--scenario", "mug", "--method", "robust", "--steps", "300",
                 "--noise", "0.1", "--out", str(out), "--quiet"]) == 0
    assert main(["verify", str(out), "--out", str(report), "--quiet"]) == 0
    return out, report


def test_view_of_an_object_result_shows_its_numbers(mug_result, tmp_path):
    out, report = mug_result
    page = tmp_path / "mug.html"
    assert main(["view", str(out), "--out", str(page), "--report", str(report)]) == 0
    text = page.read_text()
    for needle in ("hold test", "ε (Q1)", "force closure", "max penetration",
                   "thumb contact error", '"name":"object"'):
        assert needle in text, needle


@needs_chromium
def test_mesh_object_view_renders(mug_result, tmp_path):
    out, report = mug_result
    page = tmp_path / "mug.html"
    assert main(["view", str(out), "--out", str(page), "--report", str(report)]) == 0
    shot = load_page(page, ready_js="document.querySelector('#grasp canvas') !== null")
    assert shot.errors == [], shot.errors
    assert _skin_share(shot.screenshot) > 0.002 and _blue_share(shot.screenshot) > 0.002


# ------------------------------------------------------------- what the view says (issue 24)
def _figure_of(doc_path):
    """The plotly figure the view builds for a result file, and its document."""
    from handgrasp.scenarios.result_file import check_result, hand_of, pose_of
    from handgrasp.view import document, html

    doc = check_result(json.loads(doc_path.read_text()))
    captured = {}
    real = html.grasp_figure

    def spy(*args, **kwargs):
        captured["fig"] = real(*args, **kwargs)
        return captured["fig"]

    document.grasp_figure = spy
    try:
        page = document.result_html(doc, doc_path.parent)
    finally:
        document.grasp_figure = real
    return captured["fig"], doc, page, hand_of(doc), pose_of(doc)


def test_the_slider_starts_at_the_answer_and_says_so(solved):
    fig, doc, _, _, _ = _figure_of(solved[0])
    slider = fig["layout"]["sliders"][0]
    last = slider["steps"][slider["active"]]
    assert slider["active"] == len(slider["steps"]) - 1 == len(doc["history"]["frames"])
    assert last["label"].startswith("the answer, after step 120")
    assert fig["frames"][-1]["name"] == "answer"
    # the answer's frame is the scene the page opens on
    np.testing.assert_array_equal(fig["frames"][-1]["data"][0]["x"], fig["data"][0]["x"])
    assert all(s["label"].startswith("proposal at step") for s in slider["steps"][:-1])


def test_the_camera_looks_from_the_palm_side_not_the_back(solved):
    from handgrasp.util.rotations import transform_from_pose

    fig, _, _, _, pose = _figure_of(solved[0])
    eye = fig["layout"]["scene"]["camera"]["eye"]
    d = np.array([eye["x"], eye["y"], eye["z"]])
    R = transform_from_pose(pose)[:3, :3]
    dorsal, radial = R[:, 0], R[:, 1]
    assert d @ dorsal < 0  # never from behind the back of the hand
    assert d @ radial > 0.5 * np.linalg.norm(d)  # from the thumb's side, across the palm


def test_titles_wrap_and_show_the_hand(solved):
    from handgrasp.view.html import wrap_title

    fig, _, page, hand, _ = _figure_of(solved[0])
    assert f"hand {hand.describe()}" in fig["layout"]["title"]["text"].replace("<br>", " ")
    long = wrap_title("duck.obj::contacts_003::seed_015: E = 2.4 mm, hand female-p5 "
                      "(0.159 x 0.0694 m), a long title")
    assert "<br>" in long and all(len(line) <= 70 for line in long.split("<br>"))
    assert "hand</th><td>default: 190.0 x 90.0 mm" in page


def test_point_only_evaluation_is_said_and_its_penetration_shown(solved):
    from handgrasp.hand.volume import PART_NAMES, HandVolume
    from handgrasp.objects.primitives import Box
    from handgrasp.scenarios import paper_block
    from handgrasp.scenarios.result_file import angles_of
    from handgrasp.view.document import point_only_depths

    _, doc, page, hand, pose = _figure_of(solved[0])
    assert "Point-only evaluation" in page
    volume = HandVolume(hand)
    depths = point_only_depths(doc, volume)
    # against the block's signed distance along each capsule, sampled densely
    block = Box(paper_block().block_size_m)
    ends = volume.capsules_world(pose, angles_of(doc["joint_angles_deg"]))
    t = np.linspace(0, 1, 401)[:, None, None]
    pts = ends[None, :, 0] + t * (ends[None, :, 1] - ends[None, :, 0])
    sampled = np.clip(volume.radii - block.signed_distance(pts), 0, None).max(0)
    for p, name in enumerate(PART_NAMES):
        expected = sampled[volume.part == p].max()
        assert depths[name] == pytest.approx(expected, abs=2e-4), name
    deep = [name for name, d in depths.items() if d > 0.001]
    assert deep and all(f"<th>  {name}</th>" in page for name in deep)


def _record_of(mug_result, **hold_changes):
    """A batch record (as `batch` writes it) of the mug result and its report, with the hold
    report's entries replaced by ``hold_changes``."""
    out, report = mug_result
    doc, rep = json.loads(out.read_text()), json.loads(report.read_text())
    doc.pop("history", None)
    rep["hold"].update(hold_changes)
    return {"key": "mug::contacts_000::seed_000", "object": "mug", "contact_set": 0,
            "seed_index": 0, "contacts": {}, "method": "robust", "noise": 0.1, "seed": 1,
            "result": doc, "verify": rep, "package_version": "0.3.0", "wall_s": 1.0}


def test_view_of_a_record_with_null_movements(mug_result, tmp_path):
    """A hold report whose squeeze did not run (null) and whose push diverged (null
    movement, the report's JSON for a non-finite value) is shown, not a traceback."""
    rec = _record_of(mug_result)
    pushes = rec["verify"]["hold"]["directions"]
    pushes[0].update(displacement_m=None, rotation_deg=None, passed=False)
    rec["verify"]["hold"].update(squeeze=None, passed=False,
                                 reasons=["the simulation became non-finite"])
    path, page = tmp_path / "record.json", tmp_path / "record.html"
    path.write_text(json.dumps(rec))
    assert main(["view", str(path), "--out", str(page)]) == 0
    verify = page.read_text().split("<h2>Verify</h2>", 1)[1]
    assert "<th>squeeze</th><td>did not run</td>" in verify
    assert f"<th>push {pushes[0]['direction']}</th><td>not finite, not finite</td>" in verify
    assert "the simulation became non-finite" in verify and "failed" in verify
    d = pushes[1]  # the other pushes keep their numbers
    assert (f"<td>{d['displacement_m'] * 1e3:.1f} mm, {d['rotation_deg']:.1f}°</td>"
            in verify)


def test_view_shows_the_squeeze_and_the_reasons(mug_result, tmp_path):
    rec = _record_of(mug_result)
    sq = rec["verify"]["hold"]["squeeze"]
    assert sq is not None and sq["displacement_m"] is not None
    rec["verify"]["hold"].update(passed=False, reasons=["push +x turned 16.5° > 15°"])
    path, page = tmp_path / "record.json", tmp_path / "record.html"
    path.write_text(json.dumps(rec))
    assert main(["view", str(path), "--out", str(page)]) == 0
    verify = page.read_text().split("<h2>Verify</h2>", 1)[1]
    assert (f"<th>squeeze</th><td>{sq['displacement_m'] * 1e3:.1f} mm, "
            f"{sq['rotation_deg']:.1f}°</td>") in verify
    assert "push +x turned 16.5° &gt; 15°" in verify
