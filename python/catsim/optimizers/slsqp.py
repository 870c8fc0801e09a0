"""SLSQP (NLopt ``LD_SLSQP``) with exact gradients, warm-started (plugin ``slsqp``).

Why SLSQP: a tracking step is a small (n + 1 or n + 2 variables), smooth almost
everywhere, constrained problem whose good solutions lie near the previous action.
Sequential quadratic programming with a quasi-Newton Hessian converges on such
problems in a few tens of evaluations and treats the constraints as constraints
(active-set QP), where CCSA/MMA's conservative convex approximations need more
outer iterations to reach an active constraint and are tuned for many variables
and few constraints. SLSQP accepts one constraint per body sample directly.

Algorithm (in the unit box ``[0, 1]^nvars``, mapped to the bounds for evaluation)
------------------------------------------------------------------------------
* Starts: the warm start and the hints (the previous action, ...) are evaluated in
  one batch and sorted by Deb's feasible-first rules.
* From the best ``max_local_starts`` of them, in that order: one SLSQP run
  minimising the objective subject to every constraint *piece*
  (:class:`~catsim.optimizers.StepGradient`: ``d_tip - thr`` and, with
  ``body_metric = "max"``, one ``b_j - thr`` per body sample) plus
  ``constraint_margin``, with the derivatives of ``problem.gradient``. Without
  ``problem.gradient`` (a problem not built by catsim's tracker) the derivatives
  are forward differences of ``evaluate`` (``nvars`` more evaluations per point)
  and the pieces are the constraints themselves.
* With ``stop_when_feasible`` (default) no further start is tried once a feasible
  point is known.
* Fallback: when no local run found a feasible point, the registered optimiser
  ``fallback`` (default ``ga``; ``"none"`` for none) runs on the same problem with
  the remaining budget and the best point so far as an extra hint; if it finds a
  feasible point, one more SLSQP run polishes it.
* The result is the best evaluated point by Deb's rules (an
  :class:`~catsim.optimizers.Incumbent` over every run and the fallback), with the
  values ``evaluate`` returned for it.

Every point SLSQP visits is evaluated through ``evaluate`` (counted in the
budget); ``gradient`` calls are not counted (they are reported as
``Slsqp.last_gradient_calls``). NLopt's SLSQP is deterministic, so equal inputs
give bit-identical results; only the fallback draws from ``problem.rng``.
``iterations`` counts local runs plus the fallback's own iterations.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from catsim.optimizers import (
    BatchEvaluation,
    Incumbent,
    OptimizerChoice,
    OptimizerOptions,
    OptimizerResult,
    StepGradient,
    StepProblem,
    check_at_least,
    check_positive,
    resolve_optimizer,
)

__all__ = ["Slsqp", "SlsqpOptions"]

_HUGE = 1e300  # stands in for non-finite values, which SLSQP cannot model
_FD_STEP = 1e-7  # forward-difference step in the unit box (no problem.gradient)


@dataclass(frozen=True)
class SlsqpOptions(OptimizerOptions):
    """Options of the ``slsqp`` optimiser (see the module docstring for their roles).

    Attributes
    ----------
    max_local_starts : int
        SLSQP runs from the warm start and the hints, best first.
    max_evaluations_per_start : int
        Evaluation cap of one SLSQP run.
    x_tolerance : float
        Absolute step tolerance in units of the range.
    function_tolerance : float
        Relative objective tolerance.
    constraint_margin : float
        Margin added to every constraint piece inside SLSQP (scenario length unit),
        so that converged points lie on the feasible side of an active constraint.
    stop_when_feasible : bool
        Skip the remaining starts once a feasible point is known.
    fallback : str
        Registered optimiser run when no local run found a feasible point, or
        ``"none"``.
    max_evaluations : int or None
        Budget cap below the problem's own; None = the problem's budget.
    active_band : float
        With the core's local problem (``StepProblem.local``): SLSQP sees the body
        samples within ``active_band`` body thresholds of the body threshold at the
        start point (b_j > (1 - active_band) thr), and at least the ``active_min``
        largest; samples
        violated at the end of a run are added and the run repeated. ``inf`` = every
        sample.
    active_min : int
        See ``active_band``.
    random_starts : int
        When no run from the warm start and hints found a feasible point: this many
        uniform random points (from ``problem.rng``) are evaluated in one batch and
        SLSQP runs from the best ``random_runs`` of them, before the fallback.
    random_runs : int
        See ``random_starts``.
    fallback_share : float
        The fallback may spend at most this share of the step's budget (0, 1].
    """

    max_local_starts: int = 3
    max_evaluations_per_start: int = 100
    x_tolerance: float = 1e-3
    function_tolerance: float = 1e-5
    constraint_margin: float = 1e-6
    stop_when_feasible: bool = True
    fallback: str = "ga"
    max_evaluations: int | None = None
    active_band: float = 0.5
    active_min: int = 8
    random_starts: int = 32
    random_runs: int = 4
    fallback_share: float = 0.25

    def validate(self) -> None:
        """Check ranges (see :class:`OptimizerOptions`)."""
        check_positive(self, "x_tolerance", "max_evaluations", "max_evaluations_per_start")
        check_at_least(self, 1, "max_local_starts")
        check_at_least(self, 0, "function_tolerance", "constraint_margin", "active_band")
        check_at_least(self, 1, "active_min", "random_runs")
        check_at_least(self, 0, "random_starts")
        if not 0.0 < self.fallback_share <= 1.0:
            raise ValueError(
                f"option 'fallback_share' must lie in (0, 1], got {self.fallback_share!r}"
            )
        if self.fallback == "slsqp":
            raise ValueError("option 'fallback' must name another optimiser, got 'slsqp'")


@functools.cache
def _resolved(name: str) -> OptimizerChoice:
    """The fallback by name, resolved once per process: scanning the entry points costs
    about 20 ms, and a selection builds one optimiser per tracker."""
    return resolve_optimizer(name)


class Slsqp:
    """NLopt SLSQP with exact gradients from the warm start and hints; a global fallback.

    Parameters
    ----------
    **options
        See :class:`SlsqpOptions`; values may be strings (``"4"``).
    """

    name = "slsqp"

    def __init__(self, **options: Any) -> None:
        self.options = SlsqpOptions.from_mapping(options, context="optimizer 'slsqp'")
        if self.options.fallback != "none":
            self._fallback = _resolved(self.options.fallback)
        else:
            self._fallback = None
        self.last_gradient_calls = 0
        self.last_used_fallback = False

    def __repr__(self) -> str:
        return f"Slsqp({self.options})"

    def minimize(self, problem: StepProblem) -> OptimizerResult:
        """Run SLSQP from the warm start and hints, then the fallback (module docstring)."""
        opt = self.options
        best = Incumbent(problem, opt.max_evaluations)
        starts = np.vstack((problem.warm_start[None, :], problem.hints))[: best.remaining]
        f, _, v = best.evaluate(starts)
        order = np.lexsort((f, v))
        local: _LocalSolver | _CoreLocalSolver
        if problem.local is not None:
            local = _CoreLocalSolver(problem, best, opt)
        else:
            local = _LocalSolver(problem, best, opt)
        runs = 0
        for k in order[: opt.max_local_starts]:
            if best.remaining <= 0 or (runs and opt.stop_when_feasible and best.feasible):
                break
            local.run(problem.to_unit(starts[k]))
            runs += 1
        if not best.feasible and opt.random_starts > 0 and best.remaining > 0:
            k = min(opt.random_starts, best.remaining)
            Z = problem.rng.random((k, problem.nvars))
            f, _, v = best.evaluate(problem.from_unit(Z))
            for i in np.lexsort((f, v))[: opt.random_runs]:
                if best.remaining <= 0 or best.feasible:
                    break
                local.run(Z[i])
                runs += 1
        self.last_used_fallback = False
        if not best.feasible and best.remaining > 0 and self._fallback is not None:
            self.last_used_fallback = True
            runs += self._run_fallback(problem, best)
            if best.feasible and best.remaining > 0 and best.x is not None:
                local.run(problem.to_unit(best.x))
                runs += 1
        self.last_gradient_calls = local.gradient_calls
        return best.result(iterations=runs)

    def _run_fallback(self, problem: StepProblem, best: Incumbent) -> int:
        """The fallback optimiser on the same problem, its evaluations through ``best``."""
        assert self._fallback is not None and best.x is not None

        def counted(X: np.ndarray) -> BatchEvaluation:
            obj, cons, _ = best.evaluate(X)
            return BatchEvaluation(objective=obj, constraints=cons)

        sub = StepProblem(
            lower=problem.lower,
            upper=problem.upper,
            warm_start=problem.warm_start,
            evaluate=counted,
            rng=problem.rng,
            max_evaluations=max(
                1, min(best.remaining, math.ceil(self.options.fallback_share * best.budget))
            ),
            hints=np.vstack((problem.hints, best.x[None, :])),
            constraint_names=problem.constraint_names,
            gradient=problem.gradient,
        )
        return self._fallback.create().minimize(sub).iterations


class _LocalSolver:
    """SLSQP runs sharing one incumbent; caches the values of the last point."""

    def __init__(self, problem: StepProblem, best: Incumbent, opt: SlsqpOptions) -> None:
        self.problem, self.best, self.opt = problem, best, opt
        self.gradient_calls = 0
        self.failures = 0  # SLSQP runs NLopt ended with its generic failure
        self._key = b""
        self._f = 0.0
        self._g = np.zeros(problem.nvars)
        self._c = np.zeros(0)
        self._jc = np.zeros((0, problem.nvars))
        self._pieces: int | None = None

    def _at(self, z: np.ndarray) -> None:
        """Values and unit-box derivatives at z (cached)."""
        key = z.tobytes()
        if key == self._key:
            return
        import nlopt

        p, best = self.problem, self.best
        n = p.nvars
        if best.remaining <= 0 or not np.isfinite(z).all():
            raise nlopt.ForcedStop  # budget spent, or SLSQP broke down (NaN step)
        x = p.from_unit(z)
        obj, cons, _ = best.evaluate(x[None, :])
        if p.gradient is not None:
            g: StepGradient = p.gradient(x)
            self.gradient_calls += 1
            grad_x, pieces, jac_x = g.objective_grad, g.pieces, g.piece_jac
            f0 = float(obj[0])
        else:
            # Forward differences of evaluate in the unit box, one batch.
            k = min(n, best.remaining)
            if k < n:
                raise nlopt.ForcedStop
            h = np.where(z + _FD_STEP <= 1.0, _FD_STEP, -_FD_STEP)  # step down at the top
            f1, c1, _ = best.evaluate(p.from_unit(z[None, :] + np.diag(h)))
            f0 = float(obj[0])
            hd = h * p.span
            with np.errstate(invalid="ignore", over="ignore"):  # inf - inf: zeroed below
                grad_x = (f1 - f0) / hd
                jac_x = ((c1 - cons[0][None, :]) / hd[:, None]).T
            pieces = cons[0]
        if self._pieces is None:
            self._pieces = int(np.asarray(pieces).size)
        span = p.span
        self._f = f0 if np.isfinite(f0) and f0 < _HUGE else _HUGE
        g = np.asarray(grad_x) * span
        c = np.asarray(pieces, dtype=np.float64) + self.opt.constraint_margin
        jc = np.asarray(jac_x) * span[None, :]
        # SLSQP needs finite numbers: non-finite values become huge, derivatives 0.
        self._g = g if np.isfinite(g).all() else np.nan_to_num(g, nan=0.0, posinf=0.0, neginf=0.0)
        self._c = c if np.isfinite(c).all() else np.nan_to_num(c, nan=_HUGE, posinf=_HUGE)
        self._jc = (
            jc if np.isfinite(jc).all() else np.nan_to_num(jc, nan=0.0, posinf=0.0, neginf=0.0)
        )
        self._key = key

    def run(self, z0: np.ndarray) -> None:
        """One SLSQP run from z0 (unit box)."""
        import nlopt  # deferred so that listing plugins stays cheap

        n = self.problem.nvars
        z0 = np.clip(np.asarray(z0, dtype=np.float64), 0.0, 1.0)
        try:
            self._at(z0)
        except nlopt.ForcedStop:
            return
        assert self._pieces is not None

        def objective(z: np.ndarray, grad: np.ndarray) -> float:
            self._at(z)
            if grad.size:
                grad[:] = self._g
            return self._f

        def constraints(result: np.ndarray, z: np.ndarray, grad: np.ndarray) -> None:
            self._at(z)
            result[:] = self._c
            if grad.size:
                grad[:] = self._jc

        solver = nlopt.opt(nlopt.LD_SLSQP, n)
        solver.set_lower_bounds(np.zeros(n))
        solver.set_upper_bounds(np.ones(n))
        solver.set_min_objective(objective)
        solver.add_inequality_mconstraint(constraints, np.zeros(self._pieces))
        solver.set_xtol_abs(self.opt.x_tolerance)
        solver.set_ftol_rel(self.opt.function_tolerance)
        solver.set_maxeval(max(1, min(self.best.remaining, self.opt.max_evaluations_per_start)))
        try:
            solver.optimize(z0)
        except (nlopt.RoundoffLimited, nlopt.ForcedStop):
            pass  # the incumbent already holds the best evaluated point
        except nlopt.runtime_error:
            # NLopt's generic failure (e.g. SLSQP's "more than 3*n iterations in
            # LSQ subproblem" or a singular QP): the incumbent holds the best point.
            self.failures += 1


_ACTIVE_ROUNDS = 3  # SLSQP runs per start while inactive samples end up violated


class _CoreLocalSolver:
    """SLSQP runs on the core's local problem (``StepProblem.local``): NLopt calls the
    compiled callbacks directly, one core call per point, no Python in between."""

    def __init__(self, problem: StepProblem, best: Incumbent, opt: SlsqpOptions) -> None:
        assert problem.local is not None
        self.problem, self.best, self.opt = problem, best, opt
        self.lp = problem.local(opt.constraint_margin)
        self.gradient_calls = 0
        self.failures = 0
        self._recorded = 0  # the local problem's evaluations already counted in best

    def _sync(self) -> None:
        """Hand the local problem's new evaluations and best point to the incumbent."""
        lp, best = self.lp, self.best
        new = lp.evaluations - self._recorded
        if new <= 0:
            return
        self._recorded = lp.evaluations
        self.gradient_calls += new
        found = lp.best()
        assert found is not None
        z, f, _, cons = found
        best.record(self.problem.from_unit(z), f, cons, new)

    def _choose_active(self) -> None:
        """The body samples SLSQP sees, from the values at the last point."""
        opt = self.opt
        if opt.active_band >= 1.0:
            return  # b_j - thr >= -thr: every sample
        body = self.lp.last_body  # b_j - thr
        near = np.flatnonzero(body > -opt.active_band * self.lp.body_limit)
        top = np.argsort(body)[-opt.active_min :]
        self.lp.set_active(sorted(set(near.tolist()) | set(top.tolist())))

    def run(self, z0: np.ndarray) -> None:
        """One SLSQP run from z0 (unit box), repeated with the samples it violated."""
        import nlopt  # deferred so that listing plugins stays cheap

        lp, best, opt = self.lp, self.best, self.opt
        n = self.problem.nvars
        z = np.clip(np.asarray(z0, dtype=np.float64), 0.0, 1.0)
        cap = min(best.remaining, opt.max_evaluations_per_start)
        used = lp.evaluations
        if cap <= 0 or not lp.at(z):
            return
        self._choose_active()
        for _ in range(_ACTIVE_ROUNDS):
            left = cap - (lp.evaluations - used)
            if left <= 0:
                break
            solver = nlopt.opt(nlopt.LD_SLSQP, n)
            solver.set_lower_bounds(np.zeros(n))
            solver.set_upper_bounds(np.ones(n))
            solver.set_min_objective(lp.objective)
            solver.add_inequality_mconstraint(lp.constraints, np.zeros(lp.n_pieces))
            solver.set_xtol_abs(opt.x_tolerance)
            solver.set_ftol_rel(opt.function_tolerance)
            # The start is cached in lp: NLopt's first call costs nothing.
            solver.set_maxeval(max(1, left + (lp.evaluations > used)))
            end = z
            try:
                end = solver.optimize(z)
            except (nlopt.RoundoffLimited, nlopt.ForcedStop):
                pass
            except nlopt.runtime_error:
                self.failures += 1  # NLopt's generic failure; the best point is kept
            self._sync()
            if opt.active_band >= 1.0 or best.feasible:
                break
            # Samples SLSQP did not see that are violated where it ended: add them.
            if not lp.at(np.clip(np.asarray(end, dtype=np.float64), 0.0, 1.0)):
                break
            self._sync()
            body = lp.last_body
            hidden = np.setdiff1d(np.flatnonzero(body + opt.constraint_margin > 0.0), lp.active)
            if hidden.size == 0:
                break
            lp.set_active(sorted(set(lp.active) | set(hidden.tolist())))
            z = np.clip(np.asarray(end, dtype=np.float64), 0.0, 1.0)
