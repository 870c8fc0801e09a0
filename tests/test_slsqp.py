"""The gradient-based ``slsqp`` optimiser (issue 14 item 2).

Closed-form constrained problems (with and without ``problem.gradient``), the
fallback to a global optimiser when the local solve finds nothing feasible,
budget and bound discipline, reproducibility, and tracking a small tree.
"""

from __future__ import annotations

import numpy as np
import pytest

from catsim.optimizers import BatchEvaluation, StepGradient, StepProblem
from catsim.optimizers.slsqp import Slsqp


def quadratic(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """min (x0 - 2)^2 + (x1 - 1)^2  s.t.  x0 + x1 - 2 <= 0 and x0 - 3 <= 0.

    The unconstrained minimum (2, 1) breaks the first constraint; the solution is
    its projection onto x0 + x1 = 2: (1.5, 0.5), objective 0.5.
    """
    obj = (X[:, 0] - 2.0) ** 2 + (X[:, 1] - 1.0) ** 2
    cons = np.column_stack([X[:, 0] + X[:, 1] - 2.0, X[:, 0] - 3.0])
    return obj, cons


def quadratic_gradient(x: np.ndarray) -> StepGradient:
    obj, cons = quadratic(x[None, :])
    jac = np.array([[1.0, 1.0], [1.0, 0.0]])
    return StepGradient(
        objective=float(obj[0]),
        objective_grad=np.array([2 * (x[0] - 2.0), 2 * (x[1] - 1.0)]),
        constraints=cons[0],
        constraint_jac=jac,
        pieces=cons[0],
        piece_jac=jac,
        piece_constraint=np.array([0, 1]),
    )


class Counter:
    def __init__(self, fun) -> None:
        self.fun, self.rows = fun, 0

    def __call__(self, X: np.ndarray) -> BatchEvaluation:
        self.rows += X.shape[0]
        obj, cons = self.fun(X)
        return BatchEvaluation(obj, cons)


def problem(fun, gradient=None, budget=500, warm=(-4.0, -4.0), lower=-5.0, upper=5.0):
    return StepProblem(
        lower=np.full(2, lower),
        upper=np.full(2, upper),
        warm_start=np.array(warm),
        evaluate=Counter(fun),
        rng=np.random.default_rng(0),
        max_evaluations=budget,
        gradient=gradient,
    )


@pytest.mark.parametrize("with_gradient", [True, False])
def test_active_linear_constraint_closed_form(with_gradient: bool) -> None:
    p = problem(quadratic, quadratic_gradient if with_gradient else None)
    r = Slsqp(fallback="none", constraint_margin=0.0).minimize(p)
    assert r.feasible
    np.testing.assert_allclose(r.x, [1.5, 0.5], atol=1e-6)
    assert r.objective == pytest.approx(0.5, abs=1e-6)
    # The result carries the values its evaluation returned.
    obj, cons = quadratic(r.x[None, :])
    assert r.objective == obj[0] and np.array_equal(r.constraints, cons[0])
    assert r.evaluations == p.evaluate.rows  # type: ignore[attr-defined]
    # A local method: tens of evaluations, not thousands (finite differences add 2 per point).
    assert r.evaluations <= (30 if with_gradient else 90)


def test_margin_keeps_the_converged_point_feasible() -> None:
    r = Slsqp(fallback="none", constraint_margin=1e-6).minimize(
        problem(quadratic, quadratic_gradient)
    )
    assert r.feasible and r.constraints[0] <= -1e-6 * 0.99
    assert r.x.sum() == pytest.approx(2.0 - 1e-6, abs=1e-8)


def plateau(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Feasible only in the disc of radius 0.5 about (4, 4); the constraint is flat
    elsewhere (no gradient information: a local method cannot find the disc)."""
    r = np.hypot(X[:, 0] - 4.0, X[:, 1] - 4.0)
    inside = np.where(r <= 0.5, -1.0, 1.0)
    return X[:, 0] ** 2 + X[:, 1] ** 2, np.column_stack([inside, inside])


def wide_plateau(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """As :func:`plateau` with a disc of radius 2: 12.6 % of the box [-5, 5]^2, so 256
    uniform points all miss it with probability 0.874^256 < 1e-14."""
    r = np.hypot(X[:, 0] - 4.0, X[:, 1] - 4.0)
    inside = np.where(r <= 2.0, -1.0, 1.0)
    return X[:, 0] ** 2 + X[:, 1] ** 2, np.column_stack([inside, inside])


def test_random_starts_run_when_the_starts_find_nothing_feasible() -> None:
    opt = Slsqp(fallback="none", random_starts=256, max_local_starts=1)
    p = problem(wide_plateau, budget=3000)
    r = opt.minimize(p)
    assert r.feasible and not opt.last_used_fallback
    assert np.hypot(r.x[0] - 4.0, r.x[1] - 4.0) <= 2.0
    assert 256 < r.evaluations == p.evaluate.rows <= 3000  # type: ignore[attr-defined]


def test_fallback_runs_only_when_the_local_solve_finds_nothing_feasible() -> None:
    local = Slsqp(fallback="none")
    r = local.minimize(problem(plateau, budget=3000))
    assert not r.feasible and not local.last_used_fallback
    # The multi-start leaves the fallback a quarter of the budget (fallback_share).
    fallback = Slsqp(fallback="ga")
    r = fallback.minimize(problem(plateau, budget=3000))
    assert fallback.last_used_fallback and r.feasible
    assert np.hypot(r.x[0] - 4.0, r.x[1] - 4.0) <= 0.5
    assert r.evaluations <= 3000
    # With a feasible local solution the fallback is not used.
    quick = Slsqp(fallback="ga")
    quick.minimize(problem(quadratic, quadratic_gradient))
    assert not quick.last_used_fallback


def test_random_runs_keep_their_own_cap() -> None:
    # No feasible point anywhere (plateau), no gradient: each SLSQP point costs
    # 1 + 2 evaluations (forward differences). Warm start 1, its run at most
    # 3 x 100, the random batch 256, then 16 runs of at most 3 x 5.
    capped = Slsqp(fallback="none", random_evaluations_per_start=5).minimize(
        problem(plateau, budget=5000)
    )
    assert not capped.feasible
    assert 256 < capped.evaluations <= 1 + 3 * 100 + 256 + 16 * 3 * 5
    full = Slsqp(fallback="none").minimize(problem(plateau, budget=5000))
    assert full.evaluations > capped.evaluations


@pytest.mark.parametrize("budget", [1, 2, 5])
def test_tiny_budgets_are_respected(budget: int) -> None:
    p = problem(quadratic, quadratic_gradient, budget=budget)
    r = Slsqp().minimize(p)
    assert r.evaluations == p.evaluate.rows <= budget  # type: ignore[attr-defined]
    assert np.all(r.x >= p.lower) and np.all(r.x <= p.upper)


def test_bit_identical_reproducibility() -> None:
    a = Slsqp().minimize(problem(plateau, budget=2000))
    b = Slsqp().minimize(problem(plateau, budget=2000))
    assert np.array_equal(a.x, b.x) and a.objective == b.objective
    assert a.evaluations == b.evaluations


def test_nan_values_never_win() -> None:
    def holes(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        obj, cons = quadratic(X)
        obj[X[:, 0] > 1.0] = np.nan
        return obj, cons

    r = Slsqp(fallback="none").minimize(problem(holes))
    assert np.isfinite(r.objective) and r.x[0] <= 1.0


def test_options_are_checked() -> None:
    with pytest.raises(ValueError, match="'fallback' must name another optimiser"):
        Slsqp(fallback="slsqp")
    with pytest.raises(ValueError, match="max_local_starts"):
        Slsqp(max_local_starts=0)
    with pytest.raises(ValueError, match="random_evaluations_per_start"):
        Slsqp(random_evaluations_per_start=0)
    with pytest.raises(ValueError, match="unknown optimizer"):
        Slsqp(fallback="nosuchoptimiser")


def test_tracks_the_small_tree_like_cobyla(small_tree_file) -> None:
    from catsim.optimizers import create_optimizer
    from catsim.planning.tracking import Tracker
    from catsim.scenario import load_scenario

    scenario = load_scenario(small_tree_file())
    for branch in scenario.vessel.branch_ids:
        ours = Tracker.from_scenario(scenario, 2, branch, Slsqp()).track()
        theirs = Tracker.from_scenario(scenario, 2, branch, create_optimizer("cobyla")).track()
        assert ours.success and theirs.success
        per_step = ours.evaluations / len(ours.steps)
        assert per_step < 100  # cobyla's multistart spends several hundred here
