"""The SLSQP runs of the ``slsqp`` plugin (:mod:`catsim.optimizers.slsqp`): one on the
core's local problem (``StepProblem.local``, compiled callbacks), one on
``problem.gradient`` or forward differences of ``evaluate``. Both share the
plugin's incumbent and report the points they evaluated through it.
"""

from __future__ import annotations

import functools
import logging
from typing import TYPE_CHECKING, Any

import numpy as np

from catsim.optimizers import Incumbent, StepGradient, StepProblem

if TYPE_CHECKING:
    from catsim.optimizers.slsqp import SlsqpOptions

__all__ = ["CoreLocalSolver", "LocalSolver"]

_log = logging.getLogger(__name__)
_HUGE = 1e300  # stands in for non-finite values, which SLSQP cannot model
_FD_STEP = 1e-7  # forward-difference step in the unit box (no problem.gradient)


class LocalSolver:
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

    def run(self, z0: np.ndarray, cap: int | None = None) -> None:
        """One SLSQP run from z0 (unit box), at most ``cap`` evaluations (default the
        options' ``max_evaluations_per_start``)."""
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
        per_start = self.opt.max_evaluations_per_start if cap is None else cap
        solver.set_maxeval(max(1, min(self.best.remaining, per_start)))
        try:
            solver.optimize(z0)
        except (nlopt.RoundoffLimited, nlopt.ForcedStop):
            pass  # the incumbent already holds the best evaluated point
        except nlopt.runtime_error:
            # NLopt's generic failure (e.g. SLSQP's "more than 3*n iterations in
            # LSQ subproblem" or a singular QP): the incumbent holds the best point.
            self.failures += 1


_ACTIVE_ROUNDS = 3  # SLSQP runs per start while inactive samples end up violated
_NLOPT_FAILURE = -1  # NLopt's generic failure code (nlopt.h)


@functools.cache
def compiled_nlopt() -> Any:
    """NLopt's C library for SLSQP runs inside the core (``catsim._core.NloptLibrary``),
    or None: then the runs go through NLopt's Python wrapper, with the same points.

    The ``nlopt`` wheel exports NLopt's C API from its extension module, so the core
    loads that very build (cpp/include/catsim/nlopt_slsqp.hpp says why); a run then
    costs no Python per point (7-13 % less tracking CPU, benchmarks/bench_slsqp_loop.py).
    """
    try:
        from nlopt import _nlopt

        from catsim import _core

        return _core.NloptLibrary(_nlopt.__file__)
    except (ImportError, AttributeError, ValueError) as exc:
        _log.debug("SLSQP runs through NLopt's Python wrapper: %s", exc)
        return None


class CoreLocalSolver:
    """SLSQP runs on the core's local problem (``StepProblem.local``): one core call
    per point, and the whole run in the core when :func:`compiled_nlopt` has NLopt's
    C library (else NLopt's Python wrapper calls the compiled callbacks)."""

    def __init__(self, problem: StepProblem, best: Incumbent, opt: SlsqpOptions) -> None:
        assert problem.local is not None
        self.problem, self.best, self.opt = problem, best, opt
        self.lp = problem.local(opt.constraint_margin)
        self.gradient_calls = 0
        self.failures = 0
        self._recorded = 0  # the local problem's evaluations already counted in best
        self._solver: Any = None  # the NLopt object, built on the first run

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
        mask = body > -opt.active_band * self.lp.body_limit
        mask[np.argsort(body)[-opt.active_min :]] = True
        self.lp.set_active(np.flatnonzero(mask).tolist())  # sorted, unique

    def run(self, z0: np.ndarray, cap: int | None = None) -> None:
        """One SLSQP run from z0 (unit box), repeated with the samples it violated; at
        most ``cap`` evaluations in all (default ``max_evaluations_per_start``)."""
        lp, best, opt = self.lp, self.best, self.opt
        z = np.clip(np.asarray(z0, dtype=np.float64), 0.0, 1.0)
        cap = min(best.remaining, opt.max_evaluations_per_start if cap is None else cap)
        used = lp.evaluations
        if cap <= 0 or not lp.at(z):
            return
        self._choose_active()
        compiled = compiled_nlopt()
        for _ in range(_ACTIVE_ROUNDS):
            left = cap - (lp.evaluations - used)
            if left <= 0:
                break
            # The start is cached in lp: NLopt's first call costs nothing.
            maxeval = max(1, left + (lp.evaluations > used))
            if compiled is not None:
                end = self._run_compiled(compiled, z, maxeval)
            else:
                end = self._run_wrapped(z, maxeval)
            self._sync()
            if opt.active_band >= 1.0 or best.feasible:
                break
            # Samples SLSQP did not see that are violated where it ended: add them.
            if not lp.at(np.clip(np.asarray(end, dtype=np.float64), 0.0, 1.0)):
                break
            self._sync()
            violated = lp.last_body + opt.constraint_margin > 0.0
            active = lp.active
            if not np.delete(violated, active).any():
                break
            violated[active] = True
            lp.set_active(np.flatnonzero(violated).tolist())
            z = np.clip(np.asarray(end, dtype=np.float64), 0.0, 1.0)

    def _run_compiled(self, library: Any, z: np.ndarray, maxeval: int) -> np.ndarray:
        """One SLSQP run in the core (``StepLocalProblem.slsqp``); where it ended."""
        code, end = self.lp.slsqp(
            library, z, maxeval, self.opt.x_tolerance, self.opt.function_tolerance
        )
        if code < 0:
            # As NLopt's wrapper raises for a negative code (the point stays z):
            # the generic failure (-1) counts; round-off (-4) does not.
            self.failures += code == _NLOPT_FAILURE
            return z
        return end

    def _run_wrapped(self, z: np.ndarray, maxeval: int) -> np.ndarray:
        """One SLSQP run through NLopt's Python wrapper; where it ended."""
        import nlopt  # deferred so that listing plugins stays cheap

        lp, opt = self.lp, self.opt
        solver = self._solver
        if solver is None:
            # One NLopt object for every run of the step: each optimize() starts afresh.
            n = self.problem.nvars
            solver = self._solver = nlopt.opt(nlopt.LD_SLSQP, n)
            solver.set_lower_bounds(np.zeros(n))
            solver.set_upper_bounds(np.ones(n))
            solver.set_min_objective(lp.objective)
            solver.set_xtol_abs(opt.x_tolerance)
            solver.set_ftol_rel(opt.function_tolerance)
        solver.remove_inequality_constraints()
        solver.add_inequality_mconstraint(lp.constraints, np.zeros(lp.n_pieces))
        solver.set_maxeval(maxeval)
        end = z
        try:
            end = solver.optimize(z)
        except (nlopt.RoundoffLimited, nlopt.ForcedStop):
            pass
        except nlopt.runtime_error:
            self.failures += 1  # NLopt's generic failure; the best point is kept
        return end
