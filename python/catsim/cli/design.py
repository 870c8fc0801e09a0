"""``catsim design``: design optimisation (issue 13, item 4) -- not implemented yet.

The command exists so that its name is reserved and says so clearly; it runs nothing.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from catsim.cli.args import add_command
from catsim.cli.common import UsageError


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``design`` to the subcommands."""
    p = add_command(
        sub,
        "design",
        run,
        summary="optimise a catheter design (not implemented yet)",
        description="Optimise section lengths and bending directions for a given actuator "
        "count with an outer CMA-ES over sweep tasks. Not implemented yet: use "
        "'catsim sweep' with a grid of designs.",
    )
    p.add_argument("study", metavar="SWEEP.toml", nargs="?", help="the study file")


def run(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Refuse with a clear error (exit status 2)."""
    raise UsageError(
        "design optimisation is not implemented yet (issue 13, item 4); "
        "compare designs with 'catsim sweep SWEEP.toml' and a [designs] grid instead"
    )
