"""Vectorised genetic algorithm with MATLAB ``ga``-like defaults (plugin ``ga``).

The paper solved every tracking step with MATLAB's ``ga``; this plugin keeps its
population arithmetic and works on whole generations with NumPy, so that each
generation costs exactly one batch call of the step evaluator.

Algorithm (all in the unit box ``[0, 1]^nvars``, mapped to the bounds for evaluation)
----------------------------------------------------------------------------------
* Population: ``population_size`` (default 50 for up to 5 variables, else 200, as
  MATLAB). The first generation holds the warm start, the hints, a share
  ``local_fraction`` of Gaussian perturbations of the warm start (standard deviation
  ``initial_spread`` of the range) and uniform random points for the rest.
* Ranking: Deb's feasible-first rules (:func:`~catsim.optimizers.feasible_first_order`):
  feasible before infeasible, infeasible by total violation, feasible by objective.
  Fitness is MATLAB's rank scaling (``1/sqrt(rank)``) and parents are drawn by
  stochastic uniform sampling.
* Each generation keeps ``elite_count`` elites (default ``ceil(0.05 * population)``;
  they are not re-evaluated), makes ``round(crossover_fraction * (P - elites))``
  children by blend crossover (each gene uniform on the segment between two parents,
  extended by ``blend`` of its length at both ends) and the rest by Gaussian mutation
  whose per-variable standard deviation is ``mutation_scale`` times that of the best
  quarter of the population, so the step size shrinks as the population converges.
  Children leaving the box are mirrored back in.
* Stopping: after ``max_generations`` (default ``100 * nvars``) or when the budget
  (the smaller of the problem's and ``max_evaluations``) is spent. Once a feasible
  point is known, the run stops when the best feasible objective has improved by at
  most ``function_tolerance * max(1, |f|)`` over ``stall_generations`` generations.
  The defaults (10 generations, 1e-4) are looser than MATLAB's (50, 1e-6): catsim's
  objective is a distance in cm, where 1e-4 is a micrometre, and a step must cost
  milliseconds.
* While nothing feasible has been found the run does not stop on stall (only on
  the generation limit or the budget). Meanwhile a share ``immigrant_fraction`` of
  every generation's children are uniform random points, so that a small feasible
  region far from the population's basin is still found; and when the least
  violation improves by less than ``restart_tolerance`` (relative) over
  ``stall_generations`` generations, the population is re-drawn uniformly (a
  restart; the incumbent is kept).

``iterations`` in the result counts generations (including the first).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from catsim.optimizers import (
    Incumbent,
    OptimizerOptions,
    OptimizerResult,
    StepProblem,
    check_at_least,
    check_fraction,
    check_positive,
    reflect_into_unit_box,
)

__all__ = ["GAOptions", "GeneticAlgorithm"]


@dataclass(frozen=True)
class GAOptions(OptimizerOptions):
    """Options of the ``ga`` optimiser (see the module docstring for their roles).

    Attributes
    ----------
    population_size : int or None
        Individuals per generation; None = 50 for up to 5 variables, else 200.
    elite_count : int or None
        Individuals kept unchanged; None = ``ceil(0.05 * population_size)``.
    crossover_fraction : float
        Share of the non-elite children made by crossover (the rest by mutation).
    max_generations : int or None
        Generation limit; None = ``100 * nvars``.
    stall_generations : int
        Window of the stall test.
    function_tolerance : float
        Stall tolerance, relative to ``max(1, |best objective|)``.
    max_evaluations : int or None
        Budget cap below the problem's own; None = the problem's budget.
    mutation_scale : float
        Mutation standard deviation in units of the best quarter's spread.
    blend : float
        Extension of the crossover segment beyond each parent (0 = MATLAB's
        intermediate crossover with ratio 1).
    initial_spread : float
        Standard deviation (in units of the range) of the initial points drawn
        around the warm start.
    local_fraction : float
        Share of the random initial points drawn around the warm start.
    immigrant_fraction : float
        Share of the children replaced by uniform random points while nothing
        feasible has been found.
    restart_tolerance : float
        Relative improvement of the least violation below which an infeasible
        population is re-drawn.
    """

    population_size: int | None = None
    elite_count: int | None = None
    crossover_fraction: float = 0.8
    max_generations: int | None = None
    stall_generations: int = 10
    function_tolerance: float = 1e-4
    max_evaluations: int | None = None
    mutation_scale: float = 1.0
    blend: float = 0.25
    initial_spread: float = 0.1
    local_fraction: float = 0.5
    immigrant_fraction: float = 0.2
    restart_tolerance: float = 0.01

    def validate(self) -> None:
        """Check ranges (see :class:`OptimizerOptions`)."""
        check_positive(
            self,
            "max_generations",
            "stall_generations",
            "max_evaluations",
            "mutation_scale",
            "initial_spread",
        )
        check_fraction(self, "crossover_fraction", "local_fraction", "immigrant_fraction")
        check_at_least(self, 2, "population_size")
        check_at_least(self, 0, "elite_count")
        if (
            self.elite_count is not None
            and self.population_size is not None
            and self.elite_count >= self.population_size
        ):
            raise ValueError(
                f"option 'elite_count' ({self.elite_count}) must be smaller than "
                f"'population_size' ({self.population_size})"
            )
        check_at_least(self, 0, "function_tolerance", "restart_tolerance", "blend")


class GeneticAlgorithm:
    """Genetic algorithm, MATLAB-ga-like defaults, one batch call per generation.

    Parameters
    ----------
    **options
        See :class:`GAOptions`; values may be strings (``"80"``).
    """

    name = "ga"

    def __init__(self, **options: Any) -> None:
        self.options = GAOptions.from_mapping(options, context="optimizer 'ga'")

    def __repr__(self) -> str:
        return f"GeneticAlgorithm({self.options})"

    def minimize(self, problem: StepProblem) -> OptimizerResult:
        """Run the GA on ``problem`` (see the module docstring)."""
        opt = self.options
        n = problem.nvars
        rng = problem.rng
        size = opt.population_size or (50 if n <= 5 else 200)
        elites = opt.elite_count if opt.elite_count is not None else math.ceil(0.05 * size)
        elites = min(elites, size - 1)
        n_cross = round(opt.crossover_fraction * (size - elites))
        n_mut = size - elites - n_cross
        n_parents = 2 * n_cross + n_mut
        max_gen = opt.max_generations or 100 * n
        best = Incumbent(problem, opt.max_evaluations)

        # Rank scaling 1/sqrt(rank), normalised to n_parents expected offspring; the
        # cumulative sum is fixed because the population size is.
        expectation = 1.0 / np.sqrt(np.arange(1, size + 1))
        cumulative = np.cumsum(expectation) * (n_parents / expectation.sum())
        cumulative[-1] = np.inf  # guard the last pointer against rounding

        z, f, v = self._initial_population(problem, best, size)
        generation = 1
        history: list[float] = []  # best feasible objective (or least violation) per generation
        window = opt.stall_generations
        was_feasible = best.feasible
        while generation < max_gen and best.remaining > 0:
            if best.feasible != was_feasible:
                history.clear()  # first feasible point: start the stall window anew
                was_feasible = True
            order = np.lexsort((f, v))
            z, f, v = z[order], f[order], v[order]
            if best.feasible:
                history.append(best.objective)
                if len(history) > window and history[-1 - window] - history[
                    -1
                ] <= opt.function_tolerance * max(1.0, abs(history[-1])):
                    break
                children = self._offspring(z, rng, cumulative, n_cross, n_mut, n_parents)
            else:
                history.append(best.violation)
                if len(history) > window and (
                    history[-1 - window] - history[-1] <= opt.restart_tolerance * history[-1]
                ):
                    # Stuck in an infeasible basin: restart from a fresh uniform
                    # population (the incumbent keeps the least violation found so far).
                    history.clear()
                    z = rng.random((min(size, best.remaining), n))
                    f, _, v = best.evaluate(problem.from_unit(z))
                    generation += 1
                    continue
                children = self._offspring(z, rng, cumulative, n_cross, n_mut, n_parents)
                # Random immigrants keep sampling the whole box until something
                # feasible turns up, so a small feasible region far from the
                # population's basin is still found.
                n_imm = round(opt.immigrant_fraction * children.shape[0])
                if n_imm:
                    children[-n_imm:] = rng.random((n_imm, n))
            children = children[: best.remaining]
            fc, _, vc = best.evaluate(problem.from_unit(children))
            z = np.concatenate((z[:elites], children))
            f = np.concatenate((f[:elites], fc))
            v = np.concatenate((v[:elites], vc))
            generation += 1
        return best.result(iterations=generation)

    def _initial_population(
        self, problem: StepProblem, best: Incumbent, size: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Warm start, hints, local and uniform points; evaluated as one batch."""
        opt = self.options
        n = problem.nvars
        rng = problem.rng
        starts = np.vstack((problem.warm_start[None, :], problem.hints))
        n_starts = min(starts.shape[0], size, best.remaining)
        n_random = max(0, min(size, best.remaining) - n_starts)
        n_local = round(opt.local_fraction * n_random)
        z_warm = np.clip(problem.to_unit(problem.warm_start), 0.0, 1.0)
        local = reflect_into_unit_box(
            z_warm + opt.initial_spread * rng.standard_normal((n_local, n))
        )
        uniform = rng.random((n_random - n_local, n))
        z_random = np.concatenate((local, uniform))
        # Starting points are evaluated exactly as given, not via the unit box.
        x = np.concatenate((starts[:n_starts], problem.from_unit(z_random)))
        f, _, v = best.evaluate(x)
        z = np.concatenate((np.clip(problem.to_unit(starts[:n_starts]), 0.0, 1.0), z_random))
        return z, f, v

    def _offspring(
        self,
        z: np.ndarray,
        rng: np.random.Generator,
        cumulative: np.ndarray,
        n_cross: int,
        n_mut: int,
        n_parents: int,
    ) -> np.ndarray:
        """Crossover and mutation children of a population sorted best first."""
        opt = self.options
        n = z.shape[1]
        # Stochastic uniform sampling: equally spaced pointers, one random offset.
        pointers = rng.random() + np.arange(n_parents)
        parents = z[np.searchsorted(cumulative, pointers, side="right")]
        parents = parents[rng.permutation(n_parents)]
        a = parents[:n_cross]
        b = parents[n_cross : 2 * n_cross]
        ratio = rng.uniform(-opt.blend, 1.0 + opt.blend, (n_cross, n))
        crossed = a + ratio * (b - a)
        # Mutation step: the population's own spread, floored so it never vanishes.
        sigma = opt.mutation_scale * np.maximum(z.std(axis=0), 1e-12)
        mutated = parents[2 * n_cross :] + sigma * rng.standard_normal((n_mut, n))
        return reflect_into_unit_box(np.concatenate((crossed, mutated)))
