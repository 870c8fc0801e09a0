"""The 3D batch step evaluator (method.md sections 3 and 7).

Against the planar evaluator on planar input (to 1e-12 relative), the same geometry
rotated rigidly in 3D (to 1e-9 cm), and the NumPy 3D reference
(``catsim.testing.reference.reference_evaluate3``, the paper's EI/M form, Rodrigues
rotations and brute-force distances) on random 3D states with roll.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from catsim import _core
from catsim.testing import reference as ref

EI = 1e8 * math.pi * 0.004**4 / 4.0
L_CAT = 0.02
KEYS = ("objective", "d_tip", "d_body_mean", "d_body_max")


def tree_branch() -> np.ndarray:
    """Access segment + a tree_a-like branch (root 4 cm up, then 5 corners), in m."""
    pts = [np.array([0.0, -L_CAT]), np.zeros(2)]
    theta, length = math.pi / 2, 0.04
    pts.append(pts[-1] + length * np.array([math.cos(theta), math.sin(theta)]))
    for choice in "01101":
        theta, length = (
            (theta + 5 * math.pi / 12, 0.75 * length)
            if choice == "0"
            else (theta - math.pi / 6, 0.8 * length)
        )
        pts.append(pts[-1] + length * np.array([math.cos(theta), math.sin(theta)]))
    return np.array(pts)


def dense(v: np.ndarray, n: int) -> np.ndarray:
    """The polyline v resampled to about n vertices, every corner kept."""
    seg = np.linalg.norm(np.diff(v, axis=0), axis=1)
    per = np.maximum(1, np.round(seg / seg.sum() * (n - 1)).astype(int))
    out = [v[0]]
    for a, b, k in zip(v[:-1], v[1:], per, strict=True):
        out.extend(a + (b - a) * (np.arange(1, k + 1) / k)[:, None])
    return np.array(out)


def curved() -> np.ndarray:
    a = np.linspace(0.0, math.pi / 2, 81)
    arc = np.column_stack([0.03 * (np.cos(a) - 1.0), 0.03 * np.sin(a)])
    return np.vstack([[0.0, -L_CAT], arc])


def planar_frame(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[-s, 0.0, c], [c, 0.0, s], [0.0, 1.0, 0.0]])


def rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q @ np.diag(np.sign(np.diag(r)))
    return q if np.linalg.det(q) > 0 else -q


def lift(v2: np.ndarray) -> np.ndarray:
    return np.column_stack([v2, np.zeros(len(v2))])


def state_on(path2: _core.Polyline, depth: float) -> tuple[np.ndarray, float]:
    """Base point and heading of a catheter lying on the path at ``depth``."""
    p = path2.points_at(np.array([depth]))[0]
    t = path2.tangents_at(np.array([depth]))[0]
    return p, math.atan2(t[1], t[0])


def random_actions(rng: np.random.Generator, n: int, k: int, roll: bool = False) -> np.ndarray:
    cols = [rng.uniform(-5, 5, (k, n)), rng.uniform(0.001, 0.004, (k, 1))]
    if roll:
        cols.append(rng.uniform(-0.8, 0.8, (k, 1)))
    return np.hstack(cols)


GEOMETRIES = {"tree": tree_branch, "curved": curved, "dense": lambda: dense(tree_branch(), 10_001)}


@pytest.mark.parametrize("geometry", sorted(GEOMETRIES))
@pytest.mark.parametrize("motion", ["rail", "straight"])
@pytest.mark.parametrize("n", [1, 3])
def test_planar_input_gives_the_2d_evaluators_numbers(geometry: str, motion: str, n: int) -> None:
    rng = np.random.default_rng(len(geometry) * 10 + n)
    v2 = GEOMETRIES[geometry]()
    path2, path3 = _core.Polyline(v2), _core.Polyline3(lift(v2))
    chain = _core.ArcChain(np.full(n, L_CAT / n), EI)
    e2 = _core.StepEvaluator(chain, path2, 1.0, motion)
    e3 = _core.StepEvaluator3(chain, path3, 1.0, motion, False)
    samples = (np.arange(100) + 0.5) * L_CAT / 100
    for depth in (0.0, 0.013, 0.05):
        base, heading = state_on(path2, depth)
        moments = rng.uniform(-2, 2, n)
        target = min(depth + L_CAT + 0.002, path2.length)
        u = random_actions(rng, n, 200)
        a = e2.evaluate(moments, depth, base, heading, target, samples, u)
        b = e3.evaluate(
            moments, depth, 0.0, np.append(base, 0.0), planar_frame(heading), target, samples, u
        )
        # 1e-12 relative; the 1e-16 m floor (a few ulps of the 0.1 m coordinates)
        # only matters for bodies lying within micrometres of the path.
        for key in KEYS:
            np.testing.assert_allclose(b[key], a[key], rtol=1e-12, atol=1e-16, err_msg=key)


@pytest.mark.parametrize("geometry", ["tree", "dense"])
@pytest.mark.parametrize("motion", ["rail", "straight"])
def test_rigidly_rotated_planar_input_gives_the_2d_numbers(geometry: str, motion: str) -> None:
    rng = np.random.default_rng(99)
    v2 = GEOMETRIES[geometry]()
    path2 = _core.Polyline(v2)
    n = 2
    chain = _core.ArcChain(np.full(n, L_CAT / n), EI)
    e2 = _core.StepEvaluator(chain, path2, 1.0, motion)
    samples = (np.arange(100) + 0.5) * L_CAT / 100
    t0 = (v2[1] - v2[0]) / np.linalg.norm(v2[1] - v2[0])
    for _ in range(3):
        rot, shift = rotation(rng), rng.normal(size=3) * 0.05
        path3 = _core.Polyline3(lift(v2) @ rot.T + shift, rot @ np.array([-t0[1], t0[0], 0.0]))
        assert not path3.is_planar_z
        e3 = _core.StepEvaluator3(chain, path3, 1.0, motion, False)
        depth = 0.021
        base, heading = state_on(path2, depth)
        moments = rng.uniform(-2, 2, n)
        u = random_actions(rng, n, 100)
        target = depth + L_CAT + 0.002
        a = e2.evaluate(moments, depth, base, heading, target, samples, u)
        b = e3.evaluate(
            moments,
            depth,
            0.0,
            rot @ np.append(base, 0.0) + shift,
            rot @ planar_frame(heading),
            target,
            samples,
            u,
        )
        for key in KEYS:  # 1e-9 cm = 1e-11 m
            np.testing.assert_allclose(b[key], a[key], rtol=0, atol=1e-11, err_msg=key)


def helix_path(turns: float = 1.5, per_turn: int = 60) -> np.ndarray:
    phi = np.arange(int(turns * per_turn) + 1) * (2 * math.pi / per_turn)
    helix = np.column_stack([0.02 * (np.cos(phi) - 1), 0.02 * np.sin(phi), 0.01 * phi])
    t0 = helix[1] - helix[0]
    t0 /= np.linalg.norm(t0)
    return np.vstack([helix[0] - L_CAT * t0, helix])


@pytest.mark.parametrize("motion", ["rail", "straight"])
@pytest.mark.parametrize("n", [1, 2, 4])
def test_3d_states_with_roll_match_the_numpy_reference(motion: str, n: int) -> None:
    rng = np.random.default_rng(7 * n)
    v = helix_path()
    e1 = np.array([0.3, -0.2, 0.9])
    path = _core.Polyline3(v, e1)
    lengths = rng.uniform(0.5, 1.5, n)
    lengths *= L_CAT / lengths.sum()
    psi = rng.uniform(-math.pi, math.pi, n)
    chain = _core.ArcChain(lengths, EI, psi)
    ev = _core.StepEvaluator3(chain, path, 0.7, motion, True)
    assert (ev.n_variables, ev.roll) == (n + 2, True)
    samples = np.sort(rng.uniform(1e-4, L_CAT, 40))
    for depth in (0.0, 0.03):
        roll = float(rng.uniform(-1, 1))
        frame = path.frames_at(np.array([depth]))[0] @ np.array(
            [[math.cos(roll), -math.sin(roll), 0], [math.sin(roll), math.cos(roll), 0], [0, 0, 1]]
        )
        base = path.points_at(np.array([depth]))[0]
        moments = rng.uniform(-3, 3, n)
        u = random_actions(rng, n, 25, roll=True)
        target = depth + L_CAT + 0.003
        got = ev.evaluate(moments, depth, roll, base, frame, target, samples, u)
        want = ref.reference_evaluate3(
            lengths, EI, psi, v, e1, moments, depth, roll, base, frame, target, samples, u,
            gamma=0.7, base_motion=motion, roll=True,
        )  # fmt: skip
        for key in KEYS:
            np.testing.assert_allclose(got[key], want[key], rtol=1e-9, atol=1e-13, err_msg=key)
        # The reference frames are the core's too.
        np.testing.assert_allclose(
            ref.reference_path_frames3(v, e1),
            path.frames_at((path.arc_lengths[:-1] + path.arc_lengths[1:]) / 2),
            atol=1e-12,
        )


def test_results_do_not_depend_on_threads_and_roll_zero_is_no_roll() -> None:
    rng = np.random.default_rng(3)
    v = dense(helix_path(), 3000)
    path = _core.Polyline3(v)
    chain = _core.ArcChain(np.full(3, L_CAT / 3), EI, np.radians([0, 90, 180]))
    with_roll = _core.StepEvaluator3(chain, path, 1.0, "rail", True)
    without = _core.StepEvaluator3(chain, path, 1.0, "rail", False)
    samples = (np.arange(50) + 0.5) * L_CAT / 50
    frame = path.frames_at(np.array([0.01]))[0]
    base = path.points_at(np.array([0.01]))[0]
    u = random_actions(rng, 3, 300, roll=True)
    args = (np.zeros(3), 0.01, 0.0, base, frame, 0.033, samples)
    one = with_roll.evaluate(*args, u, n_threads=1)
    two = with_roll.evaluate(*args, u, n_threads=2)
    for key in KEYS:
        assert np.array_equal(one[key], two[key])
    u[:, 4] = 0.0
    a = with_roll.evaluate(*args, u)
    b = without.evaluate(*args, np.ascontiguousarray(u[:, :4]))
    for key in KEYS:
        assert np.array_equal(a[key], b[key])


def test_base_after_rail_and_straight() -> None:
    v = np.array([[0, 0, -0.02], [0, 0, 0], [0.03, 0, 0.04], [0.03, 0.05, 0.04]])
    path = _core.Polyline3(v, np.array([1.0, 0.0, 0.0]))
    chain = _core.ArcChain(np.array([0.02]), EI)
    ev = _core.StepEvaluator3(chain, path, 1.0, "rail", True)
    point, frame = ev.base_after(
        np.zeros(1), 0.02, 0.25, v[1], path.frames_at(np.array([0.02]))[0], 0.025, 0.5, 0.1
    )
    np.testing.assert_allclose(point, [0.015, 0, 0.02], atol=1e-16)
    # R_pt on the second segment: e1 = x turned by the smallest rotation from z to
    # (0.6, 0, 0.8), i.e. about y by asin(0.6): e1 = (0.8, 0, -0.6); then the roll 0.75.
    e1, t = np.array([0.8, 0, -0.6]), np.array([0.6, 0, 0.8])
    e2 = np.cross(t, e1)
    c, s = math.cos(0.75), math.sin(0.75)
    np.testing.assert_allclose(
        frame, np.column_stack([c * e1 + s * e2, c * e2 - s * e1, t]), atol=1e-15
    )
    straight = _core.StepEvaluator3(chain, path, 1.0, "straight", False)
    point, frame = straight.base_after(
        np.zeros(1), 0.0, 0.0, np.array([0, 0, -0.02]), np.eye(3), 0.03, 0.0, 1.0
    )
    np.testing.assert_allclose(point, [0, 0, 0.01])
    np.testing.assert_allclose(frame[:, 2], t)  # nearest point on the second segment
    with pytest.raises(ValueError, match="droll must be 0 for an evaluator without roll"):
        straight.base_after(np.zeros(1), 0.0, 0.0, np.zeros(3), np.eye(3), 0.01, 0.1, 1.0)


def test_action_bounds_with_roll() -> None:
    lo, hi = _core.action_bounds(np.array([1.0, -7.0]), 0.002, 5.0, roll_step_max=math.radians(45))
    np.testing.assert_allclose(lo, [-5, -7, 0.001, -math.pi / 4])
    np.testing.assert_allclose(hi, [5, 7, 0.004, math.pi / 4])
    lo2, hi2 = _core.action_bounds(np.array([1.0, -7.0]), 0.002, 5.0)
    assert lo2.shape == hi2.shape == (3,)
    with pytest.raises(ValueError, match="roll_step_max must be >= 0"):
        _core.action_bounds(np.zeros(1), 0.002, 5.0, roll_step_max=-1.0)
    with pytest.raises(ValueError, match="roll_step_max must be finite"):
        _core.action_bounds(np.zeros(1), 0.002, 5.0, roll_step_max=math.nan)


def test_bad_inputs_are_refused_naming_the_argument() -> None:
    v = helix_path()
    path = _core.Polyline3(v)
    chain = _core.ArcChain(np.full(2, L_CAT / 2), EI)
    ev = _core.StepEvaluator3(chain, path, 1.0, "rail", True)
    frame = path.frames_at(np.array([0.0]))[0]
    good = dict(
        moments=np.zeros(2), depth=0.0, roll_angle=0.0, base_point=v[0], base_frame=frame,
        target_arc=0.022, body_samples=np.array([0.01, 0.02]), actions=np.zeros((3, 4)),
    )  # fmt: skip
    ev.evaluate(**good)
    cases = [
        ({"actions": np.zeros((3, 3))}, ValueError, "actions must have 4 columns, got shape"),
        ({"actions": np.full((3, 4), np.nan)}, ValueError, "actions contains a non-finite value"),
        ({"moments": np.zeros(3)}, ValueError, "moments must have 2 entries"),
        ({"base_point": np.zeros(4)}, ValueError, "base_point must have 3 entries"),
        ({"base_frame": 2 * frame}, ValueError, "base_frame must be a rotation matrix"),
        ({"roll_angle": math.inf}, ValueError, "roll_angle must be finite"),
        ({"roll_angle": "0"}, TypeError, "roll_angle must be a real number"),
        ({"body_samples": np.array([0.0])}, ValueError, "body_samples must lie in"),
        ({"actions": [[0.0] * 4]}, TypeError, r"actions must be a numpy\.ndarray"),
    ]
    for change, error, message in cases:
        with pytest.raises(error, match=message):
            ev.evaluate(**{**good, **change})
    with pytest.raises(ValueError, match="vertices must have 3 columns, got shape \\(5, 4\\)"):
        _core.Polyline3(np.zeros((5, 4)))
    with pytest.raises(TypeError, match="roll must be a bool"):
        _core.StepEvaluator3(chain, path, 1.0, "rail", 1)
    with pytest.raises(TypeError, match=r"path: catsim\._core\.Polyline3"):
        _core.StepEvaluator3(chain, _core.Polyline(v[:, :2].copy()), 1.0, "rail", False)
