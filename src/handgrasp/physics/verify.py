"""Verify a grasp: a hold protocol (ours, :mod:`.hold`, by default; or DexGraspBench's,
:mod:`.dexgraspbench`), the quality of the simulated and of the planned grasp, and, optionally,
the share of passes when the object is not where it was planned.

Our protocol is a function ``(case, settings, object_offset) -> HoldReport``
(:func:`ours_protocol`): :class:`HoldCase` holds the result document's hand, posture, object and
squeeze normals, read once. :func:`verify` returns the report document of :mod:`.report`.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

from ..hand import FINGER_NAMES, Hand
from ..hand.parts import finger_of
from ..hand.volume import PART_NAMES
from ..objects.shape import Shape
from ..scenarios.result_file import angles_of, contacts_of, hand_of, pose_of
from ..util.progress import tracked
from ..util.validation import InputError, nonnegative_float, positive_int
from .dexgraspbench import DexGraspBenchSettings
from .dexgraspbench_report import POSES, dexgraspbench_report
from .hold import HoldSettings, hold_test
from .hold_report import HoldReport
from .hold_scene import object_key
from .quality import Quality, grasp_quality
from .report import FORMAT, report_document
from .squeeze import squeeze_normals

T = TypeVar("T")


@dataclass(frozen=True)
class ObjectNoise:
    """Sensing error on the object's side: the object is displaced by ``position_m`` in a
    random direction and turned by ``rotation_deg`` about a random axis through its origin
    (both exactly that size), from where the grasp was planned."""

    position_m: float
    rotation_deg: float

    @classmethod
    def parse(cls, text: str) -> ObjectNoise:
        """``"3mm,5deg"`` (units mm or m, deg or rad)."""
        parts = [t.strip() for t in str(text).split(",")]
        if len(parts) != 2:
            raise InputError(f"object noise must be like 3mm,5deg, got {text!r}")
        pos, rot = parts
        scale = {"mm": 1e-3, "m": 1.0}
        for unit, k in scale.items():
            if pos.endswith(unit) and pos[: -len(unit)].replace(".", "", 1).isdigit():
                position = float(pos[: -len(unit)]) * k
                break
        else:
            raise InputError(f"object noise position must be like 3mm, got {pos!r}")
        if rot.endswith("deg") and rot[:-3].replace(".", "", 1).isdigit():
            rotation = float(rot[:-3])
        elif rot.endswith("rad") and rot[:-3].replace(".", "", 1).isdigit():
            rotation = float(np.rad2deg(float(rot[:-3])))
        else:
            raise InputError(f"object noise rotation must be like 5deg, got {rot!r}")
        return cls(nonnegative_float(position, "object noise position"),
                   nonnegative_float(rotation, "object noise rotation"))

    def draw(self, rng: np.random.Generator) -> NDArray[np.float64]:
        """One offset (6,): a translation (metres) and a rotation vector (radians)."""
        d, a = rng.normal(size=3), rng.normal(size=3)
        d /= np.linalg.norm(d)
        a /= np.linalg.norm(a)
        return np.r_[self.position_m * d, np.deg2rad(self.rotation_deg) * a]

    def to_json(self) -> dict[str, float]:
        return {"position_m": self.position_m, "rotation_deg": self.rotation_deg}


@dataclass(frozen=True)
class HoldCase:
    """What a hold protocol needs of a result document: the hand at its pose (6,) and posture
    (5, 4), the object's description and shape, the planned contacts (n, 3) and outward
    normals (n, 3) of the involved fingers, and the normals (5, 3) the fingers squeeze
    along."""

    hand: Hand
    pose: NDArray[np.float64]
    q: NDArray[np.float64]
    spec: dict[str, object]
    shape: Shape
    base_dir: Path
    contacts: NDArray[np.float64]
    normals: NDArray[np.float64]
    squeeze_normals: NDArray[np.float64]
    cache_dir: Path | None = None


#: Mesh objects a process keeps loaded (their signed-distance grids read once).
SHAPE_CACHE_SIZE = 4
_SHAPES: OrderedDict[tuple, Shape] = OrderedDict()
#: The lock of this module's caches: the threads of one process (a Dask worker's) share them.
_CACHE_LOCK = threading.Lock()


def _cached(cache: OrderedDict, key: Hashable, size: int, make: Callable[[], T]) -> T:
    """``cache[key]``, made by ``make()`` when missing; the ``size`` most recently used
    kept."""
    with _CACHE_LOCK:
        value = cache.get(key)
    if value is None:
        value = make()
    with _CACHE_LOCK:
        cache[key] = value
        cache.move_to_end(key)
        while len(cache) > size:
            cache.popitem(last=False)
    return value


def loaded_object(spec: object, base_dir: Path, cache_dir: Path | None = None) -> Shape:
    """:func:`~handgrasp.objects.load_object`, once per process for a mesh object (the last
    :data:`SHAPE_CACHE_SIZE` kept: the mug's grid takes some 30 ms to read from the disk
    cache); primitives are built every time."""
    from ..objects import load_object

    if not (isinstance(spec, dict) and spec.get("shape") == "mesh"
            and isinstance(spec.get("path"), str)):
        return load_object(spec, base_dir, cache_dir)
    key = (*object_key(spec, base_dir), str(base_dir), None if cache_dir is None
           else str(cache_dir))
    return _cached(_SHAPES, key, SHAPE_CACHE_SIZE,
                   lambda: load_object(spec, base_dir, cache_dir))


def case_of(doc: dict[str, object], base_dir: Path, cache_dir: Path | None = None) -> HoldCase:
    """The :class:`HoldCase` of a checked result document with an object."""
    if not doc.get("object"):
        raise InputError("the result has no object to verify against (solve a contacts file "
                         "with an 'object', or a scenario with one)")
    hand = hand_of(doc)
    pose, q = pose_of(doc), angles_of(doc["joint_angles_deg"])
    shape = loaded_object(doc["object"], base_dir, cache_dir)
    contacts, normals, fingers = contacts_of(doc)
    if normals is None:
        normals = shape.normal(contacts)
    n5, involved = np.zeros((5, 3)), np.zeros(5, bool)
    for name, n in zip(fingers, normals, strict=True):  # the squeeze pushes fingertips: a
        f = name if name in FINGER_NAMES else None  # distal phalanx's contact gives its
        if name in PART_NAMES and name.endswith("_3"):  # finger's normal; other parts' and
            f = finger_of(name)  # fingers take the normal nearest their tips
        if f is not None:
            n5[FINGER_NAMES.index(f)], involved[FINGER_NAMES.index(f)] = n, True
    n5 = squeeze_normals(shape, hand, pose, q, n5, involved)
    return HoldCase(hand, pose, q, doc["object"], shape, base_dir, np.asarray(contacts, float),
                    np.asarray(normals, float), n5, cache_dir)


#: The hold tests ``verify`` runs: ours (:mod:`.hold`, the default) and DexGraspBench's.
PROTOCOLS = ("ours", "dexgraspbench")


def ours_protocol(case: HoldCase, settings: HoldSettings,
                  object_offset: NDArray[np.float64] | None = None) -> HoldReport:
    """Our hold test (:func:`.hold.hold_test`) of a case."""
    return hold_test(case.hand, case.pose, case.q, case.spec, case.shape, case.base_dir,
                     case.squeeze_normals, settings, object_offset, case.cache_dir)


def planned_centre_of_mass(case: HoldCase, settings: HoldSettings) -> NDArray[np.float64]:
    """The object's centre of mass at its planned pose (W), as MuJoCo compiles it."""
    import mujoco

    from .hold_scene import build_scene

    scene = build_scene(case.hand, case.pose, case.spec, case.base_dir, settings,
                        case.cache_dir)
    mujoco.mj_forward(scene.model, scene.data)
    return scene.data.xipos[scene.body].copy()


def torque_scale(shape: Shape, centre_of_mass: NDArray) -> float:
    """The length ε's torques are divided by: the radius of a sphere about the centre of mass
    that holds the object (its bounding sphere's radius plus the distance of the centre of
    mass from that sphere's centre), metres."""
    c, r = shape.bounding_sphere()
    return float(r + np.linalg.norm(np.asarray(centre_of_mass, float) - c))


def contact_quality(points: NDArray, normals: NDArray, friction: float, centre: NDArray,
                    scale: float, merge_m: float = 5e-4) -> Quality:
    """Force closure and ε of contacts (n, 3) with outward normals (n, 3); contacts within
    ``merge_m`` of another with the same normal (within 1e-3) are counted once (MuJoCo gives
    several at one place). No contacts: ε 0, no force closure."""
    p, n = np.asarray(points, float).reshape(-1, 3), np.asarray(normals, float).reshape(-1, 3)
    keep: list[int] = []
    for i in range(len(p)):
        if not any(np.linalg.norm(p[i] - p[j]) < merge_m and np.linalg.norm(n[i] - n[j]) < 1e-3
                   for j in keep):
            keep.append(i)
    if not keep:
        return Quality(force_closure=False, epsilon=0.0)
    return grasp_quality(p[keep], n[keep], friction=friction, centre=centre, radius=scale)


def _quality_json(q: Quality, friction: float, scale: float, **extra: object) -> dict[str, object]:
    return {"force_closure": bool(q.force_closure), "epsilon": float(q.epsilon), **extra,
            "friction": friction, "torque_scale_m": scale}


#: The planned qualities a process keeps: the seeds of a batch's contact set share their
#: planned contacts, friction and centre of mass, so their planned quality is one hull.
PLANNED_CACHE_SIZE = 64
_PLANNED: OrderedDict[bytes, Quality] = OrderedDict()


def planned_contact_quality(points: NDArray, normals: NDArray, friction: float,
                            centre: NDArray, scale: float) -> Quality:
    """:func:`contact_quality` of planned contacts, computed once per process for the same
    contacts (n, 3), normals (n, 3), friction, centre (3,) and scale (the last
    :data:`PLANNED_CACHE_SIZE` kept)."""
    arrays = [np.ascontiguousarray(a, float) for a in (points, normals, centre)]
    key = b"|".join([str(arrays[0].shape).encode(), *(a.tobytes() for a in arrays),
                     np.array([friction, scale], float).tobytes()])
    return _cached(_PLANNED, key, PLANNED_CACHE_SIZE,
                   lambda: contact_quality(arrays[0], arrays[1], friction, arrays[2], scale))


def planned_quality(case: HoldCase, friction: float, com: NDArray) -> dict[str, object]:
    """The planned contacts' force closure and ε, torques about the centre of mass ``com``
    (W) divided by :func:`torque_scale`."""
    scale = torque_scale(case.shape, com)
    q = planned_contact_quality(case.contacts, case.normals, friction, com, scale)
    return _quality_json(q, friction, scale)


def qualities(case: HoldCase, hold: HoldReport,
              friction: float) -> tuple[dict[str, object], dict[str, object]]:
    """The simulated grasp's quality (MuJoCo's contacts after the squeeze, torques about the
    object's centre of mass then) and the planned contacts' (about the centre of mass at the
    planned pose), with the same torque scale."""
    com = hold.planned_centre_of_mass_m
    scale = torque_scale(case.shape, com)
    c = hold.contacts
    sim = (Quality(False, 0.0) if c is None else
           contact_quality(c.points_m, c.normals, c.friction, c.centre_of_mass_m, scale))
    n = 0 if c is None else len(c.points_m)
    return (_quality_json(sim, friction, scale, contacts=n),
            planned_quality(case, friction, com))


def simulated_grasp_type(doc: dict[str, object], shape,
                         touching: list[str]) -> dict[str, str | None]:
    """The grasp type asked for (a whole-hand result's ``grasp_type.requested``, else None)
    and the type the simulated grasp makes: the parts MuJoCo finds touching after the
    squeeze, the faces the result's ``part_contacts`` give them (``pad`` without), the
    thumb's CMC abduction and the object's class and size (docs/grasp_types.md)."""
    from ..scenarios.grasp_classify import GraspObservation, classify, object_class

    spec = dict(doc["object"])
    if spec.get("shape") == "mesh":
        spec["extent_m"] = float(np.min(shape.surface_mesh().extents))
    cls, size = object_class(spec)
    sides = {p: (doc.get("part_contacts") or {}).get(p, {}).get("side", "pad") for p in touching}
    obs = GraspObservation(frozenset(touching), float(doc["joint_angles_deg"]["thumb"][0]), cls,
                           size, sides)
    return {"requested": (doc.get("grasp_type") or {}).get("requested"),
            "classified": classify(obs)}


def verify(doc: dict[str, object], base_dir: Path, settings: HoldSettings | None = None,
           object_noise: ObjectNoise | None = None, trials: int = 0,
           rng: np.random.Generator | None = None, cache_dir: Path | None = None,
           progress: bool = False, protocol: str = "ours",
           poses: str = "scale") -> dict[str, object]:
    """The verify report of a checked result document with an object (:mod:`.report`); with
    ``protocol="dexgraspbench"`` under DexGraspBench's protocol (:mod:`.dexgraspbench`), the
    grasp's pre-grasp and squeeze by DexGraspBench's rule (``poses="scale"``) or our own
    (``"normals"``).

    With ``object_noise``, ``trials`` more hold tests with the object displaced by offsets
    drawn from ``rng``; their ``passed`` judges the motion and finiteness rules only (the
    starting penetration is the plan's, judged once on the undisplaced object)."""
    if protocol not in PROTOCOLS:
        raise InputError(f"unknown protocol {protocol!r}: use one of {', '.join(PROTOCOLS)}")
    if protocol == "ours" and poses != "scale":
        raise InputError("--poses works with --protocol dexgraspbench only")
    settings = settings or HoldSettings()
    if protocol == "dexgraspbench":
        if object_noise is not None:
            raise InputError("--object-noise works with --protocol ours only")
        if poses not in POSES:
            raise InputError(f"unknown poses {poses!r}: use one of {', '.join(POSES)}")
        case = case_of(doc, base_dir, cache_dir)
        dgb = DexGraspBenchSettings()
        planned = planned_quality(case, dgb.friction[0], planned_centre_of_mass(case, settings))
        return {"format": FORMAT, **dexgraspbench_report(doc, base_dir, planned, dgb,
                                                         cache_dir=cache_dir, poses=poses)}
    case = case_of(doc, base_dir, cache_dir)
    run = ours_protocol
    base = run(case, settings, None)
    sim, planned = qualities(case, base, settings.contact.friction)
    robustness = None
    if object_noise is not None:
        trials = positive_int(trials, "trials")
        if not isinstance(rng, np.random.Generator):
            raise InputError("robustness trials need a numpy.random.Generator")
        offsets = [object_noise.draw(rng) for _ in range(trials)]
        passed = [_moves_within(run(case, settings, o))
                  for o in tracked(offsets, progress, "robustness", "trial")]
        robustness = {"trials": trials, "passed_share": float(np.mean(passed)),
                      "object_noise": object_noise.to_json(), "passed": passed}
    touching = base.squeeze.touching_parts if base.squeeze is not None else ()
    return report_document(base, sim, planned, robustness,
                           simulated_grasp_type(doc, case.shape, list(touching)))


def _moves_within(hold: HoldReport) -> bool:
    """The motion and finiteness rules of a hold report (not the starting penetration)."""
    moves = [p.movement for p in hold.pushes]
    if hold.squeeze is not None:
        moves.append(hold.squeeze.movement)
    return bool(hold.finite and len(hold.pushes) > 0
                and all(m.within(hold.limits) for m in moves))
