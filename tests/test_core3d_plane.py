"""Planar paths in a tilted plane (cpp/src/centerline3.cpp, "planar paths").

A Polyline3 whose vertices lie in one plane, any plane, gets at load the rigid
rotation that takes the plane to z = 0, and answers distances through the planar
index: sqrt(d2(q_x, q_y)^2 + q_z^2) with q the rotated query point. Distances are
invariant under the rotation; these tests check the values against a brute force in
3D (every segment, NumPy) for random rotations, on dense and short paths, points in
and off the plane, and every prefix; that the evaluator on such a path gives the 2D
evaluator's numbers, wall term included; and that a path off its plane by more than
the tolerance takes the 3D way.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from catsim import _core
from test_core3d_evaluator import EI, L_CAT, lift, rotation, tree_branch
from test_core3d_evaluator import dense as resampled

KEYS = ("objective", "d_tip", "d_body_mean", "d_body_max")


def curved(n: int) -> np.ndarray:
    """Access segment + a smooth S of two 3 cm arcs, n vertices on the arcs."""
    a = np.linspace(0.0, math.pi / 2, n // 2)
    first = np.column_stack([0.03 * (np.cos(a) - 1.0), 0.03 * np.sin(a)])
    second = np.column_stack([-0.06 + 0.03 * np.cos(a[::-1]), 0.06 - 0.03 * np.sin(a[::-1])])
    return np.vstack([[0.0, -L_CAT], first, second[1:]])


GEOMETRIES = {
    "tree": tree_branch,
    "dense tree": lambda: resampled(tree_branch(), 10_001),
    "curved": lambda: curved(4000),
}


def brute_distance(v: np.ndarray, points: np.ndarray, s_max: float) -> np.ndarray:
    """Distance from each point to the prefix [0, s_max] of the 3D polyline v."""
    seg = np.linalg.norm(np.diff(v, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    keep = np.concatenate([[True], arc[1:-1] < s_max])
    a = v[:-1][keep]
    d = (np.diff(v, axis=0) / seg[:, None])[keep]
    usable = np.clip(s_max - arc[:-1], 0.0, seg)[keep]
    best = np.full(len(points), np.inf)
    for chunk in range(0, len(a), 2000):  # bounded memory on dense paths
        sl = slice(chunk, chunk + 2000)
        rel = points[:, None, :] - a[None, sl]
        t = np.clip(np.einsum("kij,ij->ki", rel, d[sl]), 0.0, usable[sl])
        dist = np.linalg.norm(rel - t[..., None] * d[sl], axis=2)
        best = np.minimum(best, dist.min(axis=1))
    return best


def queries(rng: np.random.Generator, path: _core.Polyline3, n: int) -> np.ndarray:
    """Catheter-like runs near the path (in and off its plane) and points far from it."""
    s0 = rng.uniform(0.0, path.length, n // 20)
    near = path.points_at((s0[:, None] + np.linspace(0.0, 0.02, 16)).ravel())
    near = near + rng.normal(size=near.shape) * rng.choice([1e-5, 1e-3, 5e-3], (len(near), 1))
    far = rng.normal(size=(n // 10, 3)) * 0.05
    return np.vstack([near, far])


@pytest.mark.parametrize("geometry", sorted(GEOMETRIES))
def test_a_path_in_a_tilted_plane_gives_the_brute_force_distances(geometry: str) -> None:
    rng = np.random.default_rng(len(geometry))
    v2 = GEOMETRIES[geometry]()
    for _ in range(4):
        rot, shift = rotation(rng), rng.normal(size=3) * 0.05
        v = lift(v2) @ rot.T + shift
        path = _core.Polyline3(v)
        assert path.is_planar and not path.is_planar_z
        r = path.plane_rotation
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-14)
        assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-14)
        # Its normal is the rotated z axis (up to sign), its origin on the plane.
        assert abs(r[2] @ rot[:, 2]) == pytest.approx(1.0, abs=1e-12)
        assert abs((path.plane_origin - shift) @ rot[:, 2]) < 1e-15
        extent = np.linalg.norm(v.max(axis=0) - v.min(axis=0))
        assert 0.0 <= path.plane_deviation <= 1e-12 * extent
        q = queries(rng, path, 400)
        for s_max in (0.0, 0.37 * path.length, path.length, 2.0 * path.length):
            want = brute_distance(v, q, s_max)
            # 1e-12 relative, and a floor of a few ulps of the 0.1 m coordinates.
            np.testing.assert_allclose(path.distance(q, s_max), want, rtol=1e-12, atol=1e-16)


def test_the_exact_plane_z_const_keeps_the_planar_values_to_the_bit() -> None:
    v2 = resampled(tree_branch(), 3001)
    flat = _core.Polyline(v2)
    path = _core.Polyline3(np.column_stack([v2, np.full(len(v2), 0.25)]))
    assert path.is_planar and path.is_planar_z and path.plane_deviation == 0.0
    np.testing.assert_array_equal(path.plane_rotation, np.eye(3))
    np.testing.assert_array_equal(path.plane_origin, [0.0, 0.0, 0.25])
    rng = np.random.default_rng(3)
    xy = flat.points_at(rng.uniform(0, flat.length, 300)) + rng.normal(size=(300, 2)) * 1e-3
    q = np.column_stack([xy, np.full(300, 0.25)])
    assert np.array_equal(path.distance(q, flat.length), flat.distance(xy, flat.length))


def test_a_path_off_its_plane_beyond_the_tolerance_takes_the_3d_way() -> None:
    rng = np.random.default_rng(8)
    v2 = resampled(tree_branch(), 2001)
    rot = rotation(rng)
    base = lift(v2)
    extent = np.linalg.norm(v2.max(axis=0) - v2.min(axis=0))
    # One vertex lifted by 1e-9 of the extent out of the plane: not planar, and
    # its distances still the brute force's (the 3D index).
    bumped = base.copy()
    bumped[1000, 2] = 1e-9 * extent
    path = _core.Polyline3(bumped @ rot.T)
    assert not path.is_planar
    q = queries(rng, path, 200)
    want = brute_distance(bumped @ rot.T, q, path.length)
    np.testing.assert_allclose(path.distance(q, path.length), want, rtol=1e-12, atol=1e-18)
    # Lifted by 1e-14 of the extent: within the tolerance, planar; the distances
    # differ from the exact ones by at most that (the proof's bound h) + rounding.
    bumped[1000, 2] = 1e-14 * extent
    path = _core.Polyline3(bumped @ rot.T)
    assert path.is_planar and 0.0 < path.plane_deviation <= 1e-12 * extent
    want = brute_distance(bumped @ rot.T, q, path.length)
    got = path.distance(q, path.length)
    assert np.max(np.abs(got - want)) <= path.plane_deviation + 1e-16


def test_the_evaluator_on_a_tilted_plane_gives_the_2d_numbers_with_the_wall() -> None:
    # The 2D evaluator with radii (lumen clearance) against the 3D one on the same
    # dense path rotated rigidly: every key, wall_excess included, to 1e-11 m.
    rng = np.random.default_rng(12)
    v2 = curved(800)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(v2, axis=0), axis=1))])
    radii = 0.004 - 0.01 * s + 0.001 * np.sin(40 * s) ** 2
    n = 2
    chain = _core.ArcChain(np.full(n, L_CAT / n), EI)
    path2 = _core.Polyline(v2, radii)
    e2 = _core.StepEvaluator(chain, path2, 1.0, "rail", wall_offset=0.001)
    samples = (np.arange(100) + 0.5) * L_CAT / 100
    depth = 0.021
    base = path2.points_at(np.array([depth]))[0]
    t = path2.tangents_at(np.array([depth]))[0]
    heading = math.atan2(t[1], t[0])
    c, sn = math.cos(heading), math.sin(heading)
    frame2 = np.array([[-sn, 0.0, c], [c, 0.0, sn], [0.0, 1.0, 0.0]])
    t0 = (v2[1] - v2[0]) / np.linalg.norm(v2[1] - v2[0])
    for _ in range(3):
        rot, shift = rotation(rng), rng.normal(size=3) * 0.05
        e1 = rot @ np.array([-t0[1], t0[0], 0.0])
        path3 = _core.Polyline3(lift(v2) @ rot.T + shift, e1, radii)
        assert path3.is_planar and not path3.is_planar_z
        e3 = _core.StepEvaluator3(chain, path3, 1.0, "rail", False, wall_offset=0.001)
        moments = rng.uniform(-2, 2, n)
        u = np.column_stack([rng.uniform(-5, 5, (200, n)), rng.uniform(0.001, 0.004, (200, 1))])
        target = depth + L_CAT + 0.002
        a = e2.evaluate(moments, depth, base, heading, target, samples, u)
        base3 = rot @ np.append(base, 0.0) + shift
        b = e3.evaluate(moments, depth, 0.0, base3, rot @ frame2, target, samples, u)
        for key in (*KEYS, "wall_excess"):
            np.testing.assert_allclose(b[key], a[key], rtol=0, atol=1e-11, err_msg=key)


@pytest.mark.parametrize("n_vertices", [3, 8, 17])
def test_short_paths_scan_only_the_segments_that_can_matter_with_the_same_values(
    n_vertices: int,
) -> None:
    # Short prefixes (<= 16 segments) are scanned nearest box first and stop when
    # no further segment can be nearer to any point of the run: the values of a
    # run of nearby points, of each point alone (a run of one, pruned differently)
    # and of a run spread over the whole path (nothing pruned) are the same
    # numbers, and the brute force's.
    rng = np.random.default_rng(n_vertices)
    steps = rng.normal(size=(n_vertices - 1, 3)) * 0.01
    v = np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
    path = _core.Polyline3(v)
    assert not path.is_planar or n_vertices == 3
    for s_max in (0.4 * path.length, path.length):
        spread = np.vstack([queries(rng, path, 200), rng.normal(size=(20, 3))])
        alone = np.array([path.distance(p[None], s_max)[0] for p in spread])
        whole = path.distance(spread, s_max)
        assert np.array_equal(alone, whole)
        for rows in np.split(np.arange(160), 10):  # catheter-like runs of 16 points
            assert np.array_equal(path.distance(spread[rows], s_max), alone[rows])
        np.testing.assert_allclose(whole, brute_distance(v, spread, s_max), rtol=1e-12, atol=1e-18)
