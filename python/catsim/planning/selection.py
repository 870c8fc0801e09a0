"""Actuator selection over a vessel tree (method.md section 5).

For each design -- an actuator count n with a bending pattern (method.md section
7; planar only unless patterns are given) -- every branch of the vessel is
tracked; the selected design is the simplest that completes 100 % of the
branches: the smallest n, and among equal counts the pattern with the lowest mean
discrepancy (:func:`~catsim.planning.designs.simplest_design`). The tree is walked
as groups of branches that share their steps (:mod:`catsim.planning.walk`); the
groups run in this process or on a pool of workers (:mod:`catsim.planning.runners`).
Results do not depend on the number of workers or on completion order.

Durability. Each finished unit of work (a :class:`~catsim.planning.walk.GroupOutcome`)
is handed to ``on_unit`` before anything is reported, so that a caller can store
it; ``finished`` gives such outcomes back to a new run, which replays them instead
of computing them again: a resumed run ends with the same numbers.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

from catsim._checks import flag, integer, optional_integer
from catsim.optimizers import OptimizerChoice, resolve_optimizer
from catsim.planning.designs import (
    Design,
    check_buildable,
    check_patterns,
    design_directions,
    run_designs,
    scenario_patterns,
)
from catsim.planning.process_guard import Terminated
from catsim.planning.records import ActuatorSummary, SelectionResult, StepRecord, TrackResult
from catsim.planning.runners import WorkerLostError, run_pool, run_serial
from catsim.planning.walk import GroupOutcome, Task, WalkContext, unit_key

if TYPE_CHECKING:
    from catsim.scenario import Scenario

__all__ = [
    "ActuatorSummary",
    "GroupOutcome",
    "ProgressCallback",
    "SelectionResult",
    "WorkerLostError",
    "select",
    "unit_key",
]

ProgressCallback = Callable[[int, int], Any]  # (n_actuators, branches finished)


class Assembler:
    """Collects group outcomes into per-branch tracks, in any arrival order."""

    def __init__(
        self,
        result: SelectionResult,
        n_targets: list[int],
        on_progress: ProgressCallback | None,
        on_unit: Callable[[GroupOutcome], Any] | None,
        finished: Mapping[str, GroupOutcome],
        directions: Mapping[Design, tuple[float, ...]] | None = None,
    ) -> None:
        self.result = result
        self.directions = directions or {}
        self.n_targets = n_targets
        self.on_progress = on_progress
        self.on_unit = on_unit
        self.finished = finished
        self.prefix: dict[tuple[int, tuple[int, ...]], tuple[list[StepRecord], list[float]]] = {}

    def replay(self, n: int, group: tuple[int, ...]) -> GroupOutcome | None:
        """The outcome of an earlier run for this unit, if it finished there."""
        return self.finished.get(unit_key(n, group))

    def accept(self, out: GroupOutcome, *, computed: bool) -> list[Task]:
        """Take a finished unit (handed to ``on_unit`` first when this run computed
        it, so that it is durable before it is reported); return the tasks it opens."""
        if computed and self.on_unit is not None:
            self.on_unit(out)
        self.add(out, self.prefix.pop((out.n, out.group), ([], [])))
        return [(out.n, child, out.state) for child in out.children]

    def add(self, out: GroupOutcome, inherited: tuple[list[StepRecord], list[float]]) -> None:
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
            design = Design(out.n)
            for b in out.group:
                tracks[ids[b]] = TrackResult(
                    ids[b],
                    int(design),
                    self.n_targets[b],
                    list(records),
                    out.failure,
                    pattern=design.pattern,
                    bending_directions_deg=self.directions.get(design, ()),
                )
                shares[ids[b]] = float(sum(share))
            if self.on_progress is not None:
                self.on_progress(out.n, len(out.group))
            return
        for child in out.children:
            self.prefix[(out.n, child)] = (records, share)
        for sub in out.solved:
            self.add(sub, (records, share))


def _check_counts(actuator_counts: Sequence[int] | None, scenario: Scenario) -> tuple[int, ...]:
    """The actuator counts of a run: the scenario's, or integers from 1 to MAX_ACTUATORS."""
    from catsim.scenario.spec import MAX_ACTUATORS

    if actuator_counts is None:
        return tuple(int(n) for n in scenario.catheter.actuator_counts)
    if isinstance(actuator_counts, (str, bytes)) or not isinstance(actuator_counts, Iterable):
        raise TypeError(
            f"actuator_counts must be a sequence of integers, got "
            f"{type(actuator_counts).__name__} {actuator_counts!r}"
        )
    counts = tuple(
        integer(n, f"actuator_counts[{i}]", 1, MAX_ACTUATORS) for i, n in enumerate(actuator_counts)
    )
    if not counts:
        raise ValueError("actuator_counts must not be empty (None: the scenario's counts)")
    return counts


def select(
    scenario: Scenario,
    actuator_counts: Sequence[int] | None = None,
    optimizer: str | OptimizerChoice | None = None,
    optimizer_options: dict[str, Any] | None = None,
    seed: int | None = None,
    workers: int | None = None,
    shared_prefixes: bool = True,
    max_evaluations: int | None = None,
    on_progress: ProgressCallback | None = None,
    on_unit: Callable[[GroupOutcome], Any] | None = None,
    finished: Mapping[str, GroupOutcome] | None = None,
    patterns: Sequence[str] | None = None,
) -> SelectionResult:
    """Track every branch of ``scenario.vessel`` for each design (count and pattern).

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario (its catheter, vessel, tracking settings, optimiser, seed).
    actuator_counts : sequence of int, optional
        Default: the scenario's range.
    patterns : sequence of str, optional
        Bending patterns (``"planar"``, ``"alternating"``, ``"helical"``), default the
        scenario's ``bending_patterns`` (planar). Each count is tried with each
        pattern, except a count with explicit ``catheter.bending_directions_deg``,
        whose one design is ``"custom"``.
    optimizer, optimizer_options, seed : optional
        Override the scenario's optimiser (a name, or a choice from
        :func:`catsim.optimizers.resolve_optimizer` used as given), its options
        (merged) and seed.
    workers : int, optional
        Worker processes, default the number of cores; 1 runs in this process.
    shared_prefixes : bool
        Track the tree depth-first with shared prefixes (default), or each
        branch alone. Both give identical per-branch results.
    on_progress : callable, optional
        Called as ``on_progress(design, k)`` when k more branches of a design are
        final (the design is the count itself for a planar design).
    on_unit : callable, optional
        Called with every :class:`GroupOutcome` computed by this run, in this
        process, before its branches are reported (store it to make it durable).
    finished : mapping, optional
        Outcomes of an earlier run with the same settings, by :attr:`GroupOutcome.key`:
        replayed instead of computed.

    Returns
    -------
    SelectionResult
        Complete unless stopped early (Ctrl-C, SIGTERM inside
        :func:`~catsim.planning.process_guard.sigterm_as_interrupt`, a worker lost
        twice): then ``complete`` is False, ``stopped_by`` says why, and only the
        finished branches are present.

    Raises
    ------
    TypeError, ValueError
        An argument of the wrong type or range (``actuator_counts`` integers from 1
        to 64, ``seed`` from 0 to 2^63 - 1, ``workers`` and ``max_evaluations`` >= 1),
        naming it; a bad optimiser name or option; an unknown pattern, or a
        non-planar one when this catsim has no 3D model.
    """
    counts = _check_counts(actuator_counts, scenario)
    names = check_patterns(
        scenario_patterns(scenario.catheter) if patterns is None else patterns, "patterns"
    )
    designs = list(run_designs(scenario.catheter, counts, names))
    check_buildable(scenario.catheter, designs)  # before any work: never a planar stand-in
    directions = {d: design_directions(scenario.catheter, d) for d in designs}
    seed = optional_integer(seed, "seed", 0, 2**63 - 1)
    workers = optional_integer(workers, "workers", 1)
    max_evaluations = optional_integer(max_evaluations, "max_evaluations", 1)
    shared_prefixes = flag(shared_prefixes, "shared_prefixes")
    if isinstance(optimizer, OptimizerChoice):
        choice = optimizer
    else:  # validated once, here, in this process: a bad name or option fails fast
        options = {**dict(scenario.optimizer.options), **(optimizer_options or {})}
        choice = resolve_optimizer(optimizer or scenario.optimizer.name, options)
    run_seed = scenario.seed if seed is None else int(seed)
    n_workers = max(1, int(workers if workers is not None else (os.cpu_count() or 1)))
    result = SelectionResult(
        scenario,
        choice.name,
        dict(choice.options),
        run_seed,
        counts,
        shared_prefixes,
        n_workers,
        patterns=names,
        designs=tuple(designs),
    )
    ctx = WalkContext(scenario, choice, run_seed, max_evaluations)
    branches = scenario.vessel.branches
    # The number of targets of a branch depends on its geometry and spacing, not on
    # the design; building the first design's trackers also checks that it can run.
    n_targets = [ctx.tracker(designs[0], b).n_targets for b in range(len(branches))]
    assembler = Assembler(result, n_targets, on_progress, on_unit, finished or {}, directions)

    if shared_prefixes:
        roots: list[Task] = [(d, tuple(range(len(branches))), None) for d in designs]
    else:
        roots = [(d, (b,), None) for d in designs for b in range(len(branches))]
    # Groups at most this large are solved depth-first in one task.
    small = max(1, len(branches) // (4 * n_workers))
    started = time.perf_counter()
    try:
        if n_workers == 1:
            run_serial(ctx, roots, assembler)
        else:
            run_pool(ctx, roots, small, n_workers, assembler)
    except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM: keep what is finished
        result.complete = False
        result.stopped_by = "SIGTERM" if isinstance(exc, Terminated) else "SIGINT"
    except WorkerLostError as exc:
        result.complete = False
        result.stopped_by = str(exc)
    result.wall_time_s = time.perf_counter() - started
    if any(len(result.tracks.get(d, {})) < len(branches) for d in designs):
        result.complete = False
    return result
