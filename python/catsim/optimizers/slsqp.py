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
  ``constraint_margin``.

  - With ``problem.local`` (catsim's tracker, no lumen clearance) the whole run is
    one core call (``StepLocalProblem.slsqp``: NLopt's C API, loaded from the
    ``nlopt`` wheel, on the core's values and unit-box derivatives, no Python per
    point; where that library cannot be loaded, NLopt's Python wrapper calls the
    same compiled callbacks, with the same points).
    SLSQP then sees only the *active* body samples: those within
    ``active_band`` thresholds of the threshold at the start, and the
    ``active_min`` largest. The others are at least half a threshold inside the
    limit and a step moves the body by about d_TN, so they rarely matter; every
    point is still judged on *all* samples (the core keeps the best by Deb's
    rules on the full constraints), and samples violated where a run ended are
    added and the run repeated (up to 3 times). Chosen over an aggregated smooth
    max (KS / p-norm): that is conservative by up to ln(S)/rho or ill-conditioned
    for large rho, while the active set keeps the exact feasible set.
  - Otherwise the derivatives come from ``problem.gradient`` or, without it (a
    problem not built by catsim's tracker), forward differences of ``evaluate``
    (``nvars`` more evaluations per point), and the pieces are the constraints.
* With ``stop_when_feasible`` (default) no further start is tried once a feasible
  point is known.
* Multi-start: when no run from the warm start and hints is feasible,
  ``random_starts`` uniform points (from ``problem.rng``) are evaluated in one
  batch and SLSQP runs from the best ``random_runs`` of them. On tree_a_3d this
  tracks more branches than a GA fallback with the whole budget, at a fraction
  of its evaluations.
* Fallback: when still nothing is feasible, the registered optimiser ``fallback``
  (default ``ga``; ``"none"`` for none) runs on the same problem with at most
  ``fallback_share`` of the budget (the multi-start stops where only that share is
  left) and the best point so far as an extra hint; if
  it finds a feasible point, one more SLSQP run polishes it.
* The result is the best evaluated point by Deb's rules (an
  :class:`~catsim.optimizers.Incumbent` over every run and the fallback), with the
  values its evaluation returned.

Every point SLSQP visits is an evaluation counted in the budget: through
``evaluate`` or, with ``problem.local``, by the core (handed to the incumbent with
``Incumbent.record``; its values equal ``evaluate``'s to rounding, and the tracker
re-measures the returned action anyway). ``Slsqp.last_gradient_calls`` counts the
points with derivatives. NLopt's SLSQP is deterministic and the random starts and
the fallback draw from ``problem.rng``, so equal inputs give bit-identical results.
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
    StepProblem,
    check_at_least,
    check_positive,
    resolve_optimizer,
)
from catsim.optimizers.slsqp_runs import CoreLocalSolver, LocalSolver

__all__ = ["Slsqp", "SlsqpOptions"]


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
    random_evaluations_per_start : int or None
        Evaluation cap of one SLSQP run from a random start (None: as
        ``max_evaluations_per_start``). A run that rescues a step converges in a
        few tens of points; the runs of a step that fails run to the cap.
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
    random_starts: int = 256
    random_runs: int = 16
    random_evaluations_per_start: int | None = None
    fallback_share: float = 0.25

    def validate(self) -> None:
        """Check ranges (see :class:`OptimizerOptions`)."""
        check_positive(
            self,
            "x_tolerance",
            "max_evaluations",
            "max_evaluations_per_start",
            "random_evaluations_per_start",
        )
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
        local: LocalSolver | CoreLocalSolver
        if problem.local is not None:
            local = CoreLocalSolver(problem, best, opt)
        else:
            local = LocalSolver(problem, best, opt)
        runs = 0
        for k in order[: opt.max_local_starts]:
            if best.remaining <= 0 or (runs and opt.stop_when_feasible and best.feasible):
                break
            local.run(problem.to_unit(starts[k]))
            runs += 1
        # The multi-start leaves the fallback its share of the budget.
        reserve = 0 if self._fallback is None else math.ceil(opt.fallback_share * best.budget)
        if not best.feasible and opt.random_starts > 0 and best.remaining > reserve:
            k = min(opt.random_starts, best.remaining - reserve)
            Z = problem.rng.random((k, problem.nvars))
            f, _, v = best.evaluate(problem.from_unit(Z))
            for i in np.lexsort((f, v))[: opt.random_runs]:
                if best.remaining <= reserve or best.feasible:
                    break
                local.run(Z[i], opt.random_evaluations_per_start)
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
            useful_step=problem.useful_step,
            release=problem.release,
        )
        return self._fallback.create().minimize(sub).iterations
