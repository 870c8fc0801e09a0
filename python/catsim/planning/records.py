"""The records of planning, each defined once (method.md sections 2-5).

:class:`TrackState` is the catheter state between steps; :class:`StepRecord`
and :class:`StepFailure` are the outcomes of one step; :class:`TrackResult` is
one trajectory; :class:`ActuatorSummary` and :class:`SelectionResult` are the
outcome of actuator selection over a vessel tree. All in scenario units (cm,
N·m, rad, s). The results files are written from these dataclasses' fields, so
a field added here reaches ``results.json`` and the plan CSV by itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from catsim.scenario import Scenario

__all__ = [
    "ActuatorSummary",
    "SelectionResult",
    "StepFailure",
    "StepRecord",
    "TrackResult",
    "TrackState",
]

_UNKNOWN_POINT = (math.nan, math.nan)


@dataclass(frozen=True)
class TrackState:
    """The catheter state s_t between steps (scenario units)."""

    moments: NDArray[np.float64]  # (n,) N·m
    depth: float  # insertion depth d_t, cm, arc length of the base on the extended path
    base: NDArray[np.float64]  # (2,) cm
    heading: float  # rad
    steps_done: int = 0
    last_action: NDArray[np.float64] | None = None  # previous action, a hint for the next step


@dataclass(frozen=True)
class StepRecord:
    """One executed step: the plan entry, the pose it reached and the distances it achieved.

    ``base`` and ``base_heading`` are the catheter base point (cm) and base
    heading (rad from +x) after the step, as the tracker computed them: plots
    draw the catheter from them. They are keyword-only with a NaN default only
    so that records read from results files written before the base pose was
    recorded still load; the tracker always sets them.
    """

    step: int  # 1-based: step t moves the tip to q_t
    target_arc: float  # cm along the centerline (0 = vessel start)
    target: tuple[float, float]  # q_t, cm
    moments: tuple[float, ...]  # M_{t+1}, N·m
    moment_change: tuple[float, ...]  # dM_t, N·m
    insertion_step: float  # dd_t, cm
    depth: float  # d_{t+1}, cm
    base: tuple[float, float] = field(default=_UNKNOWN_POINT, kw_only=True)  # cm
    base_heading: float = field(default=math.nan, kw_only=True)  # rad
    tip: tuple[float, float]  # cm
    tip_heading: float  # rad
    d_tip: float  # cm
    d_body_mean: float  # cm
    d_body_max: float  # cm
    objective: float
    evaluations: int
    time_s: float


@dataclass(frozen=True)
class StepFailure:
    """Why a trajectory stopped: the best the optimiser found at the failing step."""

    step: int
    target_arc: float
    d_tip: float
    d_body_mean: float
    d_body_max: float
    broken: tuple[str, ...]  # subset of the constraint names ("d_tip", "d_body")
    action: tuple[float, ...]
    evaluations: int
    time_s: float


@dataclass
class TrackResult:
    """Per-step plan and per-trajectory outcome (method.md section 4).

    ``interrupted`` is True when the run was stopped (Ctrl-C) before reaching
    the end or a failing step: ``steps`` then holds every step finished so far.
    """

    branch: str
    n_actuators: int
    n_targets: int
    steps: list[StepRecord] = field(default_factory=list)
    failure: StepFailure | None = None
    interrupted: bool = False

    def add(self, outcome: StepRecord | StepFailure) -> None:
        """Append one step's outcome: a record extends the plan, a failure ends it."""
        if isinstance(outcome, StepFailure):
            self.failure = outcome
        else:
            self.steps.append(outcome)

    @property
    def success(self) -> bool:
        return self.failure is None and len(self.steps) == self.n_targets

    @property
    def steps_completed(self) -> int:
        return len(self.steps)

    @property
    def total_time_s(self) -> float:
        return float(
            sum(s.time_s for s in self.steps) + (self.failure.time_s if self.failure else 0.0)
        )

    @property
    def evaluations(self) -> int:
        return int(
            sum(s.evaluations for s in self.steps)
            + (self.failure.evaluations if self.failure else 0)
        )

    @property
    def discrepancy(self) -> float:
        """Mean over completed steps of d_body_mean (cm); NaN when no step completed."""
        if not self.steps:
            return float("nan")
        return float(np.mean([s.d_body_mean for s in self.steps]))


@dataclass(frozen=True)
class ActuatorSummary:
    """One row of the selection table."""

    n: int
    branches_passed: int
    branches_total: int
    # per branch: shared steps' time split equally among the branches sharing them
    mean_time_s: float
    mean_full_time_s: float  # per branch: full time of every step the branch needed
    mean_discrepancy_cm: float  # mean over branches of the per-branch discrepancy
    steps_solved: int  # distinct steps actually computed for this n

    @property
    def success_rate(self) -> float:
        """Percentage of branches completed."""
        return 100.0 * self.branches_passed / self.branches_total if self.branches_total else 0.0


@dataclass
class SelectionResult:
    """Outcome of :func:`catsim.planning.selection.select`: per (n, branch)
    trajectories and the summary table."""

    scenario: Scenario
    optimizer: str
    optimizer_options: dict[str, Any]
    seed: int
    actuator_counts: tuple[int, ...]
    shared_prefixes: bool
    workers: int
    tracks: dict[int, dict[str, TrackResult]] = field(default_factory=dict)
    time_share_s: dict[int, dict[str, float]] = field(default_factory=dict)
    steps_solved: dict[int, int] = field(default_factory=dict)
    wall_time_s: float = 0.0
    complete: bool = True
    #: Why the run stopped early: None (it did not), "SIGINT", "SIGTERM", or the
    #: message of a worker process lost twice.
    stopped_by: str | None = None

    @property
    def branch_ids(self) -> tuple[str, ...]:
        return tuple(b.id for b in self.scenario.vessel.branches)

    def summary(self) -> list[ActuatorSummary]:
        rows = []
        for n in self.actuator_counts:
            tracks = self.tracks.get(n, {})
            done = [tracks[b] for b in self.branch_ids if b in tracks]
            disc = [t.discrepancy for t in done if t.steps]
            shares = self.time_share_s.get(n, {})
            rows.append(
                ActuatorSummary(
                    n=n,
                    branches_passed=sum(t.success for t in done),
                    branches_total=len(self.branch_ids),
                    mean_time_s=float(np.mean([shares.get(t.branch, 0.0) for t in done]))
                    if done
                    else math.nan,
                    mean_full_time_s=float(np.mean([t.total_time_s for t in done]))
                    if done
                    else math.nan,
                    mean_discrepancy_cm=float(np.mean(disc)) if disc else math.nan,
                    steps_solved=self.steps_solved.get(n, 0),
                )
            )
        return rows

    @property
    def selected_actuators(self) -> int | None:
        """Smallest n with 100 % success, or None (also None for an incomplete run)."""
        if not self.complete:
            return None
        for row in self.summary():
            if row.branches_passed == row.branches_total and row.branches_total > 0:
                return row.n
        return None
