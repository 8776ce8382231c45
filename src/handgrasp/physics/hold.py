"""Does the grasp hold? The MuJoCo hold test, after DexGraspBench with stricter thresholds, in
steps (each a function of its own):

1. Set-up (:func:`.hold_scene.build_scene`): the hand fixed at its pose with position
   actuators on its 20 joints, the object a free body of 100 g (friction 0.6), gravity off.
2. Offset (:func:`.hold_scene.place_object`): with sensing error, the object is displaced
   about its own origin by exactly the offset drawn.
3. Initial measure (:func:`measure_start`): the posture is set; the hand-object penetration is
   measured against the object's true surface (the capsules against its signed distance) and
   as MuJoCo finds it, the fingers' overlap, and the fingers that touch.
4. Squeeze (:func:`squeeze`): each finger that touches the object or nearly does (a capsule
   within :attr:`HoldSettings.squeeze_reach_m`, 5 mm) moves its joint targets (over
   :attr:`HoldSettings.ramp_s`) so that its pad would go :attr:`HoldSettings.squeeze_m`
   (1.5 cm) into the object along the contact normal (:func:`.squeeze.squeeze_targets`), its
   servo stiffness scaled so that the fingers' forces balance (:func:`.squeeze.balanced_gains`).
   The scene settles; MuJoCo's contacts then give the simulated grasp's quality.
5. Pushes (:func:`pushes`): from that same state, six times, the object is pushed at its
   centre with m·g (0.98 N) along ±x, ±y, ±z for 1 s.

The verdict (:mod:`.hold_report`): the starting penetration at most 1 mm, the fingers' overlap
at most 2 mm, and during the squeeze and each push the object within 2 cm and 15° of its
planned pose (where it was before the squeeze; DexGraspBench, main at 1e7a5a6: 5 cm and 15°
from the pose before closing; its own protocol is :mod:`.dexgraspbench`, the differences in
docs/dexgraspbench.md).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..hand import Hand
from ..hand.volume import PART_NAMES, HandVolume
from ..objects.shape import Shape
from .hold_report import HoldReport, Movement, Push, SqueezeRecord, Start
from .hold_scene import (
    HoldScene,
    HoldSettings,
    build_scene,
    model_settings,
    nearest_distances,
    offset_quaternion,
    place_object,
    simulated_contacts,
)
from .squeeze import balanced_gains, squeeze_forces, squeeze_targets

DIRECTIONS = {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0),
              "+z": (0, 0, 1), "-z": (0, 0, -1)}


def _fingers_within(hand: Hand, volume: HandVolume, nearest: dict[int, float],
                    within: float) -> tuple[str, ...]:
    touch = np.zeros(5, bool)
    for cap, dist in nearest.items():
        part = PART_NAMES[volume.part[cap]]
        if part != "palm" and dist < within:
            touch[hand.finger_names.index(part.rsplit("_", 1)[0])] = True
    return tuple(f for f, t in zip(hand.finger_names, touch, strict=True) if t)


def _parts_within(volume: HandVolume, nearest: dict[int, float],
                  within: float) -> tuple[str, ...]:
    """The hand parts (palm, phalanges) with a capsule within ``within`` of the object."""
    near = {PART_NAMES[volume.part[cap]] for cap, dist in nearest.items() if dist < within}
    return tuple(p for p in PART_NAMES if p in near)


def _by_part(volume: HandVolume, depth: NDArray) -> dict[str, float]:
    out = {p: 0.0 for p in PART_NAMES}
    for cap, d in enumerate(depth):
        part = PART_NAMES[volume.part[cap]]
        out[part] = max(out[part], float(d))
    return out


def measure_start(scene: HoldScene, hand: Hand, shape: Shape, pose: NDArray, q: NDArray,
                  settings: HoldSettings, object_offset: NDArray | None) -> Start:
    """Step 3, initial measure: set the posture and measure the start (:class:`Start`).

    The true penetration is each capsule's depth into ``shape`` (the object at its planned
    pose) with the capsules moved by the inverse of ``object_offset``: the hand relative to
    the object where it really lies."""
    import mujoco

    scene.data.qpos[scene.finger_adr] = np.asarray(q, float).ravel()
    scene.data.ctrl[scene.actuators] = np.asarray(q, float).ravel()
    mujoco.mj_forward(scene.model, scene.data)
    volume = HandVolume(hand)
    ends = volume.capsules_world(pose, q)  # (19, 2, 3)
    if object_offset is not None:
        off = np.asarray(object_offset, float)
        origin = scene.object_pose()[0] - off[:3]  # the planned origin
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, offset_quaternion(off[3:]))
        ends = (ends - origin - off[:3]) @ R.reshape(3, 3) + origin  # R^T (x - o - t) + o
    depth = shape.capsule_penetration(ends[:, 0], ends[:, 1], volume.radii)
    nearest = nearest_distances(scene, 0.01)
    mj_depth = np.zeros(len(volume.radii))
    for cap, dist in nearest.items():
        mj_depth[cap] = max(0.0, -dist)
    return Start(penetration_m=_by_part(volume, depth),
                 mujoco_penetration_m=_by_part(volume, mj_depth),
                 self_overlap_m=float(volume.self_penetration(ends).max(initial=0.0)),
                 touching=_fingers_within(hand, volume, nearest, settings.touch_m))


def _rotation_deg(q0: NDArray, q1: NDArray) -> float:
    dot = abs(float(np.dot(q0, q1)))
    return float(np.rad2deg(2 * np.arccos(min(1.0, dot))))


def run_steps(scene: HoldScene, steps: int, start: tuple[NDArray, NDArray],
              ctrl: NDArray | None = None) -> Movement:
    """Step the scene (``ctrl``: (steps, 20) controls of the finger actuators, or hold them)
    one ``mj_step`` call at a time and return the object's largest movement from ``start``
    (origin, quaternion) meanwhile: the reference of :func:`rollout_steps`."""
    import mujoco

    moved, turned = 0.0, 0.0
    for k in range(steps):
        if ctrl is not None:
            scene.data.ctrl[scene.actuators] = ctrl[k]
        mujoco.mj_step(scene.model, scene.data)
        pos, quat = scene.object_pose()
        moved = max(moved, float(np.linalg.norm(pos - start[0])))
        turned = max(turned, _rotation_deg(start[1], quat))
        if not np.isfinite(moved + turned):
            return Movement(float("nan"), float("nan"))
    return Movement(moved, turned)


def largest_movement(qpos: NDArray, adr: int, start: tuple[NDArray, NDArray]) -> Movement:
    """The object's largest movement from ``start`` over the rows of ``qpos`` (steps, nq),
    the object's free joint at ``adr``, measured as :func:`run_steps` measures it step by
    step (NaN values pass over, an infinite position makes the movement NaN); the largest
    displacement and turn are computed again at their steps by the reference's formulas."""
    if len(qpos) == 0:
        return Movement(0.0, 0.0)
    pos, quat = qpos[:, adr:adr + 3], qpos[:, adr + 3:adr + 7]
    d = pos - start[0]
    dist = np.sqrt(np.einsum("ij,ij->i", d, d))
    if np.isinf(dist).any():
        return Movement(float("nan"), float("nan"))
    moved = 0.0
    if not np.isnan(dist).all():
        moved = max(0.0, float(np.linalg.norm(pos[np.nanargmax(dist)] - start[0])))
    cos = np.fmin(1.0, np.abs(quat @ np.asarray(start[1], float)))  # NaN: 1, no turn
    return Movement(moved, max(0.0, _rotation_deg(start[1], quat[np.argmin(cos)])))


def rollout_steps(scene: HoldScene, steps: int, start: tuple[NDArray, NDArray],
                  ctrl: NDArray | None = None) -> Movement:
    """:func:`run_steps` with MuJoCo's ``rollout``: the same steps (the state, the solver's
    warm start, the controls and the applied forces carried over as the loop carries them)
    without a Python call per step. ``rollout`` stops at a MuJoCo warning (the loop steps
    on): the scene is then put back and stepped by :func:`run_steps`."""
    import mujoco
    from mujoco import rollout

    if steps < 1:
        return run_steps(scene, steps, start, ctrl)
    m, d, St = scene.model, scene.data, mujoco.mjtState
    full, user = St.mjSTATE_FULLPHYSICS.value, St.mjSTATE_CTRL.value | St.mjSTATE_XFRC_APPLIED.value
    state0, inputs = np.empty(mujoco.mj_stateSize(m, full)), np.empty(mujoco.mj_stateSize(m, user))
    mujoco.mj_getState(m, d, state0, full)
    mujoco.mj_getState(m, d, inputs, user)
    warm = d.qacc_warmstart.copy()
    control = np.tile(inputs, (steps, 1))  # the controls come first among the inputs
    if ctrl is not None:
        control[:, scene.actuators] = np.asarray(ctrl, float).reshape(steps, -1)
    states, _ = rollout.rollout(m, d, state0[None], control[None], control_spec=user,
                                initial_warmstart=warm[None])
    if any(w.number for w in d.warning):
        mujoco.mj_setState(m, d, state0, full)
        mujoco.mj_setState(m, d, inputs, user)
        d.qacc_warmstart[:] = warm
        return run_steps(scene, steps, start, ctrl)
    qpos0 = mujoco.mj_stateSize(m, St.mjSTATE_TIME.value)
    return largest_movement(states[0, :, qpos0:qpos0 + m.nq], scene.adr, start)


def _run(scene: HoldScene, steps: int, start: tuple[NDArray, NDArray],
         ctrl: NDArray | None = None) -> Movement:
    """Step the scene (``ctrl``: (steps, 20) controls, or hold them) and return the object's
    largest movement from ``start`` (origin, quaternion) meanwhile."""
    run = rollout_steps if scene.rollout else run_steps
    return run(scene, steps, start, ctrl)


def squeeze(scene: HoldScene, hand: Hand, pose: NDArray, q: NDArray, normals_W: NDArray,
            squeezing: NDArray[np.bool_], settings: HoldSettings,
            start: tuple[NDArray, NDArray]) -> SqueezeRecord:
    """Step 4, squeeze: ramp the squeezing fingers' targets, with balanced stiffness, and let
    the scene settle; the object's largest movement from ``start`` meanwhile."""
    targets = squeeze_targets(hand, pose, q, normals_W, squeezing, settings.squeeze_m)
    forces = squeeze_forces(hand, pose, q, normals_W, targets)
    centre = scene.data.xipos[scene.body].copy()
    tips = hand.fingertips_world(pose, q)
    radius = float(np.max(np.linalg.norm(tips - centre, axis=-1)))
    gains = balanced_gains(forces, normals_W, squeezing, tips, centre, radius)
    kp, kv = settings.actuators.kp_nm_per_rad, settings.actuators.kv_nms_per_rad
    m = scene.model
    for k, a in enumerate(scene.actuators):  # position servo: force = kp (ctrl - q) - kv qdot
        g = gains[k // 4]
        m.actuator_gainprm[a, 0] = kp * g
        m.actuator_biasprm[a, 1:3] = (-kp * g, -kv * g)
    ramp = max(1, int(round(settings.ramp_s / settings.timestep_s)))
    settle = int(round(settings.settle_s / settings.timestep_s))
    share = np.minimum(1.0, np.arange(1, ramp + settle + 1) / ramp)[:, None]
    ctrl = q.ravel() + share * (targets - q).ravel()
    movement = _run(scene, ramp + settle, start, ctrl)
    volume = HandVolume(hand)
    nearest = nearest_distances(scene, 0.01)
    return SqueezeRecord(
        squeezing=tuple(f for f, s in zip(hand.finger_names, squeezing, strict=True) if s),
        touching=_fingers_within(hand, volume, nearest, settings.touch_m),
        targets_deg=tuple(map(tuple, np.rad2deg(targets).tolist())),
        stiffness_factors=tuple(gains.tolist()), movement=movement,
        touching_parts=_parts_within(volume, nearest, settings.touch_m))


def pushes(scene: HoldScene, settings: HoldSettings, start: tuple[NDArray, NDArray],
           stop_early: bool = False) -> tuple[Push, ...]:
    """Step 5, pushes: from the scene's state, push the object with m·g along each of
    :data:`DIRECTIONS` for :attr:`HoldSettings.push_s`; the object's largest movement from
    ``start`` (the planned pose) during each. ``stop_early``: stop at the first failure."""
    d = scene.data
    state = (d.qpos.copy(), d.qvel.copy(), d.act.copy(), d.ctrl.copy(), d.time)
    steps = int(round(settings.push_s / settings.timestep_s))
    out = []
    for label, direction in DIRECTIONS.items():
        d.qpos[:], d.qvel[:], d.act[:], d.ctrl[:], d.time = state
        d.xfrc_applied[:] = 0.0
        force = settings.push_n * np.asarray(direction, float)
        d.xfrc_applied[scene.body, :3] = force
        out.append(Push(label, tuple(force.tolist()), _run(scene, steps, start)))
        if stop_early and not out[-1].movement.within(settings.limits):
            break
    d.xfrc_applied[:] = 0.0
    return tuple(out)


def hold_test(hand: Hand, pose: NDArray, q: NDArray, spec: dict[str, object], shape: Shape,
              base_dir: Path, normals_W: NDArray, settings: HoldSettings | None = None,
              object_offset: NDArray | None = None, cache_dir: Path | None = None,
              stop_early: bool = False, reuse_model: bool = True,
              rollout: bool = True) -> HoldReport:
    """Run the hold test of one grasp: the five steps, and the verdict.

    Parameters
    ----------
    hand : Hand
    pose : array (6,), metres and radians; q : array (5, 4), radians
    spec : dict
        The object's document (docs/formats.md), already checked; ``shape`` the object it
        describes.
    base_dir : Path
        Folder of a relative mesh path.
    normals_W : array (5, 3)
        Outward normals along which the fingers squeeze (:func:`.squeeze.squeeze_normals`).
    settings : HoldSettings
    object_offset : array (6,), optional
        The object's true pose relative to the planned one (translation metres, rotation
        vector radians, in W about the object's origin): sensing error on the object's side.
    stop_early : bool
        Stop at the first rule that fails (for screening, where only ``passed`` matters).
    reuse_model : bool
        Copy the object's model compiled once in this process (the default), or compile the
        scene from its XML (:func:`.hold_scene.build_scene`); the reports are the same.
    rollout : bool
        Step with MuJoCo's ``rollout`` (the default) or one ``mj_step`` at a time
        (:func:`run_steps`, the reference); the reports are the same.
    """
    settings = settings or HoldSettings()
    scene = build_scene(hand, pose, spec, base_dir, settings, cache_dir, reuse_model)
    scene.rollout = rollout
    read = model_settings(scene, settings)
    import mujoco

    mujoco.mj_forward(scene.model, scene.data)
    com = scene.data.xipos[scene.body].copy()
    place_object(scene, object_offset)
    start = measure_start(scene, hand, shape, pose, q, settings, object_offset)
    planned = scene.object_pose()

    def report(sq=None, pushed=(), contacts=None, finite=True) -> HoldReport:
        return HoldReport(start, sq, tuple(pushed), contacts, com, read, settings.limits, finite)

    if stop_early and report().reasons:
        return report()
    reach = _fingers_within(hand, HandVolume(hand), nearest_distances(scene, 0.01),
                            settings.squeeze_reach_m)
    squeezing = np.isin(hand.finger_names, reach)
    sq = squeeze(scene, hand, pose, q, normals_W, squeezing, settings, planned)
    contacts = simulated_contacts(scene, settings.contact.friction)
    if stop_early and report(sq).reasons:
        return report(sq, (), contacts)
    done = pushes(scene, settings, planned, stop_early)
    finite = bool(np.all(np.isfinite(scene.data.qpos)))
    return report(sq, done, contacts, finite)
