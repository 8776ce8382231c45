"""``handgrasp contacts --method``: the option comes from the one method registry, reaches the
hold screening, whose other postures are then that method's answers from the set; an unknown
method is one line and exit status 2."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import pytest

from handgrasp import FingerIK, Hand
from handgrasp.cli import build_parser, main
from handgrasp.experiments.methods import DEFAULT_METHOD, DEFAULT_REASON, METHODS
from handgrasp.planning.screening import screen
from handgrasp.planning.settings import BOUNDS_SHARE, ProposalSettings
from handgrasp.scenarios import Bounds, get_scenario

HAND = Hand()


def _contacts_argv(tmp_path, *extra: str) -> list[str]:
    (tmp_path / "ball.json").write_text(json.dumps({"shape": "sphere", "radius_m": 0.035}))
    return ["contacts", "--object", str(tmp_path / "ball.json"), "--fingers",
            "thumb,index,middle", "--count", "1", "--batches", "2", "--batch-size", "200", "--out",
            str(tmp_path / "out"), "--quiet", *extra]


@pytest.mark.parametrize("given, expected", [((), DEFAULT_METHOD),
                                             (("--method", "cmaes"), "cmaes")])
def test_the_method_reaches_the_screening(tmp_path, monkeypatch, given, expected):
    """What ``--method`` names (the registry's default without it) is what the screening of
    every tested set is given."""
    import handgrasp.planning.propose as propose

    seen = []

    def screened(*args, **kwargs):
        seen.append(args[-1] if len(args) > 12 else kwargs.get("method"))
        return True, 1

    monkeypatch.setattr(propose, "screen", screened)
    assert main(_contacts_argv(tmp_path, *given)) == 0
    assert seen and all(m is METHODS[expected] for m in seen)
    assert DEFAULT_METHOD == "robust"


def test_an_unknown_method_is_one_line_and_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(_contacts_argv(tmp_path, "--method", "nelder"))
    assert exc.value.code == 2
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "unknown method 'nelder'" in lines[0], lines
    assert not (tmp_path / "out").exists()


def test_the_help_is_built_from_the_registry():
    text = " ".join(build_parser().commands["contacts"].format_help().split())
    assert f"default {DEFAULT_METHOD}: {' '.join(DEFAULT_REASON.split())}" in text
    for name in METHODS:
        assert f"{name}:" in text, name


@dataclass(frozen=True)
class Answers:
    """The final poses and joint angles of a batch of trials, as a method returns them."""

    final_pose: np.ndarray
    final_q: np.ndarray


@dataclass
class FixedMethod:
    """A search method whose every trial answers ``pose`` and ``q``; it records its calls."""

    pose: np.ndarray
    q: np.ndarray
    calls: list

    def trials(self, evaluator, bounds, seeds, noise, config, progress=False):
        self.calls.append((bounds, np.asarray(seeds), np.asarray(noise), config.steps))
        k = len(seeds)
        return Answers(np.tile(self.pose, (k, 1)), np.tile(self.q, (k, 1, 1)))


def _screen(method, s):
    sc = get_scenario("ball")
    return sc, screen(sc.object, HAND, sc.object_json(), sc.involved, sc.reference_pose,
                      sc.reference_q, sc.contacts, sc.normals, FingerIK.default(HAND),
                      np.random.default_rng(0), s, 10, method)


def test_the_screening_tests_the_methods_answers():
    """With a method, the postures after the set's own are the method's answers, searched in
    the set's bounds at the screening's noise and budget: answers that hold pass the set, an
    answer 2 cm away fails it at the first of them."""
    s = ProposalSettings(posture_trials=2, search_noise=0.05, search_steps=300)
    sc = get_scenario("ball")
    holding = FixedMethod(sc.reference_pose, sc.reference_q, [])
    _, got = _screen(holding, s)
    assert got == (True, 3)
    (bounds, seeds, noise, steps), = holding.calls
    expected = Bounds.around(sc.reference_pose, BOUNDS_SHARE)
    assert np.array_equal(bounds.lower, expected.lower)
    assert np.array_equal(bounds.upper, expected.upper)
    assert seeds.shape == (2,) and np.all(noise == 0.05) and steps == 300
    away = FixedMethod(sc.reference_pose + np.r_[0.0, 0.0, 0.02, 0, 0, 0], sc.reference_q, [])
    assert _screen(away, s)[1] == (False, 2)
    assert _screen(away, ProposalSettings(posture_trials=0))[1] == (True, 1)
    assert not away.calls[1:]  # no other postures asked for: no search


@pytest.mark.parametrize("kwargs, needle", [({"search_steps": 0}, "search_steps"),
                                            ({"search_noise": -0.1}, "search_noise")])
def test_the_screening_budget_is_checked(kwargs, needle):
    from handgrasp.util.validation import InputError

    with pytest.raises(InputError, match=needle):
        ProposalSettings(**kwargs)
