"""Actuator selection over a vessel tree (method.md section 5).

For each design -- an actuator count n with a bending pattern (method.md section
7; planar only unless patterns are given) -- every branch of the vessel is
tracked; the selected design is the simplest that completes 100 % of the
branches: the smallest n, and among equal counts the pattern with the lowest mean
discrepancy (:func:`~catsim.planning.designs.simplest_design`). The tree is walked
as groups of branches that share their steps (:mod:`catsim.planning.walk`); the
groups run in this process or on a pool of workers (:mod:`catsim.planning.runners`).
Results do not depend on the number of workers or on completion order.

Monotone by construction (:mod:`catsim.planning.monotone`). A design with twice the
sections of another of the run (halving its sections, directions repeated
pairwise) runs after it: the smaller design's final plans, mapped, are its per-step
hints, and each branch keeps the better of its own search and the mapped plan
(success first, then discrepancy), so it tracks every branch the smaller one does.
A design starts as soon as its source is final (:meth:`SelectionRun.chained_roots`,
one pool for the whole run), or, driven stage by stage (a sweep), after the stage of
its source; either way every number of a design depends only on its source's final
plans, so shared prefixes, workers, completion order and resumed runs give the same
results. On a pool, the replay of a source's plans runs in this process while the
design's search runs (:attr:`Assembler.background`). With slsqp (by default) each
branch a design fails near its end is re-planned over its last steps
(:mod:`catsim.planning.rescue`; on a pool mostly as background work while the workers
run), and with ``plan="beam:K"`` each branch a design still fails is planned again with
look-ahead (:mod:`catsim.planning.beam`), before the design is final.

Durability. Each finished unit of work (a :class:`~catsim.planning.walk.GroupOutcome`)
is handed to ``on_unit`` before anything is reported, so that a caller can store
it; ``finished`` gives such outcomes back to a new run, which replays them instead
of computing them again: a resumed run ends with the same numbers.

One selection is a :class:`SelectionRun` (designs, stages, assembler, impassable
branches); :func:`select` runs one with one runner, a sweep (:mod:`catsim.sweep.run`)
drives many on one cluster. (Over 400 lines for that reason: the run, its stages and
the assembler are one concept, shared by ``select`` and the sweep.)
"""

from __future__ import annotations

import functools
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from catsim._checks import flag, integer, optional_integer
from catsim.optimizers import OptimizerChoice, resolve_optimizer
from catsim.planning.beam import GREEDY, BeamPlan, look_ahead, parse_plan
from catsim.planning.designs import (
    Design,
    check_buildable,
    check_patterns,
    design_directions,
    run_designs,
    scenario_patterns,
)
from catsim.planning.monotone import (
    better,
    embeddings,
    mapped_hints,
    mapped_plans,
    source_label,
    stages,
)
from catsim.planning.process_guard import Terminated
from catsim.planning.records import (
    ActuatorSummary,
    Impassable,
    SelectionResult,
    StepFailure,
    StepRecord,
    TrackResult,
)
from catsim.planning.rescue import RescuePlan, Rescuer, rescue_plan
from catsim.planning.runners import WorkerLostError, run_dask, run_pool, run_serial
from catsim.planning.walk import GroupOutcome, Task, WalkContext, unit_key

if TYPE_CHECKING:
    from catsim.scenario import Scenario

__all__ = [
    "ActuatorSummary",
    "GroupOutcome",
    "ProgressCallback",
    "SelectionResult",
    "SelectionRun",
    "StageRunner",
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
        clearance: str = "fixed",
    ) -> None:
        self.result = result
        self.clearance = clearance
        self.directions = directions or {}
        self.n_targets = n_targets
        self.on_progress = on_progress
        self.on_unit = on_unit
        self.finished = finished
        self.prefix: dict[tuple[int, tuple[int, ...]], tuple[list[StepRecord], list[float]]] = {}
        #: Called with a design once every branch of it is tracked; returns the root
        #: tasks that this opens (the designs that embed it), run with the same runner.
        self.on_design_done: Callable[[Design], list[Task]] | None = None
        #: Per design, how many designs wait on it in a chain (a pool starts the
        #: highest first: the critical path); 0 if absent.
        self.priority: dict[Design, int] = {}
        #: Work of this process that may run while the workers are busy (a pool
        #: runner calls them while it waits; whatever is left runs when needed).
        #: None of it changes a number, only when it is computed.
        self.background: list[Callable[[], Any]] = []
        #: Called with a design and a group when the group's branches failed (their
        #: tracks recorded): e.g. to queue their rescue as background work.
        self.on_failure: Callable[[Design, tuple[int, ...]], Any] | None = None

    def replay(self, n: int, group: tuple[int, ...]) -> GroupOutcome | None:
        """The outcome of an earlier run for this unit, if it finished there."""
        return self.finished.get(unit_key(n, group))

    def accept(self, out: GroupOutcome, *, computed: bool) -> list[Task]:
        """Take a finished unit (handed to ``on_unit`` first when this run computed
        it, so that it is durable before it is reported); return the tasks it opens."""
        if computed and self.on_unit is not None:
            self.on_unit(out)
        self.add(out, self.prefix.pop((out.n, out.group), ([], [])))
        opened = [(out.n, child, out.state) for child in out.children]
        if self.on_design_done is not None and self.design_done(out.n):
            opened.extend(self.on_design_done(Design(out.n)))
        return opened

    def design_done(self, n: int) -> bool:
        """Whether every branch of design ``n`` has its track."""
        return len(self.result.tracks.get(n, {})) == len(self.n_targets)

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
                    clearance=self.clearance,
                )
                shares[ids[b]] = float(sum(share))
            if out.failure is not None and self.on_failure is not None:
                self.on_failure(design, out.group)
            if self.on_progress is not None:
                self.on_progress(out.n, len(out.group))
            return
        for child in out.children:
            self.prefix[(out.n, child)] = (records, share)
        for sub in out.solved:
            self.add(sub, (records, share))

    def impassable(self, designs: Sequence[Design], blocked: Mapping[int, Impassable]) -> None:
        """Record the branches too narrow for the catheter as failed, untracked."""
        ids = self.result.branch_ids
        for d in designs:
            design = Design(d)
            for b, part in blocked.items():
                self.result.tracks.setdefault(d, {})[ids[b]] = TrackResult(
                    ids[b],
                    int(design),
                    self.n_targets[b],
                    [],
                    StepFailure.from_impassable(part),
                    pattern=design.pattern,
                    bending_directions_deg=self.directions.get(design, ()),
                    clearance=self.clearance,
                )
                self.result.time_share_s.setdefault(d, {})[ids[b]] = 0.0
            if blocked and self.on_progress is not None:
                self.on_progress(d, len(blocked))


def impassable_branches(scenario: Scenario, last_targets: Sequence[float]) -> dict[int, Impassable]:
    """Branches (by index) where the lumen radius rho <= r + m somewhere on the path to
    their last target (method.md section 8), with the first such run; empty unless
    the body constraint is the lumen clearance.

    ``last_targets`` are the arc lengths (cm) of each branch's last target.
    """
    from catsim.vessels.network_vessel import impassable_parts

    if not scenario.uses_lumen:
        return {}
    r, m = scenario.catheter.radius_cm, scenario.tracking.wall_margin_cm
    index = {b.id: k for k, b in enumerate(scenario.vessel.branches)}
    out: dict[int, Impassable] = {}
    for part in impassable_parts(scenario.vessel, r, m):
        k = index[part.branch]
        if k in out or part.start_cm > last_targets[k]:
            continue  # a later run, or one past the last target
        out[k] = Impassable(part.start_cm, part.end_cm, part.at_cm, part.radius_cm, r + m)
    # rho is linear between vertices: it may fall to r + m between the last vertex
    # before the last target and the target itself.
    for k, b in enumerate(scenario.vessel.branches):
        if k in out or b.radius_cm is None:
            continue
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(b.points, axis=0), axis=1))])
        at = float(last_targets[k])
        rho = float(np.interp(at, s, b.radius_cm))
        if rho <= r + m:
            out[k] = Impassable(at, at, at, rho, r + m)
    return out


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


#: Runs a stage's root tasks: ``runner(ctx, roots, small, assembler)`` (for example
#: :func:`~catsim.planning.runners.run_serial` wrapped, or a pool or a Dask cluster).
StageRunner = Callable[[WalkContext, list[Task], int, Assembler], Any]


class SelectionRun:
    """One selection, as stages of root tasks that any runner can execute.

    Built from the arguments of :func:`select` (see there; ``scheduler`` excepted:
    the caller chooses the runner). It knows the run's designs, their stages
    (:func:`~catsim.planning.monotone.stages`), the assembler that collects the
    outcomes, the impassable branches (recorded as failed when it is built) and
    the context the workers build their trackers from. Drive it stage by stage::

        for k in range(len(run.stages)):
            runner(run.ctx, run.roots(k), run.small, run.assembler)
            run.finish_stage(k)
        result = run.finish()

    :meth:`roots` hands stage k its hints (the mapped plans of stage k - 1);
    :meth:`finish_stage` keeps the better of each branch's search and mapped plan
    and plans failed branches with look-ahead. A sweep drives many runs' stage k on
    one cluster at once, then stage k + 1. :func:`select` instead runs without
    barriers (``run(runner, chained=True)``, :meth:`chained_roots`): one runner
    call, each design opened by the assembler as soon as its source is final; the
    numbers are the same.
    """

    def __init__(
        self,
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
        plan: str | BeamPlan | None = None,
        rescue: bool | RescuePlan | None = None,
    ) -> None:
        counts = _check_counts(actuator_counts, scenario)
        self.beam = parse_plan(plan, "plan")
        names = check_patterns(
            scenario_patterns(scenario.catheter) if patterns is None else patterns, "patterns"
        )
        designs = list(run_designs(scenario.catheter, counts, names))
        check_buildable(scenario.catheter, designs)  # before any work: never a planar stand-in
        directions = {d: design_directions(scenario.catheter, d) for d in designs}
        seed = optional_integer(seed, "seed", 0, 2**63 - 1)
        workers = optional_integer(workers, "workers", 1)
        max_evaluations = optional_integer(max_evaluations, "max_evaluations", 1)
        self.shared_prefixes = flag(shared_prefixes, "shared_prefixes")
        if isinstance(optimizer, OptimizerChoice):
            choice = optimizer
        else:  # validated once, here, in this process: a bad name or option fails fast
            options = {**dict(scenario.optimizer.options), **(optimizer_options or {})}
            choice = resolve_optimizer(optimizer or scenario.optimizer.name, options)
        run_seed = scenario.seed if seed is None else int(seed)
        #: The near-miss rescue (:mod:`catsim.planning.rescue`): by default on with slsqp.
        self.rescue = rescue_plan(rescue, choice.name)
        #: Worker processes the run is sized for (default the number of cores).
        self.n_workers = max(1, int(workers if workers is not None else (os.cpu_count() or 1)))
        self.designs = designs
        self.result = SelectionResult(
            scenario,
            choice.name,
            dict(choice.options),
            run_seed,
            counts,
            self.shared_prefixes,
            self.n_workers,
            patterns=names,
            designs=tuple(designs),
        )
        self.ctx = WalkContext(scenario, choice, run_seed, max_evaluations)
        branches = scenario.vessel.branches
        # The number of targets of a branch depends on its geometry and spacing, not on
        # the design; building the first design's trackers also checks that it can run.
        trackers = [self.ctx.tracker(designs[0], b) for b in range(len(branches))]
        n_targets = [t.n_targets for t in trackers]
        clearance = "lumen" if scenario.uses_lumen else "fixed"
        self.assembler = Assembler(
            self.result, n_targets, on_progress, on_unit, finished or {}, directions, clearance
        )
        # Branches too narrow for the catheter fail without tracking (method.md section 8).
        self.blocked = impassable_branches(scenario, [float(t.targets[-1]) for t in trackers])
        self.assembler.impassable(designs, self.blocked)
        self.passable = tuple(b for b in range(len(branches)) if b not in self.blocked)
        self.sources = embeddings(scenario.catheter, designs)
        self.result.embedded = dict(self.sources)
        self.result.plan = GREEDY if self.beam is None else self.beam.label
        #: The designs in stages: a design that embeds a smaller one runs after it.
        self.stages = stages(designs, self.sources)
        #: Groups at most this large are solved depth-first in one task.
        self.small = max(1, len(branches) // (4 * self.n_workers))
        self._started: float | None = None
        #: Per embedding design, its source's plans replayed on it (and their times),
        #: once the source is final: computed while the design's search runs.
        self._replays: dict[Design, tuple[dict[int, TrackResult], dict[int, float]]] = {}
        self._final: set[Design] = set()  # designs finished (their replay is used up)
        self.rescuer = (
            None
            if self.rescue is None
            else Rescuer(self.ctx, self.result, self.rescue, self.passable)
        )
        if self.rescuer is not None:
            self.assembler.on_failure = self._rescue_early

    def roots(self, k: int) -> list[Task]:
        """The root tasks of stage ``k``, its hints handed over first (in ``ctx``)."""
        if self._started is None:
            self._started = time.perf_counter()
        stage = self.stages[k]
        _hand_hints(self.ctx, self.result, stage, self.sources)
        if not self.passable:
            return []
        if self.shared_prefixes:
            return [(d, self.passable, None) for d in stage]
        return [(d, (b,), None) for d in stage for b in self.passable]

    def finish_stage(self, k: int) -> None:
        """After stage ``k`` ran: the better of search and mapped plan, then look-ahead."""
        for d in self.stages[k]:
            self._finish_design(d)

    def _finish_design(self, d: Design) -> None:
        """Design ``d`` is tracked: make it final (better of search and mapped plan,
        then look-ahead), so that the designs embedding it can take its plans."""
        _keep_better(self.ctx, self.result, [d], self.sources, self._replays)
        self._replays.pop(d, None)
        self._final.add(d)
        if self.rescuer is not None:
            self.rescuer.finish(d)
        if self.beam is not None:
            _look_ahead(self.ctx, self.result, [d], self.beam, self.passable)

    def _rescue_early(self, d: Design, group: tuple[int, ...]) -> None:
        """Queue the rescue of a failed group as background work, unless the mapped plan
        of the source, a success there, will be the branch's plan anyway."""
        rescuer = self.rescuer
        assert rescuer is not None
        source = self.result.tracks.get(self.sources[d], {}) if d in self.sources else {}
        ids = self.result.branch_ids
        for b in group:  # one branch per item: this process answers the pool between them
            if not (ids[b] in source and source[ids[b]].success):
                self.assembler.background.append(functools.partial(rescuer.early, d, (b,)))

    def _design_roots(self, d: Design) -> list[Task]:
        """The root tasks of design ``d`` (its hints handed over first); if it has
        none to run (every branch impassable), it is final now: then the roots of
        the designs it opens."""
        _hand_hints(self.ctx, self.result, [d], self.sources)
        if d in self.sources:  # the replay of its source's plans: while its search runs
            self.assembler.background.append(lambda: self._replay(d))
        if self.passable:
            if self.shared_prefixes:
                return [(d, self.passable, None)]
            return [(d, (b,), None) for b in self.passable]
        return self._design_final(d)

    def _replay(self, d: Design) -> None:
        """Replay the final plans of ``d``'s source on ``d`` (:func:`_replay_source`)."""
        if d not in self._replays and d not in self._final:  # else done, or no longer needed
            self._replays[d] = _replay_source(self.ctx, self.result, d, self.sources)

    def _design_final(self, d: Design) -> list[Task]:
        """Design ``d`` is tracked: finish it and open the designs that embed it."""
        self._finish_design(d)
        out: list[Task] = []
        for e in self.designs:
            if self.sources.get(e) == d:
                out.extend(self._design_roots(e))
        return out

    def chained_roots(self) -> list[Task]:
        """The roots of a run without stage barriers: the designs that embed none, and
        the assembler set to open each embedding design as soon as its source is
        final (run them all with one runner, then :meth:`finish`). Every number is
        the one the stage-by-stage run gives: a design still starts from its
        source's final plans, only no longer waits for the rest of the stage."""
        if self._started is None:
            self._started = time.perf_counter()
        self.assembler.on_design_done = self._design_final
        self.assembler.priority = _chain_heights(self.designs, self.sources)
        roots: list[Task] = []
        for d in self.stages[0] if self.stages else []:
            roots.extend(self._design_roots(d))
        return roots

    def finish(self) -> SelectionResult:
        """The result: its wall time set, ``complete`` False if a branch is missing."""
        result = self.result
        if self._started is not None:
            result.wall_time_s = time.perf_counter() - self._started
        n_branches = len(result.scenario.vessel.branches)
        if any(len(result.tracks.get(d, {})) < n_branches for d in self.designs):
            result.complete = False
        return result

    def run(self, runner: StageRunner, chained: bool = False) -> SelectionResult:
        """Every stage with ``runner``; an interrupt or a lost worker keeps what finished.

        ``chained``: one call of ``runner`` for the whole run (:meth:`chained_roots`),
        for a runner that runs every task the assembler opens; else stage by stage.
        """
        try:
            if chained:
                runner(self.ctx, self.chained_roots(), self.small, self.assembler)
            else:
                for k in range(len(self.stages)):
                    runner(self.ctx, self.roots(k), self.small, self.assembler)
                    self.finish_stage(k)
        except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM: keep what is finished
            self.result.complete = False
            self.result.stopped_by = "SIGTERM" if isinstance(exc, Terminated) else "SIGINT"
        except WorkerLostError as exc:
            self.result.complete = False
            self.result.stopped_by = str(exc)
        return self.finish()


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
    scheduler: Any = None,
    plan: str | BeamPlan | None = None,
    rescue: bool | RescuePlan | None = None,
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
    scheduler : str or distributed.Client, optional
        Run the units on this Dask cluster (a scheduler address or a client)
        instead of a local pool; ``workers`` then only sizes the units.
    plan : str, optional
        ``"greedy"`` (default) or ``"beam:K"`` / ``"beam:K:B"``: plan every branch
        that the greedy walk fails again with look-ahead (:mod:`catsim.planning.beam`).
    rescue : bool or RescuePlan, optional
        Re-plan the last steps of every branch that a design fails near its end
        (:mod:`catsim.planning.rescue`; the plan's ``plan_source`` names the attempt).
        Default: on with the ``slsqp`` optimiser, off with the others.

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
    run = SelectionRun(
        scenario,
        actuator_counts,
        optimizer,
        optimizer_options,
        seed,
        workers,
        shared_prefixes,
        max_evaluations,
        on_progress,
        on_unit,
        finished,
        patterns,
        plan,
        rescue,
    )
    n_workers = run.n_workers

    def runner(ctx: WalkContext, roots: list[Task], small: int, assembler: Assembler) -> None:
        if scheduler is not None:
            run_dask(ctx, roots, small, scheduler, assembler)
        elif n_workers == 1:
            run_serial(ctx, roots, assembler)
        else:
            run_pool(ctx, roots, small, n_workers, assembler)

    # A local runner runs every task the assembler opens: one pool (or this process)
    # for the whole run, each design started as soon as its source is final. A Dask
    # cluster gets the run stage by stage (its contexts are sent per call).
    return run.run(runner, chained=scheduler is None)


def _chain_heights(
    designs: Sequence[Design], sources: Mapping[Design, Design]
) -> dict[Design, int]:
    """Per design, the length of the longest chain of designs that embed it in turn
    (4 embeds 2 embeds 1: 1 -> 2, 2 -> 1, 4 -> 0)."""
    height = dict.fromkeys(designs, 0)
    for d in designs:
        k, src = 1, sources.get(d)
        while src is not None:
            height[src] = max(height[src], k)
            k, src = k + 1, sources.get(src)
    return height


def _hand_hints(
    ctx: WalkContext,
    result: SelectionResult,
    stage: Sequence[Design],
    sources: Mapping[Design, Design],
) -> None:
    """Give every design of ``stage`` that embeds a smaller one that design's final
    plans, mapped, as per-step hints (in ``ctx``, hence in every worker)."""
    ids = result.branch_ids
    for d in stage:
        if d not in sources:
            continue
        done = result.tracks.get(sources[d], {})
        # Every branch of a design has actions of one width (n + 1, + 1 with roll):
        # one tracker tells it, the others are built only where they are used.
        width = int(ctx.tracker(d, 0).motion.n_variables)
        for b, branch in enumerate(ids):
            if branch in done:
                key = (Design(d), b)
                ctx.hints[key] = mapped_hints(done[branch], width=width)
                if key in ctx.trackers:
                    ctx.trackers[key].hint_actions = ctx.hints[key]


def _replay_source(
    ctx: WalkContext, result: SelectionResult, d: Design, sources: Mapping[Design, Design]
) -> tuple[dict[int, TrackResult], dict[int, float]]:
    """The successful final plans of ``d``'s source replayed on ``d`` (its hints, handed
    over by :func:`_hand_hints`), shared prefixes once (:func:`mapped_plans`): the
    plans and time shares by branch index. Depends only on the source's final plans."""
    ids = result.branch_ids
    done = result.tracks.get(sources[d], {})
    replayed = [b for b, branch in enumerate(ids) if branch in done and done[branch].success]
    return mapped_plans(ctx, d, replayed, source_label(sources[d]))


def _keep_better(
    ctx: WalkContext,
    result: SelectionResult,
    stage: Sequence[Design],
    sources: Mapping[Design, Design],
    replays: Mapping[Design, tuple[dict[int, TrackResult], dict[int, float]]] | None = None,
) -> None:
    """For each branch of an embedding design, keep the better of its own search and
    the smaller design's successful plan replayed on it (success first, then
    discrepancy): then it tracks every branch the smaller design tracks. ``replays``:
    the replays already computed (:func:`_replay_source`), by design."""
    ids = result.branch_ids
    for d in stage:
        if d not in sources:
            continue
        mine = result.tracks.get(d, {})
        shares = result.time_share_s.setdefault(d, {})
        found = (replays or {}).get(d)
        plans, times = _replay_source(ctx, result, d, sources) if found is None else found
        for b, plan in plans.items():
            branch = ids[b]
            if branch not in mine:  # not tracked (a run stopped early)
                continue
            shares[branch] = shares.get(branch, 0.0) + times[b]
            mine[branch] = better(mine[branch], plan)


def _look_ahead(
    ctx: WalkContext,
    result: SelectionResult,
    stage: Sequence[Design],
    beam: BeamPlan,
    passable: Sequence[int],
) -> None:
    """Plan every passable branch of ``stage`` that its design fails again with
    look-ahead; keep the plan when it tracks the branch, and record the branch."""
    ids = result.branch_ids
    for d in stage:
        mine = result.tracks.get(d, {})
        shares = result.time_share_s.setdefault(d, {})
        rescued = result.look_ahead.setdefault(d, [])
        for b, branch in enumerate(ids):
            track = mine.get(branch)
            if track is None or track.success or b not in passable:
                continue
            started = time.perf_counter()
            found = look_ahead(ctx.tracker(d, b), track, beam)
            shares[branch] = shares.get(branch, 0.0) + time.perf_counter() - started
            if found is not None:
                mine[branch] = found
                rescued.append(branch)
