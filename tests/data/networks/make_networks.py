"""Write the small network files of this folder (run once; the files are committed).

``python tests/data/networks/make_networks.py`` rewrites them. The VTK files are
derived from a tiny synthetic Y network written here (not from ../shared/data),
so the folder stands alone. Each file in ``malformed/`` breaks one thing; the
tests list which field each error must name.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
BAD = HERE / "malformed"


def y_network_mm() -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Two lines from one inlet (mm): a 40 mm trunk, then two 30 mm arms at +-30 deg."""
    trunk = np.column_stack([np.zeros(41), np.zeros(41), np.linspace(0.0, 40.0, 41)])
    lines, radii = [], []
    for sign in (1.0, -1.0):
        s = np.linspace(1.0, 30.0, 30)
        arm = np.column_stack(
            [sign * s * np.sin(np.radians(30)), np.zeros(30), 40.0 + s * np.cos(np.radians(30))]
        )
        lines.append(np.vstack([trunk, arm]))
        radii.append(np.concatenate([np.full(41, 4.0), np.linspace(3.0, 2.0, 30)]))
    return lines, radii


def write_vtp(
    path: Path,
    lines,
    radii,
    *,
    radius_name="MaximumInscribedSphereRadius",
    components=1,
    polygons=False,
    legacy=False,
    with_cells=True,
) -> None:
    from vtkmodules.util.numpy_support import numpy_to_vtk
    from vtkmodules.vtkCommonCore import vtkPoints
    from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData
    from vtkmodules.vtkIOLegacy import vtkPolyDataWriter
    from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter

    pts = np.vstack(lines)
    points = vtkPoints()
    points.SetData(numpy_to_vtk(pts, deep=True))
    cells = vtkCellArray()
    start = 0
    for line in lines:
        cells.InsertNextCell(len(line), list(range(start, start + len(line))))
        start += len(line)
    data = vtkPolyData()
    data.SetPoints(points)
    if polygons:
        data.SetPolys(cells)
    elif with_cells:
        data.SetLines(cells)
    if radii is not None:
        r = np.concatenate(radii)
        if components > 1:
            r = np.column_stack([r] * components)
        array = numpy_to_vtk(r, deep=True)
        array.SetName(radius_name)
        data.GetPointData().AddArray(array)
    writer = vtkPolyDataWriter() if legacy else vtkXMLPolyDataWriter()
    writer.SetFileName(str(path))
    writer.SetInputData(data)
    writer.Write()


def write_csv(path: Path, header: str, rows: list[str]) -> None:
    path.write_text(header + "\n" + "\n".join(rows) + "\n", encoding="utf-8")


def csv_rows(lines, radii, ids=None) -> list[str]:
    rows = []
    for k, (line, rad) in enumerate(zip(lines, radii, strict=True)):
        for p, r in zip(line, rad, strict=True):
            prefix = f"{ids[k]}," if ids else ""
            rows.append(prefix + ",".join(repr(float(v)) for v in (*p, r)))
    return rows


def curve(points_mm, radii_mm, name=None, **overrides) -> dict:
    markup = {
        "type": "Curve",
        "coordinateSystem": "LPS",
        "coordinateUnits": "mm",
        "controlPoints": [
            {"id": str(i + 1), "position": [float(v) for v in p], "positionStatus": "defined"}
            for i, p in enumerate(points_mm)
        ],
        "measurements": [
            {"name": "length", "enabled": False, "units": "mm"},
            {
                "name": "Radius",
                "enabled": True,
                "units": "mm",
                "controlPointValues": [float(r) for r in radii_mm],
            },
        ],
    }
    if name is not None:
        markup["name"] = name
    markup.update(overrides)
    return markup


def write_markups(path: Path, markups: list[dict]) -> None:
    doc = {"@schema": "markups-schema-v1.0.3.json#", "markups": markups}
    path.write_text(json.dumps(doc, indent=1, allow_nan=True), encoding="utf-8")


def main() -> None:
    BAD.mkdir(exist_ok=True)
    lines, radii = y_network_mm()
    write_vtp(HERE / "y_network.vtp", lines, radii)
    write_vtp(HERE / "y_network.vtk", lines, radii, legacy=True)
    write_csv(
        HERE / "y_network_line_id.csv",
        "line_id,X,Y,Z,MaximumInscribedSphereRadius",
        csv_rows(lines, radii, ids=["left", "right"]),
    )

    # ---- VTK
    good = (HERE / "y_network.vtp").read_bytes()
    (BAD / "truncated.vtp").write_bytes(good[: len(good) // 2])
    write_vtp(
        BAD / "wrong_radius_name.vtp", lines, radii, radius_name="MaximumInscribedSphereRadious"
    )
    nan_r = [r.copy() for r in radii]
    nan_r[1][50] = np.nan
    write_vtp(BAD / "nan_radius.vtp", lines, nan_r)
    neg_r = [r.copy() for r in radii]
    neg_r[0][3] = -1.0
    write_vtp(BAD / "negative_radius.vtp", lines, neg_r)
    write_vtp(BAD / "two_component_radius.vtp", lines, radii, components=2)
    write_vtp(BAD / "surface.vtp", lines, radii, polygons=True)
    write_vtp(BAD / "no_lines.vtp", lines, radii, with_cells=False)
    write_vtp(BAD / "one_point_line.vtp", [lines[0], lines[1][:1]], [radii[0], radii[1][:1]])
    legacy = (HERE / "y_network.vtk").read_text(encoding="ascii")
    (BAD / "truncated.vtk").write_text(legacy[: legacy.index("LINES")], encoding="ascii")
    (BAD / "not_polydata.vtk").write_text(
        "# vtk DataFile Version 5.1\nvtk output\nASCII\nDATASET STRUCTURED_POINTS\n"
        "DIMENSIONS 2 2 1\nSPACING 1 1 1\nORIGIN 0 0 0\n",
        encoding="ascii",
    )

    # ---- Slicer markups
    arm = lines[0]
    text = json.dumps({"markups": [curve(arm, radii[0])]}, indent=1)
    (BAD / "not_json.mrk.json").write_text(text[: len(text) // 2], encoding="utf-8")
    write_markups(BAD / "fiducials.mrk.json", [curve(arm, radii[0], type="Fiducial")])
    write_markups(BAD / "bad_system.mrk.json", [curve(arm, radii[0], coordinateSystem="XYZ")])
    write_markups(BAD / "units_cm.mrk.json", [curve(arm, radii[0], coordinateUnits="cm")])
    write_markups(BAD / "radius_count.mrk.json", [curve(arm, radii[0][:-3])])
    nan_curve = curve(arm, radii[0])
    nan_curve["measurements"][1]["controlPointValues"][7] = float("nan")
    write_markups(BAD / "nan_radius.mrk.json", [nan_curve])
    write_markups(BAD / "negative_radius.mrk.json", [curve(arm, -radii[0])])
    missing = curve(arm, radii[0])
    missing["controlPoints"][2]["positionStatus"] = "missing"
    write_markups(BAD / "undefined_point.mrk.json", [missing])
    short = curve(arm, radii[0])
    short["controlPoints"][4]["position"] = [1.0, 2.0]
    write_markups(BAD / "two_coordinates.mrk.json", [short])
    (BAD / "no_markups.mrk.json").write_text('{"@schema": "x"}', encoding="utf-8")
    misspelt = curve(arm, radii[0])
    misspelt["measurements"][1]["name"] = "Radious"
    write_markups(BAD / "misspelt_radius.mrk.json", [misspelt])

    # ---- CSV
    header = "X,Y,Z,MaximumInscribedSphereRadius"
    rows = csv_rows(lines, radii)
    write_csv(BAD / "no_header.csv", rows[0], rows[1:])
    write_csv(BAD / "misspelt_radius.csv", "X,Y,Z,MaximumInscribedSphereRadious", rows)
    write_csv(BAD / "text_value.csv", header, [*rows[:5], "1.0,abc,3.0,2.0", *rows[6:]])
    write_csv(BAD / "nan_radius.csv", header, [*rows[:9], "0.0,0.0,9.0,nan", *rows[10:]])
    write_csv(BAD / "ragged.csv", header, [*rows[:3], "0.0,0.0,3.0", *rows[4:]])
    id_rows = csv_rows(lines, radii, ids=["a", "b"])
    write_csv(
        BAD / "line_id_apart.csv",
        "line_id," + header,
        [*id_rows[:5], *id_rows[71:], *id_rows[5:71]],
    )

    # ---- graphs (CSV with line_id, mm, radius 1 mm)
    def network(path: Path, named: dict[str, list[tuple[float, float, float]]]) -> None:
        out = []
        for name, corners in named.items():
            pts = np.vstack(
                [np.linspace(a, b, 11)[:-1] for a, b in itertools.pairwise(corners)]
                + [np.array([corners[-1]], dtype=float)]
            )
            out += csv_rows([pts], [np.ones(len(pts))], ids=[name])
        write_csv(path, "line_id," + header, out)

    network(
        BAD / "joins_nothing.csv",
        {
            "trunk": [(0, 0, 0), (0, 0, 50)],
            "left": [(0, 0, 50), (20, 0, 80)],
            "stray": [(60, 0, 0), (60, 0, 40)],
        },
    )
    network(
        BAD / "two_inlets.csv",
        {
            "from_left": [(-30, 0, 0), (0, 0, 40)],
            "from_right": [(30, 0, 0), (0, 0, 40)],
        },
    )
    network(
        BAD / "loop.csv",
        {
            "trunk": [(0, 0, 0), (0, 0, 40)],
            "left": [(0, 0, 40), (-20, 0, 60), (0, 0, 80)],
            "right": [(0, 0, 40), (20, 0, 60), (0, 0, 80)],
            "top": [(0, 0, 80), (0, 0, 100)],
        },
    )
    network(
        BAD / "closed_curve.csv",
        {
            "ring": [(0, 0, 0), (40, 0, 0), (40, 0, 40), (0, 0, 40), (0, 0, 0)],
        },
    )
    network(
        BAD / "runs_along.csv",
        {
            "long": [(0, 0, 0), (0, 0, 80)],
            "short": [(0, 0, 0), (0, 0.1, 40)],
        },
    )
    network(
        BAD / "not_connected.csv",
        {
            "trunk": [(0, 0, 0), (0, 0, 50)],
            "left": [(0, 0, 50), (20, 0, 80)],
            "island_a": [(60, 0, 0), (60, 0, 40)],
            "island_b": [(60, 0, 40), (80, 0, 60)],
        },
    )


if __name__ == "__main__":
    main()
