"""The smallest signed distance along line segments: the core of capsule penetration.

A capsule (segment a-b swept by a radius r) penetrates an object by
``max(0, r - min_t f(a + t (b - a)))``, ``t`` in [0, 1], where f is the signed distance. These
functions find ``min_t f`` for N segments at once, in lockstep (one vectorised call of f per
step, no Python loop over segments). They are trusted: finite arrays. Every value they return
is f at a point of the segment, so they never undershoot the true minimum. Where the minimum
is at least ``r`` (the capsule does not touch) any value >= ``r`` may come back.

The segments come *coordinate-major*: ``a`` and ``u = b - a`` are arrays (3, N) whose rows
are contiguous x, y and z, and ``f_slope(p, u)`` answers f and its slope ``∇f · u`` along the
segment at points p (3, N). NumPy works on such arrays about 3x faster than on (N, 3) ones,
whose every step reduces or broadcasts over an axis of 3, and one call covers the three
coordinates (a dot product is ``(p * u).sum(0)``: two calls). On a grasp's batch the arrays
are short enough that the number of NumPy calls, not their length, sets the time: the steps
keep their whole state in one (8, N) array, gathered and updated in one call each.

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
#: f and its slope along u at points: (p (3, N), u (3, N)) -> (f (N,), ∇f · u (N,)).
FSlope = Callable[[Array, Array], tuple[Array, Array]]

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
    t = -(a * u).sum(0) / np.maximum((u * u).sum(0), 1e-30)
    p = a + np.minimum(np.maximum(t, 0.0), 1.0) * u
    return np.sqrt((p * p).sum(0))


def _open_brackets(open_: NDArray[np.intp], f0: Array, f1: Array, s0: Array, s1: Array,
                   least: Array, radius: Array, dtype: np.dtype) -> Array:
    """The state of the open segments ``open_`` of :func:`min_convex`, one column each: the
    bracket's ends (t, f, slope at t = 0, then at t = 1), the least f found and the radius,
    (8, M) of ``dtype``."""
    state = np.empty((8, open_.size), dtype)
    state[0], state[3] = 0.0, 1.0
    state[1], state[2], state[4], state[5] = f0[open_], s0[open_], f1[open_], s1[open_]
    state[6], state[7] = least[open_], radius[open_]
    return state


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
    uu = np.concatenate([u, u], axis=1)
    f, s = f_slope(np.concatenate([a, a + u], axis=1), uu)  # both ends in one call
    f0, f1, s0, s1 = f[:n], f[n:], s[:n], s[n:]
    out = np.minimum(f0, f1)
    open_ = np.flatnonzero((s0 < 0.0) & (s1 > 0.0))  # else the minimum is at an end
    if open_.size == 0:
        return out
    # a segment settles once its bound reaches its radius or its least value, and its answer
    # is kept from then on (it depends on its own steps only)
    state = _open_brackets(open_, f0, f1, s0, s1, out, radius, a.dtype)
    seg = np.concatenate([a, u]).take(open_, axis=1)  # (6, M): a, u
    for step in range(steps + 1):
        lo, f_lo, s_lo, hi, f_hi, s_hi, best, r = state
        # the tangents at lo and hi cross at t (s_lo <= 0 < s_hi: inside [lo, hi]); by
        # convexity f >= their crossing value on [lo, hi], where the minimum lies
        t = (f_hi - f_lo + s_lo * lo - s_hi * hi) / (s_lo - s_hi)
        bound = f_lo + s_lo * (t - lo)
        go = (bound < r) & (best - bound > tol)
        if step == steps:  # out of steps: the least values found
            out[open_] = best
            break
        if not go.all():
            settled = np.flatnonzero(~go)
            out[open_.take(settled)] = best.take(settled)
            if settled.size == go.size:
                break
            keep = np.flatnonzero(go)  # the segments still open go on
            open_, state, seg, t = open_[keep], state.take(keep, axis=1), seg.take(keep,
                                                                               axis=1), t[keep]
        _tangent_step(f_slope, seg, state, t)
    return out


def _tangent_step(f_slope: FSlope, seg: Array, state: Array, t: Array) -> None:
    """One step of :func:`min_convex` on its open segments, in place on ``state``: f and its
    slope at ``t`` (kept 1 % of the bracket inside it), the least f updated, and the bracket
    narrowed to the side where the minimum lies."""
    lo, hi, best = state[0], state[3], state[6]
    margin = 0.01 * (hi - lo)
    t = np.minimum(np.maximum(t, lo + margin), hi - margin)
    new = np.empty((3, t.size), state.dtype)
    new[0] = t
    new[1], new[2] = f_slope(seg[:3] + t * seg[3:], seg[3:])
    np.minimum(best, new[1], out=best)
    rising = new[2] > 0.0  # the minimum lies in [lo, t]; else in [t, hi]
    np.copyto(state[3:6], new, where=rising)
    np.copyto(state[0:3], new, where=~rising)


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
        f, s = f_slope(a + t * u, u)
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
    f, s = f_slope((a[:, None] + t * u[:, None]).reshape(3, -1), np.tile(u, samples))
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
