"""What every ``catsim`` command shares: exit statuses, the usage error, notes on
stderr, and loading the inputs a command names (scenario, optimiser, folders).

Heavy modules (the scenario schema, the optimisers, the results reader) are
imported inside the helpers so that ``catsim --help`` stays fast.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from catsim.errors import CatsimError

if TYPE_CHECKING:
    from catsim.io.results import RunResults
    from catsim.optimizers import OptimizerChoice
    from catsim.planning.records import TrackResult

__all__ = [
    "EXIT_INTERRUPTED",
    "EXIT_NONE",
    "EXIT_OK",
    "EXIT_USAGE",
    "UsageError",
    "check_optimizer",
    "check_scenario_optimizer",
    "load_results",
    "load_scenario",
    "note",
    "pick_track",
]

EXIT_OK = 0
EXIT_USAGE = 2
EXIT_NONE = 3
EXIT_INTERRUPTED = 130


class UsageError(CatsimError):
    """Bad input: printed as one line ``catsim <command>: error: ...``, exit status 2."""


def note(args: argparse.Namespace, message: str) -> None:
    """A note for the user on stderr (not with --quiet)."""
    if not getattr(args, "quiet", False):
        print(message, file=sys.stderr)


def load_scenario(name: str) -> Any:
    """The scenario ``name`` (built-in name or file); a bad one is a usage error."""
    from catsim.scenario import ScenarioError
    from catsim.scenario import load_scenario as load

    try:
        return load(name)
    except ScenarioError as exc:
        raise UsageError(str(exc)) from None


def check_optimizer(name: str, options: Mapping[str, Any]) -> OptimizerChoice:
    """The optimiser ``name`` with ``options``, validated once (an
    :class:`~catsim.optimizers.OptimizerChoice`); a bad name or option is a usage error."""
    from catsim.optimizers import resolve_optimizer

    try:
        return resolve_optimizer(name, options)
    except (ValueError, TypeError) as exc:
        raise UsageError(str(exc)) from None


def check_scenario_optimizer(scenario: Any) -> Any:
    """The scenario's own optimiser, resolved; a bad name or option is a
    :class:`~catsim.scenario.ScenarioError` at ``optimizer.name`` or
    ``optimizer.options.<option>`` (exit 2)."""
    import re

    from catsim.optimizers import resolve_optimizer
    from catsim.scenario import ScenarioError

    spec = scenario.optimizer
    try:
        return resolve_optimizer(spec.name, dict(spec.options))
    except (ValueError, TypeError) as exc:
        reason = str(exc).removeprefix(f"optimizer {spec.name!r}: ")
        option = re.search(r"option '([^']+)'", reason)
        key = None if option is None else option.group(1)
        if key is not None and key.strip().replace("-", "_") in spec.options:
            key = key.strip().replace("-", "_")
        if key is not None and key in spec.options:
            raise ScenarioError(
                scenario.source, f"optimizer.options.{key}", reason, spec.options[key]
            ) from None
        if key is not None:  # an option the plugin does not declare, spelled otherwise
            raise ScenarioError(scenario.source, "optimizer.options", reason) from None
        raise ScenarioError(scenario.source, "optimizer.name", reason, spec.name) from None


def load_results(folder: str) -> RunResults:
    """The results of a results folder (a bad folder raises ``ResultsError``, exit 2)."""
    from catsim.io import load_results as load

    return load(folder)


def pick_track(
    results: RunResults, n: int | None, branch: str | None, pattern: str | None = None
) -> TrackResult:
    """The trajectory a plan or figure shows: ``n`` actuators (default: the selected
    design, else the largest count tried) with bending ``pattern`` (default: that
    design's, else planar) along ``branch`` (default: the first)."""
    n = results.default_actuators if n is None else n
    branch = results.branch_ids[0] if branch is None else branch
    return results.track(n, branch, pattern)
