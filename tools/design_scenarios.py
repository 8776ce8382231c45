"""Design the built-in object scenarios: paper-block-solid, can, ball and mug.

The can, the ball and the mug take the contact proposer's best set by ε for all five fingers
(:func:`design_proposed`): what ``handgrasp contacts --object OBJECT --fingers
thumb,index,middle,ring,little --count 10 --seed 0`` writes first, screened in MuJoCo at its
posture and at the default method's answers from it, its contacts moved onto the surface and
the joint angles solved again so that the pads reach them exactly with nothing penetrating
(else the next set), and the proposer's bounds about that posture. Until
0.3 they had contacts from a least-squares posture with every pad in a band below the rim
(Table I's bounds shifted to the object's top): the mug's index reached inside the cup's wall
with its proximal phalanx on the rim, and every answer of the default search at σ_n = 0.1
missed that grasp by 1-2 mm of penetration or overlap; the can's pads in one ring above its
centre let it turn about a horizontal axis under a push.

paper-block-solid keeps the paper's 10 x 4.5 x 20 cm block and its two 10 x 20 cm faces (the
thumb on +y, the four fingers on -y, 4.5 cm apart), but not the paper's contact points: with
pads, those need the thumb at its joint limits, where the squeeze cannot press and the block
turns out of the hand. Its contacts come from hands closed around the block by the contact
proposer's palm prior and closing (:func:`block_candidates`), kept when the thumb and the
fingers land on the two faces and the set holds in MuJoCo at its posture and at postures the
finger IK reaches near it; of those, the one that holds most often with the block displaced by
3 mm and 5° (:func:`design_block`). Its bounds are Table I's if they hold the posture, else the
proposer's. (``paper-block`` keeps the paper's exact contacts, for the point evaluation.)


Each scenario is written as a contacts file with its reference
(``src/handgrasp/scenarios/data/<name>.json``); the MuJoCo hold test of the reference is
printed. Run from the repository root::

    python tools/design_scenarios.py [names...]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from handgrasp import Hand
from handgrasp.hand.volume import HandVolume
from handgrasp.hcnn.seams import OneProposal
from handgrasp.hcnn.solid import SolidGraspEvaluator
from handgrasp.scenarios import Bounds, Scenario, scenario_from_dict
from handgrasp.scenarios.contacts_file import contacts_document
from handgrasp.util.rotations import transform_from_pose

DATA = Path("src/handgrasp/scenarios/data")
MUG_PATH = "../../objects/data/mug.obj"  # relative to DATA, as the shipped file says it

#: Table I's wrist heights suit the paper's 20 cm block (the wrist 5-15 cm above its top); the
#: other objects are lower, so their bounds are Table I with Z shifted by the same rule.
TOP_M = {"paper-block-solid": 0.10, "can": 0.06, "ball": 0.035, "mug": 0.0475}
OBJECTS = {
    "paper-block-solid": {"shape": "box", "size_m": [0.10, 0.045, 0.20]},
    "can": {"shape": "cylinder", "radius_m": 0.033, "height_m": 0.12},
    "ball": {"shape": "sphere", "radius_m": 0.035},
    "mug": {"shape": "mesh", "path": MUG_PATH, "scale": 1.0,
            "pose": {"position_m": [0.0, 0.0, 0.0], "rotation_deg": [0.0, 0.0, 90.0]}},
}


def scenario_bounds(name: str) -> Bounds:
    """Table I with Z shifted so the wrist range starts 5 cm above the object's top."""
    b = Bounds.table_i()
    dz = TOP_M[name] - 0.10
    return Bounds(b.lower + np.r_[0, 0, dz, 0, 0, 0], b.upper + np.r_[0, 0, dz, 0, 0, 0])


def report(hand: Hand, name: str, doc: dict) -> bool:
    from handgrasp.physics.hold import hold_test

    sc = scenario_from_dict(doc, name, base_dir=DATA)
    ev = SolidGraspEvaluator.for_scenario(hand, OneProposal(_ExactIK(hand, sc), hand), sc)
    d = ev.details(sc.reference_pose)
    print(f"{name}: pad error max {d.contact_errors.max() * 1e3:.4f} mm, penetration max "
          f"{d.depth_by_part.max() * 1e3:.4f} mm, between fingers "
          f"{d.self_penetration.max() * 1e3:.4f} mm, inside the bounds: "
          f"{bool(sc.bounds.contains(sc.reference_pose))}")
    rep = hold_test(hand, sc.reference_pose, sc.reference_q, sc.object_json(), sc.object, DATA,
                    sc.normals)
    print(f"  hold test passed: {rep.passed} {list(rep.reasons)}; touching {rep.start.touching}; "
          + ", ".join(f"{p.direction} {p.movement.displacement_m * 1e3:.1f} mm "
                      f"{p.movement.rotation_deg:.1f}°" for p in rep.pushes))
    clean = d.contact_errors.max() < 1e-5 and d.depth_by_part.max() < 1e-5
    return bool(rep.passed and clean and sc.bounds.contains(sc.reference_pose))


class _ExactIK:
    """The reference joint angles, whatever the targets (to evaluate the reference itself)."""

    def __init__(self, hand: Hand, sc: Scenario) -> None:
        self.hand, self.q = hand, sc.reference_q

    def solve_root(self, targets):
        return np.broadcast_to(self.q, targets.shape[:-2] + (5, 4)).copy()


def block_candidates(hand: Hand, ik, shape, rng: np.random.Generator, m: int,
                     rounds: int) -> list[dict]:
    """paper-block-solid's contacts from closing hands around the paper's block (the proposer's
    palm prior and closing, :mod:`handgrasp.planning.closing`): of ``rounds`` batches of ``m``
    candidates, those with the thumb on one of the paper's two faces (y = ±22.5 mm) and the
    four fingers on the other, ranked by ε, screened by the hold test at their own posture and
    at postures the finger IK reaches near it (:func:`handgrasp.planning.screening.screen`).
    Each that holds is turned 180° about the block's vertical axis if need be (the block is
    symmetric under it) so that the thumb is on +y and the fingers on -y, as in the paper.
    Returns ``{"pose", "q", "contacts", "normals", "epsilon"}`` per candidate, best first."""
    from handgrasp.physics.quality import grasp_qualities
    from handgrasp.planning.closing import close_hand, sample_palms
    from handgrasp.planning.propose import ProposalSettings
    from handgrasp.planning.screening import screen
    from handgrasp.util.rotations import euler_xyz_from_matrix

    vol, involved, out = HandVolume(hand), np.ones(5, bool), []
    centre, radius = shape.bounding_sphere()
    for _ in range(rounds):
        got = close_hand(shape, hand, involved, sample_palms(shape, vol, rng, m, (0.005, 0.05)),
                         rng, 8)
        tips = hand.fingertips_world(got.pose, got.q)
        n = shape.normal(tips)
        side = np.sign(n[:, 0, 1])
        across = got.valid & (np.abs(n[:, 0, 1]) > 0.999) & np.all(
            n[:, 1:, 1] * side[:, None] < -0.999, axis=-1)
        idx = np.nonzero(across)[0]
        if idx.size == 0:
            continue
        contacts = tips - vol.pad_radius[:, None] * n
        eps = np.array([q.epsilon for q in grasp_qualities(
            contacts[idx], n[idx], friction=0.6, centre=centre, radius=radius)])
        for k, e in sorted(zip(idx, eps, strict=True), key=lambda t: -t[1]):
            if e <= 0:
                break
            ok, _ = screen(shape, hand, OBJECTS["paper-block-solid"], involved, got.pose[k],
                           got.q[k], contacts[k], n[k], ik, rng, ProposalSettings(), 6)
            if not ok:
                continue
            pose, c, nn = got.pose[k].copy(), contacts[k].copy(), n[k].copy()
            if side[k] < 0:  # turn the grasp 180° about z: (x, y) -> (-x, -y)
                Rz = np.diag([-1.0, -1.0, 1.0])
                R = Rz @ transform_from_pose(pose)[:3, :3]
                pose = np.r_[Rz @ pose[:3], euler_xyz_from_matrix(R)]
                c, nn = c @ Rz, nn @ Rz
            out.append({"pose": pose, "q": got.q[k], "contacts": c, "normals": nn,
                        "epsilon": float(e)})
    return sorted(out, key=lambda d: -d["epsilon"])


def exact_posture(hand: Hand, shape, pose: np.ndarray, q0: np.ndarray,
                  targets: np.ndarray) -> np.ndarray:
    """Joint angles (5, 4) near ``q0`` within the limits that put the fingertips on
    ``targets`` (5, 3) at the hand pose, with nothing in the object or in another finger."""
    vol, lim = HandVolume(hand), hand.joint_limits

    def exact(v):
        qq = v.reshape(5, 4)
        ends = vol.capsules_world(pose, qq)
        return np.r_[(hand.fingertips_world(pose, qq) - targets).ravel() * 30,
                     shape.capsule_penetration(ends[:, 0], ends[:, 1], vol.radii),
                     vol.self_penetration(ends)]

    return least_squares(exact, np.asarray(q0).ravel(), bounds=(lim[..., 0].ravel(),
                                                                lim[..., 1].ravel()),
                         xtol=1e-15, ftol=1e-15, gtol=1e-15).x.reshape(5, 4)


def block_document(hand: Hand, cand: dict) -> dict:
    """A paper-block-solid scenario file from a candidate of :func:`block_candidates`: its
    contacts rounded to 0.1 mm along the faces, the joint angles solved again so that the pads
    reach them exactly, and bounds: Table I if they hold the pose, else the proposer's
    (:data:`handgrasp.planning.propose.BOUNDS_SHARE` of Table I's spans about it)."""
    from handgrasp.objects import load_object
    from handgrasp.planning.propose import BOUNDS_SHARE

    shape = load_object(OBJECTS["paper-block-solid"], DATA)
    vol = HandVolume(hand)
    pose = np.r_[np.round(cand["pose"][:3], 4),
                 np.deg2rad(np.round(np.rad2deg(cand["pose"][3:]), 2))]
    normals = cand["normals"].round()
    contacts = np.round(cand["contacts"], 4)
    contacts[:, 1] = np.where(normals[:, 1] > 0, 0.0225, -0.0225)
    q = exact_posture(hand, shape, pose, cand["q"], contacts + vol.pad_radius[:, None] * normals)
    bounds = scenario_bounds("paper-block-solid")
    if not bounds.contains(pose):
        half = BOUNDS_SHARE * Bounds.table_i().span / 2
        bounds = Bounds(pose - half, pose + half)
    return contacts_document(contacts, np.ones(5, bool),
                             object_spec=OBJECTS["paper-block-solid"], normals=normals,
                             bounds=bounds, reference=(pose, q))


def displaced_share(hand: Hand, doc: dict, trials: int = 20) -> float:
    """Share of hold-test passes of a scenario file's reference with the object displaced by
    3 mm and 5° (``verify --object-noise 3mm,5deg``, seed 0)."""
    from handgrasp.physics.verify import ObjectNoise, verify

    sc = scenario_from_dict(doc, "paper-block-solid", base_dir=DATA)
    result = {"pose": doc["reference"]["pose"], "joint_angles_deg": doc["reference"][
        "joint_angles_deg"], "contacts_m": sc.contacts_json(), "total_error_m": 0.0,
        "object": sc.object_json(), "normals": sc.normals_json()}
    rep = verify(result, DATA, object_noise=ObjectNoise(0.003, 5.0), trials=trials,
                 rng=np.random.default_rng(0))
    return float(rep["robustness"]["passed_share"]) if rep["hold"]["passed"] else -1.0


def design_block(hand: Hand) -> dict:
    """paper-block-solid: of the candidates of :func:`block_candidates` (seed 1, 3 x 6000
    closings), the one whose reference holds most often with the object displaced
    (:func:`displaced_share`), then the largest ε."""
    from handgrasp import FingerIK
    from handgrasp.objects import load_object

    shape = load_object(OBJECTS["paper-block-solid"], DATA)
    cands = block_candidates(hand, FingerIK.default(), shape, np.random.default_rng(1), 6000, 3)
    if not cands:
        raise RuntimeError("no contact set across the block's faces holds")
    docs = [block_document(hand, c) for c in cands]
    shares = [displaced_share(hand, d) for d in docs]
    for c, share in zip(cands, shares, strict=True):
        print(f"  candidate ε {c['epsilon']:.4f}: holds displaced in {share:.0%}")
    best = max(range(len(docs)), key=lambda i: (shares[i], cands[i]["epsilon"]))
    report(hand, "paper-block-solid", docs[best])
    return docs[best]


def design_proposed(hand: Hand, name: str) -> dict:
    """can, ball, mug: the contact proposer's best set by ε for all five fingers (seed 0, ten
    sets screened in MuJoCo, the defaults of ``handgrasp contacts``) made exact
    (:func:`on_the_surface`; the next set if its posture then penetrates or fails the hold
    test), and its bounds about that posture."""
    from handgrasp import FINGER_NAMES, FingerIK
    from handgrasp.experiments.methods import DEFAULT_METHOD, search_method
    from handgrasp.objects import load_object
    from handgrasp.planning.propose import ProposalSettings, contacts_document, propose

    shape = load_object(OBJECTS[name], DATA)
    settings = ProposalSettings()
    found = propose(shape, hand, FINGER_NAMES, 10, np.random.default_rng(0), settings,
                    ik=FingerIK.default(), method=search_method(DEFAULT_METHOD))
    for p in found:  # best first: the first whose exact posture touches and holds
        doc = contacts_document(p, OBJECTS[name], FINGER_NAMES, settings.friction, hand)
        doc = on_the_surface(hand, shape, name, {
            key: doc[key] for key in ("format", "object", "contacts", "normals", "bounds",
                                      "reference")})
        if report(hand, name, doc):
            return doc
    raise RuntimeError(f"no five-finger set on the {name} of {len(found)} proposed is exact")


def on_the_surface(hand: Hand, shape, name: str, doc: dict) -> dict:
    """A proposed set made exact: its contacts (where the closing left the pads, up to 1 mm
    off the surface) moved onto the surface along its normal, their normals the surface's, and
    the joint angles solved again so that the pads touch them exactly, as every built-in
    reference does."""
    from handgrasp import FINGER_NAMES

    sc = scenario_from_dict(doc, name, base_dir=DATA)
    c = sc.contacts
    for _ in range(3):  # a few projections: exact on primitives, within 1e-6 m on the grid
        c = c - shape.signed_distance(c)[:, None] * shape.normal(c)
    n = shape.normal(c)
    pad = HandVolume(hand).pad_radius[:, None]
    q = exact_posture(hand, shape, sc.reference_pose, sc.reference_q, c + pad * n)
    out = dict(doc)
    out["contacts"] = {f: [float(x) for x in c[i]] for i, f in enumerate(FINGER_NAMES)}
    out["normals"] = {f: [float(x) for x in n[i]] for i, f in enumerate(FINGER_NAMES)}
    out["reference"] = {**doc["reference"], "joint_angles_deg": {
        f: [float(x) for x in np.rad2deg(q[i])] for i, f in enumerate(FINGER_NAMES)}}
    return out


def main(names: list[str]) -> None:

    hand = Hand()
    DATA.mkdir(parents=True, exist_ok=True)
    for name in names or list(OBJECTS):
        doc = design_block(hand) if name == "paper-block-solid" else design_proposed(hand, name)
        (DATA / f"{name}.json").write_text(json.dumps(doc, indent=2) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
