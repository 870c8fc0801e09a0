"""``catsim select``: track every branch for each actuator count, print the
summary table and the selected design, save the results folder."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from catsim.cli import render
from catsim.cli.args import (
    add_command,
    add_run_options,
    cap_workers,
    parse_actuators,
    parse_options,
    parse_patterns,
    workers_arg,
)
from catsim.cli.common import EXIT_INTERRUPTED, EXIT_NONE, EXIT_OK, UsageError, note
from catsim.cli.runs import EXIT_WORKER_LOST, RunSettings, add_folder_options, stop_status
from catsim.cli.scenario_flags import add_scenario_flags

if TYPE_CHECKING:
    from catsim.optimizers import OptimizerChoice
    from catsim.planning.records import SelectionResult
    from catsim.scenario import Scenario

EPILOG = """\
prints one row per design (success rate, mean computation time per branch, mean
discrepancy from the centerline, the largest |moment| and surface strain of the
plans, branches passed) and the selected design: the smallest count with 100 %
success. With --bending a design is a count and a bending pattern (planar: every
section bends in one plane; alternating: 0, 90, 0, ... degrees; helical: 0, 90,
180, 270, ...); among equal counts the pattern with the lowest mean discrepancy is
chosen. Results go to --out (results.json, summary.csv, branches.csv,
plans/n<N>/branch_<ID>.csv, plans/n<N>-<pattern>/... for other patterns).

examples:
  catsim select --tree tree_a
  catsim select --tree my_tree.toml --actuators 1-3 --optimizer cmaes --opt sigma0=0.3
  catsim select --tree tree_b --workers 8 --seed 7 --out results/tree_b --quiet
  catsim select --tree tree_a_3d --bending planar,alternating,helical

A run stores each finished unit of work in DIR/results.sqlite as it finishes; a
run that was killed or interrupted continues with --resume DIR. A folder that
holds an earlier run is refused unless --resume or --overwrite is given.

exit status: 0 a design was selected, 3 none was, 2 bad input, 130 interrupted,
143 terminated (SIGTERM), 1 a worker process died twice on one task
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``select`` to the subcommands."""
    p = add_command(
        sub,
        "select",
        run,
        summary="choose the number of actuators for a vessel tree",
        description="Track every branch of a vessel for each actuator count "
        "and select the smallest count that tracks all of them.",
        epilog=EPILOG,
    )
    p.add_argument(
        "--tree",
        "--scenario",
        dest="tree",
        metavar="NAME_OR_FILE",
        help="built-in scenario name (see 'catsim list') or a .toml scenario file "
        "(required unless --resume)",
    )
    p.add_argument(
        "--actuators",
        metavar="COUNTS",
        help="actuator counts: a range 1-4, a count 2 or a list 1,3,4; default: the scenario's",
    )
    p.add_argument(
        "--bending",
        metavar="PATTERNS",
        help="bending patterns to try with each count, e.g. planar,alternating,helical "
        "(needs the 3D model for all but planar); default: the scenario's "
        "catheter.bending_patterns, else planar",
    )
    add_run_options(p)
    add_scenario_flags(p)
    add_folder_options(p)
    p.add_argument(
        "--workers",
        type=workers_arg,
        metavar="N",
        help="worker processes (default: the number of cores; 1 = no pool)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on the Dask cluster of this scheduler (tcp://host:8786) instead of "
        "local worker processes (see the README, 'Running on a cluster')",
    )
    p.add_argument(
        "--seeds",
        metavar="SEEDS",
        help="run the selection for several seeds, e.g. 0-4 or 0,3,7: each seed's run "
        "goes to DIR/seed-<S>/, the share of seeds tracking each branch to "
        "DIR/seeds.json; a design tracks a branch when some seed's plan does "
        "(a plan is a certificate)",
    )
    p.add_argument(
        "--plan",
        metavar="PLANNER",
        help="greedy (default) or beam:K[:B]: plan every branch the greedy walk fails "
        "again by backtracking over K candidates per step (2-16), at most B step solves "
        "per branch (default 25 K); reports the branches it tracks",
    )
    p.add_argument(
        "--rescue",
        choices=("auto", "on", "off"),
        help="re-plan the last steps of every branch a design fails near its end "
        "(auto, the default: on with slsqp, off with the other optimisers); rescued "
        "plans say so in branches.csv's plan_source",
    )
    p.add_argument(
        "--independent",
        action="store_true",
        help="track each branch alone instead of sharing the steps of common "
        "prefixes (same results, more work; for checking)",
    )


def check_designs(scenario: Scenario, designs: Sequence[int]) -> None:
    """Every design can be built for this scenario (before any folder is touched):
    a pattern this catsim cannot model is a usage error naming ``--bending``."""
    from catsim.planning.designs import Design, check_buildable

    try:
        check_buildable(scenario.catheter, [Design(d) for d in designs])
    except ValueError as exc:
        raise UsageError(f"--bending: {exc}") from None


@contextmanager
def _cluster(args: argparse.Namespace) -> Iterator[Any]:
    """A client of ``--scheduler``'s cluster (its dashboard noted), or None."""
    if args.scheduler is None:
        yield None
        return
    from catsim.planning.dask_runner import cluster_size, dashboard, dask_client

    with dask_client(args.scheduler) as client:
        link = dashboard(client)
        note(
            args,
            f"Dask cluster {args.scheduler}: {cluster_size(client)} worker(s)"
            + (f", dashboard {link}" if link else ""),
        )
        yield client


def run(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Run the selection; exit 0 when a design was selected, 3 when none was."""
    settings = RunSettings(args, args.tree)
    scenario = settings.scenario
    counts = settings.setting(
        # '' is a bad value like any other, never "the default counts".
        None if args.actuators is None else parse_actuators(args.actuators),
        "actuator_counts",
        tuple(scenario.catheter.actuator_counts),
    )
    counts = tuple(int(n) for n in counts)
    from catsim.planning.beam import GREEDY
    from catsim.planning.designs import PLANAR, scenario_patterns

    patterns = tuple(
        settings.setting(
            None if args.bending is None else parse_patterns(args.bending),
            "bending_patterns",
            scenario_patterns(scenario.catheter),
        )
    )
    # A planar run's header is the one it had before patterns existed (it resumes).
    extra = {} if patterns == (PLANAR,) else {"bending_patterns": list(patterns)}
    shared = settings.setting(False if args.independent else None, "shared_prefixes", True)
    plan = _check_plan(settings.setting(args.plan, "plan", GREEDY))
    if plan != GREEDY:  # a greedy run's header is the one it had before --plan existed
        extra = {**extra, "plan": plan}
    rescue = settings.setting(args.rescue, "rescue", "auto")
    if rescue != "auto":  # likewise for the rescue's default
        extra = {**extra, "rescue": rescue}
    choice = settings.optimizer(parse_options(args.opt))
    if args.seeds is not None:
        return _run_seeds(args, argv, settings, counts, patterns, extra, shared, choice)
    seed = settings.seed()
    out = settings.folder(scenario.name)
    result = _run_one(args, argv, scenario, counts, patterns, extra, shared, choice, seed, out)
    from catsim.planning.designs import simplest_design

    rows = result.summary()
    render.print_summary(
        rows,
        simplest_design(rows) if result.complete else None,  # result.selected_actuators
        result.complete,
        title=f"{scenario.name}: actuator selection",
        done={d: len(result.tracks.get(d, {})) for d in result.designs},
        non_monotone=result.non_monotone(),
    )
    for line in render.impassable_notes(result.tracks):
        print(line)
    for line in render.rescue_lines(result):
        print(line)
    for line in render.look_ahead_lines(result):
        print(line)
    for line in render.monotone_lines(result.embedded, ()):
        note(args, line)
    status = stop_status(result.stopped_by)
    if status is not None:
        reason = "interrupted" if status != EXIT_WORKER_LOST else result.stopped_by
        print(f"catsim select: {reason}: partial results saved to {out}", file=sys.stderr)
        print(f"  continue with: catsim select --resume {out}", file=sys.stderr)
        return status
    if not result.complete:  # e.g. a branch no unit reached (cannot happen on a full run)
        note(args, f"incomplete: partial results saved to {out}")
        return EXIT_INTERRUPTED
    note(args, f"results saved to {out} (wall time {result.wall_time_s:.1f} s)")
    return EXIT_OK if result.selected_actuators is not None else EXIT_NONE


def _run_one(
    args: argparse.Namespace,
    argv: Sequence[str],
    scenario: Scenario,
    counts: tuple[int, ...],
    patterns: tuple[str, ...],
    extra: dict[str, Any],
    shared: bool,
    choice: OptimizerChoice,
    seed: int,
    out: Path,
) -> SelectionResult:
    """One selection run with ``seed`` into the results folder ``out`` (stored unit by
    unit, resumable), saved when it ends."""
    from catsim.io import save_selection
    from catsim.io.run_folder import RunFolder, run_header
    from catsim.io.run_units import decode_outcome, encode_outcome_text
    from catsim.planning import selection
    from catsim.planning.designs import run_designs
    from catsim.planning.process_guard import sigterm_as_interrupt

    header = run_header(
        "selection",
        scenario,
        choice,
        seed,
        actuator_counts=list(counts),
        shared_prefixes=shared,
        **extra,
    )
    n_branches = len(scenario.vessel.branches)
    try:
        designs = run_designs(scenario.catheter, counts, patterns)
    except ValueError as exc:
        raise UsageError(f"--bending: {exc}") from None
    check_designs(scenario, designs)
    # More workers than cores or than units that can run at once would only wait.
    workers, capped = cap_workers(args.workers, os.cpu_count(), n_branches * len(designs))
    if capped is not None:
        note(args, capped)
    show = not args.quiet and render.is_tty(sys.stderr)
    # The cluster is reached before the folder is touched: a bad address changes nothing.
    with (
        _cluster(args) as scheduler,
        RunFolder.open(out, header, resume=args.resume is not None, overwrite=args.overwrite) as rf,
    ):
        finished = {key: decode_outcome(v) for key, v in rf.store.units("group").items()}
        note(
            args,
            f"catsim select: {scenario.name}, {n_branches} branch"
            f"{'es' if n_branches != 1 else ''}, actuators {', '.join(map(str, counts))}, "
            + ("" if extra == {} else f"bending {', '.join(patterns)}, ")
            + f"optimizer {choice.name}"
            + (f"; resuming {out} ({len(finished)} finished units)" if rf.resumed else ""),
        )

        def store(unit: selection.GroupOutcome) -> None:
            # Durable before it is reported: one transaction per finished unit.
            rf.store.put_text("group", unit.key, encode_outcome_text(unit))

        if scheduler is not None:  # units sized for the cluster, not for this machine
            from catsim.planning.dask_runner import cluster_size

            workers = max(1, cluster_size(scheduler))
        tasks = [(d, f"n = {d}", n_branches) for d in designs]
        with sigterm_as_interrupt(), render.progress(show, tasks) as advance:
            result = selection.select(
                scenario,
                actuator_counts=counts,
                optimizer=choice,
                seed=seed,
                workers=workers,
                shared_prefixes=shared,
                on_progress=advance,
                on_unit=store,
                finished=finished,
                patterns=patterns,
                scheduler=scheduler,
                plan=extra.get("plan"),
                rescue={"on": True, "off": False}.get(extra.get("rescue", "auto")),
            )
        save_selection(result, out, command=["catsim", *argv])
        rf.store.mark_complete(result.complete)
    return result


def _run_seeds(
    args: argparse.Namespace,
    argv: Sequence[str],
    settings: RunSettings,
    counts: tuple[int, ...],
    patterns: tuple[str, ...],
    extra: dict[str, Any],
    shared: bool,
    choice: OptimizerChoice,
) -> int:
    """``--seeds``: one selection per seed into DIR/seed-<S>/, then the selection over
    the seeds (:mod:`catsim.planning.seeds`) printed and written to DIR/seeds.json."""
    import json

    from catsim.io.encoding import strict_json
    from catsim.planning.seeds import parse_seeds, select_seeds

    if args.resume is not None:
        raise UsageError(
            "--seeds and --resume exclude each other: resume one seed's run with "
            "--resume DIR/seed-<S>, then run --seeds again with --out DIR --overwrite"
        )
    if args.seed is not None:
        raise UsageError("--seed and --seeds exclude each other")
    try:
        seeds = parse_seeds(args.seeds)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    scenario = settings.scenario
    top = settings.folder(scenario.name)

    def one(seed: int) -> SelectionResult:
        folder = top / f"seed-{seed}"
        note(args, f"catsim select: seed {seed} -> {folder}")
        return _run_one(args, argv, scenario, counts, patterns, extra, shared, choice, seed, folder)

    result = select_seeds(scenario, seeds, run=one)
    rows = result.summary()
    render.print_summary(
        rows,
        result.selected_design,
        result.complete,
        title=f"{scenario.name}: actuator selection over seeds {args.seeds}",
        done={d: len(result.branch_ids) for d in result.designs},
    )
    for line in render.seed_lines(result):
        print(line)
    top.mkdir(parents=True, exist_ok=True)
    (top / "seeds.json").write_text(
        json.dumps(strict_json(result.to_dict()), indent=2) + "\n", encoding="utf-8"
    )
    last = result.runs[-1]
    status = stop_status(last.stopped_by)
    if status is not None or not result.complete:
        print(
            f"catsim select: seed {result.seeds[len(result.runs) - 1]} stopped: partial "
            f"results in {top}",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED if status is None else status
    note(args, f"results saved to {top} (seeds.json and seed-<S>/ per seed)")
    return EXIT_OK if result.selected_design is not None else EXIT_NONE


def _check_plan(text: str) -> str:
    """The planner's label (``greedy``, ``beam:K``), or a usage error naming --plan."""
    from catsim.planning.beam import GREEDY, parse_plan

    try:
        beam = parse_plan(text)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    return GREEDY if beam is None else beam.label
