"""Running a study: every case's selection, its units streamed into one store.

Each case (design, vessel, seed) is a selection over the vessel's branches, walked
as units of work (:mod:`catsim.planning.walk`) by the same runners as ``select``: in
this process (serially), or on a Dask cluster (:mod:`catsim.planning.dask_runner`),
all cases at once. Every finished unit is stored at once (kind ``"unit"``, key
``"<case>/<unit>"``) and, when a case's last stage is done, its summary (kind
``"case"``, :func:`catsim.sweep.summary.case_summary`). A case is a
:class:`~catsim.planning.selection.SelectionRun`, exactly as ``select`` runs it
(monotone stages, impassable branches, bending patterns); on a cluster stage k of
every case runs at once, then stage k + 1.

With an ``[uncertainty]`` table (:mod:`catsim.sweep.uncertainty`) a case also has
samples: open-loop ones (the nominal plans executed on a perturbed catheter and
vessel, :mod:`catsim.sweep.uncertainty_reading`; cluster tasks, in blocks) and, with
``replanned``, re-planned ones (each a selection of the perturbed scenario, its units
stored as kind ``"replanned_unit"`` under ``"<case>/s<j>/<unit>"``, run on the cluster
in batches). Each finished sample is stored (kinds ``"open_loop"`` and
``"replanned"``, key ``"<case>/s<j>"``) before the case summary that counts them,
so a resumed robustness sweep also computes only what is missing.

(A little over 400 lines: the work estimate, a case's selections and samples, and the
two drivers (serial and cluster) belong together, as what a sweep runs.) A resumed sweep skips the
cases with a summary and replays the stored units of the others, so it ends with the
same numbers as an uninterrupted one.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from catsim.sweep.summary import case_summary, plan_digest

if TYPE_CHECKING:
    from catsim.io.store import RunStore
    from catsim.scenario import Scenario
    from catsim.sweep.study import Case, Study

__all__ = ["SweepOutcome", "WorkEstimate", "estimate", "run_sweep", "sample_key"]

#: Re-planned samples (whole selections) held and run at once, per cluster worker.
REPLANNED_BATCH_PER_WORKER = 8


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
    samples: int = 0  # robustness samples per case ([uncertainty])
    open_loop: int = 0  # open-loop plan executions: samples x trajectories
    replanned: int = 0  # re-planned selections: samples x cases (0 without re-planning)
    replanned_roots: int = 0  # their root tasks: samples x selections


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
        counts = case.scenario.catheter.designs()  # (count, pattern)
        points = [b.points for b in branches]
        per_count = _units_bound(points, tuple(range(len(branches))))
        targets = sum(
            len(case.scenario.tracking.nominal_arc_lengths(_length(b.points))) for b in branches
        )
        selections += len(counts)
        units += per_count * len(counts)
        trajectories += len(branches) * len(counts)
        steps += targets * len(counts)
    spec = study.uncertainty
    if spec is None:
        return WorkEstimate(len(study.cases), selections, units, trajectories, steps)
    again = spec.samples if spec.replanned else 0
    return WorkEstimate(
        len(study.cases),
        selections,
        units,
        trajectories,
        steps,
        spec.samples,
        spec.samples * trajectories,
        again * len(study.cases),
        again * selections,
    )


def _length(points: Any) -> float:
    import numpy as np

    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


class _Selection:
    """One selection of the sweep (a case's nominal one, or a re-planned sample's), its
    units streamed into the store as ``kind`` under ``"<prefix>/<unit>"`` and replayed
    from it."""

    def __init__(
        self,
        case: Case,
        scenario: Scenario,
        store: RunStore,
        stored: dict[str, Any],
        kind: str,
        prefix: str,
        n_workers: int,
    ) -> None:
        """``stored``: this selection's stored units, by unit key (without ``prefix``)."""
        from catsim.io.run_units import decode_outcome, encode_outcome
        from catsim.planning.selection import SelectionRun

        self.case = case
        head = prefix + "/"
        finished = {k: decode_outcome(v) for k, v in stored.items()}
        self.computed = 0

        def on_unit(out: Any) -> None:
            store.put(kind, head + out.key, encode_outcome(out))
            self.computed += 1

        self.run = SelectionRun(
            scenario,
            optimizer=case.optimizer,
            seed=case.seed,
            workers=n_workers,
            on_unit=on_unit,
            finished=finished,
        )


class _CaseWork:
    """Everything a case still needs: its nominal selection, its re-planned samples
    (those not yet stored, built when they run), the open-loop samples; its summary
    when all are in."""

    def __init__(
        self, case: Case, study: Study, store: RunStore, stored: dict[str, Any], size: int
    ) -> None:
        self.case = case
        self.store = store
        self.size = size
        self.spec = study.uncertainty
        head = case.key + "/"
        units = {k[len(head) :]: v for k, v in stored["unit"].items() if k.startswith(head)}
        self.nominal = _Selection(case, case.scenario, store, units, "unit", case.key, size)
        # Stored units of the re-planned samples, by sample: "<case>/s<j>/<unit>".
        self.sample_units: dict[int, dict[str, Any]] = {}
        for k, v in stored["replanned_unit"].items():
            if k.startswith(head + "s"):
                j, _, unit = k[len(head) + 1 :].partition("/")
                self.sample_units.setdefault(int(j), {})[unit] = v
        self.computed = 0  # units of the finished re-planned samples
        mine = [sample_key(case.key, j) for j in range(self.spec.samples if self.spec else 0)]
        self.replanned = {k: stored["replanned"][k] for k in mine if k in stored["replanned"]}
        self.open_loop = {k: stored["open_loop"][k] for k in mine if k in stored["open_loop"]}

    def replan_todo(self) -> list[int]:
        """The re-planned samples not yet stored."""
        if self.spec is None or not self.spec.replanned:
            return []
        keys = [sample_key(self.case.key, j) for j in range(self.spec.samples)]
        return [j for j, k in enumerate(keys) if k not in self.replanned]

    def sample(self, j: int) -> _Selection:
        """The selection of re-planned sample ``j`` (its perturbed scenario)."""
        from catsim.sweep.uncertainty import perturbed_scenario

        assert self.spec is not None
        key = sample_key(self.case.key, j)
        scenario = perturbed_scenario(self.spec, j, self.case.scenario)
        units = self.sample_units.pop(j, {})
        return _Selection(self.case, scenario, self.store, units, "replanned_unit", key, self.size)

    def sample_done(self, j: int, selection: _Selection) -> None:
        """Store a finished re-planned sample: success per design and branch, and its digest."""
        result = selection.run.finish()
        ids = result.branch_ids
        record = {
            "success": {str(d): [result.tracks[d][b].success for b in ids] for d in result.designs},
            "plan_digest": plan_digest(result),
        }
        key = sample_key(self.case.key, j)
        self.store.put("replanned", key, record)
        self.replanned[key] = record
        self.computed += selection.computed

    def open_loop_todo(self) -> list[int]:
        if self.spec is None:
            return []
        keys = [sample_key(self.case.key, j) for j in range(self.spec.samples)]
        return [j for j, k in enumerate(keys) if k not in self.open_loop]

    def open_loop_done(self, j: int, bits: dict[str, list[bool]]) -> None:
        key = sample_key(self.case.key, j)
        self.store.put("open_loop", key, bits)
        self.open_loop[key] = bits

    def summary(self) -> dict[str, Any]:
        """The case summary, once every selection and sample is in."""
        from catsim.sweep.uncertainty_reading import robust_record

        result = self.nominal.run.finish()
        out = case_summary(self.case, result)
        if self.spec is not None:
            keys = [sample_key(self.case.key, j) for j in range(self.spec.samples)]
            replanned = (
                [self.replanned[k]["success"] for k in keys] if self.spec.replanned else None
            )
            record, success = robust_record(
                self.spec, result.branch_ids, [self.open_loop[k] for k in keys], replanned
            )
            if replanned is not None:
                record["sample_plan_digests"] = [self.replanned[k]["plan_digest"] for k in keys]
            out["robust"] = record
            out["robust_success"] = success
        return out


def sample_key(case_key: str, sample: int) -> str:
    """The store key of one sample of a case: ``"<case>/s<j>"``."""
    return f"{case_key}/s{sample}"


def _nominal_tracks(work: _CaseWork) -> dict[Any, Any]:
    result = work.nominal.run.result
    return {d: result.tracks[d] for d in result.designs}


def _run_open_loop(works: list[_CaseWork], client: Any) -> None:
    """The open-loop samples of every case: in this process, or as cluster tasks."""
    from catsim.sweep.uncertainty_reading import open_loop_sample

    todo = [(w, j) for w in works for j in w.open_loop_todo()]
    if not todo:
        return
    if client is None:
        for w, j in todo:
            assert w.spec is not None
            w.open_loop_done(j, open_loop_sample(w.spec, j, w.case.scenario, _nominal_tracks(w)))
        return
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    from catsim.planning.dask_runner import cluster_size
    from catsim.planning.runners import WorkerLostError

    # Blocks of samples per task, a few tasks per worker and case: each task carries its
    # case's scenario and nominal plans once.
    block = max(1, len(todo) // (4 * max(1, cluster_size(client)) * len(works)))
    owner: dict[str, tuple[_CaseWork, list[int]]] = {}
    futures = []
    for w in works:
        mine = w.open_loop_todo()
        for i in range(0, len(mine), block):
            js = mine[i : i + block]
            payload = (w.spec, js, w.case.scenario, _nominal_tracks(w))
            fut = client.submit(_open_loop_task, payload, pure=False, retries=1)
            owner[fut.key] = (w, js)
            futures.append(fut)
    for fut in as_completed(futures, loop=client.loop):
        if fut.status == "error":
            exc = fut.exception()
            if isinstance(exc, KilledWorker):
                raise WorkerLostError(
                    "Dask workers died too often while executing open-loop samples; "
                    "everything else finished and is kept"
                )
            raise exc
        w, js = owner[fut.key]
        for j, bits in zip(js, fut.result(), strict=True):
            w.open_loop_done(j, bits)


def _open_loop_task(payload: tuple[Any, list[int], Any, Any]) -> list[dict[str, list[bool]]]:
    """A cluster task: the open-loop samples ``js`` of one case."""
    from catsim.sweep.uncertainty_reading import open_loop_sample

    spec, js, scenario, tracks = payload
    return [open_loop_sample(spec, j, scenario, tracks) for j in js]


def _drive(selections: list[_Selection], client: Any) -> list[_Selection]:
    """Every stage of every selection: stage k of all of them at once, then k + 1.
    Returns them (finished)."""
    from catsim.planning.runners import run_serial

    depth = max((len(s.run.stages) for s in selections), default=0)
    for k in range(depth):
        active = [s for s in selections if k < len(s.run.stages)]
        if client is None:
            for s in active:
                run_serial(s.run.ctx, s.run.roots(k), s.run.assembler)
        else:
            from catsim.planning.dask_runner import Job, run_jobs

            run_jobs(
                client,
                [Job(s.run.ctx, s.run.roots(k), s.run.small, s.run.assembler) for s in active],
            )
        for s in active:
            s.run.finish_stage(k)
    return selections


def run_sweep(
    study: Study,
    store: RunStore,
    *,
    client: Any = None,
    on_case: Callable[[str, dict[str, Any]], Any] | None = None,
) -> SweepOutcome:
    """Run the cases of ``study`` not yet summarised in ``store``.

    With an ``[uncertainty]`` table a case also runs its re-planned samples (each a
    selection, on the cluster with the nominal ones) and its open-loop samples (after
    the nominal plans; cluster tasks too); every finished sample is stored
    (kinds ``"replanned"``, ``"open_loop"``, key ``"<case>/s<j>"``) before the case
    summary that counts them.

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
    from catsim.planning.dask_runner import cluster_size
    from catsim.planning.process_guard import Terminated
    from catsim.planning.runners import WorkerLostError

    outcome = SweepOutcome()
    outcome.summaries = dict(store.units("case"))
    outcome.replayed_cases = len(outcome.summaries)
    stored = {k: store.units(k) for k in ("unit", "replanned_unit", "replanned", "open_loop")}

    def done(work: _CaseWork) -> None:
        summary = work.summary()
        store.put("case", work.case.key, summary)
        outcome.summaries[work.case.key] = summary
        if on_case is not None:
            on_case(work.case.key, summary)

    todo = [c for c in study.cases if c.key not in outcome.summaries]
    started = time.perf_counter()
    works: list[_CaseWork] = []
    try:
        if client is None:
            for case in todo:  # case after case: each summary as soon as it can be
                work = _CaseWork(case, study, store, stored, 1)
                works.append(work)
                _drive([work.nominal], None)
                _run_open_loop([work], None)
                for j in work.replan_todo():
                    work.sample_done(j, _drive([work.sample(j)], None)[0])
                done(work)
        else:
            size = cluster_size(client)
            works = [_CaseWork(c, study, store, stored, size) for c in todo]
            _drive([w.nominal for w in works], client)
            _run_open_loop(works, client)
            # Re-planned samples in batches: a bounded number of selections in memory.
            pending = [(w, j) for w in works for j in w.replan_todo()]
            batch = max(1, REPLANNED_BATCH_PER_WORKER * size)
            for i in range(0, len(pending), batch):
                chunk = pending[i : i + batch]
                selections = _drive([w.sample(j) for w, j in chunk], client)
                for (w, j), sel in zip(chunk, selections, strict=True):
                    w.sample_done(j, sel)
            for w in works:
                done(w)
    except KeyboardInterrupt as exc:
        outcome.stopped_by = "SIGTERM" if isinstance(exc, Terminated) else "SIGINT"
    except WorkerLostError as exc:
        outcome.stopped_by = str(exc)
    outcome.computed_units = sum(w.nominal.computed + w.computed for w in works)
    outcome.wall_time_s = time.perf_counter() - started
    outcome.complete = all(c.key in outcome.summaries for c in study.cases)
    return outcome
