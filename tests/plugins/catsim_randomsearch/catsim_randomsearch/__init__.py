"""Example catsim optimiser plugin: adaptive random search.

Each round evaluates one batch: half uniform points in the box, half Gaussian
perturbations of the best point so far whose spread halves after every round without
improvement. Constraints are handled by catsim's feasible-first
:class:`~catsim.optimizers.Incumbent`. The run stops when the budget or ``max_rounds``
is spent, or when a feasible point is known and ``patience`` rounds in a row brought
no improvement.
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
    check_positive,
    reflect_into_unit_box,
)

__all__ = ["RandomSearch", "RandomSearchOptions"]
__version__ = "0.1.0"


@dataclass(frozen=True)
class RandomSearchOptions(OptimizerOptions):
    """Options of ``randomsearch``.

    Attributes
    ----------
    batch_size : int
        Candidates per round (one batch call each).
    max_rounds : int
        Round limit.
    spread : float
        Initial standard deviation of the local samples, in units of the range.
    patience : int
        Rounds without improvement before stopping (once feasible).
    """

    batch_size: int = 200
    max_rounds: int = 100
    spread: float = 0.1
    patience: int = 5

    def validate(self) -> None:
        """Every option must be positive."""
        check_positive(self, "batch_size", "max_rounds", "spread", "patience")


class RandomSearch:
    """Adaptive random search (example third-party plugin)."""

    name = "randomsearch"

    def __init__(self, **options: Any) -> None:
        self.options = RandomSearchOptions.from_mapping(options, context="optimizer 'randomsearch'")

    def minimize(self, problem: StepProblem) -> OptimizerResult:
        """Search ``problem`` (see the module docstring)."""
        opt = self.options
        n = problem.nvars
        rng = problem.rng
        best = Incumbent(problem)
        best.evaluate(np.vstack((problem.warm_start[None, :], problem.hints))[: best.remaining])
        spread = opt.spread
        idle = 0
        rounds = 0
        while best.remaining > 0 and rounds < opt.max_rounds:
            k = min(opt.batch_size, best.remaining)
            k_local = k // 2
            center = problem.to_unit(best.x)
            z = np.vstack(
                (
                    reflect_into_unit_box(center + spread * rng.standard_normal((k_local, n))),
                    rng.random((k - k_local, n)),
                )
            )
            before = (best.violation, best.objective)
            best.evaluate(problem.from_unit(z))
            rounds += 1
            if (best.violation, best.objective) < before:
                idle = 0
            else:
                idle += 1
                spread *= 0.5
                if best.feasible and idle >= opt.patience:
                    break
        return best.result(iterations=rounds)
