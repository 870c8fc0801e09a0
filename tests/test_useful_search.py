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
