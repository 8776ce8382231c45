"""The paper's experiment (§5): the block grasp at four noise levels, Figs. 7 and 8."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..hand import Hand
from ..hcnn import GraspEvaluator, RootIK, SearchSettings, TrialResults, run_trials
from ..scenarios import Scenario
from ..util.files import save_figure_atomic, write_text_atomic
from ..util.validation import InputError, nonnegative_float, positive_int
from .results import (
    SOLVED_M,
    answer_errors,
    first_step_settled,
    search_frames,
    summarise,
    trailing_mean,
    trial_result,
)
from .summary_file import summary_document, with_figure_trial, write_summary

NOISE_COLOURS = {0.2: "tab:red", 0.1: "tab:orange", 0.05: "tab:green", 0.0: "tab:blue"}


@dataclass(frozen=True)
class ReproduceSettings:
    """Settings of ``handgrasp reproduce`` (saved whole in ``summary.json``,
    :mod:`.summary_file`)."""

    noise_levels: tuple[float, ...] = (0.2, 0.1, 0.05, 0.0)
    """σ_n of the reward noise (paper §5)."""
    seeds: int = 10
    """Independent trials per noise level (seeds 0 .. seeds-1)."""
    figure_noise: float = 0.1
    """Noise level whose posture Fig. 8 shows (paper: 0.1)."""
    scenario: str = "paper-block"
    """Built-in scenario."""
    search: SearchSettings = field(default_factory=lambda: SearchSettings(kernels="reference"))
    """The search (steps, E_scale, SRV settings); the paper's experiment runs the reference
    (NumPy) kernels, whose numbers the README's table holds to the bit."""

    def __post_init__(self) -> None:
        positive_int(self.seeds, "seeds")
        if not self.noise_levels:
            raise InputError("noise levels must not be empty")
        for s in self.noise_levels:
            nonnegative_float(s, "noise")
        if self.figure_noise not in self.noise_levels:
            raise InputError("figure_noise must be one of the noise levels")

    def to_json(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class LevelRun:
    """One noise level's trials and the noise-free error of their answer after each step."""

    results: TrialResults
    answer_error_m: np.ndarray  # (seeds, steps), metres


def run_experiment(
    hand: Hand, ik: RootIK, scenario: Scenario, config: ReproduceSettings, progress: bool = False
) -> tuple[dict[float, LevelRun], dict]:
    """Run every noise level (one batch of ``seeds`` trials each) and summarise.

    The wall time is the search's; the answers' errors after each step (for Fig. 7b and the
    first step after which the answer stays under 1 cm) are evaluated after it."""
    evaluator = GraspEvaluator.for_scenario(hand, ik, scenario)
    seeds = np.arange(config.seeds)
    runs, levels = {}, []
    for noise in config.noise_levels:
        t0 = time.perf_counter()
        res = run_trials(
            evaluator,
            scenario.bounds,
            seeds,
            np.full(seeds.size, noise),
            config.search,
            progress=progress,
            desc=f"σn = {noise:g}",
        )
        wall = time.perf_counter() - t0
        answer_E = answer_errors(evaluator, res.answer_poses)
        runs[noise] = LevelRun(res, answer_E)
        levels.append(
            {"noise": noise, **summarise(res.final_error_m, first_step_settled(answer_E), wall)}
        )
    return runs, summary_document(scenario, hand, levels, config.to_json())


#: Fig. 7 smooths each trial's curve with a trailing mean over this many steps before taking
#: the median and quartiles over seeds (single steps are dominated by exploration and noise).
SMOOTH_STEPS = 25


def _band(ax, values: np.ndarray, colour: str, label: str, smooth: int = 1,
          **style) -> None:
    steps = np.arange(1, values.shape[1] + 1)
    q1, med, q3 = np.percentile(trailing_mean(values, smooth), [25, 50, 75], axis=0)
    ax.plot(steps, med, color=colour, label=label, **{"lw": 1.2, **style})
    ax.fill_between(steps, q1, q3, color=colour, alpha=0.2 if not style else 0.08, lw=0)


def figure7(runs: dict[float, LevelRun]):
    """Fig. 7: (a) the reinforcement the learner saw, median over seeds and interquartile band
    of each trial's trailing mean over ``SMOOTH_STEPS`` steps; (b) the noise-free error of the
    answer the search would return after each step (the greedy pose, solid: what the table's
    numbers measure), and beside it, dashed and fainter, the error of the proposals it
    sampled (trailing mean over ``SMOOTH_STEPS`` steps, exploration included); one colour per
    noise level."""
    import matplotlib.pyplot as plt

    fig, (ax_r, ax_e) = plt.subplots(1, 2, figsize=(12, 4.8))
    for noise, run in runs.items():
        res = run.results
        colour = NOISE_COLOURS.get(noise) or f"C{len(ax_r.lines)}"
        label = f"σn = {noise:g} ({res.seeds.size} seeds)"
        _band(ax_r, res.reward, colour, label, SMOOTH_STEPS)
        _band(ax_e, run.answer_error_m * 1000.0, colour, f"answer, {label}")
        _band(ax_e, res.error_m * 1000.0, colour, f"proposals, σn = {noise:g}", SMOOTH_STEPS,
              ls="--", alpha=0.45, lw=0.8)
    ax_r.set(
        xlabel="step",
        ylabel=f"reinforcement r as seen, noisy (mean of {SMOOTH_STEPS} steps)",
        title="a) reinforcement signal",
    )
    ax_e.axhline(SOLVED_M * 1e3, color="0.5", lw=0.8, ls=":")
    ax_e.set(
        xlabel="step",
        ylabel="noise-free error E, mm",
        yscale="log",
        title="b) error of the answer after each step (solid)\n"
        f"and of the sampled proposals (dashed, mean of {SMOOTH_STEPS} steps)",
    )
    for ax in (ax_r, ax_e):
        ax.grid(alpha=0.3)
    ax_r.legend(fontsize=8)
    ax_e.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    return fig


def figure8(hand: Hand, scenario: Scenario, results: TrialResults, b: int, noise: float):
    """Fig. 8: trial ``b``'s posture on the object, shaded, contacts marked, two views."""
    from ..hand.volume import HandVolume
    from ..util.rotations import transform_from_pose
    from ..view.figure import Scene, figure_scene
    from ..view.meshes import box_mesh, hand_mesh

    pose, q = results.final_pose[b], results.final_q[b]
    block = None
    if scenario.block_size_m is not None:
        block = box_mesh(np.asarray(scenario.block_size_m) / 2, transform_from_pose(np.zeros(6)))
    scene = Scene(
        hand=hand_mesh(HandVolume(hand), pose, q),
        object=block,
        contacts=scenario.contacts[scenario.involved],
        title=f"{scenario.name}: obtained posture, σn = {noise:g}, seed "
        f"{int(results.seeds[b])}, E = {results.final_error_m[b] * 1000:.1f} mm",
    )
    return figure_scene(scene)


def figure8_html(hand: Hand, ik: RootIK, scenario: Scenario, results: TrialResults,
                 b: int) -> str:
    """Fig. 8 as the interactive view: trial ``b``'s answer on the block, and its search."""
    from ..view.document import result_html

    evaluator = GraspEvaluator.for_scenario(hand, ik, scenario)
    doc = trial_result(hand, scenario, results, b)
    doc["history"]["frames"] = search_frames(evaluator, results, b)
    return result_html(doc, Path("."))


def median_trial(results: TrialResults) -> int:
    """Index of the trial whose final error is the median (the lower one for even counts):
    the posture Fig. 8 shows, a typical run rather than the best."""
    order = np.argsort(results.final_error_m)
    return int(order[(order.size - 1) // 2])


def write_outputs(
    out: Path, hand: Hand, ik: RootIK, scenario: Scenario, runs: dict, summary: dict,
    config: ReproduceSettings,
) -> None:
    """fig7.png, fig8.png, fig8.html and summary.json in ``out`` (each written atomically)."""
    save_figure_atomic(figure7(runs), out / "fig7.png")
    res = runs[config.figure_noise].results
    b = median_trial(res)
    save_figure_atomic(figure8(hand, scenario, res, b, config.figure_noise), out / "fig8.png")
    write_text_atomic(out / "fig8.html", figure8_html(hand, ik, scenario, res, b))
    write_summary(out / "summary.json", with_figure_trial(summary, config.figure_noise,
                                                          int(res.seeds[b])))
