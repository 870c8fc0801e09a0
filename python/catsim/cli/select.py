"""``catsim select``: track every branch for each actuator count, print the
summary table and the selected design, save the results folder."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from catsim.cli import render
from catsim.cli.args import (
    add_command,
    add_run_options,
    parse_actuators,
    parse_options,
    positive_int,
)
from catsim.cli.common import (
    EXIT_INTERRUPTED,
    EXIT_NONE,
    EXIT_OK,
    check_optimizer,
    load_scenario,
    note,
    out_dir,
)

EPILOG = """\
prints one row per actuator count (success rate, mean computation time per branch,
mean discrepancy from the centerline, branches passed) and the selected design:
the smallest count with 100 % success. Results go to --out (results.json,
summary.csv, branches.csv, plans/n<N>/branch_<ID>.csv).

examples:
  catsim select --tree tree_a
  catsim select --tree my_tree.toml --actuators 1-3 --optimizer cmaes --opt sigma0=0.3
  catsim select --tree tree_b --workers 8 --seed 7 --out results/tree_b --quiet

exit status: 0 a design was selected, 3 none was, 2 bad input, 130 interrupted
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
        required=True,
        metavar="NAME_OR_FILE",
        help="built-in scenario name (see 'catsim list') or a .toml scenario file",
    )
    p.add_argument(
        "--actuators",
        metavar="COUNTS",
        help="actuator counts: a range 1-4, a count 2 or a list 1,3,4; default: the scenario's",
    )
    add_run_options(p)
    p.add_argument(
        "--workers",
        type=positive_int,
        metavar="N",
        help="worker processes (default: the number of cores; 1 = no pool)",
    )
    p.add_argument(
        "--independent",
        action="store_true",
        help="track each branch alone instead of sharing the steps of common "
        "prefixes (same results, more work; for checking)",
    )


def run(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Run the selection; exit 0 when a design was selected, 3 when none was."""
    counts = parse_actuators(args.actuators) if args.actuators else None
    cli_options = parse_options(args.opt)
    scenario = load_scenario(args.tree)
    opt_name = args.optimizer or scenario.optimizer.name
    check_optimizer(opt_name, {**dict(scenario.optimizer.options), **cli_options})
    out = out_dir(args, scenario.name)

    from catsim.io import save_selection
    from catsim.planning import selection

    counts = counts or tuple(scenario.catheter.actuator_counts)
    n_branches = len(scenario.vessel.branches)
    show = not args.quiet and render.is_tty(sys.stderr)
    note(
        args,
        f"catsim select: {scenario.name}, {n_branches} branch"
        f"{'es' if n_branches != 1 else ''}, actuators {', '.join(map(str, counts))}, "
        f"optimizer {opt_name}",
    )
    tasks = [(n, f"n = {n}", n_branches) for n in counts]
    with render.progress(show, tasks) as advance:
        result = selection.select(
            scenario,
            actuator_counts=counts,
            optimizer=opt_name,
            optimizer_options=cli_options,
            seed=args.seed,
            workers=args.workers,
            shared_prefixes=not args.independent,
            on_progress=advance,
        )
    save_selection(result, out, command=["catsim", *argv])
    rows = result.summary()
    render.print_summary(
        rows,
        result.selected_actuators,
        result.complete,
        title=f"{scenario.name}: actuator selection",
        done={n: len(result.tracks.get(n, {})) for n in counts},
    )
    if not result.complete:
        note(args, f"interrupted: partial results saved to {out}")
        return EXIT_INTERRUPTED
    note(args, f"results saved to {out} (wall time {result.wall_time_s:.1f} s)")
    return EXIT_OK if result.selected_actuators is not None else EXIT_NONE
