"""COBYLA (NLopt ``LN_COBYLA``) with a deterministic multistart (plugin ``cobyla``).

COBYLA is a derivative-free trust-region method with linear models of the objective
and of every constraint; it treats ``d_tip`` and ``d_body`` as true inequality
constraints rather than through a ranking or a penalty.

Algorithm (in the unit box ``[0, 1]^nvars``, mapped to the bounds for evaluation)
------------------------------------------------------------------------------
* Starts: the warm start, the hints and ``random_starts`` random points drawn from
  ``problem.rng`` (three in four in the useful region, between holding and
  releasing the moments widened by ``region_steps`` useful steps, the rest in the
  whole box: ``StepProblem.random_unit_points``) are evaluated
  together in one batch, then sorted by Deb's feasible-first rules (a stable
  sort, so the warm start goes first among equals).
* From each start in that order, one COBYLA run with the bounds as box constraints,
  the constraints as ``c_j(u) + constraint_margin <= 0`` (the margin keeps COBYLA's
  converged points on the feasible side of an active constraint), initial trust
  radius ``initial_step`` of the range but at most ``useful_steps`` useful
  steps per variable (``StepProblem.useful_step``; issue 14 item 3: a box widened
  by a huge raw bound does not make the first simplex coarser), and stopping
  tolerances ``x_tolerance`` (absolute, unit box) and ``function_tolerance``
  (relative). NLopt evaluates one point at a time;
  the objective and the constraints of a point share one evaluation (the last
  point is cached).
* The result is the best evaluated point by Deb's rules over all runs, not NLopt's
  return value, so it is feasible whenever any evaluated point was.
* Stopping: with ``stop_when_feasible`` (default) no further start is tried once a
  run has produced a feasible point; otherwise every start is run. If no start has
  produced a feasible point, the search restarts until one does or the budget is
  spent (``restart_while_infeasible``): each restart evaluates ``restart_samples``
  random points drawn the same way in one batch and runs COBYLA from the
  best of them.
* Escalating radius (with ``restart_while_infeasible``): COBYLA's trust radius only
  shrinks, so a run never moves much farther than its first radius, and some steps
  need a bend of 4-11 useful steps (tree_b, n = 4). While nothing is feasible, the
  runs at the useful radius above (the starts and the first restarts) get the
  first ``escalate_after`` of the budget: a run still infeasible when that share
  is spent is stopped (one run that never converged used to spend it all), a run
  that has found a feasible point goes on. A step that finds a feasible point
  within that share is solved exactly as without escalation. Later restarts grow
  the first radius of every variable geometrically, ``escalate_factor`` per
  restart (4, 8, 16, ... useful steps of a moment for the defaults), each capped
  at the whole box, and start over once every variable's radius is the box.
* Budget: the smaller of the problem's and ``max_evaluations``;
  ``max_evaluations_per_start`` caps each run.
* Non-finite objective or constraint values are passed to COBYLA as 1e300 (its
  linear models need finite numbers); the incumbent ranks them last.

NLopt's COBYLA is deterministic given the start points, so equal inputs (and an
equally seeded ``problem.rng``) give bit-identical results.

``iterations`` in the result counts local COBYLA runs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from catsim.optimizers import (
    Incumbent,
    OptimizerOptions,
    OptimizerResult,
    StepProblem,
    check_at_least,
    check_positive,
)

__all__ = ["Cobyla", "CobylaOptions"]

_HUGE = 1e300  # stands in for non-finite values, which COBYLA cannot model


@dataclass(frozen=True)
class CobylaOptions(OptimizerOptions):
    """Options of the ``cobyla`` optimiser (see the module docstring for their roles).

    Attributes
    ----------
    random_starts : int
        Uniform random start points in addition to the warm start and the hints.
    initial_step : float
        Initial trust-region radius in units of the range.
    useful_steps : float
        Cap of the initial radius in useful steps of each variable
        (``StepProblem.useful_step``): the first simplex moves the tip by about
        this many d_TN, where its linear models still describe the step.
    region_steps : float
        The useful region that holds three in four random starts (holding to
        releasing the moments) is widened by this many useful steps either way
        (feasible steps on tree_a release a moment and overshoot by up to ~2).
    x_tolerance : float
        Absolute step tolerance in units of the range.
    function_tolerance : float
        Relative objective tolerance.
    max_evaluations : int or None
        Budget cap below the problem's own; None = the problem's budget.
    max_evaluations_per_start : int or None
        Evaluation cap of one local run; None = the remaining budget.
    stop_when_feasible : bool
        Skip the remaining starts once a feasible point is known.
    constraint_margin : float
        Safety margin added to every constraint inside COBYLA (>= 0).
    restart_while_infeasible : bool
        After the planned starts, keep restarting until something feasible is found
        or the budget is spent.
    restart_samples : int
        Uniform points screened (in one batch) to pick each restart's start point.
    escalate_after : float
        Share of the budget (in [0, 1]) after which a restart that begins with
        nothing feasible grows its first radius; 1 = never escalate.
    escalate_factor : float
        Growth (> 1) of the first radius from one escalated restart to the next,
        starting at the useful radius x ``escalate_factor``.
    """

    random_starts: int = 8
    initial_step: float = 0.2
    useful_steps: float = 2.0
    region_steps: float = 4.0
    x_tolerance: float = 1e-5
    function_tolerance: float = 1e-8
    max_evaluations: int | None = None
    max_evaluations_per_start: int | None = None
    stop_when_feasible: bool = True
    constraint_margin: float = 1e-9
    restart_while_infeasible: bool = True
    restart_samples: int = 200
    escalate_after: float = 0.5
    escalate_factor: float = 2.0

    def validate(self) -> None:
        """Check ranges (see :class:`OptimizerOptions`)."""
        check_positive(
            self,
            "initial_step",
            "useful_steps",
            "region_steps",
            "x_tolerance",
            "max_evaluations",
            "max_evaluations_per_start",
        )
        check_at_least(self, 1, "restart_samples")
        check_at_least(self, 0, "random_starts")
        if self.initial_step > 1:
            raise ValueError(f"option 'initial_step' must be <= 1, got {self.initial_step}")
        check_at_least(self, 0, "function_tolerance", "constraint_margin", "escalate_after")
        if self.escalate_after > 1:
            raise ValueError(f"option 'escalate_after' must be <= 1, got {self.escalate_after}")
        if not self.escalate_factor > 1:
            raise ValueError(f"option 'escalate_factor' must be > 1, got {self.escalate_factor}")


class Cobyla:
    """NLopt COBYLA, constraints as inequalities, multistart from warm start and seeded points.

    Parameters
    ----------
    **options
        See :class:`CobylaOptions`; values may be strings (``"4"``).
    """

    name = "cobyla"

    def __init__(self, **options: Any) -> None:
        self.options = CobylaOptions.from_mapping(options, context="optimizer 'cobyla'")

    def __repr__(self) -> str:
        return f"Cobyla({self.options})"

    def minimize(self, problem: StepProblem) -> OptimizerResult:
        """Run the COBYLA multistart on ``problem`` (see the module docstring)."""
        import nlopt  # deferred so that listing plugins stays cheap

        opt = self.options
        n = problem.nvars
        best = Incumbent(problem, opt.max_evaluations)
        seeded = problem.from_unit(problem.random_unit_points(opt.random_starts, opt.region_steps))
        starts = np.vstack((problem.warm_start[None, :], problem.hints, seeded))
        starts = starts[: best.remaining]
        f, _, v = best.evaluate(starts)
        order = np.lexsort((f, v))

        lower, span, upper = problem.lower, problem.span, problem.upper
        # The first simplex: initial_step of the range, at most useful_steps
        # useful steps per variable (the scaled box is 64 useful steps wide).
        first_step = problem.initial_steps(opt.initial_step, opt.useful_steps)
        margin = opt.constraint_margin
        # Cache of the last evaluated point: NLopt asks for the objective and then
        # the constraints of the same point.
        last_c = np.zeros(len(problem.constraint_names))
        last_key = [b""]
        # The useful-radius runs (the starts and the first restarts) get the first
        # escalate_after of the budget while nothing is feasible: a COBYLA run that
        # never converges would otherwise spend the whole budget (tree_b, n = 4,
        # branch 00000110, step 62: one run, 25,000 evaluations). A run that has
        # found a feasible point goes on as before.
        escalate_at = opt.escalate_after * best.budget if opt.restart_while_infeasible else None
        stop_at = [escalate_at]  # None once the escalated restarts have begun

        def useful_share_spent() -> bool:
            """The useful-radius runs have had their share and found nothing feasible."""
            return stop_at[0] is not None and best.evaluations >= stop_at[0] and not best.feasible

        def evaluate(z: np.ndarray) -> float:
            if best.remaining <= 0:
                raise nlopt.ForcedStop  # NLopt's counter and ours disagree: stop cleanly
            if useful_share_spent():
                raise nlopt.ForcedStop  # the useful-radius share is spent: escalate
            x = lower + z * span
            np.clip(x, lower, upper, out=x)
            obj, cons, _ = best.evaluate(x.reshape(1, n))
            last_key[0] = z.tobytes()
            c = cons[0]
            if not np.isfinite(c).all():
                c = np.nan_to_num(c, nan=_HUGE, posinf=_HUGE)  # keep COBYLA's models finite
            last_c[:] = c
            f0 = float(obj[0])
            return f0 if f0 < _HUGE else _HUGE

        def objective(z: np.ndarray, grad: np.ndarray) -> float:
            return evaluate(z)

        def constraints(result: np.ndarray, z: np.ndarray, grad: np.ndarray) -> None:
            if z.tobytes() != last_key[0]:
                evaluate(z)
            result[:] = last_c + margin

        def local_run(z0: np.ndarray, step: np.ndarray) -> None:
            local = nlopt.opt(nlopt.LN_COBYLA, n)
            local.set_lower_bounds(np.zeros(n))
            local.set_upper_bounds(np.ones(n))
            local.set_min_objective(objective)
            local.add_inequality_mconstraint(constraints, np.zeros(last_c.size))
            local.set_xtol_abs(opt.x_tolerance)
            local.set_ftol_rel(opt.function_tolerance)
            local.set_initial_step(step)
            cap = best.remaining
            if opt.max_evaluations_per_start is not None:
                cap = min(cap, opt.max_evaluations_per_start)
            local.set_maxeval(cap)
            try:
                local.optimize(np.clip(z0, 0.0, 1.0))
            except (nlopt.RoundoffLimited, nlopt.ForcedStop):
                pass  # the incumbent already holds the best evaluated point

        runs = 0
        for k in order:
            if best.remaining <= 0 or (runs and opt.stop_when_feasible and best.feasible):
                break
            if useful_share_spent():
                break  # on to the escalated restarts
            local_run(problem.to_unit(starts[k]), first_step)
            runs += 1
        # Nothing feasible yet: keep restarting until the budget is spent. Each restart
        # screens a batch of seeded random points (cheap: one batch call) and starts
        # from the best of them, which finds small feasible regions far more often
        # than a single random start. Past escalate_after of the budget the first
        # radius grows (see the module docstring): the runs at the useful radius
        # found nothing, and a far feasible region is out of their reach.
        growth = 1.0
        while opt.restart_while_infeasible and not best.feasible and best.remaining > 0:
            step = first_step
            if escalate_at is not None and best.evaluations >= escalate_at:
                stop_at[0] = None
                growth *= opt.escalate_factor
                step = np.minimum(first_step * growth, 1.0)
                if np.all(step >= 1.0):
                    growth = 1.0  # the whole box reached: start over
            k = min(opt.restart_samples, best.remaining)
            z = problem.random_unit_points(k, opt.region_steps)
            f, _, v = best.evaluate(problem.from_unit(z))
            if best.feasible or best.remaining <= 0:
                break
            local_run(z[np.lexsort((f, v))[0]], step)
            runs += 1
        return best.result(iterations=runs)
