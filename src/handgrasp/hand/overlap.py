"""Self-penetration of many postures at once, culled: the grasp search's hot path.

:meth:`~handgrasp.hand.volume.HandVolume.self_penetration` measures every capsule pair of
:attr:`~handgrasp.hand.volume.HandVolume.pairs` exactly (the reference). :class:`SelfOverlap`
gives the same numbers from joint angles while measuring only the pairs that can meet:

1. *Finger planes.* Every finger chain, the thumb's included, lies in one plane through its
   root (the abduction turns it about the root's z axis, the flexions bend it within the
   plane), so its capsules lie in the slab of half-width their radius about that plane. A
   capsule of another finger whose two ends lie on the same side of the plane, farther than
   the two radii, cannot meet them; a pair of capsules of two fingers is dropped when either
   lies so beyond the other's plane.
2. *The palm's boxes.* A finger capsule whose two ends lie beyond the same face of a palm
   capsule's bounding box (in the hand frame H, grown by both radii) cannot meet it.
3. *Bounding spheres.* Finger-finger pairs left whose capsules' centres lie farther apart than
   their half lengths and radii together cannot meet.
4. The pairs left (on grasps near the built-in objects' reference postures, 2-6 of the 130 a
   posture) get the exact segment distance (:func:`segment_distance_rows`).

Self-penetration does not depend on the hand pose: everything works in H. Arrays are
coordinate-major (rows of postures), so each step is a NumPy call on contiguous rows. The
joints and the tests are float32 (NumPy's float64 cosine and sine are 10-20x slower here, the
rest 2-3x): the joints are within about 3e-8 m, and the tests keep a slack of
:data:`CULL_SLACK_M`; the exact distances are float64 (float32 loses the closest points of
near-parallel segments, which neighbouring fingers are).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .volume import N_PALM, HandVolume

Array = NDArray[np.float64]
#: Added to every margin of the culling tests, which run in float32 (their rounding on a hand
#: is about 1e-8 m): a pair is dropped only when it is apart by more than this, metres.
CULL_SLACK_M = 1e-6


def segment_distance_rows(p0: Array, d1: Array, q0: Array, d2: Array) -> Array:
    """Shortest distance between segments ``p0 + s d1`` and ``q0 + t d2`` (s, t in [0, 1]) of
    positive length, given as coordinate rows (3, N) each, in their dtype.

    The clamped closed form of Ericson (2005, *Real-Time Collision Detection* §5.1.9), as
    :func:`~handgrasp.hand.volume.segment_distance`, with the unclamped ``s`` written with
    cross products, ``s = (d1 × d2) · (d2 × r) / |d1 × d2|²`` (``r = p0 - q0``; equal to
    Ericson's ``(b f - c e) / (a e - b²)`` by the Binet-Cauchy identity): the difference of
    products that cancels for near-parallel segments (neighbouring fingers) is not formed, so
    float32 keeps the distance within about 2e-8 m at every angle (tests/test_volume.py: from
    parallel to crossing), and parallel segments need no case of their own (``s`` is then any
    value, clamped, which is as close as any other)."""
    r = p0 - q0
    n = _cross(d1, d2)
    m = _cross(d2, r)
    a, e = (d1 * d1).sum(0), (d2 * d2).sum(0)
    b, c, f = (d1 * d2).sum(0), (d1 * r).sum(0), (d2 * r).sum(0)
    s = np.minimum(np.maximum((n * m).sum(0) / np.maximum((n * n).sum(0), 1e-30), 0.0), 1.0)
    t = (b * s + f) / e
    # t outside [0, 1]: clamp it and take the s closest to that end of the other segment
    s_lo = np.minimum(np.maximum(-c / a, 0.0), 1.0)
    s_hi = np.minimum(np.maximum((b - c) / a, 0.0), 1.0)
    s = np.where(t < 0.0, s_lo, np.where(t > 1.0, s_hi, s))
    t = np.minimum(np.maximum(t, 0.0), 1.0)
    g = r + s * d1 - t * d2
    return np.sqrt((g * g).sum(0))


def _cross(x: Array, y: Array) -> Array:
    """Cross products of coordinate rows (3, N) (np.cross moves the axis and copies twice)."""
    return x[_NEXT] * y[_AFTER] - x[_AFTER] * y[_NEXT]


_NEXT, _AFTER = [1, 2, 0], [2, 0, 1]


@dataclass(frozen=True, eq=False)
class SelfOverlap:
    """The culled self-penetration of one hand's volume (see the module notes).

    Call it with joint angles (N, 5, 4) (trusted: finite); it returns the overlap of every
    pair of :attr:`HandVolume.pairs`, (N, P) metres, as
    ``volume.self_penetration(volume.capsules_world(pose, q))`` does for any pose.
    """

    volume: HandVolume
    tables: dict = field(init=False, repr=False)

    def __post_init__(self) -> None:
        v, hand = self.volume, self.volume.hand
        pairs, radii = v.pairs, v.radii
        fingers = pairs[:, 0] >= N_PALM
        both = fingers & (pairs[:, 1] >= N_PALM)
        fi, ki = np.divmod(pairs[:, 0] - N_PALM, 3)
        fj, kj = np.divmod(np.maximum(pairs[:, 1] - N_PALM, 0), 3)
        if not np.all(fingers) or np.any(both & (fi == fj)):
            raise ValueError("self-penetration pairs must start with a finger capsule and "
                             "pair capsules of different fingers")
        ff = np.flatnonzero(both)
        fp = np.flatnonzero(~both)
        margin = radii[pairs].sum(-1)
        R = hand.root2hand[:, :3, :3]
        seg_r = radii[N_PALM:].reshape(5, 3)
        f32 = np.float32
        # palm pairs: each finger segment paired with the palm, its pairs (rows of fp), the
        # bounding box of each pair's palm capsule grown by both radii, and their union in x
        seg = fi[fp] * 3 + ki[fp]
        segs = np.unique(seg)
        of_seg = np.stack([np.flatnonzero(seg == k) for k in segs])  # (S, 4)
        box_lo = v.palm_H.min(1)[pairs[fp, 1]] - margin[fp][:, None] - CULL_SLACK_M  # (P, 3)
        box_hi = v.palm_H.max(1)[pairs[fp, 1]] + margin[fp][:, None] + CULL_SLACK_M
        f, k = np.divmod(segs, 3)
        t = {
            "ff": ff, "fp": fp,
            # rows of the (plane of finger f, capsule k of finger g) table for each pair: its
            # second capsule beyond the first's finger plane, and its first beyond the second's
            "row_j": (fi[ff] * 5 + fj[ff]) * 3 + kj[ff],
            "row_i": (fj[ff] * 5 + fi[ff]) * 3 + ki[ff],
            "margin_ff": (margin[ff] + CULL_SLACK_M).astype(f32)[:, None],  # both radii
            # the finger-finger pairs' capsules (finger, segment) and their bounding spheres'
            # reach (half the length plus the radius), both doubled and squared
            "cap_i": fi[ff] * 3 + ki[ff], "cap_j": fj[ff] * 3 + kj[ff],
            "reach2": (((hand.segment_lengths + 2 * seg_r)[fi[ff], ki[ff]]
                        + (hand.segment_lengths + 2 * seg_r)[fj[ff], kj[ff]]
                        + 2 * CULL_SLACK_M) ** 2).astype(f32),
            "palm_joint": f * 4 + k,  # (S,): the segment's first joint (finger, joint) row
            "palm_pairs": of_seg,
            "slab_lo": box_lo[of_seg, 0].min(1)[:, None].astype(f32),
            "slab_hi": box_hi[of_seg, 0].max(1)[:, None].astype(f32),
            "box_lo": box_lo.T.astype(f32), "box_hi": box_hi.T.astype(f32),  # (3, P)
            "root_o": hand.root2hand[:, :3, 3].T[:, :, None, None].astype(f32),  # (3, 5, 1, 1)
            "root_x": R[:, :, 0].T[:, :, None].astype(f32),  # (3, 5, 1): columns of root2hand
            "root_y": R[:, :, 1].T[:, :, None].astype(f32),
            "root_z": R[:, :, 2].T[:, :, None, None].astype(f32),
            "lengths": hand.segment_lengths.T[:, :, None].astype(f32),  # (3, 5, 1)
            "palm_start": v.palm_H[:, 0].T.astype(f32),  # (3, 4)
            "palm_seg": (v.palm_H[:, 1] - v.palm_H[:, 0]).T.astype(f32),
        }
        object.__setattr__(self, "tables", t)

    def __call__(self, q: Array) -> Array:
        return self.from_rows(q.transpose(2, 1, 0))

    def from_rows(self, q: Array) -> Array:
        """:meth:`__call__` of joint angles given joint-major, (4, 5, N)."""
        n = q.shape[-1]
        pair, j, value = self.overlaps(q)
        out = np.zeros(len(self.volume.pairs) * n)
        out[pair * n + j] = value
        return out.reshape(-1, n).T

    def totals(self, q: Array) -> Array:
        """The summed overlap of each posture, (N,), from joint angles (4, 5, N)."""
        _, j, value = self.overlaps(q)
        return np.bincount(j, weights=value, minlength=q.shape[-1])

    def overlaps(self, q: Array) -> tuple[NDArray[np.intp], NDArray[np.intp], Array]:
        """The pairs that may overlap, from joint angles (4, 5, N): pair index (M,) into
        :attr:`HandVolume.pairs`, posture (M,) and overlap (M,) metres, >= 0 (every other
        pair's is 0)."""
        pts, c1, s1 = self.joints(q)
        apart, off_palm = self.culled(pts, c1, s1)
        n = q.shape[-1]
        t = self.tables
        start = pts[:, :, :3].reshape(3, -1)  # the finger capsules, (finger, segment, posture)
        seg = (pts[:, :, 1:] - pts[:, :, :3]).reshape(3, -1)
        found = []
        for rows, mask, palm in ((t["ff"], apart, False), (t["fp"], off_palm, True)):
            k, j = np.divmod(np.flatnonzero(~mask), n)
            if not palm and k.size:  # 3. the capsules' bounding spheres
                ci, cj = t["cap_i"][k] * n + j, t["cap_j"][k] * n + j
                gap = (2 * (start.take(ci, axis=1) - start.take(cj, axis=1))
                       + seg.take(ci, axis=1) - seg.take(cj, axis=1))  # twice the centres'
                close = np.flatnonzero((gap * gap).sum(0) <= t["reach2"][k])
                k, j = k[close], j[close]
            if k.size:
                pair = rows[k]
                found.append((pair, j, self._overlap(start, seg, pair, j, palm)))
        if not found:
            return np.zeros(0, np.intp), np.zeros(0, np.intp), np.zeros(0)
        pair, j, value = (np.concatenate(x) for x in zip(*found, strict=True))
        return pair, j, value

    def joints(self, q: Array) -> tuple[Array, Array, Array]:
        """The joints of every finger in H, float32 (3, 5, 4, N) (coordinate, finger, root to
        tip, posture), and the cosine and sine of each finger's abduction, (5, N), from joint
        angles (4, 5, N)."""
        t = self.tables
        n = q.shape[-1]
        qt = q.astype(np.float32, order="C")
        c1, s1 = np.cos(qt[0]), np.sin(qt[0])
        angle = np.empty((3, 5, n), np.float32)  # flexion angle of each segment
        angle[0] = qt[1]
        np.add(angle[0], qt[2], out=angle[1])
        np.add(angle[1], qt[3], out=angle[2])
        lc, ls = t["lengths"] * np.cos(angle), t["lengths"] * np.sin(angle)
        rho = np.zeros((5, 4, n), np.float32)  # distance from the abduction axis, depth
        h = np.zeros((5, 4, n), np.float32)
        rho[:, 1], h[:, 1] = lc[0], ls[0]
        for k in (1, 2):
            np.add(rho[:, k], lc[k], out=rho[:, k + 1])
            np.add(h[:, k], ls[k], out=h[:, k + 1])
        axis = c1 * t["root_x"] + s1 * t["root_y"]  # (3, 5, N): the chain's in-plane axis
        return t["root_o"] + axis[:, :, None] * rho - t["root_z"] * h, c1, s1

    def culled(self, pts: Array, c1: Array, s1: Array) -> tuple[NDArray[np.bool_], ...]:
        """Which finger-finger pairs (F, N) and which finger-palm pairs (P - F, N) are apart
        by the tests of steps 1 and 2 (with :data:`CULL_SLACK_M` for float32 rounding), from
        :meth:`joints`."""
        t = self.tables
        n = pts.shape[-1]
        normal = s1 * t["root_x"] - c1 * t["root_y"]  # (3, 5, N), either sign will do
        offset = np.einsum("cfn,cf->fn", normal, t["root_o"][:, :, 0, 0])
        # 1. signed distances of every finger's joints to every finger's plane, (5, 5, 4, N);
        # for each (plane, capsule): how far the capsule's axis stays beyond the plane
        dist = (normal[0][:, None, None] * pts[0][None] + normal[1][:, None, None] * pts[1][None]
                + normal[2][:, None, None] * pts[2][None] - offset[:, None, None])
        beyond = np.maximum(np.minimum(dist[:, :, :3], dist[:, :, 1:]),
                            -np.maximum(dist[:, :, :3], dist[:, :, 1:])).reshape(75, n)
        m = t["margin_ff"]
        apart = (beyond[t["row_j"]] > m) | (beyond[t["row_i"]] > m)
        # 2. finger capsules and the palm capsules' boxes: first beyond the boxes' union in x
        # (for each segment paired with the palm), then each box in full
        x = pts[0].reshape(20, n)
        x0, x1 = x[t["palm_joint"]], x[t["palm_joint"] + 1]  # (S, N)
        near = ((np.minimum(x0, x1) <= t["slab_hi"]) & (np.maximum(x0, x1) >= t["slab_lo"]))
        off_palm = np.ones(len(t["fp"]) * n, dtype=bool)
        k, j = np.divmod(np.flatnonzero(near), n)
        if k.size:
            start = t["palm_joint"][k] * n + j
            flat = pts.reshape(3, -1)
            e0, e1 = flat.take(start, axis=1), flat.take(start + n, axis=1)  # (3, M)
            lo, hi = np.minimum(e0, e1)[:, :, None], np.maximum(e0, e1)[:, :, None]
            rows = t["palm_pairs"][k]  # (M, 4)
            box_lo = t["box_lo"].take(rows, axis=1)  # (3, M, 4)
            box_hi = t["box_hi"].take(rows, axis=1)
            off = ((lo[0] > box_hi[0]) | (hi[0] < box_lo[0]) | (lo[1] > box_hi[1])
                   | (hi[1] < box_lo[1]) | (lo[2] > box_hi[2]) | (hi[2] < box_lo[2]))
            off_palm[rows * n + j[:, None]] = off
        off_palm = off_palm.reshape(-1, n)
        return apart, off_palm

    def _overlap(self, start: Array, seg: Array, pair: NDArray[np.intp], j: NDArray[np.intp],
                 palm: bool) -> Array:
        """Overlap of pairs ``pair`` (M,) at postures ``j`` (M,) from the finger capsules'
        starts and b - a (3, 15 N), float32; the pairs' second capsules are all palm capsules
        or all finger capsules."""
        v = self.volume
        n = start.shape[1] // 15
        ci, cj = v.pairs[pair, 0], v.pairs[pair, 1]
        col = (ci - N_PALM) * n + j
        a0, da = start.take(col, axis=1), seg.take(col, axis=1)
        if palm:
            b0, db = self.tables["palm_start"].take(cj, axis=1), self.tables["palm_seg"].take(
                cj, axis=1)
        else:
            col = (cj - N_PALM) * n + j
            b0, db = start.take(col, axis=1), seg.take(col, axis=1)
        d = segment_distance_rows(a0, da, b0, db).astype(float)
        return np.maximum(v.radii[ci] + v.radii[cj] - d, 0.0)
