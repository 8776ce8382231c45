"""The budget and the sampling of the contact proposer (:func:`~.propose.propose`), and the
hold test that screens what it finds."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from ..physics.hold_scene import HoldSettings
from ..util.validation import (
    InputError,
    finite_float,
    nonnegative_float,
    nonnegative_int,
    positive_float,
    positive_int,
)

#: The bounds written with a proposal: this share of Table I's spans, centred on its pose. The
#: whole of Table I's box lets a search land on another wrist pose whose fingers reach the
#: same points in other postures (on the ball with five fingers, at σn = 0.1, its answers
#: ended a median 42 mm from the proposal's pose and 3 in 10 held; with half the spans, 6 mm
#: and 8 in 10).
BOUNDS_SHARE = 0.5


@dataclass(frozen=True)
class ProposalSettings:
    """The budget and the sampling of :func:`propose`."""

    batch: int = 400
    """Candidates per batch."""
    max_batches: int = 20
    """At most this many batches."""
    paths: int = 4
    """Closing paths each involved finger tries per candidate."""
    explore: float = 0.4
    """Share of every batch after the first drawn from the prior (the rest near the best)."""
    elites: int = 40
    """How many of the best candidates so far the rest of a batch is drawn near."""
    gap_m: tuple[float, float] = (0.005, 0.045)
    """Range of the palm's clearance from the surface."""
    separation_m: float = 0.01
    """A set is a near-duplicate of a better one if every contact is within this of it."""
    hold_tests: int = 300
    """At most this many MuJoCo hold tests (0: none; the sets are then ranked by ε alone)."""
    hold_per_batch: int = 8
    """At most this many sets are screened after each batch."""
    posture_trials: int = 3
    """With a finger IK: a set that holds at its own posture must also hold at this many
    other postures that reach it, the IK's at poses near its own (what a search from it
    answers); 0: its own posture only."""
    posture_spread: tuple[float, float] = (0.01, 5.0)
    """Standard deviations (metres, degrees) of those poses about the set's own."""
    screen_margin: float = 0.8
    """The screening judges the object's movement (squeeze and pushes) against this share of
    the verdict's limits (0.8: 16 mm and 12° for 2 cm and 15°); the starting penetration and
    overlap rules are the verdict's. A search answers a posture that the screening did not
    test, and a set that holds by a hair at the postures it tested fails at some of those
    (the pybullet batch: every failing answer failed a push by turning the object past 15°,
    most by 0.1-1.7°). On that batch (benchmarks/user_batch.py) the margin raised the answers
    that hold from 45 of 52 to 45 of 48, but not the grasps that hold (45 of 60 both): one
    object lost its only set, and the proposer took twice as long (README)."""
    search_noise: float = 0.1
    """σ_n of the reward noise of the searches whose answers the screening tests, given a
    search method (the noise of the paper's Fig. 8, and ``batch``'s default)."""
    search_steps: int = 2000
    """Evaluations of each of those searches (the paper's trial, ``solve``'s default)."""
    hold: HoldSettings = field(default_factory=HoldSettings)
    """The hold test's settings (the verdict's limits: :attr:`screening_hold` applies the
    margin)."""

    def __post_init__(self) -> None:
        for name in ("batch", "max_batches", "paths", "elites", "hold_per_batch",
                     "search_steps"):
            positive_int(getattr(self, name), name)
        for name in ("hold_tests", "posture_trials"):
            nonnegative_int(getattr(self, name), name)
        if finite_float(self.explore, "explore", 0.0) > 1:
            raise InputError(f"explore is a share in [0, 1], got {self.explore!r}")
        positive_float(self.separation_m, "separation_m")
        nonnegative_float(self.search_noise, "search_noise")
        lo, hi = (nonnegative_float(g, "gap_m") for g in self.gap_m)
        if lo > hi:
            raise InputError(f"gap_m must be a range (low, high), got {self.gap_m}")
        if not 0 < finite_float(self.screen_margin, "screen_margin") <= 1:
            raise InputError(f"screen_margin is a share in (0, 1], got {self.screen_margin!r}")
        for spread in self.posture_spread:
            nonnegative_float(spread, "posture_spread")
        if not isinstance(self.hold, HoldSettings):
            raise InputError("hold must be a HoldSettings")

    @property
    def screening_hold(self) -> HoldSettings:
        """:attr:`hold` with the movement limits times :attr:`screen_margin`."""
        lim = self.hold.limits
        return replace(self.hold, limits=replace(
            lim, max_displacement_m=lim.max_displacement_m * self.screen_margin,
            max_rotation_deg=lim.max_rotation_deg * self.screen_margin))

    @property
    def friction(self) -> float:
        """Friction coefficient of ε: the hold test's (one value for both)."""
        return self.hold.contact.friction
