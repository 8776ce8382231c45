"""A batch's ``run.json`` (``"format": "handgrasp-batch/1"``): this module alone assembles,
writes and reads it. Its JSON Schema is ``docs/formats/run.schema.json`` (docs/formats.md
§"Batch run").

Layout::

    {"format": "handgrasp-batch/1",
     "settings": {...},                      # BatchSettings.to_json: what decides the records
     "invocations": [{"started", "backend", "workers", "scheduler", "package_version",
                      "written", "verified", "lost", "wall_s", "verified_per_s"}, ...]}

One invocation is appended when a run starts (its first five fields) and completed when it
ends; a run killed on the way leaves its invocation with the first five only.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping

from ...util.files import read_json, write_json_atomic
from ...util.validation import InputError
from .records import package_version
from .settings import BatchSettings

#: Version of the batch folder's layout (``run.json``'s ``format``).
RUN_FORMAT = "handgrasp-batch/1"


def run_document(settings: BatchSettings) -> dict[str, object]:
    """A new batch's ``run.json``: its settings and no invocation yet."""
    return {"format": RUN_FORMAT, "settings": settings.to_json(), "invocations": []}


def invocation_started(backend: str, workers: int, scheduler: str | None) -> dict[str, object]:
    """The entry of an invocation as it starts: when (local time, to the second), where it
    runs and the handgrasp that runs it."""
    return {"started": time.strftime("%Y-%m-%dT%H:%M:%S"), "backend": backend,
            "workers": int(workers), "scheduler": scheduler,
            "package_version": package_version()}


def invocation_ended(written: int, verified: int, lost: int, wall_s: float,
                     verified_per_s: float) -> dict[str, object]:
    """What an invocation adds to its entry when it ends: the records it wrote, of those the
    verified ones, the grasps it lost, its wall time and the verified grasps per second."""
    return {"written": int(written), "verified": int(verified), "lost": int(lost),
            "wall_s": float(wall_s), "verified_per_s": float(verified_per_s)}


def write_run(path: str | os.PathLike, doc: Mapping[str, object]) -> None:
    """Write ``run.json`` (all or nothing)."""
    write_json_atomic(path, dict(doc))


def read_run(path: str | os.PathLike) -> tuple[dict[str, object], BatchSettings]:
    """``run.json`` read back with the settings it holds; one of another format, or one whose
    settings this version cannot read, is a one-line :class:`InputError`."""
    doc = read_json(path, "batch settings")
    if not isinstance(doc, dict):
        raise InputError(f"{path}: the top level must be a JSON object")
    if doc.get("format") != RUN_FORMAT:
        raise InputError(f"{path}: records of format {doc.get('format')!r}; this handgrasp "
                         f"reads {RUN_FORMAT!r}")
    if not isinstance(doc.get("invocations"), list):
        raise InputError(f"{path}: 'invocations' must be a list")
    try:
        return doc, BatchSettings.from_json(doc["settings"])
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"{path}: settings this version cannot read ({exc})") from None
