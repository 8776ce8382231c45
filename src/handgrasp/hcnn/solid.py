"""The evaluation of hand poses against an object with volume (issue 9: eq. 3 extended).

A contact is a surface point and its outward normal; the fingertip pad touches it when the
distal capsule's end lies at ``contact + r_pad * normal`` (the pad sits on the surface, not
the bone). For a hand pose:

1. each involved target is expressed in its finger's root frame and every expert of the
   finger IK proposes joint angles (:func:`proposals`);
2. each proposal's three segment capsules are tested against the object
   (:meth:`~handgrasp.objects.shape.Shape.capsule_penetration_unchecked`), and per finger the
   proposal with the least ``contact error + w_pen * penetration`` wins (collision-aware expert
   choice); a finger that is not involved takes, of a few fixed postures, the one that
   penetrates least;
3. ``E = Σ contact errors + w_pen · Σ penetration depths (every finger capsule and the palm) +
   w_self · Σ overlaps between fingers``.

The reward stays ``r = 1 - tanh(E / E_scale)`` plus the noise, so every search runs on it
unchanged. The weights are :class:`CollisionWeights` (chosen by measured sweeps, README).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..hand import Hand
from ..hand.kinematics import chain_tips, world_to_root_points
from ..hand.overlap import SelfOverlap
from ..hand.rotations import transform_from_pose
from ..hand.volume import N_PALM, PART_NAMES, HandVolume

Array = NDArray[np.float64]
Index = NDArray[np.intp]

#: Poses evaluated at once: the arrays of one chunk stay in the CPU's cache (per pose about
#: 15 capsules of 7 rows; larger chunks are slower per pose on this machine, smaller ones pay
#: NumPy's call overhead more often).
CHUNK = 512


@dataclass(frozen=True)
class CollisionWeights:
    """Weights of the penetration terms of E (metres of contact error per metre of depth)."""

    penetration: float = 3.0
    """w_pen: on every hand capsule's depth into the object."""
    self_penetration: float = 1.0
    """w_self: on the overlap of capsules of different fingers (and of a finger with the
    palm)."""


@dataclass(frozen=True)
class Evaluation:
    """Everything the object-aware evaluation measured, for a batch of poses (...).

    Attributes
    ----------
    total : (...) metres, E
    contact_errors : (..., 5) metres, pad centre to target (0 for fingers not involved)
    q : (..., 5, 4) radians
    depth_by_part : (..., 16) metres, deepest penetration of each part of
        :data:`~handgrasp.hand.volume.PART_NAMES` into the object
    self_penetration : (..., P) metres, overlap of each self-penetration pair
    """

    total: Array
    contact_errors: Array
    q: Array
    depth_by_part: Array
    self_penetration: Array


def proposals(ik: Any, hand: Hand, targets: Array) -> tuple[Array, Array]:
    """Every proposal of a finger IK and its forward-kinematics error.

    An IK with ``proposals_root`` (the FCNN: one proposal per expert) gives them all; any other
    IK (``solve_root`` only) counts as a single proposal.

    Parameters
    ----------
    targets : (N, 5, 3) metres in each finger's root frame

    Returns
    -------
    q : (N, 5, K, 4) radians;  err : (N, 5, K) metres (``inf`` for unused expert slots)
    """
    if hasattr(ik, "proposals_root"):
        return ik.proposals_root(targets)
    q = ik.solve_root(targets)
    err = np.linalg.norm(chain_tips(q, hand.segment_lengths) - targets, axis=-1)
    return q[:, :, None, :], err[:, :, None]


def _idle_postures(hand: Hand) -> Array:
    """Postures a finger that is not involved may take: straight, relaxed, curled. (C, 5, 4)"""
    lo, hi = hand.joint_limits[..., 0], hand.joint_limits[..., 1]
    curled = np.clip(0.85 * hi, lo, hi)
    curled[:, 0] = 0.0
    return np.stack([hand.rest_posture(), hand.flexed_posture(), curled])


@dataclass(frozen=True)
class SolidGraspEvaluator:
    """Evaluation of hand poses for a scenario with an object (see the module docstring).

    Attributes
    ----------
    hand : Hand
    ik : finger IK (``solve_root``; ``proposals_root`` for the collision-aware expert choice)
    contacts : (5, 3) metres in W, on the object's surface
    normals : (5, 3) outward unit normals at the contacts
    involved : (5,) bool
    object : a :class:`~handgrasp.objects.shape.Shape`
    weights : CollisionWeights
    """

    hand: Hand
    ik: Any
    contacts: Array
    normals: Array
    involved: NDArray[np.bool_]
    object: Any
    weights: CollisionWeights = field(default_factory=CollisionWeights)
    volume: HandVolume = field(init=False, repr=False)
    pad_targets: Array = field(init=False, repr=False)
    idle: Array = field(init=False, repr=False)
    overlap: SelfOverlap = field(init=False, repr=False)

    def __post_init__(self) -> None:
        volume = HandVolume(self.hand)
        object.__setattr__(self, "volume", volume)
        pads = self.contacts + volume.pad_radius[:, None] * self.normals
        object.__setattr__(self, "pad_targets", np.where(self.involved[:, None], pads, 0.0))
        object.__setattr__(self, "idle", _idle_postures(self.hand))
        object.__setattr__(self, "overlap", SelfOverlap(volume))

    @classmethod
    def for_scenario(cls, hand: Hand, ik: Any, scenario: Any,
                     weights: CollisionWeights | None = None) -> SolidGraspEvaluator:
        return cls(hand, ik, scenario.contacts, scenario.normals, scenario.involved,
                   scenario.object, weights or CollisionWeights())

    # ------------------------------------------------------------------------- evaluation
    def evaluate(self, pose: NDArray) -> tuple[Array, Array, Array]:
        """E, the contact errors (..., 5) and the joint angles (..., 5, 4) of hand poses
        (..., 6): the interface every search uses."""
        ev = self.details(pose)
        return ev.total, ev.contact_errors, ev.q

    def details(self, pose: NDArray) -> Evaluation:
        """The whole evaluation of hand poses (..., 6), metres and radians.

        The collision-aware choice tests experts in increasing order of their contact error
        and keeps, per finger, the least cost; an expert whose contact error is at least the
        best cost found cannot beat it (the cost is at least the contact error) and is not
        tested. The closest expert goes first, for every finger at once; then every other
        expert that can still win, all at once (the same choice as testing them one by one).
        Poses go in chunks of :data:`CHUNK`.
        """
        pose = self.hand.check_pose(pose)  # the one check of the poses
        lead = pose.shape[:-1]
        flat = pose.reshape(-1, 6)
        parts = [self._chunk(flat[i:i + CHUNK]) for i in range(0, len(flat), CHUNK)] or [
            self._chunk(flat)]
        joined = [np.concatenate(x) if len(parts) > 1 else x[0] for x in zip(*parts, strict=True)]
        total, contact, q, by_part, overlap = joined
        return Evaluation(total.reshape(lead), contact.reshape(lead + (5,)),
                          q.reshape(lead + (5, 4)), by_part.reshape(lead + (len(PART_NAMES),)),
                          overlap.reshape(lead + overlap.shape[-1:]))

    def _chunk(self, pose: Array) -> tuple[Array, ...]:
        """:meth:`details` of poses (n, 6): E, contact errors, q, depths by part, overlaps."""
        n = pose.shape[0]
        H2W = transform_from_pose(pose)  # (n, 4, 4)
        targets = world_to_root_points(self.hand.root2hand, H2W, self.pad_targets)
        qk, errk = proposals(self.ik, self.hand, targets)  # (n, 5, K, 4), (n, 5, K)
        frames, palm = self._frames_in_object(H2W)
        w = self.weights
        q = np.empty((n, 5, 4))
        q[:] = self.idle[0]
        contact = np.zeros((n, 5))
        depth = np.zeros((n, 5, 3))
        inv = self.involved
        if inv.any():
            self._choose_experts(frames, qk, errk, q, contact, depth)
        if not inv.all():  # idle fingers: the fixed posture that penetrates least
            rows, fingers = np.nonzero(np.broadcast_to(~inv, (n, 5)))
            c = self.idle.shape[0]
            qs = self.idle[:, fingers].transpose(1, 0, 2).reshape(-1, 4)  # (M * C, 4)
            d = self._finger_depths(np.take(frames, np.repeat(rows * 5 + fingers, c), axis=2),
                                    qs, np.repeat(fingers, c)).reshape(-1, c, 3)
            pick = np.argmin(d.sum(-1), axis=-1)
            m = np.arange(rows.size)
            q[rows, fingers] = qs.reshape(-1, c, 4)[m, pick]
            depth[rows, fingers] = d[m, pick]
        d_palm = self.object.capsule_depths_local(
            palm[0].reshape(3, -1), palm[1].reshape(3, -1),
            np.broadcast_to(self.volume.radii[:N_PALM, None], (N_PALM, n)).reshape(-1),
        ).reshape(N_PALM, n)
        overlap = self.overlap(q)
        total = (contact.sum(-1) + w.penetration * (depth.sum((-1, -2)) + d_palm.sum(0))
                 + w.self_penetration * overlap.sum(-1))
        by_part = np.concatenate([d_palm.max(0)[:, None], depth.reshape(n, 15)], -1)
        return total, contact, q, by_part, overlap

    def _frames_in_object(self, H2W: Array) -> tuple[Array, Array]:
        """Each finger's root frame in the object's frame O, composed once: (4, 3, n * 5), the
        axes x, y, z and the origin (coordinate rows, (pose, finger) flattened); and the palm
        capsules in O, (2, 3, 4, n): starts and b - a."""
        obj = self.object.pose
        R_O, t_O = obj.rotation, obj.position_m
        R = np.einsum("ji,njk->nik", R_O, H2W[:, :3, :3])  # H2O rotation, (n, 3, 3)
        t = (H2W[:, :3, 3] - t_O) @ R_O  # (n, 3)
        root = self.hand.root2hand
        cols = np.concatenate([root[:, :3, 0].T, root[:, :3, 1].T, root[:, :3, 2].T,
                               root[:, :3, 3].T], axis=1)  # (3, 20): x, y, z, o of each root
        frames = np.matmul(R, cols)  # (n, 3, 20)
        frames[:, :, 15:] += t[:, :, None]
        frames = np.ascontiguousarray(frames.reshape(-1, 3, 4, 5).transpose(2, 1, 0, 3))
        ends = self.volume.palm_H  # (4, 2, 3)
        start = np.einsum("nij,pj->inp", R, ends[:, 0]) + t.T[:, :, None]
        u = np.einsum("nij,pj->inp", R, ends[:, 1] - ends[:, 0])
        palm = np.stack([start, u]).transpose(0, 1, 3, 2)  # (2, 3, 4, n)
        return frames.reshape(4, 3, -1), np.ascontiguousarray(palm)

    def _choose_experts(self, frames: Array, qk: Array, errk: Array, q: Array, contact: Array,
                        depth: Array) -> None:
        """The collision-aware expert choice (see :meth:`details`): fills q, contact and
        depth (n, 5, ...) of the involved fingers in place."""
        n, _, K = errk.shape
        w_pen = self.weights.penetration
        inv = np.broadcast_to(self.involved, (n, 5))
        order = np.argsort(errk, axis=-1)  # (n, 5, K), ties: the lower expert first
        err_sorted = np.take_along_axis(errk, order, axis=-1)
        # 1. the closest expert of every involved finger
        cell = np.flatnonzero(inv & np.isfinite(err_sorted[..., 0]))  # (pose * 5 + finger)
        fingers = cell % 5
        k0 = order.reshape(-1, K)[cell, 0]
        qs = qk.reshape(-1, K, 4)[cell, k0]
        d = self._finger_depths(frames if cell.size == frames.shape[2] else
                                np.take(frames, cell, axis=2), qs, fingers)
        err = err_sorted.reshape(-1, K)[cell, 0]
        best = err + w_pen * d.sum(-1)
        q.reshape(-1, 4)[cell] = qs
        contact.reshape(-1)[cell] = err
        depth.reshape(-1, 3)[cell] = d
        if K == 1:
            return
        # 2. every other expert that can still win: its contact error below the best cost
        rest = err_sorted.reshape(-1, K)[cell, 1:]  # (M, K - 1), inf for unused slots
        row, rank = np.nonzero(rest < best[:, None])
        if row.size == 0:
            return
        c2 = cell[row]
        k = order.reshape(-1, K)[c2, rank + 1]
        qs2 = qk.reshape(-1, K, 4)[c2, k]
        d2 = self._finger_depths(np.take(frames, c2, axis=2), qs2, c2 % 5)
        cost = np.full(rest.shape, np.inf)
        cost[row, rank] = rest[row, rank] + w_pen * d2.sum(-1)
        slot = np.full(rest.shape, -1)
        slot[row, rank] = np.arange(row.size)
        pick = np.full(len(cell), -1)
        for r in range(K - 1):  # in increasing contact error: the first least cost wins
            win = cost[:, r] < best
            best = np.where(win, cost[:, r], best)
            pick = np.where(win, slot[:, r], pick)
        won = np.flatnonzero(pick >= 0)
        j = pick[won]
        q.reshape(-1, 4)[cell[won]] = qs2[j]
        contact.reshape(-1)[cell[won]] = rest[row[j], rank[j]]
        depth.reshape(-1, 3)[cell[won]] = d2[j]

    def _finger_depths(self, f: Array, q: Array, fingers: Index) -> Array:
        """Depths (M, 3) of the three segment capsules of finger postures ``q`` (M, 4) of
        fingers ``fingers`` (M,) whose root frames in O are ``f`` (4, 3, M) (as
        :meth:`_frames_in_object`).

        The chain in its root frame is ``(rho cos q1, rho sin q1, -h)``, so segment k runs
        along ``l_k (cos a_k axis - sin a_k z)`` (``axis = cos q1 x + sin q1 y``, a_k the
        segment's flexion angle), all in O from the root frame's columns."""
        m = len(q)
        qt = np.ascontiguousarray(q.T)  # (4, M)
        angle = np.empty((4, m))
        angle[0] = qt[0]
        angle[1] = qt[1]
        np.add(angle[1], qt[2], out=angle[2])
        np.add(angle[2], qt[3], out=angle[3])
        a32 = angle.astype(np.float32)  # float32 trig: 10-20x faster, 1e-8 m on a finger
        cos, sin = np.cos(a32).astype(float), np.sin(a32).astype(float)
        axis = cos[0] * f[0] + sin[0] * f[1]  # (3, M)
        lengths = self.hand.segment_lengths.T[:, fingers]  # (3, M)
        seg = (lengths * cos[1:])[:, None] * axis - (lengths * sin[1:])[:, None] * f[2]
        start = np.empty((3, 3, m))  # (coordinate, segment, posture)
        start[:, 0] = f[3]
        np.add(f[3], seg[0], out=start[:, 1])
        np.add(start[:, 1], seg[1], out=start[:, 2])
        radii = self.volume.segment_radii.T[:, fingers]  # (3, M)
        d = self.object.capsule_depths_local(start.reshape(3, -1),
                                             seg.transpose(1, 0, 2).reshape(3, -1),
                                             radii.reshape(-1))
        return d.reshape(3, m).T
