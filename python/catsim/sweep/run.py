"""Running a study: every case's selection, its units streamed into one store.

Each case (design, vessel, seed) is a selection over the vessel's branches, walked
as units of work (:mod:`catsim.planning.walk`) by the same runners as ``select``: in
this process (serially), or on a Dask cluster (:mod:`catsim.planning.dask_runner`),
all cases at once. Every finished unit is stored at once (kind ``"unit"``, key
``"<case>/<unit>"``) and, when a case's last stage is done, its summary (kind
``"case"``, :func:`catsim.sweep.summary.case_summary`). A case is a
:class:`~catsim.planning.selection.SelectionRun`, exactly as ``select`` runs it
(monotone stages, impassable branches, bending patterns); on a cluster stage k of
every case runs at once, then stage k + 1. A resumed sweep skips the
cases with a summary and replays the stored units of the others, so it ends with the
same numbers as an uninterrupted one.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from catsim.sweep.summary import case_summary

if TYPE_CHECKING:
    from catsim.io.store import RunStore
    from catsim.sweep.study import Case, Study

__all__ = ["SweepOutcome", "WorkEstimate", "estimate", "run_sweep"]


@dataclass
class SweepOutcome:
    """What a sweep run did: the case summaries (all of them, stored ones included)."""

    summaries: dict[str, dict[str, Any]] = field(default_factory=dict)
    computed_units: int = 0
    replayed_cases: int = 0
    wall_time_s: float = 0.0
    complete: bool = False
    stopped_by: str | None = None


@dataclass(frozen=True)
class WorkEstimate:
    """The size of a study before it runs (``catsim sweep --dry-run``)."""

    cases: int
    selections: int  # cases x actuator counts: the root tasks
    max_units: int  # branch groups, if no branch fails early
    trajectories: int  # (case, count, branch)
    max_steps: int  # step problems if every branch were tracked alone to its end


def _units_bound(points: list[Any], group: tuple[int, ...]) -> int:
    """Units of the shared-prefix walk of ``group`` if none fails (its static split tree)."""
    import numpy as np

    if len(group) == 1:
        return 1
    first = points[group[0]]
    common = min(len(points[b]) for b in group)
    for b in group[1:]:
        k = min(len(first), len(points[b]))
        diff = np.flatnonzero(~np.all(first[:k] == points[b][:k], axis=1))
        common = min(common, int(diff[0]) if diff.size else k)
    buckets: dict[bytes, list[int]] = {}
    for b in group:
        key = points[b][common].tobytes() if common < len(points[b]) else b"end"
        buckets.setdefault(key, []).append(b)
    return 1 + sum(_units_bound(points, tuple(v)) for v in buckets.values())


def estimate(study: Study) -> WorkEstimate:
    """Count the tasks and steps of ``study`` without tracking anything."""
    selections = units = trajectories = steps = 0
    for case in study.cases:
        branches = case.scenario.vessel.branches
        counts = case.scenario.catheter.actuator_counts
        points = [b.points for b in branches]
        per_count = _units_bound(points, tuple(range(len(branches))))
        targets = sum(
            len(case.scenario.tracking.nominal_arc_lengths(_length(b.points))) for b in branches
        )
        selections += len(counts)
        units += per_count * len(counts)
        trajectories += len(branches) * len(counts)
        steps += targets * len(counts)
    return WorkEstimate(len(study.cases), selections, units, trajectories, steps)


def _length(points: Any) -> float:
    import numpy as np

    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


class _CaseRun:
    """One case's selection (:class:`~catsim.planning.selection.SelectionRun`), its
    units streamed into the store under ``"<case>/<unit>"`` and replayed from it."""

    def __init__(
        self, case: Case, store: RunStore, stored_units: dict[str, Any], n_workers: int
    ) -> None:
        from catsim.io.run_units import decode_outcome, encode_outcome
        from catsim.planning.selection import SelectionRun

        self.case = case
        prefix = case.key + "/"
        finished = {
            k.removeprefix(prefix): decode_outcome(v)
            for k, v in stored_units.items()
            if k.startswith(prefix)
        }
        self.computed = 0

        def on_unit(out: Any) -> None:
            store.put("unit", prefix + out.key, encode_outcome(out))
            self.computed += 1

        self.run = SelectionRun(
            case.scenario,
            optimizer=case.optimizer,
            seed=case.seed,
            workers=n_workers,
            on_unit=on_unit,
            finished=finished,
        )

    def summary(self) -> dict[str, Any]:
        """The case summary, once every stage ran."""
        return case_summary(self.case, self.run.finish())


def run_sweep(
    study: Study,
    store: RunStore,
    *,
    client: Any = None,
    on_case: Callable[[str, dict[str, Any]], Any] | None = None,
) -> SweepOutcome:
    """Run the cases of ``study`` not yet summarised in ``store``.

    Parameters
    ----------
    client : distributed.Client, optional
        Run on its cluster; None runs every unit in this process, case after case.
    on_case : callable, optional
        Called as ``on_case(key, summary)`` when a case finishes (after it is stored).

    Returns
    -------
    SweepOutcome
        ``complete`` False when stopped early (``stopped_by``: ``"SIGINT"``,
        ``"SIGTERM"``, or why workers were lost); what finished is in the store.
    """
    from catsim.planning.process_guard import Terminated
    from catsim.planning.runners import WorkerLostError, run_serial

    outcome = SweepOutcome()
    outcome.summaries = dict(store.units("case"))
    outcome.replayed_cases = len(outcome.summaries)
    stored_units = store.units("unit")

    def done(key: str, summary: dict[str, Any]) -> None:
        store.put("case", key, summary)
        outcome.summaries[key] = summary
        if on_case is not None:
            on_case(key, summary)

    todo = [c for c in study.cases if c.key not in outcome.summaries]
    started = time.perf_counter()
    runs: list[_CaseRun] = []
    try:
        if client is None:
            for case in todo:
                run = _CaseRun(case, store, stored_units, 1)
                runs.append(run)
                sel = run.run
                for k in range(len(sel.stages)):
                    run_serial(sel.ctx, sel.roots(k), sel.assembler)
                    sel.finish_stage(k)
                done(case.key, run.summary())
        else:
            from catsim.planning.dask_runner import Job, cluster_size, run_jobs

            size = cluster_size(client)
            runs = [_CaseRun(c, store, stored_units, size) for c in todo]
            # Stage k of every case on the cluster at once, then stage k + 1: a stage's
            # hints are the finished plans of the stage before.
            for k in range(max((len(r.run.stages) for r in runs), default=0)):
                active = [r for r in runs if k < len(r.run.stages)]
                jobs = [
                    Job(r.run.ctx, r.run.roots(k), r.run.small, r.run.assembler) for r in active
                ]
                run_jobs(client, jobs)
                for r in active:
                    r.run.finish_stage(k)
                    if k == len(r.run.stages) - 1:
                        done(r.case.key, r.summary())
    except KeyboardInterrupt as exc:
        outcome.stopped_by = "SIGTERM" if isinstance(exc, Terminated) else "SIGINT"
    except WorkerLostError as exc:
        outcome.stopped_by = str(exc)
    outcome.computed_units = sum(r.computed for r in runs)
    outcome.wall_time_s = time.perf_counter() - started
    outcome.complete = all(c.key in outcome.summaries for c in study.cases)
    return outcome
