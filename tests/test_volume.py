"""The hand's capsules: segment distances against brute force, and MuJoCo (an independent
engine) loading our MJCF and URDF sees the same capsules and the same distances between them."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import assert_close, crossed_cases, poses_in_bounds, postures_limits_and_inside

from handgrasp import Hand
from handgrasp.hand.export import qpos_of
from handgrasp.hand.mjcf import mjcf_string
from handgrasp.hand.urdf import urdf_string
from handgrasp.hand.volume import N_PALM, PART_NAMES, HandVolume, segment_distance

mujoco = pytest.importorskip("mujoco")


def _brute_distance(p0, p1, q0, q1, n=801):
    t = np.linspace(0, 1, n)
    a = p0 + t[:, None] * (p1 - p0)
    b = q0 + t[:, None] * (q1 - q0)
    return np.min(np.linalg.norm(a[:, None] - b[None], axis=-1))


def test_segment_distance_against_brute_force_and_a_loop():
    rng = np.random.default_rng(0)
    p0, p1, q0, q1 = rng.normal(size=(4, 60, 3)) * 0.05
    q1[:10] = q0[:10] + 0.3 * (p1[:10] - p0[:10])  # parallel pairs
    p1[10:15] = p0[10:15]  # a point against a segment
    q1[15:20] = q0[15:20]
    d = segment_distance(p0, p1, q0, q1)
    brute = [_brute_distance(*x) for x in zip(p0, p1, q0, q1, strict=True)]
    assert np.all(d <= np.array(brute) + 1e-12)  # never above the sampled minimum
    assert_close(d, brute, atol=2e-5)  # the brute force samples every 0.1 mm or finer
    loop = [segment_distance(*x) for x in zip(p0, p1, q0, q1, strict=True)]
    assert_close(d, loop, atol=0)


def test_float32_segment_distance_at_every_angle():
    """The search's float32 segment distance (cross products, no cancelling difference) against
    the float64 reference, for segments 15-55 mm long a few centimetres apart, from parallel to
    crossing: within 1e-7 m (measured about 2e-8)."""
    from handgrasp.hand.overlap import segment_distance_rows

    rng = np.random.default_rng(11)
    n = 20_000
    for angle in (0.0, 1e-6, 1e-4, 3e-4, 1e-3, 1e-2, 0.1, 1.0, 3.0):
        p0 = rng.uniform(-0.1, 0.1, (n, 3))
        u = rng.normal(size=(n, 3))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        w = rng.normal(size=(n, 3))
        w -= np.sum(w * u, 1, keepdims=True) * u
        w /= np.linalg.norm(w, axis=1, keepdims=True)
        d1 = rng.uniform(0.015, 0.055, (n, 1)) * u
        d2 = rng.uniform(0.015, 0.055, (n, 1)) * (np.cos(angle) * u + np.sin(angle) * w)
        q0 = p0 + rng.normal(0, 0.02, (n, 3))
        ref = segment_distance(p0, p0 + d1, q0, q0 + d2)
        rows = [np.ascontiguousarray(x.T, np.float32) for x in (p0, d1, q0, d2)]
        got = segment_distance_rows(*rows)
        assert got.dtype == np.float32
        assert_close(got, ref, atol=1e-7, what=f"angle {angle}")


def test_culled_self_overlap_equals_every_pair_measured():
    """SelfOverlap drops pairs by finger planes and palm boxes and measures the rest: the
    same overlaps as measuring every pair, for random postures of every hand size (its float32
    trigonometry: 1e-8 m) and for fists and crossed fingers that do overlap."""
    from handgrasp.hand.overlap import SelfOverlap

    for hand, shape, rng in crossed_cases():
        vol = HandVolume(hand)
        q = postures_limits_and_inside(hand, rng, shape + (40,))
        lo, hi = hand.joint_limits[..., 0], hand.joint_limits[..., 1]
        q[..., :10, :, 0] = rng.choice([lo[:, 0], hi[:, 0]], axis=0)[None]  # splayed, crossed
        q[..., 10:20, :, 1:] = hi[:, 1:]  # fists
        flat = q.reshape(-1, 5, 4)
        ref = vol.self_penetration(vol.capsules_world(np.zeros(6), flat))
        got = SelfOverlap(vol)(flat)
        assert (ref > 0).sum() > 20
        assert_close(got, ref, atol=1e-7, what="culled vs every pair")
        assert np.all(((got > 0) == (ref > 0)) | (np.maximum(got, ref) < 1e-7))


def test_crossing_segments_have_zero_distance():
    d = segment_distance(np.array([-1.0, 0, 0]), np.array([1.0, 0, 0]),
                         np.array([0, -1.0, 0]), np.array([0, 1.0, 0]))
    assert_close(d, 0.0, atol=1e-15)


def test_capsules_batched_equal_a_loop():
    for hand, shape, rng in crossed_cases():
        vol = HandVolume(hand)
        pose = poses_in_bounds(rng, shape)
        q = postures_limits_and_inside(hand, rng, shape)
        ends = vol.capsules_world(pose, q)
        assert ends.shape == shape + (19, 2, 3)
        pen = vol.self_penetration(ends)
        for idx in np.ndindex(*shape):
            assert_close(ends[idx], vol.capsules_world(pose[idx], q[idx]), atol=1e-15)
            assert_close(pen[idx], vol.self_penetration(ends[idx]), atol=0)
        # the distal capsule ends at the fingertip
        assert_close(ends[..., N_PALM + 2::3, 1, :], hand.fingertips_world(pose, q), atol=1e-15)


def test_parts_and_radii():
    vol = HandVolume(Hand(0.2, 0.1))
    assert [PART_NAMES[p] for p in vol.part[:5]] == ["palm"] * 4 + ["thumb_1"]
    assert PART_NAMES[vol.part[-1]] == "little_3"
    assert_close(vol.pad_radius, vol.segment_radii[:, 2], atol=0)
    assert np.all(vol.radii > 0.005) and np.all(vol.radii < 0.012)


def test_rest_and_flexed_postures_do_not_self_penetrate():
    hand = Hand()
    vol = HandVolume(hand)
    for q in (hand.rest_posture(), hand.flexed_posture()):
        assert vol.self_penetration(vol.capsules_world(np.zeros(6), q)).max() == 0.0
    q = hand.rest_posture()
    q[1, 0], q[2, 0] = -0.3, 0.3  # index and middle abducted into each other
    assert vol.self_penetration(vol.capsules_world(np.zeros(6), q)).max() > 0.003


def _capsule_of_geom(model, data, name):
    g = model.geom(name)
    half = model.geom_size[g.id][1]
    axis = data.geom_xmat[g.id].reshape(3, 3)[:, 2]
    c = data.geom_xpos[g.id]
    return np.array([c - half * axis, c + half * axis]), model.geom_size[g.id][0]


def _geom_names(hand):
    palm = [f"{f}_metacarpal" for f in hand.finger_names[1:]]
    return palm + [f"{f}_segment{k}" for f in hand.finger_names for k in (1, 2, 3)]


@pytest.mark.parametrize("size", [(0.19, 0.09), (0.165, 0.075), (0.205, 0.095)])
def test_mujoco_sees_our_capsules(size):
    hand = Hand(*size)
    vol = HandVolume(hand)
    model = mujoco.MjModel.from_xml_string(mjcf_string(hand))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(3)
    names = _geom_names(hand)
    for _ in range(10):
        pose = poses_in_bounds(rng, ())
        q = postures_limits_and_inside(hand, rng, ())
        data.qpos[:] = qpos_of(pose, q)
        mujoco.mj_kinematics(model, data)
        ends = vol.capsules_world(pose, q)
        for i, name in enumerate(names):
            seg, radius = _capsule_of_geom(model, data, name)
            assert_close(radius, vol.radii[i], atol=1e-12, what=name)
            # MuJoCo may orient a capsule either way along its axis
            if np.linalg.norm(seg[0] - ends[i, 0]) > np.linalg.norm(seg[1] - ends[i, 0]):
                seg = seg[::-1]
            assert_close(seg, ends[i], atol=1e-9, what=name)
            g = model.geom(name)
            assert (g.contype[0], g.conaffinity[0]) == (1, 0), name
    assert model.geom("palm").contype[0] == 0


def test_mujoco_distances_between_capsules_match_the_self_penetration():
    hand = Hand()
    vol = HandVolume(hand)
    model = mujoco.MjModel.from_xml_string(mjcf_string(hand))
    data = mujoco.MjData(model)
    ids = [model.geom(n).id for n in _geom_names(hand)]
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(20):
        pose = poses_in_bounds(rng, ())
        q = postures_limits_and_inside(hand, rng, ())
        data.qpos[:] = qpos_of(pose, q)
        mujoco.mj_kinematics(model, data)
        pen = vol.self_penetration(vol.capsules_world(pose, q))
        for (a, b), depth in zip(vol.pairs, pen, strict=True):
            d = mujoco.mj_geomDistance(model, data, ids[a], ids[b], 0.05, None)
            if d < 0.05:
                assert_close(max(0.0, -d), depth, atol=1e-7, what=f"{a}-{b}")
                checked += 1
    assert checked > 200


def test_urdf_carries_the_same_collision_capsules():
    hand = Hand()
    model = mujoco.MjModel.from_xml_string(urdf_string(hand))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(9)
    pose, q = poses_in_bounds(rng, ()), postures_limits_and_inside(hand, rng, ())
    data.qpos[:] = qpos_of(pose, q)
    mujoco.mj_kinematics(model, data)
    vol = HandVolume(hand)
    ends = vol.capsules_world(pose, q)
    # every capsule's end spheres are geoms of MuJoCo's model, with our radius
    spheres = [(data.geom_xpos[i], model.geom_size[i][0]) for i in range(model.ngeom)
               if model.geom_type[i] == mujoco.mjtGeom.mjGEOM_SPHERE]
    assert len(spheres) == 2 * 19
    for i in range(19):
        for end in ends[i]:
            hits = [r for c, r in spheres if np.linalg.norm(c - end) < 1e-9]
            assert any(abs(r - vol.radii[i]) < 1e-12 for r in hits), (i, hits)
