"""The ``[vessel]`` table: one parser per vessel form, chosen by a table.

A vessel is written in exactly one form (:data:`FORM_PARSERS`): a fractal
``tree``, a list of ``pieces``, a ``centerline`` file or inline ``points_cm``.
Each parser returns the :class:`~catsim.vessels.tree.Vessel` and the JSON-ready
record of the form kept in ``Scenario.vessel_spec``.

Pure Python + numpy: this module does not need the compiled core.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from catsim._checks import number_fault
from catsim.scenario.checker import (
    Context,
    caller_stacklevel,
    check_keys,
    join,
    json_ready,
    read_field,
    read_fields,
    read_table,
)
from catsim.scenario.fields import (
    CENTERLINE,
    TOP,
    TREE,
    VESSEL,
    VESSEL_FORMS,
    field_of,
)
from catsim.scenario.form_tools import VesselSpec, form_table, is_finite_row
from catsim.scenario.limits import (
    check_centerline_rows,
    check_pieces,
    check_resampling,
    check_tree,
    check_vessel,
    warn_implausible_sizes,
)
from catsim.scenario.network_form import network_form
from catsim.scenario.spec import MAX_VERTICES, TrackingSettings
from catsim.scenario.target_form import apply_target_table
from catsim.units import LENGTH_UNITS_TO_CM
from catsim.vessels.files import (
    CenterlineFileError,
    LoadedCenterline,
    PlanarApproximationWarning,
    centerline_from_points,
    read_centerline_columns,
)
from catsim.vessels.fractal import FractalTreeParams, fractal_tree, max_tree_depth
from catsim.vessels.pieces import PieceError, parse_pieces, pieces_to_polyline
from catsim.vessels.tree import Vessel

__all__ = ["FORM_PARSERS", "parse_vessel", "shortest_branch"]

FormParser = Callable[
    [Context, Mapping[str, Any], str, str, TrackingSettings], tuple[Vessel, VesselSpec]
]

#: Keys of [vessel] that belong to one form only.
_FORM_OF_KEY = {
    "start_cm": "pieces",
    "heading_deg": "pieces",
    "radius_cm": "points_cm",
    "source_file": "points_cm",
}
#: Keys of [vessel] that only some forms take.
_FORMS_OF_KEY = {"projection": ("centerline", "points_cm", "network")}


def shortest_branch(vessel: Vessel) -> tuple[float, str]:
    """Length (cm) of the vessel's shortest branch, and how messages name it."""
    shortest = min(vessel.branches, key=lambda b: b.length_cm)
    which = "the centerline" if len(vessel.branches) == 1 else f"branch {shortest.id!r}"
    return shortest.length_cm, which


def _tree(
    ctx: Context, t: Mapping[str, Any], p: str, name: str, tracking: TrackingSettings
) -> tuple[Vessel, VesselSpec]:
    tp, tt = form_table(ctx, t, p, "tree", TREE)
    n_br = tt["n_br"]
    depth = max_tree_depth()
    if isinstance(n_br, int) and not isinstance(n_br, bool) and n_br > depth:
        # 2^(n_br - 1) is spelled out only while it is small enough to print.
        count = f" = {2 ** (n_br - 1)}" if n_br <= 1024 else ""
        raise ctx.error(
            join(tp, "n_br"),
            f"would create 2^{n_br - 1}{count} "
            f"branches, more than 2^16; allowed: an integer from 1 to {depth}",
            n_br,
        )
    n_br = read_field(ctx, tt, tp, field_of(TREE, "n_br").but(maximum=depth))
    values = read_fields(ctx, tt, tp, TREE, [f.key for f in TREE if f.key != "n_br"])
    if values["twist_deg"] is None:
        del values["twist_deg"]  # a 2-D tree (TOML has no null)
    check_tree(ctx, tp, n_br, values)
    params = FractalTreeParams(n_br=n_br, **values)
    spec: VesselSpec = {"name": name, "tree": {"n_br": params.n_br, **values}}
    return fractal_tree(params, name=name), spec


def _xy(ctx: Context, value: Any, field: str) -> list[float]:
    if not isinstance(value, list) or len(value) != 2:
        raise ctx.error(field, "must be an array of two numbers [x, y] (cm)", value)
    for i, v in enumerate(value):
        if number_fault(v, numpy_scalars=False) is not None:
            raise ctx.error(f"{field}[{i}]", "must be a finite number (cm)", v)
    return [float(v) for v in value]


def _pieces(
    ctx: Context, t: Mapping[str, Any], p: str, name: str, tracking: TrackingSettings
) -> tuple[Vessel, VesselSpec]:
    field = join(p, "pieces")
    raw = t["pieces"]
    if not isinstance(raw, list) or not raw:
        raise ctx.error(
            field, 'must be a non-empty array of pieces such as "line 8" or "arc 10 +40"', raw
        )
    start = _xy(ctx, t["start_cm"], join(p, "start_cm")) if "start_cm" in t else [0.0, 0.0]
    heading = read_field(ctx, t, p, field_of(VESSEL, "heading_deg"))
    try:
        pieces = parse_pieces(raw)
    except PieceError as exc:
        index = exc.index if exc.index is not None else 0
        raise ctx.error(f"{field}[{index}]", exc.reason, raw[index]) from None
    check_pieces(ctx, field, pieces, raw, start)
    points = pieces_to_polyline(pieces, start=start, heading_deg=heading)
    spec = {
        "name": name,
        "pieces": [str(pc) for pc in pieces],
        "start_cm": start,
        "heading_deg": heading,
    }
    return Vessel.from_centerline(name, points), spec


def _warn_planar(
    ctx: Context, loaded: LoadedCenterline, tracking: TrackingSettings, field: str
) -> None:
    """A projected centerline farther from its plane than its narrowest lumen (or,
    without radii, than the body threshold) is only approximated by the projection."""
    if not loaded.projected:
        return
    if loaded.radius_cm is not None:
        limit = float(loaded.radius_cm.min())
        what = f"its narrowest lumen radius {limit:.4g} cm"
    else:
        limit = tracking.body_threshold_cm
        what = f"tracking.body_threshold_cm = {limit:g}"
    if loaded.out_of_plane_cm > limit:
        where = f" ({loaded.source})" if loaded.source is not None else ""
        warnings.warn(
            f"{ctx.display}: {field}{where}: the 3-D centerline lies up to "
            f"{loaded.out_of_plane_cm:.4g} cm from its best-fit plane, more than "
            f"{what}: the planar projection is only an approximation of this vessel "
            '(projection = "none" tracks it in 3-D)',
            PlanarApproximationWarning,
            stacklevel=caller_stacklevel(),
        )


def _projection(ctx: Context, t: Mapping[str, Any], p: str) -> str:
    """``vessel.projection``: "none" (default: 3-D points are tracked in 3-D)."""
    value = read_field(ctx, t, p, field_of(VESSEL, "projection"))
    return "none" if value is None else str(value)


def _points_spec(name: str, loaded: LoadedCenterline) -> VesselSpec:
    spec: VesselSpec = {"name": name, "points_cm": loaded.points.tolist()}
    if loaded.radius_cm is not None:
        spec["radius_cm"] = loaded.radius_cm.tolist()
    return spec


def _load_checked(
    ctx: Context, field: str, file_text: str, path: Path, units: str, projection: str
) -> LoadedCenterline:
    """A centerline file read, its size and coordinates checked before anything is
    computed from them, then cleaned (not resampled)."""
    columns = read_centerline_columns(path)
    names = ["x", "y", "z"] if "z" in columns else ["x", "y"]
    raw = np.column_stack([columns[n] for n in names])
    scale = LENGTH_UNITS_TO_CM.get(units, 1.0)
    with np.errstate(over="ignore"):
        check_centerline_rows(ctx, field, raw * scale, file_text, inline=False)
    return centerline_from_points(
        raw, radius=columns.get("radius"), units=units, source=path, projection=projection
    )


def _centerline_file(
    ctx: Context, t: Mapping[str, Any], p: str, name: str, tracking: TrackingSettings
) -> tuple[Vessel, VesselSpec]:
    cp, ct = form_table(ctx, t, p, "centerline", CENTERLINE)
    projection = _projection(ctx, t, p)
    values = read_fields(ctx, ct, cp, CENTERLINE, ("file", "units", "resample_spacing_cm"))
    file_text, units, resample = values["file"], values["units"], values["resample_spacing_cm"]
    path = Path(file_text).expanduser()
    if not path.is_absolute():
        path = (ctx.base_dir / path).resolve()  # relative to the scenario file, not cwd
    try:
        loaded = _load_checked(ctx, join(cp, "file"), file_text, path, units, projection)
        if resample is not None:
            field = join(cp, "resample_spacing_cm")
            check_resampling(ctx, field, loaded.length_cm, resample)
            again = centerline_from_points(
                loaded.points, radius=loaded.radius_cm, resample_spacing_cm=resample, source=path
            )
            loaded = dataclasses.replace(
                loaded, points=again.points, radius_cm=again.radius_cm, resampled=True
            )
    except CenterlineFileError as exc:
        raise ctx.error(join(cp, "file"), str(exc), file_text) from None
    _warn_planar(ctx, loaded, tracking, join(cp, "file"))
    spec = _points_spec(name, loaded)
    source = {
        "file": str(path.resolve()),
        "units": units,
        "resample_spacing_cm": resample,
        "is_3d": loaded.is_3d,
        "projection": projection if loaded.is_3d else None,
        "out_of_plane_cm": loaded.out_of_plane_cm,
        "duplicates_removed": loaded.duplicates_removed,
    }
    spec["source_file"] = {k: v for k, v in source.items() if v is not None}
    return Vessel.from_centerline(name, loaded), spec


def _inline_points(
    ctx: Context, t: Mapping[str, Any], p: str, name: str, tracking: TrackingSettings
) -> tuple[Vessel, VesselSpec]:
    field = join(p, "points_cm")
    raw = t["points_cm"]
    if not isinstance(raw, list) or len(raw) < 2:
        raise ctx.error(
            field, "must be an array of at least two points [x, y] or [x, y, z] (cm)", raw
        )
    if len(raw) > MAX_VERTICES:
        raise ctx.error(
            field, f"has {len(raw)} points, more than the limit of {MAX_VERTICES} vertices"
        )
    width = None
    for i, row in enumerate(raw):
        if not is_finite_row(row) or (width is not None and len(row) != width):
            need = f"{width} finite numbers" if width else "[x, y] or [x, y, z] (cm)"
            raise ctx.error(f"{field}[{i}]", f"must be {need}", row)
        width = len(row)
    radius = None
    if "radius_cm" in t:
        rf = join(p, "radius_cm")
        radius = t["radius_cm"]
        if not isinstance(radius, list) or len(radius) != len(raw):
            raise ctx.error(
                rf, f"must be an array of {len(raw)} positive numbers (cm), one per point", radius
            )
        for i, r in enumerate(radius):
            if number_fault(r, "positive", numpy_scalars=False) is not None:
                raise ctx.error(f"{rf}[{i}]", "must be a positive number (cm)", r)
    source_file = None
    if "source_file" in t:
        if not isinstance(t["source_file"], Mapping):
            raise ctx.error(join(p, "source_file"), "must be a table", t["source_file"])
        source_file = json_ready(ctx, t["source_file"], join(p, "source_file"))
    check_centerline_rows(ctx, field, np.array(raw, dtype=np.float64), raw, inline=True)
    projection = _projection(ctx, t, p)
    try:
        loaded = centerline_from_points(
            np.array(raw, dtype=np.float64), radius=radius, projection=projection
        )
    except CenterlineFileError as exc:
        raise ctx.error(field, exc.reason) from None
    _warn_planar(ctx, loaded, tracking, field)
    spec = _points_spec(name, loaded)
    if source_file is not None:
        spec["source_file"] = source_file
    return Vessel.from_centerline(name, loaded), spec


#: Vessel form (its key in [vessel]) -> parser.
FORM_PARSERS: dict[str, FormParser] = {
    "tree": _tree,
    "pieces": _pieces,
    "centerline": _centerline_file,
    "points_cm": _inline_points,
    "network": network_form,
}
assert tuple(FORM_PARSERS) == VESSEL_FORMS


def _source_field(p: str, form: str) -> str:
    return join(p, {"centerline": "centerline.file", "network": "network.files"}.get(form, form))


def _reference_normal(
    ctx: Context, t: Mapping[str, Any], p: str, vessel: Vessel, spec: VesselSpec
) -> tuple[Vessel, VesselSpec]:
    """``vessel.reference_normal``: three finite numbers, checked against the vessel."""
    raw = read_field(ctx, t, p, field_of(VESSEL, "reference_normal"))
    if raw is None:
        return vessel, spec
    field = join(p, "reference_normal")
    if not isinstance(raw, list) or len(raw) != 3:
        raise ctx.error(field, "must be an array of three numbers [x, y, z]", raw)
    for i, x in enumerate(raw):
        if number_fault(x, "any", numpy_scalars=False) is not None:
            raise ctx.error(f"{field}[{i}]", "must be a finite number", x)
    try:
        vessel = dataclasses.replace(vessel, reference_normal=np.array(raw, dtype=np.float64))
    except ValueError as exc:
        reason = str(exc).removeprefix(f"vessel {vessel.name!r}: reference_normal ")
        raise ctx.error(field, reason, raw) from None
    return vessel, {**spec, "reference_normal": [float(x) for x in raw]}


def parse_vessel(
    ctx: Context, data: Mapping[str, Any], name: str, tracking: TrackingSettings
) -> tuple[Vessel, VesselSpec]:
    """The vessel of a scenario and its JSON-ready record.

    Parameters
    ----------
    ctx : Context
        Where the scenario comes from.
    data : Mapping
        The whole scenario table.
    name : str
        Default vessel name (the scenario name).
    tracking : TrackingSettings
        For the planar warning and the spacing check.
    """
    p = "vessel"
    t = read_table(ctx, data, "", TOP, "vessel")
    assert t is not None
    check_keys(ctx, t, p, VESSEL)
    forms = [k for k in VESSEL_FORMS if k in t]
    if len(forms) != 1:
        got = "none" if not forms else ", ".join(f"vessel.{k}" for k in forms)
        raise ctx.error(
            p, f"needs exactly one of {', '.join('vessel.' + k for k in VESSEL_FORMS)}; got {got}"
        )
    form = forms[0]
    for key, owner in _FORM_OF_KEY.items():
        if key in t and form != owner:
            raise ctx.error(join(p, key), f"only allowed with vessel.{owner}", t[key])
    for key, owners in _FORMS_OF_KEY.items():
        if key in t and form not in owners:
            allowed = ", ".join(f"vessel.{o}" for o in owners)
            raise ctx.error(join(p, key), f"only allowed with {allowed}", t[key])
    vessel_name = read_field(ctx, t, p, field_of(VESSEL, "name").but(default=name))
    vessel, spec = FORM_PARSERS[form](ctx, t, p, vessel_name, tracking)
    if form == "centerline":
        check_vessel(ctx, vessel, join(p, "centerline.file"), t["centerline"]["file"])
    else:
        check_vessel(ctx, vessel, join(p, form))
    if form in ("centerline", "points_cm"):  # network readers warn per line themselves
        warn_implausible_sizes(ctx, vessel, _source_field(p, form))
    vessel, spec = _reference_normal(ctx, t, p, vessel, spec)
    vessel, target = apply_target_table(ctx, t, p, vessel, form)
    if target is not None:
        spec["target"] = target

    # A nominal spacing longer than a branch would leave a single, oversized step.
    if tracking.spacing_cm is not None:
        shortest, which = shortest_branch(vessel)
        if shortest < tracking.spacing_cm:
            raise ctx.error(
                "tracking.spacing_cm",
                f"is longer than the vessel: {which} is "
                f"only {shortest:.6g} cm long; the spacing must be at "
                f"most the shortest branch length",
                tracking.spacing_cm,
            )
    return vessel, spec
