"""The hold test's fast path (issue 22) gives the reference's reports: one compiled model per
object, hand and settings, copied and placed at each grasp's pose (the same model arrays as the
XML compiled at that pose), and MuJoCo's ``rollout`` instead of one ``mj_step`` call at a time
(the same steps); the reports agree on several postures of every object kind, to 1e-12 m."""

from __future__ import annotations

import copy
import os
from pathlib import Path

import numpy as np
import pytest
from test_physics import HAND, hold

from handgrasp.physics import hold_scene
from handgrasp.physics.hold import largest_movement, rollout_steps, run_steps
from handgrasp.physics.hold_report import HoldReport, Movement
from handgrasp.physics.hold_scene import (
    HoldSettings,
    build_scene,
    compile_hold_model,
    forget_hold_models,
    hold_model,
    model_key,
    place_hand,
)
from handgrasp.scenarios import get_scenario
from handgrasp.util.validation import InputError

mujoco = pytest.importorskip("mujoco")
SETTINGS = HoldSettings()


def model_arrays(m) -> dict[str, np.ndarray]:
    return {k: getattr(m, k) for k in dir(m)
            if not k.startswith("_") and isinstance(getattr(m, k), np.ndarray)}


def differing_arrays(a, b) -> list[str]:
    A, B = model_arrays(a), model_arrays(b)
    assert A.keys() == B.keys()
    return [k for k in A if A[k].shape != B[k].shape or not np.array_equal(A[k], B[k],
                                                                          equal_nan=True)]


def placed_copy(sc, pose):
    m = copy.copy(hold_model(HAND, sc.object_json(), Path("."), SETTINGS))
    place_hand(m, mujoco.MjData(m), pose)
    return m


def random_pose(sc, rng):
    return sc.reference_pose + rng.normal(0.0, [0.01] * 3 + [0.5] * 3)


@pytest.mark.parametrize("name", ["ball", "mug"])
def test_a_placed_copy_is_the_model_compiled_at_the_pose(name):
    sc, rng = get_scenario(name), np.random.default_rng(3)
    for pose in (sc.reference_pose, random_pose(sc, rng), random_pose(sc, rng)):
        fresh = compile_hold_model(HAND, pose, sc.object_json(), Path("."), SETTINGS)
        assert differing_arrays(placed_copy(sc, pose), fresh) == []


def test_without_the_constants_recomputed_the_placed_model_differs(monkeypatch):
    sc = get_scenario("can")
    fresh = compile_hold_model(HAND, sc.reference_pose, sc.object_json(), Path("."), SETTINGS)
    monkeypatch.setattr(mujoco, "mj_setConst", lambda m, d: None)
    stale = differing_arrays(placed_copy(sc, sc.reference_pose), fresh)
    assert {"body_invweight0", "dof_invweight0"} <= set(stale)


def assert_same_report(a: HoldReport, b: HoldReport, atol: float = 1e-12) -> None:
    """passed, reasons and touching fingers equal; movements, squeeze, contacts and the start
    within ``atol`` (metres, degrees, radians)."""
    assert (a.passed, a.reasons, a.finite) == (b.passed, b.reasons, b.finite)
    assert a.start.touching == b.start.touching
    for key in a.start.penetration_m:
        assert abs(a.start.penetration_m[key] - b.start.penetration_m[key]) <= atol
    moves = [(p.movement, q.movement) for p, q in zip(a.pushes, b.pushes, strict=True)]
    assert [p.direction for p in a.pushes] == [p.direction for p in b.pushes]
    assert (a.squeeze is None) == (b.squeeze is None)
    if a.squeeze is not None:
        moves.append((a.squeeze.movement, b.squeeze.movement))
        assert a.squeeze.touching_parts == b.squeeze.touching_parts
        np.testing.assert_allclose(a.squeeze.targets_deg, b.squeeze.targets_deg, atol=atol)
        np.testing.assert_allclose(a.squeeze.stiffness_factors, b.squeeze.stiffness_factors,
                                   atol=atol)
    for m, n in moves:
        assert abs(m.displacement_m - n.displacement_m) <= atol, (m, n)
        assert abs(m.rotation_deg - n.rotation_deg) <= atol * 1e3, (m, n)
    np.testing.assert_allclose(a.contacts.points_m, b.contacts.points_m, atol=atol)
    np.testing.assert_allclose(a.contacts.normals, b.contacts.normals, atol=atol)
    np.testing.assert_allclose(a.planned_centre_of_mass_m, b.planned_centre_of_mass_m, atol=0)
    assert a.settings == b.settings


#: Postures (object, seed of the perturbation or 0 for the reference posture, object offset,
#: the verdict): each object kind (box, cylinder, sphere, mesh) at its reference posture (they
#: hold) and moved (they fail: penetration; the ball flies off in the pushes, the displaced mug
#: turns too far).
CASES = [("paper-block-solid", 0, False, True), ("can", 1, False, False),
         ("ball", 2, True, False), ("mug", 0, False, True), ("mug", 3, True, False)]


def case_posture(name, seed, offset):
    sc = get_scenario(name)
    if seed == 0:
        return sc, sc.reference_pose, sc.reference_q, None
    rng = np.random.default_rng(seed)
    pose = sc.reference_pose + rng.normal(0.0, [1.5e-3] * 3 + [0.02] * 3)
    q = sc.reference_q + rng.normal(0.0, 0.02, (5, 4))
    return sc, pose, q, (np.r_[0.002, 0.0, -0.001, 0.02, 0.0, 0.01] if offset else None)


@pytest.mark.parametrize(("name", "seed", "offset", "passes"), CASES)
def test_the_fast_path_gives_the_reference_report(name, seed, offset, passes):
    sc, pose, q, off = case_posture(name, seed, offset)
    ref = hold(sc, pose, q, object_offset=off, reuse_model=False, rollout=False)
    reused = hold(sc, pose, q, object_offset=off, reuse_model=True, rollout=False)
    fast = hold(sc, pose, q, object_offset=off)
    assert ref.passed is passes and len(ref.pushes) == 6
    assert_same_report(reused, ref)
    assert_same_report(fast, ref)


def test_a_stale_model_fails_the_report_comparison(monkeypatch):
    """The comparison's tolerance is tight enough to see a model whose pose-dependent
    constants were not recomputed (they move the can by about 1e-8 m)."""
    sc = get_scenario("can")
    ref = hold(sc, sc.reference_pose, sc.reference_q, reuse_model=False)
    monkeypatch.setattr(mujoco, "mj_setConst", lambda m, d: None)
    with pytest.raises(AssertionError):
        assert_same_report(hold(sc, sc.reference_pose, sc.reference_q), ref)


def test_one_compile_per_object_hand_and_settings(monkeypatch):
    calls = []
    real = hold_scene.compile_hold_model
    monkeypatch.setattr(hold_scene, "compile_hold_model",
                        lambda *a, **k: calls.append(a[2]) or real(*a, **k))
    forget_hold_models()
    sc = get_scenario("ball")
    a = build_scene(HAND, sc.reference_pose, sc.object_json(), Path("."), SETTINGS)
    b = build_scene(HAND, sc.reference_pose + 0.01, sc.object_json(), Path("."), SETTINGS)
    assert len(calls) == 1 and a.model is not b.model
    build_scene(HAND, sc.reference_pose, sc.object_json(), Path("."), HoldSettings(mass_kg=0.2))
    build_scene(HAND, sc.reference_pose, get_scenario("can").object_json(), Path("."), SETTINGS)
    assert len(calls) == 3
    hold(sc, sc.reference_pose, sc.reference_q)  # its squeeze rescales its copy's gains
    shared = hold_model(HAND, sc.object_json(), Path("."), SETTINGS)
    assert np.all(shared.actuator_gainprm[:, 0] == SETTINGS.actuators.kp_nm_per_rad)
    assert len(calls) == 3


def test_the_cache_keeps_the_latest_models(monkeypatch):
    forget_hold_models()
    monkeypatch.setattr(hold_scene, "MODEL_CACHE_SIZE", 2)
    spec = get_scenario("ball").object_json()
    first = [hold_model(HAND, spec, Path("."), HoldSettings(mass_kg=m)) for m in (0.1, 0.2, 0.3)]
    assert hold_model(HAND, spec, Path("."), HoldSettings(mass_kg=0.3)) is first[2]
    assert hold_model(HAND, spec, Path("."), HoldSettings(mass_kg=0.2)) is first[1]
    assert hold_model(HAND, spec, Path("."), HoldSettings(mass_kg=0.1)) is not first[0]


def test_a_mesh_file_that_changed_is_another_model(tmp_path):
    mesh = tmp_path / "m.obj"
    mesh.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n")
    spec = {"shape": "mesh", "path": "m.obj"}
    key = model_key(HAND, spec, tmp_path, SETTINGS, None)
    assert model_key(HAND, spec, tmp_path, SETTINGS, None) == key
    assert model_key(HAND, {"shape": "mesh", "path": str(mesh)}, Path("."), SETTINGS,
                     None)[2] == key[2]  # the same file, relative or absolute
    st = mesh.stat()
    os.utime(mesh, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
    assert model_key(HAND, spec, tmp_path, SETTINGS, None) != key
    assert model_key(HAND, dict(spec, scale=2.0), tmp_path, SETTINGS, None) != key
    assert model_key(HAND, spec, tmp_path, HoldSettings(timestep_s=0.001), None) != key


def reference_movement(qpos, adr, start):
    """The loop of :func:`run_steps` over rows of qpos."""
    moved, turned = 0.0, 0.0
    for row in qpos:
        moved = max(moved, float(np.linalg.norm(row[adr:adr + 3] - start[0])))
        dot = abs(float(np.dot(start[1], row[adr + 3:adr + 7])))
        turned = max(turned, float(np.rad2deg(2 * np.arccos(min(1.0, dot)))))
        if not np.isfinite(moved + turned):
            return float("nan"), float("nan")
    return moved, turned


def test_largest_movement_measures_as_the_loop_does():
    rng = np.random.default_rng(5)
    start = (rng.normal(size=3), np.array([1.0, 0.0, 0.0, 0.0]))
    for trial in range(20):
        qpos = rng.normal(size=(40, 9))
        qpos[:, 2:6] /= np.linalg.norm(qpos[:, 2:6], axis=1, keepdims=True)
        if trial % 4 == 1:
            qpos[rng.integers(40, size=5)] = np.nan  # NaN steps pass over
        if trial % 4 == 2:
            qpos[:] = np.nan
        m = largest_movement(qpos, 1, start)
        d, r = reference_movement(qpos, 1, start)
        assert (m.displacement_m, m.rotation_deg) == (d, r)
    qpos[7, 1] = np.inf
    m = largest_movement(qpos, 1, start)
    assert np.isnan(m.displacement_m) and np.isnan(m.rotation_deg)


def scene_pair(sc):
    pair = [build_scene(HAND, sc.reference_pose, sc.object_json(), Path("."), SETTINGS)
            for _ in range(2)]
    for s in pair:
        s.data.qpos[s.finger_adr] = sc.reference_q.ravel()
        s.data.ctrl[s.actuators] = sc.reference_q.ravel()
        mujoco.mj_forward(s.model, s.data)
    return pair


def test_rollout_steps_are_the_loops_steps_and_leave_the_same_state():
    sc = get_scenario("can")
    a, b = scene_pair(sc)
    start = a.object_pose()
    ctrl = sc.reference_q.ravel() + np.linspace(0.0, 0.2, 60)[:, None]
    for s in (a, b):
        s.data.xfrc_applied[s.body, :3] = (0.0, 0.5, 0.0)
    ma, mb = rollout_steps(a, 60, start, ctrl), run_steps(b, 60, start, ctrl)
    assert ma == mb and ma.displacement_m > 0
    for f in ("qpos", "qvel", "qacc_warmstart", "ctrl", "xfrc_applied"):
        assert np.array_equal(getattr(a.data, f), getattr(b.data, f)), f
    assert a.data.time == b.data.time and a.data.ncon == b.data.ncon
    assert rollout_steps(a, 30, start) == run_steps(b, 30, start)  # held controls
    assert rollout_steps(a, 0, start) == run_steps(b, 0, start) == Movement(0.0, 0.0)


def test_after_a_mujoco_warning_rollout_steps_on_as_the_loop(tmp_path, monkeypatch):
    """MuJoCo resets a diverging state with a warning; ``rollout`` would stop there, so the
    scene is stepped again by the loop (and both end where the loop ends)."""
    monkeypatch.chdir(tmp_path)  # MuJoCo appends its warnings to MUJOCO_LOG.TXT here
    sc = get_scenario("can")
    a, b = scene_pair(sc)
    start = a.object_pose()
    for s in (a, b):
        s.data.qvel[s.adr] = 1e12  # beyond MuJoCo's limit: reset, mjWARN_BADQVEL
    ma, mb = rollout_steps(a, 20, start), run_steps(b, 20, start)
    assert ma == mb
    assert np.array_equal(a.data.qpos, b.data.qpos) and a.data.time == b.data.time
    assert a.data.warning[mujoco.mjtWarning.mjWARN_BADQVEL].number > 0


def test_the_planned_quality_is_one_hull_per_contact_set(monkeypatch):
    from handgrasp.physics import verify as verify_module

    rng = np.random.default_rng(8)
    points = rng.normal(0.0, 0.03, (4, 3))
    normals = points / np.linalg.norm(points, axis=1, keepdims=True)
    calls = []
    real = verify_module.contact_quality
    monkeypatch.setattr(verify_module, "contact_quality",
                        lambda *a, **k: calls.append(1) or real(*a, **k))
    monkeypatch.setattr(verify_module, "_PLANNED", type(verify_module._PLANNED)())
    first = verify_module.planned_contact_quality(points, normals, 0.6, np.zeros(3), 0.05)
    assert first == real(points, normals, 0.6, np.zeros(3), 0.05) and first.force_closure
    again = verify_module.planned_contact_quality(points.copy(), normals, 0.6, np.zeros(3), 0.05)
    assert again is first and len(calls) == 1
    for other in ((points, normals, 0.3, np.zeros(3), 0.05),
                  (points, normals, 0.6, np.full(3, 0.01), 0.05),
                  (points, normals, 0.6, np.zeros(3), 0.06),
                  (points[:3], normals[:3], 0.6, np.zeros(3), 0.05)):
        assert verify_module.planned_contact_quality(*other) == real(*other)
    assert len(calls) == 5


def test_the_model_key_keeps_every_digit_of_an_array_in_the_document():
    # NumPy prints both as [0.12345679 0. 0.]: a key from the printed array would collide
    spec = {"shape": "sphere", "radius_m": 0.035,
            "pose": {"position_m": np.array([0.1234567890, 0.0, 0.0])}}
    other = {"shape": "sphere", "radius_m": 0.035,
             "pose": {"position_m": np.array([0.1234567891, 0.0, 0.0])}}
    assert str(spec["pose"]["position_m"]) == str(other["pose"]["position_m"])
    assert model_key(HAND, spec, Path("."), SETTINGS, None) != \
        model_key(HAND, other, Path("."), SETTINGS, None)


def test_a_mesh_object_is_loaded_once_per_process(monkeypatch):
    import handgrasp.objects as objects
    from handgrasp.physics import verify as verify_module

    mug, ball = get_scenario("mug").object_json(), get_scenario("ball").object_json()
    calls = []
    real = objects.load_object
    monkeypatch.setattr(objects, "load_object", lambda *a, **k: calls.append(a) or real(*a, **k))
    monkeypatch.setattr(verify_module, "_SHAPES", type(verify_module._SHAPES)())
    first = verify_module.loaded_object(mug, Path("."))
    assert verify_module.loaded_object(dict(mug), Path(".")) is first and len(calls) == 1
    verify_module.loaded_object(ball, Path("."))
    verify_module.loaded_object(ball, Path("."))
    assert len(calls) == 3  # primitives are built every time
    with pytest.raises(InputError):
        verify_module.loaded_object({"shape": "mesh"}, Path("."))
