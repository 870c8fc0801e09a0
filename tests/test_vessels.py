"""Vessel pieces (method.md section 6) and nominal points (section 3)."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

from catsim.errors import CatsimError
from catsim.scenario import load_scenario, nominal_arc_lengths
from catsim.vessels.pieces import (
    ArcPiece,
    LinePiece,
    PieceError,
    parse_piece,
    parse_pieces,
    pieces_to_polyline,
)
from catsim.vessels.polyline import cumulative_lengths, polyline_length

# The piece lists of method.md section 6, written out here independently of the files.
SCENARIO_1 = [
    ("line", 8.0),
    ("arc", 10.0, 40.0),
    ("line", 4.0),
    ("arc", 6.0, -60.0),
    ("line", 3.0),
    ("arc", 5.0, 50.0),
    ("line", 3.373),
]
SCENARIO_2 = [("line", 1.0)] + [
    p for k in range(4) for p in (("arc", 0.15, 90.0 * (-1) ** k), ("line", 0.9))
]


def walk_closed_form(pieces, x=0.0, y=0.0, heading=math.pi / 2):
    """End point, heading and length of a piece list by circle-centre geometry."""
    length = 0.0
    for piece in pieces:
        if piece[0] == "line":
            x, y = x + piece[1] * math.cos(heading), y + piece[1] * math.sin(heading)
            length += piece[1]
        else:
            radius, turn = piece[1], math.radians(piece[2])
            side = math.copysign(1.0, turn)  # centre on the left for a CCW turn
            cx, cy = x - side * radius * math.sin(heading), y + side * radius * math.cos(heading)
            heading += turn
            x, y = cx + side * radius * math.sin(heading), cy - side * radius * math.cos(heading)
            length += radius * abs(turn)
    return np.array([x, y]), heading, length


def sample_exact_curve(pieces, step=0.01):
    """Dense points on the exact piece curve (closed form per piece)."""
    out = [np.zeros(2)]
    x, y, heading = 0.0, 0.0, math.pi / 2
    for piece in pieces:
        if piece[0] == "line":
            t = np.linspace(0.0, piece[1], max(2, math.ceil(piece[1] / step)))[1:]
            out.extend(np.column_stack((x + t * math.cos(heading), y + t * math.sin(heading))))
            x, y = out[-1]
        else:
            radius, turn = piece[1], math.radians(piece[2])
            side = math.copysign(1.0, turn)
            cx, cy = x - side * radius * math.sin(heading), y + side * radius * math.cos(heading)
            n = max(2, math.ceil(radius * abs(turn) / step))
            h = heading + np.linspace(0.0, turn, n)[1:]
            out.extend(
                np.column_stack((cx + side * radius * np.sin(h), cy - side * radius * np.cos(h)))
            )
            heading += turn
            x, y = out[-1]
    return np.array(out)


def distance_to_polyline(points, poly):
    """Brute force: distance of each point to the nearest segment of ``poly``."""
    a, b = poly[:-1], poly[1:]
    ab = b - a
    out = []
    for chunk in np.array_split(points, max(1, len(points) // 200)):  # bounded memory
        rel = chunk[:, None, :] - a[None]
        t = np.clip(np.einsum("pkd,kd->pk", rel, ab) / np.einsum("kd,kd->k", ab, ab), 0.0, 1.0)
        out.append(np.min(np.linalg.norm(rel - t[..., None] * ab[None], axis=2), axis=1))
    return np.concatenate(out)


@pytest.mark.parametrize(
    "name, pieces, n_points, length",
    [
        ("scenario_1", SCENARIO_1, 18, 36.0),
        ("scenario_2", SCENARIO_2, 26, 5.542),
    ],
)
def test_paper_single_trajectories(name, pieces, n_points, length):
    scenario = load_scenario(name)
    branch = scenario.vessel.branch("main")
    end, _, exact_length = walk_closed_form(pieces)
    assert exact_length == pytest.approx(length, abs=1e-3)
    assert branch.length_cm == pytest.approx(length, abs=1e-3)
    # The polyline's chords are shorter than the arcs by about L·dθ²/24: tiny.
    assert branch.length_cm == pytest.approx(exact_length, abs=1e-4)
    np.testing.assert_allclose(branch.points[0], [0.0, 0.0], atol=0)
    np.testing.assert_allclose(branch.points[-1], end, atol=1e-9)
    assert scenario.tracking.n_points == n_points
    arcs = scenario.tracking.nominal_arc_lengths(branch.length_cm)
    assert arcs.size == n_points
    assert arcs[-1] == branch.length_cm
    np.testing.assert_allclose(np.diff(arcs), length / n_points, rtol=1e-4)


@pytest.mark.parametrize("pieces", [SCENARIO_1, SCENARIO_2], ids=["scenario_1", "scenario_2"])
def test_polyline_stays_within_1e_4_of_the_exact_curve(pieces):
    poly = pieces_to_polyline(pieces)
    exact = sample_exact_curve(pieces)
    assert distance_to_polyline(exact, poly).max() < 1e-4


@pytest.mark.parametrize("radius, turn", [(10.0, 40.0), (0.15, -90.0), (6.0, -60.0), (1.0, 360.0)])
def test_arc_vertices_on_circle_and_sagitta_bound(radius, turn):
    poly = pieces_to_polyline([f"arc {radius} {turn:+}"])
    side = math.copysign(1.0, turn)
    centre = np.array([-side * radius, 0.0])  # start (0, 0) heading +y
    np.testing.assert_allclose(np.linalg.norm(poly - centre, axis=1), radius, rtol=1e-12)
    mid = 0.5 * (poly[1:] + poly[:-1])
    sagitta = radius - np.linalg.norm(mid - centre, axis=1)
    assert sagitta.max() <= 1e-5 + 1e-15  # the default max_sagitta_cm
    coarse = pieces_to_polyline([f"arc {radius} {turn:+}"], max_sagitta_cm=1e-3)
    mid = 0.5 * (coarse[1:] + coarse[:-1])
    assert (radius - np.linalg.norm(mid - centre, axis=1)).max() <= 1e-3 + 1e-15
    assert coarse.shape[0] < poly.shape[0]


def test_quarter_turn_by_hand():
    # From the origin heading +y, a CCW quarter turn of radius 1 ends at (-1, 1) heading -x;
    # a line of 2 then ends at (-3, 1).
    poly = pieces_to_polyline(["arc 1 +90", "line 2"])
    np.testing.assert_allclose(poly[-2], [-1.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(poly[-1], [-3.0, 1.0], atol=1e-15)
    right = pieces_to_polyline(["arc 1 -90"], start=(5.0, 5.0), heading_deg=0.0)
    np.testing.assert_allclose(right[-1], [6.0, 4.0], atol=1e-15)


def test_lines_add_only_their_end_vertex():
    poly = pieces_to_polyline(["line 1", "line 2"], start=(1.0, 1.0), heading_deg=0.0)
    np.testing.assert_array_equal(poly, [[1.0, 1.0], [2.0, 1.0], [4.0, 1.0]])
    assert polyline_length(poly) == 3.0


@pytest.mark.parametrize(
    "spec, expected",
    [
        ("line 8", LinePiece(8.0)),
        ("  LINE   3.373 ", LinePiece(3.373)),
        ("arc 10 +40", ArcPiece(10.0, 40.0)),
        ("arc 6 -60", ArcPiece(6.0, -60.0)),
        ("arc 6 \u221260", ArcPiece(6.0, -60.0)),  # the minus sign method.md prints
        ("arc 0.15, 90", ArcPiece(0.15, 90.0)),
        (("line", 8), LinePiece(8.0)),
        (["arc", 10, -40.0], ArcPiece(10.0, -40.0)),
        (("arc", "5", "+50"), ArcPiece(5.0, 50.0)),
        (ArcPiece(2.0, 10.0), ArcPiece(2.0, 10.0)),
    ],
)
def test_parse_piece(spec, expected):
    assert parse_piece(spec) == expected


def test_piece_strings_round_trip():
    for piece in (
        LinePiece(8.0),
        LinePiece(3.373),
        ArcPiece(10.0, 40.0),
        ArcPiece(0.15, -90.0),
        ArcPiece(1 / 3, 1e-3),
    ):
        assert parse_piece(str(piece)) == piece
    assert str(ArcPiece(10.0, 40.0)) == "arc 10 +40"
    assert ArcPiece(2.0, -90.0).length_cm == pytest.approx(math.pi)


@pytest.mark.parametrize(
    "spec, match",
    [
        ("", "empty piece"),
        ("line", "exactly one value"),
        ("line 1 2", "exactly one value"),
        ("line 0", "must be positive"),
        ("line -1", "must be positive"),
        ("line abc", "must be a number"),
        ("line nan", "must be finite"),
        ("line inf", "must be finite"),
        ("arc 10", "exactly two values"),
        ("arc 0 40", "radius must be positive"),
        ("arc 10 0", "non-zero"),
        ("arc 10 400", "at most 360"),
        ("curve 3", "unknown piece kind"),
        (("line", True), "must be a number"),
        (("line", None), "must be a number"),
        (42, "must be a string or a tuple"),
    ],
)
def test_bad_pieces(spec, match):
    with pytest.raises(PieceError, match=match):
        parse_piece(spec)


def test_bad_piece_index_is_reported():
    with pytest.raises(PieceError, match=r"piece 2 \('arc 5'\)") as info:
        parse_pieces(["line 1", "arc 1 +90", "arc 5"])
    assert info.value.index == 2
    again = pickle.loads(pickle.dumps(info.value))
    assert (str(again), again.index, again.piece) == (str(info.value), 2, "arc 5")
    with pytest.raises(PieceError, match="at least one piece"):
        parse_pieces([])
    with pytest.raises(PieceError, match="list of pieces"):
        parse_pieces("line 8")


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(start=(0.0,)), "start must be two"),
        (dict(start=(0.0, float("nan"))), "start must be two"),
        (dict(heading_deg=float("inf")), "heading_deg"),
        (dict(max_sagitta_cm=0.0), "max_sagitta_cm"),
    ],
)
def test_bad_polyline_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        pieces_to_polyline(["line 1"], **kwargs)


def test_nominal_arc_lengths_by_hand():
    np.testing.assert_allclose(nominal_arc_lengths(1.0, spacing_cm=0.3), [0.3, 0.6, 0.9, 1.0])
    # 1.0 is 5 * 0.2 up to rounding: no sliver of a last step.
    np.testing.assert_allclose(nominal_arc_lengths(1.0, spacing_cm=0.2), [0.2, 0.4, 0.6, 0.8, 1.0])
    np.testing.assert_allclose(nominal_arc_lengths(1.0, n_points=4), [0.25, 0.5, 0.75, 1.0])
    assert nominal_arc_lengths(0.1, spacing_cm=0.5).tolist() == [0.1]
    for s in (0.2, 0.3, 0.7):
        arcs = nominal_arc_lengths(3.0, spacing_cm=s)
        assert arcs[-1] == 3.0 and np.all(np.diff(arcs) > 1e-6)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(), "exactly one"),
        (dict(spacing_cm=0.1, n_points=3), "exactly one"),
        (dict(spacing_cm=0.0), "spacing_cm"),
        (dict(n_points=0), "n_points"),
        (dict(n_points=2.0), "n_points"),
    ],
)
def test_nominal_arc_lengths_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        nominal_arc_lengths(1.0, **kwargs)


def test_piece_error_is_a_catsim_error_with_its_own_wording():
    with pytest.raises(PieceError) as info:
        parse_pieces(["line 1", "arc 5"])
    err = info.value
    assert isinstance(err, CatsimError) and isinstance(err, ValueError)
    assert str(err) == (
        "piece 1 ('arc 5'): an arc takes exactly two values: 'arc R THETA' "
        "(R in cm, THETA in degrees, + = CCW); got 1"
    )
    assert (err.index, err.piece, err.file, err.field) == (1, "arc 5", None, None)
    with pytest.raises(PieceError) as bare:
        parse_piece("line -1")
    assert str(bare.value) == "line length must be positive (cm), got -1.0"
    assert bare.value.index is None


def test_cumulative_lengths_by_hand():
    pts = np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 6.0]])
    np.testing.assert_array_equal(cumulative_lengths(pts), [0.0, 5.0, 7.0])
    assert polyline_length(pts) == 7.0
    with pytest.raises(ValueError, match=r"\(N, d\)"):
        polyline_length(np.zeros(3))
