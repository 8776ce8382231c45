"""Grasps of objects with volume (issue 9): MuJoCo against our penetration, the accuracy of the
answers, and the sweep that chose the collision weights.

* ``mujoco``: on exported scenes of the primitive built-in objects (paper-block-solid, can,
  ball), the answers of 10 seeds of srv and robust at σn = 0.1 and 30 postures perturbed around
  each reference: the deepest hand-object penetration of each posture as we compute it and as
  MuJoCo's collision detection measures it (``mj_geomDistance`` capsule by capsule); over all
  postures, and over those where every capsule's axis stays outside the object (its depth
  below its radius: deeper, MuJoCo's box collider reports a different measure);
* ``accuracy``: the four object scenarios at σn = 0, 0.1, 0.2, 10 seeds, 2000 steps, srv and
  robust: median contact error (sum over the fingers, pad to contact), the share of answers
  whose deepest penetration is at most 1 mm, the median deepest penetration and the largest
  overlap between fingers;
* ``weights``: robust at σn = 0.1 on can, ball and mug, 10 seeds, for w_pen in {1, 3, 10} and
  w_self in {0.3, 1, 3}.

    python benchmarks/objects_accuracy.py [--only mujoco|accuracy|weights] [--seeds 10]

Writes benchmarks/results/objects_accuracy.json.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
from common import machine, print_table, with_previous, write_json

from handgrasp import FingerIK, Hand
from handgrasp.experiments.methods import METHODS
from handgrasp.hand.mjcf import to_text
from handgrasp.hand.volume import HandVolume
from handgrasp.hcnn import GraspEvaluator, SearchSettings
from handgrasp.hcnn.solid import CollisionWeights
from handgrasp.physics.scene import grasp_scene
from handgrasp.scenarios import get_scenario

HAND = Hand()
OBJECT_SCENARIOS = ("paper-block-solid", "can", "ball", "mug")


def answers(ev, sc, method: str, noise: float, seeds: int):
    res = METHODS[method].trials(ev, sc.bounds, np.arange(seeds), np.full(seeds, noise),
                                 SearchSettings())
    return res.final_pose, ev.details(res.final_pose)


def mujoco_section(ik, seeds: int) -> list[dict]:
    import mujoco

    vol = HandVolume(HAND)
    names = [f"{f}_metacarpal" for f in HAND.finger_names[1:]]
    names += [f"{f}_segment{k}" for f in HAND.finger_names for k in (1, 2, 3)]
    rows = []
    for name in ("paper-block-solid", "can", "ball"):
        sc = get_scenario(name)
        ev = GraspEvaluator.for_scenario(HAND, ik, sc)
        postures = []
        for m in ("srv", "robust"):
            poses, d = answers(ev, sc, m, 0.1, seeds)
            postures += list(zip(poses, d.q, strict=True))
        rng = np.random.default_rng(0)
        for _ in range(30):
            pose = sc.reference_pose + np.r_[rng.normal(0, 0.004, 3), rng.normal(0, 0.03, 3)]
            q = np.clip(sc.reference_q + rng.normal(0, 0.08, (5, 4)), HAND.joint_limits[..., 0],
                        HAND.joint_limits[..., 1])
            postures.append((pose, q))
        diffs, ours_max, shallow = [], [], []
        for pose, q in postures:
            root, _ = grasp_scene(HAND, pose, q, sc.object_json(), Path("."))
            model = mujoco.MjModel.from_xml_string(to_text(root))
            data = mujoco.MjData(model)
            data.qpos[:26] = np.r_[pose, q.ravel()]
            mujoco.mj_forward(model, data)
            obj = model.geom("object").id
            theirs = np.array([max(0.0, -mujoco.mj_geomDistance(
                model, data, model.geom(n).id, obj, 0.05, None)) for n in names])
            ends = vol.capsules_world(pose, q)
            ours = sc.object.capsule_penetration(ends[:, 0], ends[:, 1], vol.radii)
            diffs.append(abs(ours.max() - theirs.max()))
            ours_max.append(ours.max())
            shallow.append(bool(np.all(ours < vol.radii)))  # every capsule's axis outside
        rows.append({"scenario": name, "postures": len(postures),
                     "deepest_ours_median_mm": float(np.median(ours_max) * 1e3),
                     "deepest_ours_max_mm": float(np.max(ours_max) * 1e3),
                     "max_difference_mm": float(np.max(diffs) * 1e3),
                     "median_difference_mm": float(np.median(diffs) * 1e3),
                     "postures_axis_outside": int(np.sum(shallow)),
                     "max_difference_axis_outside_mm": float(
                         np.max(np.array(diffs)[shallow]) * 1e3) if any(shallow) else None})
    return rows


def accuracy_section(ik, seeds: int) -> list[dict]:
    rows = []
    for name in OBJECT_SCENARIOS:
        sc = get_scenario(name)
        ev = GraspEvaluator.for_scenario(HAND, ik, sc)
        for m in ("srv", "robust"):
            for noise in (0.0, 0.1, 0.2):
                t0 = time.perf_counter()
                _, d = answers(ev, sc, m, noise, seeds)
                contact = d.contact_errors.sum(-1)
                deepest = d.depth_by_part.max(-1)
                rows.append({"scenario": name, "method": m, "noise": noise, "seeds": seeds,
                             "contact_error_median_mm": float(np.median(contact) * 1e3),
                             "share_penetration_within_1mm": float(np.mean(deepest <= 1e-3)),
                             "penetration_median_mm": float(np.median(deepest) * 1e3),
                             "self_penetration_max_mm": float(d.self_penetration.max() * 1e3),
                             "wall_s": time.perf_counter() - t0})
    return rows


def weights_section(ik, seeds: int) -> list[dict]:
    rows = []
    for w_pen in (1.0, 3.0, 10.0):
        for w_self in (0.3, 1.0, 3.0):
            for name in ("can", "ball", "mug"):
                sc = get_scenario(name)
                ev = GraspEvaluator.for_scenario(HAND, ik, sc, CollisionWeights(w_pen, w_self))
                _, d = answers(ev, sc, "robust", 0.1, seeds)
                rows.append({"w_pen": w_pen, "w_self": w_self, "scenario": name,
                             "contact_error_median_mm": float(
                                 np.median(d.contact_errors.sum(-1)) * 1e3),
                             "share_penetration_within_1mm": float(
                                 np.mean(d.depth_by_part.max(-1) <= 1e-3)),
                             "self_penetration_max_mm": float(d.self_penetration.max() * 1e3)})
    return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--only", choices=("mujoco", "accuracy", "weights"))
    p.add_argument("--seeds", type=int, default=10)
    args = p.parse_args()
    ik = FingerIK.default(HAND)
    doc = with_previous("objects_accuracy", {"machine": machine(),
                                             "load_before": os.getloadavg()})
    for section, fn in (("mujoco", mujoco_section), ("accuracy", accuracy_section),
                        ("weights", weights_section)):
        if args.only in (None, section):
            rows = fn(ik, args.seeds)
            doc[section] = rows
            print(f"\n{section}")
            print_table(list(rows[0]), [list(r.values()) for r in rows])
    doc["load_after"] = os.getloadavg()
    write_json("objects_accuracy", doc)


if __name__ == "__main__":
    main()
