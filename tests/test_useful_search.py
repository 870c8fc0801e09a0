"""cmaes and cobyla size their first search by the useful step, not the box
(issue 14 item 3): in a box 2000 useful steps wide, their first samples stay
within a few useful steps of the start; without ``useful_step`` they spread over
the fraction of the range their options give.
"""

from __future__ import annotations

import numpy as np
import pytest

from catsim.optimizers import BatchEvaluation, StepProblem, create_optimizer

U = np.array([0.5, 2.0])  # useful steps of the two variables
HALF = 1000.0  # the box is [-1000, 1000]^2: 4000 and 1000 useful steps wide


def recorded(useful: bool) -> tuple[StepProblem, list[np.ndarray]]:
    batches: list[np.ndarray] = []

    def evaluate(X: np.ndarray) -> BatchEvaluation:
        batches.append(X.copy())
        # Feasible nowhere near the start (x_1 >= 900): every sample is ranked by
        # violation, so the searches keep their first scale for a while.
        return BatchEvaluation(np.sum(X**2, axis=1), (900.0 - X[:, :1]) * np.ones((1, 2)))

    problem = StepProblem(
        lower=[-HALF, -HALF],
        upper=[HALF, HALF],
        warm_start=[0.0, 0.0],
        evaluate=evaluate,
        rng=np.random.default_rng(1),
        max_evaluations=400,
        useful_step=U if useful else None,
    )
    return problem, batches


@pytest.mark.parametrize("useful", [True, False])
def test_cmaes_first_population_spreads_by_the_useful_step(useful: bool) -> None:
    problem, batches = recorded(useful)
    create_optimizer("cmaes", {"population_size": 400, "max_restarts": 0}).minimize(problem)
    first = batches[1]  # batches[0]: the warm start
    spread = first.std(axis=0)
    # sigma = min(0.25 * 2000, 8 u_i): 4 and 16 with useful_step, else 500 (sample
    # std of 400 normal draws: within 15 %).
    expected = 8.0 * U if useful else np.array([500.0, 500.0])
    np.testing.assert_allclose(spread, expected, rtol=0.15)


@pytest.mark.parametrize("useful", [True, False])
def test_cobyla_first_simplex_moves_by_the_useful_step(useful: bool) -> None:
    problem, batches = recorded(useful)
    create_optimizer("cobyla", {"random_starts": 0, "restart_while_infeasible": "false"}).minimize(
        problem
    )
    # batches[0]: the warm start; then COBYLA's points one by one from it. Its first
    # simplex steps each variable by the initial radius: min(0.2 * 2000, 2 u_i) =
    # 1 and 4 with useful_step, else 400.
    points = np.vstack(batches[1:4])
    moves = np.abs(points - problem.warm_start).max(axis=0)
    expected = 2.0 * U if useful else np.array([400.0, 400.0])
    np.testing.assert_allclose(moves, expected, rtol=1e-9)


def infeasible_everywhere() -> tuple[StepProblem, list[np.ndarray]]:
    """The box of :func:`recorded`, but no point is feasible (constant violation 1),
    so cobyla restarts until the budget is spent."""
    batches: list[np.ndarray] = []

    def evaluate(X: np.ndarray) -> BatchEvaluation:
        batches.append(X.copy())
        return BatchEvaluation(np.sum(X**2, axis=1), np.ones((len(X), 2)))

    problem = StepProblem(
        lower=[-HALF, -HALF],
        upper=[HALF, HALF],
        warm_start=[0.0, 0.0],
        evaluate=evaluate,
        rng=np.random.default_rng(2),
        max_evaluations=2000,
        useful_step=U,
    )
    return problem, batches


def restart_simplices(batches: list[np.ndarray]) -> list[tuple[int, np.ndarray]]:
    """(evaluations before the restart's screening batch, largest move of each
    variable in its run's first three points) for every restart. A restart
    screens 2 points in one batch (``restart_samples`` = 2); COBYLA then evaluates
    one point at a time: its start, then the start plus the first radius along
    each variable (or minus it, next to a bound)."""
    out = []
    spent = 0
    for i, batch in enumerate(batches):
        if (
            len(batch) == 2
            and i + 3 < len(batches)
            and all(len(b) == 1 for b in batches[i + 1 : i + 4])
        ):
            points = np.vstack(batches[i + 1 : i + 4])
            out.append((spent, np.abs(points - points[0]).max(axis=0)))
        spent += len(batch)
    return out


def run_restarts(escalate_after: float) -> list[tuple[int, np.ndarray]]:
    problem, batches = infeasible_everywhere()
    options = {"random_starts": 0, "restart_samples": 2, "escalate_after": escalate_after}
    result = create_optimizer("cobyla", options).minimize(problem)
    assert not result.feasible and result.evaluations == 2000
    return restart_simplices(batches)


def test_cobyla_escalated_restarts_double_the_first_radius() -> None:
    runs = run_restarts(0.0)
    assert len(runs) >= 4
    # Escalated from the first restart: 2 u_i x 2^k = (2, 8), (4, 16), (8, 32),
    # (16, 64) for the first four (far inside the box, 2000 wide).
    for k, (_, moves) in enumerate(runs[:4], start=1):
        np.testing.assert_allclose(moves, 2.0 * U * 2.0**k, rtol=1e-9)


def test_cobyla_restarts_keep_the_useful_radius_for_their_share_of_the_budget() -> None:
    runs = run_restarts(0.5)
    small = [moves for spent, moves in runs if spent < 1000]
    grown = [moves for spent, moves in runs if spent >= 1000]
    assert small and grown
    for moves in small:  # before half the budget: every first radius is 2 u_i
        np.testing.assert_allclose(moves, 2.0 * U, rtol=1e-9)
    np.testing.assert_allclose(grown[0], 4.0 * U, rtol=1e-9)  # then 4, 8, ... u_i


def test_cobyla_never_escalates_with_escalate_after_one() -> None:
    runs = run_restarts(1.0)
    assert len(runs) >= 4
    for _, moves in runs:
        np.testing.assert_allclose(moves, 2.0 * U, rtol=1e-9)


@pytest.mark.parametrize(
    ("option", "value"),
    [("escalate_after", 1.5), ("escalate_after", -0.1), ("escalate_factor", 1.0)],
)
def test_cobyla_rejects_bad_escalation_options(option: str, value: float) -> None:
    with pytest.raises(ValueError, match=option):
        create_optimizer("cobyla", {option: value})
