"""The group walk of a selection: units of work over a vessel tree (method.md 5).

A step depends only on the state before it and on the path prefix up to its
target (method.md section 3), and its random seed only on (seed, n, step index).
Branches whose vertices agree up to a fork therefore take identical steps up to the
fork, and the tree is tracked as a walk over *groups*: a group of branches runs its
common steps once, then splits by the vertex that follows the common prefix,
handing its state to every subgroup. A step is shared only while its target lies
on the common prefix, the targets and the hints (the mapped plans of a smaller
design, :mod:`catsim.planning.monotone`) agree, and no candidate base (d + the largest
insertion step) can pass the fork, so that every number computed is the one a
branch tracked alone gets. One group run is a *unit of work* (:class:`GroupOutcome`):
the task a worker runs and the record a durable store keeps.

A walk runs per design (:class:`~catsim.planning.designs.Design`: actuator count and
bending pattern); ``n`` below is a design, which for a planar design is the count.
"""

from __future__ import annotations

import math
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

__all__ = ["GroupOutcome", "Task", "WalkContext", "replay_group", "run_group", "unit_key"]

Task = tuple[int, tuple[int, ...], "TrackState | None"]  # (design, group, state to start from)


@dataclass
class WalkContext:
    """Everything a worker needs to build trackers; sent to each worker once."""

    scenario: Scenario
    optimizer: OptimizerChoice
    seed: int
    max_evaluations: int | None
    #: Per-step hint actions by (design, branch index): the mapped plans of the
    #: smaller designs (:mod:`catsim.planning.monotone`).
    hints: dict[tuple[int, int], np.ndarray] = field(default_factory=dict)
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
            self.trackers[key].hint_actions = self.hints.get(key)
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


def _vertex_keys(branch: Any) -> np.ndarray:
    """What a shared step needs to agree on per vertex: the point and, where the
    branch has one, the lumen radius (the wall constraint reads it, method.md 8)."""
    if branch.radius_cm is None:
        return branch.points
    return np.column_stack([branch.points, branch.radius_cm])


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


def _fork(
    ctx: WalkContext, rep: Tracker, group: tuple[int, ...]
) -> tuple[list[np.ndarray], int, float]:
    """Where a group of several branches forks: every branch's vertex keys, the
    number of vertices the group shares, and the fork's arc length (m) on ``rep``'s
    extended path."""
    points = [_vertex_keys(b) for b in ctx.scenario.vessel.branches]
    common = _common_vertices([points[b] for b in group])
    # Extended path vertex `common` is centerline vertex `common - 1`, the fork.
    # Compared in the core's own numbers (the path's arc lengths in metres and
    # the trackers' target values), so that "on the prefix" means what the core
    # will compute.
    fork_m = float(rep.path.arc_lengths_m[common]) if common >= 1 else 0.0
    return points, common, fork_m


def _same_step(rep: Tracker, others: Sequence[Tracker], t: int) -> bool:
    """Whether step ``t`` has the same target and hint for every branch of a group."""
    return all(rep.same_target(o, t) and rep.same_hint(o, t) for o in others)


def run_group(
    ctx: WalkContext, n: int, group: tuple[int, ...], state: TrackState | None, depth_first: bool
) -> GroupOutcome:
    rep = ctx.tracker(n, group[0])
    state = rep.initial_state() if state is None else state
    records: list[StepRecord] = []
    failure: StepFailure | None = None
    if len(group) == 1:
        alone, state = rep.run(state)
        return GroupOutcome(n, group, alone.steps, alone.failure, state, [])
    points, common, fork_m = _fork(ctx, rep, group)
    others = [ctx.tracker(n, b) for b in group[1:]]
    while state.steps_done < rep.n_targets:
        t = state.steps_done
        if not _same_step(rep, others, t):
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


def replay_group(
    ctx: WalkContext, n: int, group: tuple[int, ...], state: TrackState | None = None
) -> dict[int, list[StepRecord | StepFailure]]:
    """Apply each branch's hint actions (no search) as its steps, from ``state``
    (default the initial one) until its hints end or a step fails: per branch index,
    the outcomes of its steps (a :class:`StepFailure` last if one failed).

    The walk of :func:`run_group`, with :meth:`~Tracker.apply_action` for the step:
    a step is shared by a group while its target, its hint and everything the step
    reads agree (the same rule), so every outcome is the one the branch replayed
    alone gets, and the shared prefixes are replayed once (the mapped plans of a
    smaller design, :func:`catsim.planning.monotone.mapped_plans`).
    """
    rep = ctx.tracker(n, group[0])
    state = rep.initial_state() if state is None else state
    outcomes: list[StepRecord | StepFailure] = []
    others = [ctx.tracker(n, b) for b in group[1:]]
    fork_m = math.inf
    if others:
        points, common, fork_m = _fork(ctx, rep, group)
    ended = False  # every branch of the group ends here (hints run out, or a failure)
    while state.steps_done < rep.n_targets:
        t = state.steps_done
        if not _same_step(rep, others, t):
            break
        hint = rep.step_hint(t)
        if hint is None:
            ended = True
            break
        if others and not rep.step_stays_before(state, fork_m):
            break
        outcome, state = rep.apply_action(state, hint)
        outcomes.append(outcome)
        if isinstance(outcome, StepFailure):
            ended = True
            break
    if ended or not others:
        return {b: outcomes for b in group}
    out: dict[int, list[StepRecord | StepFailure]] = {}
    for child in _split(points, group, common):
        for b, rest in replay_group(ctx, n, child, state).items():
            out[b] = outcomes + rest
    return out
