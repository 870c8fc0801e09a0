"""``catsim validate``: check a scenario, or a centerline network file, and summarise it."""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Sequence
from pathlib import Path

from catsim.cli.args import add_command
from catsim.cli.common import EXIT_OK, UsageError, check_scenario_optimizer, load_scenario


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``validate`` to the subcommands."""
    p = add_command(
        sub,
        "validate",
        run,
        summary="check a scenario or a centerline network file and summarise it",
        description="Load and validate a scenario and print its summary; or read a "
        "centerline network (.vtp, .vtk, .mrk.json, .csv, .tsv, .txt, or a folder of them) "
        "and print its branches, their lengths and lumen radii, how far the network is "
        "from a plane and, with --catheter-radius, where it is too narrow for the catheter.",
        epilog="examples:\n  catsim validate my_tree.toml\n"
        "  catsim validate aorta-centerline.vtp --units mm --catheter-radius 0.1\n\n"
        "exit status: 0 valid, 2 invalid (the message names the file and the field)",
    )
    p.add_argument(
        "file", metavar="FILE", help="a .toml scenario, a built-in name, or a network file"
    )
    net = p.add_argument_group("network files")
    net.add_argument(
        "--units",
        choices=("mm", "cm", "m"),
        help="length unit of the network file (required for one)",
    )
    net.add_argument(
        "--catheter-radius",
        type=float,
        metavar="CM",
        help="report the runs where the lumen radius is <= this catheter radius (cm) + margin",
    )
    net.add_argument(
        "--margin", type=float, default=0.0, metavar="CM", help="wall margin (cm, default 0)"
    )
    net.add_argument(
        "--inlet",
        default="auto",
        metavar="WHERE",
        help='the inlet: "auto" (the line start most lines share, default), an end point '
        "index K, LINE:start or LINE:end, or X,Y,Z in cm",
    )
    net.add_argument(
        "--outlets",
        metavar="NAMES",
        help="comma-separated line names to stop at (default: every end)",
    )
    net.add_argument(
        "--radius-array",
        default=None,
        metavar="NAME",
        help="VTK point array of the lumen radius (default MaximumInscribedSphereRadius)",
    )


def _is_network(name: str) -> bool:
    from catsim.vessels.readers import NETWORK_SUFFIXES

    path = Path(name)
    lower = path.name.lower()
    return path.is_dir() or any(lower.endswith(s) for s in NETWORK_SUFFIXES)


def _length(value: float | None, flag: str, *, zero: bool = False) -> float | None:
    if value is None:
        return None
    if not math.isfinite(value) or value < 0 or (value == 0 and not zero):
        kind = "non-negative" if zero else "positive"
        raise UsageError(f"{flag} must be a {kind} finite length in cm, got {value!r}")
    return value


def _inlet(text: str) -> object:
    """The ``--inlet`` value in the form :func:`~catsim.vessels.network.network_tree` takes."""
    if text == "auto":
        return "auto"
    if re.fullmatch(r"\d+", text):
        return int(text)
    name, sep, end = text.rpartition(":")
    if sep and end in ("start", "end") and name:
        return (name, end)
    parts = text.split(",")
    if len(parts) == 3:
        try:
            xyz = tuple(float(v) for v in parts)
        except ValueError:
            xyz = ()
        if len(xyz) == 3 and all(math.isfinite(v) for v in xyz):
            return xyz
    raise UsageError(
        f"--inlet {text!r}: give auto, an end point index K, LINE:start or LINE:end, "
        "or X,Y,Z in cm (three finite numbers)"
    )


def _validate_network(args: argparse.Namespace) -> int:
    from catsim.vessels.network import network_tree
    from catsim.vessels.network_summary import summarise_network
    from catsim.vessels.readers import VMTK_RADIUS_ARRAY, read_centerline_lines

    if args.units is None:
        raise UsageError(
            f"{args.file}: a network file needs --units (mm, cm or m; imaging data are "
            "usually in mm: --units mm)"
        )
    radius = _length(args.catheter_radius, "--catheter-radius")
    margin = _length(args.margin, "--margin", zero=True)
    lines = read_centerline_lines(
        args.file, units=args.units, radius_array=args.radius_array or VMTK_RADIUS_ARRAY
    )
    outlets = None if args.outlets is None else [o.strip() for o in args.outlets.split(",")]
    tree = network_tree(lines, inlet=_inlet(args.inlet), outlets=outlets)
    summary = summarise_network(tree, catheter_radius_cm=radius, margin_cm=margin or 0.0)
    print(f"{args.file}: {len(lines)} line(s) in {args.units}")
    print("\n".join(summary.lines()))
    return EXIT_OK


def run(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Print the scenario's or the network's summary; exit 0 (bad input is exit 2)."""
    if _is_network(args.file):
        return _validate_network(args)
    from catsim.scenario import describe

    flags = (args.units, args.catheter_radius, args.radius_array, args.outlets)
    if any(f is not None for f in flags) or args.inlet != "auto":
        raise UsageError(
            f"{args.file}: --units, --catheter-radius, --inlet, --outlets and --radius-array are "
            "for network files "
            "(.vtp, .vtk, .mrk.json, .csv, .tsv, .txt); a scenario states them itself"
        )
    scenario = load_scenario(args.file)
    check_scenario_optimizer(scenario)  # a ScenarioError: exit 2 like a bad field
    print(describe(scenario))
    return EXIT_OK
