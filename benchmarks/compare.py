"""Every search method on paper-block, through the same noisy channel, against σ_n.

The methods (default: srv, robust, cmaes, cmaes-reeval, random and the nevergrad anchors) at
σ_n = 0, 0.05, 0.1 and 0.2, 10 seeds each, 2000 evaluations a run (the paper's trial length),
the same noisy reward and the shipped finger IK, on the local backend (``--jobs`` processes).
Prints the table of ``handgrasp compare`` (median final noise-free error, share within 1 cm,
median evaluations to 1 cm), writes benchmarks/results/NAME.json (machine, load, config,
summary per method and noise, every run, and the Cramér-Rao estimate of
:mod:`handgrasp.experiments.limits` per noise level) and draws the final error against σ_n for
every method with that estimate (``--plot``, default docs/search_error_vs_noise.png).

    python benchmarks/compare.py [--methods srv,robust,...] [--seeds 10] [--steps 2000]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
from common import machine, write_json
from search import ik_source, load_ik

from handgrasp.experiments.compare import CompareSettings, markdown_table, run_comparison, summary
from handgrasp.experiments.compare_file import CURVES
from handgrasp.experiments.limits import cone_limit_m
from handgrasp.hcnn import SearchSettings
from handgrasp.scenarios import paper_block

DEFAULT_METHODS = "srv,robust,cmaes,cmaes-reeval,random,ng-ngopt,ng-tbpsa,ng-noisy-de,ng-cma"
DOCS = Path(__file__).resolve().parent.parent / "docs"


def limits(noise_levels, steps: int, e_scale: float) -> list[dict]:
    """The median cone bound per noise level, for 6 and 3 rising directions."""
    return [
        {
            "noise": s,
            "cone_6_directions_median_m": cone_limit_m(s, steps, e_scale, 6),
            "cone_3_directions_median_m": cone_limit_m(s, steps, e_scale, 3),
        }
        for s in noise_levels
    ]


def plot(rows: list[dict], bounds: list[dict], methods, path: Path, floor_m: float | None,
         steps: int):
    """Median final E (and its interquartile range) against σ_n, one line per method."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5.5))
    styles = {"srv": ("k", "o", 2.0), "robust": ("tab:red", "s", 2.4)}
    others = iter(["tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink",
                   "tab:gray", "tab:olive", "tab:cyan"] * 2)
    for k, m in enumerate(methods):
        rs = sorted((r for r in rows if r["method"] == m), key=lambda r: r["noise"])
        x = np.array([r["noise"] for r in rs])
        med = np.array([r["final_error_median_m"] for r in rs]) * 1e3
        lo = med - np.array([r["final_error_q1_m"] for r in rs]) * 1e3
        hi = np.array([r["final_error_q3_m"] for r in rs]) * 1e3 - med
        marker = "^" if m.startswith("ng-") else "d"
        colour, marker, lw = styles.get(m) or (next(others), marker, 1.2)
        ax.errorbar(x + 0.002 * (k - len(methods) / 2), med, yerr=[lo, hi], color=colour,
                    marker=marker, lw=lw, ms=5, capsize=2, label=m)
    xs = np.array([b["noise"] for b in bounds])
    for key, ls, label in (("cone_6_directions_median_m", "--", "Cramér-Rao, cone in 6 directions"),
                           ("cone_3_directions_median_m", ":", "Cramér-Rao, cone in 3 directions")):
        y = np.array([b[key] for b in bounds]) * 1e3 + (floor_m or 0.0) * 1e3
        ax.plot(xs, y, color="0.3", ls=ls, lw=1.2, label=label + (" + floor" if floor_m else ""))
    ax.axhline(10.0, color="0.6", lw=0.8)
    ax.set(xlabel="reward noise σn", ylabel="noise-free error E of the answer (mm), median and IQR",
           yscale="log", title=f"paper-block, {steps} evaluations a run, "
           f"{rows[0]['seeds']} seeds a point")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", default=DEFAULT_METHODS)
    parser.add_argument("--noise", default="0,0.05,0.1,0.2")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--ik", type=Path, help="finger IK file (default: the shipped model)")
    parser.add_argument("--name", default="compare", help="results/NAME.json")
    parser.add_argument("--plot", type=Path, default=DOCS / "search_error_vs_noise.png",
                        help="the figure (an empty string: none)")
    parser.add_argument("--replot", action="store_true",
                        help="only draw the figure again from results/NAME.json")
    args = parser.parse_args()
    if args.replot:
        import json

        from common import RESULTS

        doc = json.loads((RESULTS / f"{args.name}.json").read_text())
        rows, cfg = doc["summary"], doc["config"]
        floor = min((r["final_error_median_m"] for r in rows if r["noise"] == 0.0), default=None)
        plot(rows, doc["cramer_rao"], cfg["methods"], args.plot, floor, cfg["search"]["steps"])
        print(f"wrote {args.plot}")
        return

    ik = load_ik(args.ik)
    config = CompareSettings(
        methods=tuple(args.methods.split(",")),
        noise_levels=tuple(float(s) for s in args.noise.split(",")),
        seeds=args.seeds,
        search=SearchSettings(steps=args.steps),
        backend="local",
        n_jobs=args.jobs,
    )
    scenario = paper_block()
    load_before = os.getloadavg()
    t0 = time.perf_counter()
    runs = run_comparison(scenario, ik, config, progress=True)
    wall = time.perf_counter() - t0
    rows = summary(runs)
    table = markdown_table(rows, args.steps)
    print(table)
    print(f"{len(runs)} runs in {wall:.0f} s on {args.jobs} processes")
    bounds = limits(config.noise_levels, args.steps, config.search.e_scale_m)
    path = write_json(
        args.name,
        {
            "machine": machine(),
            "load_average_before_after": [load_before, os.getloadavg()],
            "wall_s": wall,
            "config": {
                **config.to_json(),
                "scenario": scenario.name,
                "ik": ik_source(args.ik),
            },
            "summary": rows,
            "cramer_rao": bounds,
            "runs": [{k: v for k, v in r.items() if k not in CURVES} for r in runs],
            "table_md": table,
            "time": time.time(),
        },
    )
    print(f"wrote {path}")
    if args.plot != Path():  # --plot '' (Path('') is '.'): no figure
        clean = [r for r in rows if r["noise"] == 0.0]
        floor = min((r["final_error_median_m"] for r in clean), default=None)
        plot(rows, bounds, config.methods, args.plot, floor, args.steps)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
