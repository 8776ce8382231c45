"""What the MJCF and URDF exports share: joint names in ``qpos`` order, the palm box,
the wrist's slide range, and the ``qpos`` of a posture.

Both models carry the six wrist joints first (slides ``wrist_x``, ``wrist_y``, ``wrist_z``
along W's axes, then hinges ``wrist_rx``, ``wrist_ry``, ``wrist_rz``, each about the axis of
the frame rotated by the previous ones: ``R = Rx Ry Rz``), then per finger the hinges
``<finger>_1`` .. ``<finger>_4`` with the joint limits as ranges, and a fingertip marker
(``<finger>_tip``: a site in MJCF, a link in URDF). ``qpos`` is the pose followed by the joint
angles in ``finger_names`` order: :func:`qpos_of`. A grasp exported as URDF comes with the
joint positions of that ``qpos`` by name, a document of its own (``"format":
"handgrasp.joints/2"``, written and read here: :func:`joints_document`, :func:`read_joints`;
docs/formats.md §"URDF grasp joints").
"""

from __future__ import annotations

import os

import numpy as np
from numpy.typing import NDArray

from ..util.documents import checked_document, format_tag
from ..util.files import read_json
from .model import Hand

WRIST_JOINTS = ("wrist_x", "wrist_y", "wrist_z", "wrist_rx", "wrist_ry", "wrist_rz")
AXES = ("1 0 0", "0 1 0", "0 0 1")
#: Slide range of the exported wrist, metres: wide enough for any pose a user sets by hand.
WRIST_SLIDE_RANGE_M = 2.0
#: Skin colour of the exported geometry (RGBA).
SKIN_RGBA = (0.87, 0.72, 0.60, 1.0)


def fmt(x: float) -> str:
    """A float as the shortest text that reads back exactly."""
    return repr(float(x))


def vec(v: NDArray) -> str:
    """A vector as space-separated exact floats."""
    return " ".join(fmt(x) for x in np.ravel(v))


def joint_names(hand: Hand) -> list[str]:
    """All joint names in ``qpos`` order: the six wrist joints, then ``<finger>_1..4``."""
    return list(WRIST_JOINTS) + [f"{f}_{j}" for f in hand.finger_names for j in range(1, 5)]


def qpos_of(pose: NDArray, q: NDArray) -> NDArray[np.float64]:
    """``qpos`` of the exported models for a pose (6,) and joint angles (5, 4): shape (26,)."""
    return np.concatenate([np.asarray(pose, float).ravel(), np.asarray(q, float).ravel()])


def palm_box(hand: Hand) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Centre and half sizes of the palm box in H (dorsal, radial, proximal axes): the visual
    palm between the wrist and the MCPs (the palm collides through its metacarpal capsules)."""
    roots = hand.root2hand[1:, :3, 3]
    mcp_depth = -roots[:, 2].mean()
    y_lo, y_hi = roots[:, 1].min(), roots[:, 1].max()
    half = np.array(
        [0.12 * hand.breadth, 0.5 * (y_hi - y_lo) + 0.08 * hand.breadth, 0.5 * mcp_depth]
    )
    centre = np.array([0.0, 0.5 * (y_hi + y_lo), -0.5 * mcp_depth])
    return centre, half


#: The ``format`` of the joint positions of a URDF grasp.
JOINTS_FORMAT = format_tag("joints")


def joints_document(hand: Hand, urdf: str, pose: NDArray, q: NDArray) -> dict[str, object]:
    """The joint positions of a grasp exported as the URDF file named ``urdf``: the hand
    record and every joint's position (metres for the wrist's slides, radians for the hinges)
    by name, in ``qpos`` order, for a pose (6,) and joint angles (5, 4)."""
    return {"format": JOINTS_FORMAT, "urdf": urdf, "hand": hand.to_dict(),
            "joint_positions": dict(zip(joint_names(hand), qpos_of(pose, q).tolist(),
                                        strict=True))}


def read_joints(path: str | os.PathLike) -> dict[str, object]:
    """A joint-positions file read back (of this format, with ``urdf``, ``hand`` and
    ``joint_positions``), else a one-line :class:`~handgrasp.util.validation.InputError`."""
    return checked_document(read_json(path, "joint positions file"), "joints", path,
                            ("urdf", "hand", "joint_positions"))
