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
    "MAX_WORKERS",
    "add_command",
    "add_run_options",
    "cap_workers",
    "count_arg",
    "parse_actuators",
    "parse_options",
    "parse_patterns",
    "parse_strain",
    "positive_int",
    "seed_arg",
    "workers_arg",
    "wrap",
]

#: Most worker processes ``--workers`` accepts (the run caps them further at the
#: number of cores and of work units, see :func:`cap_workers`).
MAX_WORKERS = 1024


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


def parse_patterns(text: str, flag: str = "--bending") -> tuple[str, ...]:
    """Parse ``--bending``: bending pattern names separated by commas
    (``planar,alternating,helical``; method.md section 7).

    Raises
    ------
    UsageError
        For an empty item, an unknown name (with a suggestion) or a repeated one.
    """
    from catsim.planning.designs import NAMED_PATTERNS, check_patterns

    items = [t.strip() for t in str(text).split(",")]
    if not items or any(not t for t in items):
        raise UsageError(
            f"{flag} {text!r}: expected pattern names separated by commas, "
            f"e.g. {','.join(NAMED_PATTERNS)}"
        )
    try:
        return check_patterns(items, flag)
    except ValueError as exc:
        raise UsageError(f"{exc} (got {text!r})") from None


def parse_strain(text: str) -> float:
    """A strain for ``--strain-max``: a fraction (``0.3``) or a percentage (``30%``),
    greater than 0 (argparse type)."""
    raw = text.strip()
    scale = 0.01 if raw.endswith("%") else 1.0
    try:
        value = float(raw.removesuffix("%")) * scale
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a strain such as 0.3 or 30%, got {text!r}"
        ) from None
    if not (value > 0.0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"must be a finite strain > 0, got {text!r}")
    return value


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


#: Largest value of a positive integer option: one that fits a C int.
MAX_INT_ARG = 2**31 - 1


def _shown(text: str, value: int) -> str:
    return str(value) if len(text.strip()) <= 30 else f"a {len(text.strip())}-digit number"


def positive_int(text: str) -> int:
    """An integer from 1 to :data:`MAX_INT_ARG` (argparse type)."""
    value = _integer(text, "a positive integer")
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    if value > MAX_INT_ARG:
        raise argparse.ArgumentTypeError(
            f"must be from 1 to {MAX_INT_ARG}, got {_shown(text, value)}"
        )
    return value


def seed_arg(text: str) -> int:
    """A run seed from 0 to 2^63 - 1 (argparse type)."""
    value = _integer(text, "an integer >= 0")
    if not 0 <= value < 2**63:
        raise argparse.ArgumentTypeError(f"must be from 0 to 2^63 - 1, got {value}")
    return value


def workers_arg(text: str) -> int:
    """A worker count from 1 to :data:`MAX_WORKERS` (argparse type)."""
    value = _integer(text, "a positive integer")
    if not 1 <= value <= MAX_WORKERS:
        raise argparse.ArgumentTypeError(
            f"must be from 1 to {MAX_WORKERS}, got {_shown(text, value)}"
        )
    return value


def cap_workers(requested: int | None, cores: int | None, units: int) -> tuple[int, str | None]:
    """The worker processes a run starts, and a note when fewer than requested.

    Parameters
    ----------
    requested : int or None
        ``--workers`` (None: as many as there are cores).
    cores : int or None
        ``os.cpu_count()`` (None counts as 1).
    units : int
        The most units of work that can run at the same time (e.g. the branch
        groups of a selection); a worker beyond them would only wait.

    Returns
    -------
    (workers, note)
        ``min(requested, cores, units)``, at least 1; ``note`` says why when an
        explicit request was lowered, else None.

    Examples
    --------
    >>> cap_workers(1000, 8, 32)
    (8, 'note: --workers 1000 lowered to 8 (8 cores, 32 units of work)')
    >>> cap_workers(None, 8, 4)
    (4, None)
    """
    n_cores = max(1, int(cores or 1))
    n_units = max(1, int(units))
    want = n_cores if requested is None else int(requested)
    if want < 1:
        raise ValueError(f"workers must be >= 1, got {want}")
    workers = min(want, n_cores, n_units)
    if requested is None or workers == want:
        return workers, None
    unit_word = "unit" if n_units == 1 else "units"
    core_word = "core" if n_cores == 1 else "cores"
    return workers, (
        f"note: --workers {want} lowered to {workers} ({n_cores} {core_word}, "
        f"{n_units} {unit_word} of work)"
    )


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
