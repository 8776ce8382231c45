"""The hand as MJCF (MuJoCo), built as an element tree.

The document follows MuJoCo Menagerie's layout for hands: joint ranges and the geom classes in
``<default>`` (class ``handgrasp`` with the children ``visual``, ``collision``, the wrist
classes and one class per finger joint role), the hand in nested bodies below. Geometry:

* collision (class ``collision``, ``contype=1 conaffinity=0``: the hand collides with objects
  of ``conaffinity=1``, never with itself): the capsules of :mod:`.volume`, one per finger
  segment (``<finger>_segment1..3``) and one per metacarpal (``<finger>_metacarpal``);
* visual only (class ``visual``): the palm box ``palm`` between the wrist and the MCPs.

Every link carries the mass and inertia of its capsules at a hand's density
(:mod:`.inertia`). With a :class:`~.drive.HandDrive` the tree also has a position servo per
joint, joint damping and armature, and the options of a scene MuJoCo's ``simulate`` runs as it
is (gravity on, 2 ms implicit-fast steps, elliptic friction cones); without one (the hold
test's scenes, which add their own servos) gravity is off.

:func:`hand_mjcf` returns the tree, so that scenes (an object, actuators, a keyframe) are
composed as data; :func:`mjcf_string` the exported hand (with its drive) as text.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
from numpy.typing import NDArray

from ..util.rotations import matrix_from_euler_xyz, quaternion_wxyz_from_matrix
from .drive import HandDrive, actuator_element, add_joint_dynamics
from .export import AXES, SKIN_RGBA, WRIST_JOINTS, WRIST_SLIDE_RANGE_M, fmt, palm_box, vec
from .inertia import Inertial, capsule_inertial, combine, sphere_inertial
from .model import Hand
from .volume import HandVolume

#: Joint-role classes (joints 1..4) of the thumb and of the other fingers.
THUMB_JOINT_CLASSES = ("thumb_cmc_abduction", "thumb_cmc_flexion", "thumb_mcp", "thumb_ip")
FINGER_JOINT_CLASSES = ("finger_mcp_abduction", "finger_mcp_flexion", "finger_pip", "finger_dip")
#: The massless bodies between the wrist's joints (a user sets the wrist's qpos directly).
_WRIST_INERTIAL = {"pos": "0 0 0", "mass": "1e-6", "diaginertia": "1e-12 1e-12 1e-12"}


def _inertial(parent: ET.Element, link: Inertial) -> None:
    ET.SubElement(parent, "inertial", pos=vec(link.com_m), mass=fmt(link.mass_kg),
                  fullinertia=vec(link.full_inertia()))


def joint_class(hand: Hand, f: int, j: int) -> str:
    """The default class holding the range of joint ``j`` (0-based) of finger ``f``."""
    return (THUMB_JOINT_CLASSES if f == 0 else FINGER_JOINT_CLASSES)[j]


def _defaults(root: ET.Element, hand: Hand) -> None:
    default = ET.SubElement(root, "default")
    main = ET.SubElement(default, "default", {"class": "handgrasp"})
    ET.SubElement(main, "geom", rgba=vec(SKIN_RGBA), contype="0", conaffinity="0")
    ET.SubElement(main, "site", size="0.003", rgba="0.2 0.2 0.2 1")
    vis = ET.SubElement(main, "default", {"class": "visual"})
    ET.SubElement(vis, "geom", contype="0", conaffinity="0", group="1")
    col = ET.SubElement(main, "default", {"class": "collision"})
    ET.SubElement(col, "geom", type="capsule", contype="1", conaffinity="0", group="0")
    slide = ET.SubElement(main, "default", {"class": "wrist_slide"})
    ET.SubElement(slide, "joint", type="slide",
                  range=f"{fmt(-WRIST_SLIDE_RANGE_M)} {fmt(WRIST_SLIDE_RANGE_M)}")
    hinge = ET.SubElement(main, "default", {"class": "wrist_hinge"})
    ET.SubElement(hinge, "joint", type="hinge", limited="false")
    for f in (0, 1):  # the thumb's joint roles, then those every other finger shares
        for j in range(4):
            lo, hi = hand.joint_limits[f, j]
            if f == 1 and not np.allclose(hand.joint_limits[1:, j], hand.joint_limits[1, j]):
                raise ValueError("the MJCF export assumes index..little share joint limits")
            axis = "0 0 1" if j == 0 else "0 1 0"
            cls = ET.SubElement(main, "default", {"class": joint_class(hand, f, j)})
            ET.SubElement(cls, "joint", type="hinge", axis=axis, range=f"{fmt(lo)} {fmt(hi)}")


def _finger(parent: ET.Element, hand: Hand, volume: HandVolume, f: int) -> None:
    name = hand.finger_names[f]
    R, p = hand.root2hand[f, :3, :3], hand.root2hand[f, :3, 3]
    lengths = hand.segment_lengths[f]
    body = ET.SubElement(parent, "body", name=f"{name}_root", pos=vec(p),
                         quat=vec(quaternion_wxyz_from_matrix(R)))
    ET.SubElement(body, "joint", {"name": f"{name}_1", "class": joint_class(hand, f, 0)})
    _inertial(body, sphere_inertial(np.zeros(3), volume.segment_radii[f, 0]))  # the knuckle
    offsets = (0.0, lengths[0], lengths[1])
    for k in range(3):
        body = ET.SubElement(body, "body", name=f"{name}_segment{k + 1}",
                             pos=f"{fmt(offsets[k])} 0 0")
        ET.SubElement(body, "joint", {"name": f"{name}_{k + 2}",
                                      "class": joint_class(hand, f, k + 1)})
        ET.SubElement(body, "geom", {
            "name": f"{name}_segment{k + 1}", "class": "collision",
            "fromto": f"0 0 0 {fmt(lengths[k])} 0 0",
            "size": fmt(volume.segment_radii[f, k])})
        _inertial(body, capsule_inertial(np.zeros(3), np.array([lengths[k], 0.0, 0.0]),
                                         volume.segment_radii[f, k]))
    ET.SubElement(body, "site", name=f"{name}_tip", pos=f"{fmt(lengths[2])} 0 0")


def hand_mjcf(
    hand: Hand, *, wrist_joints: bool = True, pose: NDArray | None = None,
    model: str = "handgrasp_hand", drive: HandDrive | None = None,
) -> ET.Element:
    """The hand as an MJCF element tree.

    Parameters
    ----------
    hand : Hand
    wrist_joints : bool
        With the six wrist joints ``wrist_*`` (``qpos`` = pose then joint angles); without them
        the palm is fixed in the world at ``pose`` and ``qpos`` is the 20 joint angles.
    pose : array, shape (6,), optional
        Metres and radians; the fixed palm's pose when ``wrist_joints`` is False.
    model : str
        The document's model name.
    drive : HandDrive, optional
        Servos on the joints (the wrist's too when ``wrist_joints``), joint damping and
        armature, gravity on; None: no servos, gravity off.
    """
    volume = HandVolume(hand)
    root = ET.Element("mujoco", model=model)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    if drive is None:
        ET.SubElement(root, "option", gravity="0 0 0")
    else:
        ET.SubElement(root, "option", timestep="0.002", integrator="implicitfast",
                      cone="elliptic", impratio="10")
    _defaults(root, hand)
    if drive is not None:
        add_joint_dynamics(root, drive)
    world = ET.SubElement(root, "worldbody")
    palm = _wrist_chain(world) if wrist_joints else _fixed_palm(world, pose)
    _palm(palm, hand, volume)
    for f in range(5):
        _finger(palm, hand, volume, f)
    if drive is not None:
        root.append(actuator_element(hand, drive, wrist=wrist_joints))
    return root


def _wrist_chain(world: ET.Element) -> ET.Element:
    """The six wrist joints ``wrist_*``, a body each, nested in the world; the last body is
    the palm (returned)."""
    parent = world
    for k, name in enumerate(WRIST_JOINTS):
        body_name = "palm" if name == "wrist_rz" else f"{name}_body"
        attrs = {"name": body_name}
        if k == 0:
            attrs["childclass"] = "handgrasp"
        parent = ET.SubElement(parent, "body", attrs)
        ET.SubElement(parent, "joint", {"name": name, "axis": AXES[k % 3],
                                        "class": "wrist_slide" if k < 3 else "wrist_hinge"})
        if body_name != "palm":
            ET.SubElement(parent, "inertial", _WRIST_INERTIAL)
    return parent


def _fixed_palm(world: ET.Element, pose: NDArray | None) -> ET.Element:
    """The palm fixed in the world at ``pose`` (metres and radians; default the origin)."""
    pose = np.zeros(6) if pose is None else np.asarray(pose, dtype=float)
    quat = quaternion_wxyz_from_matrix(matrix_from_euler_xyz(pose[3:]))
    return ET.SubElement(world, "body", name="palm", childclass="handgrasp",
                         pos=vec(pose[:3]), quat=vec(quat))


def _palm(palm: ET.Element, hand: Hand, volume: HandVolume) -> None:
    """The palm body's inertia (of its metacarpal capsules), its visual box, the ``wrist``
    site and the collision capsules of the four metacarpals."""
    _inertial(palm, combine([capsule_inertial(a, b, r)
                             for (a, b), r in zip(volume.palm_H, volume.radii[:4],
                                                  strict=True)]))
    centre, half = palm_box(hand)
    ET.SubElement(palm, "geom", {"name": "palm", "class": "visual", "type": "box",
                                 "pos": vec(centre), "size": vec(half)})
    ET.SubElement(palm, "site", name="wrist", pos="0 0 0", size="0.004")
    for i, finger in enumerate(hand.finger_names[1:], start=0):
        a, b = volume.palm_H[i]
        ET.SubElement(palm, "geom", {"name": f"{finger}_metacarpal", "class": "collision",
                                     "fromto": f"{vec(a)} {vec(b)}",
                                     "size": fmt(volume.radii[i])})


def to_text(root: ET.Element) -> str:
    """An element tree as indented XML text."""
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def mjcf_string(hand: Hand, drive: HandDrive | None = None) -> str:
    """The exported hand as an MJCF document (angles in radians): the six wrist joints and a
    servo on each of the 26 joints (``drive``, default :class:`HandDrive`)."""
    return to_text(hand_mjcf(hand, drive=drive or HandDrive()))
