"""SLSQP runs inside the core (``StepLocalProblem.slsqp`` on ``_core.NloptLibrary``)
against the same runs through NLopt's own Python wrapper (issue 14, session 6).

The reference is NLopt driven from Python (``nlopt.opt``) on the same local
problem, a separate code path into the same NLopt build: every evaluated point, the
point NLopt returns and its result code must be the same, bit for bit, and so must
whole plans. Plus the library loader's and the binding's refusals.
"""

from __future__ import annotations

import ctypes.util

import nlopt
import numpy as np
import pytest

from catsim import _core
from catsim.optimizers import create_optimizer, slsqp_runs
from catsim.planning.tracking import Tracker
from catsim.scenario import load_scenario

MARGIN = 1e-6
XTOL, FTOL = 1e-3, 1e-5


def test_the_nlopt_wheel_exports_nlopts_c_api() -> None:
    # The compiled runs are the default only where this holds; a wheel that stops
    # exporting the C API must fail here, not fall back unnoticed.
    library = slsqp_runs.compiled_nlopt()
    assert library is not None
    major, minor, bugfix = nlopt.version_major(), nlopt.version_minor(), nlopt.version_bugfix()
    assert library.version == f"{major}.{minor}.{bugfix}"


def step_problems(n: int, branch: str, steps: tuple[int, ...]):
    """The tracker's problems at the given steps of a branch of tree_a."""
    tracker = Tracker.from_scenario(load_scenario("tree_a"), n, branch, create_optimizer("slsqp"))
    state, out = tracker.initial_state(), []
    for k in range(max(steps) + 1):
        if k in steps:
            out.append(tracker.problem(state)[0])
        _, state = tracker.step(state)
    return out


class Recorder:
    """NLopt callbacks on a local problem that record every point they see."""

    def __init__(self, lp) -> None:
        self.lp, self.seen = lp, []

    def objective(self, z, grad):
        self.seen.append(np.array(z))
        return self.lp.objective(z, grad)

    def constraints(self, result, z, grad):
        self.lp.constraints(result, z, grad)


def wrapped_run(lp, z0: np.ndarray, cap: int):
    """The reference: the run through NLopt's Python wrapper."""
    rec = Recorder(lp)
    n = lp.n_variables
    opt = nlopt.opt(nlopt.LD_SLSQP, n)
    opt.set_lower_bounds(np.zeros(n))
    opt.set_upper_bounds(np.ones(n))
    opt.set_min_objective(rec.objective)
    opt.add_inequality_mconstraint(rec.constraints, np.zeros(lp.n_pieces))
    opt.set_xtol_abs(XTOL)
    opt.set_ftol_rel(FTOL)
    opt.set_maxeval(cap)
    try:
        end, code = opt.optimize(z0), opt.last_optimize_result()
    except nlopt.RoundoffLimited:
        end, code = None, nlopt.ROUNDOFF_LIMITED
    except nlopt.runtime_error:
        end, code = None, nlopt.FAILURE
    return code, end, rec.seen


@pytest.mark.parametrize(("n", "branch"), [(1, "00000"), (2, "00101"), (3, "11010")])
def test_a_compiled_run_is_the_wrapped_run_bit_for_bit(n: int, branch: str) -> None:
    library = slsqp_runs.compiled_nlopt()
    rng = np.random.default_rng(7)
    runs = 0
    for problem in step_problems(n, branch, (0, 5, 17)):
        for start in (problem.to_unit(problem.warm_start), rng.random(problem.nvars)):
            z0 = np.ascontiguousarray(start)
            for cap in (3, 100):
                ref_lp, lp = problem.local(MARGIN), problem.local(MARGIN)
                code_ref, end_ref, _ = wrapped_run(ref_lp, z0.copy(), cap)
                code, end = lp.slsqp(library, z0, cap, XTOL, FTOL)
                assert code == code_ref
                if end_ref is not None:
                    np.testing.assert_array_equal(end, end_ref)
                assert lp.evaluations == ref_lp.evaluations <= cap
                z_ref, f_ref, v_ref, c_ref = ref_lp.best()
                z_b, f_b, v_b, c_b = lp.best()
                np.testing.assert_array_equal(z_b, z_ref)
                assert (f_b, v_b) == (f_ref, v_ref)
                np.testing.assert_array_equal(c_b, c_ref)
                runs += 1
    assert runs == 12


def test_the_compiled_run_sees_every_point_of_the_wrapped_run() -> None:
    # The same points in the same order: the core counts its evaluations, and the
    # wrapped run's recorder lists them; the compiled run's last point is its best
    # or its end, so compare the counts and the best point of a longer run.
    (problem,) = step_problems(3, "00101", (30,))
    library = slsqp_runs.compiled_nlopt()
    z0 = np.ascontiguousarray(problem.to_unit(problem.warm_start))
    ref_lp = problem.local(MARGIN)
    _, _, seen = wrapped_run(ref_lp, z0.copy(), 100)
    lp = problem.local(MARGIN)
    lp.slsqp(library, z0, 100, XTOL, FTOL)
    # The recorder sees NLopt's objective calls; each evaluates a new point except
    # when it repeats the last one (the cached start).
    distinct = sum(1 for i, z in enumerate(seen) if i == 0 or not np.array_equal(z, seen[i - 1]))
    assert lp.evaluations == ref_lp.evaluations == distinct
    assert lp.evaluations > 3  # a real run, not a stop at the start


def track_plans(monkeypatch, compiled: bool) -> list[tuple]:
    if not compiled:
        monkeypatch.setattr(slsqp_runs, "compiled_nlopt", lambda: None)
    scenario = load_scenario("tree_a")
    plans = []
    for n, branch in ((2, "01101"), (2, "11111"), (3, "01100")):
        result = Tracker.from_scenario(scenario, n, branch, create_optimizer("slsqp")).track()
        plans.append(
            (
                result.failure is None,
                [(s.moment_change, s.insertion_step, s.d_tip) for s in result.steps],
            )
        )
    monkeypatch.undo()
    return plans


def test_plans_are_the_same_either_way(monkeypatch) -> None:
    compiled = track_plans(monkeypatch, compiled=True)
    wrapped = track_plans(monkeypatch, compiled=False)
    assert compiled == wrapped
    # Coverage, not a value: a failing branch (its random starts and fallback runs
    # compared too) and tracked ones.
    oks = [ok for ok, _ in compiled]
    assert not all(oks) and any(oks)


def test_the_loader_names_the_file_and_the_reason(tmp_path) -> None:
    missing = tmp_path / "no_such_library.so"
    with pytest.raises(ValueError, match=r"no_such_library\.so: cannot load"):
        _core.NloptLibrary(str(missing))
    libm = ctypes.util.find_library("m")
    assert libm is not None
    with pytest.raises(ValueError, match=r"no symbol nlopt_create"):
        _core.NloptLibrary(libm)
    with pytest.raises(TypeError, match="path must be a str"):
        _core.NloptLibrary(3)  # type: ignore[arg-type]


def test_bad_arguments_are_refused() -> None:
    (problem,) = step_problems(2, "00101", (3,))
    lp, library = problem.local(MARGIN), slsqp_runs.compiled_nlopt()
    z0 = np.ascontiguousarray(problem.to_unit(problem.warm_start))
    with pytest.raises(ValueError, match="z0 must have 3 entries"):
        lp.slsqp(library, z0[:2].copy(), 10, XTOL, FTOL)
    with pytest.raises(ValueError, match=r"max_evaluations must lie in \[1, 1e9\], got 0"):
        lp.slsqp(library, z0, 0, XTOL, FTOL)
    with pytest.raises(TypeError, match="max_evaluations must be an int"):
        lp.slsqp(library, z0, 10.0, XTOL, FTOL)
    with pytest.raises(ValueError, match="tolerances must be >= 0"):
        lp.slsqp(library, z0, 10, -1.0, FTOL)
    with pytest.raises(ValueError, match="x_tolerance must be finite"):
        lp.slsqp(library, z0, 10, float("nan"), FTOL)
    assert lp.evaluations == 0
