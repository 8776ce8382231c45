"""The cache on disk of the meshes' signed-distance grids (:func:`load_or_build`), by content:
``sdf-<key>.npz`` in the cache folder (:mod:`handgrasp.util.cache`), the key the sha256 of the
mesh file's bytes, its scale, the grid settings and the repair's version (:func:`cache_key`).
A cached grid is never trusted blindly: a missing, truncated or unsound file is rebuilt
(:func:`~.sdf_build.build_grid`)."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import trimesh

from ..util.cache import cache_folder, keep_under_cap
from ..util.files import atomic_path, read_cached_arrays
from ..util.validation import InputError
from .repair import REPAIR_VERSION
from .sdf_build import build_grid
from .sdf_grid import GridSettings, SDFGrid


def default_cache_dir() -> Path:
    """``$HANDGRASP_CACHE_DIR``, else ``~/.cache/handgrasp`` (:mod:`handgrasp.util.cache`)."""
    return cache_folder()


def cache_key(content: bytes, scale: float, settings: GridSettings) -> str:
    """sha256 of the mesh file's bytes, the scale and the grid settings."""
    digest = hashlib.sha256(content)
    digest.update(f"|scale={scale!r}|{settings.key()}|repair{REPAIR_VERSION}".encode())
    return digest.hexdigest()


def load_or_build(mesh: trimesh.Trimesh, key: str, settings: GridSettings,
                  cache_dir: Path | None, closed: bool = True) -> tuple[SDFGrid, bool]:
    """The grid from ``cache_dir/sdf-<key>.npz`` when it is there and sound, else built and
    written there (atomically; a folder that cannot be written is skipped). ``closed``: see
    :func:`build_grid`. Returns the grid and whether it came from the cache."""
    cache_dir = default_cache_dir() if cache_dir is None else Path(cache_dir)
    path = cache_dir / f"sdf-{key}.npz"
    grid = _read_cache(path, key)
    if grid is not None:
        return grid, True
    grid = build_grid(mesh, settings, closed)
    try:
        cache_dir.mkdir(parents=True, exist_ok=True)
        with atomic_path(path, suffix=".npz") as tmp:
            np.savez(tmp, key=np.array(key), origin=grid.origin, spacing=np.array(grid.spacing),
                     values=grid.values)
        keep_under_cap(cache_dir, keep=path)
    except (OSError, InputError):
        pass
    return grid, False


def _read_cache(path: Path, key: str) -> SDFGrid | None:
    """The cached grid, or None when missing or unsound (then it is rebuilt)."""
    data = read_cached_arrays(path, key, ("origin", "spacing", "values"))
    if data is None:
        return None
    origin = np.asarray(data["origin"], dtype=float)
    values = np.asarray(data["values"], dtype=np.float32)
    if data["spacing"].shape != ():
        return None
    spacing = float(data["spacing"])
    if (origin.shape != (3,) or values.ndim != 3 or min(values.shape) < 2
            or not (np.all(np.isfinite(origin)) and np.isfinite(spacing) and spacing > 0)
            or not np.all(np.isfinite(values))):
        return None
    return SDFGrid(origin, spacing, values)
