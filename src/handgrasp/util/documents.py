"""What every JSON document of handgrasp shares (docs/formats.md): the version stamp
``"format": "handgrasp.<kind>/<version>"`` and the pose record
``{"position_m": [3], "rotation_deg": [3]}``.

Each document has one owner module that writes and reads it (docs/formats.md names them);
the owners stamp their documents with :func:`format_tag` and check what they read with
:func:`check_format`: a document without ``format`` is a version-0.2 file and is read as
before; one with a format this version does not know is refused with one line.

The pose record is the hand's pose and an object's frame alike: a position in metres and the
intrinsic x-y-z Euler angles of docs/formats.md §"Frames and poses", in degrees.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from .validation import InputError, vector3

#: The version of every document this package writes (``handgrasp.<kind>/2``).
FORMAT_VERSION = 2
#: The keys of a pose record.
POSE_KEYS = ("position_m", "rotation_deg")


def format_tag(kind: str) -> str:
    """The ``format`` value of a document of ``kind`` (``result``, ``contacts``, ...)."""
    return f"handgrasp.{kind}/{FORMAT_VERSION}"


def check_format(doc: Mapping[str, object], kind: str, where: object) -> None:
    """Accept a document of ``kind`` without ``format`` (version 0.2) or with this version's;
    refuse any other ``format`` with a one-line :class:`InputError`."""
    if "format" not in doc:
        return
    tag = doc["format"]
    if tag != format_tag(kind):
        raise InputError(f"{where}: unknown format {tag!r}; this handgrasp reads "
                         f"{format_tag(kind)!r} (or files without 'format', from 0.2)")


def checked_document(doc: object, kind: str, where: object, required: Sequence[str], *,
                     unstamped: bool = True) -> dict[str, object]:
    """``doc`` as a document of ``kind`` (:func:`check_format`; with ``unstamped`` False, a
    document without ``format`` is refused too) with the keys ``required``, else a one-line
    :class:`InputError` naming the first one missing."""
    if not isinstance(doc, Mapping):
        raise InputError(f"{where}: the top level must be a JSON object")
    if unstamped:
        check_format(doc, kind, where)
    elif doc.get("format") != format_tag(kind):
        raise InputError(f"{where}: {kind} of format {doc.get('format')!r}; this handgrasp "
                         f"reads {format_tag(kind)!r} only")
    missing = [k for k in required if k not in doc]
    if missing:
        raise InputError(f"{where} is not a {kind} file: {missing[0]!r} is missing")
    return dict(doc)


def pose_units_json(position_m: NDArray[np.float64],
                    rotation_deg: NDArray[np.float64]) -> dict[str, list[float]]:
    """The pose record of a position (3,) metres and a rotation (3,) degrees, as they are."""
    return {"position_m": np.asarray(position_m, dtype=float).tolist(),
            "rotation_deg": np.asarray(rotation_deg, dtype=float).tolist()}


def pose_json(pose: NDArray[np.float64]) -> dict[str, list[float]]:
    """The pose record of a pose (6,) in metres and radians."""
    pose = np.asarray(pose, dtype=float)
    return pose_units_json(pose[:3], np.rad2deg(pose[3:]))


def pose_units_from_json(data: object, where: str) -> tuple[NDArray[np.float64],
                                                              NDArray[np.float64]]:
    """A pose record's position (3,) metres and rotation (3,) degrees, as written; exactly the
    keys :data:`POSE_KEYS`, each a list of 3 finite numbers, else :class:`InputError`."""
    if not isinstance(data, Mapping):
        raise InputError(f"{where} must be an object with keys {list(POSE_KEYS)}")
    missing = [k for k in POSE_KEYS if k not in data]
    if missing:
        raise InputError(f"{where} is missing key(s) {missing}")
    extra = sorted(set(data) - set(POSE_KEYS))
    if extra:
        raise InputError(f"{where} has unknown key(s) {extra}; expected {list(POSE_KEYS)}")
    return (vector3(data["position_m"], f"{where}.position_m"),
            vector3(data["rotation_deg"], f"{where}.rotation_deg"))


def pose_from_json(data: object, where: str) -> NDArray[np.float64]:
    """A pose record as a pose (6,) in metres and radians (checked as
    :func:`pose_units_from_json` checks it)."""
    position, rotation_deg = pose_units_from_json(data, where)
    return np.r_[position, np.deg2rad(rotation_deg)]
