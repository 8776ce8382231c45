"""The smallest signed distance along line segments: the core of capsule penetration.

A capsule (segment a-b swept by a radius r) penetrates an object by
``max(0, r - min_t f(a + t (b - a)))``, ``t`` in [0, 1], where f is the signed distance. These
functions find ``min_t f`` for N segments at once, in lockstep (one vectorised call of f per
step, no Python loop over segments). They are trusted: finite arrays. Every value they return
is f at a point of the segment, so they never undershoot the true minimum. Where the minimum
is at least ``r`` (the capsule does not touch) any value >= ``r`` may come back.

The segments come *coordinate-major*: ``a`` and ``u = b - a`` are arrays (3, N) whose rows
are contiguous x, y and z, and ``f_slope(x, y, z, ux, uy, uz)`` answers f and its slope
``∇f · u`` along the segment at points given the same way. NumPy works on such 1-d rows about
3x faster than on (N, 3) arrays, whose every step reduces or broadcasts over an axis of 3.

Both refine a bracket [lo, hi] around a minimum with *tangent steps*: the next point is where
the tangents of f at lo and hi cross, kept 1 % inside the bracket, and the bracket shrinks to
the side the new point's slope points to. At a kink of f (a segment passing an edge or a
corner) the tangents cross at the kink itself; on smooth parts each step halves the bracket or
better.

- :func:`min_convex`: f convex along the segment (the signed distance of any convex solid is).
  The two ends first: where the slope at a ≥ 0 the minimum is f(a), where the slope at b ≤ 0
  it is f(b), exactly (a capsule along a face: most of a grasp's). Otherwise the tangents
  bound the minimum from below (convexity): a segment stops once the bound reaches ``r`` (it
  cannot touch) or lies within ``tol`` of the least f found (then its answer is within
  ``tol`` of the exact minimum), else it takes another step, at most ``steps``. Only the
  segments still open are computed at each step.
- :func:`min_sampled`: any f (meshes). S samples, ends included; between each two the
  tangents estimate the dip (where the slope turns from falling to rising); the deepest
  estimate's interval gets ``steps`` tangent steps. A dip narrower than the sample spacing can
  still be missed: then the answer is at most ``L / (2 (S - 1))`` too high (L the length).

Cost: :func:`min_convex` calls ``f_slope`` on the 2 ends of every segment and on one point of
each segment still open per step (on the capsules of a grasp search near a block or a can,
2.2-2.3 points a segment on average); :func:`min_sampled` on S + k points per segment.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
#: f and its slope along u at points: (x, y, z, ux, uy, uz) -> (f, ∇f · u), all (N,).
FSlope = Callable[[Array, Array, Array, Array, Array, Array], tuple[Array, Array]]

#: Most tangent steps of :func:`min_convex` after the two ends.
CONVEX_STEPS = 12
#: :func:`min_convex` stops a segment once its lower bound is this close to its least value
#: (metres): every answer is within it of the exact minimum (0.01 mm: 50 times finer than
#: MuJoCo's agreement is asked to be; at 1e-6 m the search takes two more steps).
CONVEX_TOL_M = 1e-5


def point_segment_distance(point: Array, a: Array, b: Array) -> Array:
    """Distance from one point (3,) to segments a-b (N, 3) -> (N,)."""
    u = b - a
    w = point - a
    uu = np.einsum("ij,ij->i", u, u)
    t = np.clip(np.einsum("ij,ij->i", w, u) / np.where(uu > 0, uu, 1.0), 0.0, 1.0)
    d = w - t[:, None] * u
    return np.sqrt(np.einsum("ij,ij->i", d, d))


def origin_segment_distance(a: Array, u: Array) -> Array:
    """Distance from the origin to segments ``a + t u``, t in [0, 1], coordinate-major
    (3, N) -> (N,)."""
    ax, ay, az = a
    ux, uy, uz = u
    uu = ux * ux + uy * uy + uz * uz
    t = -(ax * ux + ay * uy + az * uz) / np.maximum(uu, 1e-30)
    t = np.minimum(np.maximum(t, 0.0), 1.0)
    x, y, z = ax + t * ux, ay + t * uy, az + t * uz
    return np.sqrt(x * x + y * y + z * z)


def _at(f_slope: FSlope, a: Array, u: Array, t: Array | float) -> tuple[Array, Array]:
    return f_slope(a[0] + t * u[0], a[1] + t * u[1], a[2] + t * u[2], u[0], u[1], u[2])


def min_convex(f_slope: FSlope, a: Array, u: Array, radius: Array, tol: float = CONVEX_TOL_M,
               steps: int = CONVEX_STEPS) -> Array:
    """``min_t f`` over segments ``a + t u`` for f convex along them; see the module notes.

    Parameters
    ----------
    f_slope : callable
        See :data:`FSlope`.
    a, u : array, shape (3, N)
        Segment starts and b - a, coordinate-major.
    radius : array, shape (N,)
        Capsule radii: a segment whose lower bound reaches its radius stops (any value >= the
        radius may come back for it).
    tol : float
        Stop a segment once its answer is known within ``tol`` (metres).
    steps : int
        Most tangent steps after the ends.

    Returns
    -------
    min_f : array, shape (N,)
    """
    n = a.shape[1]
    ends = np.concatenate([a, a + u], axis=1)
    uu = np.concatenate([u, u], axis=1)
    f, s = f_slope(ends[0], ends[1], ends[2], uu[0], uu[1], uu[2])  # both ends in one call
    f0, f1, s0, s1 = f[:n], f[n:], s[:n], s[n:]
    out = np.minimum(f0, f1)
    open_ = np.flatnonzero((s0 < 0.0) & (s1 > 0.0))  # else the minimum is at an end
    if open_.size == 0:
        return out
    # a segment settles once its bound reaches its radius or its least value; its answer is
    # kept from then on (so it depends on its own steps only, not on the other segments')
    lo, hi = np.zeros(open_.size, a.dtype), np.ones(open_.size, a.dtype)
    f_lo, f_hi, s_lo, s_hi = f0[open_], f1[open_], s0[open_], s1[open_]
    best, r = out[open_], radius[open_]
    (ax, ay, az), (ux, uy, uz) = np.take(a, open_, axis=1), np.take(u, open_, axis=1)
    for step in range(steps + 1):
        # the tangents at lo and hi cross at t (s_lo <= 0 < s_hi: inside [lo, hi]); by
        # convexity f >= their crossing value on [lo, hi], where the minimum lies
        t = (f_hi - f_lo + s_lo * lo - s_hi * hi) / (s_lo - s_hi)
        bound = f_lo + s_lo * (t - lo)
        go = (bound < r) & (best - bound > tol)
        if step == steps or not go.all():
            settled = ~go
            out[open_[settled]] = best[settled]
            if step == steps or not go.any():
                break
            go = np.flatnonzero(go)  # the segments still open go on
            open_, lo, hi, f_lo, f_hi, s_lo, s_hi, best, r, t = (
                x[go] for x in (open_, lo, hi, f_lo, f_hi, s_lo, s_hi, best, r, t))
            ax, ay, az, ux, uy, uz = (x[go] for x in (ax, ay, az, ux, uy, uz))
        margin = 0.01 * (hi - lo)
        t = np.minimum(np.maximum(t, lo + margin), hi - margin)
        f, s = f_slope(ax + t * ux, ay + t * uy, az + t * uz, ux, uy, uz)
        np.minimum(best, f, out=best)
        rising = s > 0.0  # the minimum lies in [lo, t]; else in [t, hi]
        falling = ~rising
        np.copyto(hi, t, where=rising)
        np.copyto(f_hi, f, where=rising)
        np.copyto(s_hi, s, where=rising)
        np.copyto(lo, t, where=falling)
        np.copyto(f_lo, f, where=falling)
        np.copyto(s_lo, s, where=falling)
    return out


def _tangent_steps(f_slope: FSlope, a: Array, u: Array, lo: Array, hi: Array, f_lo: Array,
                   f_hi: Array, s_lo: Array, s_hi: Array, best: Array, steps: int) -> Array:
    """Shrink brackets [lo, hi] (f and slopes s at both ends) by tangent steps; the least f."""
    for _ in range(steps):
        width = hi - lo
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (f_hi - f_lo + s_lo * lo - s_hi * hi) / (s_lo - s_hi)
        crossing = (s_lo < 0) & (s_hi > 0) & np.isfinite(t)
        t = np.where(crossing, np.clip(t, lo + 0.01 * width, hi - 0.01 * width),
                     lo + 0.5 * width)
        f, s = _at(f_slope, a, u, t)
        best = np.minimum(best, f)
        rising = s > 0
        hi, f_hi, s_hi = np.where(rising, t, hi), np.where(rising, f, f_hi), np.where(
            rising, s, s_hi)
        lo, f_lo, s_lo = np.where(rising, lo, t), np.where(rising, f_lo, f), np.where(
            rising, s_lo, s)
    return best


def min_sampled(f_slope: FSlope, a: Array, u: Array, samples: int, steps: int) -> Array:
    """``min_t f`` over segments ``a + t u`` for any f; see the module notes.

    Parameters
    ----------
    f_slope : callable
        See :data:`FSlope` (the slope may be that of any vector whose dot product with a
        direction is f's slope along it, e.g. an interpolant's gradient).
    a, u : array, shape (3, N)
        Segment starts and b - a, coordinate-major.
    samples : int
        Samples along each segment, ends included (>= 2).
    steps : int
        Tangent steps in the interval of the deepest estimated dip.

    Returns
    -------
    min_f : array, shape (N,)
    """
    n = a.shape[1]
    t = np.linspace(0.0, 1.0, samples, dtype=a.dtype)[:, None]  # sample-major: rows of N
    ux, uy, uz = u
    f, s = f_slope((a[0] + t * ux).ravel(), (a[1] + t * uy).ravel(), (a[2] + t * uz).ravel(),
                   np.tile(ux, samples), np.tile(uy, samples), np.tile(uz, samples))
    f, s = f.reshape(samples, n), s.reshape(samples, n)
    f0, f1, s0, s1 = f[:-1], f[1:], s[:-1], s[1:]
    t0, t1 = t[:-1], t[1:]
    dip = (s0 < 0) & (s1 > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        tc = np.clip((f1 - f0 + s0 * t0 - s1 * t1) / (s0 - s1), t0, t1)
        estimate = np.where(dip, f0 + s0 * (tc - t0), np.minimum(f0, f1))
    j = np.argmin(estimate, axis=0)
    r = np.arange(n)
    return _tangent_steps(f_slope, a, u, t0[j, 0], t1[j, 0], f0[j, r], f1[j, r], s0[j, r],
                          s1[j, r], f.min(axis=0), steps)
