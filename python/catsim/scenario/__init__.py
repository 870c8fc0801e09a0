"""Scenario files: schema, defaults, validation, built-in scenarios and a summary.

A scenario is a TOML file with units in its key names (lengths in cm, Young's
modulus in Pa, moments in N·m, written ``_nm``, angles in degrees)::

    description = "..."          # optional
    seed = 0                     # optional, integer >= 0

    [catheter]
    length_cm = 2.0
    radius_cm = 0.4
    youngs_modulus_pa = 1e8
    actuator_count_min = 1       # optional (default 1); or actuator_counts = [1, 2, 4]
    actuator_count_max = 4       # optional (default 4)
    [catheter.section_lengths_cm]   # optional: explicit sections for some counts
    2 = [0.8, 1.2]               # missing counts get equal sections l/n

    [vessel]                     # exactly one of: tree, pieces, centerline, points_cm
    pieces = ["line 8", "arc 10 +40"]   # with optional start_cm = [0, 0], heading_deg = 90
    # [vessel.tree]  n_br, lambda1, lambda2, phi1_deg, phi2_deg, root_length_cm,
    #                root_heading_deg (default 90)
    # [vessel.centerline]  file (relative to this file), units ("mm" | "cm" | "m"),
    #                      resample_spacing_cm (optional)
    # points_cm = [[x, y], ...] (+ optional radius_cm = [...]): an inline centerline
    # name = "..."               # optional display name (default: the scenario name)

    [tracking]
    tip_threshold_cm = 0.1
    body_threshold_cm = 0.2
    moment_step_max_nm = 5.0     # M_max, bound on each step's change
    moment_limit_nm = 10.0       # optional absolute |M_i| limit (absent = off)
    spacing_cm = 0.2             # or n_points = 18 (exactly one)
    body_samples = 100           # S
    gamma = 1.0
    sample_scheme = "grid"       # "grid" | "mc"
    body_metric = "max"          # "max" | "mean"
    base_motion = "rail"         # "rail" | "straight"

    [optimizer]
    name = "ga"
    options = {}                 # free-form, passed to the optimiser plugin

Every field is checked on loading. A problem raises :class:`ScenarioError`, whose
message names the file, the field (dotted path), the value and what is allowed.

Pure Python + numpy: this module does not need the compiled core.
"""

from __future__ import annotations

import copy
import datetime
import difflib
import math
import textwrap
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from catsim.units import bending_stiffness
from catsim.vessels.files import (
    LENGTH_UNITS_TO_CM,
    CenterlineData,
    CenterlineFileError,
    PlanarApproximationWarning,
    centerline_from_points,
    load_centerline,
)
from catsim.vessels.pieces import PieceError, nominal_arc_lengths, parse_pieces, pieces_to_polyline
from catsim.vessels.tree import FractalTreeParams, Vessel, fractal_tree, max_tree_depth

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

__all__ = [
    "BASE_MOTIONS",
    "BODY_METRICS",
    "SAMPLE_SCHEMES",
    "CatheterSpec",
    "OptimizerSpec",
    "PlanarApproximationWarning",
    "Scenario",
    "ScenarioError",
    "TrackingSettings",
    "builtin_scenarios",
    "describe",
    "load_scenario",
    "scenario_from_dict",
]

SAMPLE_SCHEMES = ("grid", "mc")
BODY_METRICS = ("max", "mean")
BASE_MOTIONS = ("rail", "straight")

#: Relative tolerance for explicit section lengths summing to the catheter length.
SECTION_SUM_RTOL = 1e-6
#: Upper limits that catch typos (an extra zero) before they cost hours of compute.
MAX_ACTUATORS = 64
MAX_BODY_SAMPLES = 100_000
MAX_POINTS = 1_000_000


# ------------------------------------------------------------------------------ errors

_NO_VALUE = object()


def _show(value: Any, limit: int = 60) -> str:
    """A value as it would be written in TOML, shortened for messages."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, str):
        text = '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    elif isinstance(value, float):
        text = (
            "nan"
            if math.isnan(value)
            else ("inf" if value == math.inf else "-inf" if value == -math.inf else repr(value))
        )
    elif isinstance(value, Mapping):
        text = "{" + ", ".join(f"{k} = {_show(v, limit)}" for k, v in value.items()) + "}"
    elif isinstance(value, (list, tuple)):
        text = "[" + ", ".join(_show(v, limit) for v in value) + "]"
    else:
        text = str(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _kind(value: Any) -> str:
    """TOML type name of a value, for 'got ...' in messages."""
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, int):
        return "integer"
    if isinstance(value, float):
        return "float"
    if isinstance(value, str):
        return "string"
    if isinstance(value, Mapping):
        return "table"
    if isinstance(value, (list, tuple)):
        return "array"
    if isinstance(value, (datetime.date, datetime.time)):
        return "date/time"
    return type(value).__name__


class ScenarioError(ValueError):
    """A scenario that cannot be loaded.

    ``str()`` reads like ``"tree_a.toml: catheter.radius_cm = -0.4: must be a
    positive number (cm)"``.

    Attributes
    ----------
    file : Path or None
        The scenario file (None for a scenario built from a dict).
    field : str or None
        Dotted path of the offending field, e.g. ``"catheter.radius_cm"`` or
        ``"vessel.pieces[2]"``; None for whole-file problems (syntax, not found).
    value : object
        The offending value, when there is one (else None).
    reason : str
        What is wrong and what is allowed.
    """

    def __init__(
        self,
        file: str | Path | None,
        field: str | None,
        reason: str,
        value: Any = _NO_VALUE,
        *,
        display: str | None = None,
    ) -> None:
        self.file = None if file is None else Path(file)
        self.field = field
        self.value = None if value is _NO_VALUE else value
        self.reason = reason
        where = (
            display if display is not None else (str(file) if file is not None else "<scenario>")
        )
        parts = [where]
        if field is not None:
            parts.append(field if value is _NO_VALUE else f"{field} = {_show(value)}")
        parts.append(reason)
        self._display = where
        super().__init__(": ".join(parts))

    def __reduce__(self) -> tuple[Any, ...]:
        # Keep the attributes across pickling (e.g. from a worker process).
        value = _NO_VALUE if self.value is None else self.value
        return (_rebuild_scenario_error, (self.file, self.field, self.reason, value, self._display))


def _rebuild_scenario_error(
    file: Path | None, field: str | None, reason: str, value: Any, display: str
) -> ScenarioError:
    return ScenarioError(file, field, reason, value, display=display)


class _Ctx:
    """Where a scenario comes from, for messages and relative paths."""

    def __init__(self, file: Path | None, display: str, base_dir: Path) -> None:
        self.file = file
        self.display = display
        self.base_dir = base_dir

    def error(self, field: str | None, reason: str, value: Any = _NO_VALUE) -> ScenarioError:
        return ScenarioError(self.file, field, reason, value, display=self.display)


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


# A table schema: key -> short description (used for missing and unknown keys).
_Schema = Mapping[str, str]


def _check_keys(
    ctx: _Ctx, table: Mapping[str, Any], prefix: str, schema: _Schema, required: Sequence[str] = ()
) -> None:
    """Reject unknown keys (with a did-you-mean) and missing required keys."""
    allowed = list(schema)
    for key in table:
        if key not in schema:
            close = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.6)
            hint = f"did you mean {close[0]!r}? " if close else ""
            where = f"[{prefix}]" if prefix else "the top level"
            raise ctx.error(
                _join(prefix, str(key)),
                f"unknown key; {hint}allowed in {where}: {', '.join(allowed)}",
            )
    for key in required:
        if key not in table:
            raise ctx.error(_join(prefix, key), f"missing required key ({schema[key]})")


def _table(
    ctx: _Ctx, parent: Mapping[str, Any], key: str, prefix: str, *, required: bool
) -> dict[str, Any] | None:
    field = _join(prefix, key)
    if key not in parent:
        if required:
            raise ctx.error(field, "missing required table")
        return None
    value = parent[key]
    if not isinstance(value, Mapping):
        raise ctx.error(field, f"must be a table ([{field}]), got {_kind(value)}", value)
    return dict(value)


def _number(
    ctx: _Ctx,
    table: Mapping[str, Any],
    key: str,
    prefix: str,
    *,
    unit: str,
    sign: str = "positive",
    default: Any = _NO_VALUE,
) -> float:
    """A finite float; ``sign`` is "positive", "nonnegative" or "any"."""
    field = _join(prefix, key)
    what = {
        "positive": "a positive number",
        "nonnegative": "a number >= 0",
        "any": "a finite number",
    }[sign] + (f" ({unit})" if unit else "")
    if key not in table:
        if default is _NO_VALUE:
            raise ctx.error(field, f"missing required key ({what})")
        return default
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ctx.error(field, f"must be {what}, got {_kind(value)}", value)
    v = float(value)
    if not math.isfinite(v):
        raise ctx.error(field, f"must be {what}; NaN and inf are not allowed", value)
    if (sign == "positive" and v <= 0.0) or (sign == "nonnegative" and v < 0.0):
        raise ctx.error(field, f"must be {what}", value)
    return v


def _integer(
    ctx: _Ctx,
    table: Mapping[str, Any],
    key: str,
    prefix: str,
    *,
    minimum: int,
    maximum: int | None = None,
    default: Any = _NO_VALUE,
    what: str = "",
) -> int:
    field = _join(prefix, key)
    rng = (
        f"an integer >= {minimum}" if maximum is None else f"an integer from {minimum} to {maximum}"
    )
    desc = rng + (f" ({what})" if what else "")
    if key not in table:
        if default is _NO_VALUE:
            raise ctx.error(field, f"missing required key ({desc})")
        return default
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, int):
        raise ctx.error(field, f"must be {desc}, got {_kind(value)}", value)
    if value < minimum or (maximum is not None and value > maximum):
        raise ctx.error(field, f"must be {desc}", value)
    return value


def _choice(
    ctx: _Ctx, table: Mapping[str, Any], key: str, prefix: str, choices: Sequence[str], default: str
) -> str:
    field = _join(prefix, key)
    allowed = " | ".join(f'"{c}"' for c in choices)
    value = table.get(key, default)
    if not isinstance(value, str):
        raise ctx.error(field, f"must be one of {allowed}, got {_kind(value)}", value)
    if value not in choices:
        close = difflib.get_close_matches(value, list(choices), n=1, cutoff=0.5)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ctx.error(field, f"must be one of {allowed}{hint}", value)
    return value


def _string(
    ctx: _Ctx,
    table: Mapping[str, Any],
    key: str,
    prefix: str,
    *,
    default: Any,
    nonempty: bool = False,
) -> str:
    field = _join(prefix, key)
    if key not in table:
        if default is _NO_VALUE:
            raise ctx.error(field, "missing required key (a string)")
        return default
    value = table[key]
    if not isinstance(value, str):
        raise ctx.error(field, f"must be a string, got {_kind(value)}", value)
    if nonempty and not value.strip():
        raise ctx.error(field, "must be a non-empty string", value)
    return value


def _json_ready(ctx: _Ctx, value: Any, field: str) -> Any:
    """Deep copy of a TOML value, refusing what JSON cannot hold (dates, NaN, inf)."""
    if isinstance(value, Mapping):
        return {str(k): _json_ready(ctx, v, _join(field, str(k))) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(ctx, v, f"{field}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, (datetime.date, datetime.time)):
        raise ctx.error(field, "dates and times are not allowed (use a string or a number)", value)
    if isinstance(value, float) and not math.isfinite(value):
        raise ctx.error(field, "NaN and inf are not allowed", value)
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise ctx.error(field, f"unsupported value of type {_kind(value)}", value)


# ----------------------------------------------------------------------------- records


class FrozenMapping(Mapping[Any, Any]):
    """A read-only mapping that, unlike ``types.MappingProxyType``, pickles:
    scenarios travel to worker processes."""

    __slots__ = ("_data",)

    def __init__(self, data: Mapping[Any, Any] | None = None) -> None:
        self._data = dict(data or {})

    def __getitem__(self, key: Any) -> Any:
        return self._data[key]

    def __iter__(self) -> Any:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __repr__(self) -> str:
        return f"FrozenMapping({self._data!r})"

    def __reduce__(self) -> tuple[Any, ...]:
        return (FrozenMapping, (self._data,))


def _frozen_sections(sections: Mapping[int, Sequence[float]]) -> Mapping[int, tuple[float, ...]]:
    return FrozenMapping({int(n): tuple(float(x) for x in v) for n, v in sorted(sections.items())})


@dataclass(frozen=True)
class CatheterSpec:
    """The catheter of a scenario, in scenario units.

    Attributes
    ----------
    length_cm : float
        Total length l (cm).
    radius_cm : float
        Radius r (cm).
    youngs_modulus_pa : float
        Young's modulus E (Pa).
    actuator_counts : tuple of int
        Actuator counts to consider, increasing, e.g. ``(1, 2, 3, 4)``.
    section_lengths_cm : Mapping[int, tuple of float]
        Explicit section lengths (cm) for some counts; other counts get equal sections.
    """

    length_cm: float
    radius_cm: float
    youngs_modulus_pa: float
    actuator_counts: tuple[int, ...] = (1, 2, 3, 4)
    section_lengths_cm: Mapping[int, tuple[float, ...]] = field(
        default_factory=lambda: FrozenMapping({})
    )

    def __post_init__(self) -> None:
        object.__setattr__(self, "actuator_counts", tuple(int(n) for n in self.actuator_counts))
        object.__setattr__(self, "section_lengths_cm", _frozen_sections(self.section_lengths_cm))

    @property
    def bending_stiffness_nm2(self) -> float:
        """EI in N·m² (solid round cross-section)."""
        return bending_stiffness(self.radius_cm, self.youngs_modulus_pa)

    def sections_for(self, n: int) -> tuple[float, ...]:
        """Section lengths (cm) of a catheter with ``n`` actuators.

        The explicit lengths of ``section_lengths_cm[n]`` when given, else ``n``
        equal sections ``l / n``.

        Raises
        ------
        ValueError
            If ``n`` is not a positive integer.
        """
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"actuator count must be a positive integer, got {n!r}")
        given = self.section_lengths_cm.get(int(n))
        if given is not None:
            return given
        return (self.length_cm / int(n),) * int(n)


@dataclass(frozen=True)
class TrackingSettings:
    """How each step is posed (method.md sections 2-3), in scenario units.

    Attributes
    ----------
    tip_threshold_cm, body_threshold_cm : float
        d_tip and d_body thresholds (cm).
    moment_step_max_nm : float
        M_max (N·m), the bound on each step's change of a moment.
    moment_limit_nm : float or None
        Optional absolute limit on |M_i| (N·m); None = off, as in the paper.
    spacing_cm, n_points : float or None, int or None
        Nominal point spacing Δs (cm) or count T; exactly one is set.
    body_samples : int
        S, body samples per step.
    gamma : float
        Weight of d_body_mean in the objective.
    sample_scheme : str
        ``"grid"`` or ``"mc"``.
    body_metric : str
        ``"max"`` or ``"mean"``: which body distance is constrained.
    base_motion : str
        ``"rail"`` or ``"straight"``.
    """

    tip_threshold_cm: float
    body_threshold_cm: float
    moment_step_max_nm: float
    moment_limit_nm: float | None = None
    spacing_cm: float | None = None
    n_points: int | None = None
    body_samples: int = 100
    gamma: float = 1.0
    sample_scheme: str = "grid"
    body_metric: str = "max"
    base_motion: str = "rail"

    def __post_init__(self) -> None:
        if (self.spacing_cm is None) == (self.n_points is None):
            raise ValueError("TrackingSettings: give exactly one of spacing_cm and n_points")
        for name, choices in (
            ("sample_scheme", SAMPLE_SCHEMES),
            ("body_metric", BODY_METRICS),
            ("base_motion", BASE_MOTIONS),
        ):
            if getattr(self, name) not in choices:
                raise ValueError(
                    f"TrackingSettings: {name} must be one of {choices}, "
                    f"got {getattr(self, name)!r}"
                )

    def nominal_arc_lengths(self, length_cm: float) -> np.ndarray:
        """Arc lengths (cm) of the nominal points on a centerline of length ``length_cm``."""
        return nominal_arc_lengths(length_cm, spacing_cm=self.spacing_cm, n_points=self.n_points)


@dataclass(frozen=True)
class OptimizerSpec:
    """The default optimiser of a scenario.

    Attributes
    ----------
    name : str
        Plugin name (checked against the installed plugins later, not here).
    options : Mapping[str, Any]
        Free-form options passed to the plugin.
    """

    name: str = "ga"
    options: Mapping[str, Any] = field(default_factory=lambda: FrozenMapping({}))

    def __post_init__(self) -> None:
        object.__setattr__(self, "options", FrozenMapping(copy.deepcopy(dict(self.options))))


@dataclass(frozen=True)
class Scenario:
    """A validated scenario.

    Attributes
    ----------
    name : str
        File stem (or the name given to :func:`scenario_from_dict`).
    source : Path or None
        The scenario file.
    description : str
        Free text from the file.
    catheter : CatheterSpec
    vessel : Vessel
    tracking : TrackingSettings
    optimizer : OptimizerSpec
    seed : int
        Run seed (>= 0).
    vessel_spec : Mapping or None
        The ``[vessel]`` table as validated, JSON-ready: tree parameters and pieces
        as written (defaults filled in); a centerline file as inline ``points_cm``
        (after projection, clean-up and resampling) plus a ``source_file`` record.
    """

    name: str
    source: Path | None
    description: str
    catheter: CatheterSpec
    vessel: Vessel
    tracking: TrackingSettings
    optimizer: OptimizerSpec
    seed: int = 0
    vessel_spec: Mapping[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        """The scenario as loaded, JSON-serialisable (no numpy), for results.json.

        Apart from ``name`` and ``source`` the dict follows the scenario file schema,
        so :func:`scenario_from_dict` rebuilds an equal scenario from it.
        """
        cat = self.catheter
        counts = list(cat.actuator_counts)
        catheter: dict[str, Any] = {
            "length_cm": cat.length_cm,
            "radius_cm": cat.radius_cm,
            "youngs_modulus_pa": cat.youngs_modulus_pa,
        }
        if counts == list(range(counts[0], counts[-1] + 1)):
            catheter["actuator_count_min"], catheter["actuator_count_max"] = counts[0], counts[-1]
        else:
            catheter["actuator_counts"] = counts
        if cat.section_lengths_cm:
            catheter["section_lengths_cm"] = {
                str(n): list(v) for n, v in cat.section_lengths_cm.items()
            }
        tr = self.tracking
        tracking = {
            k: getattr(tr, k)
            for k in (
                "tip_threshold_cm",
                "body_threshold_cm",
                "moment_step_max_nm",
                "moment_limit_nm",
                "spacing_cm",
                "n_points",
                "body_samples",
                "gamma",
                "sample_scheme",
                "body_metric",
                "base_motion",
            )
        }
        tracking = {k: v for k, v in tracking.items() if v is not None}  # TOML has no null
        if self.vessel_spec is not None:
            vessel = copy.deepcopy(dict(self.vessel_spec))
        elif len(self.vessel.branches) == 1:
            branch = self.vessel.branches[0]
            vessel = {"name": self.vessel.name, "points_cm": branch.points.tolist()}
            if branch.radius_cm is not None:
                vessel["radius_cm"] = branch.radius_cm.tolist()
        else:  # a hand-built tree: record its geometry (not loadable as a scenario)
            vessel = {
                "name": self.vessel.name,
                "branches_cm": {b.id: b.points.tolist() for b in self.vessel.branches},
            }
        return {
            "name": self.name,
            "source": None if self.source is None else str(self.source),
            "description": self.description,
            "seed": self.seed,
            "catheter": catheter,
            "vessel": vessel,
            "tracking": tracking,
            "optimizer": {
                "name": self.optimizer.name,
                "options": copy.deepcopy(dict(self.optimizer.options)),
            },
        }


# --------------------------------------------------------------------------- parsing

_TOP = {
    "description": "free text",
    "seed": "run seed, an integer >= 0",
    "catheter": "table: the catheter",
    "vessel": "table: the vessel",
    "tracking": "table: tracking settings",
    "optimizer": "table: the default optimiser",
}
_CATHETER = {
    "length_cm": "catheter length in cm, a positive number",
    "radius_cm": "catheter radius in cm, a positive number",
    "youngs_modulus_pa": "Young's modulus in Pa, a positive number",
    "actuator_count_min": "smallest actuator count, integer (default 1)",
    "actuator_count_max": "largest actuator count, integer (default 4)",
    "actuator_counts": "explicit list of actuator counts (instead of min/max)",
    "section_lengths_cm": "table: actuator count -> section lengths in cm",
}
_VESSEL = {
    "name": "display name",
    "tree": "table: fractal tree parameters",
    "pieces": 'array of pieces such as "line 8", "arc 10 +40"',
    "start_cm": "start point [x, y] in cm for pieces (default [0, 0])",
    "heading_deg": "initial heading in degrees for pieces (default 90)",
    "centerline": "table: a centerline file",
    "points_cm": "inline centerline [[x, y], ...] in cm",
    "radius_cm": "vessel radius per inline point in cm",
    "source_file": "record of the file an inline centerline came from",
}
_VESSEL_FORMS = ("tree", "pieces", "centerline", "points_cm")
_TREE = {
    "n_br": f"tree depth, an integer from 1 to {max_tree_depth()}",
    "lambda1": "length ratio of the phi1 child, a positive number",
    "lambda2": "length ratio of the phi2 child, a positive number",
    "phi1_deg": "heading change of the phi1 child in degrees",
    "phi2_deg": "heading change of the phi2 child in degrees",
    "root_length_cm": "root segment length L0 in cm, a positive number",
    "root_heading_deg": "root heading in degrees (default 90)",
}
_CENTERLINE = {
    "file": "path of a .csv or .npy file, relative to the scenario file",
    "units": 'units of the file: "mm", "cm" (default) or "m"',
    "resample_spacing_cm": "resample to uniform arc length at most this spacing (cm)",
}
_TRACKING = {
    "tip_threshold_cm": "tip distance threshold in cm, a positive number",
    "body_threshold_cm": "body distance threshold in cm, a positive number",
    "moment_step_max_nm": "M_max in N·m, bound on each step's moment change",
    "moment_limit_nm": "optional absolute |M_i| limit in N·m",
    "spacing_cm": "nominal point spacing in cm (or n_points)",
    "n_points": "number of nominal points (or spacing_cm)",
    "body_samples": "S, body samples per step (default 100)",
    "gamma": "weight of the mean body distance (default 1)",
    "sample_scheme": '"grid" (default) or "mc"',
    "body_metric": '"max" (default) or "mean"',
    "base_motion": '"rail" (default) or "straight"',
}
_OPTIMIZER = {
    "name": 'optimiser plugin name (default "ga")',
    "options": "table of options passed to the optimiser",
}


def _parse_catheter(ctx: _Ctx, data: Mapping[str, Any]) -> CatheterSpec:
    p = "catheter"
    t = _table(ctx, data, "catheter", "", required=True)
    assert t is not None
    _check_keys(ctx, t, p, _CATHETER, ("length_cm", "radius_cm", "youngs_modulus_pa"))
    length = _number(ctx, t, "length_cm", p, unit="cm")
    radius = _number(ctx, t, "radius_cm", p, unit="cm")
    modulus = _number(ctx, t, "youngs_modulus_pa", p, unit="Pa")

    if "actuator_counts" in t:
        for key in ("actuator_count_min", "actuator_count_max"):
            if key in t:
                raise ctx.error(
                    _join(p, key),
                    "give either catheter.actuator_counts or "
                    "catheter.actuator_count_min/max, not both",
                    t[key],
                )
        raw = t["actuator_counts"]
        field = _join(p, "actuator_counts")
        if not isinstance(raw, list) or not raw:
            raise ctx.error(
                field, f"must be a non-empty array of integers from 1 to {MAX_ACTUATORS}", raw
            )
        for i, n in enumerate(raw):
            if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_ACTUATORS:
                raise ctx.error(f"{field}[{i}]", f"must be an integer from 1 to {MAX_ACTUATORS}", n)
        if len(set(raw)) != len(raw) or raw != sorted(raw):
            raise ctx.error(field, "must be strictly increasing (no repeats)", raw)
        counts = tuple(raw)
    else:
        n_min = _integer(
            ctx, t, "actuator_count_min", p, minimum=1, maximum=MAX_ACTUATORS, default=1
        )
        n_max = _integer(
            ctx,
            t,
            "actuator_count_max",
            p,
            minimum=n_min,
            maximum=MAX_ACTUATORS,
            default=max(4, n_min),
            what="at least catheter.actuator_count_min",
        )
        counts = tuple(range(n_min, n_max + 1))

    sections: dict[int, tuple[float, ...]] = {}
    st = _table(ctx, t, "section_lengths_cm", p, required=False) or {}
    sp = _join(p, "section_lengths_cm")
    for key, value in st.items():
        field = _join(sp, str(key))
        try:
            n = int(key)
        except ValueError:
            n = 0
        if n < 1 or str(n) != str(key).strip():
            raise ctx.error(
                field, f"key must be an actuator count (an integer such as 2), got {key!r}", value
            )
        if n not in counts:
            raise ctx.error(
                field,
                f"actuator count {n} is not among the scenario's actuator counts {list(counts)}",
                value,
            )
        if not isinstance(value, list) or len(value) != n:
            got = f"{len(value)} values" if isinstance(value, list) else _kind(value)
            raise ctx.error(
                field,
                f"must be an array of {n} section lengths in cm (one per actuator), got {got}",
                value,
            )
        lengths = []
        for i, x in enumerate(value):
            if (
                isinstance(x, bool)
                or not isinstance(x, (int, float))
                or not math.isfinite(x)
                or x <= 0
            ):
                raise ctx.error(f"{field}[{i}]", "must be a positive number (cm)", x)
            lengths.append(float(x))
        total = math.fsum(lengths)
        if abs(total - length) > SECTION_SUM_RTOL * length:
            raise ctx.error(
                field,
                f"sections sum to {total:.10g} cm but catheter.length_cm is "
                f"{length:.10g} cm; they must match within a relative "
                f"{SECTION_SUM_RTOL:g}",
                value,
            )
        sections[n] = tuple(lengths)
    return CatheterSpec(length, radius, modulus, counts, sections)


def _parse_tracking(ctx: _Ctx, data: Mapping[str, Any]) -> TrackingSettings:
    p = "tracking"
    t = _table(ctx, data, "tracking", "", required=True)
    assert t is not None
    _check_keys(
        ctx, t, p, _TRACKING, ("tip_threshold_cm", "body_threshold_cm", "moment_step_max_nm")
    )
    tip = _number(ctx, t, "tip_threshold_cm", p, unit="cm")
    body = _number(ctx, t, "body_threshold_cm", p, unit="cm")
    step = _number(ctx, t, "moment_step_max_nm", p, unit="N·m")
    limit = _number(
        ctx, t, "moment_limit_nm", p, unit="N·m; leave it out for no limit", default=None
    )
    if ("spacing_cm" in t) == ("n_points" in t):
        got = "both" if "spacing_cm" in t else "neither"
        raise ctx.error(
            _join(p, "spacing_cm"),
            f"give exactly one of tracking.spacing_cm (cm) and tracking.n_points, got {got}",
        )
    spacing = _number(ctx, t, "spacing_cm", p, unit="cm", default=None)
    n_points = _integer(ctx, t, "n_points", p, minimum=1, maximum=MAX_POINTS, default=None)
    samples = _integer(ctx, t, "body_samples", p, minimum=1, maximum=MAX_BODY_SAMPLES, default=100)
    gamma = _number(ctx, t, "gamma", p, unit="", sign="nonnegative", default=1.0)
    scheme = _choice(ctx, t, "sample_scheme", p, SAMPLE_SCHEMES, "grid")
    metric = _choice(ctx, t, "body_metric", p, BODY_METRICS, "max")
    motion = _choice(ctx, t, "base_motion", p, BASE_MOTIONS, "rail")
    return TrackingSettings(
        tip, body, step, limit, spacing, n_points, samples, gamma, scheme, metric, motion
    )


def _xy(ctx: _Ctx, value: Any, field: str) -> list[float]:
    if not isinstance(value, list) or len(value) != 2:
        raise ctx.error(field, "must be an array of two numbers [x, y] (cm)", value)
    out = []
    for i, v in enumerate(value):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ctx.error(f"{field}[{i}]", "must be a finite number (cm)", v)
        out.append(float(v))
    return out


def _parse_vessel(
    ctx: _Ctx, data: Mapping[str, Any], name: str, tracking: TrackingSettings
) -> tuple[Vessel, dict[str, Any]]:
    p = "vessel"
    t = _table(ctx, data, "vessel", "", required=True)
    assert t is not None
    _check_keys(ctx, t, p, _VESSEL)
    forms = [k for k in _VESSEL_FORMS if k in t]
    if len(forms) != 1:
        got = "none" if not forms else ", ".join(f"vessel.{k}" for k in forms)
        raise ctx.error(
            p, f"needs exactly one of {', '.join('vessel.' + k for k in _VESSEL_FORMS)}; got {got}"
        )
    form = forms[0]
    for key, owner in (
        ("start_cm", "pieces"),
        ("heading_deg", "pieces"),
        ("radius_cm", "points_cm"),
        ("source_file", "points_cm"),
    ):
        if key in t and form != owner:
            raise ctx.error(_join(p, key), f"only allowed with vessel.{owner}", t[key])
    vessel_name = _string(ctx, t, "name", p, default=name, nonempty=True)
    spec: dict[str, Any] = {"name": vessel_name}

    if form == "tree":
        tp = _join(p, "tree")
        tt = _table(ctx, t, "tree", p, required=True)
        assert tt is not None
        _check_keys(
            ctx,
            tt,
            tp,
            _TREE,
            ("n_br", "lambda1", "lambda2", "phi1_deg", "phi2_deg", "root_length_cm"),
        )
        n_br = tt["n_br"]
        if isinstance(n_br, int) and not isinstance(n_br, bool) and n_br > max_tree_depth():
            raise ctx.error(
                _join(tp, "n_br"),
                f"would create 2^{n_br - 1} = {2 ** (n_br - 1)} "
                f"branches, more than 2^16; allowed: an integer from 1 to "
                f"{max_tree_depth()}",
                n_br,
            )
        params = FractalTreeParams(
            n_br=_integer(ctx, tt, "n_br", tp, minimum=1, maximum=max_tree_depth()),
            lambda1=_number(ctx, tt, "lambda1", tp, unit=""),
            lambda2=_number(ctx, tt, "lambda2", tp, unit=""),
            phi1_deg=_number(ctx, tt, "phi1_deg", tp, unit="degrees", sign="any"),
            phi2_deg=_number(ctx, tt, "phi2_deg", tp, unit="degrees", sign="any"),
            root_length_cm=_number(ctx, tt, "root_length_cm", tp, unit="cm"),
            root_heading_deg=_number(
                ctx, tt, "root_heading_deg", tp, unit="degrees", sign="any", default=90.0
            ),
        )
        vessel = fractal_tree(params, name=vessel_name)
        spec["tree"] = {
            "n_br": params.n_br,
            "lambda1": params.lambda1,
            "lambda2": params.lambda2,
            "phi1_deg": params.phi1_deg,
            "phi2_deg": params.phi2_deg,
            "root_length_cm": params.root_length_cm,
            "root_heading_deg": params.root_heading_deg,
        }

    elif form == "pieces":
        field = _join(p, "pieces")
        raw = t["pieces"]
        if not isinstance(raw, list) or not raw:
            raise ctx.error(
                field, 'must be a non-empty array of pieces such as "line 8" or "arc 10 +40"', raw
            )
        start = _xy(ctx, t["start_cm"], _join(p, "start_cm")) if "start_cm" in t else [0.0, 0.0]
        heading = _number(ctx, t, "heading_deg", p, unit="degrees", sign="any", default=90.0)
        try:
            pieces = parse_pieces(raw)
        except PieceError as exc:
            index = exc.index if exc.index is not None else 0
            raise ctx.error(f"{field}[{index}]", exc.reason, raw[index]) from None
        points = pieces_to_polyline(pieces, start=start, heading_deg=heading)
        vessel = Vessel.from_centerline(vessel_name, points)
        spec.update(pieces=[str(pc) for pc in pieces], start_cm=start, heading_deg=heading)

    elif form == "centerline":
        cp = _join(p, "centerline")
        ct = _table(ctx, t, "centerline", p, required=True)
        assert ct is not None
        _check_keys(ctx, ct, cp, _CENTERLINE, ("file",))
        file_text = _string(ctx, ct, "file", cp, default=_NO_VALUE, nonempty=True)
        units = _choice(ctx, ct, "units", cp, tuple(LENGTH_UNITS_TO_CM), "cm")
        resample = _number(ctx, ct, "resample_spacing_cm", cp, unit="cm", default=None)
        path = Path(file_text).expanduser()
        if not path.is_absolute():
            path = (ctx.base_dir / path).resolve()  # relative to the scenario file, not cwd
        try:
            data_cl = load_centerline(path, units=units, resample_spacing_cm=resample)
        except CenterlineFileError as exc:
            raise ctx.error(_join(cp, "file"), str(exc), file_text) from None
        _warn_planar(ctx, data_cl, tracking, _join(cp, "file"))
        vessel = Vessel.from_centerline(vessel_name, data_cl.points_cm, radius_cm=data_cl.radius_cm)
        spec["points_cm"] = data_cl.points_cm.tolist()
        if data_cl.radius_cm is not None:
            spec["radius_cm"] = data_cl.radius_cm.tolist()
        spec["source_file"] = {
            "file": str(path.resolve()),
            "units": units,
            "resample_spacing_cm": resample,
            "is_3d": data_cl.is_3d,
            "out_of_plane_cm": data_cl.out_of_plane_cm,
            "duplicates_removed": data_cl.duplicates_removed,
        }
        spec["source_file"] = {k: v for k, v in spec["source_file"].items() if v is not None}

    else:  # inline points
        field = _join(p, "points_cm")
        raw = t["points_cm"]
        if not isinstance(raw, list) or len(raw) < 2:
            raise ctx.error(
                field, "must be an array of at least two points [x, y] or [x, y, z] (cm)", raw
            )
        width = None
        for i, row in enumerate(raw):
            ok = (
                isinstance(row, list)
                and len(row) in (2, 3)
                and all(
                    not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)
                    for v in row
                )
            )
            if not ok or (width is not None and len(row) != width):
                need = f"{width} finite numbers" if width else "[x, y] or [x, y, z] (cm)"
                raise ctx.error(f"{field}[{i}]", f"must be {need}", row)
            width = len(row)
        radius = None
        if "radius_cm" in t:
            rf = _join(p, "radius_cm")
            radius = t["radius_cm"]
            if not isinstance(radius, list) or len(radius) != len(raw):
                raise ctx.error(
                    rf,
                    f"must be an array of {len(raw)} positive numbers (cm), one per point",
                    radius,
                )
            for i, r in enumerate(radius):
                if (
                    isinstance(r, bool)
                    or not isinstance(r, (int, float))
                    or not math.isfinite(r)
                    or r <= 0
                ):
                    raise ctx.error(f"{rf}[{i}]", "must be a positive number (cm)", r)
        if "source_file" in t:
            if not isinstance(t["source_file"], Mapping):
                raise ctx.error(_join(p, "source_file"), "must be a table", t["source_file"])
            spec["source_file"] = _json_ready(ctx, t["source_file"], _join(p, "source_file"))
        try:
            data_cl = centerline_from_points(np.array(raw, dtype=np.float64), radius=radius)
        except CenterlineFileError as exc:
            raise ctx.error(field, exc.reason) from None
        _warn_planar(ctx, data_cl, tracking, field)
        vessel = Vessel.from_centerline(vessel_name, data_cl.points_cm, radius_cm=data_cl.radius_cm)
        spec["points_cm"] = data_cl.points_cm.tolist()
        if data_cl.radius_cm is not None:
            spec["radius_cm"] = data_cl.radius_cm.tolist()
        spec = {k: spec[k] for k in ("name", "points_cm", "radius_cm", "source_file") if k in spec}

    # A nominal spacing longer than a branch would leave a single, oversized step.
    if tracking.spacing_cm is not None:
        shortest = min(vessel.branches, key=lambda b: b.length_cm)
        if shortest.length_cm < tracking.spacing_cm:
            which = "the centerline" if len(vessel.branches) == 1 else f"branch {shortest.id!r}"
            raise ctx.error(
                "tracking.spacing_cm",
                f"is longer than the vessel: {which} is "
                f"only {shortest.length_cm:.6g} cm long; the spacing must be at "
                f"most the shortest branch length",
                tracking.spacing_cm,
            )
    return vessel, spec


def _warn_planar(ctx: _Ctx, data: CenterlineData, tracking: TrackingSettings, field: str) -> None:
    if data.out_of_plane_cm > tracking.body_threshold_cm:
        where = f" ({data.source})" if data.source is not None else ""
        warnings.warn(
            f"{ctx.display}: {field}{where}: the 3-D centerline lies up to "
            f"{data.out_of_plane_cm:.4g} cm from its best-fit plane, more than "
            f"tracking.body_threshold_cm = {tracking.body_threshold_cm:g}: the planar "
            f"catheter model is only an approximation for this vessel",
            PlanarApproximationWarning,
            stacklevel=4,
        )


def _parse_optimizer(ctx: _Ctx, data: Mapping[str, Any]) -> OptimizerSpec:
    p = "optimizer"
    t = _table(ctx, data, "optimizer", "", required=False)
    if t is None:
        return OptimizerSpec()
    _check_keys(ctx, t, p, _OPTIMIZER)
    name = _string(ctx, t, "name", p, default="ga", nonempty=True)
    options = _table(ctx, t, "options", p, required=False) or {}
    return OptimizerSpec(name, _json_ready(ctx, options, _join(p, "options")))


def _build(ctx: _Ctx, data: Mapping[str, Any], name: str, source: Path | None) -> Scenario:
    if not isinstance(data, Mapping):
        raise ctx.error(None, f"a scenario must be a table, got {_kind(data)}")
    _check_keys(ctx, data, "", _TOP, ("catheter", "vessel", "tracking"))
    description = _string(ctx, data, "description", "", default="")
    seed = _integer(ctx, data, "seed", "", minimum=0, default=0)
    if seed >= 2**63:
        raise ctx.error("seed", "must be an integer from 0 to 2^63 - 1", seed)
    catheter = _parse_catheter(ctx, data)
    tracking = _parse_tracking(ctx, data)
    vessel, spec = _parse_vessel(ctx, data, name, tracking)
    # The catheter starts straight in the access vessel with its tip at the start;
    # a vessel shorter than the catheter is never entered by the whole body.
    shortest = min(vessel.branches, key=lambda b: b.length_cm)
    if shortest.length_cm < catheter.length_cm:
        which = "the centerline" if len(vessel.branches) == 1 else f"branch {shortest.id!r}"
        raise ctx.error(
            "vessel",
            f"is shorter than the catheter: {which} is "
            f"{shortest.length_cm:.6g} cm long, catheter.length_cm = "
            f"{catheter.length_cm:.6g} cm",
            shortest.length_cm,
        )
    optimizer = _parse_optimizer(ctx, data)
    return Scenario(
        name, source, description, catheter, vessel, tracking, optimizer, seed, FrozenMapping(spec)
    )


# ------------------------------------------------------------------------ entry points


def _scenario_dirs() -> list[Path]:
    package = Path(__file__).resolve().parents[1]  # .../catsim
    # Installed package first (CMake copies the files there), then the repo checkout.
    candidates = [package / "scenarios", package.parents[1] / "scenarios"]
    return [d for d in candidates if d.is_dir()]


def builtin_scenarios() -> dict[str, Path]:
    """Built-in scenarios: name -> TOML file.

    Looked up in the installed package (``catsim/scenarios/``) first, then in the
    repository's top-level ``scenarios/`` (editable / development checkouts).
    """
    found: dict[str, Path] = {}
    for directory in _scenario_dirs():
        for path in sorted(directory.glob("*.toml")):
            found.setdefault(path.stem, path)
    return dict(sorted(found.items()))


def _looks_like_path(text: str) -> bool:
    return "/" in text or "\\" in text or text.lower().endswith(".toml")


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load and validate a scenario.

    Parameters
    ----------
    name_or_path : str or Path
        A built-in name (``"tree_a"``, see :func:`builtin_scenarios`) or the path of
        a ``.toml`` scenario file. Relative paths inside the file (centerline files)
        are taken relative to the file.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        If the name is unknown, the file is missing or not valid TOML, or any field
        is invalid; the message names the file and the field.

    Warns
    -----
    PlanarApproximationWarning
        When a 3-D centerline lies farther from its plane than the body threshold.
    """
    if isinstance(name_or_path, Path) or _looks_like_path(str(name_or_path)):
        path = Path(name_or_path)
        display = str(name_or_path)
    else:
        name = str(name_or_path)
        builtins = builtin_scenarios()
        if name in builtins:
            path, display = builtins[name], builtins[name].name
        elif Path(name).is_file():
            path, display = Path(name), name
        else:
            close = difflib.get_close_matches(name, list(builtins), n=1, cutoff=0.5)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            known = ", ".join(builtins) or "none found"
            raise ScenarioError(
                None,
                None,
                f"unknown scenario: not a built-in name (built-in: "
                f"{known}){hint} and not a .toml file",
                display=repr(name),
            )
    if not path.is_file():
        raise ScenarioError(
            path,
            None,
            "scenario file not found" if not path.exists() else "not a file",
            display=display,
        )
    if path.suffix.lower() != ".toml":
        raise ScenarioError(
            path,
            None,
            f"a scenario file must be a .toml file, got {path.suffix or 'no suffix'!r}",
            display=display,
        )
    try:
        text = path.read_text(encoding="utf-8")
        data = tomllib.loads(text)
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            path, None, f"not a UTF-8 text file ({exc.reason})", display=display
        ) from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(path, None, f"not valid TOML: {exc}", display=display) from None
    ctx = _Ctx(path, display, path.resolve().parent)
    return _build(ctx, data, path.stem, path)


def scenario_from_dict(
    data: Mapping[str, Any], *, name: str | None = None, base_dir: str | Path | None = None
) -> Scenario:
    """Validate a scenario given as a dict (e.g. :meth:`Scenario.to_dict` output).

    Parameters
    ----------
    data : Mapping
        The scenario tables. ``name`` and ``source`` keys, as written by
        :meth:`Scenario.to_dict`, are accepted and used when the arguments are None.
    name : str, optional
        Scenario name (default ``data["name"]`` or ``"scenario"``).
    base_dir : str or Path, optional
        Directory for relative centerline paths (default: the current directory).

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        As :func:`load_scenario`; the file is shown as ``<dict>``.
    """
    body = dict(data)
    recorded_name = body.pop("name", None)
    recorded_source = body.pop("source", None)
    final_name = name or (
        recorded_name if isinstance(recorded_name, str) and recorded_name else "scenario"
    )
    source = Path(recorded_source) if isinstance(recorded_source, str) else None
    ctx = _Ctx(None, "<dict>", Path(base_dir) if base_dir is not None else Path.cwd())
    return _build(ctx, body, final_name, source)


# ------------------------------------------------------------------------------ summary


def _g(x: float) -> str:
    return f"{x:.6g}"


def describe(scenario: Scenario) -> str:
    """A one-screen human summary of a scenario.

    Covers the catheter (with EI), the vessel (kind, branch count and lengths),
    the tracking settings (thresholds, spacing and nominal points, sampling) and
    the optimiser.
    """
    s = scenario
    c = s.catheter
    t = s.tracking
    v = s.vessel
    # Built-in files live deep inside site-packages: name them, don't print the path.
    builtin = s.source is not None and builtin_scenarios().get(s.name) == s.source
    where = "  (built-in)" if builtin else (f"  ({s.source})" if s.source else "")
    lines = [f"Scenario {s.name}{where}"]
    if s.description:
        lines.append(f"  {s.description}")

    counts = c.actuator_counts
    count_text = (
        f"{counts[0]}..{counts[-1]}"
        if list(counts) == list(range(counts[0], counts[-1] + 1))
        else ", ".join(map(str, counts))
    )
    lines.append(
        f"Catheter   l = {_g(c.length_cm)} cm, r = {_g(c.radius_cm)} cm, "
        f"E = {c.youngs_modulus_pa:.4g} Pa, EI = {c.bending_stiffness_nm2:.5g} N·m²"
    )
    explicit = ", ".join(
        f"n={n}: [{', '.join(_g(x) for x in ls)}]" for n, ls in c.section_lengths_cm.items()
    )
    lines.append(
        f"           actuators {count_text}; sections equal (l/n)"
        + (f" except {explicit} cm" if explicit else "")
    )

    spec = dict(s.vessel_spec or {})
    lengths = np.array([b.length_cm for b in v.branches])
    if "tree" in spec:
        tr = spec["tree"]
        kind = (
            f"fractal tree: n_br = {tr['n_br']}, L0 = {_g(tr['root_length_cm'])} cm, "
            f"λ = {_g(tr['lambda1'])} / {_g(tr['lambda2'])}, "
            f"φ = {_g(tr['phi1_deg'])}° / {_g(tr['phi2_deg'])}°"
        )
    elif "pieces" in spec:
        kind = f"{len(spec['pieces'])} pieces: " + ", ".join(spec["pieces"])
    elif "source_file" in spec and "file" in spec["source_file"]:
        sf = spec["source_file"]
        kind = f"centerline file {sf['file']} ({sf.get('units', 'cm')})"
        if sf.get("is_3d"):
            kind += f", 3-D, out of plane {sf['out_of_plane_cm']:.3g} cm"
    else:
        kind = "inline centerline"
    # Long piece lists and file paths wrap; three lines at most keep it to one screen.
    wrapped = textwrap.wrap(f"{v.name}: {kind}", width=78, break_long_words=True)
    if len(wrapped) > 3:
        wrapped = [*wrapped[:2], wrapped[2][:74] + " ..."]
    lines.append("Vessel     " + "\n           ".join(wrapped))
    n_vertices = sum(b.points.shape[0] for b in v.branches)
    if len(v.branches) == 1:
        lines.append(
            f"           1 branch, length {_g(lengths[0])} cm, "
            f"{v.branches[0].points.shape[0]} vertices"
        )
    else:
        lines.append(
            f"           {len(v.branches)} branches ({len(v.segments)} segments, "
            f"{n_vertices} branch vertices)"
        )
        lines.append(
            f"           branch length min {_g(lengths.min())} / mean "
            f"{_g(lengths.mean())} / max {_g(lengths.max())} cm"
        )

    n_nominal = [t.nominal_arc_lengths(float(x)).size for x in lengths]
    nominal = (
        f"{min(n_nominal)}"
        if min(n_nominal) == max(n_nominal)
        else f"{min(n_nominal)}..{max(n_nominal)}"
    )
    spacing = (
        f"spacing {_g(t.spacing_cm)} cm" if t.spacing_cm is not None else f"n_points = {t.n_points}"
    )
    limit = "no |M| limit" if t.moment_limit_nm is None else f"|M| <= {_g(t.moment_limit_nm)} N·m"
    lines.append(
        f"Tracking   d_tip <= {_g(t.tip_threshold_cm)} cm, d_body ({t.body_metric}) <= "
        f"{_g(t.body_threshold_cm)} cm"
    )
    lines.append(f"           M_max = {_g(t.moment_step_max_nm)} N·m per step, {limit}")
    lines.append(f"           {spacing} -> {nominal} nominal points per branch")
    lines.append(
        f"           S = {t.body_samples} body samples ({t.sample_scheme}), "
        f"γ = {_g(t.gamma)}, base motion {t.base_motion}"
    )
    options = ", ".join(f"{k} = {_show(val, 30)}" for k, val in s.optimizer.options.items())
    lines.append(
        f"Optimiser  {s.optimizer.name}" + (f" ({options})" if options else " (default options)")
    )
    lines.append(f"Seed       {s.seed}")
    return "\n".join(lines)
