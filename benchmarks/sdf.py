"""Objects: signed-distance grid build time and accuracy, and query throughput.

- Grid build (default GridSettings, no cache) for the shipped mug and a 10,000-face bumpy ball
  (a UV sphere of radius 5 cm with radial bumps, non-convex): wall and CPU seconds, median
  over ``--builds`` builds.
- Grid error near the surface: |ours - trimesh.proximity.signed_distance| (sign flipped) at
  points offset along the normal of surface samples by U(-5, 5) mm, kept where the exact
  |d| <= 5 mm: median, p99, max in mm.
- Throughput: ``signed_distance_unchecked`` (points/s, 100,000 points near the object) and
  ``capsule_penetration_unchecked`` (capsules/s, 75,000 capsules 20-50 mm long near the
  object: about one search step of 1000 trials x 5 fingers x 5 experts x 3 segments), and
  the capsule error against 2001-point dense sampling of the same shape (for meshes: of the
  same grid), over all capsules and over the grazing ones (deepest point < 1 mm inside).

    python benchmarks/sdf.py [--builds 3] [--repeats 5] [--points 4000]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import tempfile
import time

import numpy as np
import trimesh
from common import machine, median_seconds, print_table, write_json

from handgrasp.objects import Box, Cylinder, MeshObject, Sphere, asset_path
from handgrasp.objects.sdf_build import build_grid
from handgrasp.objects.sdf_grid import GridSettings


def bumpy_ball(faces: int = 10_000, radius: float = 0.05) -> trimesh.Trimesh:
    """A UV sphere of about ``faces`` faces with radial bumps (+-15 %): non-convex, watertight."""
    count = int(round(np.sqrt(faces / 4))) + 1
    mesh = trimesh.creation.uv_sphere(radius=1.0, count=[count, count])
    v = mesh.vertices
    theta = np.arccos(np.clip(v[:, 2], -1, 1))
    phi = np.arctan2(v[:, 1], v[:, 0])
    r = radius * (1 + 0.15 * np.sin(5 * theta) * np.cos(4 * phi))
    return trimesh.Trimesh(v * r[:, None], mesh.faces, process=True)


def timed_builds(mesh: trimesh.Trimesh, builds: int) -> dict:
    wall, cpu = [], []
    for _ in range(builds):
        t0, c0 = time.perf_counter(), time.process_time()
        grid = build_grid(mesh, GridSettings())
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return {"faces": len(mesh.faces), "nodes": int(grid.values.size),
            "grid_shape": list(grid.values.shape), "spacing_m": grid.spacing,
            "build_wall_s": statistics.median(wall), "build_cpu_s": statistics.median(cpu),
            "build_wall_all_s": wall}


def near_surface(shape, rng, n, spread=0.005):
    p, nrm = shape.sample_surface(rng, n)
    return p + nrm * rng.uniform(-spread, spread, (n, 1))


def grid_error(obj: MeshObject, n: int) -> dict:
    p = near_surface(obj, np.random.default_rng(1), n)
    t0 = time.perf_counter()
    exact = -trimesh.proximity.signed_distance(obj.mesh, p)
    trimesh_s = time.perf_counter() - t0
    keep = np.abs(exact) <= 0.005
    err = np.abs(obj.signed_distance(p) - exact)[keep] * 1e3
    return {"points": int(keep.sum()), "median_mm": float(np.median(err)),
            "p99_mm": float(np.percentile(err, 99)), "max_mm": float(err.max()),
            "trimesh_exact_points_per_s": n / trimesh_s}


def capsules(shape, rng, n):
    centre = near_surface(shape, rng, n, spread=0.012)
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    half = rng.uniform(0.010, 0.025, (n, 1))
    return centre - half * u, centre + half * u, rng.uniform(0.005, 0.010, n)


def capsule_error(shape, n: int = 2000) -> dict:
    a, b, r = capsules(shape, np.random.default_rng(3), n)
    got = shape.capsule_penetration(a, b, r)
    t = np.linspace(0, 1, 2001)
    pts = a[:, None] + t[None, :, None] * (b - a)[:, None]
    ref = np.maximum(r - shape.signed_distance(pts).min(axis=1), 0.0)
    err = np.abs(got - ref) * 1e3
    grazing = r - ref > -1e-3  # the segment's deepest point less than 1 mm inside
    return {"capsule_p99_mm": float(np.percentile(err, 99)), "capsule_max_mm": float(err.max()),
            "grazing_share": float(np.mean(grazing)),
            "capsule_grazing_max_mm": float(err[grazing].max()),
            "penetrating_share": float(np.mean(ref > 0))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--builds", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--points", type=int, default=4000, help="points for the grid error")
    args = parser.parse_args()
    load_before = os.getloadavg()
    mug_mesh = trimesh.load_mesh(asset_path("mug.obj"))
    ball_mesh = bumpy_ball()
    builds = {"mug": timed_builds(mug_mesh, args.builds),
              "bumpy_ball_10k": timed_builds(ball_mesh, args.builds)}
    with tempfile.TemporaryDirectory() as cache:
        ball_path = os.path.join(cache, "bumpy_ball.ply")
        ball_mesh.export(ball_path)
        meshes = {"mug": MeshObject.from_file(asset_path("mug.obj"), cache_dir=cache),
                  "bumpy_ball_10k": MeshObject.from_file(ball_path, cache_dir=cache)}
        t0 = time.perf_counter()
        MeshObject.from_file(asset_path("mug.obj"), cache_dir=cache)
        cache_load_s = time.perf_counter() - t0
    for name, obj in meshes.items():
        builds[name].update(grid_error(obj, args.points))
    build_rows = [[name, r["faces"], r["nodes"], r["build_wall_s"], r["build_cpu_s"],
                   r["median_mm"], r["p99_mm"], r["max_mm"]] for name, r in builds.items()]

    shapes = {"box": Box([0.1, 0.045, 0.2]), "cylinder": Cylinder(0.033, 0.12),
              "sphere": Sphere(0.035), **meshes}
    speed, speed_rows = {}, []
    for name, shape in shapes.items():
        rng = np.random.default_rng(0)
        p = near_surface(shape, rng, 100_000, spread=0.02)
        a, b, r = capsules(shape, rng, 75_000)
        t_sdf = median_seconds(lambda s=shape, p=p: s.signed_distance_unchecked(p), args.repeats)
        t_cap = median_seconds(lambda s=shape, a=a, b=b, r=r:
                               s.capsule_penetration_unchecked(a, b, r), args.repeats)
        rec = {"sdf_points_per_s": len(p) / t_sdf, "capsules_per_s": len(a) / t_cap,
               "capsule_step_75k_s": t_cap, "sdf_ns_per_point": t_sdf / len(p) * 1e9,
               "capsule_us_per_capsule": t_cap / len(a) * 1e6, **capsule_error(shape)}
        speed[name] = rec
        speed_rows.append([name, rec["sdf_points_per_s"], rec["capsules_per_s"],
                           rec["capsule_step_75k_s"], rec["capsule_p99_mm"],
                           rec["capsule_max_mm"], rec["capsule_grazing_max_mm"]])
    load_after = os.getloadavg()
    t1 = print_table(["mesh", "faces", "grid nodes", "build wall s", "build CPU s",
                      "error median mm", "p99 mm", "max mm"], build_rows)
    print()
    t2 = print_table(["shape", "signed_distance points/s", "capsules/s", "75k capsules s",
                      "capsule err p99 mm", "max mm", "grazing max mm"], speed_rows)
    print(f"\ncache load of the mug grid: {cache_load_s:.3f} s; load average before "
          f"{load_before[0]:.2f}, after {load_after[0]:.2f} (2 shared cores)")
    path = write_json("sdf", {
        "machine": machine(),
        "trimesh": trimesh.__version__,
        "settings": dataclasses.asdict(GridSettings()),
        "grid": builds,
        "queries": speed,
        "cache_load_mug_s": cache_load_s,
        "load_average_before_after": [load_before, load_after],
        "table_md": t1 + "\n\n" + t2,
        "time": time.time(),
    })
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
