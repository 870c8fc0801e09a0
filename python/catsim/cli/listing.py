"""``catsim list``: the built-in scenarios and the installed optimisers, one line each.

(The module is not called ``list``: that name would hide the builtin inside the
package.)
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from catsim.cli.args import add_command
from catsim.cli.common import EXIT_OK


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``list`` to the subcommands."""
    add_command(
        sub,
        "list",
        run,
        summary="list built-in scenarios and installed optimisers",
        description="List built-in scenarios and installed optimiser plugins, one line each.",
    )


def run(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Print the scenarios and optimisers; exit 0."""
    import warnings

    from catsim.optimizers import available_optimizers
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
