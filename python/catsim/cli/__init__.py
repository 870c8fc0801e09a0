"""The ``catsim`` command line: argument parsing and printing only.

Subcommands, one module each: ``select`` (actuator selection over a vessel tree),
``track`` (one trajectory), ``report`` (print a results folder again), ``plot``
(figures from a results folder), ``list`` (built-in scenarios and optimisers; module
:mod:`~catsim.cli.listing`) and ``validate`` (check a scenario file). This module, the
hub, builds the parser and dispatches; :mod:`~catsim.cli.render`
prints; :mod:`~catsim.cli.args` and :mod:`~catsim.cli.common` hold what the commands
share. The work is done by :mod:`catsim.planning`, :mod:`catsim.io.results` and
:mod:`catsim.plotting`, which are imported inside the commands so that
``catsim --help`` stays fast.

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
import sys
import warnings
from collections.abc import Sequence
from typing import NoReturn

from catsim import __version__
from catsim.cli import design, listing, plot, report, select, sweep, track, validate
from catsim.cli.args import HELP_FORMATTER, MAX_ACTUATORS, parse_actuators, parse_options, wrap
from catsim.cli.common import EXIT_INTERRUPTED, EXIT_NONE, EXIT_OK, EXIT_USAGE, UsageError
from catsim.cli.render import plain_table, selection_line, summary_rows, track_outcome
from catsim.errors import CatsimError

__all__ = [
    "EXIT_INTERRUPTED",
    "EXIT_NONE",
    "EXIT_OK",
    "EXIT_USAGE",
    "MAX_ACTUATORS",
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

#: The subcommand modules, in the order ``catsim --help`` lists them. Each has
#: ``add_parser(subparsers)``, which sets ``func`` to its ``run(args, argv)``.
COMMANDS = (select, track, report, plot, listing, validate, sweep, design)

MAIN_EPILOG = """\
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


class _Parser(argparse.ArgumentParser):
    """An argparse parser whose errors are one line on stderr, exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``catsim`` argument parser with all subcommands."""
    parser = _Parser(
        prog="catsim",
        formatter_class=HELP_FORMATTER,
        epilog=MAIN_EPILOG,
        description=wrap(
            "Simulator and planner for multi-actuator soft catheter "
            "robots: per-step plans and actuator selection over "
            "vessel trees."
        ),
    )
    parser.add_argument("--version", action="version", version=f"catsim {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for command in COMMANDS:
        command.add_parser(sub)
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
    plain = warnings.formatwarning
    warnings.formatwarning = _format_warning
    try:
        return int(args.func(args, args_list))
    except CatsimError as exc:  # bad input: usage, scenario, results folder
        print(f"catsim {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM where a command turns it into one
        from catsim.planning.process_guard import Terminated

        print(f"catsim {args.command}: interrupted", file=sys.stderr)
        return 143 if isinstance(exc, Terminated) else EXIT_INTERRUPTED
    finally:
        warnings.formatwarning = plain


def _format_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    line: str | None = None,
) -> str:
    """A warning for a user: ``catsim: warning: <message>`` (no source file or line:
    the message names the input it is about)."""
    return f"catsim: warning: {message}\n"
