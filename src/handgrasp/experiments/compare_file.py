"""The comparison document of ``handgrasp compare`` (``compare.json``, ``"format":
"handgrasp.compare/2"``): this module alone assembles, writes and reads it. Its JSON Schema is
``docs/formats/compare.schema.json`` (docs/formats.md §"Comparison").

Layout::

    {"format": "handgrasp.compare/2",
     "config": {...CompareSettings, "method_settings", "scenario", "contacts_m", "bounds",
                "ik"},
     "runs": [{"method", "noise", "seed", "final_error_m", "final_objective_m",
               "first_step_under_1cm", "evaluations", "wall_s", "pose"}, ...],
     "summary": [{"method", "noise", "seeds", "final_error_median_m", ...}, ...]}

``final_error_m`` is eq. 3's E of a run's answer (the sum of its contact errors),
``final_objective_m`` what the search minimised there
(:func:`~handgrasp.experiments.methods.run_method`); the per-evaluation curves of the runs
are kept in ``compare_curves.npz``, not here.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

from ..scenarios import Scenario
from ..util.documents import checked_document, format_tag
from ..util.files import read_json, write_json_atomic
from .results import scenario_fields

#: The ``format`` of the comparisons this version writes.
COMPARE_FORMAT = format_tag("compare")
#: The per-evaluation curves of a run: in compare_curves.npz rather than in the document.
CURVES = ("error_m", "answer_error_m")
#: The keys a comparison read back must have.
COMPARE_KEYS = ("config", "runs", "summary")


def compare_document(config: Mapping[str, object], scenario: Scenario, ik: str,
                     runs: Sequence[Mapping[str, object]],
                     rows: Sequence[Mapping[str, object]]) -> dict[str, object]:
    """The document of one comparison: its settings (``CompareSettings.to_json``) with the
    scenario and the finger IK (``"default"`` or the model file given), every run without its
    :data:`CURVES`, and the summary ``rows`` per method and noise level."""
    return {
        "format": COMPARE_FORMAT,
        "config": {**config, **scenario_fields(scenario), "ik": ik},
        "runs": [{k: v for k, v in r.items() if k not in CURVES} for r in runs],
        "summary": [dict(r) for r in rows],
    }


def write_compare(path: str | os.PathLike, doc: Mapping[str, object]) -> None:
    """Write a comparison (all or nothing)."""
    write_json_atomic(path, dict(doc))


def read_compare(path: str | os.PathLike) -> dict[str, object]:
    """A comparison file read back: of this format (or without one, from 0.2) with every key
    of :data:`COMPARE_KEYS`, else a one-line :class:`~handgrasp.util.validation.InputError`."""
    return checked_document(read_json(path, "comparison file"), "compare", path, COMPARE_KEYS)
