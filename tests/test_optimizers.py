"""The built-in optimisers (ga, cmaes, cobyla).

The optimisers are checked on constrained problems whose solutions are known in
closed form (written out in each test), for bound activity, infeasibility (least
violation), bit-identical reproducibility, budget and batch discipline; one fixed
problem against results recorded from the code before the interface was split.
The step-problem view and ranking are tested in ``test_optimizer_interface.py``,
options and the registry in ``test_optimizer_registry.py``.

Longer than ~400 lines because every test here runs all three built-ins on the
same problem fixtures (``make_problem``, ``Recorder``, ``check_consistent``).
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable

import numpy as np
import pytest

from catsim.optimizers import (
    BatchEvaluation,
    OptimizerResult,
    StepProblem,
    create_optimizer,
)
from catsim.optimizers.cmaes import CMAES
from catsim.optimizers.cobyla import Cobyla
from catsim.optimizers.ga import GeneticAlgorithm

BUILTINS = {"ga": GeneticAlgorithm, "cmaes": CMAES, "cobyla": Cobyla}
ALL = pytest.mark.parametrize("name", sorted(BUILTINS))

# The default stopping rules are tuned for tracking speed (a stall tolerance of 1e-4
# on a cm-scale objective); the closed-form accuracy checks ask for tight ones.
PRECISE = {
    "ga": {"function_tolerance": 1e-8},
    "cmaes": {"function_tolerance": 1e-8, "stall_iterations": 30},
    "cobyla": {"x_tolerance": 1e-7},
}
# Accuracy each method then reaches on the smooth test problems: the GA is a global,
# population-based method and converges slowest.
OBJ_TOL = {"ga": 2e-2, "cmaes": 1e-6, "cobyla": 1e-6}
X_TOL = {"ga": 1e-1, "cmaes": 1e-3, "cobyla": 1e-3}


class Recorder:
    """Wraps a vectorised (objective, constraints) function; records every batch."""

    def __init__(self, fun: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]) -> None:
        self.fun = fun
        self.batches: list[np.ndarray] = []

    def __call__(self, X: np.ndarray) -> BatchEvaluation:
        assert X.dtype == np.float64 and X.flags.c_contiguous and X.ndim == 2
        self.batches.append(X.copy())
        obj, cons = self.fun(X)
        return BatchEvaluation(np.asarray(obj, float), np.asarray(cons, float))

    @property
    def sizes(self) -> list[int]:
        return [b.shape[0] for b in self.batches]


def make_problem(
    fun: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    lower,
    upper,
    warm=None,
    *,
    seed=0,
    budget=20000,
    hints=None,
) -> tuple[StepProblem, Recorder]:
    lower = np.asarray(lower, float)
    upper = np.asarray(upper, float)
    warm = (lower + upper) / 2 if warm is None else np.asarray(warm, float)
    rec = Recorder(fun)
    problem = StepProblem(
        lower=lower,
        upper=upper,
        warm_start=warm,
        evaluate=rec,
        rng=np.random.default_rng(seed),
        max_evaluations=budget,
        hints=np.empty((0, lower.size)) if hints is None else np.asarray(hints, float),
    )
    return problem, rec


def ball_constrained(a, b, r):
    """Minimise |x - a| subject to |x - b| <= r (second constraint always inactive)."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)

    def fun(X):
        c = np.linalg.norm(X - b, axis=1) - r
        return np.linalg.norm(X - a, axis=1), np.stack((c, np.full_like(c, -1.0)), axis=1)

    return fun


def two_disjoint_balls(b1, r1, b2, r2):
    """Objective sum(x); constraints |x - b1| <= r1 and |x - b2| <= r2 (disjoint)."""

    def fun(X):
        c1 = np.linalg.norm(X - b1, axis=1) - r1
        c2 = np.linalg.norm(X - b2, axis=1) - r2
        return X.sum(axis=1), np.stack((c1, c2), axis=1)

    return fun


def check_consistent(res: OptimizerResult, problem: StepProblem, rec: Recorder) -> None:
    """The result is an evaluated point with its own values, inside bounds and budget."""
    assert res.evaluations == sum(rec.sizes) <= problem.max_evaluations
    assert np.all(res.x >= problem.lower) and np.all(res.x <= problem.upper)
    obj, cons = rec.fun(res.x[None, :])
    assert res.objective == obj[0]
    np.testing.assert_array_equal(res.constraints, cons[0])
    assert any((b == res.x).all(axis=1).any() for b in rec.batches)


# ------------------------------------------------------------------ closed-form problems


@ALL
@pytest.mark.parametrize("n", [2, 3, 5])
def test_active_ball_constraint(name, n):
    # a lies outside the ball, so the optimum is the ball point nearest to a:
    # x* = b + r (a - b)/|a - b|, J* = |a - b| - r.
    rs = np.random.default_rng(100 + n)
    a = rs.uniform(-3, 3, n)
    b = rs.uniform(-3, 3, n)
    r = 0.4 * np.linalg.norm(a - b)
    x_star = b + r * (a - b) / np.linalg.norm(a - b)
    j_star = np.linalg.norm(a - b) - r
    problem, rec = make_problem(ball_constrained(a, b, r), -np.full(n, 5.0), np.full(n, 5.0))
    res = BUILTINS[name](**PRECISE[name]).minimize(problem)
    check_consistent(res, problem, rec)
    assert res.feasible
    assert res.objective == pytest.approx(j_star, abs=OBJ_TOL[name])
    assert np.abs(res.x - x_star).max() < X_TOL[name]


@ALL
def test_inactive_constraint_interior_optimum(name):
    # a inside the ball: x* = a, J* = 0. Scales differ per variable as in catsim
    # (moments in [-5, 5], push in [0.1, 0.4]).
    lower = np.array([-5.0, -5.0, -5.0, 0.1])
    upper = np.array([5.0, 5.0, 5.0, 0.4])
    a = np.array([1.5, -2.0, 0.5, 0.3])
    scale = upper - lower

    def fun(X):
        d = np.linalg.norm((X - a) / scale, axis=1)
        return d, np.stack((d - 0.3, np.full_like(d, -1.0)), axis=1)

    problem, rec = make_problem(fun, lower, upper, warm=[0.0, 0.0, 0.0, 0.2])
    res = BUILTINS[name](**PRECISE[name]).minimize(problem)
    check_consistent(res, problem, rec)
    assert res.feasible
    assert res.objective < OBJ_TOL[name]
    assert np.abs((res.x - a) / scale).max() < X_TOL[name]


@ALL
def test_box_bounds_active(name):
    # Separable quadratic with its free minimum outside the box in two variables:
    # the constrained minimiser is clip(a) = (5, 0.4, -1), J* = (1/10)^2 + (0.1/0.3)^2.
    lower = np.array([-5.0, 0.1, -3.0])
    upper = np.array([5.0, 0.4, 3.0])
    a = np.array([6.0, 0.5, -1.0])
    scale = np.array([10.0, 0.3, 6.0])

    def fun(X):
        f = (((X - a) / scale) ** 2).sum(axis=1)
        return f, np.full((X.shape[0], 2), -1.0)

    problem, rec = make_problem(fun, lower, upper)
    res = BUILTINS[name](**PRECISE[name]).minimize(problem)
    check_consistent(res, problem, rec)
    x_star = np.array([5.0, 0.4, -1.0])
    j_star = 0.1**2 + (0.1 / 0.3) ** 2
    assert res.objective == pytest.approx(j_star, abs=OBJ_TOL[name])
    assert np.abs((res.x - x_star) / scale).max() < X_TOL[name] / 10


@ALL
def test_infeasible_problem_returns_least_violation(name):
    # Two disjoint balls: by the triangle inequality the total violation
    # (|x-b1| - r1) + (|x-b2| - r2) >= |b1 - b2| - r1 - r2, with equality on the
    # segment between the balls; here |b1 - b2| = 4 and r1 + r2 = 1.5.
    b1 = np.array([-2.0, 0.0, 0.0])
    b2 = np.array([2.0, 0.0, 0.0])
    # The warm start is off the segment: its violation is 2 sqrt(10.25) - 1.5 = 4.90.
    problem, rec = make_problem(
        two_disjoint_balls(b1, 0.5, b2, 1.0),
        -np.full(3, 4.0),
        np.full(3, 4.0),
        warm=[0.0, 2.0, 1.5],
        budget=6000,
    )
    res = BUILTINS[name]().minimize(problem)
    check_consistent(res, problem, rec)
    assert not res.feasible
    assert res.violation == pytest.approx(4.0 - 1.5, abs=1e-4)  # default options
    # Never feasible, so the search goes on until the budget (CMA-ES may leave less
    # than one population unused).
    assert res.evaluations >= problem.max_evaluations - 64


@ALL
def test_degenerate_feasible_set_in_nine_dimensions(name):
    # The "2n actuators reproduce n" situation: 8 variables act only through pair
    # sums y = (x0+x1, x2+x3, ...), and the target y* = S u* comes from a known
    # u*, so the feasible set (|S x - y*| <= 0.05, |x8 - 0.3| <= 0.02) is a thin
    # slab around a 4-dimensional plane, far from the warm start.
    rs = np.random.default_rng(7)
    u_star = rs.uniform(-2.0, 2.0, 8)
    S = np.kron(np.eye(4), np.ones((1, 2)))
    y_star = S @ u_star

    def fun(X):
        tip = np.linalg.norm(X[:, :8] @ S.T - y_star, axis=1)
        push = np.abs(X[:, 8] - 0.3)
        return tip + push, np.stack((tip - 0.05, push - 0.02), axis=1)

    lower = np.r_[np.full(8, -5.0), 0.1]
    upper = np.r_[np.full(8, 5.0), 0.4]
    problem, rec = make_problem(fun, lower, upper, warm=np.r_[np.zeros(8), 0.2])
    res = BUILTINS[name]().minimize(problem)
    check_consistent(res, problem, rec)
    assert res.feasible
    obj, _ = fun(np.r_[u_star, 0.3][None, :])
    assert obj[0] == 0.0  # the known point is optimal, so J* = 0
    assert res.objective < 0.05


@ALL
@pytest.mark.parametrize("where", ["warm_start", "hint"])
def test_isolated_feasible_start_is_found(name, where):
    # Feasible only at one exact point (the constraint is a step with no slope), so
    # only evaluating that very start can find it: warm start and hints are always
    # among the evaluated candidates.
    n = 5
    special = np.array([0.3, -0.7, 1.1, 0.05, 0.25])

    def fun(X):
        hit = (X == special).all(axis=1)
        c = np.where(hit, -1.0, 1.0)
        return X.sum(axis=1), np.stack((c, c), axis=1)

    lower, upper = -np.full(n, 2.0), np.full(n, 2.0)
    if where == "warm_start":
        problem, rec = make_problem(fun, lower, upper, warm=special, budget=3000)
    else:
        hints = np.vstack((np.ones(n), special))
        problem, rec = make_problem(fun, lower, upper, hints=hints, budget=3000)
    res = BUILTINS[name]().minimize(problem)
    assert res.feasible
    np.testing.assert_array_equal(res.x, special)
    check_consistent(res, problem, rec)


@ALL
def test_nan_evaluations_never_win(name):
    # Objective |x|^2, but NaN (objective and constraints) for x0 < -0.5: the optimum
    # x* = 0, J* = 0 lies in the finite part, and no NaN point may be returned.
    def fun(X):
        f = (X**2).sum(axis=1)
        c = np.full((X.shape[0], 2), -1.0)
        bad = X[:, 0] < -0.5
        f[bad] = np.nan
        c[bad] = np.nan
        return f, c

    problem, _ = make_problem(fun, -np.full(3, 2.0), np.full(3, 2.0), warm=[1.0, 1.0, 1.0])
    res = BUILTINS[name]().minimize(problem)
    assert res.feasible and np.isfinite(res.objective)
    assert res.objective < OBJ_TOL[name]


# ------------------------------------------------------------- budget and batch shape


def test_ga_batches_follow_matlab_defaults():
    # MATLAB defaults: population 50 for <= 5 variables, else 200; ceil(5 %) elites,
    # which are carried over without re-evaluation: later batches hold 50 - 3 = 47
    # and 200 - 10 = 190 children. One batch call per generation.
    for n, size, elites in [(3, 50, 3), (6, 200, 10)]:
        a = np.full(n, 0.5)
        problem, rec = make_problem(
            ball_constrained(a, np.zeros(n), 2.0), -np.ones(n), np.ones(n), budget=5000
        )
        res = GeneticAlgorithm().minimize(problem)
        assert rec.sizes[0] == size
        assert set(rec.sizes[1:-1]) == {size - elites}
        assert len(rec.sizes) == res.iterations


def test_ga_stops_on_stall_once_feasible():
    # The unconstrained optimum x* = a is feasible: the GA must stop on stall well
    # before its budget, and before 100 * nvars generations.
    n = 3
    problem, _ = make_problem(
        ball_constrained(np.full(n, 0.2), np.zeros(n), 1.0), -np.ones(n), np.ones(n)
    )
    res = GeneticAlgorithm().minimize(problem)
    assert res.feasible
    assert res.evaluations < problem.max_evaluations / 2
    assert res.iterations < 100 * n


def test_population_evaluated_in_one_batch_cmaes_and_cobyla_starts():
    n = 4
    fun = ball_constrained(np.full(n, 0.5), np.zeros(n), 2.0)
    hints = np.full((2, n), 0.1)
    problem, rec = make_problem(fun, -np.ones(n), np.ones(n), hints=hints)
    CMAES(population_size=20).minimize(problem)
    # warm start + 2 hints first, then whole populations
    assert rec.sizes[0] == 3 and set(rec.sizes[1:]) == {20}

    problem, rec = make_problem(fun, -np.ones(n), np.ones(n), hints=hints)
    Cobyla(random_starts=5).minimize(problem)
    # warm start + 2 hints + 5 seeded starts together, then NLopt's single points
    assert rec.sizes[0] == 8 and set(rec.sizes[1:]) == {1}


@ALL
def test_option_budget_caps_the_problem_budget(name):
    n = 3
    problem, rec = make_problem(
        two_disjoint_balls(np.full(n, -2.0), 0.5, np.full(n, 2.0), 0.5),
        -np.ones(n) * 3,
        np.ones(n) * 3,
        budget=5000,
    )
    res = BUILTINS[name](max_evaluations=700).minimize(problem)
    assert res.evaluations == sum(rec.sizes) <= 700


@ALL
@pytest.mark.parametrize("budget", [1, 3, 7])
def test_tiny_budgets_are_respected(name, budget):
    n = 3
    hints = np.full((4, n), 0.5)  # more starting points than the budget allows
    problem, rec = make_problem(
        two_disjoint_balls(np.full(n, -2.0), 0.5, np.full(n, 2.0), 0.5),
        -np.full(n, 3.0),
        np.full(n, 3.0),
        warm=[0.1, 0.2, 0.3],
        budget=budget,
        hints=hints,
    )
    res = BUILTINS[name]().minimize(problem)
    check_consistent(res, problem, rec)
    assert 1 <= res.evaluations <= budget
    if budget == 1:  # only the warm start fits
        np.testing.assert_array_equal(res.x, [0.1, 0.2, 0.3])


@pytest.mark.parametrize(
    ("name", "options"),
    [
        ("ga", {"population_size": 2}),
        ("ga", {"population_size": 3, "elite_count": 0}),
        ("ga", {"crossover_fraction": 0.0, "local_fraction": 1.0}),
        ("ga", {"crossover_fraction": 1.0, "local_fraction": 0.0, "blend": 0.0}),
        ("ga", {"immigrant_fraction": 1.0, "max_generations": 3}),
        ("cmaes", {"population_size": 4, "max_restarts": 0}),
        ("cmaes", {"sigma0": 2.0, "population_growth": 1.0}),
        ("cobyla", {"random_starts": 0, "stop_when_feasible": False}),
        ("cobyla", {"max_evaluations_per_start": 5, "restart_samples": 1}),
    ],
)
def test_extreme_options_still_give_valid_results(name, options):
    # Easy problem: J = |x - a| with a = (0.3, 0.3, 0.3) feasible (|a| <= 1), so J* = 0;
    # whatever the options, the result is a valid, budget-respecting evaluated point
    # at least as good as the warm start (J = |a| = 0.52).
    n = 3
    a = np.full(n, 0.3)
    problem, rec = make_problem(
        ball_constrained(a, np.zeros(n), 1.0), -np.ones(n), np.ones(n), budget=2000
    )
    res = create_optimizer(name, options).minimize(problem)
    check_consistent(res, problem, rec)
    warm_objective = rec.fun(problem.warm_start[None, :])[0][0]
    assert res.feasible and res.objective <= warm_objective


# ---------------------------------------------------------------- reproducibility


def _run_recorded(name: str, seed: int) -> tuple[OptimizerResult, list[np.ndarray]]:
    rs = np.random.default_rng(5)
    a, b = rs.uniform(-2, 2, 4), rs.uniform(-2, 2, 4)
    problem, rec = make_problem(
        ball_constrained(a, b, 1.0), -np.full(4, 3.0), np.full(4, 3.0), seed=seed, budget=4000
    )
    return BUILTINS[name]().minimize(problem), rec.batches


@ALL
def test_bit_identical_reproducibility(name):
    # The legacy global generator is what must stay untouched, hence NPY002.
    state_before = np.random.get_state()  # noqa: NPY002
    res1, batches1 = _run_recorded(name, seed=42)
    # The global NumPy generator is neither used nor changed by the optimiser ...
    after = np.random.get_state()  # noqa: NPY002
    assert after[0] == state_before[0] and after[2:] == state_before[2:]
    np.testing.assert_array_equal(after[1], state_before[1])
    # ... so unrelated global random calls in between change nothing.
    np.random.seed(12345)  # noqa: NPY002
    np.random.random(1000)  # noqa: NPY002
    res2, batches2 = _run_recorded(name, seed=42)
    np.testing.assert_array_equal(res1.x, res2.x)
    assert res1.objective == res2.objective
    np.testing.assert_array_equal(res1.constraints, res2.constraints)
    assert (res1.evaluations, res1.iterations) == (res2.evaluations, res2.iterations)
    assert len(batches1) == len(batches2)
    assert all(np.array_equal(p, q) for p, q in zip(batches1, batches2, strict=True))
    # A different step seed gives a different search.
    _, batches3 = _run_recorded(name, seed=43)
    assert len(batches3) != len(batches1) or not all(
        np.array_equal(p, q) for p, q in zip(batches1, batches3, strict=False)
    )


# Recorded with the ORIGINAL code at commit c706fec (before optimizers/base.py was
# split into problem / ranking / options / registry), by running exactly the problem
# of _golden_problem below with default options; not computed by the code under
# test. Results: best x, objective, constraints (all compared bit for bit),
# evaluations, iterations, and the SHA-256 of every evaluated batch in order.
GOLDEN = {
    "ga": (
        [0.5216091624516563, -0.021642176589037554, -0.25904105769407515],
        0.7078489207246007,
        [-0.3796731373873131, -3.301413738121539e-05],
        2494,
        53,
        "ce87ef799cd717ef9d99e46ca52ed43ea2dc28decb2054e1468a08b663f18289",
    ),
    "cmaes": (
        [0.49898966850599624, 0.0010072475348570364, -0.24952076478738583],
        0.7071105634502005,
        [-0.39768433042202384, -3.0839591467213268e-06],
        818,
        51,
        "5a366f0cc083fd7bc60085b6faebc6f25ce5d1cd025d0f24e10a041c795ef50d",
    ),
    "cobyla": (
        [0.5000095293803346, -9.530380333355737e-06, -0.2499932964207091],
        0.7071067820538662,
        [-0.3968865420392618, -9.999987504727414e-10],
        85,
        1,
        "01de96ba124a2f1ba0fc227198abeb3e15f474c5cdd93d4b1ef9460eb718666c",
    ),
}


def _golden_problem() -> tuple[StepProblem, Recorder]:
    """Minimise |x - a| subject to |x - c| <= 0.8 and x0 + x1 <= 0.5 (3 variables)."""
    a = np.array([1.0, 0.5, -0.25])
    c = np.array([0.2, -0.1, 0.0])

    def fun(X):
        c1 = np.linalg.norm(X - c, axis=1) - 0.8
        c2 = X[:, 0] + X[:, 1] - 0.5
        return np.linalg.norm(X - a, axis=1), np.stack((c1, c2), axis=1)

    return make_problem(
        fun,
        [-2.0, -2.0, -1.0],
        [2.0, 2.0, 1.0],
        warm=[0.0, 0.0, 0.0],
        seed=2024,
        budget=3000,
        hints=[[0.1, 0.1, 0.1]],
    )


@ALL
def test_same_numbers_as_before_the_split(name):
    x, objective, constraints, evaluations, iterations, digest = GOLDEN[name]
    problem, rec = _golden_problem()
    res = create_optimizer(name).minimize(problem)
    assert res.x.tolist() == x
    assert res.objective == objective
    assert res.constraints.tolist() == constraints
    assert (res.evaluations, res.iterations) == (evaluations, iterations)
    assert hashlib.sha256(b"".join(b.tobytes() for b in rec.batches)).hexdigest() == digest
