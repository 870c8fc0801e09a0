"""The core's local problem (``StepProblem.local``, ``_core.StepLocalProblem``) that
``slsqp`` runs on: one compiled call per point (issue 14, session 4 item 1).

Values against the batch evaluator (``problem.evaluate``, a separate code path),
unit-box derivatives against central differences of ``problem.evaluate``, the
active body samples, the count of evaluations and the best point by Deb's rules
recomputed here, bad input, and ``Incumbent.record``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from catsim.optimizers import Incumbent, create_optimizer
from catsim.planning.tracking import Tracker
from catsim.scenario import load_scenario

MARGIN = 1e-6


@pytest.fixture(scope="module")
def step_problem():
    """A mid-branch step of tree_a with 3 actuators (the catheter bent, body near the wall)."""
    scenario = load_scenario("tree_a")
    tracker = Tracker.from_scenario(scenario, 3, "00101", create_optimizer("slsqp"))
    state = tracker.initial_state()
    for _ in range(30):
        _, state = tracker.step(state)
    problem, _ = tracker.problem(state)
    return problem


def points(problem, k: int, seed: int = 1) -> np.ndarray:
    """k unit-box points near the warm start (where the step's solutions lie)."""
    rng = np.random.default_rng(seed)
    z0 = problem.to_unit(problem.warm_start)
    return np.clip(z0 + 0.05 * rng.standard_normal((k, problem.nvars)), 0.01, 0.99)


def test_values_are_the_batch_evaluators(step_problem) -> None:
    lp = step_problem.local(MARGIN)
    z = points(step_problem, 5)
    ev = step_problem.evaluate(step_problem.from_unit(z))
    grad = np.zeros(step_problem.nvars)
    for k in range(5):
        f = lp.objective(np.ascontiguousarray(z[k]), grad)
        assert f == pytest.approx(ev.objective[k], rel=1e-12, abs=1e-14)
        # The body values minus the threshold; their max is the d_body column.
        assert lp.last_body.max() == pytest.approx(ev.constraints[k, 1], rel=1e-10, abs=1e-13)
        pieces = np.zeros(lp.n_pieces)
        lp.constraints(pieces, np.ascontiguousarray(z[k]), np.zeros(0))
        assert lp.n_pieces == 1 + 100  # d_tip and every body sample (the default)
        assert pieces[0] - MARGIN == pytest.approx(ev.constraints[k, 0], rel=1e-10, abs=1e-13)
        assert pieces[1:].max() - MARGIN == pytest.approx(ev.constraints[k, 1], abs=1e-12)


def test_unit_box_derivatives_match_central_differences_of_evaluate(step_problem) -> None:
    lp = step_problem.local(MARGIN)
    n = step_problem.nvars
    h = 1e-6
    for z in points(step_problem, 3, seed=2):
        grad = np.zeros(n)
        lp.objective(np.ascontiguousarray(z), grad)
        jac = np.zeros((lp.n_pieces, n))
        lp.constraints(np.zeros(lp.n_pieces), np.ascontiguousarray(z), jac)
        Z = np.vstack([z + h * e for e in np.eye(n)] + [z - h * e for e in np.eye(n)])
        ev = step_problem.evaluate(step_problem.from_unit(Z))
        fd_obj = (ev.objective[:n] - ev.objective[n:]) / (2 * h)
        fd_tip = (ev.constraints[:n, 0] - ev.constraints[n:, 0]) / (2 * h)
        scale = np.abs(fd_obj).max()
        np.testing.assert_allclose(grad, fd_obj, rtol=0, atol=1e-5 * scale)
        np.testing.assert_allclose(jac[0], fd_tip, rtol=0, atol=1e-5 * np.abs(fd_tip).max())


def test_active_samples_select_the_pieces(step_problem) -> None:
    lp = step_problem.local(MARGIN)
    z = np.ascontiguousarray(points(step_problem, 1)[0])
    full = np.zeros(lp.n_pieces)
    full_jac = np.zeros((lp.n_pieces, step_problem.nvars))
    lp.constraints(full, z, full_jac)
    lp.set_active([70, 3, 70, 99])  # sorted and deduplicated
    assert lp.active == [3, 70, 99] and lp.n_pieces == 4
    sub = np.zeros(4)
    sub_jac = np.zeros((4, step_problem.nvars))
    lp.constraints(sub, z, sub_jac)
    np.testing.assert_array_equal(sub, full[[0, 4, 71, 100]])
    np.testing.assert_array_equal(sub_jac, full_jac[[0, 4, 71, 100]])
    with pytest.raises(ValueError, match=r"active sample index lies outside \[0, S\)"):
        lp.set_active([100])


def test_counts_new_points_and_keeps_the_best_by_debs_rules(step_problem) -> None:
    lp = step_problem.local(MARGIN)
    assert lp.best() is None and lp.evaluations == 0
    z = points(step_problem, 6, seed=3)
    grad = np.zeros(step_problem.nvars)
    for row in z:
        lp.objective(np.ascontiguousarray(row), grad)
        lp.objective(np.ascontiguousarray(row), grad)  # the same point again: cached
    assert lp.evaluations == 6
    ev = step_problem.evaluate(step_problem.from_unit(z))
    viol = np.maximum(ev.constraints, 0.0).sum(axis=1)
    feasible_first = np.lexsort((ev.objective, viol))  # Deb: violation, then objective
    best_z, f, v, cons = lp.best()
    k = int(feasible_first[0])
    np.testing.assert_array_equal(best_z, z[k])
    assert f == pytest.approx(ev.objective[k], rel=1e-12)
    assert v == pytest.approx(viol[k], abs=1e-12)
    np.testing.assert_allclose(cons, ev.constraints[k], rtol=1e-10, atol=1e-13)


def test_a_non_finite_point_is_not_evaluated(step_problem) -> None:
    lp = step_problem.local(MARGIN)
    grad = np.ones(step_problem.nvars)
    z = np.full(step_problem.nvars, np.nan)
    assert lp.objective(z, grad) == 1e300
    np.testing.assert_array_equal(grad, 0.0)
    result = np.zeros(lp.n_pieces)
    lp.constraints(result, z, np.zeros(0))
    np.testing.assert_array_equal(result, 1e300)
    assert lp.evaluations == 0 and not lp.at(z)


def test_bad_buffers_are_refused(step_problem) -> None:
    lp = step_problem.local(MARGIN)
    n = step_problem.nvars
    with pytest.raises(ValueError, match=f"z must have {n} entries, got {n + 1}"):
        lp.objective(np.zeros(n + 1), np.zeros(0))
    with pytest.raises(TypeError, match="z must be a C-contiguous float64 array"):
        lp.objective(np.zeros(n, dtype=np.float32), np.zeros(0))
    with pytest.raises(TypeError, match="grad must be a writeable C-contiguous float64 array"):
        lp.objective(np.zeros(n), np.zeros(n, dtype=np.int64))
    with pytest.raises(ValueError, match=f"result must have {lp.n_pieces} entries, got 2"):
        lp.constraints(np.zeros(2), np.zeros(n), np.zeros(0))


def test_slsqp_on_the_local_problem_keeps_budget_and_bounds(step_problem) -> None:
    budget = 400
    problem = dataclasses.replace(step_problem, max_evaluations=budget)
    calls = []

    def counted(X):
        calls.append(X.shape[0])
        return step_problem.evaluate(X)

    problem = dataclasses.replace(problem, evaluate=counted)
    opt = create_optimizer("slsqp")
    r = opt.minimize(problem)
    assert r.feasible
    assert r.evaluations <= budget and sum(calls) <= r.evaluations
    assert np.all(r.x >= problem.lower) and np.all(r.x <= problem.upper)
    # Its values are the batch evaluator's at r.x (to rounding).
    ev = step_problem.evaluate(r.x[None, :])
    assert r.objective == pytest.approx(ev.objective[0], rel=1e-12)
    np.testing.assert_allclose(r.constraints, ev.constraints[0], rtol=1e-9, atol=1e-13)


def test_incumbent_record_counts_and_ranks(step_problem) -> None:
    best = Incumbent(dataclasses.replace(step_problem, max_evaluations=10))
    best.record(np.zeros(step_problem.nvars), 5.0, np.array([0.1, -1.0]), 3)
    assert best.evaluations == 3 and best.violation == pytest.approx(0.1)
    best.record(np.ones(step_problem.nvars), 9.0, np.array([-0.1, -1.0]), 2)  # feasible wins
    assert best.feasible and best.objective == 9.0 and best.evaluations == 5
    best.record(np.zeros(step_problem.nvars), 1.0, np.array([0.0, 0.2]), 1)  # infeasible loses
    assert best.objective == 9.0
    with pytest.raises(RuntimeError, match="5 evaluations exceed the remaining budget of 4"):
        best.record(np.zeros(step_problem.nvars), 0.0, np.array([-1.0, -1.0]), 5)
