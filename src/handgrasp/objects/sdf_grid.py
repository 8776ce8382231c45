"""A signed-distance grid of a watertight mesh: built once (exact near the surface), queried by
trilinear interpolation (the mesh's hot path).

The build is in :mod:`.sdf_build`, the cache in :mod:`.sdf_cache`.

Query (:meth:`SDFGrid.distance`, :meth:`SDFGrid.distance_normal`,
:meth:`SDFGrid.distance_gradient`): trilinear interpolation of the node values and its analytic
gradient (normalised: the outward normal); the closest point is ``p - d n``. Outside the grid
box the answer is the distance to the closest point found at the box (an upper bound that is
exact along the normal). Interpolation error: zero where the distance is linear (near flat
faces), ``O(h²)`` curvature terms on smooth parts, and up to ``h / 2`` at kinks of the distance
field (thin walls' middle planes, concave corners): the benchmark (benchmarks/sdf.py) measures
it against trimesh's exact distance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..util.validation import positive_float, positive_int

Array = NDArray[np.float64]

#: Bump when the build changes, so old cache files are not used.
GRID_VERSION = 2


@dataclass(frozen=True)
class GridSettings:
    """How fine and how far the grid is exact.

    Attributes
    ----------
    resolution_m : float
        Grid spacing h (grown, and said so by the built grid's ``spacing``, when the box
        would need more than ``max_nodes`` nodes).
    band_m : float
        Nodes within this distance of the surface get the refined candidate search; the box
        is padded by ``band_m + 2 h``.
    max_nodes : int
    """

    resolution_m: float = 0.0008
    band_m: float = 0.007
    max_nodes: int = 16_000_000

    def __post_init__(self) -> None:
        positive_float(self.resolution_m, "grid resolution_m")
        positive_float(self.band_m, "grid band_m")
        positive_int(self.max_nodes, "grid max_nodes")

    def key(self) -> str:
        return f"v{GRID_VERSION}-h{self.resolution_m!r}-b{self.band_m!r}-n{self.max_nodes}"


@dataclass(frozen=True, eq=False)
class SDFGrid:
    """Signed distances (negative inside) at the nodes of a regular grid, in the mesh frame.

    Attributes
    ----------
    origin : array, shape (3,)
        Position of node (0, 0, 0), metres.
    spacing : float
        Node spacing h, metres.
    values : float32 array, shape (nx, ny, nz)
    """

    origin: Array
    spacing: float
    values: NDArray[np.float32]

    def __post_init__(self) -> None:
        values = np.ascontiguousarray(self.values, dtype=np.float32)
        values.setflags(write=False)
        object.__setattr__(self, "values", values)
        nx, ny, nz = values.shape
        s0, s1 = ny * nz, nz
        object.__setattr__(self, "_flat", values.reshape(-1).astype(float))  # queries in float64
        object.__setattr__(self, "_flat32", values.reshape(-1))  # and in float32 (the search)
        object.__setattr__(self, "_origin", self.origin.tolist())  # keeps float32 rows float32
        object.__setattr__(self, "_strides", (s0, s1, 1))
        object.__setattr__(self, "_top", (nx - 1, ny - 1, nz - 1))
        # corner (i, j, k) of a cell, i, j, k in {0, 1}, is entry 4 i + 2 j + k
        object.__setattr__(self, "_offsets", np.array(
            [0, 1, s1, s1 + 1, s0, s0 + 1, s0 + s1, s0 + s1 + 1])[:, None])

    @property
    def upper(self) -> Array:
        """Position of the last node, metres."""
        return self.origin + self.spacing * (np.array(self.values.shape) - 1)

    # Trusted queries: points (..., 3) finite, in the mesh frame.
    def distance(self, p: Array) -> Array:
        """Interpolated signed distance, shape (..., 3) -> (...)."""
        q = p.reshape(-1, 3)
        d, _, outside = self._interpolate(q, False)
        if np.any(outside):
            d[outside] = self._outside(q[outside])[0]
        return d.reshape(p.shape[:-1])

    def distance_normal(self, p: Array) -> tuple[Array, Array]:
        """Interpolated signed distance (...) and unit outward normal (..., 3)."""
        q = p.reshape(-1, 3)
        d, n, outside = self._interpolate(q, True)
        if np.any(outside):
            d[outside], n[outside] = self._outside(q[outside])
        return d.reshape(p.shape[:-1]), n.reshape(p.shape)

    def distance_gradient(self, p: Array) -> tuple[Array, Array]:
        """Interpolated signed distance (...) and the interpolant's gradient (..., 3), not
        normalised (the exact slope of the interpolant inside a cell; the capsule search uses
        it); outside the box, the unit normal."""
        q = p.reshape(-1, 3)
        d, g, outside = self._interpolate(q, True, unit=False)
        if np.any(outside):
            d[outside], g[outside] = self._outside(q[outside])
        return d.reshape(p.shape[:-1]), g.reshape(p.shape)

    def distance_rows(self, p: Array) -> Array:
        """:meth:`distance` at points given as coordinate rows (3, N) (the capsule search's
        layout)."""
        d, _, outside = self._trilinear(p[0], p[1], p[2], False)
        if outside.any():
            k = np.flatnonzero(outside)
            d[k] = self._outside_rows(p.take(k, axis=1))[0]
        return d

    def distance_slope_rows(self, p: Array, u: Array) -> tuple[Array, Array]:
        """Interpolated signed distance and the slope along u of the interpolant (the
        gradient of :meth:`distance_gradient` dotted with u), at points and directions given
        as coordinate rows (3, N)."""
        d, (gx, gy, gz), outside = self._trilinear(p[0], p[1], p[2], True)
        s = (gx * u[0] + gy * u[1] + gz * u[2]) * (1.0 / self.spacing)
        if outside.any():
            k = np.flatnonzero(outside)
            d[k], n = self._outside_rows(p.take(k, axis=1))
            s[k] = (n * u.take(k, axis=1)).sum(0)
        return d, s

    def _interpolate(self, q: Array, normal: bool,
                     unit: bool = True) -> tuple[Array, Array, NDArray[np.bool_]]:
        """Trilinear value (N,), its gradient (N, 3) (normalised if ``unit``; empty unless
        ``normal``), and whether each point (N, 3) lies outside the box (then the value is the
        nearest box point's)."""
        d, g, outside = self._trilinear(q[:, 0], q[:, 1], q[:, 2], normal)
        if not normal:
            return d, np.empty((0, 3)), outside
        grad = np.stack(g, axis=-1)
        return d, (_unit(grad) if unit else grad * (1.0 / self.spacing)), outside

    def _trilinear(self, x: Array, y: Array, z: Array,
                   gradient: bool) -> tuple[Array, tuple[Array, ...], NDArray[np.bool_]]:
        """Trilinear value (N,) at points given by coordinate rows, the gradient's rows in
        grid units (times the spacing; empty unless ``gradient``), and whether each point lies
        outside the box (then the value is the nearest box point's).

        Written per axis on 1-d arrays with the 8 corners as rows: about 0.12 us a point for
        the value and 0.15 us with the gradient (the gather of the corners dominates). Rows
        in float32 are answered in float32, from the grid's float32 values (the search's)."""
        inv = 1.0 / self.spacing
        outside = np.zeros(len(x), dtype=bool)
        index = np.zeros(len(x), dtype=np.intp)
        frac = []
        for k, c in enumerate((x, y, z)):
            g = (c - self._origin[k]) * inv
            gc = np.clip(g, 0.0, self._top[k])
            outside |= g != gc
            cell = np.minimum(np.floor(gc), self._top[k] - 1)
            frac.append(gc - cell)
            index += cell.astype(np.intp) * self._strides[k]
        flat = self._flat32 if x.dtype == np.float32 else self._flat
        v = flat[index + self._offsets]  # (8, N)
        fx, fy, fz = frac
        gz = 1.0 - fz
        a00, a01 = v[0] * gz + v[1] * fz, v[2] * gz + v[3] * fz
        a10, a11 = v[4] * gz + v[5] * fz, v[6] * gz + v[7] * fz
        gy = 1.0 - fy
        b0, b1 = a00 * gy + a01 * fy, a10 * gy + a11 * fy
        d = b0 + fx * (b1 - b0)
        if not gradient:
            return d, (), outside
        gx = 1.0 - fx
        return d, (b1 - b0, gx * (a01 - a00) + fx * (a11 - a10),
                   gx * gy * (v[1] - v[0]) + gx * fy * (v[3] - v[2])
                   + fx * gy * (v[5] - v[4]) + fx * fy * (v[7] - v[6])), outside

    def _outside_rows(self, p: Array) -> tuple[Array, Array]:
        """:meth:`_outside` on coordinate rows (3, K), in their dtype."""
        lo = self.origin.astype(p.dtype)[:, None]
        q = np.minimum(np.maximum(p, lo), self.upper.astype(p.dtype)[:, None])
        d, g, _ = self._trilinear(q[0], q[1], q[2], True)
        g = np.stack(g)
        size = np.sqrt((g * g).sum(0))
        n = np.where(size > 0, g / np.where(size > 0, size, 1.0), _UP.astype(p.dtype))
        off = p - (q - d * n)
        dist = np.sqrt((off * off).sum(0))
        return dist, off / np.where(dist > 0, dist, 1.0)

    def _outside(self, p: Array) -> tuple[Array, Array]:
        """Distance and normal from the closest point found at the box's nearest point."""
        q = np.clip(p, self.origin, self.upper)
        d, n, _ = self._interpolate(q, True)
        off = p - (q - d[:, None] * n)
        dist = np.sqrt(np.sum(off * off, axis=-1))
        return dist, off / np.where(dist > 0, dist, 1.0)[..., None]


_UP = np.array([[0.0], [0.0], [1.0]])


def _unit(g: Array) -> Array:
    n = np.sqrt(np.sum(g * g, axis=-1))
    return np.where((n > 0)[..., None], g / np.where(n > 0, n, 1.0)[..., None],
                    np.array([0.0, 0.0, 1.0]))
