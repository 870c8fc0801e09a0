"""``catsim plot``: figures (PNG, SVG) and an optional GIF from a results folder."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from catsim.cli.args import add_command, count_arg, parse_patterns, positive_int
from catsim.cli.common import EXIT_OK, UsageError, load_results, note
from catsim.errors import CatsimError

if TYPE_CHECKING:
    from catsim.io.results import RunResults

EPILOG = """\
writes into DIR/figures (or --out): tree.png/.svg (branches coloured by the first
actuator count that tracks them), shapes_n<N>_<ID>.png/.svg (catheter shapes over
the centerline), plan_n<N>_<ID>.png/.svg (moments, depth, distances per step), and
with --animate animation_n<N>_<ID>.gif; <N> is the design, e.g. 3 or 3-helical.
A 3D run draws each geometry figure as the x-y, x-z and y-z projections and a 3D
view; lumen walls are drawn where the vessel has radii.

--html [OUT] writes instead one self-contained interactive page (default
DIR/figures/catsim.html; needs plotly: pip install catsim[html]): turn the vessel
in 3D, step through the plan with a slider, switch branch and design.

examples:
  catsim plot results/a
  catsim plot results/a --branch 01101 --actuators 2 --every 5 --animate 01101
  catsim plot results/a --html
  catsim plot results/b3d --actuators 4 --bending helical
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``plot`` to the subcommands."""
    p = add_command(
        sub,
        "plot",
        run,
        summary="draw figures from a results folder",
        description="Draw figures (PNG and SVG) and an optional GIF from DIR/results.json.",
        epilog=EPILOG,
    )
    p.add_argument("folder", metavar="DIR", help="results folder written by select or track")
    p.add_argument(
        "--branch", metavar="ID", help="branch of the trajectory figures (default: the first)"
    )
    p.add_argument(
        "--actuators",
        type=count_arg,
        metavar="N",
        help="actuator count of the trajectory figures (default: the selected "
        "design, else the largest count)",
    )
    p.add_argument(
        "--bending",
        metavar="PATTERN",
        help="bending pattern of the trajectory figures in a run of several patterns "
        "(planar, alternating, helical; default: that of the default design)",
    )
    p.add_argument(
        "--every",
        type=positive_int,
        metavar="K",
        help="draw the catheter at every K-th step (default: about 12 shapes)",
    )
    p.add_argument(
        "--animate",
        metavar="BRANCH",
        help="also write a GIF of the catheter moving along this branch",
    )
    p.add_argument("--out", metavar="DIR2", help="figure folder (default DIR/figures)")
    p.add_argument(
        "--html",
        nargs="?",
        const="",
        metavar="OUT",
        help="write one interactive page (plotly) instead of the figures, to OUT "
        "(default: catsim.html in the figure folder)",
    )


def _default_trajectory(results: RunResults, args: argparse.Namespace) -> tuple[int, str] | None:
    """The (count, branch) the figures show: as asked, else the default one
    (:func:`~catsim.cli.common.pick_track`) or, in an interrupted run that lacks it,
    the largest count and first branch that were tracked, with a note. None when the
    run has no trajectory at all and none was asked for."""
    n = results.default_actuators if args.actuators is None else args.actuators
    branch = results.branch_ids[0] if args.branch is None else args.branch
    if args.actuators is not None or branch in results.tracks.get(n, {}):
        return n, branch
    tracked = [k for k in results.actuator_counts if results.tracks.get(k)]
    if args.branch is not None:
        tracked = [k for k in tracked if args.branch in results.tracks[k]]
    if not tracked:
        if args.branch is not None:
            return n, branch  # results.track names what exists
        note(args, f"note: {_missing(results, n)}; no trajectory was tracked: tree figure only")
        return None
    got = tracked[-1]
    got_branch = branch if args.branch is not None else next(iter(results.tracks[got]))
    note(
        args,
        f"note: {_missing(results, n, branch)}; showing {got} actuators, branch {got_branch!r}",
    )
    return got, got_branch


def _missing(results: RunResults, n: int, branch: str | None = None) -> str:
    done = sum(len(t) for t in results.tracks.values())
    total = len(results.actuator_counts) * len(results.branch_ids)
    state = "interrupted run" if not results.complete else "run"
    which = f"{n} actuators" + ("" if branch is None else f", branch {branch!r}")
    return f"{state} ({done} of {total} trajectories): no trajectory with {which}"


def run(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Write the figures and print their paths, one a line; exit 0.

    The default trajectory of an interrupted run may be missing: then the largest
    actuator count that was tracked is shown, and a note says what is missing.
    """
    from catsim.sweep.folder import is_sweep_folder

    if is_sweep_folder(args.folder):
        raise UsageError(
            f"{args.folder} holds a sweep: 'catsim report {args.folder}' draws its figures"
        )
    results = load_results(args.folder)
    from catsim import plotting

    out = Path(args.out) if args.out else results.folder / "figures"
    if args.html is not None:
        print(_write_page(results, args, out))
        return EXIT_OK
    picked = _default_trajectory(results, args)
    if picked is not None and args.bending is not None:
        picked = (results.design(picked[0], _one_pattern(args.bending)), picked[1])
    if picked is None:
        written = plotting.save_figure(plotting.plot_tree(results), out / "tree")
    else:
        n, branch = picked
        results.track(n, branch)  # a clear error for a missing trajectory
        if args.animate is not None:
            results.track(n, args.animate)
        try:
            written = plotting.make_figures(
                results, out, n=n, branch=branch, every=args.every, animate=args.animate
            )
        except OSError as exc:
            raise CatsimError(f"cannot write the figures: {exc}", field="--out") from None
    for path in written:
        print(path)
    return EXIT_OK


def _one_pattern(text: str) -> str:
    """``--bending``: exactly one pattern name."""
    names = parse_patterns(text)
    if len(names) != 1:
        raise UsageError(f"--bending {text!r}: the figures show one pattern")
    return names[0]


def _write_page(results: RunResults, args: argparse.Namespace, out: Path) -> Path:
    """``--html``: the interactive page, opened at --actuators / --branch when given."""
    from catsim.plotting.html import write_html

    for flag, value in (
        ("--every", args.every),
        ("--animate", args.animate),
        ("--bending", args.bending),
    ):
        if value is not None:
            raise CatsimError(
                f"{flag} applies to the figures; --html writes the interactive page only",
                field=flag,
                value=value,
            )
    if args.branch is not None and args.branch not in results.branch_ids:
        results.track(results.default_actuators, args.branch)  # names the branches there are
    if args.actuators is not None and args.actuators not in results.tracks:
        results.track(args.actuators, args.branch or results.branch_ids[0])
    path = Path(args.html) if args.html else out / "catsim.html"
    if path.is_dir():
        raise CatsimError(
            "is a folder; give the page's file name, e.g. " + str(path / "catsim.html"),
            field="--html",
            value=str(path),
        )
    try:
        return write_html(results, path, design=args.actuators, branch=args.branch)
    except OSError as exc:
        raise CatsimError(f"cannot write the page: {exc}", field="--html") from None
