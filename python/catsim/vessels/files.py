"""Centerline files: CSV and ``.npy`` readers.

Formats
-------
CSV (``.csv``, ``.txt``, ``.tsv``)
    Columns x, y, optional z, optional radius; comma, semicolon, tab or
    whitespace separated; ``#`` starts a comment line. A header row is optional:
    with a header the columns are named (``x``, ``y``, ``z``, ``radius`` or ``r``,
    in any order); without one, 2 columns are x, y; 3 are x, y, z; 4 are x, y, z,
    radius (a radius without z needs a header).
NumPy (``.npy``)
    A 2-D numeric array with the same column convention as a header-less CSV, or
    a structured array with fields named as in a CSV header.

All lengths in the file (coordinates and radius) are in the file's ``units``
(``"mm"``, ``"cm"`` or ``"m"``) and are converted to cm on reading.

The points read are cleaned by :func:`catsim.vessels.planar.centerline_from_points`
(optional projection, duplicates, resampling); :func:`load_centerline` returns its
:class:`LoadedCenterline`. A file with z is a 3-D centerline (method.md section 7)
unless ``projection = "best_fit_plane"``.

Pure Python + numpy: this module does not need the compiled core.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from catsim.units import LENGTH_UNITS_TO_CM
from catsim.vessels.planar import (
    CenterlineFileError,
    LoadedCenterline,
    PlanarApproximationWarning,
    centerline_from_points,
    project_to_best_fit_plane,
    remove_consecutive_duplicates,
    resample_uniform,
)

__all__ = [
    "CSV_SUFFIXES",
    "LENGTH_UNITS_TO_CM",
    "CenterlineFileError",
    "LoadedCenterline",
    "PlanarApproximationWarning",
    "centerline_from_points",
    "load_centerline",
    "project_to_best_fit_plane",
    "read_centerline_columns",
    "remove_consecutive_duplicates",
    "resample_uniform",
]

#: File suffixes read as delimited text.
CSV_SUFFIXES = (".csv", ".txt", ".tsv")

_COLUMN_ALIASES = {"x": "x", "y": "y", "z": "z", "radius": "radius", "r": "radius"}
_POSITIONAL_COLUMNS = {2: ("x", "y"), 3: ("x", "y", "z"), 4: ("x", "y", "z", "radius")}


# ----------------------------------------------------------------------------- reading


def _split(line: str, delimiter: str | None) -> list[str]:
    if delimiter is None:
        return line.split()
    return [token.strip() for token in line.split(delimiter)]


def _read_text_columns(path: Path) -> dict[str, NDArray[np.float64]]:
    """Parse a delimited text file into named float columns (file units)."""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise CenterlineFileError(f"not a UTF-8 text file ({exc.reason})", file=path) from None
    rows = [(i + 1, raw.strip()) for i, raw in enumerate(text.splitlines())]
    rows = [(n, line) for n, line in rows if line and not line.startswith("#")]
    if not rows:
        raise CenterlineFileError("no data: the file is empty (or only comments)", file=path)

    first_no, first = rows[0]
    # None = any run of whitespace (tabs and spaces alike).
    delimiter = "," if "," in first else ";" if ";" in first else None
    tokens = _split(first, delimiter)
    try:
        [float(t) for t in tokens]
        has_header = False
    except ValueError:
        has_header = True

    if has_header:
        names = []
        for token in tokens:
            key = token.strip().strip("\"'").strip().lower()
            if key not in _COLUMN_ALIASES:
                raise CenterlineFileError(
                    f"unknown column {token!r} in the header; allowed columns: x, y, z, "
                    f"radius (or r)",
                    file=path,
                    line=first_no,
                )
            names.append(_COLUMN_ALIASES[key])
        if len(set(names)) != len(names):
            raise CenterlineFileError(
                f"duplicate column in the header {tokens!r}", file=path, line=first_no
            )
        for required in ("x", "y"):
            if required not in names:
                raise CenterlineFileError(
                    f"the header has no {required!r} column; columns x and y are required",
                    file=path,
                    line=first_no,
                )
        data_rows = rows[1:]
    else:
        if len(tokens) not in _POSITIONAL_COLUMNS:
            raise CenterlineFileError(
                f"{len(tokens)} columns without a header; expected 2 (x, y), 3 (x, y, z) or "
                f"4 (x, y, z, radius), or a header naming the columns",
                file=path,
                line=first_no,
            )
        names = list(_POSITIONAL_COLUMNS[len(tokens)])
        data_rows = rows

    if not data_rows:
        raise CenterlineFileError("no data rows after the header", file=path)
    values = np.empty((len(data_rows), len(names)), dtype=np.float64)
    for r, (line_no, line) in enumerate(data_rows):
        fields = _split(line, delimiter)
        if len(fields) != len(names):
            raise CenterlineFileError(
                f"expected {len(names)} values ({', '.join(names)}), got {len(fields)}",
                file=path,
                line=line_no,
            )
        for c, field_text in enumerate(fields):
            try:
                values[r, c] = float(field_text)
            except ValueError:
                raise CenterlineFileError(
                    f"column {names[c]!r}: {field_text!r} is not a number", file=path, line=line_no
                ) from None
            if not math.isfinite(values[r, c]):
                raise CenterlineFileError(
                    f"column {names[c]!r}: {field_text!r} is not finite", file=path, line=line_no
                )
    return {name: values[:, c] for c, name in enumerate(names)}


def _read_npy_columns(path: Path) -> dict[str, NDArray[np.float64]]:
    """Read a ``.npy`` array into named float columns (file units)."""
    try:
        arr = np.load(path, allow_pickle=False)
    except ValueError as exc:
        raise CenterlineFileError(f"cannot read as a .npy array ({exc})", file=path) from None
    except OSError as exc:
        raise CenterlineFileError(f"cannot read as a .npy array ({exc})", file=path) from None
    if not isinstance(arr, np.ndarray):
        raise CenterlineFileError("expected a single array (.npy), not an archive", file=path)
    if arr.dtype.names:
        columns: dict[str, NDArray[np.float64]] = {}
        for field_name in arr.dtype.names:
            key = field_name.strip().lower()
            if key not in _COLUMN_ALIASES:
                raise CenterlineFileError(
                    f"unknown field {field_name!r}; allowed fields: x, y, z, radius (or r)",
                    file=path,
                )
            if _COLUMN_ALIASES[key] in columns:
                raise CenterlineFileError(f"duplicate field {field_name!r}", file=path)
            columns[_COLUMN_ALIASES[key]] = _numeric(arr[field_name], path, field_name)
        for required in ("x", "y"):
            if required not in columns:
                raise CenterlineFileError(
                    f"no {required!r} field; fields x and y are required", file=path
                )
        return columns
    if arr.ndim != 2 or arr.shape[1] not in _POSITIONAL_COLUMNS:
        raise CenterlineFileError(
            f"array of shape {arr.shape}; expected (N, 2) x, y; (N, 3) "
            f"x, y, z or (N, 4) x, y, z, radius",
            file=path,
        )
    values = _numeric(arr, path, "array")
    return {name: values[:, c] for c, name in enumerate(_POSITIONAL_COLUMNS[arr.shape[1]])}


def _numeric(arr: NDArray, path: Path, what: str) -> NDArray[np.float64]:
    if arr.dtype.kind not in "iuf":
        raise CenterlineFileError(
            f"{what}: expected real numbers, got dtype {arr.dtype}", file=path
        )
    out = np.asarray(arr, dtype=np.float64)
    if out.size == 0:
        raise CenterlineFileError(f"{what}: no data", file=path)
    if not np.all(np.isfinite(out)):
        raise CenterlineFileError(f"{what}: contains NaN or inf", file=path)
    return out


def read_centerline_columns(path: str | Path) -> dict[str, NDArray[np.float64]]:
    """Read the raw columns of a centerline file, in the file's own units.

    Parameters
    ----------
    path : str or Path
        A ``.csv`` / ``.txt`` / ``.tsv`` or ``.npy`` file.

    Returns
    -------
    dict
        ``"x"``, ``"y"`` and, when present, ``"z"`` and ``"radius"``: float64 arrays
        of equal length.

    Raises
    ------
    CenterlineFileError
        If the file is missing, of an unsupported type or malformed; the message
        names the file (and the line, for text files).
    """
    p = Path(path)
    if not p.is_file():
        raise CenterlineFileError("file not found" if not p.exists() else "not a file", file=p)
    suffix = p.suffix.lower()
    if suffix in CSV_SUFFIXES:
        return _read_text_columns(p)
    if suffix == ".npy":
        return _read_npy_columns(p)
    raise CenterlineFileError(
        f"unsupported file type {p.suffix!r}; use one of {', '.join(CSV_SUFFIXES)} or .npy", file=p
    )


def load_centerline(
    path: str | Path,
    *,
    units: str,
    resample_spacing_cm: float | None = None,
    warn_above_cm: float | None = None,
    projection: str = "none",
) -> LoadedCenterline:
    """Read a centerline file (CSV or ``.npy``) into a clean centerline in cm.

    Parameters
    ----------
    path : str or Path
        The file; see the module docstring for the formats.
    units : {"mm", "cm", "m"}
        Unit of the coordinates and radius in the file: required, catsim never
        guesses it ("mm" for imaging data).
    resample_spacing_cm : float, optional
        Resample to uniform arc length with at most this spacing (cm).
    warn_above_cm : float, optional
        Warn (:class:`PlanarApproximationWarning`) when a projected 3-D centerline
        lies farther than this from its best-fit plane.
    projection : {"none", "best_fit_plane"}, optional
        What is done with a z column: kept (default, a 3-D centerline) or projected.

    Returns
    -------
    LoadedCenterline

    Raises
    ------
    CenterlineFileError
        If the file is missing, unreadable or malformed, or has fewer than two
        distinct points; the message names the file.
    """
    columns = read_centerline_columns(path)
    names = ["x", "y", "z"] if "z" in columns else ["x", "y"]
    points = np.column_stack([columns[n] for n in names])
    return centerline_from_points(
        points,
        radius=columns.get("radius"),
        units=units,
        resample_spacing_cm=resample_spacing_cm,
        warn_above_cm=warn_above_cm,
        source=path,
        projection=projection,
    )
