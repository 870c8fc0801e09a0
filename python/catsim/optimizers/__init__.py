"""Per-step optimisers: the plugin interface and the registry.

The built-in optimisers (``ga``, ``cmaes``, ``cobyla``) and third-party ones are all
found through the entry-point group ``catsim.optimizers``; this package never imports
them directly. See :mod:`catsim.optimizers.base` for the protocol and how to write a
plugin.
"""

from __future__ import annotations

from catsim.optimizers.base import (
    ENTRY_POINT_GROUP,
    BatchEvaluation,
    Incumbent,
    Optimizer,
    OptimizerOptions,
    OptimizerPluginWarning,
    OptimizerResult,
    StepProblem,
    available_optimizers,
    check_fraction,
    check_positive,
    create_optimizer,
    feasible_first_order,
    reflect_into_unit_box,
    total_violation,
)

__all__ = [
    "ENTRY_POINT_GROUP",
    "BatchEvaluation",
    "Incumbent",
    "Optimizer",
    "OptimizerOptions",
    "OptimizerPluginWarning",
    "OptimizerResult",
    "StepProblem",
    "available_optimizers",
    "check_fraction",
    "check_positive",
    "create_optimizer",
    "feasible_first_order",
    "reflect_into_unit_box",
    "total_violation",
]
