"""Command-line values: actuator counts, ``--opt KEY=VALUE`` pairs, the argparse
value types, and the run options that ``select`` and ``track`` share."""

from __future__ import annotations

import argparse
import re
import textwrap
from collections.abc import Callable, Sequence

from catsim.cli.common import UsageError
from catsim.scenario.spec import MAX_ACTUATORS  # the same limit as scenario files

__all__ = [
    "HELP_FORMATTER",
    "MAX_ACTUATORS",
    "add_command",
    "add_run_options",
    "count_arg",
    "parse_actuators",
    "parse_options",
    "positive_int",
    "seed_arg",
    "wrap",
]


#: Help formatter of every parser: descriptions and epilogs keep their line breaks.
HELP_FORMATTER = argparse.RawDescriptionHelpFormatter


def wrap(text: str) -> str:
    """Wrap a description for :data:`HELP_FORMATTER` (which keeps line breaks)."""
    return textwrap.fill(text, width=79)


def add_command(
    sub: argparse._SubParsersAction,
    name: str,
    run: Callable[[argparse.Namespace, Sequence[str]], int],
    *,
    summary: str,
    description: str,
    epilog: str | None = None,
) -> argparse.ArgumentParser:
    """Add the subcommand ``name``, run by ``run(args, argv)``.

    ``summary`` is its line in ``catsim --help``, ``description`` (wrapped) and
    ``epilog`` (as written) frame its own ``--help``.
    """
    p = sub.add_parser(
        name,
        help=summary,
        description=wrap(description),
        epilog=epilog,
        formatter_class=HELP_FORMATTER,
    )
    p.set_defaults(func=run)
    return p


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


def _integer(text: str, expected: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None


def count_arg(text: str) -> int:
    """An actuator count from 1 to :data:`MAX_ACTUATORS` (argparse type)."""
    value = _integer(text, "an integer")
    if not 1 <= value <= MAX_ACTUATORS:
        raise argparse.ArgumentTypeError(f"must be from 1 to {MAX_ACTUATORS}, got {value}")
    return value


def positive_int(text: str) -> int:
    """An integer >= 1 (argparse type)."""
    value = _integer(text, "a positive integer")
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def seed_arg(text: str) -> int:
    """A run seed from 0 to 2^63 - 1 (argparse type)."""
    value = _integer(text, "an integer >= 0")
    if not 0 <= value < 2**63:
        raise argparse.ArgumentTypeError(f"must be from 0 to 2^63 - 1, got {value}")
    return value


def add_run_options(p: argparse.ArgumentParser) -> None:
    """The options of a tracking run: optimiser, its options, seed, folder, quiet."""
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
        type=seed_arg,
        metavar="S",
        help="run seed (integer >= 0); default: the scenario's seed",
    )
    p.add_argument(
        "--out", metavar="DIR", help="results folder; default results/<scenario>-<timestamp>"
    )
    p.add_argument(
        "--quiet", action="store_true", help="no progress and no notes: print only the final table"
    )
