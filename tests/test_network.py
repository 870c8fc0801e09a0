"""Centerline networks as rooted trees (issue 11, method.md section 8).

Expected trees are computed here from the raw files (vtk package, json module,
NumPy), never through catsim's readers or tree code.
"""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

from catsim.errors import CatsimError
from catsim.vessels.network import NetworkError, end_points, network_tree
from catsim.vessels.readers import CenterlineLines, read_centerline_lines
from network_oracle import (
    AORTA,
    ARCH,
    MALFORMED,
    NETWORKS,
    expected_second_branch,
    polyline_length,
    shared_data,
    vtk_lines_mm,
    write_vmtk_csv,
)

OUTLETS = ["LCCA", "RCCA", "LVA", "RVA"]


# ----------------------------------------------------------------------------- VMTK aorta


def test_vmtk_aorta_is_a_tree_of_two_branches():
    raw, raw_r = vtk_lines_mm(AORTA)
    a, b = raw[0] * 0.1, raw[1] * 0.1
    ra, rb = raw_r[0] * 0.1, raw_r[1] * 0.1
    tree = network_tree(read_centerline_lines(AORTA, units="mm"))
    assert tree.branch_names == ("0", "1")
    np.testing.assert_array_equal(tree.inlet_cm, a[0])
    first, second = tree.branches
    # The first line keeps its geometry: its length and radius range are the file's.
    np.testing.assert_array_equal(first.points_cm, a)
    assert first.length_cm == pytest.approx(polyline_length(a), rel=1e-12)
    assert (first.radius_cm.min(), first.radius_cm.max()) == (ra.min(), ra.max())
    want, want_r, j = expected_second_branch(a, ra, b, rb)
    np.testing.assert_array_equal(second.points_cm, want)
    np.testing.assert_array_equal(second.radius_cm, want_r)
    assert second.parent == "0" and second.fork_vertex == j
    assert second.length_cm == pytest.approx(polyline_length(want), rel=1e-12)
    assert (second.radius_cm.min(), second.radius_cm.max()) == (rb.min(), ra.max())
    # Figures for the report: 7.781 and 7.793 cm, radii 0.337-0.758 and 0.278-0.758 cm.
    assert round(first.length_cm, 3) == 7.781 and round(second.length_cm, 3) == 7.793
    # Segments: one shared trunk up to the fork, then one per outlet.
    assert [(s.id, s.branches) for s in tree.segments] == [
        ("", ("0", "1")),
        ("0", ("0",)),
        ("1", ("1",)),
    ]
    assert len(tree.segments[0].points_cm) == j + 1


def test_vmtk_branch_file_gives_the_same_tree():
    whole = network_tree(read_centerline_lines(AORTA, units="mm"))
    split = network_tree(
        read_centerline_lines(
            shared_data() / "vmtk-aorta" / "aorta-centerline-branches.vtp", units="mm"
        )
    )
    assert len(split.branches) == 2
    for a, b in zip(whole.branches, split.branches, strict=True):
        assert a.length_cm == pytest.approx(b.length_cm, abs=1e-3)
        np.testing.assert_allclose(a.points_cm[-1], b.points_cm[-1], atol=1e-6)


def test_vmtk_csv_written_from_the_vtp_gives_the_same_tree(tmp_path):
    raw, raw_r = vtk_lines_mm(AORTA)
    write_vmtk_csv(tmp_path / "aorta.csv", raw, raw_r)  # concatenated, no line_id
    from_csv = network_tree(read_centerline_lines(tmp_path / "aorta.csv", units="mm"))
    from_vtp = network_tree(read_centerline_lines(AORTA, units="mm"))
    assert from_csv.branch_names == from_vtp.branch_names
    for a, b in zip(from_csv.branches, from_vtp.branches, strict=True):
        np.testing.assert_array_equal(a.points_cm, b.points_cm)
        np.testing.assert_array_equal(a.radius_cm, b.radius_cm)


def test_mm_and_cm_files_give_the_same_tree(tmp_path):
    raw, raw_r = vtk_lines_mm(AORTA)
    write_vmtk_csv(tmp_path / "cm.csv", [p * 0.1 for p in raw], [r * 0.1 for r in raw_r])
    in_cm = network_tree(read_centerline_lines(tmp_path / "cm.csv", units="cm"))
    in_mm = network_tree(read_centerline_lines(AORTA, units="mm"))
    for a, b in zip(in_cm.branches, in_mm.branches, strict=True):
        assert a.fork_vertex == b.fork_vertex
        np.testing.assert_allclose(a.points_cm, b.points_cm, rtol=1e-14)


# ----------------------------------------------------------------------------- Slicer arch


def slicer_positions_cm(name: str) -> np.ndarray:
    doc = json.loads((ARCH / f"Centerline curve {name}.mrk.json").read_text())
    assert doc["markups"][0]["coordinateSystem"] == "LPS"
    return np.array([p["position"] for p in doc["markups"][0]["controlPoints"]]) * 0.1


def without_repeats(p: np.ndarray) -> np.ndarray:
    keep = np.concatenate([[True], np.any(p[1:] != p[:-1], axis=1)])
    return p[keep]


def test_slicer_pieces_give_one_tree_oriented_from_the_femoral_inlet():
    lines = read_centerline_lines(ARCH, units="mm")
    tree = network_tree(lines, inlet=("(14)", "end"), outlets=OUTLETS)
    names = (*OUTLETS, "(14)", "(3)", "(2)", "(0)", "(18)", "(11)")
    pos = {n: slicer_positions_cm(f"- {n}" if n in OUTLETS else n) for n in names}
    np.testing.assert_array_equal(tree.inlet_cm, pos["(14)"][-1])
    assert tree.branch_names == tuple(OUTLETS)
    # By hand: up (14), (3), (2) against their direction, back along the arch (0) to
    # the vertex where LCCA and (11) start, then every branch piece as drawn.
    l_vertex = int(np.flatnonzero(np.all(pos["(0)"] == pos["LCCA"][0], axis=1))[0])
    trunk = np.vstack([pos["(14)"][::-1], pos["(3)"][::-1][1:], pos["(2)"][::-1][1:]])
    to_l = np.vstack([trunk, pos["(0)"][l_vertex:][::-1][1:]])
    rva = pos["RVA"]
    want = {
        "LCCA": np.vstack([to_l, pos["LCCA"][1:]]),
        "RCCA": np.vstack([to_l, pos["(11)"][1:], pos["RCCA"][1:]]),
        "LVA": np.vstack([trunk, pos["(18)"][1:], pos["LVA"][1:]]),
        "RVA": np.vstack([to_l, pos["(11)"][1:], rva[1:]]),
    }
    for name in OUTLETS:
        # (0) holds the vertex where LCCA and (11) start twice in a row: compare
        # without repeated vertices (a fork may keep either copy).
        np.testing.assert_array_equal(
            without_repeats(tree.branch(name).points_cm), without_repeats(want[name])
        )
    forks = {b.name: b.points_cm[b.fork_vertex] for b in tree.branches[1:]}
    np.testing.assert_array_equal(forks["RCCA"], pos["LCCA"][0])  # at the arch
    np.testing.assert_array_equal(forks["LVA"], pos["(18)"][0])  # where (2) meets (0)
    np.testing.assert_array_equal(forks["RVA"], pos["RCCA"][0])  # end of (11)
    reversed_pieces = {q.name for q in tree.pieces if q.reversed}
    assert reversed_pieces == {"(14)", "(3)", "(2)", "(0)"}
    assert {q.name for q in tree.pieces} == {*OUTLETS, "(14)", "(3)", "(2)", "(0)", "(18)", "(11)"}
    # Every piece starts where its parent ends (or at the inlet): oriented away from it.
    for q in tree.pieces:
        xyz = lines.lines[q.line][q.first_vertex : q.last_vertex + 1]
        start, end = (xyz[-1], xyz[0]) if q.reversed else (xyz[0], xyz[-1])
        if q.parent is None:
            np.testing.assert_array_equal(start, tree.inlet_cm)
        else:
            parent = tree.pieces[q.parent]
            pxyz = lines.lines[parent.line][parent.first_vertex : parent.last_vertex + 1]
            np.testing.assert_allclose(start, pxyz[0] if parent.reversed else pxyz[-1], atol=1e-3)
        assert not np.array_equal(start, end)
    assert set(tree.dropped) >= {"(9)", "(21)", "(19)", "(17)"}


def test_slicer_inlet_by_coordinates_or_end_index_is_the_same_tree():
    lines = read_centerline_lines(ARCH, units="mm")
    by_name = network_tree(lines, inlet=("(14)", "end"), outlets=OUTLETS)
    near = slicer_positions_cm("(14)")[-1] + [0.3, -0.2, 0.1]
    by_xyz = network_tree(lines, inlet=near, outlets=OUTLETS)
    by_index = network_tree(lines, inlet=2 * lines.names.index("(14)") + 1, outlets=OUTLETS)
    for other in (by_xyz, by_index):
        for a, b in zip(by_name.branches, other.branches, strict=True):
            np.testing.assert_array_equal(a.points_cm, b.points_cm)


def test_slicer_folder_without_outlets_has_a_loop_through_the_vertebral_arteries():
    lines = read_centerline_lines(ARCH, units="mm")
    with pytest.raises(NetworkError, match="form a loop") as info:
        network_tree(lines, inlet=("(14)", "end"))
    assert "'LVA'" in str(info.value) and "'RVA'" in str(info.value)
    assert info.value.file is not None and info.value.field == "markups[0]"


# ----------------------------------------------------------------------------- synthetic


def lines_cm(named: dict[str, np.ndarray], radius: float | None = 0.2) -> CenterlineLines:
    names = tuple(named)
    pts = tuple(np.asarray(named[n], dtype=float) for n in names)
    radii = tuple(None if radius is None else np.full(len(p), radius) for p in pts)
    files = tuple(NETWORKS / "synthetic" for _ in names)
    return CenterlineLines(pts, radii, names, files, tuple(f"line {n}" for n in names), "cm")


def seg(a, b, n=11):
    return np.linspace(a, b, n)


def test_pieces_drawn_against_insertion_are_reversed_and_inner_junctions_cut():
    trunk = seg([0, 0, 0], [0, 0, 5])
    left = seg([0, 0, 5], [-3, 0, 9])
    right_reversed = seg([3, 0, 9], [0, 0, 5])  # drawn from its outlet to the fork
    side = seg(left[4], [-4, 0, 5])  # starts at an inner vertex of "left"
    tree = network_tree(
        lines_cm({"trunk": trunk, "left": left, "right": right_reversed, "side": side}),
        inlet=("trunk", "start"),
        merge_tolerance_cm=0.0,
    )
    assert tree.branch_names == ("left", "side", "right")
    np.testing.assert_array_equal(
        tree.branch("right").points_cm, np.vstack([trunk, right_reversed[::-1][1:]])
    )
    np.testing.assert_array_equal(
        tree.branch("side").points_cm, np.vstack([trunk, left[1:5], side[1:]])
    )
    assert [q.reversed for q in tree.pieces if q.name == "right"] == [True]
    assert [(q.first_vertex, q.last_vertex) for q in tree.pieces if q.name == "left"] == [
        (0, 4),
        (4, 10),
    ]
    ids = {s.id: s.branches for s in tree.segments}
    assert ids == {
        "": ("left", "side", "right"),
        "0": ("left", "side"),
        "00": ("left",),
        "01": ("side",),
        "1": ("right",),
    }
    for branch in tree.branches:  # the segments along a branch rebuild it
        path = [s for s in tree.segments if branch.name in s.branches]
        rebuilt = np.vstack([path[0].points_cm] + [s.points_cm[1:] for s in path[1:]])
        np.testing.assert_array_equal(rebuilt, branch.points_cm)


def test_branches_share_their_prefix_bit_for_bit():
    tree = network_tree(read_centerline_lines(NETWORKS / "y_network_line_id.csv", units="mm"))
    left, right = tree.branches
    assert right.parent == "left"
    assert (
        right.points_cm[: right.fork_vertex + 1].tobytes()
        == left.points_cm[: right.fork_vertex + 1].tobytes()
    )
    # The trunk is 41 vertices (0 to 40 mm); the arms part at +-30 deg with 3 mm radius:
    # their first vertices (1 mm out, 1 mm apart) are within 0.5 x 3 mm, the second are not.
    assert right.fork_vertex == 40
    np.testing.assert_allclose(right.points_cm[41], [-0.1, 0.0, 4.0 + 0.2 * np.cos(np.radians(30))])


def test_a_fixed_merge_tolerance_of_zero_shares_only_identical_vertices():
    a = seg([0, 0, 0], [0, 0, 4], 5)
    b = np.vstack([a[:3], [[0.01, 0, 3], [0.5, 0, 4]]])
    tree = network_tree(lines_cm({"a": a, "b": b}), merge_tolerance_cm=0.0)
    assert tree.branch("b").fork_vertex == 2
    tree = network_tree(lines_cm({"a": a, "b": b}), merge_tolerance_cm=0.05)
    assert tree.branch("b").fork_vertex == 3  # (0.01, 0, 3) is within 0.05 cm of a


def test_end_points_index_the_inlet():
    lines = lines_cm({"a": seg([0, 0, 0], [0, 0, 4]), "b": seg([0, 0, 4], [1, 0, 5])})
    ends = end_points(lines)
    assert [(n, e) for n, e, _ in ends] == [
        ("a", "start"),
        ("a", "end"),
        ("b", "start"),
        ("b", "end"),
    ]
    tree = network_tree(lines, inlet=3)  # from the end of b
    assert tree.branch_names == ("a",) and [q.reversed for q in tree.pieces] == [True, True]


@pytest.mark.parametrize(
    ("kwargs", "field", "match"),
    [
        ({"inlet": 9}, "inlet", "out of range"),
        ({"inlet": ("trnk", "start")}, "inlet", "did you mean 'trunk'"),
        ({"inlet": ("trunk", "middle")}, "inlet", '"start" or "end"'),
        ({"inlet": "first"}, "inlet", '"auto"'),
        ({"inlet": [1.0, np.nan, 0.0]}, "inlet", "x, y, z"),
        ({"outlets": ["lef"]}, "outlets", "did you mean 'left'"),
        ({"outlets": ["left", "left"]}, "outlets", "twice"),
        ({"outlets": "left"}, "outlets", "list of line names"),
        ({"join_tolerance_cm": 0.0}, "join_tolerance_cm", "positive"),
        ({"merge_tolerance_cm": -1.0}, "merge_tolerance_cm", ">= 0"),
        ({"merge_tolerance_cm": "big"}, "merge_tolerance_cm", "number"),
    ],
)
def test_bad_arguments_name_the_argument(kwargs, field, match):
    lines = lines_cm({"trunk": seg([0, 0, 0], [0, 0, 4]), "left": seg([0, 0, 4], [-1, 0, 5])})
    with pytest.raises(NetworkError, match=match) as info:
        network_tree(lines, **kwargs)
    assert info.value.field == field


def test_no_such_branch():
    tree = network_tree(lines_cm({"a": seg([0, 0, 0], [0, 0, 4])}))
    with pytest.raises(NetworkError, match="outlets: a"):
        tree.branch("b")


# ----------------------------------------------------------------------------- malformed networks

#: file -> (network_tree arguments, the field named, words of the message)
MALFORMED_NETWORKS = {
    "joins_nothing.csv": ({}, "line_id = stray (rows 24-34)", "joins no other line"),
    "two_inlets.csv": ({}, "inlet", '"auto" finds 2 inlets'),
    "loop.csv": ({}, "line_id = right (rows 34-54)", "'left', 'right' form a loop"),
    "closed_curve.csv": ({}, "line_id = ring (rows 2-42)", "closes on itself"),
    "runs_along.csv": ({}, "line_id = short (rows 13-23)", "no outlet of its own"),
    "not_connected.csv": (
        {"inlet": ("trunk", "start")},
        "line_id = island_a (rows 24-34)",
        "not connected to the inlet",
    ),
}


@pytest.mark.parametrize("name", sorted(MALFORMED_NETWORKS))
def test_malformed_network_is_rejected_naming_file_and_field(name):
    kwargs, field, words = MALFORMED_NETWORKS[name]
    path = MALFORMED / name
    with pytest.raises(NetworkError, match=words) as info:
        network_tree(read_centerline_lines(path, units="mm"), **kwargs)
    err = info.value
    assert isinstance(err, CatsimError)
    assert err.file == path and err.field == field
    assert str(pickle.loads(pickle.dumps(err))) == str(err)


def test_named_outlet_beyond_another_outlet_is_unreachable():
    lines = read_centerline_lines(ARCH, units="mm")
    with pytest.raises(NetworkError, match="does not reach") as info:
        network_tree(lines, inlet=("(14)", "end"), outlets=[*OUTLETS, "(9)"])
    assert info.value.field == "markups[0]" and info.value.file.name.endswith("(9).mrk.json")
