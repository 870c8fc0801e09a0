"""Compatibility module: plugins written against ``catsim.optimizers.base`` keep working.

``catsim.optimizers.base`` used to hold the whole plugin interface. It now lives in
:mod:`catsim.optimizers.problem`, :mod:`~catsim.optimizers.ranking`,
:mod:`~catsim.optimizers.options` and :mod:`~catsim.optimizers.registry`; import from
:mod:`catsim.optimizers` instead. This module only re-exports the old names, so that
plugins written against it keep working.
"""

from __future__ import annotations

from catsim.optimizers import (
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
