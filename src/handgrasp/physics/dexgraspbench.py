"""DexGraspBench's hold test (``verify --protocol dexgraspbench``): our own implementation, with
the ``mujoco`` package, of the simulation test of DexGraspBench (the benchmark of BODex, Chen
et al., ICRA 2025), as its code stands on main at commit 1e7a5a6 (github.com/JYChen18/
DexGraspBench, 5 June 2025). File and line references below are to that commit; the side-by-
side comparison with our own test (:mod:`.hold`) is in docs/dexgraspbench.md.

1. **Scene** (``src/util/hand_util.py``). Timestep 4 ms (line 33), implicit-fast (34), gravity
   off (35), elliptic cones, 2 noslip iterations, impratio 10 (171-173); every geom has
   friction [0.6, 0.02] (``config/task/eval.yaml`` line 3) and condim 4 (174-176); the hand's
   geoms solref [0.005, 1], solimp [0.5, 0.99, 1e-4] (110-111). The hand's root is a free body
   tied to a mocap body by a weld (118-128: solimp [0.9, 0.95, 0.001, 0.5, 2], torque scale
   1); its joints are driven by the hand's own position servos. The object is a free body of
   0.1 kg (``eval.yaml`` line 2; ``src/task/eval_func/base.py`` 26-32).
2. **Poses.** Pre-grasp, grasp, squeeze. A grasp that comes without the other two gets them
   from the rule of DexGraspBench's converters for such methods (its ``baseline`` branch,
   ``src/task/convert_format.py`` 90-94 and 131-135, for DexGraspNet and FRoGGeR): the wrist
   kept, every joint angle times 0.9 (pre-grasp) and 1.1 (squeeze).
3. **Penetration** (``base.py`` 104-124). At the pre-grasp pose, a hand-object or hand-hand
   penetration over 1 cm (``eval.yaml`` line 9) fails the grasp outright.
4. **Closing** (``src/task/eval_func/fc_mocap.py`` 25-42; ``hand_util.py`` 274-289). From the
   pre-grasp pose, the servo targets go to the grasp in 10 even steps of 10 simulation steps
   (0.4 s), then to the squeeze the same way.
5. **Pushes** (``fc_mocap.py`` 13-64). A force of 10 m (1 N for 100 g) at the object's centre
   of mass along -x, +x, -y, +y, -z, +z (W's axes), each after its own closing from the
   start, for 2 s, checked every 0.2 s (10 x 50 steps).
6. **Success** (``base.py`` 126-139, ``eval.yaml`` 10-11). At every check the object is within
   5 cm and 15° of its pose before the hand closed (``src/util/rot_util.py`` 46-55).

Where we had to choose (each is in the report's ``settings.choices``): our hand is driven by
the servos of the exported hand (:class:`~handgrasp.hand.drive.HandDrive`, the Shadow hand's
gains) and, like DexGraspBench's Shadow hand, without a ``ctrlrange``, so a squeeze target past
a joint limit is sent as is; our capsules do not collide with each other in MuJoCo (the palm's
capsules and the fingers' proximal segments overlap by design), so the hand-hand penetration
is our capsules' own (:meth:`~handgrasp.hand.volume.HandVolume.self_penetration`); the object's
inertia is that of its whole mesh (DexGraspBench: of its convex pieces); the six pushes all run
(DexGraspBench stops at the first that fails: the verdict is the same), each from the state
after one closing (MuJoCo is deterministic, so that is the replay from the start, to the bit).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..hand import Hand
from ..hand.drive import HandDrive, actuator_element, add_joint_dynamics
from ..hand.export import fmt, vec
from ..hand.mjcf import hand_mjcf, to_text
from ..hand.volume import HandVolume
from ..util.rotations import matrix_from_euler_xyz, quaternion_wxyz_from_matrix
from .scene import ContactSettings, object_body

COMMIT = "1e7a5a6"
#: The pushes' directions in DexGraspBench's order (``fc_mocap.py`` 13-22).
DIRECTIONS = {"-x": (-1, 0, 0), "+x": (1, 0, 0), "-y": (0, -1, 0), "+y": (0, 1, 0),
              "-z": (0, 0, -1), "+z": (0, 0, 1)}
CHOICES = (
    "pre-grasp and squeeze (poses 'scale', the default): joint angles x0.9 and x1.1, wrist "
    "kept (the baseline branch's converters for grasp-only methods); poses 'normals': our "
    "own, as main takes them from a method that supplies them",
    "hand servos: the exported hand's (kp 5 N m/rad, damping 0.05, armature 2e-4, as "
    "DexGraspBench's Shadow hand; torque limits 40 N x the joint's reach), no ctrlrange",
    "hand-hand penetration: our capsules' own (they do not collide with each other in MuJoCo)",
    "object inertia: of its whole mesh at uniform density (DexGraspBench: its convex pieces)",
    "all six pushes run, each from the state after one closing (identical to replaying it)",
)


@dataclass(frozen=True)
class DexGraspBenchSettings:
    """DexGraspBench's numbers (commit 1e7a5a6; the module's docstring cites each)."""

    timestep_s: float = 0.004
    mass_kg: float = 0.1
    friction: tuple[float, float] = (0.6, 0.02)
    hand_solref: tuple[float, float] = (0.005, 1.0)
    hand_solimp: tuple[float, float, float] = (0.5, 0.99, 1e-4)
    weld_solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)
    pregrasp_scale: float = 0.9
    squeeze_scale: float = 1.1
    interp_steps: int = 10
    steps_per_interp: int = 10
    push_per_kg_n: float = 10.0
    checks: int = 10
    steps_per_check: int = 50
    max_penetration_m: float = 0.01
    max_displacement_m: float = 0.05
    max_rotation_deg: float = 15.0

    def __post_init__(self) -> None:
        for name in ("timestep_s", "mass_kg", "pregrasp_scale", "squeeze_scale",
                     "push_per_kg_n", "max_penetration_m", "max_displacement_m",
                     "max_rotation_deg"):
            if not float(getattr(self, name)) > 0:
                raise ValueError(f"{name} must be positive")
        for name in ("interp_steps", "steps_per_interp", "checks", "steps_per_check"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be at least 1")

    @property
    def push_n(self) -> float:
        return self.push_per_kg_n * self.mass_kg

    def to_json(self) -> dict[str, object]:
        return {**asdict(self), "push_n": self.push_n, "gravity": "off", "commit": COMMIT,
                "choices": list(CHOICES)}


def _hand_contacts(root: ET.Element, settings: DexGraspBenchSettings) -> None:
    col = root.find("default/default/default[@class='collision']/geom")
    assert col is not None
    col.attrib.update(condim="4", friction=f"{vec(np.asarray(settings.friction))} 0.0001",
                      solref=vec(np.asarray(settings.hand_solref)),
                      solimp=vec(np.asarray(settings.hand_solimp)))


def dexgraspbench_scene(hand: Hand, pose: NDArray, spec: dict[str, object], base_dir: Path,
                        settings: DexGraspBenchSettings, drive: HandDrive | None = None,
                        cache_dir: Path | None = None) -> tuple[ET.Element, dict[str, bytes]]:
    """DexGraspBench's scene: the palm a free body (joint ``hand_free``) welded to the mocap
    body ``hand_mocap`` at ``pose``, the hand's servos on its 20 joints (named like them), the
    object free (joint ``object_free``). Returns the tree and the mesh files (assets)."""
    drive = drive or HandDrive()
    root = hand_mjcf(hand, wrist_joints=False, pose=pose, model="handgrasp_dexgraspbench")
    root.find("option").attrib.update(  # type: ignore[union-attr]
        timestep=fmt(settings.timestep_s), integrator="implicitfast", cone="elliptic",
        impratio="10", noslip_iterations="2")
    add_joint_dynamics(root, drive)
    _hand_contacts(root, settings)
    world = root.find("worldbody")
    palm = world.find("body[@name='palm']")  # type: ignore[union-attr]
    palm.insert(0, ET.Element("freejoint", name="hand_free"))  # type: ignore[union-attr]
    quat = quaternion_wxyz_from_matrix(matrix_from_euler_xyz(np.asarray(pose[3:], float)))
    ET.SubElement(world, "body", name="hand_mocap", mocap="true", pos=vec(pose[:3]),  # type: ignore[arg-type]
                  quat=vec(quat))
    contact = ContactSettings(friction=settings.friction[0],
                              torsional_friction=settings.friction[1], rolling_friction=1e-4)
    obj, asset, files = object_body(spec, base_dir, free=True, mass_kg=settings.mass_kg,
                                    contact=contact, cache_dir=cache_dir)
    for geom in obj.iter("geom"):
        geom.set("priority", "0")  # DexGraspBench's geoms share a priority: MuJoCo mixes them
    if asset is not None:
        root.insert(3, asset)
    world.append(obj)  # type: ignore[union-attr]
    eq = ET.SubElement(root, "equality")
    ET.SubElement(eq, "weld", name="hand_weld", body1="hand_mocap", body2="palm",
                  relpose="0 0 0 1 0 0 0", torquescale="1",
                  solimp=vec(np.asarray(settings.weld_solimp)))
    root.append(actuator_element(hand, drive, wrist=False, clamp_ctrl=False))
    return root, files


def _rotation_deg(q0: NDArray, q1: NDArray) -> float:
    """Angle of the rotation between two unit quaternions (w first), degrees."""
    return float(np.rad2deg(2 * np.arccos(min(1.0, abs(float(np.dot(q0, q1)))))))


class _Sim:
    """One scene in MuJoCo, with the object's pose read against its pose before closing."""

    def __init__(self, root: ET.Element, files: dict[str, bytes], hand: Hand,
                 settings: DexGraspBenchSettings) -> None:
        import mujoco

        self.mj, self.settings = mujoco, settings
        self.model = mujoco.MjModel.from_xml_string(to_text(root), assets=files)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.obj = m.body("object").id
        self.adr = int(m.jnt_qposadr[m.joint("object_free").id])
        names = [f"{f}_{j}" for f in hand.finger_names for j in range(1, 5)]
        self.finger_adr = np.array([m.jnt_qposadr[m.joint(n).id] for n in names])
        self.act = np.array([m.actuator(n).id for n in names])
        obj_geoms = {g for g in range(m.ngeom) if m.geom_bodyid[g] == self.obj}
        self.is_object = np.zeros(m.ngeom, bool)
        self.is_object[list(obj_geoms)] = True
        self.start = self.data.qpos[self.adr:self.adr + 7].copy()

    def reset(self, q: NDArray) -> None:
        """The pre-closing state: the planned poses, the joints at ``q`` and their targets."""
        self.mj.mj_resetData(self.model, self.data)
        self.data.qpos[self.finger_adr] = np.ravel(q)
        self.data.ctrl[self.act] = np.ravel(q)
        self.mj.mj_forward(self.model, self.data)

    def penetration(self) -> float:
        """Deepest hand-object penetration MuJoCo finds (metres, >= 0)."""
        d = self.data
        depth = [-c.dist for c in d.contact[:d.ncon]
                 if self.is_object[c.geom1] != self.is_object[c.geom2]]
        return max([0.0, *depth])

    def moved(self) -> tuple[float, float]:
        now = self.data.qpos[self.adr:self.adr + 7]
        return (float(np.linalg.norm(now[:3] - self.start[:3])),
                _rotation_deg(self.start[3:], now[3:]))

    def interpolate(self, q0: NDArray, q1: NDArray) -> None:
        s = self.settings
        for k in range(1, s.interp_steps + 1):
            self.data.ctrl[self.act] = np.ravel(q0 + k / s.interp_steps * (q1 - q0))
            self.mj.mj_forward(self.model, self.data)
            for _ in range(s.steps_per_interp):
                self.mj.mj_step(self.model, self.data)

    def close(self, q_pre: NDArray, q: NDArray, q_squeeze: NDArray) -> None:
        """Step 4: from the pre-closing state at ``q_pre``, the servo targets to the grasp
        ``q``, then to the squeeze ``q_squeeze``."""
        self.reset(q_pre)
        self.interpolate(q_pre, q)
        self.interpolate(q, q_squeeze)

    def push(self, direction: NDArray) -> tuple[float, float, bool]:
        """The push of one direction from the current state: the worst displacement and turn
        over the checks up to the first outside the limits, and whether there was none."""
        s = self.settings
        self.data.xfrc_applied[:] = 0.0
        self.data.xfrc_applied[self.obj, :3] = s.push_n * direction
        worst_d = worst_r = 0.0
        for _ in range(s.checks):
            for _ in range(s.steps_per_check):
                self.mj.mj_step(self.model, self.data)
            disp, rot = self.moved()
            finite = bool(np.all(np.isfinite(self.data.qpos)))
            disp, rot = (disp, rot) if finite else (np.inf, np.inf)
            worst_d, worst_r = max(worst_d, disp), max(worst_r, rot)
            if not (disp < s.max_displacement_m and rot < s.max_rotation_deg):
                return worst_d, worst_r, False  # DexGraspBench stops here (fc_mocap.py 61)
        return worst_d, worst_r, True

    def state(self) -> NDArray[np.float64]:
        spec = self.mj.mjtState.mjSTATE_INTEGRATION
        out = np.empty(self.mj.mj_stateSize(self.model, spec))
        self.mj.mj_getState(self.model, self.data, out, spec)
        return out

    def restore(self, state: NDArray) -> None:
        self.mj.mj_setState(self.model, self.data, state, self.mj.mjtState.mjSTATE_INTEGRATION)


def dexgraspbench_hold(hand: Hand, pose: NDArray, q: NDArray, spec: dict[str, object],
                       base_dir: Path, settings: DexGraspBenchSettings | None = None,
                       drive: HandDrive | None = None, cache_dir: Path | None = None,
                       stop_early: bool = False, replay: bool = False,
                       q_pre: NDArray | None = None,
                       q_squeeze: NDArray | None = None) -> dict[str, object]:
    """DexGraspBench's hold test of one grasp (the module's steps 1-6).

    Parameters
    ----------
    hand : Hand
    pose : array (6,), metres and radians; q : array (5, 4), radians (the grasp)
    spec : dict
        The object's document (docs/formats.md), already checked.
    base_dir : Path
        Folder of a relative mesh path.
    stop_early : bool
        Stop at the first push that fails, as DexGraspBench does (``directions`` then lists
        the pushes run).
    replay : bool
        Close the hand again from the start for every push, as DexGraspBench does, instead of
        restoring the state after one closing (the same numbers; for the test that says so).
    q_pre, q_squeeze : arrays (5, 4), optional
        The pre-grasp and squeeze postures, when the grasp comes with its own (as BODex's
        do); default: ``q`` times :attr:`DexGraspBenchSettings.pregrasp_scale` and
        :attr:`~DexGraspBenchSettings.squeeze_scale`.

    Returns
    -------
    dict
        ``passed``, ``reasons`` (one short string per failed rule), ``directions`` (of
        ``direction``, ``force_n``, ``displacement_m``, ``rotation_deg``: the worst over the
        checks, up to the first that fails, ``passed``), ``squeeze`` (``displacement_m``,
        ``rotation_deg`` after the closing, from the pose before it), ``pregrasp``
        (``penetration_m``, ``self_penetration_m``).
    """
    s = settings or DexGraspBenchSettings()
    q = np.asarray(q, float)
    q_pre = s.pregrasp_scale * q if q_pre is None else np.asarray(q_pre, float)
    q_squeeze = s.squeeze_scale * q if q_squeeze is None else np.asarray(q_squeeze, float)
    sim = _Sim(*dexgraspbench_scene(hand, pose, spec, base_dir, s, drive, cache_dir), hand, s)
    pre, reasons = _pregrasp(sim, hand, pose, q_pre, s)
    out: dict[str, object] = {"passed": False, "reasons": reasons, "directions": [],
                              "squeeze": None, "pregrasp": pre}
    if reasons:
        return out
    sim.close(q_pre, q, q_squeeze)
    disp, rot = sim.moved()
    out["squeeze"] = {"displacement_m": disp, "rotation_deg": rot}
    out["directions"] = _pushes(sim, (q_pre, q, q_squeeze), s, reasons, replay, stop_early)
    out["passed"] = not reasons
    return out


def _pushes(sim: _Sim, postures: tuple[NDArray, NDArray, NDArray], s: DexGraspBenchSettings,
            reasons: list[str], replay: bool, stop_early: bool) -> list[dict[str, object]]:
    """Steps 5-6 from the closed hand: each push from the state after the closing (or, with
    ``replay``, after closing again through ``postures``), its worst movement and verdict;
    the reason of each that fails is appended to ``reasons``."""
    closed, out = sim.state(), []
    for label, direction in DIRECTIONS.items():
        if replay:
            sim.close(*postures)
        else:
            sim.restore(closed)
        d = np.asarray(direction, float)
        disp, rot, ok = sim.push(d)
        out.append({"direction": label, "force_n": (s.push_n * d).tolist(),
                    "displacement_m": disp, "rotation_deg": rot, "passed": ok})
        if not ok:
            reasons.append(_push_failure(label, disp, rot, s))
            if stop_early:
                break
    return out


def _pregrasp(sim: _Sim, hand: Hand, pose: NDArray, q_pre: NDArray,
              s: DexGraspBenchSettings) -> tuple[dict[str, float], list[str]]:
    """Step 3 at the pre-grasp posture ``q_pre``: the hand-object penetration MuJoCo finds and
    the deepest overlap of our capsules (metres), and a reason for each over the limit."""
    sim.reset(q_pre)
    volume = HandVolume(hand)
    pre = {"penetration_m": sim.penetration(),
           "self_penetration_m": float(volume.self_penetration(
               volume.capsules_world(pose, q_pre)).max(initial=0.0))}
    reasons = [f"pre-grasp {label} {1e3 * pre[key]:.1f} mm > {1e3 * s.max_penetration_m:.0f} mm"
               for key, label in (("penetration_m", "penetration"),
                                  ("self_penetration_m", "self-penetration"))
               if pre[key] > s.max_penetration_m]
    return pre, reasons


def _push_failure(label: str, disp: float, rot: float, s: DexGraspBenchSettings) -> str:
    """The reason a push failed: how far it moved or turned the object past the limits."""
    what = []
    if not disp < s.max_displacement_m:
        what.append(f"moved {1e3 * disp:.1f} mm > {1e3 * s.max_displacement_m:.0f} mm")
    if not rot < s.max_rotation_deg:
        what.append(f"turned {rot:.1f} deg > {s.max_rotation_deg:.0f} deg")
    return f"push {label}: " + ", ".join(what)
