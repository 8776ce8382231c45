"""The MuJoCo hold test and ``verify`` (issue 10, SPEC §9): the built-in references hold,
failures are caught (a hand 2 cm off, every finger on one face), the report's keys, the
squeeze's reach and normals, robustness trials, and bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import assert_close

from handgrasp import FINGER_NAMES, Hand
from handgrasp.hand.volume import PART_NAMES, HandVolume
from handgrasp.physics.hold import DIRECTIONS, HoldSettings, hold_test
from handgrasp.physics.squeeze import squeeze_normals
from handgrasp.physics.verify import ObjectNoise, verify
from handgrasp.planning.closing import PalmLatents, close_hand
from handgrasp.scenarios import get_scenario
from handgrasp.util.validation import InputError

mujoco = pytest.importorskip("mujoco")
HAND = Hand()
SOLID = ("paper-block-solid", "can", "ball", "mug")
SLAB = {"shape": "box", "size_m": [0.2, 0.2, 0.05]}


def reference_result(name: str) -> dict:
    """A result document (SPEC §7-8) holding a built-in scenario's reference posture."""
    sc = get_scenario(name)
    return {
        "pose": {"position_m": sc.reference_pose[:3].tolist(),
                 "rotation_deg": np.rad2deg(sc.reference_pose[3:]).tolist()},
        "joint_angles_deg": {f: np.rad2deg(sc.reference_q[i]).tolist()
                             for i, f in enumerate(FINGER_NAMES)},
        "contacts_m": sc.contacts_json(),
        "total_error_m": 0.0,
        "object": sc.object_json(),
        "normals": sc.normals_json(),
    }


def hold(sc, pose, q, **kw):
    n5 = squeeze_normals(sc.object, HAND, pose, q, sc.normals, sc.involved)
    return hold_test(HAND, pose, q, sc.object_json(), sc.object, Path("."), n5, **kw)


@pytest.mark.parametrize("name", SOLID)
def test_reference_postures_of_the_built_in_scenarios_hold(name):
    sc = get_scenario(name)
    r = hold(sc, sc.reference_pose, sc.reference_q)
    assert r.passed and r.reasons == (), r.reasons
    assert set(r.start.touching) == set(FINGER_NAMES)  # every pad on the surface
    # against the true surface, the references touch within 0.04 mm (measured: 0.00-0.04)
    assert max(r.start.penetration_m.values()) < 5e-5
    # MuJoCo agrees on primitives; on the mug it collides CoACD's parts, which stick out of
    # the mesh by up to 1.1 mm (physics/scene.py)
    mj = max(r.start.mujoco_penetration_m.values())
    assert mj < (1.2e-3 if sc.object_json()["shape"] == "mesh" else 5e-5), mj
    assert r.start.self_overlap_m <= 2e-3
    for m in [r.squeeze.movement] + [p.movement for p in r.pushes]:
        assert m.displacement_m < 0.02 and m.rotation_deg < 15


@pytest.mark.parametrize("name", ["ball", "mug"])
def test_a_grasp_2_cm_off_the_object_fails(name):
    sc = get_scenario(name)
    pose = sc.reference_pose.copy()
    away = pose[:3] - sc.object.bounding_sphere()[0]
    pose[:3] += 0.02 * away / np.linalg.norm(away)
    r = hold(sc, pose, sc.reference_q)
    assert not r.passed
    # the grasps wrap the object (the thumb across from the fingers): moving the hand away
    # from its centre drives the far side's fingers into it (measured: ball 9.8 mm, mug 8.8 mm)
    assert r.reasons[0].startswith("penetration ") and max(r.start.penetration_m.values()) > 0.004
    if name == "ball":  # and the ball, held by the near side alone, flies off in a push
        assert max(p.movement.displacement_m for p in r.pushes) > 0.1
        assert any(x.startswith("push ") and "moved" in x for x in r.reasons), r.reasons
    else:  # the mug stays between the fingers but turns past 15° in a push
        assert any(x.startswith("push ") and "turned" in x for x in r.reasons), r.reasons


def one_face_grasp(rng):
    """Every pad on the top face of a 20 x 20 x 5 cm slab, the palm above it."""
    from handgrasp.objects import load_object

    shape = load_object(SLAB, Path("."))
    m = 60
    lat = PalmLatents(np.tile([0.0, 0.0, -1.0], (m, 1)), np.tile([1.0, 0.0, 0.0], (m, 1)),
                      np.tile([0.0, 0.03, -0.09], (m, 1)), np.tile([0.0, 0.0, 0.025], (m, 1)),
                      rng.uniform(0.02, 0.07, m))
    got = close_hand(shape, HAND, np.ones(5, bool), lat, rng, paths=8)
    tips = HAND.fingertips_world(got.pose, got.q)
    on_top = got.valid & np.all(shape.normal(tips)[..., 2] > 0.999, axis=-1)
    assert on_top.any()
    k = int(np.argmax(on_top))
    return shape, got.pose[k], got.q[k]


def test_a_grasp_with_every_finger_on_one_face_fails():
    shape, pose, q = one_face_grasp(np.random.default_rng(0))
    pad = HAND.fingertips_world(pose, q)
    pad_surface = pad[:, 2] - HandVolume(HAND).pad_radius  # the pads' lowest points
    assert_close(pad_surface - 0.025, np.full(5, 0.0), atol=1e-5)  # on the top (measured 2 µm)
    r = hold_test(HAND, pose, q, SLAB, shape, Path("."), np.tile([0.0, 0.0, 1.0], (5, 1)))
    assert set(r.start.touching) == set(FINGER_NAMES)
    assert max(r.start.penetration_m.values()) <= 1e-3  # not a penetration failure
    assert not r.passed and any(x.startswith("push ") for x in r.reasons), r.reasons


def test_fingers_a_few_millimetres_short_squeeze_too():
    """The ball's reference with the middle finger opened until its pad is about 3 mm from
    the surface: not touching, but squeezing (and the grasp still holds)."""
    sc = get_scenario("ball")
    q = sc.reference_q.copy()
    pad = HAND.fingertips_world(sc.reference_pose, q)[2]
    d0 = sc.object.signed_distance(pad)
    for _ in range(40):
        q[2, 1:] -= np.deg2rad(0.25)
        gap = sc.object.signed_distance(HAND.fingertips_world(sc.reference_pose, q)[2]) - d0
        if gap > 0.003:
            break
    r = hold(sc, sc.reference_pose, q)
    assert "middle" not in r.start.touching
    assert "middle" in r.squeeze.squeezing and "middle" in r.squeeze.touching
    assert r.passed, r.reasons


def test_squeeze_normals_keep_the_planned_ones_and_take_the_surface_for_the_others():
    sc = get_scenario("ball")
    involved = np.array([True, True, False, False, True])
    n = squeeze_normals(sc.object, HAND, sc.reference_pose, sc.reference_q, sc.normals,
                        involved)
    assert_close(n[involved], sc.normals[involved])
    tips = HAND.fingertips_world(sc.reference_pose, sc.reference_q)
    radial = tips / np.linalg.norm(tips, axis=-1, keepdims=True)  # the ball is at the origin
    assert_close(n[~involved], radial[~involved], atol=1e-9)


def test_stop_early_agrees_on_passed():
    sc = get_scenario("ball")
    off = sc.reference_pose + np.r_[0.0, 0.0, 0.02, 0, 0, 0]
    for pose in (sc.reference_pose, off):
        full, early = hold(sc, pose, sc.reference_q), hold(sc, pose, sc.reference_q,
                                                             stop_early=True)
        assert full.passed == early.passed
        n = len(early.pushes)
        assert early.pushes == full.pushes[:n]
        assert n == 6 if full.passed else early.reasons


def test_verify_report_has_the_keys_of_spec_9_and_11():
    doc = reference_result("ball")
    rep = verify(doc, Path("."), object_noise=ObjectNoise(0.003, 5.0), trials=2,
                 rng=np.random.default_rng(1))
    assert rep["format"] == "handgrasp.report/2"
    assert set(rep) >= {"hold", "quality", "planned_quality", "penetration_m",
                        "surface_penetration_m", "self_overlap_m", "touching", "settings",
                        "robustness"}
    h = rep["hold"]
    assert h["passed"] is True and h["reasons"] == [] and len(h["directions"]) == 6
    for d, (label, axis) in zip(h["directions"], DIRECTIONS.items(), strict=True):
        assert set(d) >= {"force_n", "displacement_m", "rotation_deg", "passed"}
        assert d["direction"] == label
        assert_close(d["force_n"], 0.1 * 9.81 * np.array(axis, float))
        assert d["passed"] == (d["displacement_m"] <= 0.02 and d["rotation_deg"] <= 15)
    assert set(h["squeeze"]) == {"displacement_m", "rotation_deg"}
    assert h["squeeze"]["displacement_m"] == rep["squeeze"]["displacement_m"]
    q, p = rep["quality"], rep["planned_quality"]
    assert q["force_closure"] is True and q["epsilon"] > 0 and q["contacts"] >= 4
    assert p["force_closure"] is True and p["epsilon"] > 0
    assert q["torque_scale_m"] == p["torque_scale_m"] > 0
    assert rep["penetration_m"]["max"] >= 0 and set(rep["touching"]) <= set(PART_NAMES)
    assert set(rep["grasp_type"]) == {"requested", "classified"}
    s = rep["settings"]
    assert s["mass_kg"] == 0.1 and s["contact"]["friction"] == 0.6
    assert s["contact"]["condim"] == 4 and s["gravity_m_s2"] == [0.0, 0.0, 0.0]
    assert s["squeeze_m"] == 0.015 and s["max_penetration_m"] == 0.001
    assert s["max_displacement_m"] == 0.02 and s["max_rotation_deg"] == 15.0
    rob = rep["robustness"]
    assert rob["trials"] == 2 and rob["passed_share"] == np.mean(rob["passed"])
    json.dumps(rep)  # plain JSON


def test_object_noise_of_zero_gives_the_plain_answer():
    doc = reference_result("can")
    rep = verify(doc, Path("."), object_noise=ObjectNoise(0.0, 0.0), trials=2,
                 rng=np.random.default_rng(0))
    assert rep["robustness"]["passed"] == [rep["hold"]["passed"]] * 2


def test_object_noise_moves_the_object_by_its_size():
    noise = ObjectNoise.parse("3mm,5deg")
    assert noise == ObjectNoise(0.003, 5.0)
    assert ObjectNoise.parse("0.002m,0.1rad") == ObjectNoise(0.002, float(np.rad2deg(0.1)))
    off = np.array([noise.draw(np.random.default_rng(k)) for k in range(20)])
    assert_close(np.linalg.norm(off[:, :3], axis=1), np.full(20, 0.003), atol=1e-12)
    assert_close(np.linalg.norm(off[:, 3:], axis=1), np.full(20, np.deg2rad(5)), atol=1e-12)


@pytest.mark.parametrize("text", ["3mm", "3cm,5deg", "x,5deg", "3mm,5", "-3mm,5deg",
                                  "3mm,5deg,1"])
def test_malformed_object_noise_is_refused(text):
    with pytest.raises(InputError, match="object noise"):
        ObjectNoise.parse(text)


def run(*args):
    return subprocess.run([sys.executable, "-m", "handgrasp.cli", *args], capture_output=True,
                          text=True, timeout=300)


def test_verify_command_writes_the_report(tmp_path):
    res = tmp_path / "r.json"
    res.write_text(json.dumps(reference_result("ball")))
    r = run("verify", str(res), "--out", str(tmp_path / "rep.json"), "--object-noise",
            "3mm,5deg", "--trials", "1", "--quiet")
    assert r.returncode == 0, r.stderr
    assert "hold test passed" in r.stdout
    rep = json.loads((tmp_path / "rep.json").read_text())
    assert rep["hold"]["passed"] and rep["robustness"]["trials"] == 1


def _no_object(d):
    doc = reference_result("ball")
    del doc["object"]
    return doc


def _missing_normal(d):
    doc = reference_result("ball")
    del doc["normals"]["index"]
    return doc


BAD = [
    (["{d}/plain.json", "--out", "{d}/rep.json"], _no_object, "no object"),
    (["{d}/ok.json", "--out", "{d}/missing/rep.json"], None, "does not exist"),
    (["{d}/ok.json", "--out", "{d}/rep.json", "--object-noise", "3cm,5deg"], None,
     "object noise"),
    (["{d}/ok.json", "--out", "{d}/rep.json", "--object-noise", "3mm"], None, "object noise"),
    (["{d}/ok.json", "--out", "{d}/rep.json", "--trials", "0"], None, "--trials"),
    (["{d}/none.json", "--out", "{d}/rep.json"], None, "not found"),
    (["{d}/normal.json", "--out", "{d}/rep.json"], _missing_normal, "normals"),
]


@pytest.mark.parametrize(("args", "make", "needle"), BAD)
def test_verify_bad_input_is_one_line_exit_2_no_report(tmp_path, args, make, needle):
    (tmp_path / "ok.json").write_text(json.dumps(reference_result("ball")))
    if make is not None:
        (tmp_path / args[0].split("/")[-1]).write_text(json.dumps(make(tmp_path)))
    before = set(tmp_path.iterdir())
    r = run("verify", *[a.format(d=tmp_path) for a in args], "--quiet")
    assert r.returncode == 2, r.stdout + r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("handgrasp: error:"), r.stderr
    assert needle in lines[0], lines[0]
    assert set(tmp_path.iterdir()) == before


def test_verify_api_refuses_a_result_without_an_object():
    with pytest.raises(InputError, match="no object"):
        verify(_no_object(None), Path("."), HoldSettings())
