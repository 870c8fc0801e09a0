"""The scenario file schema as a table of fields.

Each :class:`Field` says what a key holds (kind, unit, bounds, default) and, in a
few words, what it is for (shown for missing and unknown keys). The tables below
(:data:`TOP`, :data:`CATHETER`, ...) are the whole schema; the one checker that
reads them is :mod:`catsim.scenario.checker`.

About 500 lines: it is the whole schema, one table per scenario table.

Pure Python: this module does not need the compiled core.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from catsim.scenario.spec import (
    BASE_MOTIONS,
    BODY_METRICS,
    CLEARANCES,
    MAX_ACTUATORS,
    MAX_BODY_SAMPLES,
    MAX_LENGTH_CM,
    MAX_POINTS,
    MAX_STEPS_PER_BRANCH,
    MIN_LENGTH_CM,
    SAMPLE_SCHEMES,
)
from catsim.units import LENGTH_UNITS_TO_CM
from catsim.vessels.fractal import max_tree_depth
from catsim.vessels.network import DEFAULT_JOIN_TOLERANCE_CM

__all__ = [
    "CATHETER",
    "CENTERLINE",
    "NETWORK",
    "OMIT",
    "OPTIMIZER",
    "PROJECTIONS",
    "REQUIRED",
    "TARGET",
    "TOP",
    "TRACKING",
    "TREE",
    "VESSEL",
    "VESSEL_FORMS",
    "Field",
    "Schema",
    "field_of",
]


class _Marker:
    def __init__(self, name: str) -> None:
        self.name = name

    def __repr__(self) -> str:
        return self.name


#: Default of a key that must be present.
REQUIRED: Any = _Marker("REQUIRED")
#: Default of a key that may be absent: the record's own default applies.
OMIT: Any = _Marker("OMIT")


@dataclass(frozen=True)
class Field:
    """One key of a scenario table.

    Attributes
    ----------
    key : str
        The key as written in the file.
    kind : str
        ``"number"``, ``"integer"``, ``"choice"``, ``"string"``, ``"boolean"``, ``"table"`` or
        ``"value"`` (any TOML value; its parser checks it).
    help : str
        What the key holds, shown for missing and unknown keys.
    unit : str
        Unit shown in messages of numbers (``"cm"``).
    sign : str
        For numbers: ``"positive"``, ``"nonnegative"`` or ``"any"``.
    minimum, maximum : int or None
        Bounds of integers (inclusive).
    span : (float, float) or None
        Bounds of a number (inclusive), checked after its sign, with the words
        ``span_why`` saying what they keep out.
    what : str
        Extra words on an integer's bounds (``"at least ..."``).
    choices : tuple of str
        Allowed strings of a choice.
    default : object
        :data:`REQUIRED`, :data:`OMIT` or the value used when the key is absent.
    nonempty : bool
        For strings: whether blank strings are refused.
    old_key : str or None
        A deprecated spelling still read (with a FutureWarning from files).
    """

    key: str
    kind: str
    help: str
    unit: str = ""
    sign: str = "positive"
    minimum: int | None = None
    maximum: int | None = None
    span: tuple[float, float] | None = None
    span_why: str = ""
    what: str = ""
    choices: tuple[str, ...] = ()
    default: Any = REQUIRED
    nonempty: bool = False
    old_key: str | None = None

    def but(self, **changes: Any) -> Field:
        """A copy with some attributes changed (bounds that depend on other keys)."""
        return dataclasses.replace(self, **changes)


Schema = Sequence[Field]

#: The span of lengths: 10 nm to 10 km (see :data:`~catsim.scenario.spec.MIN_LENGTH_CM`).
LENGTH_SPAN = {
    "span": (MIN_LENGTH_CM, MAX_LENGTH_CM),
    "span_why": "10 nm to 10 km, the lengths catsim computes with",
}

#: What is done with 3-D centerline points (method.md section 7).
PROJECTIONS = ("none", "best_fit_plane")

# ------------------------------------------------------------------------------ tables

TOP: Schema = (
    Field("description", "string", "free text", default=""),
    Field("seed", "integer", "run seed, an integer >= 0", minimum=0, default=0),
    Field("catheter", "table", "table: the catheter"),
    Field("vessel", "table", "table: the vessel"),
    Field("tracking", "table", "table: tracking settings"),
    Field("optimizer", "table", "table: the default optimiser", default=None),
)
CATHETER: Schema = (
    Field(
        "length_cm", "number", "catheter length in cm, a positive number", unit="cm", **LENGTH_SPAN
    ),
    Field(
        "radius_cm", "number", "catheter radius in cm, a positive number", unit="cm", **LENGTH_SPAN
    ),
    Field("youngs_modulus_pa", "number", "Young's modulus in Pa, a positive number", unit="Pa"),
    Field(
        "actuator_count_min",
        "integer",
        "smallest actuator count, integer (default 1)",
        minimum=1,
        maximum=MAX_ACTUATORS,
        default=1,
    ),
    Field(
        "actuator_count_max",
        "integer",
        "largest actuator count, integer (default 4)",
        maximum=MAX_ACTUATORS,
    ),
    Field("actuator_counts", "value", "explicit list of actuator counts (instead of min/max)"),
    Field(
        "section_lengths_cm",
        "table",
        "table: actuator count -> section lengths in cm",
        default=None,
    ),
    Field(
        "bending_directions_deg",
        "table",
        "table: actuator count -> bending direction of each section in degrees (3-D)",
        default=None,
    ),
    Field(
        "bending_patterns",
        "value",
        'bending-direction patterns to compare: "planar" (default), "alternating", "helical"',
        default=None,
    ),
)
VESSEL: Schema = (
    Field("name", "string", "display name", nonempty=True),
    Field("tree", "table", "table: fractal tree parameters"),
    Field("pieces", "value", 'array of pieces such as "line 8", "arc 10 +40"'),
    Field("start_cm", "value", "start point [x, y] in cm for pieces (default [0, 0])", unit="cm"),
    Field(
        "heading_deg",
        "number",
        "initial heading in degrees for pieces (default 90)",
        unit="degrees",
        sign="any",
        default=90.0,
    ),
    Field("centerline", "table", "table: a centerline file"),
    Field("points_cm", "value", "inline centerline [[x, y], ...] in cm"),
    Field("network", "table", "table: a centerline network (VTK, Slicer, CSV files)"),
    Field("radius_cm", "value", "vessel radius per inline point in cm"),
    Field("source_file", "value", "record of the file an inline centerline came from"),
    Field(
        "reference_normal",
        "value",
        "[x, y, z]: e1 of the start frame (3-D), projected orthogonal to the first tangent",
        default=None,
    ),
    Field(
        "projection",
        "choice",
        '3-D centerlines: "none" (default: tracked in 3-D) or "best_fit_plane"',
        choices=PROJECTIONS,
        default=None,
    ),
    Field(
        "target",
        "table",
        "table: where each branch starts and stops (stop_at_arc_cm, stop_near_cm, "
        "start_offset_cm, reverse)",
        default=None,
    ),
)
#: The keys of [vessel] that each make a vessel; exactly one must be given.
VESSEL_FORMS = ("tree", "pieces", "centerline", "points_cm", "network")

TREE: Schema = (
    Field("n_br", "integer", f"tree depth, an integer from 1 to {max_tree_depth()}", minimum=1),
    Field("lambda1", "number", "length ratio of the phi1 child, a positive number"),
    Field("lambda2", "number", "length ratio of the phi2 child, a positive number"),
    Field(
        "phi1_deg",
        "number",
        "heading change of the phi1 child in degrees",
        unit="degrees",
        sign="any",
    ),
    Field(
        "phi2_deg",
        "number",
        "heading change of the phi2 child in degrees",
        unit="degrees",
        sign="any",
    ),
    Field(
        "root_length_cm",
        "number",
        "root segment length L0 in cm, a positive number",
        unit="cm",
        **LENGTH_SPAN,
    ),
    Field(
        "root_heading_deg",
        "number",
        "root heading in degrees (default 90)",
        unit="degrees",
        sign="any",
        default=90.0,
    ),
    Field(
        "twist_deg",
        "number",
        "turn of each bifurcation plane about its parent segment in degrees (3-D tree)",
        unit="degrees",
        sign="any",
        default=None,
    ),
)
CENTERLINE: Schema = (
    Field(
        "file",
        "string",
        "path of a .csv or .npy file, relative to the scenario file",
        nonempty=True,
    ),
    Field(
        "units",
        "choice",
        'length unit of the file; give units = "mm" for imaging data (VMTK, 3D Slicer), '
        '"cm" or "m"; catsim never guesses it',
        choices=tuple(LENGTH_UNITS_TO_CM),
    ),
    Field(
        "resample_spacing_cm",
        "number",
        "resample to uniform arc length at most this spacing (cm)",
        unit="cm",
        **LENGTH_SPAN,
        default=None,
    ),
)
#: Projections of a 3-D network (the same as [vessel] projection).
NETWORK_PROJECTIONS = PROJECTIONS
NETWORK: Schema = (
    Field(
        "files",
        "value",
        "a network file (.vtp, .vtk, .mrk.json, .csv, .tsv, .txt), a list of them or a "
        "folder, relative to the scenario file",
        default=None,
    ),
    Field(
        "units",
        "choice",
        'length unit of the files: "mm" for imaging data (VMTK, 3D Slicer), "cm" or "m"; '
        "catsim never guesses it",
        choices=tuple(LENGTH_UNITS_TO_CM),
        default=None,
    ),
    Field(
        "inlet",
        "value",
        '"auto" (default: where most lines start), an end point index, '
        '[line name, "start" | "end"] or [x, y, z] in cm',
        default="auto",
    ),
    Field("outlets", "value", "line names to stop at (default: every end reached)", default=None),
    Field(
        "radius_array",
        "value",
        'VTK point array of the lumen radius (default "MaximumInscribedSphereRadius"; false: none)',
        default="MaximumInscribedSphereRadius",
    ),
    Field(
        "merge_tolerance_cm",
        "number",
        "paths closer than this share vertices (default 0.5 x the smaller lumen radius)",
        unit="cm",
        sign="nonnegative",
        default=None,
    ),
    Field(
        "join_tolerance_cm",
        "number",
        f"line ends closer than this meet (default {DEFAULT_JOIN_TOLERANCE_CM:g} cm)",
        unit="cm",
        default=DEFAULT_JOIN_TOLERANCE_CM,
    ),
    Field(
        "projection",
        "choice",
        '"none" (default: tracked in 3-D) or "best_fit_plane" (the projection onto one plane)',
        choices=NETWORK_PROJECTIONS,
        default=None,
    ),
    Field(
        "branches",
        "value",
        "inline branches [{id, points_cm, radius_cm}, ...] (as results record them)",
        default=None,
    ),
    Field("source", "value", "record of the files an inline network came from", default=None),
)
TRACKING: Schema = (
    Field(
        "tip_threshold_cm",
        "number",
        "tip distance threshold in cm, a positive number",
        unit="cm",
    ),
    Field(
        "body_threshold_cm",
        "number",
        "body distance threshold in cm, a positive number",
        unit="cm",
    ),
    Field(
        "moment_step_max_Nm",
        "number",
        "M_max in N·m, bound on each step's moment change",
        unit="N·m",
        old_key="moment_step_max_nm",
    ),
    Field(
        "moment_limit_Nm",
        "number",
        "optional absolute |M_i| limit in N·m",
        unit="N·m; leave it out for no limit",
        default=OMIT,
        old_key="moment_limit_nm",
    ),
    Field(
        "strain_max",
        "number",
        "optional surface strain limit r |M_i| / (E I) of every section, a fraction "
        "(0.3 = 30 %; method.md section 9)",
        unit="(a fraction); leave it out for no limit",
        span=(0.0, 10.0),
        span_why="a strain from 0 to 10 (1000 %)",
        default=OMIT,
    ),
    Field(
        "spacing_cm",
        "number",
        "nominal point spacing in cm (or n_points)",
        unit="cm",
        default=OMIT,
    ),
    Field(
        "n_points",
        "integer",
        "number of nominal points (or spacing_cm)",
        minimum=1,
        maximum=MAX_POINTS,
        what=f"at most {MAX_STEPS_PER_BRANCH} steps per branch",
        default=OMIT,
    ),
    Field(
        "body_samples",
        "integer",
        "S, body samples per step (default 100)",
        minimum=1,
        maximum=MAX_BODY_SAMPLES,
        default=OMIT,
    ),
    Field(
        "gamma",
        "number",
        "weight of the mean body distance (default 1)",
        sign="nonnegative",
        default=OMIT,
    ),
    Field(
        "sample_scheme",
        "choice",
        '"grid" (default) or "mc"',
        choices=SAMPLE_SCHEMES,
        default=OMIT,
    ),
    Field(
        "body_metric",
        "choice",
        '"max" (default) or "mean"',
        choices=BODY_METRICS,
        default=OMIT,
    ),
    Field(
        "base_motion",
        "choice",
        '"rail" (default) or "straight"',
        choices=BASE_MOTIONS,
        default=OMIT,
    ),
    Field(
        "roll",
        "boolean",
        "true: each step may also roll the catheter about its axis (3-D; default false)",
        default=OMIT,
    ),
    Field(
        "roll_step_max_deg",
        "number",
        "bound on each step's roll in degrees (default 45)",
        unit="degrees",
        span=(0.0, 180.0),
        span_why="a roll beyond half a turn is the opposite roll",
        default=OMIT,
    ),
    Field(
        "clearance",
        "choice",
        '"lumen" (every body sample inside the lumen, less the catheter radius and '
        'wall_margin_cm; body_metric "max" only; the default where the vessel has radii) '
        'or "fixed" (d_body <= body_threshold_cm; the default without radii or with '
        'body_metric = "mean")',
        choices=CLEARANCES,
        default=OMIT,
    ),
    Field(
        "wall_margin_cm",
        "number",
        "safety margin m of the lumen clearance in cm, >= 0 (default 0)",
        unit="cm",
        sign="nonnegative",
        default=OMIT,
    ),
)
TARGET: Schema = (
    Field(
        "start_offset_cm",
        "number",
        "arc length of the centerline where tracking starts (default 0)",
        unit="cm",
        sign="nonnegative",
        default=0.0,
    ),
    Field(
        "reverse",
        "boolean",
        "true: track the centerline from its end to its start (single centerlines)",
        default=False,
    ),
    Field(
        "stop_at_arc_cm",
        "number",
        "stop at this arc length of the branch (cm from its start, before any offset)",
        unit="cm",
        default=None,
    ),
    Field(
        "stop_near_cm",
        "value",
        "stop at the centerline point nearest this landmark [x, y(, z)] in cm",
        default=None,
    ),
    Field(
        "branch",
        "table",
        "table: per branch id, its own stop_at_arc_cm or stop_near_cm",
        default=None,
    ),
)
OPTIMIZER: Schema = (
    Field(
        "name", "string", 'optimiser plugin name (default "slsqp")', default="slsqp", nonempty=True
    ),
    Field("options", "table", "table of options passed to the optimiser", default=None),
)


def field_of(schema: Schema, key: str) -> Field:
    """The field of ``schema`` with key ``key``."""
    for f in schema:
        if f.key == key:
            return f
    raise KeyError(key)
