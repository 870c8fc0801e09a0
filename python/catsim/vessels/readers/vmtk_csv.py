"""Delimited text centerlines with VMTK column names (``.csv``, ``.tsv``, ``.txt``).

A header row names the columns, in any case and order: the coordinates ``X``,
``Y``, ``Z`` (or ParaView's ``Points:0``, ``Points:1``, ``Points:2``), optionally
the lumen radius ``MaximumInscribedSphereRadius`` (or ``radius`` / ``r``) and a
``line_id`` (or VMTK's ``CenterlineIds``) column. Other columns are ignored
(VMTK and ParaView write many), unless a name is close to a known one, which is an
error (a misspelt radius column would otherwise be silently dropped).

Several lines in one file: with a ``line_id`` column, consecutive rows of one id
are one line; without it, a new line starts wherever the coordinates jump back
to the first row's point (VMTK writes every line from the inlet). Delimiter:
tab for ``.tsv``, else comma, semicolon or tab as found in the header, else
whitespace. ``#`` starts a comment line. Read with the csv module and numpy.
"""

from __future__ import annotations

import csv
import itertools
from pathlib import Path

import numpy as np

from catsim._checks import did_you_mean

from .lines import CenterlineLines, NetworkFileError, make_lines, read_text, unit_scale

__all__ = ["CSV_COLUMNS", "TEXT_SUFFIXES", "read_csv_lines"]

#: File suffixes read by this module.
TEXT_SUFFIXES = (".csv", ".tsv", ".txt")

#: Accepted header names (lower case) and the column each one means.
CSV_COLUMNS: dict[str, str] = {
    "x": "x",
    "y": "y",
    "z": "z",
    "points:0": "x",
    "points:1": "y",
    "points:2": "z",
    "points_0": "x",
    "points_1": "y",
    "points_2": "z",
    "maximuminscribedsphereradius": "radius",
    "radius": "radius",
    "r": "radius",
    "line_id": "line_id",
    "centerlineids": "line_id",
}

#: How the known names are written in messages.
_SHOWN = {
    "maximuminscribedsphereradius": "MaximumInscribedSphereRadius",
    "centerlineids": "CenterlineIds",
    "points:0": "Points:0",
    "points:1": "Points:1",
    "points:2": "Points:2",
    "points_0": "Points_0",
    "points_1": "Points_1",
    "points_2": "Points_2",
}

#: Unknown header names this close to a known one are taken for misspellings.
_MISSPELLING_CUTOFF = 0.8


def _delimiter(path: Path, header: str) -> str | None:
    if path.suffix.lower() == ".tsv":
        return "\t"
    for candidate in (",", ";", "\t"):
        if candidate in header:
            return candidate
    return None  # whitespace


def _rows(path: Path) -> list[tuple[int, list[str]]]:
    text = read_text(path)
    numbered = [
        (n + 1, raw)
        for n, raw in enumerate(text.splitlines())
        if raw.strip() and not raw.lstrip().startswith("#")
    ]
    if not numbered:
        raise NetworkFileError("no data: the file is empty (or only comments)", file=path)
    delimiter = _delimiter(path, numbered[0][1])
    if delimiter is None:
        return [(n, raw.split()) for n, raw in numbered]
    reader = csv.reader([raw for _, raw in numbered], delimiter=delimiter)
    return [(n, [t.strip() for t in row]) for (n, _), row in zip(numbered, reader, strict=True)]


def _columns(path: Path, line: int, header: list[str]) -> dict[str, int]:
    columns: dict[str, int] = {}
    for k, token in enumerate(header):
        key = token.strip().strip("\"'").lower()
        column = CSV_COLUMNS.get(key)
        if column is None:
            hint = did_you_mean(key, CSV_COLUMNS, cutoff=_MISSPELLING_CUTOFF)
            if hint is not None:
                shown = _SHOWN.get(hint, hint.upper() if len(hint) == 1 else hint)
                raise NetworkFileError(
                    f"unknown column {token!r}; did you mean {shown!r}? (known columns: X, Y, "
                    "Z, MaximumInscribedSphereRadius or radius, line_id)",
                    file=path,
                    line=line,
                    field=token,
                )
            continue
        if column in columns:
            raise NetworkFileError(
                f"two columns give {column!r} ({header[columns[column]]!r} and {token!r})",
                file=path,
                line=line,
                field=token,
            )
        columns[column] = k
    for required in ("x", "y", "z"):
        if required not in columns:
            raise NetworkFileError(
                f"the header has no {required.upper()!r} column (a header row naming X, Y, Z "
                "and optionally MaximumInscribedSphereRadius and line_id is required)",
                file=path,
                line=line,
                field=required.upper(),
            )
    return columns


def read_csv_lines(path: str | Path, *, units: str | None = None) -> CenterlineLines:
    """Read the lines of a delimited text file with VMTK column names, in cm.

    Parameters
    ----------
    path : str or Path
        The file.
    units : {"mm", "cm", "m"}
        The file's length unit (required; ``"mm"`` for imaging data).

    Returns
    -------
    CenterlineLines
        One line per ``line_id`` (named by it) or per restart at the first point
        (named ``"0"``, ``"1"``, ...).

    Raises
    ------
    NetworkFileError
        A missing unit or header, a misspelt or doubled column, a row with the wrong
        number of fields or a value that is not a number (with the line number and
        column), a ``line_id`` whose rows are not together, a line of one point,
        NaN or non-positive radii.
    """
    path = Path(path)
    scale = unit_scale(units, path)
    assert units is not None
    rows = _rows(path)
    header_line, header = rows[0]
    columns = _columns(path, header_line, header)
    numeric = [c for c in ("x", "y", "z", "radius") if c in columns]
    values = np.empty((len(rows) - 1, len(numeric)), dtype=np.float64)
    ids: list[str] = []
    for r, (line, row) in enumerate(rows[1:]):
        if len(row) != len(header):
            raise NetworkFileError(
                f"{len(row)} fields where the header has {len(header)}",
                file=path,
                line=line,
                field=header[min(len(row), len(header) - 1)],
            )
        for c, column in enumerate(numeric):
            token = row[columns[column]]
            try:
                values[r, c] = float(token)
            except ValueError:
                raise NetworkFileError(
                    "not a number", file=path, line=line, field=header[columns[column]], value=token
                ) from None
        if "line_id" in columns:
            ids.append(row[columns["line_id"]])
    lines_numbers = np.array([n for n, _ in rows[1:]], dtype=np.int64)
    if values.shape[0] == 0:
        raise NetworkFileError("the file has a header but no data rows", file=path)
    starts = _line_starts(path, values[:, :3], ids, lines_numbers)
    points, radii, names, fields = [], [], [], []
    bounds = [*starts, values.shape[0]]
    for k, (a, b) in enumerate(itertools.pairwise(bounds)):
        points.append(values[a:b, :3])
        radii.append(values[a:b, 3] if "radius" in columns else None)
        name = ids[a] if ids else str(k)
        names.append(name)
        rows_text = f"rows {lines_numbers[a]}-{lines_numbers[b - 1]}"
        fields.append(f"line_id = {name} ({rows_text})" if ids else f"line {k} ({rows_text})")
    return make_lines(
        points,
        radii,
        names,
        fields,
        file=path,
        units=units,
        scale=scale,
        radius_field=header[columns["radius"]] if "radius" in columns else None,
    )


def _line_starts(
    path: Path, xyz: np.ndarray, ids: list[str], line_numbers: np.ndarray
) -> list[int]:
    """Row index where each line starts: a new ``line_id``, or a return to the first point."""
    if ids:
        starts = [0] + [k for k in range(1, len(ids)) if ids[k] != ids[k - 1]]
        seen: set[str] = set()
        for k in starts:
            if ids[k] in seen:
                raise NetworkFileError(
                    "the rows of this line_id are not together (each line's rows must be "
                    "consecutive)",
                    file=path,
                    line=int(line_numbers[k]),
                    field="line_id",
                    value=ids[k],
                )
            seen.add(ids[k])
        return starts
    finite = np.all(np.isfinite(xyz), axis=1)
    extent = float(np.ptp(xyz[finite], axis=0).max()) if finite.any() else 0.0
    tol = 1e-9 * max(extent, 1.0)
    back = np.linalg.norm(xyz - xyz[0], axis=1) <= tol
    # A restart is a return to the inlet after having left it.
    starts = [0] + [k for k in range(1, xyz.shape[0]) if back[k] and not back[k - 1]]
    return starts
