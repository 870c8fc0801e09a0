"""``catsim report``: print a results folder again, from ``results.json`` alone: the
summary table and selected design, or one trajectory's plan; ``--strain-max`` flags
the plans whose largest surface strain r |M| / (E I) is above it (method.md 9)."""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from catsim.cli import render
from catsim.cli.args import add_command, count_arg, parse_patterns, parse_strain
from catsim.cli.common import EXIT_OK, load_results, note, pick_track

EPILOG = """\
examples:
  catsim report results/tree_a-20250101-120000
  catsim report results/a --actuators 2 --branch 01101     one trajectory's plan
  catsim report results/a --actuators 3 --bending helical --branch 01
  catsim report results/a --strain-max 0.3                 flag plans above 30 % strain
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``report`` to the subcommands."""
    p = add_command(
        sub,
        "report",
        run,
        summary="print the results of a results folder again",
        description="Print the summary table and selected design (or a "
        "trajectory's plan) from DIR/results.json.",
        epilog=EPILOG,
    )
    p.add_argument("folder", metavar="DIR", help="results folder written by select or track")
    p.add_argument(
        "--actuators",
        type=count_arg,
        metavar="N",
        help="print the plan of one trajectory with N actuators "
        "(default with --branch: the selected design)",
    )
    p.add_argument(
        "--branch",
        metavar="ID",
        help="print the plan of this branch (default with --actuators: the first)",
    )
    p.add_argument(
        "--bending",
        metavar="PATTERN",
        help="the bending pattern of the plan to print (default: the selected design's, "
        "else planar)",
    )
    p.add_argument(
        "--strain-max",
        type=parse_strain,
        metavar="X",
        help="flag the plans whose largest surface strain r|M|/(EI) is above X "
        "(a fraction, 0.3, or a percentage, 30%%)",
    )


def run(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Print the table (or a plan) of the folder; exit 0."""
    from catsim.sweep.folder import is_sweep_folder

    if is_sweep_folder(args.folder):
        from catsim.cli.sweep import report_sweep

        return report_sweep(args)
    from catsim.cli.design import is_design_folder, report_design

    if is_design_folder(args.folder):
        return report_design(args.folder)
    results = load_results(args.folder)
    pattern = None
    if args.bending is not None:
        (pattern,) = parse_patterns(args.bending)[:1]
    per_moment = results.strain_per_moment
    picked = args.branch is not None or args.actuators is not None or pattern is not None
    if results.kind == "track" or picked:
        track = pick_track(results, args.actuators, args.branch, pattern)
        render.print_track(
            track,
            results.scenario["tracking"],
            title=render.plan_title(results.name, track),
            per_moment=per_moment,
        )
        tracks = {track.design: {track.branch: track}}
        if not results.complete:
            note(args, "note: this run was interrupted (partial results)")
    else:
        render.print_summary(
            results.by_actuators,
            results.selected_actuators,
            results.complete,
            title=f"{results.name}: actuator selection",
            done={n: len(by_branch) for n, by_branch in results.tracks.items()},
            non_monotone=results.non_monotone(),
        )
        tracks = results.tracks
        for line in render.impassable_notes(tracks):
            print(line)
    if args.strain_max is not None:
        lines = render.strain_notes(tracks, per_moment, args.strain_max)
        for line in lines or [f"no plan above strain {100 * args.strain_max:.3g} %"]:
            print(line)
    return EXIT_OK
