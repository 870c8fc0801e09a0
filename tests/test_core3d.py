"""The 3D core geometry (method.md section 7): arc chain and Polyline3.

Expectations are closed forms and hand calculations written here, the planar core
(which the 3D core must reproduce on planar input) and brute force over every segment.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from catsim import _core
from catsim.testing import reference as ref

EI = 1e8 * math.pi * 0.004**4 / 4.0  # r = 0.4 cm, E = 1e8 Pa, in N m^2


def rotation(rng: np.random.Generator) -> np.ndarray:
    """A random rotation matrix (QR of a Gaussian matrix, det +1)."""
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q @ np.diag(np.sign(np.diag(r)))
    return q if np.linalg.det(q) > 0 else -q


def axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def planar_frame(theta: float) -> np.ndarray:
    """The embedding of a planar heading: columns e1 = (-sin, cos, 0), e2 = z, t = (cos, sin, 0)."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[-s, 0.0, c], [c, 0.0, s], [0.0, 1.0, 0.0]])


# --------------------------------------------------------------------------- arc chain


@pytest.mark.parametrize("psi", [0.0, 0.5, math.pi / 2, 2.0, math.pi, -1.0])
@pytest.mark.parametrize("moment", [-4.0, -0.3, 0.6, 5.0])
def test_one_section_tip_on_the_circle_of_radius_ei_over_m(psi: float, moment: float) -> None:
    rng = np.random.default_rng(abs(int(1000 * psi + 10 * moment)))
    length = 0.02
    chain = _core.ArcChain(np.array([length]), EI, np.array([psi]))
    frame = rotation(rng)
    base = rng.normal(size=3) * 0.01
    tip, tip_frame = chain.tip3(np.array([moment]), base, frame)
    t = frame[:, 2]
    b = math.cos(psi) * frame[:, 0] + math.sin(psi) * frame[:, 1]
    rho = EI / moment
    phi = length / rho
    # A circle of radius EI/M in the plane of t and b, centred at base + rho b.
    expected = base + rho * math.sin(phi) * t + rho * (1 - math.cos(phi)) * b
    np.testing.assert_allclose(tip, expected, rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(tip - (base + rho * b)), abs(rho), rtol=1e-12)
    np.testing.assert_allclose(tip_frame[:, 2], math.cos(phi) * t + math.sin(phi) * b, atol=1e-14)
    np.testing.assert_allclose(tip_frame.T @ tip_frame, np.eye(3), atol=1e-14)
    assert np.linalg.det(tip_frame) > 0


def test_zero_moment_is_straight_exactly() -> None:
    rng = np.random.default_rng(2)
    chain = _core.ArcChain(np.array([0.005, 0.015]), EI, np.array([0.7, -2.0]))
    frame = rotation(rng)
    base = np.array([0.01, 0.02, -0.03])
    tip, _ = chain.tip3(np.zeros(2), base, frame)
    first = base + 0.005 * frame[:, 2]
    assert np.array_equal(chain.points3(np.zeros(2), np.array([0.005]), base, frame)[0], first)
    np.testing.assert_allclose(tip, base + 0.02 * frame[:, 2], rtol=0, atol=1e-17)


def test_two_sections_zero_and_ninety_degrees_by_hand() -> None:
    # Base at the origin with frame e1 = x, e2 = y, t = z. Each section turns by
    # 90 degrees (M l / EI = pi/2, radius rho = 2 l / pi). Section 1 (psi = 0)
    # bends towards x: it ends at (rho, 0, rho), tangent x, e2 still y.
    # Section 2 (psi = 90) bends towards e2 = y: from (rho, 0, rho) it moves rho
    # along its tangent x and rho along y: tip (2 rho, rho, rho), tangent y.
    length = 0.01
    moment = EI * (math.pi / 2) / length
    rho = 2 * length / math.pi
    chain = _core.ArcChain(np.array([length, length]), EI, np.radians([0.0, 90.0]))
    tip, frame = chain.tip3(np.array([moment, moment]), np.zeros(3), np.eye(3))
    np.testing.assert_allclose(tip, [2 * rho, rho, rho], rtol=1e-12)
    np.testing.assert_allclose(frame[:, 2], [0.0, 1.0, 0.0], atol=1e-15)
    # The same by the paper's EI/M form in the NumPy reference.
    _, ref_tip, ref_frame = ref.reference_shape3(
        [length, length], EI, np.radians([0, 90]), [moment, moment], [0.01], np.zeros(3), np.eye(3)
    )
    np.testing.assert_allclose(ref_tip, tip, rtol=1e-12)
    np.testing.assert_allclose(ref_frame, frame, atol=1e-14)


@pytest.mark.parametrize("alpha", [0.2, -1.3, math.pi])
def test_base_roll_rotates_a_planar_shape_rigidly_about_the_base_tangent(alpha: float) -> None:
    rng = np.random.default_rng(7)
    chain = _core.ArcChain(np.full(3, 0.02 / 3), EI)
    moments = np.array([3.0, -2.0, 1.0])
    frame = rotation(rng)
    base = rng.normal(size=3) * 0.01
    s = np.linspace(0, 0.02, 41)
    flat = chain.points3(moments, s, base, frame)
    roll = np.array(
        [[math.cos(alpha), -math.sin(alpha), 0], [math.sin(alpha), math.cos(alpha), 0], [0, 0, 1]]
    )
    turned = chain.points3(moments, s, base, frame @ roll)
    expected = base + (flat - base) @ axis_angle(frame[:, 2], alpha).T
    np.testing.assert_allclose(turned, expected, rtol=0, atol=1e-16)


def test_planar_embedding_equals_the_2d_chain() -> None:
    rng = np.random.default_rng(11)
    for n in range(1, 6):
        lengths = rng.uniform(0.002, 0.01, n)
        flat = _core.ArcChain(lengths, EI)
        three = _core.ArcChain(lengths, EI, np.zeros(n))
        for _ in range(10):
            m = rng.uniform(-8, 8, n)
            theta = rng.uniform(-math.pi, math.pi)
            p0 = rng.normal(size=2) * 0.01
            s = np.linspace(0, lengths.sum(), 25)
            p2 = flat.points(m, s, p0, theta)
            p3 = three.points3(m, s, np.append(p0, 0.0), planar_frame(theta))
            np.testing.assert_allclose(p3[:, :2], p2, rtol=1e-12, atol=1e-17)
            assert np.all(p3[:, 2] == 0.0)
            tip2, h2 = flat.tip(m, p0, theta)
            tip3, f3 = three.tip3(m, np.append(p0, 0.0), planar_frame(theta))
            np.testing.assert_allclose(tip3[:2], tip2, rtol=1e-12)
            np.testing.assert_allclose(f3, planar_frame(h2), atol=1e-12)


def test_shape_matches_the_numpy_reference_on_random_3d_chains() -> None:
    rng = np.random.default_rng(12)
    for n in range(1, 5):
        lengths = rng.uniform(0.003, 0.01, n)
        psi = rng.uniform(-math.pi, math.pi, n)
        chain = _core.ArcChain(lengths, EI, psi)
        m = rng.uniform(-6, 6, n)
        frame, base = rotation(rng), rng.normal(size=3) * 0.01
        s = np.linspace(0.0, lengths.sum(), 17)
        pts, tip, tip_frame = ref.reference_shape3(lengths, EI, psi, m, s, base, frame)
        np.testing.assert_allclose(chain.points3(m, s, base, frame), pts, rtol=0, atol=1e-14)
        core_tip, core_frame = chain.tip3(m, base, frame)
        np.testing.assert_allclose(core_tip, tip, rtol=0, atol=1e-14)
        np.testing.assert_allclose(core_frame, tip_frame, atol=1e-12)
        frames = chain.frames3(m, s, base, frame)
        assert frames.shape == (17, 3, 3)
        np.testing.assert_allclose(frames[-1], tip_frame, atol=1e-12)


def test_arc_chain_bad_bending_directions() -> None:
    with pytest.raises(ValueError, match="bending_directions must have 2 entries, got shape"):
        _core.ArcChain(np.array([0.01, 0.01]), EI, np.zeros(3))
    with pytest.raises(ValueError, match="bending_directions contains a non-finite value"):
        _core.ArcChain(np.array([0.01, 0.01]), EI, np.array([0.0, np.nan]))
    chain = _core.ArcChain(np.array([0.01]), EI)
    with pytest.raises(ValueError, match="base_frame must be a rotation matrix"):
        chain.tip3(np.zeros(1), np.zeros(3), np.diag([1.0, 1.0, 2.0]))
    with pytest.raises(ValueError, match="determinant is negative"):
        chain.tip3(np.zeros(1), np.zeros(3), np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match=r"base_frame must have shape \(3, 3\)"):
        chain.tip3(np.zeros(1), np.zeros(3), np.eye(4)[:2, :3].copy())
    with pytest.raises(ValueError, match="base_point must have 3 entries"):
        chain.tip3(np.zeros(1), np.zeros(2), np.eye(3))


# --------------------------------------------------------------------------- Polyline3


def test_planar_polyline_keeps_e2_the_plane_normal() -> None:
    rng = np.random.default_rng(3)
    xy = np.cumsum(rng.normal(size=(30, 2)) * 0.003, axis=0)
    in_z0 = _core.Polyline3(np.column_stack([xy, np.zeros(30)]))
    frames = in_z0.frames_at(in_z0.arc_lengths[:-1] + 1e-7)
    assert np.all(frames[:, :, 1] == [0.0, 0.0, 1.0]) or np.allclose(
        frames[:, :, 1], [0, 0, 1], rtol=0, atol=1e-15
    )
    # The 2D embedding at every segment: e1 = left normal of the tangent.
    t = frames[:, :, 2]
    np.testing.assert_allclose(
        frames[:, :, 0], np.column_stack([-t[:, 1], t[:, 0], 0 * t[:, 0]]), atol=1e-15
    )
    # The same polyline in a tilted plane: e2 = that plane's normal throughout.
    rot = rotation(rng)
    tilted = np.column_stack([xy, np.zeros(30)]) @ rot.T
    e1_start = rot @ np.array([-(xy[1] - xy[0])[1], (xy[1] - xy[0])[0], 0.0])
    path = _core.Polyline3(tilted, e1_start)
    e2 = path.frames_at(path.arc_lengths[:-1] + 1e-7)[:, :, 1]
    np.testing.assert_allclose(e2, np.tile(rot[:, 2], (29, 1)), atol=1e-13)


def _helix(a: float, c: float, per_turn: int, turns: float) -> np.ndarray:
    phi = np.arange(int(per_turn * turns) + 1) * (2 * math.pi / per_turn)
    return np.column_stack([a * np.cos(phi), a * np.sin(phi), c * phi])


def _helix_twist_error(a: float, c: float, per_turn: int, turns: float) -> float:
    """Largest angle between the polyline's transported e1 and the smooth helix's
    rotation-minimising e1 (Frenet normal N turned by theta(s) = theta0 - tau s,
    tau = c / (a^2 + c^2)), at the segments' midpoints."""
    v = _helix(a, c, per_turn, turns)
    path = _core.Polyline3(v, np.array([-1.0, 0.0, 0.0]))
    w = math.hypot(a, c)
    mid_phi = (np.arange(len(v) - 1) + 0.5) * (2 * math.pi / per_turn)
    frames = path.frames_at((path.arc_lengths[:-1] + path.arc_lengths[1:]) / 2)
    normal = np.column_stack([-np.cos(mid_phi), -np.sin(mid_phi), 0 * mid_phi])
    tangent = np.column_stack([-a * np.sin(mid_phi), a * np.cos(mid_phi), c + 0 * mid_phi]) / w
    binormal = np.cross(tangent, normal)
    e1 = frames[:, :, 0]
    angle = np.arctan2(np.einsum("ij,ij->i", e1, binormal), np.einsum("ij,ij->i", e1, normal))
    tau = c / w**2
    expected = angle[0] - tau * w * (mid_phi - mid_phi[0])
    return float(np.max(np.abs(np.angle(np.exp(1j * (angle - expected))))))


def test_helix_transported_frame_converges_to_the_rotation_minimising_twist() -> None:
    # The smooth helix's rotation-minimising frame turns against the Frenet frame
    # by -tau per unit length; the polyline's transported frame converges to it
    # (second order in the sampling step) as the sampling refines.
    a, c = 0.01, 0.004
    errors = [_helix_twist_error(a, c, m, 3.0) for m in (50, 100, 200, 400)]
    assert errors[-1] < 1e-3
    for coarse, fine in itertools.pairwise(errors):
        assert 3.0 < coarse / fine < 5.0  # ~4: second order
    # And the total twist over three turns is the closed form -tau * 3 * 2 pi w
    # (about -2.2 rad here), not zero: the test is not vacuous.
    assert abs(c / math.hypot(a, c) * 6 * math.pi) > 2.0


def test_polyline3_rejects_reversal_and_zero_length_naming_the_vertex() -> None:
    with pytest.raises(ValueError, match="reverses at vertex 2"):
        _core.Polyline3(np.array([[0, 0, 0], [0, 0, 1.0], [0, 1, 1.0], [0, 0.5, 1.0]]))
    with pytest.raises(ValueError, match="vertices 1 and 2 coincide"):
        _core.Polyline3(np.array([[0, 0, 0], [0, 0, 1.0], [0, 0, 1.0]]))
    with pytest.raises(ValueError, match="vertices must have 3 columns, got shape"):
        _core.Polyline3(np.zeros((3, 4)))
    with pytest.raises(ValueError, match="vertices contains a non-finite value"):
        _core.Polyline3(np.array([[0, 0, 0], [0, 0, np.nan]]))
    with pytest.raises(ValueError, match="reference_normal is parallel to the first tangent"):
        _core.Polyline3(np.array([[0, 0, 0], [0, 0, 1.0]]), np.array([0, 0, 2.0]))
    with pytest.raises(TypeError, match=r"vertices must be a numpy\.ndarray"):
        _core.Polyline3([[0, 0, 0], [0, 0, 1.0]])


def test_polyline3_arc_length_queries() -> None:
    v = np.array([[0, 0, 0], [0.03, 0, 0.04], [0.03, 0.05, 0.04]])  # segments of 5 cm each
    p = _core.Polyline3(v)
    np.testing.assert_allclose(p.arc_lengths, [0, 0.05, 0.10])
    np.testing.assert_allclose(
        p.points_at(np.array([0.025, 0.075, 0.11])),
        [[0.015, 0, 0.02], [0.03, 0.025, 0.04], [0.03, 0.06, 0.04]],
    )
    np.testing.assert_allclose(p.tangents_at(np.array([0.05, 0.06])), [[0.6, 0, 0.8], [0, 1, 0]])
    np.testing.assert_allclose(p.nearest_arc_length(np.array([[0.03, 0.02, 0.05]]), 1.0), [0.07])


def _random_path(rng: np.random.Generator, n: int, step: float) -> np.ndarray:
    d = np.array([0.0, 0.0, 1.0])
    pts = [np.zeros(3)]
    for _ in range(n - 1):
        d = d + 0.3 * rng.normal(size=3)
        d /= np.linalg.norm(d)
        pts.append(pts[-1] + step * rng.uniform(0.5, 1.5) * d)
    return np.array(pts)


def _brute_nearest(
    v: np.ndarray, points: np.ndarray, s_max: float
) -> tuple[np.ndarray, np.ndarray]:
    seg = np.linalg.norm(np.diff(v, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    usable = np.clip(s_max - arc[:-1], 0.0, seg)
    keep = np.concatenate([[True], arc[1:-1] < s_max])  # segments starting before s_max
    a, d, usable, start = (
        v[:-1][keep],
        (np.diff(v, axis=0) / seg[:, None])[keep],
        usable[keep],
        arc[:-1][keep],
    )
    rel = points[:, None, :] - a[None]
    t = np.clip(np.einsum("kij,ij->ki", rel, d), 0.0, usable)
    dist = np.linalg.norm(rel - t[..., None] * d, axis=2)
    i = dist.argmin(axis=1)
    rows = np.arange(len(points))
    return dist[rows, i], start[i] + t[rows, i]


@pytest.mark.parametrize("n_vertices", [5, 17, 300, 10_001])
def test_polyline3_distances_match_brute_force(n_vertices: int) -> None:
    rng = np.random.default_rng(n_vertices)
    v = _random_path(rng, n_vertices, 0.16 / n_vertices if n_vertices > 1000 else 0.004)
    path = _core.Polyline3(v)
    for _ in range(8):
        s_max = rng.uniform(0, path.length * 1.1)
        near = path.points_at(rng.uniform(0, path.length, 60)) + rng.normal(size=(60, 3)) * 0.002
        far = rng.normal(size=(20, 3)) * 0.05
        q = np.vstack([near, far])
        dist, arc = _brute_nearest(v, q, s_max)
        np.testing.assert_allclose(path.distance(q, s_max), dist, rtol=1e-12, atol=1e-18)
        np.testing.assert_allclose(path.nearest_arc_length(q, s_max), arc, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(ref.reference_prefix_distance3(v, q, s_max), dist, rtol=1e-12)


def test_planar_polyline3_distances_equal_the_2d_ones_bit_for_bit() -> None:
    # In the plane z = 0 the 3D polyline answers through the planar index: the same
    # numbers; off the plane, the 3D hierarchy: the brute force's.
    rng = np.random.default_rng(5)
    xy = _random_path(rng, 2001, 0.0001)[:, :2]
    xy = xy[np.concatenate([[True], np.any(np.diff(xy, axis=0) != 0, axis=1)])]
    flat = _core.Polyline(xy)
    three = _core.Polyline3(np.column_stack([xy, np.zeros(len(xy))]))
    assert three.is_planar_z
    q = np.column_stack(
        [
            flat.points_at(rng.uniform(0, flat.length, 200)) + rng.normal(size=(200, 2)) * 1e-3,
            np.zeros(200),
        ]
    )
    for s_max in (0.3 * flat.length, flat.length):
        assert np.array_equal(three.distance(q, s_max), flat.distance(q[:, :2].copy(), s_max))
        lifted = q + np.array([0.0, 0.0, 1e-3])
        dist, _ = _brute_nearest(three.vertices, lifted, s_max)
        np.testing.assert_allclose(three.distance(lifted, s_max), dist, rtol=1e-12)


def _rotated_dense_tree() -> np.ndarray:
    """The tree_a-like branch of test_core3d_evaluator, resampled to ~10^4 vertices,
    bent out of its plane (z = 2 x^2 / cm, up to about 0.5 mm: so that no plane
    holds it and the tube certificate answers, not the planar index) and rotated."""
    theta, length = math.pi / 2, 0.04
    corners = [np.array([0.0, -0.02, 0.0]), np.zeros(3)]
    corners.append(corners[-1] + length * np.array([math.cos(theta), math.sin(theta), 0.0]))
    for choice in "01101":
        theta, length = (
            (theta + 5 * math.pi / 12, 0.75 * length)
            if choice == "0"
            else (theta - math.pi / 6, 0.8 * length)
        )
        corners.append(corners[-1] + length * np.array([math.cos(theta), math.sin(theta), 0.0]))
    pts = [corners[0]]
    for a, b in itertools.pairwise(corners):
        k = max(1, round(np.linalg.norm(b - a) / 0.16 * 10_000))
        pts.extend(a + (b - a) * (np.arange(1, k + 1) / k)[:, None])
    pts = np.array(pts)
    pts[:, 2] = 2.0 * pts[:, 0] ** 2
    return pts @ axis_angle(np.array([1.0, 2.0, 3.0]) / math.sqrt(14), 0.9).T


@pytest.mark.parametrize("shape", ["helix", "tree"])
def test_dense_3d_distances_are_the_same_in_both_distance_modes(shape: str) -> None:
    # The tube certificate (default mode) and the hierarchy alone give the same
    # numbers, and both the brute force's; runs of nearby points as catheter bodies.
    rng = np.random.default_rng(21)
    if shape == "helix":
        phi = np.linspace(0, 4 * math.pi, 8000)
        v = np.column_stack([0.02 * np.cos(phi), 0.02 * np.sin(phi), 0.01 * phi])
    else:
        v = _rotated_dense_tree()
    path = _core.Polyline3(v)
    assert not path.is_planar
    s0 = rng.uniform(0, path.length - 0.02, 12)
    body = path.points_at((s0[:, None] + np.linspace(0, 0.02, 25)).ravel())
    q = body + rng.normal(size=body.shape) * rng.choice([1e-4, 1e-3, 5e-3], size=(len(body), 1))
    assert _core.distance_mode() == "certified"
    for s_max in (0.5 * path.length, path.length):
        certified = path.distance(q, s_max)
        _core.set_distance_mode("hierarchy")
        try:
            hierarchy = path.distance(q, s_max)
        finally:
            _core.set_distance_mode("certified")
        assert np.array_equal(certified, hierarchy)
        dist, _ = _brute_nearest(v, q, s_max)
        np.testing.assert_allclose(certified, dist, rtol=1e-12, atol=1e-18)
