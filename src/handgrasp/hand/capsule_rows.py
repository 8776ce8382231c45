"""The hand's capsules for many poses at once, as coordinate rows: the grasp search's layout.

The object-aware evaluation places every finger's root frame, the palm's capsules and each
proposal's segment capsules in the object's frame, for a batch of poses. :class:`CapsuleRows`
does it with one matrix product for all the frames of a batch and a few NumPy calls per batch
of finger postures, on *coordinate rows*: arrays whose leading axis is x, y, z, each row
contiguous over the batch (NumPy is about 3x faster on them than on (N, 3) arrays, whose every
step reduces or broadcasts over an axis of 3).

Each finger chain in its root frame is ``(rho cos q1, rho sin q1, -h)``
(:func:`~handgrasp.hand.kinematics.chain_points`), so segment k runs along
``l_k (cos a_k axis - sin a_k z)`` from the previous joint, ``axis = cos q1 x + sin q1 y``, a_k
the segment's flexion angle and x, y, z the root frame's axes. Trigonometry is float32
(NumPy's float64 cosine and sine are 10-20x slower here): about 6e-8 rad of rounding, 1e-8 m
on a finger.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .volume import N_PALM, HandVolume

Array = NDArray[np.float64]
Index = NDArray[np.intp]


def cos_sin32(angle: Array) -> tuple[Array, Array]:
    """cos and sin computed in float32, returned in float64 (float32 for float32 angles)."""
    a = angle.astype(np.float32, copy=False)
    c, s = np.cos(a), np.sin(a)
    if angle.dtype == np.float32:
        return c, s
    return c.astype(float), s.astype(float)


@dataclass(frozen=True, eq=False)
class CapsuleRows:
    """The capsules of one hand's volume for batches of poses (see the module notes).

    Attributes
    ----------
    volume : HandVolume
    columns : array, shape (3, 28)
        In H: the x, y, z axes and the origin of each finger's root frame (5 columns each),
        then the palm capsules' starts and their b - a (4 each).
    palm_reach : array, shape (4,)
        Half the length plus the radius of each palm capsule, metres.
    """

    volume: HandVolume
    columns: Array = field(init=False, repr=False)

    def __post_init__(self) -> None:
        root = self.volume.hand.root2hand
        palm = self.volume.palm_H
        cols = np.concatenate([root[:, :3, 0].T, root[:, :3, 1].T, root[:, :3, 2].T,
                               root[:, :3, 3].T, palm[:, 0].T, (palm[:, 1] - palm[:, 0]).T],
                              axis=1)
        cols.setflags(write=False)
        object.__setattr__(self, "columns", cols)
        object.__setattr__(self, "_lengths", self.volume.hand.segment_lengths.T.copy())
        object.__setattr__(self, "_radii", self.volume.radii[N_PALM:].reshape(5, 3).T.copy())
        reach = 0.5 * self.volume.hand.segment_lengths.T + self._radii  # (3, 5)
        object.__setattr__(self, "_reach", reach)
        palm = self.volume.palm_H
        palm_reach = (0.5 * np.linalg.norm(palm[:, 1] - palm[:, 0], axis=-1)
                      + self.volume.radii[:N_PALM])
        object.__setattr__(self, "palm_reach", palm_reach)

    def frames(self, R: Array, t: Array) -> tuple[Array, Array, Array]:
        """Root frames and palm capsules in a frame X, from the hand frames H2X of n poses.

        Parameters
        ----------
        R : array, shape (3, n, 3)
            H2X rotations, coordinate-major: ``R[i, p, k]`` is entry (i, k) of pose p's.
        t : array, shape (3, n)
            H2X translations.

        Returns
        -------
        roots : array, shape (4, 3, 5 * n)
            Each root frame's x, y, z axes and origin in X (coordinate rows over (finger,
            pose), pose fastest).
        palm_a, palm_u : array, shape (3, 4 * n)
            The palm capsules' starts in X and their b - a (over (capsule, pose), pose
            fastest).
        """
        n = R.shape[1]
        # per output coordinate c, (28, 3) @ (3, n): every column's coordinate c over the poses
        cols = np.matmul(self.columns.T, R.transpose(0, 2, 1))  # (3, 28, n)
        cols[:, 15:24] += t[:, None]  # root origins and palm starts are points
        roots = np.ascontiguousarray(cols[:, :20].reshape(3, 4, 5, n).transpose(1, 0, 2, 3))
        return (roots.reshape(4, 3, -1), cols[:, 20:24].reshape(3, -1),
                cols[:, 24:28].reshape(3, -1))

    @staticmethod
    def to_roots(roots: Array, points: Array) -> Array:
        """One point per finger (5, 3) in X into each finger's root frame, for every pose of
        ``roots`` (4, 3, 5 * n) (:meth:`frames`): shape (n, 5, 3)."""
        n = roots.shape[2] // 5
        d = points.T[:, :, None] - roots[3].reshape(3, 5, n)  # (3, 5, n)
        out = np.empty((3, 5, n))
        for k in range(3):
            axis = roots[k].reshape(3, 5, n)
            out[k] = axis[0] * d[0] + axis[1] * d[1] + axis[2] * d[2]
        return out.transpose(2, 1, 0)

    def finger_capsules(self, roots: Array, q: Array, fingers: Index,
                        extra: int = 0) -> tuple[Array, Array, Array, Array]:
        """The three segment capsules of M finger postures.

        Parameters
        ----------
        roots : array, shape (4, 3, M)
            The root frames of the postures' fingers (columns of :meth:`frames`' ``roots``),
            float64 or float32: the capsules come in their dtype.
        q : array, shape (4, M), radians
            Joint angles, joint-major.
        fingers : int array, shape (M,)
        extra : int
            Columns left at the end of every array (unset), for capsules the caller adds.

        Returns
        -------
        a, u : array, shape (3, 3 * M + extra)
            Segment starts and b - a (over (segment, posture), posture fastest).
        radius, reach : array, shape (3 * M + extra,)
            The capsules' radii, and their half lengths plus radii.
        """
        m, dtype = q.shape[1], roots.dtype
        angle = np.empty((4, m), dtype)  # abduction, then each segment's flexion angle
        angle[0] = q[0]
        angle[1] = q[1]
        np.add(angle[1], q[2], out=angle[2])
        np.add(angle[2], q[3], out=angle[3])
        cos, sin = cos_sin32(angle)
        axis = cos[0] * roots[0] + sin[0] * roots[1]  # (3, M)
        lengths = self._lengths.astype(dtype).take(fingers, axis=1)  # (3, M)
        a_all = np.empty((3, 3 * m + extra), dtype)
        u_all = np.empty((3, 3 * m + extra), dtype)
        a, u = a_all[:, :3 * m].reshape(3, 3, m), u_all[:, :3 * m].reshape(3, 3, m)
        np.subtract((lengths * cos[1:]) * axis[:, None], (lengths * sin[1:]) * roots[2][:, None],
                    out=u)  # (coordinate, segment, posture)
        a[:, 0] = roots[3]
        np.add(roots[3], u[:, 0], out=a[:, 1])
        np.add(a[:, 1], u[:, 1], out=a[:, 2])
        radius = np.empty(3 * m + extra, dtype)
        reach = np.empty(3 * m + extra, dtype)
        radius[:3 * m] = self._radii.astype(dtype).take(fingers, axis=1).reshape(-1)
        reach[:3 * m] = self._reach.astype(dtype).take(fingers, axis=1).reshape(-1)
        return a_all, u_all, radius, reach
