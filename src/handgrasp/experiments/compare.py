"""Comparisons (``handgrasp compare``): the SRV search against the baselines.

Every method gets the same scenario, the same noisy reward through the same evaluator
(:class:`~handgrasp.experiments.objective.NoisyObjective`, or
:func:`~handgrasp.hcnn.run_trials` for the SRV search) and the same budget of evaluations;
a sweep is every (method, noise level, seed) run, each a pure function of its arguments
(:func:`run_method`), computed on a joblib backend (:mod:`handgrasp.experiments.backends`).
Outputs in ``--out DIR``, each written atomically:

* ``compare.json``: the settings, every run and the summary per method and noise level
  (:mod:`.compare_file`, its owner);
* ``compare_curves.npz``: ``error_m`` (runs, steps), the noise-free objective per evaluation
  (E without an object), and ``answer_error_m`` (runs, steps), the E of the answer after each
  evaluation, with ``method``, ``noise``, ``seed`` per row (the order of ``runs``);
* ``compare.md``: method by noise level: median final error, share within 1 cm, median
  evaluations after which the answer stays under 1 cm;
* ``compare.png``: median noise-free error of the answer against evaluations with the
  interquartile band (and, dashed, of the evaluated poses), one panel per noise level, one
  colour per method.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..hcnn import RootIK, SearchSettings
from ..scenarios import Scenario
from ..util.files import atomic_path, save_figure_atomic, write_text_atomic
from ..util.validation import InputError, nonnegative_float, positive_int
from .backends import BACKENDS, run_tasks
from .compare_file import compare_document, write_compare
from .methods import COMPARED, METHODS, check_methods, run_method
from .results import SOLVED_M, summarise, trailing_mean


@dataclass(frozen=True)
class CompareSettings:
    """One comparison (saved whole in ``compare.json``, :mod:`.compare_file`)."""

    methods: tuple[str, ...] = COMPARED
    noise_levels: tuple[float, ...] = (0.0, 0.05, 0.1, 0.2)
    seeds: int = 10
    """Runs per method and noise level: seeds 0 .. seeds-1."""
    search: SearchSettings = field(default_factory=SearchSettings)
    """Budget (``steps`` evaluations), reward scale and SRV settings."""
    backend: str = "local"
    n_jobs: int = 2
    scheduler: str | None = None

    def __post_init__(self) -> None:
        check_methods(self.methods)
        if not self.noise_levels:
            raise InputError("no noise levels given")
        for s in self.noise_levels:
            nonnegative_float(s, "noise")
        positive_int(self.seeds, "seeds")
        positive_int(self.n_jobs, "n_jobs")
        if self.backend not in BACKENDS:
            raise InputError(f"unknown backend {self.backend!r}; expected {', '.join(BACKENDS)}")

    def to_json(self) -> dict:
        return {**asdict(self), "method_settings": {m: METHODS[m].describe() for m in self.methods}}


def run_comparison(
    scenario: Scenario, ik: RootIK, config: CompareSettings, progress: bool = False
) -> list[dict[str, object]]:
    """Every (method, noise, seed) run of ``config``, in that nested order."""
    steps = config.search.steps
    tasks = [
        (m, scenario, ik, s, seed, steps, config.search)
        for m in config.methods
        for s in config.noise_levels
        for seed in range(config.seeds)
    ]
    return run_tasks(
        run_method, tasks, config.backend, config.n_jobs, config.scheduler, progress=progress
    )


def summary(runs: list[dict[str, object]]) -> list[dict[str, object]]:
    """Per (method, noise): :func:`~handgrasp.results.summarise` of its seeds."""
    groups: dict[tuple[str, float], list[dict]] = {}
    for r in runs:
        groups.setdefault((r["method"], r["noise"]), []).append(r)
    out = []
    for (method, noise), rs in groups.items():
        final = np.array([r["final_error_m"] for r in rs])
        first = np.array([r["first_step_under_1cm"] or -1 for r in rs])
        stats = summarise(final, first, sum(r["wall_s"] for r in rs))
        out.append({"method": method, "noise": noise, **stats})
    return out


def markdown_table(rows: list[dict[str, object]], steps: int) -> str:
    """``compare.md``: one line per noise level and method."""
    lines = [
        f"Budget: {steps} evaluations a run. E: noise-free error of the answer (eq. 3).",
        "",
        "| σn | method | median E (mm) | IQR E (mm) | within 1 cm "
        "| median evaluations after which the answer stays under 1 cm |",
        "|---:|---|---:|---:|---:|---:|",
    ]
    for r in sorted(rows, key=lambda r: r["noise"]):
        first = r["first_step_under_1cm_median"]
        reach = f"{first:.0f} ({r['seeds_settled_under_1cm']}/{r['seeds']})" if first else "never"
        iqr = f"{r['final_error_q1_m'] * 1e3:.2f} - {r['final_error_q3_m'] * 1e3:.2f}"
        lines.append(
            f"| {r['noise']:g} | {r['method']} | {r['final_error_median_m'] * 1e3:.2f} | {iqr} "
            f"| {r['share_within_1cm']:.0%} | {reach} |"
        )
    return "\n".join(lines) + "\n"


def figure(runs: list[dict[str, object]], methods: Sequence[str], noise_levels: Sequence[float]):
    """The noise-free error of each method's answer after every evaluation (solid: what it
    would return if stopped there; median and IQR band over seeds), and beside it, dashed and
    faint, that of the poses it evaluated (exploration included, smoothed by a trailing mean
    over 1 % of the budget); a panel per noise level."""
    import matplotlib.pyplot as plt

    n = len(noise_levels)
    window = max(1, runs[0]["error_m"].size // 100)
    width_in = max(5.5, 4.2 * n)
    fig, axes = plt.subplots(1, n, figsize=(width_in, 4.5), sharey=True, squeeze=False,
                             layout="constrained")
    for ax, noise in zip(axes[0], noise_levels, strict=True):
        for k, method in enumerate(methods):
            rs = [r for r in runs if r["method"] == method and r["noise"] == noise]
            answer = np.stack([r["answer_error_m"] for r in rs]) * 1e3
            proposals = trailing_mean(np.stack([r["error_m"] for r in rs]) * 1e3, window)
            x = np.arange(1, answer.shape[1] + 1)
            q1, med, q3 = np.percentile(answer, [25, 50, 75], axis=0)
            ax.plot(x, med, color=f"C{k}", lw=1.2, label=f"{method}: answer ({len(rs)} seeds)")
            ax.fill_between(x, q1, q3, color=f"C{k}", alpha=0.2, lw=0)
            ax.plot(x, np.median(proposals, axis=0), color=f"C{k}", lw=0.7, ls="--", alpha=0.45,
                    label=f"{method}: evaluated poses")
        ax.axhline(SOLVED_M * 1e3, color="0.5", lw=0.8, ls=":")
        ax.set(title=f"σn = {noise:g}", xlabel="evaluations", yscale="log")
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("noise-free E (mm)")
    title = ("solid: E of the answer each method would return after that many evaluations, "
             "median and interquartile band over seeds; dashed: median E of the poses it "
             f"evaluated, trailing mean over {window} evaluations")
    # constrained layout keeps the title inside; wrap it to the width (about 14 chars per inch)
    fig.suptitle(textwrap.fill(title, int(width_in * 14)), fontsize=9)
    axes[0, 0].legend(fontsize=7)
    return fig


def write_outputs(
    out: Path, scenario: Scenario, runs: list[dict[str, object]], config: CompareSettings, ik: str
) -> list[dict[str, object]]:
    """compare.json, compare_curves.npz, compare.md and compare.png in ``out``."""
    rows = summary(runs)
    out.mkdir(parents=True, exist_ok=True)
    write_compare(out / "compare.json", compare_document(config.to_json(), scenario, ik, runs,
                                                         rows))
    with atomic_path(out / "compare_curves.npz", suffix=".npz") as tmp:
        np.savez_compressed(
            tmp,
            error_m=np.stack([r["error_m"] for r in runs]),
            answer_error_m=np.stack([r["answer_error_m"] for r in runs]),
            method=np.array([r["method"] for r in runs]),
            noise=np.array([r["noise"] for r in runs]),
            seed=np.array([r["seed"] for r in runs]),
        )
    write_text_atomic(out / "compare.md", markdown_table(rows, config.search.steps))
    save_figure_atomic(figure(runs, config.methods, config.noise_levels), out / "compare.png")
    return rows
