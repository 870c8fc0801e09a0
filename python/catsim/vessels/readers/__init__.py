"""Readers of centerline networks: VTK (``.vtp``, ``.vtk``), Slicer (``.mrk.json``), CSV/TSV.

Each reader returns a :class:`CenterlineLines` (3-D lines in cm, per-vertex lumen
radius where the file has one); :func:`read_centerline_lines` picks the reader from
the file name and reads one file or several (one Slicer curve per file is common).
The unit is always the caller's: ``units = "mm" | "cm" | "m"``, no default.
:func:`catsim.vessels.network.network_tree` makes a rooted tree of the lines.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .lines import (
    MAX_PLAUSIBLE_PATH_CM,
    MAX_PLAUSIBLE_RADIUS_CM,
    UNITS_TO_CM,
    CenterlineLines,
    ImplausibleSizeWarning,
    NetworkFileError,
    combine_lines,
)
from .slicer_files import SLICER_SUFFIXES, read_slicer_lines
from .vmtk_csv import TEXT_SUFFIXES, read_csv_lines
from .vtk_files import VMTK_RADIUS_ARRAY, VTK_SUFFIXES, read_vtk_lines

__all__ = [
    "MAX_PLAUSIBLE_PATH_CM",
    "MAX_PLAUSIBLE_RADIUS_CM",
    "NETWORK_SUFFIXES",
    "UNITS_TO_CM",
    "VMTK_RADIUS_ARRAY",
    "CenterlineLines",
    "ImplausibleSizeWarning",
    "NetworkFileError",
    "combine_lines",
    "read_centerline_lines",
    "read_csv_lines",
    "read_slicer_lines",
    "read_vtk_lines",
]

#: Every file suffix a network reader takes.
NETWORK_SUFFIXES = VTK_SUFFIXES + SLICER_SUFFIXES + TEXT_SUFFIXES


def read_centerline_lines(
    paths: str | Path | Sequence[str | Path],
    *,
    units: str | None = None,
    radius_array: str | None = VMTK_RADIUS_ARRAY,
) -> CenterlineLines:
    """Read one network file, several, or every network file of a folder.

    Parameters
    ----------
    paths : path, sequence of paths, or folder
        ``.vtp`` / ``.vtk`` (vtk package), ``.mrk.json`` (Slicer), ``.csv`` / ``.tsv``
        / ``.txt`` (VMTK column names). A folder means its network files, sorted.
    units : {"mm", "cm", "m"}
        The files' length unit (required; ``"mm"`` for imaging data).
    radius_array : str or None
        VTK point array of the lumen radius (VTK files only).

    Returns
    -------
    CenterlineLines
        The lines of all files, in order; with several files the names lose the
        words they all start with (see :func:`combine_lines`).

    Raises
    ------
    NetworkFileError
        An unknown suffix (the known ones listed) or any reader's error.
    """
    if isinstance(paths, (str, Path)):
        path = Path(paths)
        if path.is_dir():
            files = sorted(p for p in path.iterdir() if _suffix(p) in NETWORK_SUFFIXES)
            if not files:
                raise NetworkFileError(
                    f"no network files ({', '.join(NETWORK_SUFFIXES)}) in this folder", file=path
                )
        else:
            files = [path]
    else:
        files = [Path(p) for p in paths]
    parts = [_read_one(f, units, radius_array) for f in files]
    return parts[0] if len(parts) == 1 else combine_lines(parts)


def _suffix(path: Path) -> str:
    name = path.name.lower()
    return ".mrk.json" if name.endswith(".mrk.json") else path.suffix.lower()


def _read_one(path: Path, units: str | None, radius_array: str | None) -> CenterlineLines:
    suffix = _suffix(path)
    if suffix in VTK_SUFFIXES:
        return read_vtk_lines(path, units=units, radius_array=radius_array)
    if suffix in SLICER_SUFFIXES:
        return read_slicer_lines(path, units=units)
    if suffix in TEXT_SUFFIXES:
        return read_csv_lines(path, units=units)
    raise NetworkFileError(
        f"unknown network file type {suffix!r}; known: {', '.join(NETWORK_SUFFIXES)}",
        file=path,
    )
