"""Batch throughput: verified grasps per second of ``handgrasp batch``, and where a grasp's time
goes.

Objects: a box, a cylinder and a sphere (object JSON files; ``--mug`` adds the shipped mug, a
non-convex mesh). Fingers thumb, index, middle; ``--contacts`` sets an object, ``--seeds``
searches a set (one batched search), each of ``--steps`` (default: 2000, the paper's and the
command's default, and 1000), σ_n 0.1, ``--method`` (default: the batch's, ``robust``). Each
backend runs the whole batch from an empty folder (proposals, searches, verification, records,
summary) ``--repeats`` times, the backends in turn (the machine's load drifts); reported: the
median of verified grasps per second (records with a verify report / wall time of the run),
the hold rate and median search error, and the profile of the
records: per grasp, its share of the batched search (``search_s``), its verification
(``verify_s``) and its object's proposal (the object's proposal time / its grasps); the rest
of ``workers x wall`` is the pool's own cost (starting workers, handing out tasks, the tail
where a worker waits for the last task).

The hold test's reference path (issue 22: the scene compiled from XML for every test and
one ``mj_step`` call a step, ``hold_test(reuse_model=False, rollout=False)``, the planned
quality's hull and a mesh object's loading for every grasp) runs as one more
backend, ``local x1 reference``, in this process, in turn with the others (the proposals'
screening and ``verify`` both take it). ``--verify-ab N`` then times ``verify`` on N of the
batch's answers per object, the reference and the default path alternating in this process
(median seconds a grasp, and their ratio: a figure the load does not skew as much).

The scheduler's overhead: the round trip of a no-op task on each pool (median over
``--noop`` tasks submitted at once); the writer's: one fsynced append of a contact set's
records.

    python benchmarks/batch.py [--repeats 3] [--contacts 4] [--seeds 16] [--steps 2000 1000]
                               [--method robust] [--mug] [--verify-ab 8] [--no-reference]
                               [--name batch]
    python benchmarks/batch.py --scenarios-only 4   # verify_ab on the built-in objects' answers

Writes benchmarks/results/batch.json (batch_mug.json with ``--mug``; ``--name`` another name).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from contextlib import contextmanager
from functools import partial
from pathlib import Path

from common import machine, print_table, write_json

from handgrasp.experiments.batch import BatchSettings, discover_objects, run_batch
from handgrasp.experiments.batch.pool import DaskPool, ProcessPool, SerialPool
from handgrasp.experiments.batch.records import RecordLog
from handgrasp.experiments.methods import DEFAULT_METHOD

OBJECTS = {
    "box.json": {"shape": "box", "size_m": [0.05, 0.05, 0.08]},
    "cylinder.json": {"shape": "cylinder", "radius_m": 0.03, "height_m": 0.1},
    "sphere.json": {"shape": "sphere", "radius_m": 0.035},
}
BACKENDS = (("local", 1), ("local", 2), ("dask", 2))
#: The reference hold path, as a backend of its own (this process only).
REFERENCE = ("local", 1, "reference")


@contextmanager
def hold_path(reference: bool):
    """The hold test of this process's screening and ``verify``: the reference path (the
    scene compiled from XML, one mj_step call a step, the planned quality's hull computed and
    a mesh object loaded for every grasp: the code before issue 22's change) or the
    default."""
    import handgrasp.physics.verify as verify_module
    import handgrasp.planning.screening as screening_module
    from handgrasp.physics.hold import hold_test

    if not reference:
        yield
        return
    from handgrasp.objects import load_object

    cached = verify_module.planned_contact_quality, verify_module.loaded_object
    slow = partial(hold_test, reuse_model=False, rollout=False)
    verify_module.hold_test = screening_module.hold_test = slow
    verify_module.planned_contact_quality = verify_module.contact_quality
    verify_module.loaded_object = load_object
    try:
        yield
    finally:
        verify_module.hold_test = screening_module.hold_test = hold_test
        verify_module.planned_contact_quality, verify_module.loaded_object = cached


#: The parts of a verify that ``verify_ab`` times: (module, function, label).
PHASES = (("handgrasp.physics.verify", "case_of", "read the result"),
          ("handgrasp.physics.hold", "build_scene", "set-up (model)"),
          ("handgrasp.physics.hold", "measure_start", "initial measure"),
          ("handgrasp.physics.hold", "squeeze", "squeeze"),
          ("handgrasp.physics.hold", "pushes", "pushes"),
          ("handgrasp.physics.verify", "qualities", "qualities (hulls)"))


@contextmanager
def phase_timer(totals: dict[str, float]):
    """Add each phase's wall time (perf_counter around the call) to ``totals``."""
    import importlib

    saved = []
    for module_name, fn, label in PHASES:
        module = importlib.import_module(module_name)
        real = getattr(module, fn)

        def timed(*a, _real=real, _label=label, **k):
            t0 = time.perf_counter()
            try:
                return _real(*a, **k)
            finally:
                totals[_label] = totals.get(_label, 0.0) + time.perf_counter() - t0
        saved.append((module, fn, real))
        setattr(module, fn, timed)
    try:
        yield
    finally:
        for module, fn, real in saved:
            setattr(module, fn, real)


def verify_ab(docs: dict[str, list[dict]], rounds: int = 2) -> dict[str, dict]:
    """Median seconds of one ``verify`` per object, the reference and the default hold path
    alternating on the same answers (the same reports: checked), and the mean seconds of its
    parts (:data:`PHASES`)."""
    from handgrasp.physics.verify import verify

    out = {}
    for name, ds in docs.items():
        times = {"reference": [], "default": []}
        parts: dict[str, dict[str, float]] = {"reference": {}, "default": {}}
        for d in ds:
            verify(d, Path("."))  # caches warm (the mesh's grid, the compiled model)
            reports = {}
            for _ in range(rounds):
                for path in ("reference", "default"):
                    with hold_path(path == "reference"), phase_timer(parts[path]):
                        t0 = time.perf_counter()
                        reports[path] = verify(d, Path("."))
                        times[path].append(time.perf_counter() - t0)
            assert reports["reference"]["hold"] == reports["default"]["hold"], name
        ref, new = (statistics.median(times[k]) for k in ("reference", "default"))
        n = len(ds) * rounds
        out[name] = {"grasps": len(ds), "reference_s": ref, "default_s": new,
                     "ratio": ref / new, "same_reports": True,
                     "parts_mean_s": {k: {p: v / n for p, v in parts[k].items()}
                                      for k in parts},
                     "total_mean_s": {k: statistics.fmean(times[k]) for k in times}}
    return out


def scenario_ab(seeds: int) -> None:
    """``verify_ab`` on the answers of the built-in object scenarios (srv, 2000 steps,
    σ_n 0.1, seeds 0..seeds-1; the mug among them), without a batch: writes
    batch_verify_scenarios.json."""
    from handgrasp import FingerIK, Hand
    from handgrasp.experiments.results import trial_result
    from handgrasp.hcnn import GraspEvaluator, SearchSettings, run_trials
    from handgrasp.scenarios import get_scenario

    ik, docs, load0 = FingerIK.default(Hand()), {}, os.getloadavg()
    for name in ("paper-block-solid", "can", "ball", "mug"):
        sc = get_scenario(name)
        ev = GraspEvaluator.for_scenario(ik.hand, ik, sc)
        res = run_trials(ev, sc.bounds, list(range(seeds)), [0.1] * seeds,
                         SearchSettings(steps=2000))
        docs[name] = [trial_result(ik.hand, sc, res, s, ev, history=False)
                      for s in range(seeds)]
    ab = verify_ab(docs)
    table = print_table(["scenario", "answers", "verify s reference", "verify s default",
                         "ratio"], [[k, v["grasps"], v["reference_s"], v["default_s"],
                                     v["ratio"]] for k, v in ab.items()])
    print("wrote", write_json("batch_verify_scenarios", {
        "machine": machine(), "load_average_before_after": [load0, os.getloadavg()],
        "verify_ab": ab, "table_md": table, "time": time.strftime("%Y-%m-%dT%H:%M:%S")}))


def objects_folder(root: Path, mug: bool) -> Path:
    from handgrasp.objects import asset_path

    folder = root / "objects"
    folder.mkdir()
    specs = dict(OBJECTS)
    if mug:
        specs["mug.json"] = {"shape": "mesh", "path": str(asset_path("mug.obj"))}
    for name, spec in specs.items():
        (folder / name).write_text(json.dumps(spec))
    return folder


@contextmanager
def pool_of(backend: str, workers: int):
    if backend == "dask":
        from handgrasp.experiments.backends import dask_client

        with dask_client(None, workers) as client:
            yield DaskPool(client)
        return
    pool = SerialPool() if workers == 1 else ProcessPool(workers)
    try:
        yield pool
    finally:
        pool.close()


def noop_overhead_s(backend: str, workers: int, n: int) -> float:
    """Seconds per no-op task, submitted ``n`` at once, after the workers are up."""
    with pool_of(backend, workers) as pool:
        pool.wait_any([pool.submit(abs, -1)])  # workers started
        t0 = time.perf_counter()
        pending = {pool.submit(abs, -i) for i in range(n)}
        while pending:
            pending -= pool.wait_any(pending)
        return (time.perf_counter() - t0) / n


def append_s(records: list[dict], repeats: int = 20) -> float:
    """Median seconds of one fsynced append of ``records``."""
    with tempfile.TemporaryDirectory() as tmp:
        log, times = RecordLog(Path(tmp) / "g.jsonl"), []
        for _ in range(repeats):
            t0 = time.perf_counter()
            log.append(records)
            times.append(time.perf_counter() - t0)
        log.close()
    return statistics.median(times)


def one_run(settings: BatchSettings, backend: str, workers: int, root: Path,
            reference: bool = False) -> dict:
    out = root / f"out-{backend}-{workers}{'-reference' if reference else ''}-" \
                 f"{time.monotonic_ns()}"
    load = os.getloadavg()[0]
    with hold_path(reference):
        report = run_batch(settings, out, backend=backend, workers=workers)
    recs = [json.loads(line) for line in (out / "grasps.jsonl").read_text().splitlines()]
    props = [json.loads(p.read_text()) for p in (out / "proposals").iterdir()]
    per_object = settings.contacts_per_object * settings.seeds
    verified = [r for r in recs if "verify" in r]
    search = sum(r.get("search_s", 0.0) for r in recs)
    verify = sum(r.get("verify_s", 0.0) for r in recs)
    propose = sum(p["wall_s"] for p in props)
    busy = workers * report.wall_s
    return {
        "backend": backend, "workers": workers, "hold_path": "reference" if reference else
        "default", "wall_s": report.wall_s,
        "grasps": len(recs), "verified": len(verified), "held": sum(
            r["verify"]["hold"]["passed"] for r in verified),
        "verified_per_s": report.verified_per_s,
        "load_average_1min_before_after": [load, os.getloadavg()[0]],
        "per_grasp_s": {"search": search / len(recs), "verify": verify / len(recs),
                        "propose": propose / (len(props) * per_object),
                        "pool": max(0.0, busy - search - verify - propose) / len(recs)},
        "error_median_mm": 1e3 * statistics.median(
            r["result"]["total_error_m"] for r in recs if "result" in r),
        "contact_sets_found": sum(len(p["contacts"]) for p in props),
        "failed": [r["error"] for r in recs if "error" in r][:3],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--contacts", type=int, default=4)
    parser.add_argument("--seeds", type=int, default=16)
    parser.add_argument("--steps", type=int, nargs="+", default=[2000, 1000])
    parser.add_argument("--method", default=DEFAULT_METHOD)
    parser.add_argument("--noop", type=int, default=200)
    parser.add_argument("--mug", action="store_true", help="add the shipped mug (a mesh)")
    parser.add_argument("--verify-ab", type=int, default=8,
                        help="answers per object timed by verify, reference against default")
    parser.add_argument("--name", help="the results file's name (default: batch, batch_mug)")
    parser.add_argument("--no-reference", action="store_true",
                        help="skip the reference hold path's batch runs")
    parser.add_argument("--scenarios-only", type=int, metavar="SEEDS",
                        help="only verify_ab on the built-in object scenarios' answers")
    args = parser.parse_args()
    if args.scenarios_only:
        return scenario_ab(args.scenarios_only)
    backends = BACKENDS if args.no_reference else (BACKENDS[0], REFERENCE) + BACKENDS[1:]

    os.environ.setdefault("HANDGRASP_CACHE_DIR", tempfile.mkdtemp(prefix="handgrasp-cache-"))
    started = os.getloadavg()
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        objects = discover_objects([objects_folder(root, args.mug)])
        for steps in args.steps:
            settings = BatchSettings(
                objects=objects, fingers=("thumb", "index", "middle"),
                contacts_per_object=args.contacts, seeds=args.seeds, method=args.method,
                noise=0.1, steps=steps)
            for _ in range(args.repeats):  # the backends in turn: the load drifts
                for backend, workers, *path in backends:
                    run = {"steps": steps, **one_run(settings, backend, workers, root,
                                                     bool(path))}
                    runs.append(run)
                    print(f"{steps} steps, {backend} x{workers} {run['hold_path']}: "
                          f"{run['verified_per_s']:.2f} "
                          f"verified grasps/s ({run['verified']} in {run['wall_s']:.1f} s, "
                          f"load {run['load_average_1min_before_after'][0]:.1f})", flush=True)
        verified = [json.loads(line) for line in
                    next(root.glob("out-local-1-[0-9]*/grasps.jsonl")).read_text().splitlines()
                    if '"verify"' in line]
        sample = verified[0]
        docs: dict[str, list[dict]] = {}
        for r in verified:
            docs.setdefault(r["object"], [])
            if len(docs[r["object"]]) < args.verify_ab:
                docs[r["object"]].append(r["result"])
        ab = verify_ab(docs) if args.verify_ab else {}
    overhead = {f"{b} x{w}": noop_overhead_s(b, w, args.noop) for b, w in BACKENDS}
    write = append_s([sample] * args.seeds)
    rows, results = [], {}
    for steps in args.steps:
        for backend, workers, *path in backends:
            mine = [r for r in runs if r["backend"] == backend and r["workers"] == workers
                    and r["steps"] == steps and (r["hold_path"] == "reference") == bool(path)]
            med = lambda key, rs=mine: statistics.median(r[key] for r in rs)  # noqa: E731
            part = lambda key, rs=mine: statistics.median(  # noqa: E731
                r["per_grasp_s"][key] for r in rs)
            name = f"{backend} x{workers}" + (" (LocalCluster)" if backend == "dask" else
                                              " (this process)" if workers == 1 else
                                              " (processes)") + (", reference hold" if path
                                                                 else "")
            results[f"{steps} steps, {name}"] = {
                "steps": steps, "verified_per_s_median": med("verified_per_s"),
                "wall_s_median": med("wall_s"),
                "per_grasp_s_median": {k: part(k) for k in mine[0]["per_grasp_s"]},
                "noop_task_s": overhead[f"{backend} x{workers}"], "runs": mine}
            held = sum(r["held"] for r in mine) / sum(r["verified"] for r in mine)
            loads = [r["load_average_1min_before_after"][0] for r in mine]
            rows.append([steps, name, med("verified_per_s"),
                         f"{min(r['verified_per_s'] for r in mine):.2f}-"
                         f"{max(r['verified_per_s'] for r in mine):.2f}",
                         f"{held:.0%}", med("error_median_mm"), part("search") * 1e3,
                         part("verify") * 1e3, part("propose") * 1e3, part("pool") * 1e3,
                         overhead[f"{backend} x{workers}"] * 1e3,
                         f"{min(loads):.1f}-{max(loads):.1f}"])
    table = print_table(["steps", "backend", "verified grasps/s (median)", "range", "held",
                         "E median mm", "search ms/grasp", "verify ms/grasp",
                         "propose ms/grasp", "pool ms/grasp", "no-op task ms", "load"], rows)
    print(f"one fsynced append of a contact set's {args.seeds} records: {write * 1e3:.2f} ms")
    ab_table = print_table(["object", "grasps", "verify s reference", "verify s default",
                            "ratio"], [[k, v["grasps"], v["reference_s"], v["default_s"],
                                        v["ratio"]] for k, v in ab.items()]) if ab else ""
    if ab:
        labels = [label for _, _, label in PHASES]
        rows = [[k, path] + [v["parts_mean_s"][path].get(p, 0.0) * 1e3 for p in labels]
                + [(v["total_mean_s"][path] - sum(v["parts_mean_s"][path].values())) * 1e3,
                   v["total_mean_s"][path] * 1e3] for k, v in ab.items()
                for path in ("reference", "default")]
        ab_table += "\n\n" + print_table(["object", "hold path"] + [f"{p} ms" for p in labels]
                                         + ["rest ms", "verify ms (mean)"], rows)
    path = write_json(args.name or ("batch_mug" if args.mug else "batch"), {
        "machine": machine(), "load_average_before_after": [started, os.getloadavg()],
        "settings": {"objects": [o.name for o in objects],
                     "fingers": ["thumb", "index", "middle"], "contacts_per_object":
                     args.contacts, "seeds": args.seeds, "steps": args.steps, "noise": 0.1,
                     "method": args.method, "repeats": args.repeats,
                     "verify_ab": args.verify_ab, "reference_runs": not args.no_reference},
        "results": results, "append_s": write, "table_md": table,
        "verify_ab": ab, "verify_ab_table_md": ab_table,
        "time": time.strftime("%Y-%m-%dT%H:%M:%S")})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
