"""``catsim sweep``: a design study over vessels on a Dask cluster, and its report
(``catsim report`` on a sweep folder calls :func:`report_sweep`)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from catsim.cli import render
from catsim.cli.args import add_command, workers_arg
from catsim.cli.common import EXIT_OK, UsageError, note
from catsim.cli.runs import EXIT_WORKER_LOST, add_folder_options, stop_status

EPILOG = """\
A study file names vessels (built-in scenarios, scenario files, network files),
designs (a grid or a list over the catheter keys of a scenario: counts, section
lengths, radius, modulus, moment limit, ...), an optimiser and seeds; see the
README, 'Design studies'. Each (design, vessel, seed) is a selection; its branch
groups are the tasks, run on a Dask LocalCluster of one worker process per core,
on an existing cluster (--scheduler), or in this process (--workers 1). Every
finished task is stored at once in DIR/results.sqlite: a sweep killed at any
moment continues with --resume DIR and ends with the same results. An
[uncertainty] table adds samples of a perturbed catheter and vessel: the nominal
plans executed open loop on each and (replanned = true) each tracked again; the
table gains the success probabilities with 95 % Wilson intervals (README,
'Robustness under uncertainty').

examples:
  catsim sweep study.toml --dry-run                 count the tasks and the work
  catsim sweep study.toml --out results/study       LocalCluster, one worker per core
  catsim sweep study.toml --scheduler tcp://head:8786 --out results/study
  catsim sweep study.toml --resume results/study    continue a killed sweep
  catsim report results/study                       the table and figures again

exit status: 0 done, 2 bad input, 130 interrupted, 143 terminated (SIGTERM),
1 Dask gave up on a task whose workers kept dying
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``sweep`` to the subcommands."""
    p = add_command(
        sub,
        "sweep",
        run,
        summary="run a design study (designs x vessels) on a Dask cluster",
        description="Run the actuator selection of every design of a study file on "
        "every vessel and seed, and print the design x vessel table.",
        epilog=EPILOG,
    )
    p.add_argument("study", metavar="SWEEP.toml", help="the study file")
    p.add_argument(
        "--dry-run", action="store_true", help="check the study, count its tasks, run nothing"
    )
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler")
    p.add_argument(
        "--workers",
        type=workers_arg,
        metavar="N",
        help="LocalCluster worker processes (default: one per core); 1 = in this process",
    )
    p.add_argument("--out", metavar="DIR", help="results folder; default results/<study>")
    add_folder_options(p)
    p.add_argument("--quiet", action="store_true", help="no notes: print only the final table")


def _load(path: str) -> Any:
    from catsim.sweep import load_study

    return load_study(path)


def run(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Run (or with --dry-run count) the study; exit 0 when every case finished."""
    from catsim.io.run_folder import RunFolder
    from catsim.planning.process_guard import sigterm_as_interrupt
    from catsim.sweep.folder import read_sweep, write_views
    from catsim.sweep.run import run_sweep

    check_study_flags(args)
    study = _load(args.study)
    if args.dry_run:
        return _dry_run(study)
    out = study_folder(args, study.name)
    if args.resume is not None:  # before a cluster is started for nothing
        stored = RunFolder.stored_header(out, field="--resume")
        if stored.get("kind") != "sweep":
            kind = stored.get("kind", "catsim")
            how = (
                f"'catsim design {args.study} --resume {args.resume}'"
                if kind == "design"
                else "'catsim select --resume' or 'catsim track --resume'"
            )
            raise UsageError(
                f"--resume {args.resume!r} holds a {kind} run, not a sweep; continue it with {how}"
            )
    with (
        sigterm_as_interrupt(),
        StudyCluster(args) as client,
        RunFolder.open(
            out,
            study.header(),
            resume=args.resume is not None,
            overwrite=args.overwrite,
            field="--resume" if args.resume is not None else "--out",
        ) as rf,
    ):
        note(
            args,
            f"catsim sweep: {study.name}, {len(study.cases)} cases "
            f"({len(study.designs)} designs x {len(study.vessels)} vessels"
            + (f" x {len(study.seeds)} seeds" if study.seeds else "")
            + ")"
            + _robust_note(study)
            + (f"; resuming {out}" if rf.resumed else ""),
        )

        def on_case(key: str, summary: dict[str, Any]) -> None:
            note(args, f"  done: {key}")

        outcome = run_sweep(study, rf.store, client=client, on_case=on_case)
        rf.store.mark_complete(outcome.complete)
        record = read_sweep(out)
        write_views(record)
    render.print_table(
        list(record.columns),
        record.rows(),
        title=f"{study.name}: design x vessel",
        left=(0, 1),
    )
    status = stop_status(outcome.stopped_by)
    if status is not None:
        reason = "interrupted" if status != EXIT_WORKER_LOST else outcome.stopped_by
        print(f"catsim sweep: {reason}: finished work kept in {out}", file=sys.stderr)
        print(f"  continue with: catsim sweep {args.study} --resume {out}", file=sys.stderr)
        return status
    note(
        args,
        f"results saved to {out} ({outcome.computed_units} units computed, "
        f"wall time {outcome.wall_time_s:.1f} s)",
    )
    return EXIT_OK


def _robust_note(study: Any) -> str:
    spec = study.uncertainty
    if spec is None:
        return ""
    readings = "open loop and re-planned" if spec.replanned else "open loop"
    return f"; {spec.samples} uncertainty samples per case ({readings})"


def check_study_flags(args: argparse.Namespace) -> None:
    """The flags of a run over a study (``sweep``, ``design``) that exclude each other."""
    if args.scheduler is not None and args.workers is not None:
        raise UsageError("--scheduler and --workers exclude each other")
    if args.resume is not None and args.overwrite:
        raise UsageError("--resume and --overwrite exclude each other")


def study_folder(args: argparse.Namespace, name: str) -> Path:
    """The results folder of a run over a study: --resume, --out, or a new default."""
    from catsim.io import default_out_dir

    if args.resume is not None:
        if args.out is not None and Path(args.out).resolve() != Path(args.resume).resolve():
            raise UsageError(
                f"--out {args.out!r} and --resume {args.resume!r} name different folders"
            )
        return Path(args.resume)
    return Path(args.out) if args.out else default_out_dir(name)


class StudyCluster:
    """The Dask client of the run (None with --workers 1), its dashboard noted."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self._cm: Any = None

    def __enter__(self) -> Any:
        if self.args.scheduler is None and self.args.workers == 1:
            return None
        from catsim.planning.dask_runner import cluster_size, dashboard, dask_client

        self._cm = dask_client(self.args.scheduler, self.args.workers)
        client = self._cm.__enter__()
        link = dashboard(client)
        where = self.args.scheduler or "LocalCluster"
        note(
            self.args,
            f"Dask cluster {where}: {cluster_size(client)} worker(s), dashboard "
            + (link if link else "not served (install bokeh to get one)"),
        )
        return client

    def __exit__(self, *exc: object) -> None:
        if self._cm is not None:
            self._cm.__exit__(*exc)


def _dry_run(study: Any) -> int:
    from catsim.sweep.run import estimate

    work = estimate(study)
    seeds = f" x {len(study.seeds)} seeds" if study.seeds else ""
    print(
        f"{study.name}: {work.cases} cases ({len(study.designs)} designs x "
        f"{len(study.vessels)} vessels{seeds})"
    )
    print(
        f"tasks: {work.selections} selections (case x actuator count), at most {work.max_units} "
        "branch-group tasks"
    )
    print(
        f"work: {work.trajectories} trajectories, at most {work.max_steps} step problems "
        "(each branch tracked alone to its end; shared prefixes are solved once)"
    )
    if work.samples:
        replanned = (
            f"{work.replanned} re-planned selections ({work.replanned_roots} root tasks, at most "
            f"{work.samples * work.max_units} branch-group tasks, "
            f"{work.samples * work.max_steps} step problems)"
            if work.replanned
            else "no re-planning (replanned = false)"
        )
        print(
            f"robustness: {work.samples} samples per case: {work.open_loop} open-loop plan "
            f"executions (evaluation only), {replanned}"
        )
    return EXIT_OK


def report_sweep(args: argparse.Namespace) -> int:
    """``catsim report DIR`` on a sweep folder: the table, the figures rebuilt."""
    from catsim.sweep.folder import read_sweep, write_views

    record = read_sweep(args.folder)
    written = write_views(record)
    render.print_table(
        list(record.columns),
        record.rows(),
        title=f"{record.header.get('name', 'sweep')}: design x vessel",
        left=(0, 1),
    )
    missing = len(record.order) - len(record.summaries)
    if missing:
        note(args, f"note: {missing} case(s) not finished (continue with catsim sweep --resume)")
    note(args, f"table and figures written: {', '.join(str(p) for p in written)}")
    return EXIT_OK
