"""What one save of a results folder computes once and writes in several places
(:class:`SaveMemo`): the derived numbers of each trajectory, which ``results.json``
and ``branches.csv`` both write, and per step record its JSON dict and plan row (the
branches of a shared prefix share its record objects).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TypeVar

if TYPE_CHECKING:
    from catsim.planning.records import StepRecord, TrackResult

__all__ = ["SaveMemo", "TrackFacts", "once"]

V = TypeVar("V")


def once(table: dict[int, tuple[Any, V]], obj: Any, make: Callable[[Any], V]) -> V:
    """``make(obj)``, computed once per object: ``table`` maps ``id(obj)`` to
    ``(obj, value)`` and keeps ``obj``, so that its id is not reused while the table
    lives."""
    entry = table.get(id(obj))
    if entry is None or entry[0] is not obj:
        entry = table[id(obj)] = (obj, make(obj))
    return entry[1]


class TrackFacts:
    """The derived numbers of one trajectory, computed once per save: the JSON and
    ``branches.csv`` both write them (each is a sum or a mean over the plan's steps).

    Has the attributes of :class:`~catsim.planning.records.TrackResult` that the
    columns of ``branches.csv`` read, so :func:`branch_columns` takes it in place of
    the track.
    """

    __slots__ = (
        "branch",
        "dim",
        "discrepancy",
        "evaluations",
        "failure",
        "max_moment_Nm",
        "n_actuators",
        "n_targets",
        "pattern",
        "plan_csv",
        "plan_source",
        "steps_completed",
        "success",
        "total_time_s",
    )

    def __init__(self, track: TrackResult) -> None:
        from catsim.io.tables import plan_csv_path  # tables imports this module

        self.branch = track.branch
        self.n_actuators = track.n_actuators
        self.n_targets = track.n_targets
        self.failure = track.failure
        self.pattern = track.pattern
        self.plan_source = track.plan_source
        self.steps_completed = track.steps_completed
        self.success = track.success
        self.total_time_s = track.total_time_s
        self.evaluations = track.evaluations
        self.discrepancy = track.discrepancy
        self.max_moment_Nm = track.max_moment_Nm
        self.dim = 3 if any(s.is_3d for s in track.steps) else 2  # of its plan CSV
        self.plan_csv = plan_csv_path(track.design, track.branch)


class SaveMemo:
    """What one save of a results folder computes once and writes in several places:
    per trajectory its :class:`TrackFacts`, per step record its JSON dict and its
    plan row. Keyed by ``id``; every entry keeps its object, so that an id is not
    reused while the memo lives. Make one per save."""

    def __init__(self) -> None:
        self._facts: dict[int, tuple[TrackResult, TrackFacts]] = {}
        #: id(record) -> (record, its dict in results.json).
        self.steps: dict[int, tuple[Any, dict[str, Any]]] = {}
        #: plan layout (count, dim, lumen) -> id(record) -> (record, its plan row).
        self.lines: dict[tuple[int, int, bool], dict[int, tuple[StepRecord, str]]] = {}

    def facts(self, track: TrackResult) -> TrackFacts:
        """The facts of ``track``, computed on the first call."""
        return once(self._facts, track, TrackFacts)
