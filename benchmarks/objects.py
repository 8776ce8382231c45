"""Objects in the search (issue 9): what the object-aware evaluation costs, side by side with
the paper's point-only one.

Sections (one function each; ``--only NAME`` runs one of them):

- ``speed``: per call of ``--poses`` hand poses (default 1000: one step of 1000 batched
  trials) near the reference posture of each built-in object scenario (the reference pose
  plus N(0, 1 cm) on the position and N(0, 0.1 rad) on the rotation, clipped to the
  scenario's bounds), the time of ``SolidGraspEvaluator.evaluate`` (pads on the surface,
  every expert's proposal tested against the object, idle fingers, palm, self-overlap) and of
  ``GraspEvaluator.evaluate`` (the paper's point-only evaluation of the same contacts), both
  with the shipped finger IK, in the same process, alternating, median over ``--repeats``
  runs, wall-clock and CPU time; their ratio is the target's figure (at most 2). With
  ``--baseline-src DIR`` (the ``src`` folder of an earlier checkout) the earlier object-aware
  evaluation runs in the same alternation (imported as ``handgrasp_baseline``, on its own
  scenario objects), for a before/after table measured under the same load. Writes
  ``benchmarks/results/objects_speed.json``.

    python benchmarks/objects.py [--only speed] [--poses 1000] [--repeats 7]
                                 [--baseline-src DIR]
"""

from __future__ import annotations

import argparse
import importlib
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from common import machine, print_table, write_json

from handgrasp import FingerIK, Hand
from handgrasp.hcnn import GraspEvaluator
from handgrasp.hcnn.solid import SolidGraspEvaluator
from handgrasp.scenarios import get_scenario

#: The built-in scenarios with an object, and their object's kind.
OBJECT_SCENARIOS = {"paper-block-solid": "box", "can": "cylinder", "ball": "sphere",
                    "mug": "mesh (SDF grid)"}
#: The target: object-aware time per trial-step at most this many times the point-only one.
TARGET_RATIO = 2.0


def near_reference_poses(scenario, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` poses (n, 6): the reference pose plus N(0, 1 cm) position and N(0, 0.1 rad)
    rotation noise, clipped to the scenario's bounds."""
    noise = np.concatenate([rng.normal(0.0, 0.01, (n, 3)), rng.normal(0.0, 0.1, (n, 3))], 1)
    b = scenario.bounds
    return np.clip(scenario.reference_pose + noise, b.lower, b.upper)


def side_by_side(fns: dict, repeats: int, min_time: float = 0.2) -> tuple[dict, dict]:
    """Median seconds per call of each function, wall-clock and CPU (this process's); the
    functions alternate within every run (so a change of the machine's load touches them
    alike). CPU time leaves out the time other agents' jobs hold the cores, not their share of
    the caches and the memory bandwidth."""
    for fn in fns.values():
        fn()  # warm up
    wall: dict = {name: [] for name in fns}
    cpu: dict = {name: [] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            n, t0, c0 = 0, time.perf_counter(), time.process_time()
            while True:
                fn()
                n += 1
                elapsed = time.perf_counter() - t0
                if elapsed >= min_time:
                    break
            wall[name].append(elapsed / n)
            cpu[name].append((time.process_time() - c0) / n)
    return ({name: statistics.median(t) for name, t in wall.items()},
            {name: statistics.median(t) for name, t in cpu.items()})


def baseline_package(src: Path):
    """The ``handgrasp`` package under ``src`` imported as ``handgrasp_baseline``."""
    tmp = Path(tempfile.mkdtemp(prefix="handgrasp_baseline_"))
    shutil.copytree(src / "handgrasp", tmp / "handgrasp_baseline")
    sys.path.insert(0, str(tmp))
    return importlib.import_module("handgrasp_baseline")


def speed(args: argparse.Namespace) -> dict:
    """The speed section: object-aware against point-only evaluation, per scenario."""
    hand = Hand()
    ik = FingerIK.default(hand)
    old = baseline_package(args.baseline_src) if args.baseline_src else None
    if old is not None:
        old_solid = importlib.import_module("handgrasp_baseline.hcnn.solid")
        old_hand = old.Hand()
    records, rows = {}, []
    load_before = os.getloadavg()
    for name, kind in OBJECT_SCENARIOS.items():
        sc = get_scenario(name)
        poses = near_reference_poses(sc, args.poses, np.random.default_rng(0))
        solid = SolidGraspEvaluator.for_scenario(hand, ik, sc)
        point = GraspEvaluator(hand, ik, sc.contacts, sc.involved)
        evaluators = {"object": solid, "point": point}
        if old is not None:
            evaluators["before"] = old_solid.SolidGraspEvaluator.for_scenario(
                old_hand, ik, old.scenarios.get_scenario(name))
        fns = {key: (lambda e=e, p=poses: e.evaluate(p)) for key, e in evaluators.items()}
        load = os.getloadavg()[0]
        t, c = side_by_side(fns, args.repeats)
        ratio, cpu_ratio = t["object"] / t["point"], c["object"] / c["point"]
        records[name] = {
            "object": kind, "poses_n": args.poses,
            "object_aware_s": t["object"], "point_only_s": t["point"], "ratio": ratio,
            "object_aware_cpu_s": c["object"], "point_only_cpu_s": c["point"],
            "cpu_ratio": cpu_ratio,
            "object_aware_us_per_trial_step": t["object"] / args.poses * 1e6,
            "point_only_us_per_trial_step": t["point"] / args.poses * 1e6,
            "meets_target": bool(ratio <= TARGET_RATIO),
            "meets_target_cpu": bool(cpu_ratio <= TARGET_RATIO), "load_average_1min": load,
        }
        row = [name, kind, t["object"] * 1e3, t["point"] * 1e3, ratio, cpu_ratio]
        if old is not None:
            records[name].update(before_s=t["before"], before_ratio=t["before"] / t["point"],
                                 before_cpu_s=c["before"], speed_up=t["before"] / t["object"])
            row[2:2] = [t["before"] * 1e3]
            row[-2:-2] = [t["before"] / t["point"]]
            row.append(t["before"] / t["object"])
        rows.append(row + [f"{load:.2f}"])
    load_after = os.getloadavg()
    headers = ["scenario", "object", "object-aware ms", "point-only ms", "ratio", "CPU ratio"]
    if old is not None:
        headers = ["scenario", "object", "before ms", "object-aware ms", "point-only ms",
                   "before ratio", "ratio", "CPU ratio", "speed-up"]
    table = print_table(headers + ["load"], rows)
    print(f"\n{args.poses} poses a call, median of {args.repeats} runs (ms: wall-clock; CPU ratio: "
          f"of this process's CPU time); load average before "
          f"{load_before[0]:.2f}, after {load_after[0]:.2f} (2 cores shared with other agents)")
    path = write_json("objects_speed", {
        "machine": machine(), "poses_n": args.poses, "repeats_n": args.repeats,
        "target_ratio": TARGET_RATIO, "scenarios": records,
        "baseline_src": str(args.baseline_src) if args.baseline_src else None,
        "load_average_before_after": [load_before, load_after], "table_md": table,
        "time": time.time(),
    })
    print(f"wrote {path}")
    return records


#: The sections of this benchmark, by name, in the order they run.
SECTIONS = {"speed": speed}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", choices=sorted(SECTIONS), help="run one section")
    parser.add_argument("--poses", type=int, default=1000, help="poses a call (speed)")
    parser.add_argument("--repeats", type=int, default=7, help="runs a median (speed)")
    parser.add_argument("--baseline-src", type=Path,
                        help="src/ of an earlier checkout, timed alongside (speed)")
    args = parser.parse_args()
    for name, section in SECTIONS.items():
        if args.only in (None, name):
            section(args)


if __name__ == "__main__":
    main()
