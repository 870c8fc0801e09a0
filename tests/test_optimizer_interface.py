"""The step-problem view and the ranking helpers plugins build on.

:class:`StepProblem` input checks and unit-box maps, the feasible-first ranking
(values worked out by hand in each test) and the :class:`Incumbent` bookkeeping.
"""

from __future__ import annotations

import numpy as np
import pytest

from catsim.optimizers import (
    CONSTRAINT_NAMES,
    BatchEvaluation,
    Incumbent,
    StepProblem,
    feasible_first_order,
    reflect_into_unit_box,
    total_violation,
)

# ---------------------------------------------------------------- step problem view


def _dummy(X):
    return BatchEvaluation(np.zeros(len(X)), np.zeros((len(X), 2)))


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"lower": [0.0, 1.0]}, ValueError, "lower must be < upper.*variable 1"),
        ({"upper": [1.0]}, ValueError, "same shape"),
        ({"warm_start": [2.0, 0.5]}, ValueError, "warm_start .* outside the bounds"),
        ({"warm_start": [0.5]}, ValueError, "warm_start must have shape"),
        ({"lower": [0.0, np.nan]}, ValueError, "lower must be finite"),
        ({"hints": np.zeros((2, 3))}, ValueError, r"hints must have shape \(h, 2\)"),
        ({"max_evaluations": 0}, ValueError, "max_evaluations must be an integer >= 1"),
        ({"max_evaluations": 10.5}, ValueError, "max_evaluations"),
        ({"rng": np.random.RandomState(0)}, TypeError, "numpy.random.Generator"),
        ({"evaluate": None}, TypeError, "evaluate must be callable"),
    ],
)
def test_step_problem_rejects_bad_input(kwargs, error, match):
    args = {
        "lower": [0.0, 0.0],
        "upper": [1.0, 1.0],
        "warm_start": [0.5, 0.5],
        "evaluate": _dummy,
        "rng": np.random.default_rng(0),
        "max_evaluations": 10,
    }
    args.update(kwargs)
    with pytest.raises(error, match=match):
        StepProblem(**args)


def test_step_problem_view():
    p = StepProblem(
        lower=[-5.0, 0.1],
        upper=[5.0, 0.4],
        warm_start=[0.0, 0.4 + 1e-12],  # rounding-level excursion is clipped
        evaluate=_dummy,
        rng=np.random.default_rng(0),
        max_evaluations=10,
        hints=[[7.0, 0.2]],  # hints are clipped into the box
    )
    assert p.nvars == 2
    assert p.warm_start.tolist() == [0.0, 0.4]
    assert p.hints.tolist() == [[5.0, 0.2]]
    np.testing.assert_array_equal(
        p.clip(np.array([[-9.0, 0.3], [1.0, 9.0]])), [[-5, 0.3], [1, 0.4]]
    )
    # unit box: (x - lower) / (upper - lower), and back
    np.testing.assert_allclose(p.to_unit(np.array([0.0, 0.25])), [0.5, 0.5])
    np.testing.assert_allclose(
        p.from_unit(np.array([[0.5, 0.5], [1.0, 0.0]])), [[0, 0.25], [5, 0.1]]
    )
    assert p.from_unit(np.array([1.0, 1.0]))[1] <= 0.4
    assert StepProblem(p.lower, p.upper, p.warm_start, _dummy, p.rng, 5).hints.shape == (0, 2)
    assert p.constraint_names == CONSTRAINT_NAMES == ("d_tip", "d_body")
    with pytest.raises(ValueError):  # read-only views
        p.lower[0] = 1.0


def test_wrong_evaluation_shape_is_reported():
    def bad(X):
        return BatchEvaluation(np.zeros(len(X)), np.zeros((len(X), 3)))

    p = StepProblem([0.0], [1.0], [0.5], bad, np.random.default_rng(0), 10)
    with pytest.raises(RuntimeError, match=r"StepProblem.evaluate returned .*\(1, 2\)"):
        Incumbent(p).evaluate(np.array([[0.5]]))


# ------------------------------------------------------------------- ranking helpers


def test_total_violation_and_feasible_first_order():
    cons = np.array([[-1.0, 2.0], [0.5, 0.25], [np.nan, -1.0], [-0.0, 0.0]])
    # sum of positive parts by hand: 2, 0.75, NaN -> inf, 0
    np.testing.assert_array_equal(total_violation(cons), [2.0, 0.75, np.inf, 0.0])
    objective = np.array([5.0, 1.0, 3.0, 0.0, 2.0, np.nan])
    violation = np.array([0.0, 0.5, 0.0, 0.1, 0.0, 0.0])
    # feasible by objective (2 -> idx 4, 3 -> idx 2, 5 -> idx 0, NaN last), then
    # infeasible by violation (0.1 -> idx 3, 0.5 -> idx 1)
    assert feasible_first_order(objective, violation).tolist() == [4, 2, 0, 5, 3, 1]


def test_incumbent_keeps_best_by_deb_rules():
    table = {0.0: (5.0, [0.1, -1.0]), 1.0: (1.0, [0.3, 0.2]), 2.0: (9.0, [-1.0, 0.0])}

    def fun(X):
        rows = [table[float(x)] for x in X[:, 0]]
        return BatchEvaluation(
            np.array([r[0] for r in rows]), np.array([r[1] for r in rows], dtype=float)
        )

    p = StepProblem([0.0], [3.0], [1.0], fun, np.random.default_rng(0), 10)
    best = Incumbent(p)
    best.evaluate(np.array([[1.0]]))  # violation 0.5
    assert best.x.tolist() == [1.0] and not best.feasible
    best.evaluate(np.array([[0.0]]))  # violation 0.1 < 0.5 wins despite the larger J
    assert best.x.tolist() == [0.0]
    best.evaluate(np.array([[1.0], [2.0]]))  # feasible (c = 0 counts) beats everything
    assert best.x.tolist() == [2.0] and best.feasible and best.remaining == 6
    res = best.result(iterations=3)
    assert res.feasible and res.objective == 9.0 and res.evaluations == 4
    with pytest.raises(RuntimeError, match="exceeds the remaining budget"):
        best.evaluate(np.zeros((7, 1)))


def test_reflect_into_unit_box():
    z = np.array([0.25, 1.25, -0.25, 2.5, -1.75, 1.0, 0.0])
    # mirror at 0 and 1: 1.25 -> 0.75, -0.25 -> 0.25, 2.5 -> 0.5, -1.75 -> 0.25
    np.testing.assert_allclose(reflect_into_unit_box(z), [0.25, 0.75, 0.25, 0.5, 0.25, 1.0, 0.0])
