"""3D Slicer markups files (``.mrk.json``): curves as centerline lines.

Follows the Slicer markups schema (v1.0.x): ``markups[]`` entries of ``type``
``"Curve"``, each with ``controlPoints[].position`` in ``coordinateSystem`` (``LPS``,
the schema's default, or ``RAS``) and ``coordinateUnits`` (default ``"mm"``), and
optionally a ``measurements[]`` entry named ``Radius`` whose
``controlPointValues`` hold one lumen radius per control point.

catsim keeps Slicer coordinates in **LPS** (the DICOM/ITK convention and what
Slicer writes by default): a RAS curve is converted by negating x and y (a
rotation by 180° about the z axis, so no geometry changes shape). The file is JSON,
read with the standard json module.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from catsim._checks import did_you_mean

from .lines import CenterlineLines, NetworkFileError, make_lines, read_text, unit_scale

__all__ = ["SLICER_SUFFIXES", "read_slicer_lines"]

#: File suffixes read by this module.
SLICER_SUFFIXES = (".mrk.json",)

_SYSTEMS = ("LPS", "RAS")
_RADIUS_MEASUREMENT = "Radius"
_JSON_TYPES = {list: "array", dict: "object", str: "string"}


def _field(
    data: dict[str, Any], key: str, kind: type | tuple[type, ...], where: str, path: Path
) -> Any:
    if key not in data:
        raise NetworkFileError("is missing", file=path, field=f"{where}.{key}" if where else key)
    value = data[key]
    if not isinstance(value, kind):
        kinds = (kind,) if isinstance(kind, type) else kind
        names = " or ".join(_JSON_TYPES.get(k, k.__name__) for k in kinds)
        raise NetworkFileError(
            f"must be a JSON {names}",
            file=path,
            field=f"{where}.{key}" if where else key,
            value=value if not isinstance(value, (dict, list)) else type(value).__name__,
        )
    return value


def _unit_of(value: Any, where: str, path: Path) -> str:
    # The schema allows one unit string or one per coordinate.
    units = value if isinstance(value, list) else [value]
    if not units or any(u != units[0] for u in units) or not isinstance(units[0], str):
        raise NetworkFileError(
            "must be one length unit for all coordinates", file=path, field=where, value=value
        )
    return units[0]


def _position(point: Any, where: str, path: Path) -> list[float]:
    if not isinstance(point, dict):
        raise NetworkFileError("must be a JSON object", file=path, field=where)
    status = point.get("positionStatus", "defined")
    if status != "defined":
        raise NetworkFileError(
            "the control point has no defined position (every point of a centerline must "
            "be placed)",
            file=path,
            field=f"{where}.positionStatus",
            value=status,
        )
    position = _field(point, "position", list, where, path)
    if len(position) != 3 or not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in position
    ):
        raise NetworkFileError(
            "must be 3 numbers", file=path, field=f"{where}.position", value=position
        )
    if not all(math.isfinite(v) for v in position):
        raise NetworkFileError(
            "must be finite", file=path, field=f"{where}.position", value=position
        )
    return [float(v) for v in position]


def _radius(markup: dict[str, Any], n: int, where: str, path: Path, units: str) -> Any:
    measurements = markup.get("measurements", [])
    if not isinstance(measurements, list):
        raise NetworkFileError("must be a JSON array", file=path, field=f"{where}.measurements")
    names = [m.get("name") for m in measurements if isinstance(m, dict)]
    for k, m in enumerate(measurements):
        if not isinstance(m, dict) or m.get("name") != _RADIUS_MEASUREMENT:
            continue
        mwhere = f"{where}.measurements[{k}]"
        values = _field(m, "controlPointValues", list, mwhere, path)
        if len(values) != n:
            raise NetworkFileError(
                f"has {len(values)} values for {n} control points",
                file=path,
                field=f"{mwhere}.controlPointValues",
            )
        for i, v in enumerate(values):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise NetworkFileError(
                    "must be a number",
                    file=path,
                    field=f"{mwhere}.controlPointValues[{i}]",
                    value=v,
                )
        unit = m.get("units", units)
        if unit != units:
            raise NetworkFileError(
                f"the radius is in {unit!r} but the coordinates are read in {units!r}",
                file=path,
                field=f"{mwhere}.units",
                value=unit,
            )
        return np.array(values, dtype=np.float64)
    hint = did_you_mean(_RADIUS_MEASUREMENT, [n for n in names if isinstance(n, str)], cutoff=0.7)
    if hint is not None and hint != _RADIUS_MEASUREMENT:
        raise NetworkFileError(
            f"no measurement named {_RADIUS_MEASUREMENT!r}; did you mean {hint!r}? "
            "(catsim reads the lumen radius from the 'Radius' measurement)",
            file=path,
            field=f"{where}.measurements",
        )
    return None


def read_slicer_lines(path: str | Path, *, units: str | None = None) -> CenterlineLines:
    """Read the curves of a Slicer ``.mrk.json`` markups file, in cm and LPS.

    Parameters
    ----------
    path : str or Path
        The file.
    units : {"mm", "cm", "m"}
        The file's length unit (required); it must agree with the file's
        ``coordinateUnits`` (Slicer writes ``"mm"``).

    Returns
    -------
    CenterlineLines
        One line per curve, named by the markup's ``name`` or, for a file of one
        unnamed curve, by the file name less ``.mrk.json``; the radius from the
        ``Radius`` measurement when there is one.

    Raises
    ------
    NetworkFileError
        Not JSON (with the line), not a markups file, a markup that is not a curve,
        an unknown coordinate system, a unit that disagrees with ``coordinateUnits``,
        an undefined or non-numeric control point, a radius list of the wrong length,
        NaN or non-positive radii.
    """
    path = Path(path)
    scale = unit_scale(units, path)
    assert units is not None
    text = read_text(path)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise NetworkFileError(f"not valid JSON: {exc.msg}", file=path, line=exc.lineno) from None
    if not isinstance(doc, dict):
        raise NetworkFileError("a markups file is a JSON object with a 'markups' array", file=path)
    markups = _field(doc, "markups", list, "", path)
    stem = path.name[: -len(".mrk.json")] if path.name.endswith(".mrk.json") else path.stem
    lines, radii, names, fields = [], [], [], []
    system = None
    for m, markup in enumerate(markups):
        where = f"markups[{m}]"
        if not isinstance(markup, dict):
            raise NetworkFileError("must be a JSON object", file=path, field=where)
        kind = _field(markup, "type", str, where, path)
        if kind != "Curve":
            raise NetworkFileError(
                "catsim reads open curves ('Curve') as centerlines",
                file=path,
                field=f"{where}.type",
                value=kind,
            )
        markup_system = markup.get("coordinateSystem", "LPS")
        if markup_system not in _SYSTEMS:
            raise NetworkFileError(
                'must be "LPS" or "RAS"',
                file=path,
                field=f"{where}.coordinateSystem",
                value=markup_system,
            )
        file_unit = _unit_of(markup.get("coordinateUnits", "mm"), f"{where}.coordinateUnits", path)
        if file_unit != units:
            raise NetworkFileError(
                f"the file states {file_unit!r} but units = {units!r} was given",
                file=path,
                field=f"{where}.coordinateUnits",
                value=file_unit,
            )
        points = _field(markup, "controlPoints", list, where, path)
        xyz = np.array(
            [_position(p, f"{where}.controlPoints[{i}]", path) for i, p in enumerate(points)],
            dtype=np.float64,
        ).reshape(-1, 3)
        if markup_system == "RAS":
            xyz[:, :2] *= -1.0
        system = "LPS"
        lines.append(xyz)
        radii.append(_radius(markup, len(points), where, path, units))
        name = markup.get("name")
        names.append(
            name
            if isinstance(name, str) and name
            else stem
            if len(markups) == 1
            else f"{stem}[{m}]"
        )
        fields.append(where)
    return make_lines(
        lines,
        radii,
        names,
        fields,
        file=path,
        units=units,
        scale=scale,
        radius_field=_RADIUS_MEASUREMENT,
        coordinate_system=system,
    )
