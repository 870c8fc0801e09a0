"""Per-step optimisers: the plugin interface, ranking, options and the registry.

The built-in optimisers (``ga``, ``cmaes``, ``cobyla``) and third-party ones are all
found through the entry-point group ``catsim.optimizers``; this package never imports
them directly. Plugin authors start at :mod:`catsim.optimizers.problem` (the
protocol, what ``evaluate`` returns, how constraints are signed, seeding) and import
every name from here:

* :mod:`~catsim.optimizers.problem`: :class:`StepProblem`, :class:`BatchEvaluation`,
  :class:`OptimizerResult`, the :class:`Optimizer` protocol, :data:`CONSTRAINT_NAMES`;
* :mod:`~catsim.optimizers.ranking`: Deb's feasible-first ranking and the
  :class:`Incumbent` that evaluates, counts the budget and keeps the best point;
* :mod:`~catsim.optimizers.options`: :class:`OptimizerOptions` and its range checks;
* :mod:`~catsim.optimizers.registry`: finding, checking and building plugins by name.
"""

from __future__ import annotations

from catsim.optimizers.options import (
    OptimizerOptions,
    check_at_least,
    check_fraction,
    check_positive,
)
from catsim.optimizers.problem import (
    CONSTRAINT_NAMES,
    BatchEvaluation,
    Optimizer,
    OptimizerResult,
    StepGradient,
    StepProblem,
)
from catsim.optimizers.ranking import (
    Incumbent,
    feasible_first_order,
    reflect_into_unit_box,
    total_violation,
)
from catsim.optimizers.registry import (
    ENTRY_POINT_GROUP,
    OptimizerChoice,
    OptimizerPluginWarning,
    available_optimizers,
    create_optimizer,
    resolve_optimizer,
)

__all__ = [
    "CONSTRAINT_NAMES",
    "ENTRY_POINT_GROUP",
    "BatchEvaluation",
    "Incumbent",
    "Optimizer",
    "OptimizerChoice",
    "OptimizerOptions",
    "OptimizerPluginWarning",
    "OptimizerResult",
    "StepGradient",
    "StepProblem",
    "available_optimizers",
    "check_at_least",
    "check_fraction",
    "check_positive",
    "create_optimizer",
    "feasible_first_order",
    "reflect_into_unit_box",
    "resolve_optimizer",
    "total_violation",
]
