"""CMA-ES with feasible-first ranking and IPOP restarts (plugin ``cmaes``).

Built on the ``cma`` package (:class:`cma.CMAEvolutionStrategy`, ask/tell); every
population is evaluated in one batch call.

Algorithm (in the unit box ``[0, 1]^nvars``, mapped to the bounds for evaluation)
------------------------------------------------------------------------------
* The warm start and the hints are evaluated first, in one batch; the best of them
  (by Deb's rules) is the first mean, with step size ``sigma0`` (in units of the
  range) but at most ``useful_steps`` useful steps per variable
  (``StepProblem.useful_step``; issue 14 item 3): a box widened by a huge raw
  bound does not make the first samples coarser (per-variable steps through
  ``cma``'s ``CMA_stds``). IPOP restarts use the same steps.
* Bounds: CMA-ES samples without bounds and each sample is mirrored into the box
  (:func:`~catsim.optimizers.reflect_into_unit_box`) before evaluation. This
  is vectorised and much cheaper than ``cma``'s per-solution boundary handlers.
* Constraints: ``tell`` receives the rank of each sample under Deb's feasible-first
  rules (feasible before infeasible, infeasible by total violation, feasible by
  objective). CMA-ES only uses ranks, so this is exactly feasible-first selection.
* Stopping: once a feasible point is known, the run stops when the best feasible
  objective has improved by at most ``function_tolerance * max(1, |f|)`` over
  ``stall_iterations`` iterations in which at least a quarter of the samples were
  feasible (or over three times as many iterations of any kind: right after the
  first feasible find the best value can stand still while the population is
  still being pulled into the feasible region), or when CMA-ES itself has
  converged (``tolx`` = ``x_tolerance``, checked every iteration; ``cma``'s other
  criteria every 8 iterations), or when the budget (the smaller of the problem's
  and ``max_evaluations``) is spent.
* Restarts (IPOP): while nothing feasible has been found, a run that converges or
  whose least violation improves by less than ``restart_tolerance`` (relative) over
  ``stall_iterations`` iterations is restarted from a random mean (three times in
  four in the useful region, between holding and releasing the moments widened by
  ``region_steps`` useful steps, else in the whole box:
  ``StepProblem.random_unit_points``) with the population multiplied
  by ``population_growth``, up to ``max_restarts`` times or until the budget is
  spent.

Reproducibility: ``cma`` is given its own normal generator, seeded from
``problem.rng`` (``randn`` option, ``seed`` disabled), so it never touches NumPy's
global random state and two runs with equal inputs are bit-identical. ``cma``'s
printing, log files and warnings are switched off around every call into it.

``iterations`` in the result counts CMA-ES iterations over all restarts.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from catsim.optimizers import (
    Incumbent,
    OptimizerOptions,
    OptimizerResult,
    StepProblem,
    check_at_least,
    check_positive,
    reflect_into_unit_box,
)

__all__ = ["CMAES", "CMAESOptions"]

_T = TypeVar("_T")
_MIN_POPSIZE = 4  # below this cma's recombination (mu = popsize // 2) degenerates


@dataclass(frozen=True)
class CMAESOptions(OptimizerOptions):
    """Options of the ``cmaes`` optimiser (see the module docstring for their roles).

    Attributes
    ----------
    population_size : int or None
        Samples per iteration of the first run; None = ``max(16, 4 + 3 ln nvars)``
        (larger than ``cma``'s default because each iteration has a fixed cost).
    sigma0 : float
        Initial step size in units of the range.
    useful_steps : float
        Cap of the initial step size in useful steps of each variable
        (``StepProblem.useful_step``). A population spreads about two of its step
        sizes either way, so this is looser than ``cobyla``'s cap on its simplex.
    region_steps : float
        The useful region of the restarts' means (holding to releasing the moments)
        is widened by this many useful steps either way.
    max_evaluations : int or None
        Budget cap below the problem's own; None = the problem's budget.
    stall_iterations : int
        Window of the stall tests (see the module docstring).
    function_tolerance : float
        Stall tolerance of the feasible objective, relative to ``max(1, |f|)``.
    restart_tolerance : float
        Relative improvement of the least violation below which an infeasible run
        is restarted.
    x_tolerance : float
        ``cma``'s ``tolx`` in the unit box.
    max_restarts : int
        Restarts allowed while infeasible.
    population_growth : float
        Population factor per restart (IPOP).
    """

    population_size: int | None = None
    sigma0: float = 0.25
    useful_steps: float = 8.0
    region_steps: float = 2.0
    max_evaluations: int | None = None
    stall_iterations: int = 10
    function_tolerance: float = 1e-4
    restart_tolerance: float = 0.01
    x_tolerance: float = 1e-7
    max_restarts: int = 9
    population_growth: float = 2.0

    def validate(self) -> None:
        """Check ranges (see :class:`OptimizerOptions`)."""
        check_positive(
            self,
            "sigma0",
            "useful_steps",
            "region_steps",
            "max_evaluations",
            "stall_iterations",
            "x_tolerance",
        )
        check_at_least(self, _MIN_POPSIZE, "population_size")
        if self.function_tolerance < 0 or self.restart_tolerance < 0:
            raise ValueError("options 'function_tolerance' and 'restart_tolerance' must be >= 0")
        check_at_least(self, 0, "max_restarts")
        check_at_least(self, 1, "population_growth")


def _quiet(call: Callable[..., _T], *args: Any) -> _T:
    """Call into ``cma`` with its warnings suppressed (tests treat warnings as errors)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return call(*args)


class CMAES:
    """CMA-ES (pycma) with feasible-first ranking and IPOP restarts while infeasible.

    Parameters
    ----------
    **options
        See :class:`CMAESOptions`; values may be strings (``"32"``).
    """

    name = "cmaes"

    def __init__(self, **options: Any) -> None:
        self.options = CMAESOptions.from_mapping(options, context="optimizer 'cmaes'")

    def __repr__(self) -> str:
        return f"CMAES({self.options})"

    def minimize(self, problem: StepProblem) -> OptimizerResult:
        """Run CMA-ES on ``problem`` (see the module docstring)."""
        import cma  # deferred: importing cma costs ~0.1 s

        opt = self.options
        n = problem.nvars
        rng = problem.rng
        best = Incumbent(problem, opt.max_evaluations)
        starts = np.vstack((problem.warm_start[None, :], problem.hints))[: best.remaining]
        best.evaluate(starts)
        assert best.x is not None
        mean = np.clip(problem.to_unit(best.x), 0.0, 1.0)

        # A private normal generator for cma: no global NumPy state is read or written.
        normal = np.random.default_rng(int(rng.integers(1, 2**31 - 1)))

        def randn(*shape: int) -> np.ndarray:
            return normal.standard_normal(shape)

        # Per-variable first steps: sigma0 of the range, at most useful_steps useful
        # steps. The scaled box is 2 F = 64 useful steps wide: a quarter of it would
        # start the search 16 useful steps (tip moves of ~16 d_TN) out.
        steps = problem.initial_steps(opt.sigma0, opt.useful_steps)
        sigma = float(steps.max())
        stds = (steps / sigma).tolist()
        popsize = opt.population_size or max(16, 4 + int(3 * math.log(n)))
        iterations = 0
        for restart in range(opt.max_restarts + 1):
            # cma needs a few samples per iteration; a smaller remainder stays unused.
            if best.remaining < _MIN_POPSIZE or (restart > 0 and best.feasible):
                break
            if restart > 0:
                # Three restarts in four in the useful region, the fourth in the
                # whole box (StepProblem.random_unit_points).
                mean = problem.random_unit_points(4, opt.region_steps)[(restart - 1) % 4]
                popsize = math.ceil(popsize * opt.population_growth)
            lam = min(popsize, best.remaining)
            es = _quiet(
                cma.CMAEvolutionStrategy,
                mean,
                sigma,
                {
                    "popsize": lam,
                    "CMA_stds": stds,
                    "randn": randn,
                    "seed": np.nan,  # with our randn, cma must not seed np.random
                    "verbose": -9,
                    "verb_disp": 0,
                    "verb_log": 0,
                    "verb_filenameprefix": "",
                    "verb_time": False,
                    "signals_filename": "",  # else cma polls a file in every stop()
                    "tolx": opt.x_tolerance,
                    "tolfunhist": 0,  # ranks are passed: cma's fitness-history
                    "tolstagnation": 0,  # criteria would fire falsely
                    "tolflatfitness": 10**9,
                    "maxiter": 10**9,
                    "maxfevals": 10**12,
                },
            )
            window = opt.stall_iterations
            settled: list[float] = []  # best objective at iterations >= 1/4 feasible
            history: list[float] = []  # best objective (or violation) at every iteration
            was_feasible = best.feasible
            while best.remaining >= lam:
                samples = _quiet(es.ask)
                z = reflect_into_unit_box(np.asarray(samples))
                f, _, v = best.evaluate(problem.from_unit(z))
                iterations += 1
                ranks = np.empty(lam)
                ranks[np.lexsort((f, v))] = np.arange(lam)
                _quiet(es.tell, samples, ranks.tolist())
                if best.feasible != was_feasible:
                    history.clear()
                    was_feasible = True
                if best.feasible:
                    # Right after the first feasible find, the population is still
                    # being pulled into the feasible region and the best objective
                    # may stand still meanwhile: the stall window only counts
                    # iterations with at least a quarter of the samples feasible
                    # (at most 3 windows of all iterations, for tiny feasible sets).
                    f_best = best.objective
                    tol = opt.function_tolerance * max(1.0, abs(f_best))
                    history.append(f_best)
                    if 4 * np.count_nonzero(v == 0.0) >= lam:
                        settled.append(f_best)
                    if (len(settled) > window and settled[-1 - window] - f_best <= tol) or (
                        len(history) > 3 * window and history[-1 - 3 * window] - f_best <= tol
                    ):
                        break
                else:
                    history.append(best.violation)
                    tol = opt.restart_tolerance * history[-1]
                    if len(history) > window and history[-1 - window] - history[-1] <= tol:
                        break  # stuck while infeasible: restart
                # cma's full termination test costs as much as an evaluation batch;
                # check its step size (tolx) every iteration and the rest now and then.
                if es.sigma * math.sqrt(float(es.dC.max())) < opt.x_tolerance or (
                    iterations % 8 == 0 and _quiet(es.stop)
                ):
                    break
        return best.result(iterations=iterations)
