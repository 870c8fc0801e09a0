"""The per-step fast paths of the tracker give the numbers of the checked, unbound ones.

``StepProblem.prevalidated`` (no checks), ``StepModel.bind`` (the state converted
once), the directly built per-step seeds, the shared grid samples and the tracker's
cached tip: each is compared here with the route it replaces, bit for bit.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from catsim.optimizers import BatchEvaluation, StepProblem, create_optimizer
from catsim.planning.step_problem import optimizer_seed, step_samples, step_seed
from catsim.planning.tracking import Tracker
from catsim.scenario import load_scenario
from catsim.scenario.spec import SampleScheme


def _evaluate(x: np.ndarray) -> BatchEvaluation:
    return BatchEvaluation(objective=x.sum(axis=1), constraints=x[:, :2] - 1.0)


def test_prevalidated_equals_the_checked_constructor() -> None:
    lower, upper = np.array([-1.0, 0.0, 0.5]), np.array([1.0, 2.0, 3.0])
    warm = np.array([0.0, 1.0, 1.0])
    hints = np.array([[0.5, 0.5, 0.5], [1.0, 2.0, 3.0]])
    fields = dict(
        evaluate=_evaluate,
        rng=np.random.default_rng(3),
        max_evaluations=7,
        constraint_names=("d_tip", "d_body"),
    )
    checked = StepProblem(lower=lower, upper=upper, warm_start=warm, hints=hints, **fields)
    fast = StepProblem.prevalidated(
        lower=lower.copy(), upper=upper.copy(), warm_start=warm.copy(), hints=hints.copy(), **fields
    )
    for name in ("lower", "upper", "warm_start", "hints", "span"):
        a, b = getattr(checked, name), getattr(fast, name)
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), name
        assert not b.flags.writeable, name
    assert fast.max_evaluations == 7 and fast.nvars == 3
    assert fast.gradient is None and fast.local is None
    z = np.array([[0.25, 0.5, 1.0]])
    assert fast.from_unit(z).tobytes() == checked.from_unit(z).tobytes()


def test_user_construction_still_checks() -> None:
    with pytest.raises(ValueError, match="lower must be < upper"):
        StepProblem(
            lower=np.array([1.0]),
            upper=np.array([0.0]),
            warm_start=np.array([0.5]),
            evaluate=_evaluate,
            rng=np.random.default_rng(0),
            max_evaluations=1,
        )


def test_direct_seeds_equal_the_spawned_children() -> None:
    for seed, n, t in ((0, 2, 0), (7, 3, 41), (123456789, 4, 5)):
        first, second = step_seed(seed, n, t).spawn(2)
        mine = optimizer_seed(seed, n, t)
        a = np.random.default_rng(first).random(5)
        assert a.tobytes() == np.random.default_rng(mine).random(5).tobytes()
        # mc samples come from the second child: l (1 - U).
        settings = load_scenario("tree_a").tracking
        mc = dataclasses.replace(settings, sample_scheme=SampleScheme.MC)
        got = step_samples(mc, seed, n, t, 20.0)
        want = 20.0 * (1.0 - np.random.default_rng(second).random(int(settings.body_samples)))
        assert got.tobytes() == want.tobytes()


def test_grid_samples_are_the_midpoints_and_shared() -> None:
    settings = load_scenario("tree_a").tracking
    s = int(settings.body_samples)
    a = step_samples(settings, 0, 2, 3, 20.0)
    b = step_samples(settings, 5, 3, 9, 20.0)
    assert a is b and not a.flags.writeable
    assert np.array_equal(a, (np.arange(s) + 0.5) * (20.0 / s))


@pytest.mark.parametrize("n", [2, 3])
def test_bound_step_and_tip_cache_match_the_unbound_calls(n: int) -> None:
    scenario = load_scenario("tree_a")
    tracker = Tracker.from_scenario(scenario, n, "01101", create_optimizer("slsqp"))
    state = tracker.initial_state()
    for _ in range(12):
        _, state = tracker.step(state)
    # The tip the record cached equals the motion's own computation.
    tip, heading = tracker.tip(state)
    own_tip, own_heading = tracker.motion.tip(state)
    assert tip.tobytes() == own_tip.tobytes() and heading == own_heading
    target, sigma = tracker.path_arc(state.steps_done), tracker.step_samples(state.steps_done)
    bound = tracker.motion.bind(state, target, sigma)
    problem, measure = tracker.problem(state)
    actions = problem.from_unit(np.random.default_rng(1).random((9, problem.nvars)))
    # The core called by hand, every conversion to metres written out here.
    core = tracker.motion.model._evaluator
    u = actions.copy()
    u[:, n] *= 0.01
    si = (state.moments, state.depth * 0.01, state.base * 0.01, state.heading, target * 0.01)
    raw = core.evaluate(*si, sigma * 0.01, u)
    want = {key: value * 100.0 for key, value in raw.items()}
    for got in (bound.evaluate(actions), measure(actions)):
        assert set(got) == set(want)
        for key in want:
            assert got[key].tobytes() == want[key].tobytes(), key
    raw_jac = core.evaluate_jacobian(*si, sigma * 0.01, u[0])
    jac = bound.evaluate_jacobian(actions[0])
    assert np.asarray(jac["body"]).tobytes() == (np.asarray(raw_jac["body"]) * 100.0).tobytes()
    assert jac["d_tip"] == float(raw_jac["d_tip"]) * 100.0
    grad = np.asarray(raw_jac["objective_grad"]) * 100.0
    grad[n] = np.asarray(raw_jac["objective_grad"])[n]  # per cm of push: d(m)/d(m)
    assert np.asarray(jac["objective_grad"]).tobytes() == grad.tobytes()


def test_state_tip_equals_the_checked_tip() -> None:
    scenario = load_scenario("tree_a")
    for n in (1, 3):
        tracker = Tracker.from_scenario(scenario, n, "01101", None)
        catheter = tracker.catheter
        rng = np.random.default_rng(n)
        moments, base, heading = rng.normal(size=n), rng.normal(size=2), 0.7
        a, ha = catheter.tip(moments, base, heading)
        b, hb = catheter.state_tip(moments, base, heading)
        assert a.tobytes() == b.tobytes() and ha == hb
        frame = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        frame[:, 2] *= np.sign(np.linalg.det(frame))  # right-handed
        base3 = rng.normal(size=3)
        a3, fa = catheter.tip(moments, base=base3, frame=frame)
        b3, fb = catheter.state_tip(moments, base3, 0.0, frame)
        assert a3.tobytes() == b3.tobytes() and fa.tobytes() == fb.tobytes()
    with pytest.raises(ValueError, match="too large"):
        catheter.state_tip(np.full(3, 1e308), np.zeros(2), 0.0)


def test_deferred_generator_draws_as_an_eager_one() -> None:
    lower, upper = np.zeros(2), np.ones(2)
    fields = dict(
        lower=lower,
        upper=upper,
        warm_start=np.full(2, 0.5),
        evaluate=_evaluate,
        max_evaluations=3,
        hints=np.empty((0, 2)),
        constraint_names=("d_tip", "d_body"),
    )
    made = []

    def make() -> np.random.Generator:
        made.append(1)
        return np.random.default_rng(optimizer_seed(4, 2, 9))

    lazy = StepProblem.prevalidated(
        rng=make, **{k: np.copy(v) if isinstance(v, np.ndarray) else v for k, v in fields.items()}
    )
    assert isinstance(lazy, StepProblem) and not made  # nothing built yet
    eager = np.random.default_rng(step_seed(4, 2, 9).spawn(2)[0])
    assert lazy.rng.random(4).tobytes() == eager.random(4).tobytes()
    assert lazy.rng.random(3).tobytes() == eager.random(3).tobytes()  # the same generator
    assert len(made) == 1 and isinstance(lazy.rng, np.random.Generator)
    # The checked constructor accepts it, as the slsqp fallback builds one.
    copy = StepProblem(**{**fields, "rng": lazy.rng})
    assert copy.rng is lazy.rng


def test_a_tracker_problem_survives_dataclasses_replace() -> None:
    tracker = Tracker.from_scenario(load_scenario("tree_a"), 2, "01101", create_optimizer("slsqp"))
    problem, _ = tracker.problem(tracker.initial_state())
    first = problem.rng.random(3)
    again, _ = tracker.problem(tracker.initial_state())
    copy = dataclasses.replace(again, max_evaluations=5)  # checked again on the way
    assert copy.max_evaluations == 5 and isinstance(copy.rng, np.random.Generator)
    assert copy.rng.random(3).tobytes() == first.tobytes()
