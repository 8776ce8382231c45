"""Convex decomposition (physics.decompose) of a small non-convex mesh: convex parts that cover
the mesh, the on-disk cache (hits, corrupt files rebuilt), shipped decompositions, bad input."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial import ConvexHull

from handgrasp.physics import decompose
from handgrasp.physics.decompose import (
    cache_folder,
    convex_parts,
    convex_parts_of_file,
    shipped_parts_path,
    write_shipped_parts,
)
from handgrasp.util.validation import InputError

S, H = 0.05, 0.05  # L-shape cell size and height (m)


def l_prism() -> trimesh.Trimesh:
    """An L-shaped prism built by hand: three S x S cells of an L, extruded by H (closed,
    outward winding, volume 3 S² H); its convex hull is 7/6 of it."""
    xy = np.array([(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)], float) * S
    v = np.r_[np.c_[xy, np.zeros(6)], np.c_[xy, np.full(6, H)]]
    bottom = [(3, 5, 4), (3, 0, 5), (3, 1, 0), (3, 2, 1)]  # fans from the reflex corner
    top = [(9, 10, 11), (9, 11, 6), (9, 6, 7), (9, 7, 8)]
    sides = [f for i in range(6) for f in ((i, (i + 1) % 6, (i + 1) % 6 + 6),
                                           (i, (i + 1) % 6 + 6, i + 6))]
    return trimesh.Trimesh(v, np.array(bottom + top + sides), process=False)


def inside_l(rng: np.random.Generator, count: int) -> np.ndarray:
    """Uniform points inside the L: a uniform cell of the three, uniform inside it."""
    cells = np.array([(0, 0), (1, 0), (0, 1)], float)[rng.integers(0, 3, count)]
    xy = (cells + rng.uniform(size=(count, 2))) * S
    return np.c_[xy, rng.uniform(0, H, count)]


_RUNS: dict[str, list] = {}  # CoACD's answers by mesh key, shared by the tests of this file


@pytest.fixture
def coacd_calls(monkeypatch):
    """Count the calls to CoACD; each distinct mesh and settings runs CoACD only once in this
    file (it is deterministic), to keep the tests fast."""
    calls = []
    run = decompose._run_coacd

    def spy(vertices, faces, settings):
        calls.append(1)
        key = decompose.mesh_key(vertices, faces, settings)
        if key not in _RUNS:
            _RUNS[key] = run(vertices, faces, settings)
        return [(v.copy(), f.copy()) for v, f in _RUNS[key]]

    monkeypatch.setattr(decompose, "_run_coacd", spy)
    return calls


def assert_parts_cover_the_l(parts, mesh, rng: np.random.Generator) -> None:
    """Points inside the L lie inside some part (to 0.5 mm: CoACD's hulls are approximate),
    and the parts do not stick out of the L's bounding box by more than that."""
    points = inside_l(rng, 2000)
    depth = np.full(len(points), np.inf)
    for part in parts:
        eq = ConvexHull(part.vertices).equations
        depth = np.minimum(depth, (points @ eq[:, :3].T + eq[:, 3]).max(axis=1))
    assert depth.max() <= 5e-4, depth.max()
    lo, hi = mesh.bounds
    for part in parts:
        assert (part.bounds[0] >= lo - 5e-4).all() and (part.bounds[1] <= hi + 5e-4).all()


def test_the_test_mesh_is_a_closed_non_convex_l():
    mesh = l_prism()
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert np.isclose(mesh.volume, 3 * S**2 * H)
    assert np.isclose(mesh.convex_hull.volume, 3.5 * S**2 * H)


def test_parts_are_convex_cover_the_mesh_and_keep_its_volume(tmp_path, capfd):
    mesh = l_prism()
    parts = convex_parts(mesh, cache_dir=tmp_path)
    out, err = capfd.readouterr()
    assert out == "" and err == "", "CoACD is silenced"
    assert len(parts) >= 2  # one convex piece cannot be the L
    for part in parts:
        assert part.is_watertight
        assert np.isclose(part.volume, ConvexHull(part.vertices).volume, rtol=1e-6)
    total = sum(p.volume for p in parts)
    assert abs(total - mesh.volume) <= 0.01 * mesh.volume
    assert_parts_cover_the_l(parts, mesh, np.random.default_rng(0))
    # Deterministic: a fresh run (another cache folder) gives the same parts.
    again = convex_parts(mesh, cache_dir=tmp_path / "other")
    assert [p.vertices.tolist() for p in again] == [p.vertices.tolist() for p in parts]


def test_the_second_call_reads_the_cache(tmp_path, coacd_calls):
    mesh = l_prism()
    first = convex_parts(mesh, cache_dir=tmp_path)
    assert len(coacd_calls) == 1
    files = list((tmp_path / "convex").glob("*.npz"))
    assert len(files) == 1 and len(files[0].stem) == 64  # sha256 hex
    second = convex_parts(mesh, cache_dir=tmp_path)
    assert len(coacd_calls) == 1
    assert len(first) == len(second)
    for a, b in zip(first, second, strict=True):
        assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)
    # Other settings or another mesh are other keys.
    convex_parts(mesh, threshold=0.1, cache_dir=tmp_path)
    moved = l_prism()
    moved.apply_translation([0.01, 0.0, 0.0])
    convex_parts(moved, cache_dir=tmp_path)
    assert len(coacd_calls) == 3
    assert len(list((tmp_path / "convex").glob("*.npz"))) == 3
    assert not list((tmp_path / "convex").glob(".*"))  # no temporary files left


@pytest.mark.parametrize("damage", ["garbage", "truncated", "other key"])
def test_a_corrupt_cache_file_is_rebuilt(tmp_path, coacd_calls, damage):
    mesh = l_prism()
    first = convex_parts(mesh, cache_dir=tmp_path)
    (path,) = (tmp_path / "convex").glob("*.npz")
    good = path.read_bytes()
    if damage == "garbage":
        path.write_bytes(b"not a zip file")
    elif damage == "truncated":
        path.write_bytes(good[: len(good) // 2])
    else:
        with np.load(path) as data:
            arrays = dict(data)
        arrays["key"] = np.array("0" * 64)
        np.savez(path, **arrays)
    rebuilt = convex_parts(mesh, cache_dir=tmp_path)
    assert len(coacd_calls) == 2
    assert [len(p.vertices) for p in rebuilt] == [len(p.vertices) for p in first]
    convex_parts(mesh, cache_dir=tmp_path)
    assert len(coacd_calls) == 2, "the rebuilt file is read"


def test_the_cache_folder_defaults_to_the_environment_then_home(tmp_path, monkeypatch):
    monkeypatch.setenv("HANDGRASP_CACHE_DIR", str(tmp_path / "env"))
    assert cache_folder() == tmp_path / "env"
    assert cache_folder(tmp_path / "given") == tmp_path / "given"
    monkeypatch.delenv("HANDGRASP_CACHE_DIR")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache_folder() == tmp_path / "home" / ".cache" / "handgrasp"


def test_a_shipped_decomposition_is_used_before_computing(tmp_path, coacd_calls):
    mesh_file = tmp_path / "assets" / "ell.stl"
    mesh_file.parent.mkdir()
    l_prism().export(mesh_file)
    shipped = write_shipped_parts(mesh_file, cache_dir=tmp_path / "cache")
    assert shipped == shipped_parts_path(mesh_file) == tmp_path / "assets" / "ell.convex.npz"
    assert len(coacd_calls) == 1
    fresh_cache = tmp_path / "empty"
    parts = convex_parts_of_file(mesh_file, scale=2.0, cache_dir=fresh_cache)
    assert len(coacd_calls) == 1 and not fresh_cache.exists(), "read from the shipped file"
    assert np.isclose(sum(p.volume for p in parts), 8 * 3 * S**2 * H, rtol=0.01)
    # Made with other settings: not used, computed (and cached) instead.
    convex_parts_of_file(mesh_file, threshold=0.1, cache_dir=fresh_cache)
    assert len(coacd_calls) == 2


def test_bad_meshes_are_refused(tmp_path):
    with pytest.raises(InputError, match="trimesh.Trimesh"):
        convex_parts(np.zeros((4, 3)), cache_dir=tmp_path)
    with pytest.raises(InputError, match="at least 4 vertices"):
        convex_parts(trimesh.Trimesh(np.eye(3), [[0, 1, 2]], process=False), cache_dir=tmp_path)
    bad = l_prism()
    bad.vertices[0, 0] = np.nan
    with pytest.raises(InputError, match="non-finite"):
        convex_parts(bad, cache_dir=tmp_path)
    with pytest.raises(InputError, match="threshold must be a finite number > 0"):
        convex_parts(l_prism(), threshold=0.0, cache_dir=tmp_path)
    with pytest.raises(InputError, match="mesh file not found"):
        convex_parts_of_file(tmp_path / "missing.obj", cache_dir=tmp_path)
    (tmp_path / "broken.stl").write_text("solid nothing\nendsolid nothing\n")
    with pytest.raises(InputError, match="broken.stl"):
        convex_parts_of_file(tmp_path / "broken.stl", cache_dir=tmp_path)


def test_a_convex_object_is_one_part_without_coacd(tmp_path, coacd_calls):
    cube = trimesh.creation.box((0.05, 0.05, 0.05))
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.03)
    for mesh in (cube, ball):
        parts = convex_parts(mesh, threshold=0.02, cache_dir=tmp_path)
        assert len(parts) == 1 and np.isclose(parts[0].volume, mesh.volume, rtol=1e-9)
    assert coacd_calls == []
    # the L is not convex within any threshold below its notch (its hull is 7/6 of it)
    assert decompose.convex_within(l_prism(), 0.05) is None
    assert decompose.convex_within(l_prism(), 0.3) is not None
    # a shallow dent within the threshold still counts as convex
    dented = trimesh.creation.icosphere(subdivisions=3, radius=0.03)
    top = dented.vertices[:, 2] > 0.0295
    dented.vertices[top] *= 0.97
    assert decompose.convex_within(dented, 0.02) is not None
    assert decompose.convex_within(dented, 0.001) is None


def fine_l() -> trimesh.Trimesh:
    """The L subdivided to 5,120 faces (more than decompose.SIMPLIFY_FACES), still closed."""
    v, f = np.asarray(l_prism().vertices), np.asarray(l_prism().faces)
    for _ in range(4):
        v, f = trimesh.remesh.subdivide(v, f)
    return trimesh.Trimesh(v, f, process=True)


def test_a_fine_closed_mesh_is_decomposed_from_a_simplified_copy(tmp_path, monkeypatch):
    seen = []
    run = decompose._run_coacd

    def spy(vertices, faces, settings):
        seen.append((len(faces), dict(settings)))
        return run(vertices, faces, settings)

    monkeypatch.setattr(decompose, "_run_coacd", spy)
    mesh = fine_l()
    assert mesh.is_watertight and len(mesh.faces) > decompose.SIMPLIFY_FACES
    parts = convex_parts(mesh, cache_dir=tmp_path)
    ((faces, settings),) = seen
    assert faces <= decompose.SIMPLIFY_FACES, "CoACD got the simplified copy"
    assert settings["preprocess_mode"] == "off" and settings["mcts_iterations"] == 60
    # the parts of the copy still cover the true L and stay in its box (as the coarse L's)
    assert_parts_cover_the_l(parts, mesh, np.random.default_rng(1))
    assert abs(sum(p.volume for p in parts) - mesh.volume) <= 0.01 * mesh.volume


def test_an_open_mesh_is_neither_simplified_nor_left_unpreprocessed(tmp_path, coacd_calls,
                                                                     monkeypatch):
    seen = []
    monkeypatch.setattr(decompose, "_run_coacd",
                        lambda v, f, s: seen.append((len(f), s["preprocess_mode"]))
                        or [(np.asarray(l_prism().vertices), np.asarray(l_prism().faces))])
    mesh = fine_l()
    mesh.update_faces(np.arange(len(mesh.faces)) != 0)  # one hole: open
    assert not mesh.is_watertight
    convex_parts(mesh, cache_dir=tmp_path)
    assert seen == [(len(mesh.faces), "auto")]


def test_simplified_keeps_a_closed_ball_closed_and_close():
    ball = trimesh.creation.icosphere(subdivisions=4, radius=0.03)
    v, f = decompose.simplified(np.asarray(ball.vertices), np.asarray(ball.faces), 500)
    small = trimesh.Trimesh(v, f, process=False)
    assert len(f) == 500 and small.is_watertight and small.is_winding_consistent
    assert len(np.unique(f)) == len(v), "no unused vertices"
    gap = np.abs(np.linalg.norm(v, axis=1) - 0.03)
    assert gap.max() <= 3e-4, gap.max()  # vertices near the sphere
    assert abs(small.volume / ball.volume - 1) < 0.02
    # qslim stops at a closed tetrahedron
    v, f = decompose.simplified(np.asarray(ball.vertices), np.asarray(ball.faces), 1)
    assert len(f) == 4 and trimesh.Trimesh(v, f, process=False).is_watertight


def test_the_shipped_mug_keeps_its_parts(tmp_path, coacd_calls):
    """The mug's shipped decomposition (made with SHIPPED_SETTINGS) is still the one used, so
    its hold verdicts do not move with the intake's lighter settings."""
    from handgrasp.objects.assets import asset_path
    from handgrasp.physics.scene import CONVEX_THRESHOLD

    mug = asset_path("mug.obj")
    parts = convex_parts_of_file(mug, threshold=CONVEX_THRESHOLD, cache_dir=tmp_path / "c")
    assert coacd_calls == [] and not (tmp_path / "c").exists()
    with np.load(shipped_parts_path(mug)) as data:
        assert len(parts) == len(data["vertex_counts"])
    assert decompose.COACD_SETTINGS != decompose.SHIPPED_SETTINGS
