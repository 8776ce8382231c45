"""A batch's proposals file ``proposals/<object>.json`` (``"format": "handgrasp.proposals/2"``):
this module alone assembles, writes and reads it. Its JSON Schema is
``docs/formats/proposals.schema.json`` (docs/formats.md §"Batch proposals").

Layout::

    {"format": "handgrasp.proposals/2",
     "name": str,                 # the object's name in the batch
     "spec": {...} | None,        # its object document (None when the object failed)
     "contacts": [{...}, ...],    # contacts documents of the sets that held, best first
     "error": str | None,         # why the object failed (contacts then empty)
     "tries": int,                # the proposer's tries (not when the object failed)
     "screened": {"tested", "held"},  # the kept try's hold screening (idem)
     "wall_s": float}

Written once per object, atomically, before any of its grasps runs; read back only by the batch
that wrote it (to resume, and for the summary's proposals counts).
"""

from __future__ import annotations

import hashlib
import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path

from ...util.documents import checked_document, format_tag
from ...util.files import read_json, write_json_atomic
from ...util.validation import InputError

#: The ``format`` of the proposals files this version writes (and the only one it reads).
PROPOSALS_FORMAT = format_tag("proposals")
#: The batch folder's subfolder of proposals files.
PROPOSALS_DIR = "proposals"
#: The keys every proposals file has (``tries`` and ``screened`` too unless ``error``).
PROPOSALS_KEYS = ("name", "spec", "contacts", "error", "wall_s")


def proposals_path(out: Path, name: str) -> Path:
    """The proposals file of the object ``name`` in the batch folder ``out``: its name made
    safe for a file name, and a hash of it (two names that read alike stay apart)."""
    slug = re.sub(r"[^A-Za-z0-9._-]+", "_", name)[:80]
    return out / PROPOSALS_DIR / f"{slug}-{hashlib.sha256(name.encode()).hexdigest()[:8]}.json"


def proposals_document(name: str, wall_s: float, *, spec: Mapping[str, object] | None = None,
                       contacts: Sequence[Mapping[str, object]] = (), tries: int = 0,
                       tested: int = 0, held: int = 0,
                       error: str | None = None) -> dict[str, object]:
    """One object's proposals: its object document ``spec``, the ``contacts`` documents of the
    sets that held (best first), after ``tries`` tries of the proposer of which the kept one
    hold-tested ``tested`` sets and ``held`` held; or, with ``error``, why the object failed
    (no spec, no contacts). ``wall_s``: the proposer's wall time (s)."""
    if error is not None:
        return {"format": PROPOSALS_FORMAT, "name": name, "spec": None, "contacts": [],
                "error": error, "wall_s": float(wall_s)}
    return {"format": PROPOSALS_FORMAT, "name": name, "spec": None if spec is None else dict(spec),
            "contacts": [dict(c) for c in contacts], "error": None, "tries": int(tries),
            "screened": {"tested": int(tested), "held": int(held)}, "wall_s": float(wall_s)}


def write_proposals(path: str | os.PathLike, doc: Mapping[str, object]) -> None:
    """Write a proposals file (all or nothing), its folder created if missing."""
    Path(path).parent.mkdir(exist_ok=True)
    write_json_atomic(path, dict(doc))


def read_proposals(path: str | os.PathLike) -> dict[str, object]:
    """A proposals file read back; one of another format (or none: written before 0.3), a key
    of :data:`PROPOSALS_KEYS` missing, ``contacts`` not a list or, unless ``error``,
    ``screened`` not ``{"tested", "held"}`` is a one-line :class:`InputError`."""
    doc = checked_document(read_json(path, "proposals file"), "proposals", path,
                           PROPOSALS_KEYS, unstamped=False)
    if not isinstance(doc["contacts"], list):
        raise InputError(f"{path}: 'contacts' must be a list")
    screened = doc.get("screened")
    if doc["error"] is None and not (isinstance(screened, dict)
                                     and {"tested", "held"} <= set(screened)):
        raise InputError(f"{path}: 'screened' must be an object with 'tested' and 'held'")
    return doc
