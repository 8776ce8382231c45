"""The steps of the collision-aware expert choice
(:meth:`~.solid.SolidGraspEvaluator.details`) that are pure functions on its finger-major
cells: the closest expert of each cell, the postures of chosen experts, the idle fingers' least
penetrating posture, and the tie rule between the experts that may still win."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def expert_postures(qk: Array, finger: NDArray[np.intp], k: NDArray[np.intp],
                    pose: NDArray[np.intp]) -> Array:
    """The joint angles (4, M) of expert ``k`` of ``finger`` at pose ``pose`` (each (M,)) from
    the proposals ``qk`` (5, K, 4, n)."""
    _, K, _, n = qk.shape
    base = ((finger * K + k) * 4) * n + pose  # joint 0 of each choice
    return np.stack([qk.reshape(-1).take(base + j * n) for j in range(4)])


def closest_experts(err: Array) -> tuple[Array, NDArray[np.intp]]:
    """The first least error over the K experts of every (finger, pose) cell, err (5, K, n),
    and that expert, both flat (5 n,)."""
    e0 = err[:, 0].copy()
    k0 = np.zeros((5, err.shape[2]), dtype=np.intp)
    for k in range(1, err.shape[1]):
        closer = err[:, k] < e0
        np.copyto(e0, err[:, k], where=closer)
        k0[closer] = k
    return e0.reshape(-1), k0.reshape(-1)


def least_idle(idle_cell: NDArray[np.intp], qs_idle: Array, d_idle: Array, c: int, q: Array,
                depth: Array) -> None:
    """Idle fingers, in place in ``q`` (4, 5 n) and ``depth`` (3, 5 n): of the ``c`` fixed
    postures ``qs_idle`` (4, c M) with depths ``d_idle`` (3, c M), the one that penetrates
    least."""
    pick = np.argmin(d_idle.sum(0).reshape(c, -1), axis=0)
    m = np.arange(idle_cell.size)
    q[:, idle_cell] = qs_idle.reshape(4, c, -1)[:, pick, m]
    depth[:, idle_cell] = d_idle.reshape(3, c, -1)[:, pick, m]


def first_least(cost: Array, rest: Array, slot: NDArray[np.intp], best: Array,
                 best_err: Array) -> NDArray[np.intp]:
    """In increasing contact error, the first least cost wins (least cost, then error, then
    expert): the slot of the winning other expert per cell, -1 where the first choice
    (``best``, ``best_err``; updated in place) stays."""
    pick = np.full(best.size, -1)
    for j in range(cost.shape[0]):
        win = (cost[j] < best) | ((cost[j] == best) & (rest[j] < best_err))
        np.copyto(best, cost[j], where=win)
        np.copyto(best_err, rest[j], where=win)
        np.copyto(pick, slot[j], where=win)
    return pick
