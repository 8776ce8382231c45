"""The summary of ``handgrasp reproduce`` (``summary.json``, ``"format":
"handgrasp.summary/2"``): this module alone assembles, writes and reads it. Its JSON Schema is
``docs/formats/summary.schema.json`` (docs/formats.md §"Reproduce summary").

Layout::

    {"format": "handgrasp.summary/2", "scenario", "contacts_m", "bounds", "hand",
     "noise_levels": [{"noise", "seeds", "final_error_median_m", ...}, ...],  # one a level
     "config": {...},                    # ReproduceSettings, whole
     "total_wall_s": float,              # the searches' wall time, summed over the levels
     "fig8_trial": {"noise", "seed"}}    # the trial Fig. 8 shows
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

from ..hand import Hand
from ..hand.documents import hand_json
from ..scenarios import Scenario
from ..util.documents import checked_document, format_tag
from ..util.files import read_json, write_json_atomic
from .results import scenario_fields

#: The ``format`` of the summaries this version writes.
SUMMARY_FORMAT = format_tag("summary")
#: The keys a summary read back must have.
SUMMARY_KEYS = ("scenario", "contacts_m", "bounds", "hand", "noise_levels", "config",
                "total_wall_s")


def summary_document(scenario: Scenario, hand: Hand, levels: Sequence[Mapping[str, object]],
                     config: Mapping[str, object]) -> dict[str, object]:
    """The summary of one experiment: the scenario and hand it ran on, one entry per noise
    level (its ``noise`` and :func:`~.results.summarise` of its trials) and the settings
    (``ReproduceSettings.to_json``); ``total_wall_s`` sums the levels' ``wall_s``."""
    return {
        "format": SUMMARY_FORMAT,
        **scenario_fields(scenario),
        "hand": hand_json(hand),
        "noise_levels": [dict(lv) for lv in levels],
        "config": dict(config),
        "total_wall_s": float(sum(lv["wall_s"] for lv in levels)),
    }


def with_figure_trial(doc: Mapping[str, object], noise: float, seed: int) -> dict[str, object]:
    """``doc`` with ``fig8_trial``: the noise level and seed of the trial Fig. 8 shows."""
    return {**doc, "fig8_trial": {"noise": float(noise), "seed": int(seed)}}


def write_summary(path: str | os.PathLike, doc: Mapping[str, object]) -> None:
    """Write a summary (all or nothing)."""
    write_json_atomic(path, dict(doc))


def read_summary(path: str | os.PathLike) -> dict[str, object]:
    """A summary file read back: of this format (or without one, from 0.2) with every key of
    :data:`SUMMARY_KEYS`, else a one-line :class:`~handgrasp.util.validation.InputError`."""
    return checked_document(read_json(path, "summary file"), "summary", path, SUMMARY_KEYS)
