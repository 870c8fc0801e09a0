"""Centerline files: CSV and ``.npy`` readers, planar projection, clean-up, resampling.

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

Processing, in order: unit conversion; a 3-D centerline is projected onto its
best-fit plane (SVD) and the largest out-of-plane distance is recorded (with a
:class:`PlanarApproximationWarning` when it exceeds ``warn_above_cm``);
consecutive duplicate points are removed; optionally the polyline is resampled to
uniform arc length.

Pure Python + numpy: this module does not need the compiled core.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "CSV_SUFFIXES",
    "LENGTH_UNITS_TO_CM",
    "CenterlineData",
    "CenterlineFileError",
    "PlanarApproximationWarning",
    "centerline_from_points",
    "load_centerline",
    "project_to_best_fit_plane",
    "read_centerline_columns",
    "remove_consecutive_duplicates",
    "resample_uniform",
]

#: cm per file unit.
LENGTH_UNITS_TO_CM: dict[str, float] = {"mm": 0.1, "cm": 1.0, "m": 100.0}

#: File suffixes read as delimited text.
CSV_SUFFIXES = (".csv", ".txt", ".tsv")

_COLUMN_ALIASES = {"x": "x", "y": "y", "z": "z", "radius": "radius", "r": "radius"}
_POSITIONAL_COLUMNS = {2: ("x", "y"), 3: ("x", "y", "z"), 4: ("x", "y", "z", "radius")}


class PlanarApproximationWarning(UserWarning):
    """A 3-D centerline lies farther from its best-fit plane than the body threshold.

    catsim's catheter model is planar; such a vessel is only approximated by its
    projection onto the plane.
    """


class CenterlineFileError(ValueError):
    """A centerline file or array that cannot be used.

    Attributes
    ----------
    file : Path or None
        The centerline file, when there is one.
    line : int or None
        1-based line number in a text file, when the problem is on one line.
    reason : str
        What is wrong, without the file prefix.
    """

    def __init__(
        self, reason: str, *, file: Path | str | None = None, line: int | None = None
    ) -> None:
        self.file = None if file is None else Path(file)
        self.line = line
        self.reason = reason
        prefix = ""
        if file is not None:
            prefix = f"{file}:{line}: " if line is not None else f"{file}: "
        super().__init__(prefix + reason)

    def __reduce__(self) -> tuple[object, ...]:
        # Keep the attributes across pickling (e.g. from a worker process).
        return (_rebuild_file_error, (self.reason, self.file, self.line))


def _rebuild_file_error(reason: str, file: Path | None, line: int | None) -> CenterlineFileError:
    return CenterlineFileError(reason, file=file, line=line)


@dataclass(frozen=True, eq=False)
class CenterlineData:
    """A planar centerline read from a file or an array, in cm.

    Attributes
    ----------
    points_cm : ndarray of shape (N, 2)
        Vertices in cm (read-only), no two consecutive ones equal.
    radius_cm : ndarray of shape (N,) or None
        Vessel radius per vertex in cm, when the input had a radius column.
    source : Path or None
        The file read, if any.
    units : str
        Units of the input (``"mm"``, ``"cm"`` or ``"m"``).
    is_3d : bool
        Whether the input had a z column (and was projected).
    out_of_plane_cm : float
        Largest distance of an input point from the best-fit plane (0 for 2-D input).
    plane_origin_cm, plane_normal : ndarray of shape (3,) or None
        The best-fit plane (centroid and unit normal) of 3-D input.
    duplicates_removed : int
        Number of consecutive duplicate points dropped.
    resampled : bool
        Whether the polyline was resampled to uniform arc length.
    """

    points_cm: NDArray[np.float64]
    radius_cm: NDArray[np.float64] | None
    source: Path | None
    units: str
    is_3d: bool
    out_of_plane_cm: float
    plane_origin_cm: NDArray[np.float64] | None
    plane_normal: NDArray[np.float64] | None
    duplicates_removed: int
    resampled: bool

    @property
    def length_cm(self) -> float:
        """Polyline length in cm."""
        return float(np.sum(np.linalg.norm(np.diff(self.points_cm, axis=0), axis=1)))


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


# -------------------------------------------------------------------------- processing


def project_to_best_fit_plane(
    points: ArrayLike,
) -> tuple[NDArray[np.float64], float, NDArray[np.float64], NDArray[np.float64]]:
    """Project 3-D points onto their least-squares plane.

    The plane passes through the centroid; its normal is the right singular vector
    of the centred points with the smallest singular value, oriented with a
    non-negative z component. In-plane coordinates come from the smallest rotation
    that takes that normal to +z, so a curve already in a plane z = const keeps its
    x and y unchanged.

    Parameters
    ----------
    points : array_like of shape (N, 3)

    Returns
    -------
    points_2d : ndarray of shape (N, 2)
        In-plane coordinates (same units as the input).
    out_of_plane : float
        Largest distance of an input point from the plane.
    origin : ndarray of shape (3,)
        The centroid.
    normal : ndarray of shape (3,)
        Unit normal of the plane.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {pts.shape}")
    origin = pts.mean(axis=0)
    centred = pts - origin
    # Zero rows change nothing but give a full 3x3 V when there are fewer than 3 points.
    padded = centred if pts.shape[0] >= 3 else np.vstack((centred, np.zeros((3, 3))))
    _, _, vt = np.linalg.svd(padded, full_matrices=False)
    normal = vt[2] / np.linalg.norm(vt[2])
    if normal[2] < 0.0 or (normal[2] == 0.0 and normal[np.flatnonzero(normal)[0]] < 0.0):
        normal = -normal
    out_of_plane = float(np.max(np.abs(centred @ normal)))
    # Rodrigues: rotation taking `normal` to e_z; well conditioned since normal_z >= 0.
    v = np.array([normal[1], -normal[0], 0.0])  # normal x e_z
    k = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    rotation = np.eye(3) + k + (k @ k) / (1.0 + normal[2])
    points_2d = (pts @ rotation.T)[:, :2]
    return np.ascontiguousarray(points_2d), out_of_plane, origin, normal


def remove_consecutive_duplicates(
    points: ArrayLike, radius: ArrayLike | None = None, *, rel_tol: float = 1e-12
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None, int]:
    """Drop points equal (within ``rel_tol`` of the extent) to the point before them.

    Returns
    -------
    points, radius, n_removed
        The kept points (first of each run of duplicates), their radii, and how many
        points were dropped.
    """
    pts = np.asarray(points, dtype=np.float64)
    extent = float(np.max(np.ptp(pts, axis=0))) if pts.shape[0] else 0.0
    tol = rel_tol * max(extent, 1.0)
    keep = np.ones(pts.shape[0], dtype=bool)
    last = 0
    for i in range(1, pts.shape[0]):
        # Compare with the last kept point, so a slow creep of tiny steps is not lost.
        if np.linalg.norm(pts[i] - pts[last]) <= tol:
            keep[i] = False
        else:
            last = i
    rad = None if radius is None else np.asarray(radius, dtype=np.float64)[keep]
    return pts[keep], rad, int(np.count_nonzero(~keep))


def resample_uniform(
    points: ArrayLike, spacing: float, radius: ArrayLike | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """Resample a polyline to uniform arc length (linear interpolation).

    The new vertices sit at k·L/m, k = 0..m, with m = ceil(L / spacing), so the
    actual spacing is the largest uniform one not above ``spacing``; both ends are
    kept. Radii are interpolated the same way.
    """
    pts = np.asarray(points, dtype=np.float64)
    if not (math.isfinite(spacing) and spacing > 0.0):
        raise ValueError(f"spacing must be a positive number, got {spacing!r}")
    s = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))))
    length = float(s[-1])
    if length <= 0.0:
        raise ValueError("cannot resample a polyline of zero length")
    m = max(1, math.ceil(length / spacing - 1e-9))
    s_new = length * np.arange(m + 1) / m
    new = np.column_stack([np.interp(s_new, s, pts[:, d]) for d in range(pts.shape[1])])
    new[0], new[-1] = pts[0], pts[-1]  # exact ends
    rad = None if radius is None else np.interp(s_new, s, np.asarray(radius, dtype=np.float64))
    return new, rad


def centerline_from_points(
    points: ArrayLike,
    *,
    radius: ArrayLike | None = None,
    units: str = "cm",
    resample_spacing_cm: float | None = None,
    warn_above_cm: float | None = None,
    source: str | Path | None = None,
) -> CenterlineData:
    """Turn raw 2-D or 3-D centerline points into a clean planar centerline in cm.

    Parameters
    ----------
    points : array_like of shape (N, 2) or (N, 3)
        Coordinates in ``units``.
    radius : array_like of shape (N,), optional
        Vessel radius per point, in ``units``.
    units : {"mm", "cm", "m"}, optional
        Units of ``points`` and ``radius`` (default cm).
    resample_spacing_cm : float, optional
        If given, resample to uniform arc length with at most this spacing (cm).
    warn_above_cm : float, optional
        Emit a :class:`PlanarApproximationWarning` when 3-D input lies farther than
        this from its best-fit plane (the scenario passes its body threshold).
    source : str or Path, optional
        File the points came from, for messages.

    Returns
    -------
    CenterlineData

    Raises
    ------
    CenterlineFileError
        On a bad shape, NaN/inf, a non-positive radius, unknown units or fewer than
        two distinct points.
    """
    src = None if source is None else Path(source)
    if units not in LENGTH_UNITS_TO_CM:
        raise CenterlineFileError(
            f"units must be one of {', '.join(LENGTH_UNITS_TO_CM)}, got {units!r}", file=src
        )
    pts = np.array(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise CenterlineFileError(
            f"points must have shape (N, 2) or (N, 3), got {pts.shape}", file=src
        )
    if not np.all(np.isfinite(pts)):
        raise CenterlineFileError("points contain NaN or inf", file=src)
    rad = None
    if radius is not None:
        rad = np.array(radius, dtype=np.float64)
        if rad.shape != (pts.shape[0],):
            raise CenterlineFileError(
                f"radius must have one value per point ({pts.shape[0]}), got shape {rad.shape}",
                file=src,
            )
        if not np.all(np.isfinite(rad) & (rad > 0.0)):
            bad = int(np.flatnonzero(~(np.isfinite(rad) & (rad > 0.0)))[0])
            raise CenterlineFileError(
                f"radius must be positive and finite; point {bad} has radius {rad[bad]!r}", file=src
            )
    scale = LENGTH_UNITS_TO_CM[units]
    pts = pts * scale
    if rad is not None:
        rad = rad * scale

    is_3d = pts.shape[1] == 3
    out_of_plane, origin, normal = 0.0, None, None
    if is_3d:
        pts, out_of_plane, origin, normal = project_to_best_fit_plane(pts)

    pts, rad, n_removed = remove_consecutive_duplicates(pts, rad)
    if pts.shape[0] < 2:
        raise CenterlineFileError(
            f"a centerline needs at least two distinct points, got "
            f"{pts.shape[0]} (after removing {n_removed} duplicates)",
            file=src,
        )
    resampled = False
    if resample_spacing_cm is not None:
        if isinstance(resample_spacing_cm, bool) or not (
            math.isfinite(resample_spacing_cm) and resample_spacing_cm > 0.0
        ):
            raise CenterlineFileError(
                f"resample_spacing_cm must be a positive number (cm), got {resample_spacing_cm!r}",
                file=src,
            )
        pts, rad = resample_uniform(pts, resample_spacing_cm, rad)
        resampled = True

    if warn_above_cm is not None and out_of_plane > warn_above_cm:
        where = f"{src}: " if src is not None else ""
        warnings.warn(
            f"{where}the 3-D centerline lies up to {out_of_plane:.4g} cm from its best-fit "
            f"plane, more than the body threshold {warn_above_cm:g} cm: the planar catheter "
            f"model is only an approximation for this vessel",
            PlanarApproximationWarning,
            stacklevel=2,
        )

    pts.flags.writeable = False
    if rad is not None:
        rad.flags.writeable = False
    return CenterlineData(
        points_cm=pts,
        radius_cm=rad,
        source=src,
        units=units,
        is_3d=is_3d,
        out_of_plane_cm=out_of_plane,
        plane_origin_cm=origin,
        plane_normal=normal,
        duplicates_removed=n_removed,
        resampled=resampled,
    )


def load_centerline(
    path: str | Path,
    *,
    units: str = "cm",
    resample_spacing_cm: float | None = None,
    warn_above_cm: float | None = None,
) -> CenterlineData:
    """Read a centerline file (CSV or ``.npy``) into a clean planar centerline in cm.

    Parameters
    ----------
    path : str or Path
        The file; see the module docstring for the formats.
    units : {"mm", "cm", "m"}, optional
        Units of the coordinates and radius in the file (default cm).
    resample_spacing_cm : float, optional
        Resample to uniform arc length with at most this spacing (cm).
    warn_above_cm : float, optional
        Warn (:class:`PlanarApproximationWarning`) when a 3-D centerline lies farther
        than this from its best-fit plane.

    Returns
    -------
    CenterlineData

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
    )
