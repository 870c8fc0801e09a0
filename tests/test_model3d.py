"""The 3D model API in scenario units (method.md section 7): bending directions,
3D catheter shapes, 3D centerlines and StepModel3."""

from __future__ import annotations

import math

import numpy as np
import pytest

from catsim import Catheter, Centerline
from catsim.model import StepModel, StepModel3, bending_directions, needs_3d


def test_bending_direction_patterns() -> None:
    assert bending_directions("planar", 3) == (0.0, 0.0, 0.0)
    assert bending_directions("alternating", 5) == (0.0, 90.0, 0.0, 90.0, 0.0)
    assert bending_directions("helical", 6) == (0.0, 90.0, 180.0, 270.0, 0.0, 90.0)
    assert bending_directions([10, -20.5], 2) == (10.0, -20.5)
    with pytest.raises(
        ValueError, match=r"unknown bending pattern 'helicall'; did you mean 'helical'"
    ):
        bending_directions("helicall", 3)
    with pytest.raises(
        ValueError, match=r"bending_directions_deg: one direction per .* \(3\), got 2"
    ):
        bending_directions([0, 90], 3)
    with pytest.raises(ValueError, match="n must be an integer from 1"):
        bending_directions("planar", 0)


def test_catheter_bending_directions_checked_and_kept() -> None:
    cat = Catheter(2.0, 0.4, 1e8, 3, bending_directions_deg=[0, 90, 0])
    assert cat.bending_directions_deg == (0.0, 90.0, 0.0)
    assert not cat.is_planar
    np.testing.assert_allclose(cat.core_chain.bending_directions, [0, math.pi / 2, 0])
    assert "bending_directions_deg=[0.0, 90.0, 0.0]" in repr(cat)
    planar = Catheter(2.0, 0.4, 1e8, 3)
    assert planar.is_planar and planar.bending_directions_deg == (0.0, 0.0, 0.0)
    assert "bending" not in repr(planar)
    with pytest.raises(
        ValueError, match=r"bending_directions_deg: one direction per actuator section \(3\), got 2"
    ):
        Catheter(2.0, 0.4, 1e8, 3, bending_directions_deg=[0, 90])
    with pytest.raises(ValueError, match="bending_directions_deg contains NaN"):
        Catheter(2.0, 0.4, 1e8, 2, bending_directions_deg=[0, float("nan")])
    with pytest.raises(TypeError, match="bending_directions_deg must be an array of numbers"):
        Catheter(2.0, 0.4, 1e8, 2, bending_directions_deg=["0", "90"])


def test_two_sections_zero_and_ninety_in_cm_by_hand() -> None:
    # Each 1 cm section turns by 90 degrees: M = EI (pi/2) / 0.01 m; radius
    # rho = 2 / pi cm. From base (1, 2, 3) cm with e1 = x, e2 = y, t = z the tip is
    # base + (2 rho, rho, rho) (see tests/test_core3d.py for the derivation).
    cat = Catheter(2.0, 0.4, 1e8, 2, bending_directions_deg=[0, 90])
    moment = cat.bending_stiffness * (math.pi / 2) / 0.01
    rho = 2 / math.pi
    tip, frame = cat.tip([moment, moment], base=(1.0, 2.0, 3.0), frame=np.eye(3))
    np.testing.assert_allclose(tip, [1 + 2 * rho, 2 + rho, 3 + rho], rtol=1e-12)
    np.testing.assert_allclose(frame[:, 2], [0, 1, 0], atol=1e-14)
    shape = cat.shape([moment, moment], s=[0.0, 1.0, 2.0], base=(1.0, 2.0, 3.0), frame=np.eye(3))
    np.testing.assert_allclose(shape, [[1, 2, 3], [1 + rho, 2, 3 + rho], tip], rtol=1e-12)
    # A record's frame: 9 floats, row by row.
    flat = cat.tip([moment, moment], base=(1.0, 2.0, 3.0), frame=tuple(np.eye(3).ravel()))[0]
    assert np.array_equal(flat, tip)
    frames = cat.frames([moment, moment], s=[2.0], base=(1.0, 2.0, 3.0), frame=np.eye(3))
    np.testing.assert_allclose(frames[0], frame, atol=1e-14)


def test_planar_catheter_in_3d_equals_its_2d_shape() -> None:
    cat = Catheter(2.0, 0.4, 1e8, 3)
    m = [1.0, -2.0, 0.5]
    flat = cat.shape(m, base=(0.3, -0.2), heading=0.7)
    three = cat.shape(m, base=(0.3, -0.2, 0.0), heading=0.7)
    np.testing.assert_allclose(three[:, :2], flat, rtol=1e-12, atol=1e-15)
    assert np.all(three[:, 2] == 0.0)
    tip2, heading = cat.tip(m, base=(0.3, -0.2), heading=0.7)
    tip3, frame = cat.tip(m, base=(0.3, -0.2, 0.0), heading=0.7)
    np.testing.assert_allclose(tip3[:2], tip2, rtol=1e-12)
    np.testing.assert_allclose(frame[:, 2], [math.cos(heading), math.sin(heading), 0], atol=1e-12)


def test_catheter_3d_pose_errors_name_the_field() -> None:
    bent = Catheter(2.0, 0.4, 1e8, 2, bending_directions_deg=[0, 90])
    with pytest.raises(ValueError, match=r"bends out of the plane .* give a 3D base"):
        bent.shape([0.0, 0.0], base=(0.0, 0.0))
    with pytest.raises(ValueError, match="a base frame needs a 3D base point"):
        bent.tip([0.0, 0.0], base=(0.0, 0.0), frame=np.eye(3))
    with pytest.raises(ValueError, match=r"base must have shape \(2,\) or \(3,\), got \(4,\)"):
        bent.tip([0.0, 0.0], base=(0.0, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="frame must be a rotation matrix"):
        bent.tip([0.0, 0.0], base=(0.0, 0.0, 0.0), frame=np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match=r"frame must have shape \(3, 3\)"):
        bent.tip([0.0, 0.0], base=(0.0, 0.0, 0.0), frame=np.eye(2))
    with pytest.raises(ValueError, match="frame contains NaN"):
        bent.tip([0.0, 0.0], base=(0.0, 0.0, 0.0), frame=np.full((3, 3), np.nan))
    with pytest.raises(ValueError, match=r"moments must have shape \(2,\)"):
        bent.tip([0.0], base=(0.0, 0.0, 0.0), frame=np.eye(3))


def test_centerline_in_3d() -> None:
    pts = [[0.0, 0.0, 0.0], [3.0, 0.0, 4.0], [3.0, 5.0, 4.0]]
    line = Centerline(pts)
    assert line.dim == 3 and line.as_3d() is line
    assert line.length == pytest.approx(10.0, rel=1e-14)
    np.testing.assert_allclose(line.point(7.5), [3.0, 2.5, 4.0])
    assert line.point([1.0, 2.0]).shape == (2, 3)
    np.testing.assert_allclose(line.tangent(2.0), [0.6, 0.0, 0.8])
    np.testing.assert_allclose(line.distance([[3.0, 2.0, 5.0]]), [1.0])
    np.testing.assert_allclose(line.nearest_arc_length([[3.0, 2.0, 5.0]]), [7.0])
    frames = line.frame([1.0, 6.0])
    assert frames.shape == (2, 3, 3)
    np.testing.assert_allclose(frames[:, :, 2], [[0.6, 0, 0.8], [0, 1, 0]], atol=1e-15)
    assert "3D" in repr(line)
    # The extended path starts with the centerline's frame: the same frames on it.
    ext = line.with_access(2.0)
    assert line.with_access(2.0) is ext
    np.testing.assert_allclose(ext.frame([3.0, 8.0]), frames, atol=1e-14)
    np.testing.assert_allclose(ext.point(0.0), [-1.2, 0.0, -1.6])
    given = Centerline(pts, reference_normal=[0.0, 1.0, 0.0])
    np.testing.assert_allclose(given.frame(0.5)[:, 0], [0.0, 1.0, 0.0], atol=1e-15)


def test_2d_centerline_as_3d_and_frames() -> None:
    line = Centerline([[0.0, 0.0], [0.0, 3.0], [4.0, 3.0]])
    assert line.dim == 2 and line.point(1.0).shape == (2,)
    lifted = line.as_3d()
    assert lifted is line.as_3d() and lifted.dim == 3
    np.testing.assert_allclose(lifted.points[:, 2], 0.0)
    # The 2D embedding: e1 = left normal, e2 = z.
    np.testing.assert_allclose(lifted.frame(1.0), [[-1, 0, 0], [0, 0, 1], [0, 1, 0]], atol=1e-15)
    np.testing.assert_allclose(lifted.frame(5.0), [[0, 0, 1], [1, 0, 0], [0, 1, 0]], atol=1e-15)
    with pytest.raises(ValueError, match=r"frame\(\) needs a 3D centerline"):
        line.frame(1.0)
    with pytest.raises(ValueError, match="reference_normal applies to 3D centerlines"):
        Centerline([[0.0, 0.0], [0.0, 3.0]], reference_normal=[1.0, 0.0, 0.0])


@pytest.mark.parametrize(
    ("points", "error", "message"),
    [
        (
            np.zeros((4, 4)),
            ValueError,
            r"points must have shape \(N, 2\) or \(N, 3\), got \(4, 4\)",
        ),
        ([[0, 0, 0], [0, 0, float("nan")]], ValueError, "points contains NaN"),
        ([[0, 0, 0], [1, 0, 0], [1, 0, 0]], ValueError, "points 1 and 2 coincide"),
        (
            [[0, 0, 0], [1, 0, 0], [2, 0, 0], [1.5, 0, 0]],
            ValueError,
            "points: the path reverses at vertex 2",
        ),
        ([[0, 0, 0]], ValueError, "at least 2 points"),
        ([["a", "b", "c"], [1, 2, 3]], TypeError, "points must be an array of numbers"),
    ],
)
def test_centerline_bad_input(points: object, error: type, message: str) -> None:
    with pytest.raises(error, match=message):
        Centerline(points)  # type: ignore[arg-type]


def test_centerline_reference_normal_errors() -> None:
    with pytest.raises(ValueError, match=r"reference_normal must have shape \(3,\)"):
        Centerline([[0, 0, 0], [1, 0, 0]], reference_normal=[0, 1])
    with pytest.raises(ValueError, match="reference_normal is parallel to the first tangent"):
        Centerline([[0, 0, 0], [1, 0, 0]], reference_normal=[2, 0, 0])


def test_needs_3d() -> None:
    flat = Centerline([[0.0, 0.0], [0.0, 3.0]])
    space = flat.as_3d()
    planar = Catheter(2.0, 0.4, 1e8, 2)
    bent = Catheter(2.0, 0.4, 1e8, 2, bending_directions_deg=[0, 90])
    assert not needs_3d(planar, flat, False)
    assert needs_3d(planar, space, False)
    assert needs_3d(bent, flat, False)
    assert needs_3d(planar, flat, True)


def test_step_model3_equals_step_model_on_planar_input() -> None:
    rng = np.random.default_rng(4)
    line = Centerline([[0.0, 0.0], [0.0, 4.0], [-2.0, 6.0], [-2.0, 9.0]])
    cat = Catheter(2.0, 0.4, 1e8, 2)
    path = line.with_access(cat.length)
    flat = StepModel(cat, path, 1.0, "rail")
    three = StepModel3(cat, path, 1.0, "rail", roll=True)
    assert (three.n_variables, three.roll) == (4, True)
    samples = (np.arange(100) + 0.5) * cat.length / 100
    base = np.array([0.0, 0.5])
    u = np.column_stack([rng.uniform(-3, 3, (50, 2)), rng.uniform(0.1, 0.4, 50), np.zeros(50)])
    a = flat.evaluate(np.zeros(2), 2.5, base, math.pi / 2, 4.7, samples, u[:, :3])
    frame = path.as_3d().frame(2.5)
    b = three.evaluate(np.zeros(2), 2.5, 0.0, np.append(base, 0.0), frame, 4.7, samples, u)
    for key in a:
        np.testing.assert_allclose(b[key], a[key], rtol=1e-12, err_msg=key)
    point, new_frame = three.base_after(
        np.zeros(2), 2.5, 0.0, np.append(base, 0.0), frame, 0.3, 0.2, 4.7
    )
    p2, h2 = flat.base_after(np.zeros(2), 2.5, base, math.pi / 2, 0.3, 4.7)
    np.testing.assert_allclose(point[:2], p2, rtol=1e-12)
    c, s = math.cos(0.2), math.sin(0.2)
    e1, e2 = np.array([-math.sin(h2), math.cos(h2), 0.0]), np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(new_frame[:, 0], c * e1 + s * e2, atol=1e-12)
    with pytest.raises(ValueError, match=r"actions must have shape \(K, 4\), got \(50, 3\)"):
        three.evaluate(np.zeros(2), 2.5, 0.0, np.append(base, 0.0), frame, 4.7, samples, u[:, :3])
    with pytest.raises(TypeError, match="roll must be True or False"):
        StepModel3(cat, path, 1.0, "rail", roll=1)  # type: ignore[arg-type]
