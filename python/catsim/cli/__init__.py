"""The ``catsim`` command line: argument parsing and printing only.

Subcommands: ``select`` (actuator selection over a vessel tree), ``track`` (one
trajectory), ``report`` (print a results folder again), ``plot`` (figures from a
results folder), ``list`` (built-in scenarios and optimisers) and ``validate``
(check a scenario file). The work is done by :mod:`catsim.planning.selection`,
:mod:`catsim.planning.tracking`, :mod:`catsim.io.results` and :mod:`catsim.plotting`, which are
imported inside the subcommands so that ``catsim --help`` stays fast.

Output streams: stdout gets only the results (tables, the selected design, the
outcome); progress bars and notes go to stderr, progress only when stderr is a
terminal. Tables are drawn with ``rich`` when stdout is a terminal and as plain
aligned text otherwise, from the same rows.

Exit status: 0 success (a design was selected, the trajectory completed); 3 no
design selected / the trajectory failed; 2 bad input (scenario, optimiser, option,
argument, results folder); 130 interrupted (Ctrl-C; partial results are saved).
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import textwrap
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn, TextIO

from catsim import __version__

if TYPE_CHECKING:
    from catsim.planning.selection import ActuatorSummary
    from catsim.planning.tracking import TrackResult

__all__ = [
    "EXIT_INTERRUPTED",
    "EXIT_NONE",
    "EXIT_OK",
    "EXIT_USAGE",
    "UsageError",
    "build_parser",
    "main",
    "parse_actuators",
    "parse_options",
    "plain_table",
    "selection_line",
    "summary_rows",
    "track_outcome",
]

EXIT_OK = 0
EXIT_USAGE = 2
EXIT_NONE = 3
EXIT_INTERRUPTED = 130

#: Largest actuator count accepted on the command line (as in scenario files).
MAX_ACTUATORS = 64

SUMMARY_HEADER = (
    "actuators",
    "success rate (%)",
    "mean time / branch (s)",
    "mean discrepancy (cm)",
    "branches passed",
)


class UsageError(Exception):
    """Bad input: printed as one line ``catsim <command>: error: ...``, exit status 2."""


# ------------------------------------------------------------------------ input parsing


def parse_actuators(text: str) -> tuple[int, ...]:
    """Parse ``--actuators``: a count ``"2"``, a range ``"1-4"`` or a list ``"1,3,4"``.

    Ranges and counts can be mixed (``"1-2,4"``). The result is sorted, without
    duplicates.

    Raises
    ------
    UsageError
        For anything else, or a count outside 1..64.
    """
    counts: set[int] = set()
    what = (
        f"--actuators {text!r}: expected a count (2), a range (1-4) or a list (1,3,4) "
        f"of actuator counts from 1 to {MAX_ACTUATORS}"
    )
    tokens = [t.strip() for t in str(text).split(",")]
    if not tokens or any(not t for t in tokens):
        raise UsageError(what)
    for token in tokens:
        m = re.fullmatch(r"(\d+)(?:\s*-\s*(\d+))?", token)
        if m is None:
            raise UsageError(what)
        lo = int(m.group(1))
        hi = int(m.group(2)) if m.group(2) is not None else lo
        if lo > hi:
            raise UsageError(
                f"--actuators {text!r}: range {token!r} runs backwards (write {hi}-{lo})"
            )
        if lo < 1 or hi > MAX_ACTUATORS:
            raise UsageError(what)
        counts.update(range(lo, hi + 1))
    return tuple(sorted(counts))


def parse_options(pairs: Sequence[str] | None) -> dict[str, str]:
    """Parse repeated ``--opt KEY=VALUE`` into a dict of strings.

    Values stay strings: each optimiser coerces them to its declared option types
    (``"80"`` -> 80, ``"true"`` -> True, ``"none"`` -> None).

    Raises
    ------
    UsageError
        For an item without ``=`` or with an empty key.
    """
    out: dict[str, str] = {}
    for item in pairs or ():
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise UsageError(f"--opt {item!r}: expected KEY=VALUE, e.g. --opt sigma0=0.3")
        out[key.strip()] = value.strip()
    return out


def _count_arg(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if not 1 <= value <= MAX_ACTUATORS:
        raise argparse.ArgumentTypeError(f"must be from 1 to {MAX_ACTUATORS}, got {value}")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _seed_arg(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if not 0 <= value < 2**63:
        raise argparse.ArgumentTypeError(f"must be from 0 to 2^63 - 1, got {value}")
    return value


# ------------------------------------------------------------------------------ printing


def _is_tty(stream: TextIO) -> bool:
    """Whether ``stream`` is an interactive terminal (patched in tests)."""
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def _actuators(n: int) -> str:
    return f"{n} actuator{'s' if n != 1 else ''}"


def _fmt(value: float, spec: str, missing: str = "n/a") -> str:
    return missing if value is None or not math.isfinite(value) else format(value, spec)


def summary_rows(
    rows: Sequence[ActuatorSummary], done: Mapping[int, int] | None = None
) -> list[list[str]]:
    """Cells of the summary table, one list per actuator count (see :data:`SUMMARY_HEADER`).

    ``done`` (actuator count -> branches finished) marks a partial run: rates are
    still over all branches, and the last cell says how many were finished.
    """
    out = []
    for r in rows:
        passed = f"{r.branches_passed} / {r.branches_total}"
        if done is not None and done.get(r.n, 0) < r.branches_total:
            passed += f" ({done.get(r.n, 0)} done)"
        out.append(
            [
                str(r.n),
                _fmt(r.success_rate, ".1f"),
                _fmt(r.mean_time_s, ".3f"),
                _fmt(r.mean_discrepancy_cm, ".4f"),
                passed,
            ]
        )
    return out


def plain_table(
    header: Sequence[str], rows: Sequence[Sequence[str]], left: Sequence[int] = ()
) -> str:
    """An aligned plain-text table: ``|`` between columns, values right-aligned.

    Columns whose index is in ``left`` are left-aligned.
    """
    widths = [max([len(h)] + [len(r[i]) for r in rows]) for i, h in enumerate(header)]

    def line(cells: Sequence[str]) -> str:
        parts = [
            c.ljust(w) if i in left else c.rjust(w)
            for i, (c, w) in enumerate(zip(cells, widths, strict=True))
        ]
        return " | ".join(parts).rstrip()

    # Header cells are left-aligned so that the header line reads the same
    # whatever the width of the values below it.
    head = " | ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)).rstrip()
    out = [head, "-+-".join("-" * w for w in widths), *(line(r) for r in rows)]
    return "\n".join(out)


def _print_table(
    header: Sequence[str],
    rows: Sequence[Sequence[str]],
    *,
    title: str | None,
    left: Sequence[int] = (),
) -> None:
    out = sys.stdout
    if _is_tty(out):
        from rich.console import Console
        from rich.table import Table

        table = Table(title=title, header_style="bold")
        for i, h in enumerate(header):
            table.add_column(h, justify="left" if i in left else "right")
        for r in rows:
            table.add_row(*r)
        Console(file=out).print(table)
    else:
        print(plain_table(header, rows, left), file=out)


def selection_line(rows: Sequence[ActuatorSummary], selected: int | None, complete: bool) -> str:
    """The sentence naming the selected design (or why there is none)."""
    if not complete:
        return (
            "selected design: none (run interrupted before every branch was tracked; "
            "partial results)"
        )
    if selected is not None:
        return f"selected design: {_actuators(selected)} (smallest count with 100 % success)"
    top = max((r.n for r in rows), default=0)
    return f"selected design: none up to n = {top} (no actuator count reaches 100 % success)"


def _plan_table(track: TrackResult) -> tuple[list[str], list[list[str]]]:
    n = track.n_actuators
    header = [
        "step",
        "target s (cm)",
        *(f"M_{i} (N·m)" for i in range(1, n + 1)),
        "Δd (cm)",
        "depth (cm)",
        "d_tip (cm)",
        "d_body mean (cm)",
        "d_body max (cm)",
    ]
    rows = [
        [
            str(s.step),
            f"{s.target_arc:.3f}",
            *(f"{m:+.4f}" for m in s.moments),
            f"{s.insertion_step:.4f}",
            f"{s.depth:.4f}",
            f"{s.d_tip:.4f}",
            f"{s.d_body_mean:.4f}",
            f"{s.d_body_max:.4f}",
        ]
        for s in track.steps
    ]
    return header, rows


def track_outcome(track: TrackResult, tracking: Mapping[str, Any]) -> str:
    """The outcome of one trajectory: success, or the failing step with its best
    distances and which threshold was broken. ``tracking`` is the scenario's
    ``tracking`` table as in ``results.json``."""
    tip_limit = float(tracking["tip_threshold_cm"])
    body_limit = float(tracking["body_threshold_cm"])
    metric = str(tracking.get("body_metric", "max"))
    head = f"branch {track.branch}, {_actuators(track.n_actuators)}: "
    if track.success:
        return (
            head + f"success, {track.steps_completed} / {track.n_targets} steps, "
            f"discrepancy {_fmt(track.discrepancy, '.4f')} cm, "
            f"time {track.total_time_s:.3f} s"
        )
    f = track.failure
    if f is None:
        return head + (
            f"incomplete (interrupted), {track.steps_completed} / {track.n_targets} steps done"
        )
    d_body = f.d_body_max if metric == "max" else f.d_body_mean
    broken = ", ".join(
        f"d_tip {_fmt(f.d_tip, '.4f')} > {tip_limit:g} cm"
        if b == "d_tip"
        else f"d_body ({metric}) {_fmt(d_body, '.4f')} > {body_limit:g} cm"
        for b in f.broken
    )
    return (
        head + f"failed at step {f.step} of {track.n_targets} (target at s = "
        f"{f.target_arc:.3f} cm): best d_tip = {_fmt(f.d_tip, '.4f')} cm, "
        f"d_body mean / max = {_fmt(f.d_body_mean, '.4f')} / "
        f"{_fmt(f.d_body_max, '.4f')} cm; broken: {broken}"
    )


def _print_summary(
    rows: Sequence[ActuatorSummary],
    selected: int | None,
    complete: bool,
    title: str | None,
    done: Mapping[int, int],
) -> None:
    _print_table(SUMMARY_HEADER, summary_rows(rows, None if complete else done), title=title)
    print(selection_line(rows, selected, complete), file=sys.stdout)


def _print_track(track: TrackResult, tracking: Mapping[str, Any], title: str | None) -> None:
    header, rows = _plan_table(track)
    _print_table(header, rows, title=title)
    print(track_outcome(track, tracking), file=sys.stdout)


def _note(args: argparse.Namespace, message: str) -> None:
    """A note for the user on stderr (not with --quiet)."""
    if not getattr(args, "quiet", False):
        print(message, file=sys.stderr)


@contextmanager
def _progress(
    enabled: bool, tasks: Sequence[tuple[Any, str, int]]
) -> Iterator[Callable[[Any, int], None]]:
    """A rich progress display on stderr, one bar per task ``(key, label, total)``.

    Yields ``advance(key, k)``; a no-op when ``enabled`` is False.
    """
    if not enabled:
        yield lambda key, k: None
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    progress = Progress(
        TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
        TextColumn("elapsed"), TimeElapsedColumn(), TextColumn("remaining"),
        TimeRemainingColumn(), console=Console(stderr=True),
    )  # fmt: skip
    with progress:
        ids = {key: progress.add_task(label, total=total) for key, label, total in tasks}
        yield lambda key, k: progress.advance(ids[key], k)


# ------------------------------------------------------------------------------ commands


def _load_scenario(name: str) -> Any:
    from catsim.scenario import ScenarioError, load_scenario

    try:
        return load_scenario(name)
    except ScenarioError as exc:
        raise UsageError(str(exc)) from None


def _check_optimizer(name: str, options: Mapping[str, Any]) -> Any:
    from catsim.optimizers.base import create_optimizer

    try:
        return create_optimizer(name, options)
    except (ValueError, TypeError) as exc:
        raise UsageError(str(exc)) from None


def _out_dir(args: argparse.Namespace, scenario_name: str) -> Path:
    from catsim.io.results import default_out_dir

    out = Path(args.out) if args.out else default_out_dir(scenario_name)
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {str(out)!r}: exists and is not a folder")
    return out


def _cmd_select(args: argparse.Namespace, argv: Sequence[str]) -> int:
    counts = parse_actuators(args.actuators) if args.actuators else None
    cli_options = parse_options(args.opt)
    scenario = _load_scenario(args.tree)
    opt_name = args.optimizer or scenario.optimizer.name
    _check_optimizer(opt_name, {**dict(scenario.optimizer.options), **cli_options})
    out = _out_dir(args, scenario.name)

    from catsim.io.results import save_selection
    from catsim.planning import selection

    counts = counts or tuple(scenario.catheter.actuator_counts)
    n_branches = len(scenario.vessel.branches)
    show = not args.quiet and _is_tty(sys.stderr)
    _note(
        args,
        f"catsim select: {scenario.name}, {n_branches} branch"
        f"{'es' if n_branches != 1 else ''}, actuators {', '.join(map(str, counts))}, "
        f"optimizer {opt_name}",
    )
    tasks = [(n, f"n = {n}", n_branches) for n in counts]
    with _progress(show, tasks) as advance:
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
    _print_summary(
        rows,
        result.selected_actuators,
        result.complete,
        title=f"{scenario.name}: actuator selection",
        done={n: len(result.tracks.get(n, {})) for n in counts},
    )
    if not result.complete:
        _note(args, f"interrupted: partial results saved to {out}")
        return EXIT_INTERRUPTED
    _note(args, f"results saved to {out} (wall time {result.wall_time_s:.1f} s)")
    return EXIT_OK if result.selected_actuators is not None else EXIT_NONE


def _cmd_track(args: argparse.Namespace, argv: Sequence[str]) -> int:
    cli_options = parse_options(args.opt)
    scenario = _load_scenario(args.scenario)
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
    optimizer = _check_optimizer(opt_name, options)
    out = _out_dir(args, f"{scenario.name}-n{n}-{branch.id}")
    seed = scenario.seed if args.seed is None else args.seed

    from catsim.io.results import save_track
    from catsim.model.catheter import Catheter
    from catsim.model.centerline import Centerline
    from catsim.planning.tracking import StepFailure, Tracker, TrackResult

    spec = scenario.catheter
    catheter = Catheter(
        spec.length_cm, spec.radius_cm, spec.youngs_modulus_pa, section_lengths=spec.sections_for(n)
    )
    # The step loop of catsim.tracking.track, run here one step at a time so that
    # Ctrl-C keeps the steps already done.
    tracker = Tracker(Centerline(branch.points), catheter, scenario.tracking, optimizer, seed)
    track = TrackResult(branch.id, n, tracker.n_targets)
    state = tracker.initial_state()
    complete = True
    _note(
        args,
        f"catsim track: {scenario.name}, branch {branch.id}, {_actuators(n)}, "
        f"{tracker.n_targets} steps, optimizer {opt_name}",
    )
    started = time.perf_counter()
    show = not args.quiet and _is_tty(sys.stderr)
    try:
        with _progress(show, [(0, f"branch {branch.id}", tracker.n_targets)]) as advance:
            while state.steps_done < tracker.n_targets:
                outcome, state = tracker.step(state)
                advance(0, 1)
                if isinstance(outcome, StepFailure):
                    track.failure = outcome
                    break
                track.steps.append(outcome)
    except KeyboardInterrupt:
        complete = False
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
    _print_track(
        track,
        scenario.to_dict()["tracking"],
        title=f"{scenario.name}: plan for branch {branch.id}, {_actuators(n)}",
    )
    if not complete:
        _note(args, f"interrupted: partial results saved to {out}")
        return EXIT_INTERRUPTED
    _note(args, f"results saved to {out}")
    return EXIT_OK if track.success else EXIT_NONE


def _load_results(folder: str) -> dict[str, Any]:
    from catsim.io.results import ResultsError, load_results

    try:
        return load_results(folder)
    except ResultsError as exc:
        raise UsageError(str(exc)) from None


def _default_count(data: Mapping[str, Any]) -> int:
    """The actuator count a figure or plan shows by default: the selected design,
    else the largest count tried."""
    if data.get("selected_actuators") is not None:
        return int(data["selected_actuators"])
    return max(int(n) for n in data["actuator_counts"])


def _pick_track(data: Mapping[str, Any], n: int | None, branch: str | None) -> TrackResult:
    from catsim.io.results import ResultsError, track_from_results

    n = _default_count(data) if n is None else n
    branch = data["branch_ids"][0] if branch is None else branch
    try:
        return track_from_results(data, n, branch)
    except ResultsError as exc:
        raise UsageError(str(exc)) from None


def _cmd_report(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from catsim.io.results import summary_from_results

    data = _load_results(args.folder)
    name = data["scenario"].get("name", "scenario")
    tracking = data["scenario"]["tracking"]
    if data["kind"] == "track" or args.branch is not None or args.actuators is not None:
        track = _pick_track(data, args.actuators, args.branch)
        _print_track(
            track,
            tracking,
            title=f"{name}: plan for branch {track.branch}, {_actuators(track.n_actuators)}",
        )
        if not data["complete"]:
            _note(args, "note: this run was interrupted (partial results)")
        return EXIT_OK
    rows = summary_from_results(data)
    _print_summary(
        rows,
        data["selected_actuators"],
        data["complete"],
        title=f"{name}: actuator selection",
        done={int(n): len(v) for n, v in data["tracks"].items()},
    )
    return EXIT_OK


def _cmd_plot(args: argparse.Namespace, argv: Sequence[str]) -> int:
    data = _load_results(args.folder)
    from catsim import plotting

    out = Path(args.out) if args.out else Path(data["_path"]) / "figures"
    n = _default_count(data) if args.actuators is None else args.actuators
    branch = data["branch_ids"][0] if args.branch is None else args.branch
    _pick_track(data, n, branch)  # a clear error for a missing trajectory
    if args.animate is not None:
        _pick_track(data, n, args.animate)
    written = plotting.make_figures(
        data, out, n=n, branch=branch, every=args.every, animate=args.animate
    )
    for path in written:
        print(path)
    return EXIT_OK


def _cmd_list(args: argparse.Namespace, argv: Sequence[str]) -> int:
    import warnings

    from catsim.optimizers.base import available_optimizers
    from catsim.scenario import ScenarioError, builtin_scenarios, load_scenario

    print("Built-in scenarios:")
    for name, path in builtin_scenarios().items():
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                sc = load_scenario(path)
            nb = len(sc.vessel.branches)
            line = (
                sc.description or "(no description)"
            ) + f" [{nb} branch{'es' if nb != 1 else ''}]"
        except ScenarioError as exc:
            line = f"(invalid: {exc.reason})"
        print(f"  {name:<14} {line}")
    print("Optimizers:")
    for name, text in available_optimizers().items():
        print(f"  {name:<14} {text or '(no description)'}")
    return EXIT_OK


def _cmd_validate(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from catsim.scenario import describe

    print(describe(_load_scenario(args.file)))
    return EXIT_OK


# -------------------------------------------------------------------------------- parser


def _wrap(text: str) -> str:
    """Wrap a description for the raw help formatter (which keeps line breaks)."""
    return textwrap.fill(text, width=79)


class _Parser(argparse.ArgumentParser):
    """An argparse parser whose errors are one line on stderr, exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


_FORMATTER = argparse.RawDescriptionHelpFormatter

_MAIN_EPILOG = """\
examples:
  catsim list                                  built-in scenarios and optimisers
  catsim validate my_tree.toml                 check a scenario file and summarise it
  catsim select --tree tree_a                  actuator selection, 1-4 actuators
  catsim select --tree tree_a --actuators 1,2 --optimizer cobyla --out results/a
  catsim track --scenario scenario_1 --actuators 2
  catsim report results/a                      print the table of a results folder again
  catsim plot results/a --animate 01101        figures (PNG, SVG) and a GIF

exit status: 0 ok, 2 bad input, 3 no design selected / trajectory failed,
130 interrupted (partial results are saved)
"""

_SELECT_EPILOG = """\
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

_TRACK_EPILOG = """\
prints the per-step plan (moment of each actuator in N·m, insertion step and depth
in cm, d_tip and d_body in cm) and the outcome, and writes results.json and the
plan CSV to --out.

examples:
  catsim track --scenario scenario_1 --actuators 2
  catsim track --scenario tree_a --actuators 3 --branch 01101 --optimizer cobyla

exit status: 0 the trajectory completed, 3 it failed, 2 bad input, 130 interrupted
"""

_REPORT_EPILOG = """\
examples:
  catsim report results/tree_a-20250101-120000
  catsim report results/a --actuators 2 --branch 01101     one trajectory's plan
"""

_PLOT_EPILOG = """\
writes into DIR/figures (or --out): tree.png/.svg (branches coloured by the first
actuator count that tracks them), shapes_n<N>_<ID>.png/.svg (catheter shapes over
the centerline), plan_n<N>_<ID>.png/.svg (moments, depth, distances per step), and
with --animate animation_n<N>_<ID>.gif.

examples:
  catsim plot results/a
  catsim plot results/a --branch 01101 --actuators 2 --every 5 --animate 01101
"""


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--optimizer",
        metavar="NAME",
        help="optimiser plugin (see 'catsim list'); default: the scenario's",
    )
    p.add_argument(
        "--opt",
        action="append",
        metavar="KEY=VALUE",
        default=[],
        help="optimiser option, repeatable, merged over the scenario's options "
        "(e.g. --opt sigma0=0.3)",
    )
    p.add_argument(
        "--seed",
        type=_seed_arg,
        metavar="S",
        help="run seed (integer >= 0); default: the scenario's seed",
    )
    p.add_argument(
        "--out", metavar="DIR", help="results folder; default results/<scenario>-<timestamp>"
    )
    p.add_argument(
        "--quiet", action="store_true", help="no progress and no notes: print only the final table"
    )


def build_parser() -> argparse.ArgumentParser:
    """The ``catsim`` argument parser with all subcommands."""
    parser = _Parser(
        prog="catsim",
        formatter_class=_FORMATTER,
        epilog=_MAIN_EPILOG,
        description=_wrap(
            "Simulator and planner for multi-actuator soft catheter "
            "robots: per-step plans and actuator selection over "
            "vessel trees."
        ),
    )
    parser.add_argument("--version", action="version", version=f"catsim {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    p = sub.add_parser(
        "select",
        help="choose the number of actuators for a vessel tree",
        description=_wrap(
            "Track every branch of a vessel for each actuator count "
            "and select the smallest count that tracks all of them."
        ),
        epilog=_SELECT_EPILOG,
        formatter_class=_FORMATTER,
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
    _add_common(p)
    p.add_argument(
        "--workers",
        type=_positive_int,
        metavar="N",
        help="worker processes (default: the number of cores; 1 = no pool)",
    )
    p.add_argument(
        "--independent",
        action="store_true",
        help="track each branch alone instead of sharing the steps of common "
        "prefixes (same results, more work; for checking)",
    )
    p.set_defaults(func=_cmd_select)

    p = sub.add_parser(
        "track",
        help="plan one trajectory along one branch",
        description=_wrap(
            "Track one branch of a scenario with one catheter design and print the per-step plan."
        ),
        epilog=_TRACK_EPILOG,
        formatter_class=_FORMATTER,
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
        type=_count_arg,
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
    _add_common(p)
    p.set_defaults(func=_cmd_track)

    p = sub.add_parser(
        "report",
        help="print the results of a results folder again",
        description=_wrap(
            "Print the summary table and selected design (or a "
            "trajectory's plan) from DIR/results.json."
        ),
        epilog=_REPORT_EPILOG,
        formatter_class=_FORMATTER,
    )
    p.add_argument("folder", metavar="DIR", help="results folder written by select or track")
    p.add_argument(
        "--actuators",
        type=_count_arg,
        metavar="N",
        help="print the plan of one trajectory with N actuators "
        "(default with --branch: the selected design)",
    )
    p.add_argument(
        "--branch",
        metavar="ID",
        help="print the plan of this branch (default with --actuators: the first)",
    )
    p.set_defaults(func=_cmd_report)

    p = sub.add_parser(
        "plot",
        help="draw figures from a results folder",
        description=_wrap("Draw figures (PNG and SVG) and an optional GIF from DIR/results.json."),
        epilog=_PLOT_EPILOG,
        formatter_class=_FORMATTER,
    )
    p.add_argument("folder", metavar="DIR", help="results folder written by select or track")
    p.add_argument(
        "--branch", metavar="ID", help="branch of the trajectory figures (default: the first)"
    )
    p.add_argument(
        "--actuators",
        type=_count_arg,
        metavar="N",
        help="actuator count of the trajectory figures (default: the selected "
        "design, else the largest count)",
    )
    p.add_argument(
        "--every",
        type=_positive_int,
        metavar="K",
        help="draw the catheter at every K-th step (default: about 12 shapes)",
    )
    p.add_argument(
        "--animate",
        metavar="BRANCH",
        help="also write a GIF of the catheter moving along this branch",
    )
    p.add_argument("--out", metavar="DIR2", help="figure folder (default DIR/figures)")
    p.set_defaults(func=_cmd_plot)

    p = sub.add_parser(
        "list",
        help="list built-in scenarios and installed optimisers",
        description=_wrap(
            "List built-in scenarios and installed optimiser plugins, one line each."
        ),
        formatter_class=_FORMATTER,
    )
    p.set_defaults(func=_cmd_list)

    p = sub.add_parser(
        "validate",
        help="check a scenario file and summarise it",
        description=_wrap("Load and validate a scenario and print its summary."),
        epilog="example:\n  catsim validate my_tree.toml\n\n"
        "exit status: 0 valid, 2 invalid (the message names the "
        "file and the field)",
        formatter_class=_FORMATTER,
    )
    p.add_argument("file", metavar="FILE", help="a .toml scenario file or a built-in name")
    p.set_defaults(func=_cmd_validate)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``catsim`` command line.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status (see the module docstring).
    """
    args_list = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        args = parser.parse_args(args_list)
    except SystemExit as exc:  # --help, --version, usage errors: keep their status
        return int(exc.code) if isinstance(exc.code, int) else EXIT_USAGE
    if args.command is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        return int(args.func(args, args_list))
    except UsageError as exc:
        print(f"catsim {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"catsim {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
