"""``catsim validate``: load and check a scenario, print its summary."""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from catsim.cli.args import add_command
from catsim.cli.common import EXIT_OK, check_scenario_optimizer, load_scenario


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``validate`` to the subcommands."""
    p = add_command(
        sub,
        "validate",
        run,
        summary="check a scenario file and summarise it",
        description="Load and validate a scenario and print its summary.",
        epilog="example:\n  catsim validate my_tree.toml\n\n"
        "exit status: 0 valid, 2 invalid (the message names the "
        "file and the field)",
    )
    p.add_argument("file", metavar="FILE", help="a .toml scenario file or a built-in name")


def run(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Print the scenario's summary; exit 0 (a bad scenario, optimiser name or
    option is exit 2)."""
    from catsim.scenario import describe

    scenario = load_scenario(args.file)
    check_scenario_optimizer(scenario)  # a ScenarioError: exit 2 like a bad field
    print(describe(scenario))
    return EXIT_OK
