"""Centerline files: CSV / .npy reading, 3-D or projected, clean-up, resampling, units."""

from __future__ import annotations

import math
import pickle
import warnings

import numpy as np
import pytest

from catsim.errors import CatsimError
from catsim.vessels.files import (
    CenterlineFileError,
    LoadedCenterline,
    PlanarApproximationWarning,
    centerline_from_points,
    load_centerline,
    project_to_best_fit_plane,
    remove_consecutive_duplicates,
    resample_uniform,
)
from catsim.vessels.tree import Branch, Vessel


def write_csv(path, rows, header=None, delimiter=","):
    lines = [] if header is None else [delimiter.join(header)]
    lines += [delimiter.join(repr(float(v)) for v in row) for row in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def circle(radius, n=1000):
    """Closed circle: n points, the first repeated as the last."""
    t = np.linspace(0.0, 2.0 * math.pi, n)
    return np.column_stack((radius * np.cos(t), radius * np.sin(t)))


def pairwise(points):
    return np.linalg.norm(points[:, None, :] - points[None, :, :], axis=2)


@pytest.mark.parametrize("header", [("x", "y"), None], ids=["header", "no-header"])
def test_circle_csv_length(tmp_path, header):
    radius = 2.5
    path = write_csv(tmp_path / "circle.csv", circle(radius), header)
    data = load_centerline(path, units="cm")
    assert data.points.shape == (1000, 2)
    # 999 chords of a circle: length 2πR to within (π/999)²/6 ≈ 2e-6 relative.
    assert data.length_cm == pytest.approx(2.0 * math.pi * radius, rel=1e-4)
    assert not data.is_3d and data.out_of_plane_cm == 0.0
    assert data.source == path and data.units == "cm"
    assert not data.points.flags.writeable


def test_circle_npy_in_mm(tmp_path):
    path = tmp_path / "circle.npy"
    np.save(path, circle(25.0))  # 25 mm = 2.5 cm
    data = load_centerline(path, units="mm")
    assert data.length_cm == pytest.approx(2.0 * math.pi * 2.5, rel=1e-4)
    assert np.max(np.linalg.norm(data.points, axis=1)) == pytest.approx(2.5, rel=1e-12)


def test_units_in_metres_scale_points_and_radius(tmp_path):
    path = write_csv(
        tmp_path / "m.csv", [[0.0, 0.0, 0.002], [0.0, 0.1, 0.003]], ("x", "y", "radius")
    )
    data = load_centerline(path, units="m")
    np.testing.assert_allclose(data.points, [[0.0, 0.0], [0.0, 10.0]], rtol=1e-15)
    np.testing.assert_allclose(data.radius_cm, [0.2, 0.3], rtol=1e-15)


def tilted(points_2d, seed=3):
    """Rotate planar points into a tilted plane in 3-D and move them off the origin."""
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    flat = np.column_stack((points_2d, np.zeros(len(points_2d))))
    return flat @ q.T + np.array([3.0, -2.0, 7.0])


def test_tilted_planar_curve(tmp_path):
    t = np.linspace(0.0, 10.0, 400)
    spiral = np.column_stack((t * np.cos(t), t * np.sin(t))) * 0.3
    path = write_csv(tmp_path / "tilted.csv", tilted(spiral), ("x", "y", "z"))
    data = load_centerline(
        path, warn_above_cm=1e-6, units="cm", projection="best_fit_plane"
    )  # planar: must not warn
    assert data.is_3d
    assert data.out_of_plane_cm < 1e-9
    # The projection is a rigid motion of the original plane: all distances are kept.
    np.testing.assert_allclose(pairwise(data.points), pairwise(spiral), atol=1e-9)


def test_curve_in_a_horizontal_plane_keeps_its_xy(tmp_path):
    t = np.linspace(0.0, 3.0, 50)
    xyz = np.column_stack((t, np.sin(t), np.full_like(t, 4.0)))
    path = write_csv(tmp_path / "flat.csv", xyz, ("x", "y", "z"))
    data = load_centerline(path, units="cm", projection="best_fit_plane")
    np.testing.assert_allclose(data.points, xyz[:, :2], atol=1e-12)
    np.testing.assert_allclose(np.abs(data.plane_normal), [0.0, 0.0, 1.0], atol=1e-12)


def helix_expected_out_of_plane(radius, pitch, t):
    """Closed-form least-squares plane of the helix (R cos t, R sin t, c t), t in [-2π, 2π].

    Over two full turns the centroid is 0 and the covariance is
    var x = var y = R²/2, var z = (2π c)²/3, cov(y, z) = R c <t sin t> = -R c
    (∫ t sin t over [-2π, 2π] = -4π), other covariances 0. The normal is the
    eigenvector of the smallest eigenvalue of the (y, z) block, which is below
    var x; the largest distance is then brute-forced over the samples.
    """
    var_y, var_z, cov = radius**2 / 2, (2 * math.pi * pitch) ** 2 / 3, -radius * pitch
    lam = (var_y + var_z) / 2 - math.sqrt(((var_y - var_z) / 2) ** 2 + cov**2)
    assert lam < radius**2 / 2
    n = np.array([-cov, var_y - lam])  # (A - λI) n = 0, first row
    n /= np.linalg.norm(n)
    return np.max(np.abs(n[0] * radius * np.sin(t) + n[1] * pitch * t))


def test_helix_reports_its_out_of_plane_distance(tmp_path):
    radius, pitch, n = 1.0, 0.05, 20000
    h = 4 * math.pi / n
    t = -2 * math.pi + h * (np.arange(n) + 0.5)  # midpoints: the sample moments match
    helix = np.column_stack((radius * np.cos(t), radius * np.sin(t), pitch * t))
    path = tmp_path / "helix.npy"
    np.save(path, helix)
    expected = helix_expected_out_of_plane(radius, pitch, t)
    assert 0.2 < expected < 0.4  # sanity: a real out-of-plane excursion
    with pytest.warns(PlanarApproximationWarning, match=r"helix\.npy.*best-fit plane"):
        data = load_centerline(path, warn_above_cm=0.2, units="cm", projection="best_fit_plane")
    assert data.out_of_plane_cm == pytest.approx(expected, rel=1e-5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        quiet = load_centerline(path, warn_above_cm=1.0, units="cm", projection="best_fit_plane")
    assert quiet.out_of_plane_cm == pytest.approx(expected, rel=1e-5)


def test_projection_of_few_points():
    pts2, dist, _, normal = project_to_best_fit_plane([[0.0, 0.0, 0.0], [1.0, 2.0, 2.0]])
    assert dist == pytest.approx(0.0, abs=1e-15)
    assert np.linalg.norm(pts2[1] - pts2[0]) == pytest.approx(3.0)
    assert np.linalg.norm(normal) == pytest.approx(1.0)


def test_consecutive_duplicates_removed(tmp_path):
    rows = [[0, 0, 1], [0, 0, 1], [1, 0, 2], [1, 0, 2], [1, 0, 2], [2, 0, 3], [0, 0, 4]]
    data = load_centerline(write_csv(tmp_path / "dup.csv", rows, ("x", "y", "r")), units="cm")
    np.testing.assert_array_equal(data.points, [[0, 0], [1, 0], [2, 0], [0, 0]])
    np.testing.assert_array_equal(data.radius_cm, [1, 2, 3, 4])  # first of each run kept
    assert data.duplicates_removed == 3
    _, _, removed = remove_consecutive_duplicates(np.array([[0.0, 0.0], [1e-14, 0.0]]))
    assert removed == 1


def test_resampling_by_hand(tmp_path):
    # L shape, length 2: with spacing 0.5 the vertices are every 0.5 of arc length.
    rows = [[0.0, 0.0], [0.3, 0.0], [1.0, 0.0], [1.0, 1.0]]
    data = load_centerline(write_csv(tmp_path / "l.csv", rows), resample_spacing_cm=0.5, units="cm")
    np.testing.assert_allclose(
        data.points, [[0, 0], [0.5, 0], [1, 0], [1, 0.5], [1, 1]], atol=1e-15
    )
    assert data.resampled
    # Spacing 0.3 does not divide 2: the largest uniform spacing below it is 2/7.
    pts, _ = resample_uniform(np.array(rows), 0.3)
    assert pts.shape == (8, 2)
    np.testing.assert_allclose(np.linalg.norm(np.diff(pts[:4], axis=0), axis=1), 2 / 7)


def test_delimiters_comments_and_bom(tmp_path):
    text = "\ufeff# my vessel\n\n  x ; y ; radius\n0;0;0.1\n# a comment row\n0;1;0.1\n"
    semi = tmp_path / "semi.txt"
    semi.write_text(text, encoding="utf-8")
    data = load_centerline(semi, units="cm")
    np.testing.assert_array_equal(data.points, [[0, 0], [0, 1]])
    ws = tmp_path / "ws.tsv"
    ws.write_text("0\t0\n0\t2\n3 2\n")
    assert load_centerline(ws, units="cm").length_cm == pytest.approx(5.0)


def test_structured_npy(tmp_path):
    arr = np.zeros(3, dtype=[("X", "f8"), ("y", "f8"), ("radius", "f4")])
    arr["X"], arr["y"], arr["radius"] = [0, 3, 3], [0, 0, 4], [0.5, 0.5, 0.25]
    path = tmp_path / "s.npy"
    np.save(path, arr)
    data = load_centerline(path, units="cm")
    assert data.length_cm == pytest.approx(7.0)
    np.testing.assert_allclose(data.radius_cm, [0.5, 0.5, 0.25])


@pytest.mark.parametrize(
    "name, text, match",
    [
        ("empty.csv", "", "empty"),
        ("header_only.csv", "x,y\n", "no data rows"),
        ("unknown_col.csv", "x,y,w\n1,2,3\n", "unknown column 'w'"),
        ("dup_col.csv", "x,y,r,radius\n1,2,3,4\n", "duplicate column"),
        ("no_y.csv", "x,z\n1,2\n", "no 'y' column"),
        ("five.csv", "1,2,3,4,5\n", "5 columns without a header"),
        ("short_row.csv", "x,y\n1,2\n3\n", r"short_row\.csv:3: expected 2 values"),
        ("text_cell.csv", "x,y\n1,2\n3,abc\n", r"text_cell\.csv:3: column 'y': 'abc' is not a"),
        ("nan_cell.csv", "x,y\n1,2\nnan,4\n", "not finite"),
        ("neg_radius.csv", "x,y,radius\n0,0,1\n1,0,-1\n", "radius must be positive"),
        ("one_point.csv", "1,1\n1,1\n", "at least two distinct points"),
        ("single.csv", "1,1\n", "at least two distinct points"),
        ("vessel.vtp", "<VTKFile/>", "unsupported file type '.vtp'"),
    ],
)
def test_bad_text_files(tmp_path, name, text, match):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(CenterlineFileError, match=match) as info:
        load_centerline(path, units="cm")
    assert info.value.file == path
    assert name in str(info.value)
    again = pickle.loads(pickle.dumps(info.value))
    assert (str(again), again.file, again.line) == (str(info.value), path, info.value.line)


def test_missing_file_and_bad_binary(tmp_path):
    with pytest.raises(CenterlineFileError, match=r"nope\.csv: file not found"):
        load_centerline(tmp_path / "nope.csv", units="cm")
    binary = tmp_path / "bin.csv"
    binary.write_bytes(b"\xff\xfe\x00x")
    with pytest.raises(CenterlineFileError, match="not a UTF-8"):
        load_centerline(binary, units="cm")


@pytest.mark.parametrize(
    "array, match",
    [
        (np.zeros((2, 2, 2)), r"array of shape \(2, 2, 2\)"),
        (np.zeros((4, 5)), r"array of shape \(4, 5\)"),
        (np.array([[0, 0], [1, 1j]]), "expected real numbers"),
        (np.array([[0.0, 0.0], [np.inf, 1.0]]), "NaN or inf"),
        (np.array([[0, 0], [1, 1]], dtype=object), "cannot read"),
    ],
)
def test_bad_npy_files(tmp_path, array, match):
    path = tmp_path / "bad.npy"
    np.save(path, array, allow_pickle=True)
    with pytest.raises(CenterlineFileError, match=match):
        load_centerline(path, units="cm")


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(units="inch"), "units must be one of mm, cm, m"),
        (dict(resample_spacing_cm=0.0), "resample_spacing_cm must be a positive"),
        (dict(radius=[1.0]), "one value per point"),
    ],
)
def test_bad_processing_arguments(kwargs, match):
    with pytest.raises(CenterlineFileError, match=match):
        centerline_from_points([[0.0, 0.0], [1.0, 0.0]], **kwargs)


def test_loaded_centerline_is_a_branch(tmp_path):
    path = write_csv(tmp_path / "l.csv", [[0, 0, 1], [0, 2, 1], [1, 2, 2]], ("x", "y", "r"))
    data = load_centerline(path, units="cm")
    assert isinstance(data, Branch) and isinstance(data, LoadedCenterline)
    assert data.id == "main" and data.length_cm == pytest.approx(3.0)
    assert data == Branch("main", [[0, 0], [0, 2], [1, 2]], [1, 1, 2])
    vessel = Vessel.from_centerline("v", data)  # no conversion by hand
    assert vessel == Vessel.from_centerline("v", [[0, 0], [0, 2], [1, 2]], radius_cm=[1, 1, 2])
    again = pickle.loads(pickle.dumps(data))
    assert again == data and again.source == path and again.units == "cm"


def test_file_errors_are_catsim_errors(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("x,y\n0,0\n1,oops\n")
    with pytest.raises(CenterlineFileError) as info:
        load_centerline(path, units="cm")
    err = info.value
    assert isinstance(err, CatsimError)
    assert str(err) == f"{path}:3: column 'y': 'oops' is not a number"
    assert (err.file, err.line, err.reason) == (path, 3, "column 'y': 'oops' is not a number")
    bare = CenterlineFileError("no file here")
    assert str(bare) == "no file here" and bare.file is None and bare.line is None


def test_a_unit_is_required():
    with pytest.raises(TypeError, match="units"):
        load_centerline("any.csv")  # type: ignore[call-arg]


def test_3d_file_stays_3d_without_projection(tmp_path):
    # A helix: (cos t, sin t, 0.1 t); kept as read, in cm, with its planarity measured.
    t = np.linspace(0.0, 2 * math.pi, 200)
    xyz = np.column_stack((np.cos(t), np.sin(t), 0.1 * t))
    path = tmp_path / "helix.npy"
    np.save(path, xyz * 10.0)  # mm
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no projection: no planar warning
        data = load_centerline(path, units="mm", warn_above_cm=1e-6)
    assert data.is_3d and not data.projected and data.points.shape == (200, 3)
    np.testing.assert_allclose(data.points, xyz, rtol=1e-15)
    # Length of the helix chords against the closed form sqrt(1 + 0.01) * 2 pi.
    assert data.length_cm == pytest.approx(math.sqrt(1.01) * 2 * math.pi, rel=1e-4)
    assert data.out_of_plane_cm > 0.1


def test_resampling_a_3d_line_by_hand(tmp_path):
    path = write_csv(tmp_path / "l.csv", [[0, 0, 0], [0, 0, 1], [0, 2, 1]], ("x", "y", "z"))
    data = load_centerline(path, units="cm", resample_spacing_cm=0.5)
    expected = [[0, 0, 0], [0, 0, 0.5], [0, 0, 1], [0, 0.5, 1], [0, 1, 1], [0, 1.5, 1], [0, 2, 1]]
    np.testing.assert_allclose(data.points, expected, atol=1e-15)


def test_bad_projection_and_four_wide_points():
    with pytest.raises(CenterlineFileError, match="projection must be one of none, best_fit_plane"):
        centerline_from_points([[0, 0], [1, 1]], projection="flat")
    with pytest.raises(CenterlineFileError, match=r"shape \(N, 2\) \(x, y\) or \(N, 3\)"):
        centerline_from_points(np.zeros((3, 4)))
