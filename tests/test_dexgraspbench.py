"""DexGraspBench's hold test (physics/dexgraspbench.py): the scene has DexGraspBench's numbers
(commit 1e7a5a6), a good grasp passes, and each rule fails a grasp for its own reason."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from helpers import assert_close
from schemas import validate

from handgrasp import Hand
from handgrasp.hand.mjcf import to_text
from handgrasp.physics.dexgraspbench import (
    DIRECTIONS,
    DexGraspBenchSettings,
    dexgraspbench_hold,
    dexgraspbench_scene,
)
from handgrasp.scenarios import get_scenario
from handgrasp.scenarios.contacts_file import load_contacts

mujoco = pytest.importorskip("mujoco")
HAND = Hand()
S = DexGraspBenchSettings()


#: The mug scenario of version 0.2 (its index inside the cup's wall): a grasp whose x1.1
#: squeeze turns the mug past 15°.
MUG_V02 = Path(__file__).parent / "data" / "mug_v02.json"


def _hold(name, pose=None, q=None, settings=S, **kw):
    sc = load_contacts(name) if isinstance(name, Path) else get_scenario(name)
    pose = sc.reference_pose if pose is None else pose
    q = sc.reference_q if q is None else q
    return dexgraspbench_hold(HAND, pose, q, sc.object_json(), Path("."), settings, **kw)


def test_the_scene_has_dexgraspbench_numbers():
    sc = get_scenario("ball")
    root, files = dexgraspbench_scene(HAND, sc.reference_pose, sc.object_json(), Path("."), S)
    m = mujoco.MjModel.from_xml_string(to_text(root), assets=files)
    assert m.opt.timestep == 0.004 and m.opt.noslip_iterations == 2 and m.opt.impratio == 10
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert_close(m.opt.gravity, [0, 0, 0], atol=0)
    assert_close(m.body_mass[m.body("object").id], 0.1, atol=1e-12)
    weld = m.eq("hand_weld")
    assert weld.type[0] == mujoco.mjtEq.mjEQ_WELD
    assert_close(weld.solimp, [0.9, 0.95, 0.001, 0.5, 2], atol=1e-12)
    assert m.body("hand_mocap").mocapid[0] == 0 and m.nu == 20
    # a contact between a hand capsule and the object mixes their parameters as
    # DexGraspBench's do (same priority): solref (0.005 + 0.02) / 2, friction 0.6 / 0.02
    d = mujoco.MjData(m)
    d.qpos[m.jnt_qposadr[m.joint("thumb_1").id]:][:20] = 1.05 * sc.reference_q.ravel()
    mujoco.mj_forward(m, d)
    con = [c for c in d.contact[:d.ncon]]
    assert con, "the thumb closed past the reference should touch the ball"
    for c in con:
        assert c.dim == 4
        assert_close(c.solref, [0.0125, 1.0], atol=1e-12)
        assert_close(c.solimp[:3], [0.7, 0.97, 0.00055], atol=1e-12)
        assert_close(c.friction[:2], [0.6, 0.6], atol=1e-12)
        assert_close(c.friction[2], 0.02, atol=1e-12)


def test_the_reference_ball_grasp_passes_with_six_pushes():
    r = _hold("ball")
    assert r["passed"] and r["reasons"] == []
    assert [d["direction"] for d in r["directions"]] == list(DIRECTIONS)
    for d in r["directions"]:
        assert d["passed"] and np.linalg.norm(d["force_n"]) == pytest.approx(1.0)
        assert d["displacement_m"] < 0.05 and d["rotation_deg"] < 15
    assert r["squeeze"]["displacement_m"] < 0.05


def test_restoring_the_closed_state_is_replaying_the_closing():
    a, b = _hold("can"), _hold("can", replay=True)
    assert a == b


def test_a_hand_away_from_the_object_fails_by_displacement():
    sc = get_scenario("ball")
    away = sc.reference_pose[:3] - sc.object.bounding_sphere()[0]
    pose = sc.reference_pose.copy()
    pose[:3] += 0.15 * away / np.linalg.norm(away)  # nothing touches the ball
    r = _hold("ball", pose=pose, stop_early=True)
    assert not r["passed"] and len(r["directions"]) == 1
    assert r["reasons"][0].startswith("push -x: moved") and "turned" not in r["reasons"][0]


def test_deep_pregrasp_penetration_fails_outright():
    """A 1 cm ball centred on the middle finger's pre-grasp fingertip (the end of its distal
    capsule's axis) penetrates it by 1 cm plus the capsule's radius: it fails before any
    simulation, and with a 5 cm limit it is simulated."""
    sc = get_scenario("ball")
    tip = HAND.fingertips_world(sc.reference_pose, 0.9 * sc.reference_q)[2]
    ball = {"shape": "sphere", "radius_m": 0.01,
            "pose": {"position_m": tip.tolist(), "rotation_deg": [0, 0, 0]}}
    r = dexgraspbench_hold(HAND, sc.reference_pose, sc.reference_q, ball, Path("."), S)
    assert not r["passed"] and r["directions"] == [] and r["squeeze"] is None
    assert r["pregrasp"]["penetration_m"] > 0.01
    assert r["reasons"] == [f"pre-grasp penetration {1e3 * r['pregrasp']['penetration_m']:.1f}"
                            " mm > 10 mm"]
    lax = dexgraspbench_hold(HAND, sc.reference_pose, sc.reference_q, ball, Path("."),
                             replace(S, max_penetration_m=0.05), stop_early=True)
    assert lax["directions"] and not any(x.startswith("pre-grasp") for x in lax["reasons"])


def test_a_grasp_that_turns_the_object_fails_by_rotation_alone():
    """Version 0.2's mug reference: the x1.1 squeeze turns the mug by about 22° while it
    stays within 2 cm: the 15° rule fails it, and only that rule."""
    r = _hold(MUG_V02, stop_early=True)
    assert not r["passed"]
    assert r["reasons"][0].startswith("push -x: turned")
    assert r["directions"][0]["displacement_m"] < 0.05
    assert r["squeeze"]["rotation_deg"] > 15
    lax = _hold(MUG_V02, settings=replace(S, max_rotation_deg=40.0), stop_early=True)
    assert lax["passed"], lax["reasons"]


def test_settings_refuse_nonsense():
    with pytest.raises(ValueError, match="timestep_s"):
        DexGraspBenchSettings(timestep_s=0.0)
    with pytest.raises(ValueError, match="checks"):
        DexGraspBenchSettings(checks=0)
    assert DexGraspBenchSettings().to_json()["commit"] == "1e7a5a6"


def test_verify_protocol_on_the_command_line(tmp_path, capsys):
    import json

    from helpers import reference_result

    from handgrasp.cli import main

    result = tmp_path / "ball.json"  # its reference passes DexGraspBench's protocol (7.9°)
    result.write_text(json.dumps(reference_result("ball", tmp_path)))
    report = tmp_path / "report.json"
    assert main(["verify", str(result), "--protocol", "dexgraspbench", "--out",
                 str(report)]) == 0
    doc = json.loads(report.read_text())
    validate(doc, "report")
    assert doc["protocol"] == "dexgraspbench" and doc["hold"]["passed"] is True
    assert doc["hold"]["reasons"] == [] and len(doc["hold"]["directions"]) == 6
    assert set(doc["hold"]["squeeze"]) == {"displacement_m", "rotation_deg"}
    assert doc["settings"]["commit"] == "1e7a5a6" and doc["settings"]["choices"]
    assert "passed" in capsys.readouterr().out
    ours = tmp_path / "ours.json"
    assert main(["verify", str(result), "--out", str(ours), "--quiet"]) == 0
    assert json.loads(ours.read_text())["protocol"] == "ours"
    validate(json.loads(ours.read_text()), "report")
    refused = tmp_path / "refused.json"
    assert main(["verify", str(result), "--protocol", "dexgraspbench", "--object-noise",
                 "3mm,5deg", "--out", str(refused)]) == 2
    assert not refused.exists()
    assert "--object-noise works with --protocol ours only" in capsys.readouterr().err
    assert main(["verify", str(result), "--poses", "normals", "--out", str(refused)]) == 2
    assert not refused.exists()
    assert "--poses works with --protocol dexgraspbench only" in capsys.readouterr().err


def test_our_own_poses_keep_the_pregrasp_clear_of_the_mug(tmp_path):
    """Version 0.2's mug reference reaches inside the cup with the index: DexGraspBench's x0.9
    pre-grasp drives its proximal phalanx 2-4 mm into the cup's wall, and resolving that turns
    the 100 g mug past 15° before the pushes. Our own poses back the pads off only as far as
    nothing goes deeper than the grasp itself, and press along the normals: it passes."""
    from helpers import reference_result

    from handgrasp.physics.dexgraspbench_report import dexgraspbench_report, normal_poses
    from handgrasp.physics.grip import press_targets
    from handgrasp.scenarios.result_file import angles_of

    doc = reference_result(MUG_V02, tmp_path)
    scaled = dexgraspbench_report(doc, tmp_path, {}, poses="scale")
    ours = dexgraspbench_report(doc, tmp_path, {}, poses="normals")
    assert ours["poses"] == "normals" and scaled["poses"] == "scale"
    assert scaled["penetration_m"]["pregrasp"] > 0.002 and not scaled["hold"]["passed"]
    assert ours["penetration_m"]["pregrasp"] < 0.001
    assert ours["hold"]["passed"], ours["hold"]["reasons"]
    # the squeeze presses 3 N per touching pad: its targets go beyond the grasp, the
    # backed-off pre-grasp not past it
    pre, squeeze = normal_poses(doc, tmp_path)
    q = angles_of(doc["joint_angles_deg"])
    assert np.abs(squeeze - q).max() > np.deg2rad(1)
    squeeze_3n, _ = press_targets(doc, tmp_path, 3.0)
    assert_close(squeeze, squeeze_3n, atol=0)
    with pytest.raises(ValueError, match="poses"):
        dexgraspbench_report(doc, tmp_path, {}, poses="wide")
