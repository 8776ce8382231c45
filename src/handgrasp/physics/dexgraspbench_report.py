"""The verify report of DexGraspBench's protocol (``verify --protocol dexgraspbench``,
docs/formats.md §"Verify report"): the poses it gives a grasp, and the report of a result
document under the hold test of :mod:`.dexgraspbench`."""

from __future__ import annotations

from pathlib import Path

from numpy.typing import NDArray

from ..hand.drive import HandDrive
from .dexgraspbench import DexGraspBenchSettings, dexgraspbench_hold

#: The poses ``verify --protocol dexgraspbench`` gives a grasp: ``scale``, DexGraspBench's rule
#: for grasp-only methods (x0.9, x1.1), or ``normals``, our own, as a method that supplies its
#: pre-grasp and squeeze does (:func:`normal_poses`).
POSES = ("scale", "normals")
#: ``normals``: the squeeze presses each touching pad with this force (balanced), newtons ...
NORMALS_SQUEEZE_N = 3.0
#: ... and the pre-grasp backs each touching pad off this far along its normal, metres.
NORMALS_BACK_OFF_M = 0.01


def normal_poses(doc: dict[str, object], base_dir: Path, drive: HandDrive | None = None,
                 cache_dir: Path | None = None) -> tuple[NDArray, NDArray]:
    """Pre-grasp and squeeze postures (5, 4) of our own for a result, as DexGraspBench's main
    takes them from a method that supplies them (``src/task/convert_format.py`` 80-84): each
    touching pad backed off :data:`NORMALS_BACK_OFF_M` along its normal, and pressing with
    :data:`NORMALS_SQUEEZE_N` along it, balanced (:func:`.grip.press_targets`)."""
    from .grip import press_targets

    squeeze, pre = press_targets(doc, base_dir, NORMALS_SQUEEZE_N, drive,
                                 back_off_m=NORMALS_BACK_OFF_M, cache_dir=cache_dir)
    return pre, squeeze


def dexgraspbench_report(doc: dict[str, object], base_dir: Path, planned: dict[str, object],
                         settings: DexGraspBenchSettings | None = None,
                         cache_dir: Path | None = None, poses: str = "scale") -> dict[str, object]:
    """The verify report (docs/formats.md) of a checked result document under DexGraspBench's
    protocol: ``protocol``, ``hold`` {``passed``, ``reasons``, ``directions``, ``squeeze``},
    ``planned_quality`` (``planned``: the result's contacts, computed by the caller),
    ``penetration_m`` and ``self_penetration_m`` of the pre-grasp, ``settings``."""
    from ..scenarios.result_file import angles_of, hand_of, pose_of

    settings = settings or DexGraspBenchSettings()
    if poses not in POSES:
        raise ValueError(f"poses must be one of {POSES}, got {poses!r}")
    q_pre = q_squeeze = None
    if poses == "normals":
        q_pre, q_squeeze = normal_poses(doc, base_dir, cache_dir=cache_dir)
    hold = dexgraspbench_hold(hand_of(doc), pose_of(doc), angles_of(doc["joint_angles_deg"]),
                              doc["object"], base_dir, settings, cache_dir=cache_dir,
                              q_pre=q_pre, q_squeeze=q_squeeze)
    return {"protocol": "dexgraspbench", "poses": poses,
            "hold": {k: hold[k] for k in ("passed", "reasons", "directions", "squeeze")},
            "planned_quality": planned,
            "penetration_m": {"pregrasp": hold["pregrasp"]["penetration_m"]},
            "self_penetration_m": {"pregrasp": hold["pregrasp"]["self_penetration_m"]},
            "settings": settings.to_json()}
