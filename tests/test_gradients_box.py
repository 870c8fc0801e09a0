"""Scale-free search (issue 14 item 3): the optimisers search the box of what a
step can usefully do, so huge moment bounds never reduce success.

The useful moment change u_i = E I d_TN / (l_i (l - c_i)) is checked against a
hand calculation and against the catheter model's own tip (a straight catheter
whose section i changes by u_i moves its tip by d_TN to first order); the box
does not depend on moment_step_max above F u_i; the step problem carries u_i
(``useful_step``) and the release of the moments, and the first steps and the
random points of cmaes and cobyla are sized by them (hand-computed boxes); tree_a
with moment_step_max 5 and 1e6 for every built-in optimiser (and slsqp).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from catsim.model.catheter import Catheter
from catsim.optimizers import BatchEvaluation, StepProblem, create_optimizer
from catsim.optimizers.slsqp import Slsqp
from catsim.planning import step_problem as sp
from catsim.planning.tracking import Tracker
from catsim.scenario import load_scenario

EI = 1e8 * math.pi * 0.004**4 / 4.0  # r = 0.4 cm, E = 1e8 Pa: 0.020106 N·m²


def test_useful_moment_steps_by_hand() -> None:
    # One 2 cm section, d_TN = 0.2 cm: lever l * l/2 = 2 cm², EI d / lever
    # = 0.020106 N·m² * 0.002 m / 2e-4 m² = 0.20106 N·m.
    np.testing.assert_allclose(sp.useful_moment_steps(np.array([2.0]), EI, 0.2), [0.20106193])
    # Two 1 cm sections: levers 1 * 1.5 and 1 * 0.5 cm².
    np.testing.assert_allclose(
        sp.useful_moment_steps(np.array([1.0, 1.0]), EI, 0.2),
        [EI * 0.002 / 1.5e-4, EI * 0.002 / 0.5e-4],
    )


@pytest.mark.parametrize("n", [1, 2, 4])
def test_useful_change_moves_a_straight_tip_by_the_distance(n: int) -> None:
    catheter = Catheter(2.0, 0.4, 1e8, n_actuators=n)
    d = 1e-3  # cm: small, so first order holds to ~1e-3 relative
    useful = sp.useful_moment_steps(catheter.section_lengths, catheter.bending_stiffness, d)
    tip0, _ = catheter.tip(np.zeros(n))
    for i in range(n):
        tip, _ = catheter.tip(useful[i] * np.eye(n)[i])
        assert np.linalg.norm(tip - tip0) == pytest.approx(d, rel=2e-3)


def step_bounds(moment_step_max: float, n: int = 2) -> tuple[np.ndarray, np.ndarray]:
    scenario = load_scenario("tree_a")
    tracking = dataclasses.replace(scenario.tracking, moment_step_max_Nm=moment_step_max)
    scenario = dataclasses.replace(scenario, tracking=tracking)
    tracker = Tracker.from_scenario(scenario, n, scenario.vessel.branch_ids[0], None)
    problem, _ = tracker.problem(tracker.motion.initial_state())
    return problem.lower, problem.upper


def test_the_box_does_not_grow_with_the_raw_bound() -> None:
    lo6, hi6 = step_bounds(1e6)
    lo300, hi300 = step_bounds(1e300)
    np.testing.assert_array_equal(lo6, lo300)
    np.testing.assert_array_equal(hi6, hi300)
    # At M = 0 and d_TN = 0.2 cm (the first step): +-F u_i, and dd in [0.1, 0.4] cm.
    useful = sp.useful_moment_steps(np.array([1.0, 1.0]), EI, 0.2)
    np.testing.assert_allclose(hi6, [*(sp.USEFUL_FACTOR * useful), 0.4])
    np.testing.assert_allclose(lo6, [*(-sp.USEFUL_FACTOR * useful), 0.1])
    # A raw bound below F u_i is kept as it is.
    _, hi = step_bounds(0.5)
    np.testing.assert_allclose(hi[:2], [0.5, 0.5])


def _problem(**extra: object) -> StepProblem:
    def evaluate(X: np.ndarray) -> BatchEvaluation:
        return BatchEvaluation(np.zeros(len(X)), np.zeros((len(X), 2)))

    return StepProblem(
        lower=[-10.0, -40.0, 0.1],
        upper=[10.0, 40.0, 0.4],
        warm_start=[0.0, 0.0, 0.2],
        evaluate=evaluate,
        rng=np.random.default_rng(0),
        max_evaluations=10,
        **extra,  # type: ignore[arg-type]
    )


def test_initial_steps_are_capped_by_the_useful_step() -> None:
    p = _problem(useful_step=[0.5, 1.0, 0.3])
    # Spans 20, 80, 0.3: 0.25 of the range, at most 2 useful steps:
    # min(0.25, 2 * 0.5 / 20 = 0.05), min(0.25, 2 * 1 / 80 = 0.025), min(0.25, 2).
    np.testing.assert_allclose(p.initial_steps(0.25, 2.0), [0.05, 0.025, 0.25])
    # Without useful_step: the fraction of the range.
    np.testing.assert_allclose(_problem().initial_steps(0.25, 2.0), [0.25, 0.25, 0.25])


def test_random_points_lie_in_the_useful_region_three_times_in_four() -> None:
    # Moments M = (4, -1): release = (-4, 1); region in dM: [-4 - 1, 0 + 1] and
    # [0 - 2, 1 + 2] (2 useful steps of 0.5 and 1), the push over its whole box.
    p = _problem(useful_step=[0.5, 1.0, 0.3], release=[-4.0, 1.0, 0.2])
    z = p.random_unit_points(4000, 2.0)
    x = p.lower + z * p.span
    local, wide = x[np.arange(4000) % 4 != 3], x[np.arange(4000) % 4 == 3]
    assert local[:, 0].min() >= -5.0 and local[:, 0].max() <= 1.0
    assert local[:, 1].min() >= -2.0 and local[:, 1].max() <= 3.0
    # Uniform there: the quartiles of dM_1 near -3.5 and -0.5 (1000s of samples).
    np.testing.assert_allclose(np.percentile(local[:, 0], [25, 75]), [-3.5, -0.5], atol=0.2)
    # The fourth row spans the whole box (|dM_2| up to 40).
    assert wide[:, 1].min() < -30.0 and wide[:, 1].max() > 30.0
    # A release outside the box is clipped into it.
    assert _problem(useful_step=[1, 1, 1], release=[-50.0, 0.0, 0.2]).release[0] == -10.0


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ({"useful_step": [0.5, 0.0, 0.3]}, "useful_step must be 3 positive"),
        ({"useful_step": [0.5, 1.0]}, "useful_step must be 3 positive"),
        ({"release": [0.0, 1.0]}, r"release must have shape \(3,\)"),
    ],
)
def test_bad_useful_fields_are_refused(extra: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        _problem(**extra)


def test_the_step_problem_carries_the_useful_steps_and_the_release() -> None:
    scenario = load_scenario("tree_a")
    tracker = Tracker.from_scenario(scenario, 2, scenario.vessel.branch_ids[0], None)
    state = tracker.motion.initial_state()
    problem, _ = tracker.problem(state)
    # First step, M = 0, d_TN = 0.2 cm: u = EI 0.002 m / (1.5e-4, 0.5e-4) m².
    assert problem.useful_step is not None and problem.release is not None
    np.testing.assert_allclose(problem.useful_step[:2], [EI * 0.002 / 1.5e-4, EI * 0.002 / 0.5e-4])
    np.testing.assert_allclose(problem.useful_step[2], problem.span[2])  # the push: its box
    np.testing.assert_allclose(problem.release, problem.warm_start)  # nothing to release


# cmaes and cobyla size their first search by the useful step
# (StepProblem.useful_step), so they pass too (benchmarks/README.md, "parity").
OPTIMIZERS = ["ga", "cmaes", "cobyla", "slsqp"]


def tracked(optimizer: str, moment_step_max: float, n: int, every: int) -> set[str]:
    scenario = load_scenario("tree_a")
    tracking = dataclasses.replace(scenario.tracking, moment_step_max_Nm=moment_step_max)
    scenario = dataclasses.replace(scenario, tracking=tracking)
    out = set()
    for branch in scenario.vessel.branch_ids[::every]:
        opt = Slsqp() if optimizer == "slsqp" else create_optimizer(optimizer)
        if Tracker.from_scenario(scenario, n, branch, opt).track().success:
            out.add(branch)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("optimizer", OPTIMIZERS)
def test_huge_moment_bounds_never_reduce_success_on_tree_a(optimizer: str) -> None:
    """n = 2 (the count where tree_a is hard) on all 32 branches: success with
    moment_step_max 1e6 at least that with 5 (before the scaled box: 0 / 32)."""
    small = tracked(optimizer, 5.0, 2, 1)
    huge = tracked(optimizer, 1e6, 2, 1)
    assert len(huge) >= len(small), (optimizer, sorted(small - huge))


def test_huge_moment_bounds_track_on_a_quarter_of_tree_a() -> None:
    """The fast version: slsqp, n = 3, every 8th branch (all tracked with 5 N·m)."""
    small = tracked("slsqp", 5.0, 3, 8)
    huge = tracked("slsqp", 1e6, 3, 8)
    assert len(small) == 4 and huge >= small
