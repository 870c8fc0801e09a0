"""Readers of centerline networks: VTK, Slicer markups, VMTK-column CSV (issue 11).

Expected values come from the vtk package, the json module and NumPy directly,
never from catsim's readers. The real data are in ``../shared/data`` beside the
repository (``/work/shared/data`` on a developer machine); a missing copy fails.
"""

from __future__ import annotations

import json
import pickle
import sys

import numpy as np
import pytest

# vtk is in the test extra (pip install catsim[test]): a missing vtk fails, never skips.
from catsim.errors import CatsimError
from catsim.vessels.readers import (
    ImplausibleSizeWarning,
    NetworkFileError,
    read_centerline_lines,
    read_csv_lines,
    read_slicer_lines,
    read_vtk_lines,
)
from network_oracle import (
    AORTA,
    ARCH,
    MALFORMED,
    NETWORKS,
    polyline_length,
    shared_data,
    vtk_lines_mm,
    write_vmtk_csv,
)

# ----------------------------------------------------------------------------- real data


def test_every_shared_file_loads():
    for path in sorted((shared_data() / "vmtk-aorta").glob("*.vtp")):
        lines = read_centerline_lines(path, units="mm")
        expected, expected_r = vtk_lines_mm(path)
        assert len(lines) == len(expected)
        for got, want, got_r, want_r in zip(
            lines.lines, expected, lines.radii, expected_r, strict=True
        ):
            np.testing.assert_array_equal(got, want * 0.1)
            np.testing.assert_array_equal(got_r, want_r * 0.1)
    for path in sorted(ARCH.glob("*.mrk.json")):
        lines = read_slicer_lines(path, units="mm")
        markup = json.loads(path.read_text())["markups"][0]
        want = np.array([p["position"] for p in markup["controlPoints"]]) * 0.1
        np.testing.assert_array_equal(lines.lines[0], want)  # LPS as stored
        radius = next(m for m in markup["measurements"] if m["name"] == "Radius")
        np.testing.assert_array_equal(lines.radii[0], np.array(radius["controlPointValues"]) * 0.1)
        assert lines.coordinate_system == "LPS"


def test_aorta_lengths_and_radii_in_cm():
    lines = read_vtk_lines(AORTA, units="mm")
    expected, radii = vtk_lines_mm(AORTA)
    assert lines.names == ("0", "1")
    np.testing.assert_allclose(
        lines.lengths_cm(), [polyline_length(p) / 10 for p in expected], rtol=1e-12
    )
    assert [round(float(r.min()), 4) for r in lines.radii] == [
        round(r.min() / 10, 4) for r in radii
    ]
    assert round(float(lines.radii[0].max()), 4) == 0.7578


def test_slicer_folder_names_lose_the_shared_words():
    lines = read_centerline_lines(ARCH, units="mm")
    assert len(lines) == 25
    assert {"LCCA", "RCCA", "LVA", "RVA", "(0)", "(14)"} <= set(lines.names)


# ----------------------------------------------------------------------------- units


@pytest.mark.parametrize(
    "path", [AORTA, NETWORKS / "y_network_line_id.csv", ARCH / "Centerline curve - LCCA.mrk.json"]
)
def test_a_missing_unit_is_an_error_that_suggests_mm(path):
    with pytest.raises(NetworkFileError, match='units = "mm" for imaging data') as info:
        read_centerline_lines(path)
    assert info.value.field == "units" and info.value.file == path
    with pytest.raises(NetworkFileError, match='must be "mm", "cm" or "m"'):
        read_centerline_lines(path, units="inch")


def test_mm_file_and_cm_file_give_the_same_geometry(tmp_path):
    lines, radii = vtk_lines_mm(AORTA)
    write_vmtk_csv(tmp_path / "mm.csv", lines, radii)
    write_vmtk_csv(tmp_path / "cm.csv", [p * 0.1 for p in lines], [r * 0.1 for r in radii])
    mm = read_csv_lines(tmp_path / "mm.csv", units="mm")
    cm = read_csv_lines(tmp_path / "cm.csv", units="cm")
    for a, b, ra, rb in zip(mm.lines, cm.lines, mm.radii, cm.radii, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-14)
        np.testing.assert_allclose(ra, rb, rtol=1e-14)


def test_implausible_sizes_warn_with_the_numbers():
    with pytest.warns(ImplausibleSizeWarning, match=r"lumen radius of 7\.578 cm read in 'cm'"):
        read_vtk_lines(AORTA, units="cm")
    with pytest.warns(ImplausibleSizeWarning) as record:
        read_vtk_lines(AORTA, units="m")
    text = " ".join(str(w.message) for w in record)
    assert "7781 cm long read in 'm'" in text and "more than 200 cm" in text


def test_slicer_ras_is_converted_to_lps(tmp_path):
    source = ARCH / "Centerline curve - LCCA.mrk.json"
    doc = json.loads(source.read_text())
    for p in doc["markups"][0]["controlPoints"]:
        p["position"] = [-p["position"][0], -p["position"][1], p["position"][2]]
    doc["markups"][0]["coordinateSystem"] = "RAS"
    (tmp_path / "ras.mrk.json").write_text(json.dumps(doc))
    np.testing.assert_array_equal(
        read_slicer_lines(tmp_path / "ras.mrk.json", units="mm").lines[0],
        read_slicer_lines(source, units="mm").lines[0],
    )


# ----------------------------------------------------------------------------- CSV


def test_concatenated_vmtk_csv_splits_where_it_returns_to_the_inlet(tmp_path):
    lines, radii = vtk_lines_mm(AORTA)
    write_vmtk_csv(
        tmp_path / "aorta.csv", lines, radii, header=["x", "Y", "z", "maximuminscribedsphereradius"]
    )
    got = read_csv_lines(tmp_path / "aorta.csv", units="mm")
    assert got.names == ("0", "1")
    for a, b in zip(got.lines, lines, strict=True):
        np.testing.assert_array_equal(a, b * 0.1)


def test_line_id_column_tsv_and_paraview_names(tmp_path):
    lines, radii = vtk_lines_mm(AORTA)
    write_vmtk_csv(tmp_path / "a.tsv", lines, radii, line_ids=["left", "right"], delimiter="\t")
    got = read_csv_lines(tmp_path / "a.tsv", units="mm")
    assert got.names == ("left", "right")
    np.testing.assert_array_equal(got.lines[1], lines[1] * 0.1)
    write_vmtk_csv(
        tmp_path / "p.csv", lines, radii, header=["Points:0", "Points:1", "Points:2", "radius"]
    )
    np.testing.assert_array_equal(
        read_csv_lines(tmp_path / "p.csv", units="mm").radii[0], radii[0] * 0.1
    )


def test_legacy_vtk_matches_the_vtp():
    vtp = read_vtk_lines(NETWORKS / "y_network.vtp", units="mm")
    vtk_legacy = read_vtk_lines(NETWORKS / "y_network.vtk", units="mm")
    for a, b in zip(vtp.lines, vtk_legacy.lines, strict=True):
        np.testing.assert_allclose(a, b, atol=1e-6)


def test_no_radius_when_asked_for_none():
    assert read_vtk_lines(AORTA, units="mm", radius_array=None).radii == (None, None)


def test_missing_vtk_package_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "vtkmodules.vtkIOXML", None)
    with pytest.raises(NetworkFileError, match=r"pip install catsim\[vtk\]"):
        read_vtk_lines(AORTA, units="mm")


# ----------------------------------------------------------------------------- malformed files

#: file -> the field the error must name (None: the line number is named instead).
MALFORMED_FIELDS = {
    "truncated.vtp": "VTKFile",
    "truncated.vtk": "Lines",
    "not_polydata.vtk": "DATASET",
    "wrong_radius_name.vtp": "PointData.MaximumInscribedSphereRadius",
    "two_component_radius.vtp": "PointData.MaximumInscribedSphereRadius",
    "nan_radius.vtp": "cells[1].MaximumInscribedSphereRadius",
    "negative_radius.vtp": "cells[0].MaximumInscribedSphereRadius",
    "surface.vtp": "cells[0]",
    "no_lines.vtp": "Lines",
    "one_point_line.vtp": "cells[1]",
    "not_json.mrk.json": None,
    "no_markups.mrk.json": "markups",
    "fiducials.mrk.json": "markups[0].type",
    "bad_system.mrk.json": "markups[0].coordinateSystem",
    "units_cm.mrk.json": "markups[0].coordinateUnits",
    "radius_count.mrk.json": "markups[0].measurements[1].controlPointValues",
    "nan_radius.mrk.json": "markups[0].Radius",
    "negative_radius.mrk.json": "markups[0].Radius",
    "undefined_point.mrk.json": "markups[0].controlPoints[2].positionStatus",
    "two_coordinates.mrk.json": "markups[0].controlPoints[4].position",
    "misspelt_radius.mrk.json": "markups[0].measurements",
    "no_header.csv": "X",
    "misspelt_radius.csv": "MaximumInscribedSphereRadious",
    "text_value.csv": "Y",
    "nan_radius.csv": "line 0 (rows 2-72).MaximumInscribedSphereRadius",
    "ragged.csv": "MaximumInscribedSphereRadius",
    "line_id_apart.csv": "line_id",
}


@pytest.mark.parametrize("name", sorted(MALFORMED_FIELDS))
def test_malformed_file_is_rejected_naming_file_and_field(name, capfd):
    path = MALFORMED / name
    with pytest.raises(NetworkFileError) as info:
        read_centerline_lines(path, units="mm")
    err = info.value
    assert isinstance(err, CatsimError)
    assert err.file == path and str(err).startswith(str(path))
    if MALFORMED_FIELDS[name] is None:
        assert err.line is not None
    else:
        assert err.field == MALFORMED_FIELDS[name]
    assert pickle.loads(pickle.dumps(err)).field == err.field
    out, errout = capfd.readouterr()
    assert out == "" and errout == ""  # VTK's own error printing is captured


def test_the_collection_is_complete():
    files = {p.name for p in MALFORMED.iterdir()}
    graph_files = {
        "joins_nothing.csv",
        "two_inlets.csv",
        "loop.csv",
        "closed_curve.csv",
        "runs_along.csv",
        "not_connected.csv",
    }  # tested in test_network.py
    assert files == set(MALFORMED_FIELDS) | graph_files
    assert len(files) >= 20


@pytest.mark.parametrize("name", ["gone.vtp", "gone.mrk.json", "gone.csv"])
def test_a_missing_file_is_named(tmp_path, name):
    with pytest.raises(NetworkFileError, match="no such file") as info:
        read_centerline_lines(tmp_path / name, units="mm")
    assert info.value.file == tmp_path / name


def test_an_unknown_suffix_lists_the_known_ones(tmp_path):
    (tmp_path / "c.stl").write_text("solid")
    with pytest.raises(NetworkFileError, match=r"known: \.vtp, \.vtk, \.mrk\.json"):
        read_centerline_lines(tmp_path / "c.stl", units="mm")
