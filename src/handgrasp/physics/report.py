"""The verify REPORT document (``"format": "handgrasp.report/2"``): this module alone writes and
reads it. Its JSON Schema is ``docs/formats/report.schema.json``.

Layout::

    {"format": "handgrasp.report/2", "protocol": "ours",
     "hold": {"passed", "reasons": [str], "directions": [six of {"direction", "force_n",
              "displacement_m", "rotation_deg", "passed"}], "squeeze": {"displacement_m",
              "rotation_deg"}},                  # movements from the planned pose
     "quality": {"force_closure", "epsilon", "contacts", "friction", "torque_scale_m"},
     "planned_quality": {"force_closure", "epsilon", "friction", "torque_scale_m"},
     "penetration_m": {"max", "by_part"},        # hand-object, as MuJoCo measures it
     "surface_penetration_m": {"max", "by_part"},  # against the true surface: the rule's
     "self_overlap_m": float,                    # deepest overlap of two fingers
     "touching": [parts],                        # palm, <finger>_1..3 after the squeeze
     "grasp_type": {"requested", "classified"},  # the simulated grasp's type
     "initial": {"touching"}, "squeeze": {...}, "settings": {...},
     "robustness": {"trials", "passed_share", "object_noise", "passed"}}   # with noise

A report of DexGraspBench's protocol (``"protocol": "dexgraspbench"``,
:func:`.dexgraspbench_report.dexgraspbench_report`) has the same ``format``, ``hold`` and
``planned_quality`` and its own ``penetration_m``, ``self_penetration_m`` and ``settings``.
"""

from __future__ import annotations

import os

from ..util.files import read_json, write_json_atomic
from ..util.validation import InputError
from .hold_report import HoldReport

FORMAT = "handgrasp.report/2"


def _deepest(by_part: dict[str, float]) -> dict[str, object]:
    return {"max": max(by_part.values(), default=0.0), "by_part": dict(by_part)}


def report_document(hold: HoldReport, quality: dict[str, object], planned: dict[str, object],
                    robustness: dict[str, object] | None = None,
                    grasp_type: dict[str, str | None] | None = None) -> dict[str, object]:
    """The report of one verify: its hold test, the simulated and planned grasps' quality
    (:func:`.verify.qualities`), with object noise the robustness trials, and the grasp type
    asked for and the one the simulated grasp makes (:func:`.verify.simulated_grasp_type`)."""
    sq = hold.squeeze
    doc: dict[str, object] = {
        "format": FORMAT,
        "protocol": "ours",
        "hold": hold.hold_json(),
        "quality": quality,
        "planned_quality": planned,
        "penetration_m": _deepest(hold.start.mujoco_penetration_m),
        "surface_penetration_m": _deepest(hold.start.penetration_m),
        "self_overlap_m": hold.start.self_overlap_m,
        "touching": list(sq.touching_parts if sq is not None else ()),
        "initial": {"touching": list(hold.start.touching)},
        "squeeze": None if sq is None else {
            "squeezing": list(sq.squeezing), "touching": list(sq.touching),
            "targets_deg": [list(t) for t in sq.targets_deg],
            "stiffness_factors": list(sq.stiffness_factors), **sq.movement.to_json()},
        "settings": hold.settings,
    }
    if robustness is not None:
        doc["robustness"] = robustness
    if grasp_type is not None:
        doc["grasp_type"] = dict(grasp_type)
    return doc


def write_report(path: str | os.PathLike, doc: dict[str, object]) -> None:
    """Write a report document (all or nothing)."""
    write_json_atomic(path, doc)


def read_report(path: str | os.PathLike) -> dict[str, object]:
    """Read a report document, refusing one of another format (one line naming it)."""
    doc = read_json(path, "report file")
    if not isinstance(doc, dict):
        raise InputError(f"report file {path}: expected a JSON object")
    return check_report(doc, str(path))


def check_report(doc: dict[str, object], where: str = "report") -> dict[str, object]:
    """A report document as read (a verify report of this format with its ``hold``)."""
    got = doc.get("format")
    if got != FORMAT:
        raise InputError(f"{where}: not a verify report of format {FORMAT} (format {got!r}); "
                         "run handgrasp verify again")
    hold = doc.get("hold")
    if not (isinstance(hold, dict) and isinstance(hold.get("passed"), bool)
            and isinstance(hold.get("reasons"), list)):
        raise InputError(f"{where}: 'hold' must hold 'passed' (true/false) and 'reasons'")
    return doc
