"""``catsim track``: plan one trajectory along one branch, print the per-step plan
and the outcome, save the results folder.

Each step is stored in the results folder as it finishes (the tracker yields them
one by one), so Ctrl-C, SIGTERM or a kill keeps the steps done, and ``--resume DIR``
continues from the last one.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

from catsim.cli import render
from catsim.cli.args import add_command, add_run_options, count_arg, parse_options, parse_patterns
from catsim.cli.common import EXIT_INTERRUPTED, EXIT_NONE, EXIT_OK, UsageError, note
from catsim.cli.runs import EXIT_TERMINATED, RunSettings, add_folder_options
from catsim.cli.scenario_flags import add_scenario_flags

if TYPE_CHECKING:
    pass

EPILOG = """\
prints the per-step plan (moment of each actuator in N·m, insertion step and depth
in cm, d_tip and d_body in cm) and the outcome, and writes results.json and the
plan CSV to --out.

examples:
  catsim track --scenario scenario_1 --actuators 2
  catsim track --scenario tree_a --actuators 3 --branch 01101 --optimizer cobyla
  catsim track --scenario tree_a_3d --actuators 3 --bending helical

exit status: 0 the trajectory completed, 3 it failed, 2 bad input, 130 interrupted,
143 terminated (SIGTERM); --resume DIR continues an interrupted or killed run
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``track`` to the subcommands."""
    p = add_command(
        sub,
        "track",
        run,
        summary="plan one trajectory along one branch",
        description="Track one branch of a scenario with one catheter design "
        "and print the per-step plan.",
        epilog=EPILOG,
    )
    p.add_argument(
        "--scenario",
        "--tree",
        dest="scenario",
        metavar="NAME_OR_FILE",
        help="built-in scenario name (see 'catsim list') or a .toml scenario file",
    )
    p.add_argument(
        "--actuators",
        type=count_arg,
        metavar="N",
        help="number of actuators of the catheter",
    )
    p.add_argument(
        "--branch",
        metavar="ID",
        help="branch id, e.g. 01101 for a tree, main for a single centerline; "
        "default: the first branch",
    )
    p.add_argument(
        "--bending",
        metavar="PATTERN",
        help="bending pattern of the catheter: planar, alternating or helical "
        "(default: the scenario's first catheter.bending_patterns, else planar)",
    )
    add_run_options(p)
    add_scenario_flags(p)
    add_folder_options(p)


def run(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Track one branch; exit 0 when the trajectory completed, 3 when it failed."""
    from catsim.io import save_track
    from catsim.io.run_folder import RunFolder, run_header
    from catsim.io.run_units import decode_step, encode_step, step_key
    from catsim.planning.process_guard import Terminated, sigterm_as_interrupt
    from catsim.planning.records import strain_per_moment
    from catsim.planning.tracking import Tracker

    settings = RunSettings(args, args.scenario)
    scenario = settings.scenario
    try:
        branch_id = settings.setting(args.branch, "branch", None)
        branch = (
            scenario.vessel.branch(branch_id)
            if branch_id is not None
            else scenario.vessel.branches[0]
        )
    except ValueError as exc:
        raise UsageError(f"--branch: {exc}") from None
    given_n = args.actuators
    if given_n is None and settings.stored is None:
        raise UsageError("--actuators N is required (unless --resume DIR)")
    from catsim.cli.select import check_designs
    from catsim.planning.designs import PLANAR, Design, run_designs, scenario_patterns

    n = int(settings.setting(given_n, "actuators", None))
    given_pattern = None
    if args.bending is not None:
        given_pattern = parse_patterns(args.bending)
        if len(given_pattern) != 1:
            raise UsageError(f"--bending {args.bending!r}: track takes one pattern")
        given_pattern = given_pattern[0]
    pattern = settings.setting(given_pattern, "bending", None)
    if pattern is None:  # the scenario's: its first pattern, or its directions for n
        design = run_designs(scenario.catheter, [n], scenario_patterns(scenario.catheter)[:1])[0]
    else:
        design = Design(n, str(pattern))
    pattern = design.pattern
    check_designs(scenario, [design])
    choice = settings.optimizer(parse_options(args.opt))
    seed = settings.seed()
    extra = {} if pattern == PLANAR else {"bending": pattern}
    header = run_header("track", scenario, choice, seed, actuators=n, branch=branch.id, **extra)
    out = settings.folder(f"{scenario.name}-n{design.file_id}-{branch.id}")

    try:
        tracker = Tracker.from_scenario(scenario, design, branch, choice.create(), seed)
    except ValueError as exc:  # e.g. a design that needs the 3D model
        raise UsageError(str(exc)) from None
    track = tracker.new_result()
    # A branch too narrow for the catheter fails without tracking (method.md section 8),
    # as in 'catsim select'. Only this branch's entry of the result is read.
    from catsim.planning.records import StepFailure
    from catsim.planning.selection import impassable_branches

    index = [b.id for b in scenario.vessel.branches].index(branch.id)
    last = float(tracker.targets[-1])
    blocked = impassable_branches(scenario, [last] * len(scenario.vessel.branches))
    if index in blocked:
        track.add(StepFailure.from_impassable(blocked[index]))
    show = not args.quiet and render.is_tty(sys.stderr)
    stopped: KeyboardInterrupt | None = None
    with RunFolder.open(
        out, header, resume=args.resume is not None, overwrite=args.overwrite
    ) as rf:
        state = None
        for data in rf.store.units("step").values():  # a resumed run: the steps it has
            outcome, state = decode_step(data)
            track.add(outcome)
        note(
            args,
            f"catsim track: {scenario.name}, branch {branch.id}, {design.label}, "
            f"{tracker.n_targets} steps, optimizer {choice.name}"
            + (f"; resuming {out} ({len(track.steps)} steps done)" if rf.resumed else ""),
        )
        started = time.perf_counter()
        tasks = [(0, f"branch {branch.id}", tracker.n_targets)]
        with render.progress(show, tasks) as advance:
            advance(0, len(track.steps) + (track.failure is not None))
            steps = tracker.iter_steps(state) if track.failure is None else iter(())
            try:
                with sigterm_as_interrupt():
                    for outcome, after in steps:
                        # Durable before it is reported: one transaction per step.
                        rf.store.put("step", step_key(outcome.step), encode_step(outcome, after))
                        advance(0, 1)
                        track.add(outcome)
            except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM: keep the steps done
                stopped = exc
                track.interrupted = True
        wall = time.perf_counter() - started
        save_track(
            track,
            scenario,
            out,
            optimizer=choice.name,
            optimizer_options=choice.options,
            seed=seed,
            wall_time_s=wall,
            complete=stopped is None,
            command=["catsim", *argv],
        )
        rf.store.mark_complete(stopped is None)
    spec = scenario.catheter
    render.print_track(
        track,
        scenario.to_dict()["tracking"],
        title=render.plan_title(scenario.name, track),
        per_moment=strain_per_moment(spec.radius_cm, spec.bending_stiffness_nm2),
    )
    if stopped is not None:
        note(args, f"interrupted: partial results saved to {out}")
        note(args, f"  continue with: catsim track --resume {out}")
        return EXIT_TERMINATED if isinstance(stopped, Terminated) else EXIT_INTERRUPTED
    note(args, f"results saved to {out}")
    return EXIT_OK if track.success else EXIT_NONE
