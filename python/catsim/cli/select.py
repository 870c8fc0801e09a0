"""``catsim select``: track every branch for each actuator count, print the
summary table and the selected design, save the results folder."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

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


def run(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Run the selection; exit 0 when a design was selected, 3 when none was."""
    from catsim.io import save_selection
    from catsim.io.run_folder import RunFolder, run_header
    from catsim.io.run_units import decode_outcome, encode_outcome
    from catsim.planning import selection
    from catsim.planning.process_guard import sigterm_as_interrupt

    settings = RunSettings(args, args.tree)
    scenario = settings.scenario
    counts = settings.setting(
        # '' is a bad value like any other, never "the default counts".
        None if args.actuators is None else parse_actuators(args.actuators),
        "actuator_counts",
        tuple(scenario.catheter.actuator_counts),
    )
    counts = tuple(int(n) for n in counts)
    from catsim.planning.designs import PLANAR, run_designs, scenario_patterns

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
    choice = settings.optimizer(parse_options(args.opt))
    seed = settings.seed()
    header = run_header(
        "selection",
        scenario,
        choice,
        seed,
        actuator_counts=list(counts),
        shared_prefixes=shared,
        **extra,
    )
    out = settings.folder(scenario.name)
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
    with RunFolder.open(
        out, header, resume=args.resume is not None, overwrite=args.overwrite
    ) as rf:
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
            rf.store.put("group", unit.key, encode_outcome(unit))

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
            )
        save_selection(result, out, command=["catsim", *argv])
        rf.store.mark_complete(result.complete)
    rows = result.summary()
    render.print_summary(
        rows,
        result.selected_actuators,
        result.complete,
        title=f"{scenario.name}: actuator selection",
        done={d: len(result.tracks.get(d, {})) for d in designs},
    )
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
