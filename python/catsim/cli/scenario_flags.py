"""The scenario flags of ``select`` and ``track``: a centerline file instead of a TOML
scenario (``--centerline FILE --units mm --catheter-length 2 ... --set KEY=VALUE``), or
changes to a scenario's keys (``--tree tree_a --set tracking.gamma=0.5``).

The flags only collect values; :mod:`catsim.scenario.flags` builds the scenario and the
scenario checker judges it, so the messages are those of a scenario file.
"""

from __future__ import annotations

import argparse
from typing import Any

from catsim.cli.common import UsageError

__all__ = ["add_scenario_flags", "scenario_from_args", "uses_scenario_flags"]

_HELP = {
    "catheter-length": ("CM", "catheter length (cm)"),
    "catheter-radius": ("CM", "catheter radius (cm)"),
    "youngs-modulus": ("PA", "Young's modulus (Pa)"),
    "tip-threshold": ("CM", "tip threshold d_tip (cm)"),
    "body-threshold": ("CM", "body threshold d_body (cm)"),
    "moment-step-max": ("NM", "largest moment change per step (N·m)"),
    "moment-limit": ("NM", "actuator capacity |M| (N·m, optional)"),
    "spacing": ("CM", "spacing of the target points along the centerline (cm)"),
}


def _dest(flag: str) -> str:
    return "flag_" + flag.replace("-", "_")


def add_scenario_flags(parser: argparse.ArgumentParser) -> None:
    """Add ``--centerline``, ``--units``, the catheter / tracking flags and ``--set``."""
    from catsim.scenario.flags import FLAG_KEYS

    g = parser.add_argument_group(
        "a scenario without a TOML file",
        "track a centerline file (.vtp, .vtk, .mrk.json, .csv, .tsv, .npy, or a folder) with "
        "the catheter and tracking given here; any other scenario key with "
        "--set TABLE.KEY=VALUE (TOML syntax; a bare word is a string)",
    )
    g.add_argument("--centerline", metavar="FILE", help="the centerline file or folder")
    g.add_argument("--units", choices=("mm", "cm", "m"), help="its length unit (imaging data: mm)")
    for flag in FLAG_KEYS:
        metavar, text = _HELP[flag]
        table, key = FLAG_KEYS[flag]
        g.add_argument(
            f"--{flag}",
            dest=_dest(flag),
            type=float,
            metavar=metavar,
            help=f"{text}: {table}.{key}",
        )
    g.add_argument(
        "--set",
        dest="flag_set",
        action="append",
        default=[],
        metavar="TABLE.KEY=VALUE",
        help="set any scenario key, e.g. --set tracking.gamma=0.5 (repeatable)",
    )


def uses_scenario_flags(args: argparse.Namespace) -> bool:
    """Whether any scenario flag was given."""
    from catsim.scenario.flags import FLAG_KEYS

    given = [getattr(args, _dest(f), None) for f in FLAG_KEYS]
    return (
        getattr(args, "centerline", None) is not None
        or getattr(args, "units", None) is not None
        or bool(getattr(args, "flag_set", []))
        or any(v is not None for v in given)
    )


def scenario_from_args(args: argparse.Namespace, scenario_arg: str | None) -> Any:
    """The scenario the flags describe; usage errors for flags that do not fit together."""
    from catsim.scenario import ScenarioError
    from catsim.scenario.flags import (
        FLAG_KEYS,
        FlagError,
        scenario_from_flags,
        scenario_with_settings,
    )

    if args.resume is not None:
        raise UsageError("--resume continues the stored scenario: give no scenario flags with it")
    values = {f: getattr(args, _dest(f)) for f in FLAG_KEYS}
    try:
        if scenario_arg is not None:
            if args.centerline is not None or args.units is not None:
                raise UsageError(
                    f"a scenario ({scenario_arg!r}) and --centerline / --units exclude each "
                    "other: a scenario names its vessel and unit itself"
                )
            return scenario_with_settings(scenario_arg, values, args.flag_set)
        if args.centerline is None:
            raise UsageError(
                "the scenario flags need a vessel: --centerline FILE, or a scenario --tree NAME"
            )
        return scenario_from_flags(args.centerline, args.units, values, args.flag_set)
    except (FlagError, ScenarioError) as exc:
        raise UsageError(str(exc)) from None
