"""Actuator selection over a vessel tree (method.md section 5).

For each actuator count n, every branch of the vessel is tracked; the selected
design is the smallest n that completes 100 % of the branches.

Shared prefixes. A step depends only on the state before it and on the path
prefix up to its target (method.md section 3), and its random seed only on
(seed, n, step index). Branches whose vertices agree up to a fork therefore
take identical steps up to the fork, and the tree is tracked as a walk over
*groups*: a group of branches runs its common steps once, then splits by the
vertex that follows the common prefix, handing its state to every subgroup.
A step is shared only while its target lies on the common prefix, the targets
agree, and no candidate base (d + the largest insertion step) can pass the
fork, so that every number computed is the one a branch tracked alone gets.

Parallelism. Groups are independent tasks once their parent is done, so they
go to a process pool; a group small enough is solved depth-first in one task.
Results do not depend on the number of workers or on completion order.
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from catsim.model.centerline import Centerline
from catsim.optimizers.base import create_optimizer
from catsim.planning.records import (
    ActuatorSummary,
    SelectionResult,
    StepFailure,
    StepRecord,
    TrackResult,
    TrackState,
)
from catsim.planning.tracking import Tracker

if TYPE_CHECKING:
    from catsim.scenario import Scenario

__all__ = [
    "ActuatorSummary",
    "ProgressCallback",
    "SelectionResult",
    "select",
]

ProgressCallback = Callable[[int, int], Any]  # (n_actuators, branches finished)


# --------------------------------------------------------------------------- the walk


@dataclass
class _Context:
    """Everything a worker needs to build trackers; sent to each worker once."""

    scenario: Scenario
    optimizer: str
    optimizer_options: dict[str, Any]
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
        """The tracker of branch index ``branch`` with ``n`` actuators, built once.

        Every count shares the branch's :class:`Centerline`, hence its extended path.
        """
        key = (n, branch)
        if key not in self.trackers:
            branches = self.scenario.vessel.branches
            if not self.centerlines:
                self.centerlines = [Centerline(b.points) for b in branches]
            self.trackers[key] = Tracker.from_scenario(
                self.scenario,
                n,
                branches[branch],
                create_optimizer(self.optimizer, self.optimizer_options),
                seed=self.seed,
                max_evaluations=self.max_evaluations,
                centerline=self.centerlines[branch],
            )
        return self.trackers[key]


@dataclass
class _GroupOutcome:
    """The steps a group of branches ran together, and its subgroups."""

    n: int
    group: tuple[int, ...]
    records: list[StepRecord]
    failure: StepFailure | None
    state: TrackState
    children: list[tuple[int, ...]]
    solved: list[_GroupOutcome] = field(default_factory=list)  # children solved in the same task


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


def _run_group(
    ctx: _Context, n: int, group: tuple[int, ...], state: TrackState | None, depth_first: bool
) -> _GroupOutcome:
    rep = ctx.tracker(n, group[0])
    state = rep.initial_state() if state is None else state
    records: list[StepRecord] = []
    failure: StepFailure | None = None
    points = [b.points for b in ctx.scenario.vessel.branches]
    if len(group) == 1:
        alone, state = rep.run(state)
        return _GroupOutcome(n, group, alone.steps, alone.failure, state, [])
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
    result = _GroupOutcome(n, group, records, failure, state, children)
    if depth_first and children:
        result.solved = [_run_group(ctx, n, child, state, True) for child in children]
        result.children = []
    return result


_WORKER_CONTEXT: _Context | None = None


def _init_worker(ctx: _Context) -> None:
    global _WORKER_CONTEXT
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and stops us
    _WORKER_CONTEXT = ctx


def _worker_task(
    n: int, group: tuple[int, ...], state: TrackState | None, depth_first: bool
) -> _GroupOutcome:
    assert _WORKER_CONTEXT is not None
    return _run_group(_WORKER_CONTEXT, n, group, state, depth_first)


class _Assembler:
    """Collects group outcomes into per-branch tracks, in any arrival order."""

    def __init__(
        self, result: SelectionResult, n_targets: list[int], on_progress: ProgressCallback | None
    ) -> None:
        self.result = result
        self.n_targets = n_targets
        self.on_progress = on_progress
        self.prefix: dict[tuple[int, tuple[int, ...]], tuple[list[StepRecord], list[float]]] = {}

    def add(self, out: _GroupOutcome, inherited: tuple[list[StepRecord], list[float]]) -> None:
        records = inherited[0] + out.records
        # Time share of each step of this group: split among the branches sharing it.
        share = inherited[1] + [r.time_s / len(out.group) for r in out.records]
        if out.failure is not None:
            share.append(out.failure.time_s / len(out.group))
        self.result.steps_solved[out.n] = (
            self.result.steps_solved.get(out.n, 0) + len(out.records) + (out.failure is not None)
        )
        if out.failure is not None or (not out.children and not out.solved):
            ids = self.result.branch_ids
            tracks = self.result.tracks.setdefault(out.n, {})
            shares = self.result.time_share_s.setdefault(out.n, {})
            for b in out.group:
                tracks[ids[b]] = TrackResult(
                    ids[b], out.n, self.n_targets[b], list(records), out.failure
                )
                shares[ids[b]] = float(sum(share))
            if self.on_progress is not None:
                self.on_progress(out.n, len(out.group))
            return
        for child in out.children:
            self.prefix[(out.n, child)] = (records, share)
        for sub in out.solved:
            self.add(sub, (records, share))


def select(
    scenario: Scenario,
    actuator_counts: Sequence[int] | None = None,
    optimizer: str | None = None,
    optimizer_options: dict[str, Any] | None = None,
    seed: int | None = None,
    workers: int | None = None,
    shared_prefixes: bool = True,
    max_evaluations: int | None = None,
    on_progress: ProgressCallback | None = None,
) -> SelectionResult:
    """Track every branch of ``scenario.vessel`` for each actuator count.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario (its catheter, vessel, tracking settings, optimiser, seed).
    actuator_counts : sequence of int, optional
        Default: the scenario's range.
    optimizer, optimizer_options, seed : optional
        Override the scenario's optimiser name, options (merged) and seed.
    workers : int, optional
        Worker processes, default the number of cores; 1 runs in this process.
    shared_prefixes : bool
        Track the tree depth-first with shared prefixes (default), or each
        branch alone. Both give identical per-branch results.
    on_progress : callable, optional
        Called as ``on_progress(n, k)`` when k more branches of count n are final.

    Returns
    -------
    SelectionResult
        Complete unless interrupted (Ctrl-C), in which case ``complete`` is False
        and only the finished branches are present.
    """
    counts = tuple(int(n) for n in (actuator_counts or scenario.catheter.actuator_counts))
    opt_name = optimizer or scenario.optimizer.name
    options = {**dict(scenario.optimizer.options), **(optimizer_options or {})}
    create_optimizer(opt_name, options)  # fail fast on a bad name or option, in this process
    run_seed = scenario.seed if seed is None else int(seed)
    n_workers = max(1, int(workers if workers is not None else (os.cpu_count() or 1)))
    result = SelectionResult(
        scenario, opt_name, options, run_seed, counts, shared_prefixes, n_workers
    )
    ctx = _Context(scenario, opt_name, options, run_seed, max_evaluations)
    branches = scenario.vessel.branches
    # The number of targets of a branch depends on its geometry and spacing, not on n.
    n_targets = [ctx.tracker(counts[0], b).n_targets for b in range(len(branches))]
    assembler = _Assembler(result, n_targets, on_progress)

    if shared_prefixes:
        roots = [(n, tuple(range(len(branches)))) for n in counts]
    else:
        roots = [(n, (b,)) for n in counts for b in range(len(branches))]
    # Groups at most this large are solved depth-first in one task.
    small = max(1, len(branches) // (4 * n_workers))
    started = time.perf_counter()
    try:
        if n_workers == 1:
            _run_serial(ctx, roots, assembler)
        else:
            _run_pool(ctx, roots, small, n_workers, assembler)
    except KeyboardInterrupt:
        result.complete = False
    result.wall_time_s = time.perf_counter() - started
    if any(len(result.tracks.get(n, {})) < len(branches) for n in counts):
        result.complete = False
    return result


def _run_serial(
    ctx: _Context, roots: list[tuple[int, tuple[int, ...]]], assembler: _Assembler
) -> None:
    """Depth-first in this process, one group at a time, so that an interrupt
    keeps every branch finished so far."""
    todo: list[tuple[int, tuple[int, ...], TrackState | None]] = [
        (n, g, None) for n, g in reversed(roots)
    ]
    while todo:
        n, group, state = todo.pop()
        out = _run_group(ctx, n, group, state, depth_first=False)
        assembler.add(out, assembler.prefix.pop((n, group), ([], [])))
        todo.extend((n, child, out.state) for child in reversed(out.children))


def _run_pool(
    ctx: _Context,
    roots: list[tuple[int, tuple[int, ...]]],
    small: int,
    n_workers: int,
    assembler: _Assembler,
) -> None:
    pool = ProcessPoolExecutor(max_workers=n_workers, initializer=_init_worker, initargs=(ctx,))
    pending: dict[Future[_GroupOutcome], tuple[int, tuple[int, ...]]] = {}

    def submit(n: int, group: tuple[int, ...], state: TrackState | None) -> None:
        fut = pool.submit(_worker_task, n, group, state, len(group) <= small)
        pending[fut] = (n, group)

    try:
        for n, group in roots:
            submit(n, group, None)
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                n, group = pending.pop(fut)
                out = fut.result()
                inherited = assembler.prefix.pop((n, group), ([], []))
                assembler.add(out, inherited)
                for child in out.children:
                    submit(n, child, out.state)
    except BaseException:
        # Ctrl-C or a failing task: stop the workers now rather than after their queue.
        processes = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in processes:
            proc.terminate()
        raise
    pool.shutdown(wait=True)
