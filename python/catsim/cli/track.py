"""``catsim track``: plan one trajectory along one branch, print the per-step plan
and the outcome, save the results folder.

The step loop here is a copy of :meth:`catsim.planning.tracking.Tracker.run`, run one
step at a time so that Ctrl-C keeps the steps already done (:func:`_run_steps`); it
goes once the tracker yields its steps itself.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

from catsim.cli import render
from catsim.cli.args import add_command, add_run_options, count_arg, parse_options
from catsim.cli.common import (
    EXIT_INTERRUPTED,
    EXIT_NONE,
    EXIT_OK,
    UsageError,
    check_optimizer,
    load_scenario,
    note,
    out_dir,
)

if TYPE_CHECKING:
    from catsim.planning.tracking import Tracker, TrackResult

EPILOG = """\
prints the per-step plan (moment of each actuator in N·m, insertion step and depth
in cm, d_tip and d_body in cm) and the outcome, and writes results.json and the
plan CSV to --out.

examples:
  catsim track --scenario scenario_1 --actuators 2
  catsim track --scenario tree_a --actuators 3 --branch 01101 --optimizer cobyla

exit status: 0 the trajectory completed, 3 it failed, 2 bad input, 130 interrupted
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
        required=True,
        metavar="NAME_OR_FILE",
        help="built-in scenario name (see 'catsim list') or a .toml scenario file",
    )
    p.add_argument(
        "--actuators",
        type=count_arg,
        required=True,
        metavar="N",
        help="number of actuators of the catheter",
    )
    p.add_argument(
        "--branch",
        metavar="ID",
        help="branch id, e.g. 01101 for a tree, main for a single centerline; "
        "default: the first branch",
    )
    add_run_options(p)


def _run_steps(tracker: Tracker, track: TrackResult, advance: Callable[[Any, int], None]) -> bool:
    """Run ``tracker`` from its initial state, appending to ``track``; False on Ctrl-C.

    The step loop of :meth:`Tracker.run`, one step at a time, so that an interrupt
    keeps the steps already done.
    """
    from catsim.planning.tracking import StepFailure

    state = tracker.initial_state()
    try:
        while state.steps_done < tracker.n_targets:
            outcome, state = tracker.step(state)
            advance(0, 1)
            if isinstance(outcome, StepFailure):
                track.failure = outcome
                break
            track.steps.append(outcome)
    except KeyboardInterrupt:
        return False
    return True


def run(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Track one branch; exit 0 when the trajectory completed, 3 when it failed."""
    cli_options = parse_options(args.opt)
    scenario = load_scenario(args.scenario)
    try:
        branch = (
            scenario.vessel.branch(args.branch)
            if args.branch is not None
            else scenario.vessel.branches[0]
        )
    except ValueError as exc:
        raise UsageError(f"--branch: {exc}") from None
    n = int(args.actuators)
    opt_name = args.optimizer or scenario.optimizer.name
    options = {**dict(scenario.optimizer.options), **cli_options}
    optimizer = check_optimizer(opt_name, options)
    out = out_dir(args, f"{scenario.name}-n{n}-{branch.id}")
    seed = scenario.seed if args.seed is None else args.seed

    from catsim.io import save_track
    from catsim.planning.tracking import Tracker, TrackResult

    tracker = Tracker.from_scenario(scenario, n, branch, optimizer, seed)
    track = TrackResult(branch.id, n, tracker.n_targets)
    note(
        args,
        f"catsim track: {scenario.name}, branch {branch.id}, {render.actuators(n)}, "
        f"{tracker.n_targets} steps, optimizer {opt_name}",
    )
    started = time.perf_counter()
    show = not args.quiet and render.is_tty(sys.stderr)
    with render.progress(show, [(0, f"branch {branch.id}", tracker.n_targets)]) as advance:
        complete = _run_steps(tracker, track, advance)
    wall = time.perf_counter() - started
    save_track(
        track,
        scenario,
        out,
        optimizer=opt_name,
        optimizer_options=options,
        seed=seed,
        wall_time_s=wall,
        complete=complete,
        command=["catsim", *argv],
    )
    render.print_track(
        track, scenario.to_dict()["tracking"], title=render.plan_title(scenario.name, track)
    )
    if not complete:
        note(args, f"interrupted: partial results saved to {out}")
        return EXIT_INTERRUPTED
    note(args, f"results saved to {out}")
    return EXIT_OK if track.success else EXIT_NONE
