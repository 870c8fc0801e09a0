"""A scenario from command-line flags, without a TOML file (issue 11: "Without TOML").

``catsim select --centerline FILE --units mm --catheter-length 2 ...`` builds the same
tables a scenario file holds and sends them through the one checker
(:func:`~catsim.scenario.parse.build_scenario`), so a bad value gets the message a
file would get, with the flag that sets it. Every scenario key without a flag of its
own is reached with ``--set TABLE.KEY=VALUE`` (the value in TOML syntax; a bare word
is a string): ``--set tracking.gamma=0.5``, ``--set vessel.network.inlet='["(14)", "end"]'``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import tomllib

from catsim.errors import NO_VALUE, CatsimError
from catsim.scenario.checker import Context, ScenarioError
from catsim.scenario.parse import build_scenario
from catsim.scenario.spec import Scenario

__all__ = [
    "FLAG_KEYS",
    "FlagError",
    "centerline_tables",
    "scenario_from_flags",
    "scenario_with_settings",
]

#: Where each scenario flag goes: flag (without the dashes) -> (table, key).
FLAG_KEYS: dict[str, tuple[str, str]] = {
    "catheter-length": ("catheter", "length_cm"),
    "catheter-radius": ("catheter", "radius_cm"),
    "youngs-modulus": ("catheter", "youngs_modulus_pa"),
    "tip-threshold": ("tracking", "tip_threshold_cm"),
    "body-threshold": ("tracking", "body_threshold_cm"),
    "moment-step-max": ("tracking", "moment_step_max_Nm"),
    "moment-limit": ("tracking", "moment_limit_Nm"),
    "spacing": ("tracking", "spacing_cm"),
}

#: How the scenario is named in messages.
DISPLAY = "<command line>"


class FlagError(CatsimError):
    """A malformed scenario flag (``--set`` without ``KEY=VALUE``, a bad key path)."""


def _suffix(path: Path) -> str:
    name = path.name.lower()
    return ".mrk.json" if name.endswith(".mrk.json") else path.suffix.lower()


def centerline_tables(file: str, units: str | None) -> dict[str, Any]:
    """The ``[vessel]`` table for a centerline file or folder.

    A network file (VTK, Slicer markups, CSV/TSV with VMTK columns) or a folder of
    them becomes ``[vessel.network]``; anything else (``.npy``, a two-column text
    file) ``[vessel.centerline]``. The unit is passed on as given: the checker
    refuses a missing one with the advice for imaging data.
    """
    from catsim.vessels.readers import NETWORK_SUFFIXES

    path = Path(file)
    form = "network" if path.is_dir() or _suffix(path) in NETWORK_SUFFIXES else "centerline"
    table: dict[str, Any] = {"files" if form == "network" else "file": str(path)}
    if units is not None:
        table["units"] = units
    return {"name": path.name.removesuffix(".mrk.json").rsplit(".", 1)[0] or path.name, form: table}


def _toml_value(text: str) -> Any:
    """``text`` read as a TOML value; a bare word that is no TOML value is a string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _set(data: dict[str, Any], assignment: str) -> None:
    key, sep, raw = assignment.partition("=")
    parts = key.strip().split(".")
    if not sep or not all(p.strip() for p in parts):
        raise FlagError(
            "give --set TABLE.KEY=VALUE, e.g. --set tracking.gamma=0.5",
            field="--set",
            value=assignment,
        )
    table = data
    for i, part in enumerate(parts[:-1]):
        inner = table.setdefault(part.strip(), {})
        if not isinstance(inner, dict):
            raise FlagError(
                f"{'.'.join(parts[: i + 1])} is a value, not a table",
                field="--set",
                value=assignment,
            )
        table = inner
    table[parts[-1].strip()] = _toml_value(raw.strip())


def scenario_from_flags(
    centerline: str,
    units: str | None,
    values: Mapping[str, Any],
    sets: Sequence[str] = (),
    *,
    base_dir: str | Path | None = None,
) -> Scenario:
    """Build and check a scenario from a centerline file and flag values.

    Parameters
    ----------
    centerline : str
        The centerline file or folder (see :func:`centerline_tables`).
    units : {"mm", "cm", "m"} or None
        Its length unit (None: the checker asks for one).
    values : mapping
        Flag name (a key of :data:`FLAG_KEYS`) -> value; None values are left out.
    sets : sequence of str
        ``TABLE.KEY=VALUE`` assignments, applied after the flags (so they win).
    base_dir : path, optional
        Directory for a relative centerline path (default: the current directory).

    Raises
    ------
    FlagError
        A malformed ``--set``.
    ScenarioError
        A missing or bad value, as for a scenario file; a key that has a flag names it.
    """
    data: dict[str, Any] = {"catheter": {}, "vessel": centerline_tables(centerline, units)}
    data["tracking"] = {}
    _apply(data, values, sets)
    ctx = Context(None, DISPLAY, Path(base_dir) if base_dir else Path.cwd(), warn_old_keys=True)
    name = data["vessel"].get("name", "centerline")
    try:
        return build_scenario(ctx, data, str(name), None)
    except ScenarioError as exc:
        hint = _flag_of(exc.field)
        if hint is None:
            raise
        raise ScenarioError(
            None,
            exc.field,
            f"{exc.reason} (give --{hint})",
            exc.value if exc.has_value else NO_VALUE,
            display=DISPLAY,
        ) from None


def _apply(data: dict[str, Any], values: Mapping[str, Any], sets: Sequence[str]) -> None:
    """Write the flag values, then the ``--set`` assignments, into the scenario tables."""
    for flag, value in values.items():
        if value is not None:
            table, key = FLAG_KEYS[flag]
            section = data.setdefault(table, {})
            if not isinstance(section, dict):
                raise FlagError(f"{table} is a value, not a table", field=f"--{flag}", value=value)
            section[key] = value
    for assignment in sets:
        _set(data, assignment)


def scenario_with_settings(
    name_or_path: str | Path, values: Mapping[str, Any], sets: Sequence[str] = ()
) -> Scenario:
    """A scenario file (or built-in name) with flag values and ``--set`` assignments applied.

    The flags and assignments change the file's tables before the one checker sees
    them, so ``catsim select --tree tree_a --set tracking.gamma=0.5`` is the scenario
    the edited file would be. ``--set`` assignments are checked for form first (a
    :class:`FlagError` before the file is read).
    """
    from catsim.scenario import load_scenario

    for assignment in sets:  # malformed ones fail before any file is read
        _set({}, assignment)
    return load_scenario(name_or_path, edit=lambda data: _apply(data, values, sets))


def _flag_of(field: str | None) -> str | None:
    for flag, (table, key) in FLAG_KEYS.items():
        if field == f"{table}.{key}":
            return flag
    return None
