"""The exported hand others can drive (issue 23 item 2): link inertias from the capsules (checked
against MuJoCo's own computation from the geoms), a servo per joint, and an exported grasp
scene that holds its object under gravity in MuJoCo as it is."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from helpers import assert_close, reference_result

from handgrasp import Hand
from handgrasp.cli import main
from handgrasp.hand.drive import HandDrive
from handgrasp.hand.export import joint_names
from handgrasp.hand.inertia import TISSUE_DENSITY_KG_M3, capsule_inertial, hand_mass
from handgrasp.hand.mjcf import hand_mjcf, mjcf_string, to_text

mujoco = pytest.importorskip("mujoco")


def _full_tensor(model, b):
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, model.body_iquat[b])
    R = R.reshape(3, 3)
    return R @ np.diag(model.body_inertia[b]) @ R.T


@pytest.mark.parametrize("size", [(0.19, 0.09), (0.16, 0.075)])
def test_link_inertias_are_those_mujoco_computes_from_the_capsules(size):
    hand = Hand(*size)
    ours = mujoco.MjModel.from_xml_string(mjcf_string(hand))
    root = hand_mjcf(hand)  # the same hand with MuJoCo computing from the geoms' density
    for body in root.iter("body"):
        name = body.get("name", "")
        if name == "palm" or "segment" in name:
            for inertial in body.findall("inertial"):
                body.remove(inertial)
    root.find("compiler").set("inertiagrouprange", "0 0")  # collision geoms only
    root.find("default/default/default[@class='collision']/geom").set(
        "density", repr(TISSUE_DENSITY_KG_M3))
    theirs = mujoco.MjModel.from_xml_string(to_text(root))
    names = ["palm"] + [f"{f}_segment{k}" for f in hand.finger_names for k in (1, 2, 3)]
    for name in names:
        a, b = ours.body(name).id, theirs.body(name).id
        assert_close(ours.body_mass[a], theirs.body_mass[b], rtol=1e-9, what=name)
        assert_close(ours.body_ipos[a], theirs.body_ipos[b], atol=1e-12, what=name)
        assert_close(_full_tensor(ours, a), _full_tensor(theirs, b), atol=1e-13, what=name)
    assert_close(ours.body_subtreemass[ours.body("palm").id], hand_mass(hand), rtol=1e-9)
    assert 0.15 < hand_mass(Hand()) < 0.45  # a hand, not the former 21 g of placeholders


def test_capsule_inertia_against_a_point_cloud():
    rng = np.random.default_rng(3)
    a, b, r = np.array([0.01, -0.02, 0.0]), np.array([0.04, 0.01, 0.02]), 0.008
    ours = capsule_inertial(a, b, r, density=1.0)
    lo, hi = np.minimum(a, b) - r, np.maximum(a, b) + r
    p = rng.uniform(lo, hi, (400_000, 3))
    u = (b - a) / np.linalg.norm(b - a)
    t = np.clip((p - a) @ u, 0, np.linalg.norm(b - a))
    inside = p[np.linalg.norm(p - (a + t[:, None] * u), axis=1) < r]
    cell = np.prod(hi - lo) / len(p)
    mass = len(inside) * cell
    d = inside - inside.mean(0)
    tensor = cell * (np.sum(d * d, 1).sum() * np.eye(3) - d.T @ d)
    assert_close(ours.mass_kg, mass, rtol=0.01)
    assert_close(ours.com_m, inside.mean(0), atol=1e-4)
    assert_close(ours.inertia_kg_m2, tensor, atol=0.02 * np.abs(tensor).max())


def test_a_servo_per_joint_in_qpos_order_with_the_documented_limits():
    hand = Hand()
    model = mujoco.MjModel.from_xml_string(mjcf_string(hand))
    names = [model.actuator(i).name for i in range(model.nu)]
    assert names == joint_names(hand)
    assert [model.joint(model.actuator_trnid[i, 0]).name for i in range(model.nu)] == names
    drive = HandDrive()
    limits = drive.torque_limits(hand)
    for f, finger in enumerate(hand.finger_names):
        for j in range(4):
            a = model.actuator(f"{finger}_{j + 1}")
            assert_close(a.gainprm[0], drive.kp_nm_per_rad, atol=0)
            assert_close(a.forcerange, [-limits[f, j], limits[f, j]], atol=1e-12)
            assert_close(a.ctrlrange, hand.joint_limits[f, j], atol=1e-12)
    assert_close(limits[1, 3], 40.0 * hand.segment_lengths[1, 2], atol=1e-12)
    assert model.opt.gravity[2] < -9  # the exported hand lives under gravity


def test_the_hand_alone_holds_any_posture_under_gravity():
    hand = Hand()
    model = mujoco.MjModel.from_xml_string(mjcf_string(hand))
    data = mujoco.MjData(model)
    q = hand.sample_postures(np.random.default_rng(2))
    target = np.r_[0.1, -0.05, 0.3, 0.4, -0.3, 1.0, q.ravel()]
    data.qpos[:], data.ctrl[:] = target, target
    worst = 0.0
    while data.time < 1.0:
        mujoco.mj_step(model, data)
        worst = max(worst, float(np.abs(data.qpos[6:] - target[6:]).max()))
    assert np.rad2deg(worst) < 1.0
    assert np.abs(data.qpos[:3] - target[:3]).max() < 1e-3


def _simulate(path, seconds=2.0):
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("grasp").id)
    start = data.qpos.copy()
    adr = model.jnt_qposadr[model.joint("object_free").id]
    worst = 0.0
    while data.time < seconds:
        mujoco.mj_step(model, data)
        worst = max(worst, float(np.abs(data.qpos[6:26] - start[6:26]).max()))
    return model, np.linalg.norm(data.qpos[adr:adr + 3] - start[adr:adr + 3]), worst


@pytest.mark.parametrize("name", ["ball", "can", "mug"])
def test_an_exported_grasp_holds_its_object_under_gravity(name, tmp_path):
    """SPEC §8's scene, loaded from its file: after the keyframe ``grasp`` and 2 s of MuJoCo
    with gravity on, the object has not fallen (it settles by 1.1-1.9 mm) and the finger joints
    stayed within 1° of the keyframe's posture (measured: 0.33-0.55°)."""
    doc = reference_result(name, tmp_path)
    result = tmp_path / "result.json"
    result.write_text(json.dumps(doc))
    out = tmp_path / "scene.xml"
    assert main(["export", "--grasp", str(result), "--format", "mjcf", "--out", str(out)]) == 0
    model, moved, worst = _simulate(out)
    assert model.opt.gravity[2] < -9 and model.nu == 26
    assert moved < 0.003, moved
    assert np.rad2deg(worst) < 1.0, np.rad2deg(worst)
    # the servos' press is what holds it: the same scene with ctrl = the posture drops it;
    # but the ball sits on the thumb's pad below its equator, so the posture alone cradles it
    # (measured: it settles 4.4 mm)
    if name == "ball":
        return
    root = ET.parse(out).getroot()
    key = root.find("keyframe/key")
    key.set("ctrl", " ".join(key.get("qpos").split()[:26]))
    loose = tmp_path / "loose.xml"
    ET.ElementTree(root).write(loose)
    _, dropped, _ = _simulate(loose)
    assert dropped > 0.05, dropped
