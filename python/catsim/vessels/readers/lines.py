"""The common result of the centerline-network readers, their errors and unit checks.

Every reader (:mod:`.vtk_files`, :mod:`.slicer_files`, :mod:`.vmtk_csv`) returns a
:class:`CenterlineLines`: the 3-D lines of one file in cm, each with its per-vertex
lumen radius when the file has one, a name, and the field it came from (for error
messages). The unit is always the caller's (``units = "mm" | "cm" | "m"``, no
default: imaging data are in millimetres and catsim never guesses); sizes that are
implausible for a vessel in that unit warn with the numbers.

Pure Python + numpy.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from catsim.errors import NO_VALUE, CatsimError
from catsim.vessels.files import LENGTH_UNITS_TO_CM as UNITS_TO_CM  # cm per file unit
from catsim.vessels.planar import PLAUSIBLE_PATH_CM, PLAUSIBLE_RADIUS_CM, ImplausibleSizeWarning

__all__ = [
    "MAX_PLAUSIBLE_PATH_CM",
    "MAX_PLAUSIBLE_RADIUS_CM",
    "UNITS_TO_CM",
    "CenterlineLines",
    "ImplausibleSizeWarning",
    "NetworkFileError",
    "combine_lines",
    "make_lines",
    "read_text",
    "unit_scale",
]


#: A lumen radius above this (cm) is implausible for a vessel: a unit slip is likely.
MAX_PLAUSIBLE_RADIUS_CM = PLAUSIBLE_RADIUS_CM

#: A line longer than this (cm) is implausible for a vessel path.
MAX_PLAUSIBLE_PATH_CM = PLAUSIBLE_PATH_CM


class NetworkFileError(CatsimError):
    """A centerline-network file (VTK, Slicer markups, CSV) that cannot be used."""


def read_text(path: Path) -> str:
    """The text of a UTF-8 file (a byte-order mark is dropped), or a :class:`NetworkFileError`."""
    try:
        return path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise NetworkFileError("no such file", file=path) from None
    except UnicodeDecodeError as exc:
        raise NetworkFileError(f"not a UTF-8 text file ({exc.reason})", file=path) from None


def unit_scale(units: object, file: Path) -> float:
    """cm per file unit for ``units``, or a :class:`NetworkFileError` that says what to give."""
    if units is None:
        raise NetworkFileError(
            'the file\'s length unit is required: give units = "mm" for imaging data '
            '(VMTK, 3D Slicer), or "cm" or "m"; catsim never guesses it',
            file=file,
            field="units",
        )
    if not isinstance(units, str) or units not in UNITS_TO_CM:
        raise NetworkFileError(
            'must be "mm", "cm" or "m" ("mm" for imaging data)',
            file=file,
            field="units",
            value=units,
        )
    return UNITS_TO_CM[units]


@dataclass(frozen=True, eq=False)
class CenterlineLines:
    """The lines of a centerline network file (or of several files), in cm.

    Attributes
    ----------
    lines : tuple of ndarray of shape (N_i, 3)
        Vertices of each line in cm (read-only float64), in the file's order.
    radii : tuple of (ndarray of shape (N_i,) or None)
        Lumen radius per vertex in cm for each line, None where the file has none.
    names : tuple of str
        One name per line (the file's name for it, else its index).
    files : tuple of Path
        The file each line came from.
    fields : tuple of str
        Where each line is in its file (``"cells[1]"``, ``"markups[0]"``,
        ``"line_id = 3 (rows 4-90)"``), for messages.
    units : str
        The unit the file(s) were read in (converted to cm).
    coordinate_system : str or None
        ``"LPS"`` for Slicer markups (RAS files are converted); None where the
        format does not state one (coordinates are kept as stored).
    """

    lines: tuple[NDArray[np.float64], ...]
    radii: tuple[NDArray[np.float64] | None, ...]
    names: tuple[str, ...]
    files: tuple[Path, ...]
    fields: tuple[str, ...]
    units: str
    coordinate_system: str | None = None

    def __post_init__(self) -> None:
        n = len(self.lines)
        if not (len(self.radii) == len(self.names) == len(self.files) == len(self.fields) == n):
            raise ValueError(
                "CenterlineLines: lines, radii, names, files and fields differ in length"
            )

    @property
    def file(self) -> Path:
        """The file, when all lines come from one (else the first file)."""
        return self.files[0]

    @property
    def has_radius(self) -> bool:
        """True when every line carries a lumen radius."""
        return all(r is not None for r in self.radii)

    def lengths_cm(self) -> NDArray[np.float64]:
        """Polyline length of each line in cm."""
        return np.array([_length(p) for p in self.lines])

    def __len__(self) -> int:
        return len(self.lines)


def _length(points: NDArray[np.float64]) -> float:
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


def _readonly(arr: NDArray[np.float64]) -> NDArray[np.float64]:
    arr = np.array(arr, dtype=np.float64)
    arr.flags.writeable = False
    return arr


def make_lines(
    points: Sequence[NDArray[np.float64]],
    radii: Sequence[NDArray[np.float64] | None],
    names: Sequence[str],
    fields: Sequence[str],
    *,
    file: Path,
    units: str,
    scale: float,
    radius_field: str | None = None,
    coordinate_system: str | None = None,
) -> CenterlineLines:
    """Check lines read in file units, convert them to cm and warn on implausible sizes.

    Parameters
    ----------
    points, radii, names, fields
        Per line: vertices (N_i, 3) and radius (N_i,) or None in file units, its
        name and where it is in the file.
    file : Path
        The file read (named in every error).
    units : str
        The caller's unit; ``scale`` is cm per unit.
    radius_field : str, optional
        Name of the radius array/column/measurement, for messages.
    coordinate_system : str, optional
        Stored on the result.

    Raises
    ------
    NetworkFileError
        A line with fewer than two distinct points, a non-finite coordinate, or a
        radius that is NaN, infinite, zero or negative (the field and the vertex named).
    """
    if not points:
        raise NetworkFileError("the file holds no lines", file=file)
    lines_cm: list[NDArray[np.float64]] = []
    radii_cm: list[NDArray[np.float64] | None] = []
    rfield = radius_field or "radius"
    for pts, rad, name, where in zip(points, radii, names, fields, strict=True):
        pts = np.asarray(pts, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise NetworkFileError(
                f"points must have 3 coordinates, got shape {pts.shape}", file=file, field=where
            )
        if pts.shape[0] < 2 or not np.any(np.linalg.norm(np.diff(pts, axis=0), axis=1) > 0.0):
            raise NetworkFileError(
                f"line {name!r} needs at least two distinct points, got {pts.shape[0]} point(s)",
                file=file,
                field=where,
            )
        bad = np.flatnonzero(~np.all(np.isfinite(pts), axis=1))
        if bad.size:
            raise NetworkFileError(
                f"line {name!r}: coordinates of vertex {int(bad[0])} are not finite",
                file=file,
                field=where,
                value=[float(v) for v in pts[bad[0]]],
            )
        lines_cm.append(_readonly(pts * scale))
        if rad is None:
            radii_cm.append(None)
            continue
        rad = np.asarray(rad, dtype=np.float64)
        if rad.shape != (pts.shape[0],):
            raise NetworkFileError(
                f"line {name!r}: {pts.shape[0]} vertices but {rad.size} radius values",
                file=file,
                field=f"{where}.{rfield}",
            )
        bad = np.flatnonzero(~(np.isfinite(rad) & (rad > 0.0)))
        if bad.size:
            raise NetworkFileError(
                f"line {name!r}: the lumen radius at vertex {int(bad[0])} must be positive "
                "and finite",
                file=file,
                field=f"{where}.{rfield}",
                value=float(rad[bad[0]]),
            )
        radii_cm.append(_readonly(rad * scale))
    result = CenterlineLines(
        tuple(lines_cm),
        tuple(radii_cm),
        tuple(str(n) for n in names),
        (file,) * len(lines_cm),
        tuple(fields),
        units,
        coordinate_system,
    )
    _warn_implausible(result)
    return result


def _warn_implausible(lines: CenterlineLines) -> None:
    """Warn, with the numbers, about radii above 2 cm and lines longer than 2 m."""
    for pts, rad, name, file in zip(
        lines.lines, lines.radii, lines.names, lines.files, strict=True
    ):
        length = _length(pts)
        if length > MAX_PLAUSIBLE_PATH_CM:
            warnings.warn(
                f"{file}: line {name!r} is {length:.4g} cm long read in {lines.units!r} "
                f"(more than {MAX_PLAUSIBLE_PATH_CM:g} cm for one vessel path): is the unit right?",
                ImplausibleSizeWarning,
                stacklevel=4,
            )
        if rad is not None and float(rad.max()) > MAX_PLAUSIBLE_RADIUS_CM:
            warnings.warn(
                f"{file}: line {name!r} has a lumen radius of {float(rad.max()):.4g} cm read in "
                f"{lines.units!r} (more than {MAX_PLAUSIBLE_RADIUS_CM:g} cm): is the unit right?",
                ImplausibleSizeWarning,
                stacklevel=4,
            )


def combine_lines(parts: Sequence[CenterlineLines], *, short_names: bool = True) -> CenterlineLines:
    """One :class:`CenterlineLines` from several files' (e.g. one Slicer curve per file).

    Parameters
    ----------
    parts : sequence of CenterlineLines
        In order; all read in the same unit and coordinate system.
    short_names : bool
        Drop the words every name starts with (``"Centerline curve - LCCA"`` and
        ``"Centerline curve (0)"`` become ``"LCCA"`` and ``"(0)"``), when names stay unique.

    Raises
    ------
    NetworkFileError
        When the parts were read in different units or coordinate systems, or two
        lines have the same name.
    """
    if not parts:
        raise NetworkFileError("no files given", field="files")
    first = parts[0]
    for part in parts[1:]:
        for attr in ("units", "coordinate_system"):
            if getattr(part, attr) != getattr(first, attr):
                raise NetworkFileError(
                    f"{attr} differs from {getattr(first, attr)!r} in {first.file}",
                    file=part.file,
                    field=attr,
                    value=getattr(part, attr) if getattr(part, attr) is not None else NO_VALUE,
                )
    names = [n for p in parts for n in p.names]
    if short_names:
        names = _shorten(names)
    seen: dict[str, Path] = {}
    files = [f for p in parts for f in p.files]
    for name, file in zip(names, files, strict=True):
        if name in seen:
            raise NetworkFileError(
                f"two lines are named {name!r} (the other is in {seen[name]})",
                file=file,
                field="name",
            )
        seen[name] = file
    return CenterlineLines(
        tuple(a for p in parts for a in p.lines),
        tuple(r for p in parts for r in p.radii),
        tuple(names),
        tuple(files),
        tuple(f for p in parts for f in p.fields),
        first.units,
        first.coordinate_system,
    )


def _shorten(names: list[str]) -> list[str]:
    """Strip the leading words all names share, and the separators after them."""
    if len(names) < 2:
        return names
    words = [n.split(" ") for n in names]
    common = 0
    while all(len(w) > common + 1 for w in words) and len({w[common] for w in words}) == 1:
        common += 1
    short = [" ".join(w[common:]).strip(" -_:") for w in words]
    if common == 0 or any(not s for s in short) or len(set(short)) != len(short):
        return names
    return short
