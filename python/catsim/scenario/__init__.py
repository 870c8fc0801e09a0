"""Scenario files: schema, defaults, validation, built-in scenarios and a summary.

A scenario is a TOML file with units in its key names (lengths in cm, Young's
modulus in Pa, moments in N·m, written ``_Nm``, angles in degrees)::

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
    # bending_patterns = ["planar", "alternating", "helical"]  # 3-D designs (default
    #                            # ["planar"]); a design is (count, pattern)
    # [catheter.bending_directions_deg]   # explicit ψ per section (degrees) for a count:
    # 3 = [0, 90, 0]             # its only design, pattern "custom"

    [vessel]                     # exactly one of: tree, pieces, centerline, points_cm,
    #                            # network
    pieces = ["line 8", "arc 10 +40"]   # with optional start_cm = [0, 0], heading_deg = 90
    # [vessel.tree]  n_br, lambda1, lambda2, phi1_deg, phi2_deg, root_length_cm,
    #                root_heading_deg (default 90), twist_deg (optional: a 3-D tree)
    # [vessel.centerline]  file (relative to this file), units ("mm" | "cm" | "m",
    #                      required), resample_spacing_cm (optional)
    # points_cm = [[x, y], ...] or [[x, y, z], ...] (+ optional radius_cm = [...])
    # [vessel.network]  files, units (required), inlet, outlets, ... (networks)
    # name = "..."               # optional display name (default: the scenario name)
    # projection = "none"        # 3-D centerlines and networks: "none" (tracked in
    #                            # 3-D, the default) | "best_fit_plane"
    # reference_normal = [0, 0, 1]   # optional: e1 of the start frame (3-D)
    # [vessel.target]            # optional (centerlines, networks): start_offset_cm,
    #                            # reverse, stop_at_arc_cm or stop_near_cm = [x, y, z];
    #                            # [vessel.target.branch.ID] stop_... per branch

    [tracking]
    tip_threshold_cm = 0.1
    body_threshold_cm = 0.2
    moment_step_max_Nm = 5.0     # M_max, bound on each step's change
    moment_limit_Nm = 10.0       # optional absolute |M_i| limit (absent = off)
    spacing_cm = 0.2             # or n_points = 18 (exactly one)
    body_samples = 100           # S
    gamma = 1.0
    sample_scheme = "grid"       # "grid" | "mc"
    body_metric = "max"          # "max" | "mean"
    base_motion = "rail"         # "rail" | "straight"
    roll = false                 # true: each step may also roll the catheter (3-D)
    roll_step_max_deg = 45.0     # bound on each step's roll

    [optimizer]
    name = "slsqp"
    options = {}                 # free-form, passed to the optimiser plugin

Every field is checked on loading. A problem raises :class:`ScenarioError`, whose
message names the file, the field (dotted path), the value and what is allowed.
So are the quantities the keys imply (:mod:`.limits`), each blamed on the key that
causes it: bending stiffness EI from 1e-30 to 1e30 N·m²; M_max·l/EI at most 1e6
rad; lengths, coordinates and every vessel segment from 1e-6 cm to 1e6 cm; at most
100,000 steps (nominal points) per branch and 20,000,000 in all, 65,536 branches
and 2,000,000 vertices. ``catsim validate`` prints these limits.
The old moment keys ``moment_step_max_nm`` / ``moment_limit_nm`` still load from
files, with a FutureWarning naming the new key (silently from a dict, e.g. the
scenario recorded in an old results.json).

Layout: :mod:`.spec` (the records, choices and limits), :mod:`.fields` (the schema
table and its checker), :mod:`.limits` (the implied quantities), :mod:`.parse`
(tables to records), :mod:`.vessel_forms` (one parser per vessel form),
:mod:`.network_form`, :mod:`.target_form` (``[vessel.target]``), :mod:`.bending`
(bending-direction patterns),
:mod:`.describe` (the summary); this module finds and loads scenarios.

Pure Python + numpy: this package does not need the compiled core.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from catsim._checks import did_you_mean
from catsim.scenario.checker import Context, ScenarioError
from catsim.scenario.describe import describe
from catsim.scenario.parse import build_scenario
from catsim.scenario.spec import (
    BASE_MOTIONS,
    BODY_METRICS,
    MAX_ACTUATORS,
    SAMPLE_SCHEMES,
    BaseMotion,
    BodyMetric,
    CatheterSpec,
    FrozenMapping,
    OptimizerSpec,
    SampleScheme,
    Scenario,
    TrackingSettings,
    nominal_arc_lengths,
)
from catsim.vessels.files import PlanarApproximationWarning
from catsim.vessels.planar import ImplausibleSizeWarning

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

__all__ = [
    "BASE_MOTIONS",
    "BODY_METRICS",
    "MAX_ACTUATORS",
    "SAMPLE_SCHEMES",
    "BaseMotion",
    "BodyMetric",
    "CatheterSpec",
    "FrozenMapping",
    "ImplausibleSizeWarning",
    "OptimizerSpec",
    "PlanarApproximationWarning",
    "SampleScheme",
    "Scenario",
    "ScenarioError",
    "TrackingSettings",
    "builtin_scenarios",
    "describe",
    "load_scenario",
    "nominal_arc_lengths",
    "scenario_from_dict",
]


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


def load_scenario(
    name_or_path: str | Path, *, edit: Callable[[dict[str, Any]], None] | None = None
) -> Scenario:
    """Load and validate a scenario.

    Parameters
    ----------
    name_or_path : str or Path
        A built-in name (``"tree_a"``, see :func:`builtin_scenarios`) or the path of
        a ``.toml`` scenario file. Relative paths inside the file (centerline files)
        are taken relative to the file.
    edit : callable, optional
        Changes the file's tables in place before they are checked (the command
        line's ``--set``, see :mod:`catsim.scenario.flags`); messages then name the
        file "with command-line settings".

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
        When a centerline projected onto its best-fit plane (``projection =
        "best_fit_plane"``) lies farther from it than its lumen radius (or, without
        radii, than the body threshold).
    ImplausibleSizeWarning
        When a vessel read from data has a lumen radius above 2 cm or a path longer
        than 2 m (a unit slip, usually).
    FutureWarning
        When the file uses an old key name (``moment_step_max_nm``).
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
            close = did_you_mean(name, builtins, cutoff=0.5)
            hint = f"; did you mean {close!r}?" if close else ""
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
    if edit is not None:
        edit(data)
        display = f"{display} (with command-line settings)"
    ctx = Context(path, display, path.resolve().parent, warn_old_keys=True)
    return build_scenario(ctx, data, path.stem, path)


def scenario_from_dict(
    data: Mapping[str, Any], *, name: str | None = None, base_dir: str | Path | None = None
) -> Scenario:
    """Validate a scenario given as a dict (e.g. :meth:`Scenario.to_dict` output).

    Parameters
    ----------
    data : Mapping
        The scenario tables. ``name`` and ``source`` keys, as written by
        :meth:`Scenario.to_dict`, are accepted and used when the arguments are None.
        The old moment keys (``moment_step_max_nm``) are accepted without a warning.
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
    base = Path(base_dir) if base_dir is not None else Path.cwd()
    ctx = Context(None, "<dict>", base, warn_old_keys=False)
    return build_scenario(ctx, body, final_name, source)
