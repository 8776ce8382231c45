"""Convex decomposition of meshes for MuJoCo, with CoACD, cached on disk by content.

MuJoCo collides a mesh geom through its convex hull, so a non-convex object (a mug's handle)
must be given as several convex parts. :func:`convex_parts` splits a mesh with CoACD (Wei et
al., SIGGRAPH 2022) and keeps the parts in a cache folder under the sha256 of the mesh's
vertices and faces and of every CoACD setting, so a mesh is decomposed once per machine.
:func:`convex_parts_of_file` first looks for a decomposition shipped beside the mesh file
(``mug.obj`` -> ``mug.convex.npz``, written by :func:`write_shipped_parts`).

A mesh that is already convex within the threshold (every point of its convex hull within
``threshold`` times its box's diagonal of its surface, on the hull's vertices and 2,000 samples)
is one part, its hull, and CoACD does not run (CoACD split a 5 cm cube into 12 parts). A closed
mesh of more than :data:`SIMPLIFY_FACES` faces is decomposed from a simplified copy. While
CoACD runs, a progress bar on stderr shows the time spent (CoACD reports no progress of its
own; the bar is off when stderr is not a terminal).

The results are deterministic (CoACD's seed is fixed, every setting is passed explicitly, so
a change of CoACD's defaults cannot change them silently) and CoACD's log is silenced. Files
are written through a temporary file and a rename; a cache file that cannot be read, or that
holds another mesh's parts, is rebuilt.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
import trimesh
from numpy.typing import NDArray

from ..util.cache import cache_folder as util_cache_folder
from ..util.cache import keep_under_cap
from ..util.files import atomic_path, read_cached_arrays
from ..util.validation import InputError, positive_float

#: Environment variable naming the cache folder (default ``~/.cache/handgrasp``).
CACHE_ENV = "HANDGRASP_CACHE_DIR"
#: Suffix of a decomposition shipped beside its mesh file: ``mug.obj`` -> ``mug.convex.npz``.
SHIPPED_SUFFIX = ".convex.npz"
#: CoACD's concavity threshold (its default): lower gives more, finer parts.
DEFAULT_THRESHOLD = 0.05
#: Every other CoACD setting of a shipped decomposition (``write_shipped_parts``; CoACD 1.0.14's
#: defaults, the preprocessing resolution included, which older versions set to 30). A shipped
#: file is checked against these, so the mug's shipped parts stay what they were.
SHIPPED_SETTINGS: dict[str, object] = {
    "max_convex_hull": -1, "preprocess_mode": "auto", "preprocess_resolution": 50,
    "resolution": 2000, "mcts_nodes": 20, "mcts_iterations": 150, "mcts_max_depth": 3,
    "pca": False, "merge": True, "decimate": False, "max_ch_vertex": 256, "extrude": False,
    "extrude_margin": 0.01, "apx_mode": "ch", "seed": 0,
}
#: At intake: the same concavity threshold (the bound every part meets), a lighter search (60
#: MCTS iterations, the low end of CoACD's range: on a 2,000-face bumpy ball the same 26 parts
#: in 0.6 of the time), no manifold preprocessing of a closed mesh (CoACD's "auto" remeshed
#: closed random_urdfs meshes at resolution 50: 8-10 times slower, more parts).
COACD_SETTINGS: dict[str, object] = {**SHIPPED_SETTINGS, "mcts_iterations": 60}
#: A closed mesh with more faces is decomposed on a copy simplified to this many faces
#: (quadric edge collapse, libigl's qslim): the parts are only MuJoCo's collision geometry;
#: a 10,400-face bumpy ball took 48 s of CPU in full, 18 s from 2,000 faces (the copy within
#: 0.16 mm of it). benchmarks/meshes_as_they_come.py measures the parts against the mesh.
SIMPLIFY_FACES = 2000
_FORMAT = 1  # version of the cache file layout, part of the key


def convex_parts(
    mesh: trimesh.Trimesh,
    *,
    threshold: float = DEFAULT_THRESHOLD,
    cache_dir: str | os.PathLike | None = None,
) -> list[trimesh.Trimesh]:
    """Convex parts of a mesh (CoACD), from the cache when it holds them.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The object's surface, preferably closed (CoACD remeshes a non-manifold one).
    threshold : float
        CoACD's concavity threshold (> 0, relative to the mesh's size).
    cache_dir : path, optional
        Cache folder; default: ``$HANDGRASP_CACHE_DIR``, else ``~/.cache/handgrasp``. Parts are
        kept in its ``convex/`` subfolder.

    Returns
    -------
    list of trimesh.Trimesh
        Closed convex parts in the mesh's frame and units.
    """
    _, faces = _mesh_arrays(mesh)
    closed = bool(mesh.is_watertight and mesh.is_winding_consistent)
    settings = _settings(threshold, COACD_SETTINGS, closed)
    simplify = closed and len(faces) > SIMPLIFY_FACES
    return _cached_parts(mesh, settings, simplify, cache_dir)


def _cached_parts(mesh: trimesh.Trimesh, settings: dict[str, object], simplify: bool,
                  cache_dir: str | os.PathLike | None) -> list[trimesh.Trimesh]:
    """The parts from the cache, else the hull of a convex mesh, else CoACD's (on the mesh
    simplified to :data:`SIMPLIFY_FACES` faces when ``simplify``), then cached."""
    vertices, faces = _mesh_arrays(mesh)
    key = mesh_key(vertices, faces,
                   {**settings, "simplified_to": SIMPLIFY_FACES} if simplify else settings)
    folder = cache_folder(cache_dir) / "convex"
    path = folder / f"{key}.npz"
    parts = _read_parts(path, key)
    if parts is None:
        hull = convex_within(mesh, float(settings["threshold"]))  # type: ignore[arg-type]
        if hull is not None:
            parts = [(np.asarray(hull.vertices), np.asarray(hull.faces))]
        else:
            given = simplified(vertices, faces, SIMPLIFY_FACES) if simplify else (vertices, faces)
            parts = _run_coacd(*given, settings)
        try:
            folder.mkdir(parents=True, exist_ok=True)
            _write_parts(path, key, parts)
            keep_under_cap(folder.parent, keep=path)
        except OSError as exc:
            raise InputError(f"cannot write the cache folder {folder} (set {CACHE_ENV}): "
                             f"{exc}") from None
    return [_part_mesh(v, f) for v, f in parts]


def simplified(vertices: NDArray[np.float64], faces: NDArray[np.int64],
               target: int) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """A closed manifold mesh simplified to about ``target`` faces by quadric edge collapse
    (libigl's qslim); the mesh itself when the result is degenerate (under 4 faces).

    Parameters
    ----------
    vertices : array, shape (V, 3)
    faces : int array, shape (F, 3)
        Closed, consistently wound (qslim needs a manifold mesh).
    target : int

    Returns
    -------
    vertices (U, 3) and faces (G, 3)
    """
    import igl

    u, g, _, _ = igl.qslim(np.asfortranarray(vertices, dtype=np.float64),
                           np.asfortranarray(faces, dtype=np.int32), int(target))
    u, g = np.asarray(u, dtype=np.float64), np.asarray(g, dtype=np.int64)
    if len(g) < 4 or len(u) < 4 or not np.all(np.isfinite(u)):
        return vertices, faces
    used, remap = np.unique(g, return_inverse=True)  # qslim may leave vertices unused
    return u[used], remap.reshape(g.shape)


def convex_parts_of_file(
    path: str | os.PathLike,
    *,
    scale: float = 1.0,
    threshold: float = DEFAULT_THRESHOLD,
    cache_dir: str | os.PathLike | None = None,
) -> list[trimesh.Trimesh]:
    """Convex parts of a mesh file scaled by ``scale``: the decomposition shipped beside it
    (``<name>.convex.npz``) when it was made from this mesh with these settings (scaled: CoACD's
    threshold is relative to the mesh's size), else :func:`convex_parts` of the mesh as
    :func:`handgrasp.objects.read_mesh` reads and repairs it."""
    from ..objects.mesh import read_mesh

    path = Path(path)
    scale = positive_float(scale, "scale")
    shipped_path = shipped_parts_path(path)
    if shipped_path.is_file():
        vertices, faces = _mesh_arrays(load_mesh(path))
        shipped = _read_parts(shipped_path, mesh_key(vertices, faces, _settings(
            threshold, SHIPPED_SETTINGS, closed=False)))
        if shipped is not None:
            parts = [_part_mesh(v, f) for v, f in shipped]
            for part in parts:
                part.apply_scale(scale)
            return parts
    mesh, _ = read_mesh(path, scale)
    return convex_parts(mesh, threshold=threshold, cache_dir=cache_dir)


def write_shipped_parts(
    path: str | os.PathLike,
    *,
    threshold: float = DEFAULT_THRESHOLD,
    cache_dir: str | os.PathLike | None = None,
) -> Path:
    """Decompose a mesh file and write ``<name>.convex.npz`` beside it, for shipping with the
    package (declare it in pyproject.toml package-data). Returns the written path."""
    path = Path(path)
    mesh = load_mesh(path)
    vertices, faces = _mesh_arrays(mesh)
    settings = _settings(threshold, SHIPPED_SETTINGS, closed=False)
    key = mesh_key(vertices, faces, settings)
    parts = _cached_parts(mesh, settings, False, cache_dir)
    out = shipped_parts_path(path)
    _write_parts(out, key, [(np.asarray(p.vertices), np.asarray(p.faces)) for p in parts])
    return out


def shipped_parts_path(path: str | os.PathLike) -> Path:
    """Where the shipped decomposition of a mesh file lives: ``mug.obj`` -> ``mug.convex.npz``."""
    path = Path(path)
    return path.with_name(path.stem + SHIPPED_SUFFIX)


def cache_folder(cache_dir: str | os.PathLike | None = None) -> Path:
    """The cache folder: ``cache_dir``, else ``$HANDGRASP_CACHE_DIR``, else
    ``~/.cache/handgrasp``."""
    return util_cache_folder(cache_dir)


def mesh_key(vertices: NDArray[np.float64], faces: NDArray[np.int64],
             settings: dict[str, object]) -> str:
    """sha256 (hex) of the mesh's arrays (float64 and int64, with their shapes), the CoACD
    settings and the cache file layout."""
    h = hashlib.sha256()
    header = {"format": _FORMAT, "vertices": vertices.shape, "faces": faces.shape,
              "settings": settings}
    h.update(json.dumps(header, sort_keys=True).encode())
    h.update(np.ascontiguousarray(vertices, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(faces, dtype="<i8").tobytes())
    return h.hexdigest()


def load_mesh(path: str | os.PathLike) -> trimesh.Trimesh:
    """Read a mesh file as one triangle mesh; a missing or unreadable file is an
    :class:`InputError`."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"mesh file not found: {path}")
    try:
        mesh = trimesh.load(path, force="mesh")
    except Exception as exc:  # trimesh raises many kinds on bad files
        raise InputError(f"cannot read mesh {path}: {exc}") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise InputError(f"mesh {path} holds no triangles")
    return mesh


def convex_within(mesh: trimesh.Trimesh, threshold: float,
                  samples: int = 2000) -> trimesh.Trimesh | None:
    """The convex hull of ``mesh`` when every point of the hull (its vertices and ``samples``
    points uniform on it, a fixed seed) lies within ``threshold`` times the diagonal of the
    mesh's box of the mesh's surface; else None."""
    hull = mesh.convex_hull
    tolerance = threshold * float(np.linalg.norm(mesh.extents))
    points = np.concatenate([np.asarray(hull.vertices),
                             trimesh.sample.sample_surface(hull, samples, seed=0)[0]])
    _, distance, _ = trimesh.proximity.closest_point(mesh, points)
    return hull if float(np.max(distance)) <= tolerance else None


def _settings(threshold: float, base: dict[str, object], closed: bool) -> dict[str, object]:
    """CoACD's settings: ``base`` with the threshold; no manifold preprocessing when the mesh
    is ``closed``."""
    out = {"threshold": positive_float(threshold, "threshold"), **base}
    if closed:
        out["preprocess_mode"] = "off"
    return out


def _mesh_arrays(mesh: object) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    if not isinstance(mesh, trimesh.Trimesh):
        raise InputError(f"mesh must be a trimesh.Trimesh, got {type(mesh).__name__}")
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    if len(vertices) < 4 or len(faces) < 4:
        raise InputError(f"mesh needs at least 4 vertices and 4 faces, got {len(vertices)} and "
                         f"{len(faces)}")
    if not np.all(np.isfinite(vertices)):
        raise InputError("mesh vertices contain non-finite values (NaN or inf)")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise InputError("mesh faces index vertices that do not exist")
    return vertices, faces


Parts = list[tuple[NDArray[np.float64], NDArray[np.int64]]]


def _run_coacd(vertices: NDArray[np.float64], faces: NDArray[np.int64],
               settings: dict[str, object]) -> Parts:
    import sys
    import threading

    import coacd

    from ..util.progress import Progress

    coacd.set_log_level("error")
    done = threading.Event()
    bar = Progress(sys.stderr.isatty(), desc=f"convex parts (CoACD, concavity <= "
                   f"{settings['threshold']:g})", unit="s")

    def tick() -> None:  # CoACD releases the GIL: the bar counts seconds while it runs
        while not done.wait(1.0):
            bar.update()

    ticker = threading.Thread(target=tick, daemon=True)
    ticker.start()
    try:
        out = coacd.run_coacd(coacd.Mesh(vertices, faces.astype(np.int32)), **settings)
    finally:
        done.set()
        ticker.join()
        bar.close()
    parts = [(np.asarray(v, dtype=np.float64), np.asarray(f, dtype=np.int64)) for v, f in out]
    if not parts:
        raise InputError("CoACD found no convex parts of the mesh")
    return parts


def _part_mesh(vertices: NDArray[np.float64], faces: NDArray[np.int64]) -> trimesh.Trimesh:
    return trimesh.Trimesh(vertices=vertices.copy(), faces=faces.copy(), process=True)


def _write_parts(path: Path, key: str, parts: Parts) -> None:
    with atomic_path(path, suffix=".npz") as tmp, open(tmp, "wb") as fh:
        np.savez(
            fh,
            key=np.array(key),
            vertices=np.concatenate([v for v, _ in parts]),
            faces=np.concatenate([f for _, f in parts]),
            vertex_counts=np.array([len(v) for v, _ in parts], dtype=np.int64),
            face_counts=np.array([len(f) for _, f in parts], dtype=np.int64),
        )


def _read_parts(path: Path, key: str) -> Parts | None:
    """The parts stored at ``path`` for ``key``; None when the file is missing, unreadable,
    inconsistent or made for another key."""
    data = read_cached_arrays(path, key, ("vertices", "faces", "vertex_counts", "face_counts"))
    if data is None:
        return None
    vertices = np.asarray(data["vertices"], dtype=np.float64)
    faces = np.asarray(data["faces"], dtype=np.int64)
    nv = np.asarray(data["vertex_counts"], dtype=np.int64)
    nf = np.asarray(data["face_counts"], dtype=np.int64)
    ok = (
        vertices.ndim == 2 and vertices.shape[1] == 3 and faces.ndim == 2
        and faces.shape[1] == 3 and nv.ndim == 1 and nv.shape == nf.shape and len(nv) > 0
        and (nv >= 4).all() and (nf >= 4).all() and nv.sum() == len(vertices)
        and nf.sum() == len(faces) and np.isfinite(vertices).all()
    )
    if not ok:
        return None
    parts = list(zip(np.split(vertices, np.cumsum(nv)[:-1]),
                     np.split(faces, np.cumsum(nf)[:-1]), strict=True))
    if any(f.min() < 0 or f.max() >= len(v) for v, f in parts):
        return None
    return parts
