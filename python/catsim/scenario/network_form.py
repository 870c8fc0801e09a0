"""The ``[vessel.network]`` form: centerline network files (VTK, Slicer markups,
VMTK-style CSV) as a rooted tree of branches, in 3-D (``projection = "none"``, the
default) or projected onto one best-fit plane (``"best_fit_plane"``), and its
inline, reloadable spelling (``branches = [...]`` with a ``source`` record) that
``Scenario.to_dict`` writes.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from catsim._checks import number_fault
from catsim.errors import NO_VALUE, CatsimError
from catsim.scenario.checker import (
    Context,
    caller_stacklevel,
    join,
    json_ready,
    read_field,
    read_fields,
)
from catsim.scenario.fields import (
    NETWORK,
    VESSEL,
    field_of,
)
from catsim.scenario.form_tools import VesselSpec, form_table, is_finite_row
from catsim.scenario.spec import TrackingSettings
from catsim.vessels.files import (
    PlanarApproximationWarning,
)
from catsim.vessels.network import network_tree
from catsim.vessels.network_vessel import ProjectedNetwork, network_vessel, project_network
from catsim.vessels.tree import Vessel

__all__ = ["inline_network_form", "network_form"]


#: Keys of [vessel.network] that read files (the inline form has branches and source).
_NETWORK_FILE_KEYS = (
    "files",
    "units",
    "inlet",
    "outlets",
    "radius_array",
    "merge_tolerance_cm",
    "join_tolerance_cm",
    "projection",
)
#: Fields of the network errors that are keys of [vessel.network] (the others are in a file).
_NETWORK_ARGUMENTS = ("inlet", "outlets", "merge_tolerance_cm", "join_tolerance_cm", "units")


def network_form(
    ctx: Context, t: Mapping[str, Any], p: str, name: str, tracking: TrackingSettings
) -> tuple[Vessel, VesselSpec]:
    np_, nt = form_table(ctx, t, p, "network", NETWORK)
    if ("files" in nt) == ("branches" in nt):
        got = "both" if "files" in nt else "neither"
        raise ctx.error(
            np_,
            f"needs exactly one of {np_}.files (network files) and {np_}.branches (inline "
            f"planar branches, as results record them); got {got}",
        )
    if "branches" in nt:
        return inline_network_form(ctx, nt, np_, name)
    if "source" in nt:
        raise ctx.error(join(np_, "source"), f"only allowed with {np_}.branches", nt["source"])
    if "units" not in nt:
        raise ctx.error(
            join(np_, "units"),
            'missing required key: the length unit of the files; give units = "mm" for '
            'imaging data (VMTK, 3D Slicer), or "cm" or "m"; catsim never guesses it',
        )
    values = read_fields(
        ctx,
        nt,
        np_,
        NETWORK,
        ("units", "inlet", "merge_tolerance_cm", "join_tolerance_cm", "projection"),
    )
    outer = read_field(ctx, t, p, field_of(VESSEL, "projection"))
    if outer is not None and values["projection"] not in (None, outer):
        raise ctx.error(
            join(np_, "projection"),
            f"differs from vessel.projection = {outer!r}; give the projection once",
            values["projection"],
        )
    values["projection"] = values["projection"] or outer or "none"
    paths = _network_paths(ctx, nt["files"], join(np_, "files"))
    outlets = _outlets(ctx, nt.get("outlets"), join(np_, "outlets"))
    radius_array = _radius_array(ctx, nt, np_)
    try:
        from catsim.vessels.readers import read_centerline_lines

        lines = read_centerline_lines(
            paths if len(paths) > 1 else paths[0],
            units=values["units"],
            radius_array=radius_array,
        )
        tree = network_tree(
            lines,
            inlet=values["inlet"],
            outlets=outlets,
            join_tolerance_cm=values["join_tolerance_cm"],
            merge_tolerance_cm=values["merge_tolerance_cm"],
        )
        projected = project_network(tree, name, project=values["projection"] != "none")
    except CatsimError as exc:
        raise _network_error(ctx, np_, exc, nt["files"]) from None
    except ValueError as exc:  # a projected branch the vessel rejects
        raise ctx.error(join(np_, "files"), str(exc), nt["files"]) from None
    if values["projection"] != "none":
        _warn_network_planar(ctx, projected, tracking, join(np_, "files"))
    source: dict[str, Any] = {
        "files": [str(f) for f in dict.fromkeys(lines.files)],
        "units": values["units"],
        "inlet": json_ready(ctx, values["inlet"], join(np_, "inlet")),
        "inlet_cm": tree.inlet_cm.tolist(),
        "radius_array": radius_array if radius_array is not None else False,
        "join_tolerance_cm": values["join_tolerance_cm"],
        "projection": values["projection"],
        "out_of_plane_cm": projected.out_of_plane_cm,
        "branch_out_of_plane_cm": dict(projected.branch_out_of_plane_cm),
        "lengths_3d_cm": dict(projected.lengths_3d_cm),
        "plane_origin_cm": projected.plane_origin_cm.tolist(),
        "plane_normal": projected.plane_normal.tolist(),
        "duplicates_removed": projected.duplicates_removed,
        "dropped": list(tree.dropped),
    }
    if outlets is not None:
        source["outlets"] = list(outlets)
    if values["merge_tolerance_cm"] is not None:
        source["merge_tolerance_cm"] = values["merge_tolerance_cm"]
    return projected.vessel, _network_spec(name, projected.vessel, source)


def _network_spec(name: str, vessel: Vessel, source: Mapping[str, Any] | None) -> VesselSpec:
    branches = []
    for b in vessel.branches:
        row: dict[str, Any] = {"id": b.id, "points_cm": b.points.tolist()}
        if b.radius_cm is not None:
            row["radius_cm"] = b.radius_cm.tolist()
        branches.append(row)
    network: dict[str, Any] = {"branches": branches}
    if source is not None:
        network["source"] = dict(source)
    return {"name": name, "network": network}


def _network_paths(ctx: Context, raw: Any, field: str) -> list[Path]:
    items = [raw] if isinstance(raw, str) else raw
    if not isinstance(items, list) or not items:
        raise ctx.error(
            field, "must be a file or folder name, or a non-empty array of file names", raw
        )
    paths = []
    for i, item in enumerate(items):
        where = field if isinstance(raw, str) else f"{field}[{i}]"
        if not isinstance(item, str) or not item.strip():
            raise ctx.error(where, "must be a non-empty string (a path)", item)
        path = Path(item).expanduser()
        if not path.is_absolute():
            path = (ctx.base_dir / path).resolve()  # relative to the scenario file
        if not path.exists():
            raise ctx.error(where, f"no such file or folder: {path}", item)
        if path.is_dir() and not isinstance(raw, str):
            raise ctx.error(where, 'is a folder: give a folder alone (files = "folder")', item)
        paths.append(path)
    return paths


def _outlets(ctx: Context, raw: Any, field: str) -> list[str] | None:
    if raw is None:
        return None
    if not isinstance(raw, list) or not raw:
        raise ctx.error(field, "must be a non-empty array of line names", raw)
    for i, name in enumerate(raw):
        if not isinstance(name, str) or not name:
            raise ctx.error(f"{field}[{i}]", "must be a line name (a non-empty string)", name)
    return list(raw)


def _radius_array(ctx: Context, nt: Mapping[str, Any], np_: str) -> str | None:
    value = read_field(ctx, nt, np_, field_of(NETWORK, "radius_array"))
    if value is False:
        return None
    if not isinstance(value, str) or not value.strip():
        raise ctx.error(
            join(np_, "radius_array"),
            "must be the name of a VTK point array (a non-empty string), or false for no radius",
            value,
        )
    return value


def _network_error(ctx: Context, np_: str, exc: CatsimError, files: Any) -> CatsimError:
    """A reader's or the tree's error as a scenario error at the key it concerns."""
    if exc.field in _NETWORK_ARGUMENTS:
        where = f" ({exc.file})" if exc.file is not None else ""
        value = exc.value if exc.has_value else NO_VALUE
        return ctx.error(join(np_, exc.field), exc.reason + where, value)
    return ctx.error(join(np_, "files"), str(exc), files)


def _warn_network_planar(
    ctx: Context, projected: ProjectedNetwork, tracking: TrackingSettings, field: str
) -> None:
    """Warn about branches farther from the plane than their narrowest lumen."""
    far = []
    for branch, distance in projected.branch_out_of_plane_cm.items():
        radius = projected.branch_min_radius_cm[branch]
        limit, what = (
            (radius, "its smallest lumen radius")
            if radius is not None
            else (tracking.body_threshold_cm, "tracking.body_threshold_cm")
        )
        if distance > limit:
            far.append(f"{branch!r} {distance:.4g} cm > {what} {limit:.4g} cm")
    if far:
        warnings.warn(
            f"{ctx.display}: {field}: the network lies up to "
            f"{projected.out_of_plane_cm:.4g} cm from its best-fit plane; branches farther "
            f"from it than their lumen: {'; '.join(far)}: the planar catheter model is only "
            "an approximation for this network",
            PlanarApproximationWarning,
            stacklevel=caller_stacklevel(),
        )


def inline_network_form(
    ctx: Context, nt: Mapping[str, Any], np_: str, name: str
) -> tuple[Vessel, VesselSpec]:
    for key in _NETWORK_FILE_KEYS:
        if key in nt:
            raise ctx.error(join(np_, key), f"only allowed with {np_}.files", nt[key])
    field = join(np_, "branches")
    raw = nt["branches"]
    if not isinstance(raw, list) or not raw:
        raise ctx.error(
            field, "must be a non-empty array of tables {id, points_cm, radius_cm}", raw
        )
    ids: list[str] = []
    width: int | None = None  # 2 or 3, the same for every point of every branch
    points: list[np.ndarray] = []
    radii: list[np.ndarray | None] = []
    for i, row in enumerate(raw):
        bf = f"{field}[{i}]"
        if not isinstance(row, Mapping):
            raise ctx.error(bf, "must be a table {id, points_cm, radius_cm}", row)
        for key in row:
            if key not in ("id", "points_cm", "radius_cm"):
                raise ctx.error(
                    join(bf, str(key)), "unknown key; allowed: id, points_cm, radius_cm"
                )
        branch_id = row.get("id")
        if not isinstance(branch_id, str) or not branch_id or branch_id in ids:
            why = "a second branch with this id" if branch_id in ids else "a non-empty string"
            raise ctx.error(join(bf, "id"), f"must be the branch id, {why}", branch_id)
        pts = row.get("points_cm")
        pf = join(bf, "points_cm")
        if not isinstance(pts, list) or len(pts) < 2:
            raise ctx.error(
                pf, "must be an array of at least two points [x, y] or [x, y, z] (cm)", pts
            )
        for k, xy in enumerate(pts):
            width = width or (len(xy) if isinstance(xy, list) else None)
            if not is_finite_row(xy) or len(xy) != width:
                want = "[x, y]: two" if width == 2 else "[x, y, z]: three"
                if width not in (2, 3):
                    want = "[x, y] or [x, y, z]: two or three"
                raise ctx.error(f"{pf}[{k}]", f"must be {want} finite numbers (cm)", xy)
        rad = row.get("radius_cm")
        if rad is not None:
            rf = join(bf, "radius_cm")
            if not isinstance(rad, list) or len(rad) != len(pts):
                raise ctx.error(
                    rf, f"must be an array of {len(pts)} positive numbers (cm), one per point", rad
                )
            for k, r in enumerate(rad):
                if number_fault(r, "positive", numpy_scalars=False) is not None:
                    raise ctx.error(f"{rf}[{k}]", "must be a positive number (cm)", r)
        ids.append(branch_id)
        points.append(np.array(pts, dtype=np.float64))
        radii.append(None if rad is None else np.array(rad, dtype=np.float64))
    source = None
    if nt.get("source") is not None:
        if not isinstance(nt["source"], Mapping):
            raise ctx.error(join(np_, "source"), "must be a table", nt["source"])
        source = json_ready(ctx, nt["source"], join(np_, "source"))
    try:
        vessel, _ = network_vessel(name, ids, points, radii)
    except ValueError as exc:
        raise ctx.error(field, str(exc)) from None
    return vessel, _network_spec(name, vessel, source)
