"""The study file of ``catsim sweep``: vessels x designs x seeds, validated up front.

A study is a TOML file (units in the key names, as in scenario files)::

    name = "short_tips"              # optional (default: the file stem)
    description = "..."              # optional
    seeds = [0, 1]                   # optional: default each vessel scenario's seed

    [vessels]                        # at least one; in this order: builtin, scenarios, networks
    builtin = ["tree_a"]             # built-in scenario names
    scenarios = ["my_tree.toml"]     # scenario files (relative to this file)
    base = "tree_a"                  # catheter, tracking and optimiser of network vessels
    [[vessels.networks]]             # network files: a scenario's [vessel.network] table
    name = "aorta"                   # optional id (default: the first file's stem)
    files = "aorta-centerline.vtp"   # relative to this file
    units = "mm"
    projection = "best_fit_plane"

    [designs]                        # a grid, a list, or both (default: one, "nominal")
    grid = {radius_cm = [0.3, 0.4], actuator_counts = [[1, 2], [3]]}
    [[designs.list]]
    name = "long base"
    section_lengths_cm = {2 = [1.2, 0.8]}

    [optimizer]                      # optional: replaces every vessel scenario's optimiser
    name = "cobyla"
    options = {random_starts = 2}

    [uncertainty]                    # optional: robustness (catsim.sweep.uncertainty)
    modulus_rel_sd = 0.05
    samples = 50

A design sets keys of a scenario's ``[catheter]`` table (counts, section lengths,
radius, modulus, and whatever else the scenario schema has: bending patterns where
they exist) and the limit keys of its ``[tracking]`` table (moment limit, moment step,
strain limit where it exists). Each (design, vessel, seed) is a *case*: the vessel's
scenario with the design applied, validated by the scenario checker itself; a problem
is reported against the study file and the design's field, naming the value and why.

A little over 400 lines: the study schema, its checks and the expansion into
checked cases belong together (as the scenario records do in ``scenario/spec.py``).
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from catsim._checks import did_you_mean, is_integer
from catsim.errors import NO_VALUE, CatsimError

if TYPE_CHECKING:
    from catsim.optimizers import OptimizerChoice
    from catsim.scenario import Scenario
    from catsim.sweep.uncertainty import Uncertainty

__all__ = ["Case", "Design", "Study", "StudyError", "VesselEntry", "design_keys", "load_study"]

#: Cases a study may have (designs x vessels x seeds): a typo guard, like the scenario limits.
MAX_CASES = 100_000
_TOP_KEYS = ("name", "description", "seeds", "vessels", "designs", "optimizer", "uncertainty")
_VESSEL_KEYS = ("builtin", "scenarios", "networks", "base")
_DESIGN_TABLE_KEYS = ("grid", "list")
#: [tracking] keys a design may set (those the schema has).
_TRACKING_DESIGN_KEYS = ("moment_limit_Nm", "moment_step_max_Nm", "strain_max")
_COUNT_KEYS = ("actuator_counts", "actuator_count_min", "actuator_count_max")


class StudyError(CatsimError):
    """A study file that cannot be run: names the file, the field, the value, the reason."""


def design_keys() -> dict[str, str]:
    """Key -> scenario table (``"catheter"`` or ``"tracking"``) of what a design may set."""
    from catsim.scenario.fields import CATHETER, TRACKING

    keys = {f.key: "catheter" for f in CATHETER}
    tracking = {f.key for f in TRACKING}
    keys.update({k: "tracking" for k in _TRACKING_DESIGN_KEYS if k in tracking})
    return keys


@dataclass(frozen=True)
class Design:
    """One catheter design: the keys it sets, by name, in file order."""

    id: str
    values: Mapping[str, Any]
    field: str  # where it is written in the study file ("designs.list[1]", "designs.grid")

    @property
    def label(self) -> str:
        return ", ".join(f"{k}={_short(v)}" for k, v in self.values.items()) or "as in the vessel"


@dataclass(frozen=True)
class VesselEntry:
    """One vessel of the study and the scenario it comes with."""

    id: str
    field: str
    scenario: Scenario


@dataclass(frozen=True)
class Case:
    """One (design, vessel, seed): a selection over the vessel's branches."""

    key: str
    design: Design
    vessel: VesselEntry
    seed: int
    scenario: Scenario
    optimizer: OptimizerChoice


@dataclass(frozen=True)
class Study:
    name: str
    description: str
    file: Path
    designs: tuple[Design, ...]
    vessels: tuple[VesselEntry, ...]
    seeds: tuple[int, ...] | None
    cases: tuple[Case, ...]
    #: The ``[uncertainty]`` table (:mod:`catsim.sweep.uncertainty`), or None.
    uncertainty: Uncertainty | None = None

    def header(self) -> dict[str, Any]:
        """Everything that decides the sweep's numbers (compared on ``--resume``)."""
        import numpy

        from catsim import __version__
        from catsim.io.encoding import strict_json

        # Keyed by case and design (in study order), so that a resume names what differs.
        cases = {}
        for c in self.cases:
            scenario = c.scenario.to_dict()
            scenario.pop("source", None)
            cases[c.key] = {
                "design": c.design.id,
                "vessel": c.vessel.id,
                "seed": c.seed,
                "scenario": scenario,
                "optimizer": {
                    "name": c.optimizer.name,
                    "options": dict(c.optimizer.options),
                    "resolved_options": c.optimizer.resolved_options,
                },
            }
        return strict_json(
            {
                "kind": "sweep",
                "name": self.name,
                "designs": {d.id: dict(d.values) for d in self.designs},
                "vessels": [v.id for v in self.vessels],
                "cases": cases,
                **(
                    {"uncertainty": self.uncertainty.to_dict()}
                    if self.uncertainty is not None
                    else {}
                ),
                "versions": {"catsim": __version__, "numpy": numpy.__version__},
                "provenance": {"source": str(self.file)},
            }
        )


def _short(value: Any) -> str:
    from catsim.errors import show_value

    return show_value(value, 40)


def _err(file: Path, field: str | None, reason: str, value: Any = NO_VALUE) -> StudyError:
    return StudyError(reason, file=file, field=field, value=value)


def _check_keys(file: Path, table: Mapping[str, Any], allowed: Sequence[str], where: str) -> None:
    for key in table:
        if key not in allowed:
            close = did_you_mean(key, allowed)
            hint = f"did you mean {close!r}? " if close else ""
            raise _err(
                file,
                f"{where}{key}",
                f"unknown key; {hint}allowed here: {', '.join(allowed)}",
            )


def _string_list(file: Path, data: Mapping[str, Any], key: str, where: str) -> list[str]:
    value = data.get(key, [])
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
        raise _err(file, f"{where}{key}", "must be a list of non-empty strings", value)
    return value


def load_study(path: str | Path) -> Study:
    """Read, validate and expand a study file into its cases.

    Raises
    ------
    StudyError
        Anything wrong in the file or in a case it implies (a design that makes an
        invalid scenario on some vessel), naming the file, the field and the value.
    """
    file = Path(path)
    if not file.is_file():
        raise _err(file, None, "study file not found" if not file.exists() else "not a file")
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib  # type: ignore[no-redef]
    try:
        data = tomllib.loads(file.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise _err(file, None, f"not a UTF-8 text file ({exc.reason})") from None
    except tomllib.TOMLDecodeError as exc:
        raise _err(file, None, f"not valid TOML: {exc}") from None
    _check_keys(file, data, _TOP_KEYS, "")
    uncertainty = None
    if "uncertainty" in data:
        from catsim.sweep.uncertainty import parse_uncertainty

        uncertainty = parse_uncertainty(file, data["uncertainty"])
    name = data.get("name", file.stem)
    if not isinstance(name, str) or not name.strip():
        raise _err(file, "name", "must be a non-empty string", name)
    description = data.get("description", "")
    if not isinstance(description, str):
        raise _err(file, "description", "must be a string", description)
    seeds = _seeds(file, data.get("seeds"))
    vessels = _vessels(file, data.get("vessels"))
    designs = _designs(file, data.get("designs", {}))
    optimizer = data.get("optimizer")
    if optimizer is not None and not isinstance(optimizer, Mapping):
        raise _err(file, "optimizer", "must be a table (name, options)", optimizer)
    n_cases = len(designs) * len(vessels) * (len(seeds) if seeds else 1)
    if n_cases > MAX_CASES:
        raise _err(
            file, "designs", f"gives {n_cases} cases (designs x vessels x seeds), over {MAX_CASES}"
        )
    resolved: dict[str, OptimizerChoice] = {}  # one resolution per distinct optimiser
    cases = [
        _case(file, d, v, s, optimizer, resolved)
        for d in designs
        for v in vessels
        for s in (seeds if seeds else (None,))
    ]
    return Study(name, description, file, designs, vessels, seeds, tuple(cases), uncertainty)


def _seeds(file: Path, value: Any) -> tuple[int, ...] | None:
    if value is None:
        return None
    if (
        not isinstance(value, list)
        or not value
        or not all(is_integer(s) and not isinstance(s, bool) and 0 <= s < 2**63 for s in value)
    ):
        raise _err(file, "seeds", "must be a non-empty list of integers from 0 to 2^63 - 1", value)
    if len(set(value)) != len(value):
        raise _err(file, "seeds", "lists a seed twice", value)
    return tuple(int(s) for s in value)


def _scenario_error(file: Path, field: str, exc: Any, value: Any = NO_VALUE) -> StudyError:
    # A problem inside a scenario file names that file; an unknown name only its reason.
    return _err(file, field, exc.reason if exc.file is None else str(exc), value)


def _vessels(file: Path, table: Any) -> tuple[VesselEntry, ...]:
    from catsim.scenario import ScenarioError, load_scenario, scenario_from_dict

    if not isinstance(table, Mapping):
        raise _err(file, "vessels", "missing: a table with builtin, scenarios or networks")
    _check_keys(file, table, _VESSEL_KEYS, "vessels.")
    out: list[VesselEntry] = []
    for key, resolve in (("builtin", lambda v: v), ("scenarios", lambda v: file.parent / v)):
        for i, value in enumerate(_string_list(file, table, key, "vessels.")):
            where = f"vessels.{key}[{i}]"
            try:
                scenario = load_scenario(
                    resolve(value) if key == "builtin" else Path(resolve(value))
                )
            except ScenarioError as exc:
                raise _scenario_error(file, where, exc, value) from None
            out.append(VesselEntry(scenario.name, where, scenario))
    networks = table.get("networks", [])
    if not isinstance(networks, list) or not all(isinstance(t, Mapping) for t in networks):
        raise _err(file, "vessels.networks", "must be an array of tables ([[vessels.networks]])")
    if networks:
        base_name = table.get("base")
        if not isinstance(base_name, str) or not base_name:
            raise _err(
                file,
                "vessels.base",
                "required with networks: the scenario (built-in name or file) whose "
                "catheter, tracking and optimiser a network vessel uses",
                NO_VALUE if base_name is None else base_name,
            )
        try:
            base = load_scenario(
                base_name if not base_name.endswith(".toml") else file.parent / base_name
            ).to_dict()
        except ScenarioError as exc:
            raise _scenario_error(file, "vessels.base", exc, base_name) from None
        for i, net in enumerate(networks):
            where = f"vessels.networks[{i}]"
            net = dict(net)
            vid = net.pop("name", None)
            files = net.get("files")
            first = files[0] if isinstance(files, list) and files else files
            if vid is None:
                vid = Path(first).stem if isinstance(first, str) else f"network{i}"
            if not isinstance(vid, str) or not vid:
                raise _err(file, f"{where}.name", "must be a non-empty string", vid)
            body = {k: v for k, v in base.items() if k not in ("name", "source")}
            body["vessel"] = {"network": net}
            try:
                scenario = scenario_from_dict(body, name=vid, base_dir=file.parent)
            except ScenarioError as exc:
                field = (exc.field or "").removeprefix("vessel.network")
                raise _err(
                    file, where + field, exc.reason, exc.value if exc.has_value else NO_VALUE
                ) from None
            out.append(VesselEntry(vid, where, scenario))
    elif "base" in table:
        raise _err(file, "vessels.base", "is used only with networks", table["base"])
    if not out:
        raise _err(file, "vessels", "names no vessel (builtin, scenarios or networks)")
    seen: dict[str, str] = {}
    for v in out:
        if v.id in seen:
            raise _err(file, v.field, f"vessel {v.id!r} is already named at {seen[v.id]}")
        seen[v.id] = v.field
    return tuple(out)


def _design_values(file: Path, values: Mapping[str, Any], where: str) -> dict[str, Any]:
    allowed = design_keys()
    _check_keys(file, values, list(allowed), where)
    if "actuator_counts" in values and any(k in values for k in _COUNT_KEYS[1:]):
        raise _err(
            file,
            f"{where}actuator_counts",
            "give either actuator_counts or actuator_count_min/max, not both",
        )
    return dict(values)


def _designs(file: Path, table: Any) -> tuple[Design, ...]:
    if not isinstance(table, Mapping):
        raise _err(file, "designs", "must be a table (grid, list)", table)
    _check_keys(file, table, _DESIGN_TABLE_KEYS, "designs.")
    out: list[Design] = []
    grid = table.get("grid")
    if grid is not None:
        if not isinstance(grid, Mapping) or not grid:
            raise _err(file, "designs.grid", "must be a table of key = [values, ...]", grid)
        for key, values in grid.items():
            if not isinstance(values, list) or not values:
                raise _err(
                    file, f"designs.grid.{key}", "must be a non-empty list of values", values
                )
        _design_values(file, {k: v[0] for k, v in grid.items()}, "designs.grid.")
        keys = list(grid)
        for i, combo in enumerate(itertools.product(*(grid[k] for k in keys))):
            out.append(Design(f"g{i}", dict(zip(keys, combo, strict=True)), "designs.grid"))
    entries = table.get("list", [])
    if not isinstance(entries, list) or not all(isinstance(e, Mapping) for e in entries):
        raise _err(file, "designs.list", "must be an array of tables ([[designs.list]])")
    for i, entry in enumerate(entries):
        where = f"designs.list[{i}]"
        entry = dict(entry)
        did = entry.pop("name", f"l{i}")
        if not isinstance(did, str) or not did or "|" in did:
            raise _err(file, f"{where}.name", "must be a non-empty string without '|'", did)
        out.append(Design(did, _design_values(file, entry, where + "."), where))
    if not out:
        out.append(Design("nominal", {}, "designs"))
    seen: dict[str, str] = {}
    for d in out:
        if d.id in seen:
            raise _err(file, f"{d.field}.name", f"design {d.id!r} is already defined", d.id)
        seen[d.id] = d.field
    return tuple(out)


def _apply(base: dict[str, Any], design: Design) -> dict[str, Any]:
    data = {k: v for k, v in base.items() if k not in ("name", "source")}
    tables = {"catheter": dict(data["catheter"]), "tracking": dict(data["tracking"])}
    keys = design_keys()
    if any(k in design.values for k in _COUNT_KEYS):
        for k in _COUNT_KEYS:
            tables["catheter"].pop(k, None)
    for key, value in design.values.items():
        tables[keys[key]][key] = value
    data.update(tables)
    return data


def _case(
    file: Path,
    design: Design,
    vessel: VesselEntry,
    seed: int | None,
    optimizer: Any,
    resolved: dict[str, OptimizerChoice],
) -> Case:
    from catsim.optimizers import resolve_optimizer
    from catsim.scenario import ScenarioError, scenario_from_dict

    data = _apply(vessel.scenario.to_dict(), design)
    if seed is not None:
        data["seed"] = seed
    where = design.field
    base_dir = vessel.scenario.source.parent if vessel.scenario.source else file.parent
    try:
        scenario = scenario_from_dict(data, name=vessel.scenario.name, base_dir=base_dir)
    except ScenarioError as exc:
        # "catheter.section_lengths_cm.2" -> "designs.list[0].section_lengths_cm.2"
        parts = (exc.field or "").split(".")
        mine = len(parts) > 1 and parts[1].split("[")[0] in design.values
        field = f"{where}.{'.'.join(parts[1:])}" if mine else (exc.field or where)
        raise _err(
            file,
            field,
            f"{exc.reason} (design {design.id!r} on vessel {vessel.id!r})",
            exc.value if exc.has_value else NO_VALUE,
        ) from None
    spec = optimizer if optimizer is not None else scenario.optimizer.to_dict()
    name, options = spec.get("name", "slsqp"), spec.get("options", {}) or {}
    try:
        memo = json.dumps([name, options], sort_keys=True, default=repr)
        if memo not in resolved:
            resolved[memo] = resolve_optimizer(name, dict(options))
        choice = resolved[memo]
    except (ValueError, TypeError) as exc:
        if optimizer is None:
            raise _err(file, vessel.field, f"its optimizer: {exc}") from None
        if "unknown optimizer" in str(exc):
            raise _err(file, "optimizer.name", str(exc), name) from None
        raise _err(file, "optimizer.options", str(exc), dict(options)) from None
    run_seed = scenario.seed
    key = f"{design.id}|{vessel.id}|{run_seed}"
    return Case(key, design, vessel, run_seed, scenario, choice)


def derived_case(
    file: Path,
    base: Case,
    design_id: str,
    values: Mapping[str, Any],
    field: str,
    resolved: dict[str, OptimizerChoice] | None = None,
) -> Case:
    """The case of ``base``'s vessel, seed and optimiser with ``values`` set over its design.

    Used by ``catsim design``: a candidate's keys replace the base design's (its count
    keys all go when ``values`` sets one); the scenario is checked as any case's, a
    problem reported against ``file`` (the study file) and ``field``.
    """
    counts = any(k in values for k in _COUNT_KEYS)
    merged = {k: v for k, v in base.design.values.items() if not (counts and k in _COUNT_KEYS)}
    merged.update(values)
    design = Design(design_id, merged, field)
    spec = {"name": base.optimizer.name, "options": dict(base.optimizer.options)}
    return _case(file, design, base.vessel, base.seed, spec, {} if resolved is None else resolved)
