"""VTK centerline files: XML PolyData (``.vtp``) and legacy (``.vtk``), read by the vtk package.

The lines are the file's line and poly-line cells, in cell order (VMTK writes one
cell per outlet, all from the inlet; ``vmtkbranchextractor`` writes one cell per
branch piece). The lumen radius is a point array, ``MaximumInscribedSphereRadius``
(VMTK) unless another name is given; ``radius_array=None`` reads no radius.
Coordinates are kept as stored (VTK files state no patient coordinate system).

The vtk package is optional (``pip install catsim[vtk]``) and imported only here,
when such a file is read.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from catsim._checks import did_you_mean

from .lines import CenterlineLines, NetworkFileError, make_lines, unit_scale

__all__ = ["VMTK_RADIUS_ARRAY", "VTK_SUFFIXES", "read_vtk_lines"]

#: The point array VMTK writes the lumen radius into.
VMTK_RADIUS_ARRAY = "MaximumInscribedSphereRadius"

#: File suffixes read by this module.
VTK_SUFFIXES = (".vtp", ".vtk")

_VTK_LINE, _VTK_POLY_LINE = 3, 4


def _vtk_modules(path: Path) -> SimpleNamespace:
    """The vtk classes this reader uses, or an error that says how to install them."""
    try:
        from vtkmodules.util.numpy_support import vtk_to_numpy
        from vtkmodules.vtkCommonCore import vtkLogger, vtkOutputWindow, vtkStringOutputWindow
        from vtkmodules.vtkIOLegacy import vtkPolyDataReader
        from vtkmodules.vtkIOXML import vtkXMLPolyDataReader
    except ImportError:
        raise NetworkFileError(
            "reading VTK files needs the vtk package: pip install catsim[vtk] (or pip install vtk)",
            file=path,
        ) from None
    return SimpleNamespace(
        to_numpy=vtk_to_numpy,
        logger=vtkLogger,
        output_window=vtkOutputWindow,
        string_window=vtkStringOutputWindow,
        legacy_reader=vtkPolyDataReader,
        xml_reader=vtkXMLPolyDataReader,
    )


@contextmanager
def _vtk_messages(vtk: SimpleNamespace) -> Iterator[Any]:
    """Collect VTK's error text instead of printing it (restored afterwards)."""
    vtk_logger, output_window, string_window = vtk.logger, vtk.output_window, vtk.string_window
    previous = output_window.GetInstance()
    window = string_window()
    output_window.SetInstance(window)
    old_verbosity = vtk_logger.GetCurrentVerbosityCutoff()
    vtk_logger.SetStderrVerbosity(vtk_logger.VERBOSITY_OFF)
    try:
        yield window
    finally:
        vtk_logger.SetStderrVerbosity(old_verbosity)
        output_window.SetInstance(previous)


def _xml_line(message: str) -> int | None:
    """The line number in an XML parser message (``... at line 26, column 8 ...``)."""
    match = re.search(r"at line (\d+)", message)
    return int(match.group(1)) if match else None


def _first_vtk_error(text: str) -> str:
    """The first message of VTK's error text, without its source-file header."""
    for block in text.split("\n\n"):
        lines = [ln.strip() for ln in block.strip().splitlines() if ln.strip()]
        if len(lines) >= 2 and lines[0].startswith(("ERROR", "Warning", "WARNING")):
            message = lines[1]
            return message.split("): ", 1)[1] if "): " in message else message
    return text.strip().splitlines()[0] if text.strip() else "unreadable"


def read_vtk_lines(
    path: str | Path,
    *,
    units: str | None = None,
    radius_array: str | None = VMTK_RADIUS_ARRAY,
) -> CenterlineLines:
    """Read the lines of a ``.vtp`` or legacy ``.vtk`` PolyData file, in cm.

    Parameters
    ----------
    path : str or Path
        The file.
    units : {"mm", "cm", "m"}
        The file's length unit (required; ``"mm"`` for VMTK and Slicer output).
    radius_array : str or None
        Point array holding the lumen radius (file units); None reads no radius.

    Returns
    -------
    CenterlineLines
        One line per line/poly-line cell, named by cell index (``"0"``, ``"1"``, ...).

    Raises
    ------
    NetworkFileError
        A missing unit, a file VTK cannot read (truncated, not PolyData), no line
        cells, cells that are not lines, a missing or multi-component radius array
        (the available arrays listed), NaN or non-positive radii.
    """
    path = Path(path)
    scale = unit_scale(units, path)
    assert units is not None
    if not path.is_file():
        raise NetworkFileError("no such file", file=path)
    vtk = _vtk_modules(path)
    vtk_to_numpy = vtk.to_numpy
    xml = path.suffix.lower() == ".vtp"
    with _vtk_messages(vtk) as window:
        reader = vtk.xml_reader() if xml else vtk.legacy_reader()
        reader.SetFileName(str(path))
        if not xml:
            reader.ReadAllScalarsOn()
        reader.Update()
        errors = window.GetOutput()
        if not xml and not errors and not reader.IsFilePolyData():
            errors = "ERROR\nnot a legacy VTK PolyData file\n"
    data = reader.GetOutput()
    if errors.strip() or data is None:
        message = _first_vtk_error(errors)
        raise NetworkFileError(
            f"VTK cannot read this {'XML PolyData' if xml else 'legacy VTK'} file: {message}",
            file=path,
            line=_xml_line(message) if xml else None,
            # The part of the file that is wrong: the XML document, or the legacy header.
            field="VTKFile" if xml else "DATASET",
        )
    if data.GetPoints() is None or data.GetNumberOfPoints() == 0:
        raise NetworkFileError("the file holds no points", file=path, field="Points")
    points = vtk_to_numpy(data.GetPoints().GetData()).astype(np.float64)

    cells, names_out, fields = [], [], []
    for cell in range(data.GetNumberOfCells()):
        kind = data.GetCellType(cell)
        if kind not in (_VTK_LINE, _VTK_POLY_LINE):
            raise NetworkFileError(
                f"cell {cell} is of VTK type {kind}, not a line or poly-line: a centerline "
                "file holds lines",
                file=path,
                field=f"cells[{cell}]",
            )
        ids = data.GetCell(cell).GetPointIds()
        index = np.array([ids.GetId(k) for k in range(ids.GetNumberOfIds())], dtype=np.int64)
        cells.append(index)
        names_out.append(str(cell))
        fields.append(f"cells[{cell}]")
    if not cells:
        raise NetworkFileError(
            "the file holds no line cells (a truncated file, or a surface instead of a "
            "centerline?)",
            file=path,
            field="Lines",
        )
    radius = None
    if radius_array is not None:
        pd = data.GetPointData()
        names = [pd.GetArrayName(i) for i in range(pd.GetNumberOfArrays())]
        array = pd.GetArray(radius_array) if radius_array in names else None
        if array is None:
            hint = did_you_mean(radius_array, [n for n in names if n])
            shown = ", ".join(repr(n) for n in names) or "none"
            raise NetworkFileError(
                f"no point array {radius_array!r} for the lumen radius"
                + (f"; did you mean {hint!r}?" if hint else "")
                + f" (point arrays: {shown}); give radius_array = the array's name, "
                "or None to read no radius",
                file=path,
                field=f"PointData.{radius_array}",
            )
        if array.GetNumberOfComponents() != 1:
            raise NetworkFileError(
                f"the radius array has {array.GetNumberOfComponents()} components; it needs 1",
                file=path,
                field=f"PointData.{radius_array}",
            )
        radius = vtk_to_numpy(array).astype(np.float64).reshape(-1)

    lines = [points[index] for index in cells]
    radii = [None if radius is None else radius[index] for index in cells]
    return make_lines(
        lines,
        radii,
        names_out,
        fields,
        file=path,
        units=units,
        scale=scale,
        radius_field=radius_array,
    )
