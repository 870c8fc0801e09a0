"""The group walk of a selection: units of work over a vessel tree (method.md 5).

A step depends only on the state before it and on the path prefix up to its
target (method.md section 3), and its random seed only on (seed, n, step index).
Branches whose vertices agree up to a fork therefore take identical steps up to the
fork, and the tree is tracked as a walk over *groups*: a group of branches runs its
common steps once, then splits by the vertex that follows the common prefix,
handing its state to every subgroup. A step is shared only while its target lies
on the common prefix, the targets agree, and no candidate base (d + the largest
insertion step) can pass the fork, so that every number computed is the one a
branch tracked alone gets. One group run is a *unit of work* (:class:`GroupOutcome`):
the task a worker runs and the record a durable store keeps.

A walk runs per design (:class:`~catsim.planning.designs.Design`: actuator count and
bending pattern); ``n`` below is a design, which for a planar design is the count.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from catsim.model.centerline import Centerline
from catsim.optimizers import OptimizerChoice
from catsim.planning.designs import Design
from catsim.planning.kinematics import branch_centerline
from catsim.planning.records import StepFailure, StepRecord, TrackState
from catsim.planning.tracking import Tracker

if TYPE_CHECKING:
    from catsim.scenario import Scenario

__all__ = ["GroupOutcome", "Task", "WalkContext", "run_group", "unit_key"]

Task = tuple[int, tuple[int, ...], "TrackState | None"]  # (design, group, state to start from)


@dataclass
class WalkContext:
    """Everything a worker needs to build trackers; sent to each worker once."""

    scenario: Scenario
    optimizer: OptimizerChoice
    seed: int
    max_evaluations: int | None
    centerlines: list[Centerline] = field(default_factory=list)
    trackers: dict[tuple[int, int], Tracker] = field(default_factory=dict)

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["centerlines"] = []
        state["trackers"] = {}
        return state

    def tracker(self, n: int, branch: int) -> Tracker:
        """The tracker of branch index ``branch`` with design ``n`` (an actuator count
        or a :class:`~catsim.planning.designs.Design`), built once.

        Every design shares the branch's :class:`Centerline`, hence its extended path.
        """
        key = (Design(n), branch)
        if key not in self.trackers:
            branches = self.scenario.vessel.branches
            if not self.centerlines:
                self.centerlines = [branch_centerline(self.scenario, b) for b in branches]
            self.trackers[key] = Tracker.from_scenario(
                self.scenario,
                n,
                branches[branch],
                self.optimizer.create(),
                seed=self.seed,
                max_evaluations=self.max_evaluations,
                centerline=self.centerlines[branch],
            )
        return self.trackers[key]


def unit_key(n: int, group: Sequence[int]) -> str:
    """The name of a unit of work: design and branch indices, ``"3:0-1-2"`` (a planar
    design with 3 actuators, as before designs had patterns) or ``"3/helical:0-1-2"``."""
    return f"{Design(n)}:{'-'.join(str(int(b)) for b in group)}"


@dataclass
class GroupOutcome:
    """One unit of work: the steps a group of branches ran together, and its subgroups.

    ``children`` are the subgroups still to run from ``state``; ``solved`` the
    subgroups that the same task ran too (depth-first), each an outcome of its own.
    """

    n: int
    group: tuple[int, ...]
    records: list[StepRecord]
    failure: StepFailure | None
    state: TrackState
    children: list[tuple[int, ...]]
    solved: list[GroupOutcome] = field(default_factory=list)

    @property
    def key(self) -> str:
        return unit_key(self.n, self.group)


def _common_vertices(branches: Sequence[np.ndarray]) -> int:
    """Number of leading vertices equal (bitwise) in every branch."""
    first = branches[0]
    count = min(len(b) for b in branches)
    for other in branches[1:]:
        k = min(len(first), len(other))
        same = np.all(first[:k] == other[:k], axis=1)
        diff = np.flatnonzero(~same)
        count = min(count, int(diff[0]) if diff.size else k)
    return count


def _split(
    points: Sequence[np.ndarray], group: tuple[int, ...], common: int
) -> list[tuple[int, ...]]:
    """Partition a group by the vertex after the common prefix (in branch order)."""
    buckets: dict[bytes, list[int]] = {}
    for b in group:
        key = points[b][common].tobytes() if common < len(points[b]) else b"end"
        buckets.setdefault(key, []).append(b)
    return [tuple(v) for v in buckets.values()]


def run_group(
    ctx: WalkContext, n: int, group: tuple[int, ...], state: TrackState | None, depth_first: bool
) -> GroupOutcome:
    rep = ctx.tracker(n, group[0])
    state = rep.initial_state() if state is None else state
    records: list[StepRecord] = []
    failure: StepFailure | None = None
    points = [b.points for b in ctx.scenario.vessel.branches]
    if len(group) == 1:
        alone, state = rep.run(state)
        return GroupOutcome(n, group, alone.steps, alone.failure, state, [])
    common = _common_vertices([points[b] for b in group])
    # Extended path vertex `common` is centerline vertex `common - 1`, the fork.
    # Compared in the core's own numbers (the path's arc lengths in metres and
    # the trackers' target values), so that "on the prefix" means what the core
    # will compute.
    fork_m = float(rep.path.arc_lengths_m[common]) if common >= 1 else 0.0
    others = [ctx.tracker(n, b) for b in group[1:]]
    while state.steps_done < rep.n_targets:
        t = state.steps_done
        if not all(rep.same_target(o, t) for o in others):
            break
        if not rep.step_stays_before(state, fork_m):
            break
        outcome, state = rep.step(state)
        if isinstance(outcome, StepFailure):
            failure = outcome
            break
        records.append(outcome)
    children = [] if failure is not None else _split(points, group, common)
    result = GroupOutcome(n, group, records, failure, state, children)
    if depth_first and children:
        result.solved = [run_group(ctx, n, child, state, True) for child in children]
        result.children = []
    return result
