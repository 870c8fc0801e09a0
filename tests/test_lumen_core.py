"""Lumen clearance in the core (method.md section 8): per-vertex radii on the
polylines and the evaluators' wall excess w = max_j (b_j + r + m - rho(s*_j)).

Against the NumPy references (``reference_evaluate`` / ``reference_evaluate3`` with
``radii``: np.interp of the radius at the first nearest segment's foot) on random
batches, 2D against 3D on planar input, closed forms on a tapered straight tube
and on the vertices of a circular polyline, and the other keys unchanged to the
bit by the wall term.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from catsim import _core
from catsim.model import Catheter, Centerline
from catsim.model.step_model import StepModel, StepModel3
from catsim.testing import reference as ref
from catsim.testing import reference3d as ref3

EI = 1e6 * math.pi * 0.001**4 / 4.0
L_CAT = 0.02
KEYS = ("objective", "d_tip", "d_body_mean", "d_body_max")


def tube(n: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """Access segment + a quarter circle of radius 3 cm (m), and radii that vary
    along it (a taper with a bump), per vertex."""
    a = np.linspace(0.0, math.pi / 2, n)
    arc = np.column_stack([0.03 * (np.cos(a) - 1.0), 0.03 * np.sin(a)])
    v = np.vstack([[0.0, -L_CAT], arc])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(v, axis=0), axis=1))])
    radii = 0.004 - 0.02 * s + 0.001 * np.sin(40 * s) ** 2
    return v, radii


def state_on(path: _core.Polyline, depth: float) -> tuple[np.ndarray, float]:
    p = path.points_at(np.array([depth]))[0]
    t = path.tangents_at(np.array([depth]))[0]
    return p, math.atan2(t[1], t[0])


def planar_frame(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[-s, 0.0, c], [c, 0.0, s], [0.0, 1.0, 0.0]])


def actions(rng: np.random.Generator, n: int, k: int, roll: bool = False) -> np.ndarray:
    cols = [rng.uniform(-3e-5, 3e-5, (k, n)), rng.uniform(0.001, 0.004, (k, 1))]
    if roll:
        cols.append(rng.uniform(-0.8, 0.8, (k, 1)))
    return np.hstack(cols)


@pytest.mark.parametrize("motion", ["rail", "straight"])
@pytest.mark.parametrize("n", [1, 3])
def test_2d_wall_excess_matches_the_numpy_reference(motion: str, n: int) -> None:
    rng = np.random.default_rng(11 + n)
    v, radii = tube()
    path = _core.Polyline(v, radii)
    lengths = np.full(n, L_CAT / n)
    ev = _core.StepEvaluator(_core.ArcChain(lengths, EI), path, 0.5, motion, wall_offset=0.0007)
    samples = (np.arange(50) + 0.5) * L_CAT / 50
    for depth in (0.0, 0.011, 0.03):
        base, heading = state_on(path, depth)
        moments = rng.uniform(-2e-5, 2e-5, n)
        target = depth + L_CAT + 0.003
        u = actions(rng, n, 40)
        got = ev.evaluate(moments, depth, base, heading, target, samples, u)
        want = ref.reference_evaluate(
            lengths, EI, v, moments, depth, base, heading, target, samples, u, 0.5, motion,
            radii=radii, wall_offset=0.0007,
        )  # fmt: skip
        assert set(got) == {*KEYS, "wall_excess"}
        for key in (*KEYS, "wall_excess"):
            np.testing.assert_allclose(got[key], want[key], rtol=1e-9, atol=1e-13, err_msg=key)
        # Not vacuous: the batch has candidates on both sides of the wall.
        assert (got["wall_excess"] < 0).any() and (got["wall_excess"] > 0).any()


def helix() -> np.ndarray:
    phi = np.arange(91) * (2 * math.pi / 60)
    h = np.column_stack([0.02 * (np.cos(phi) - 1), 0.02 * np.sin(phi), 0.01 * phi])
    t0 = (h[1] - h[0]) / np.linalg.norm(h[1] - h[0])
    return np.vstack([h[0] - L_CAT * t0, h])


@pytest.mark.parametrize("motion", ["rail", "straight"])
def test_3d_wall_excess_with_roll_matches_the_numpy_reference(motion: str) -> None:
    rng = np.random.default_rng(5)
    v = helix()
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(v, axis=0), axis=1))])
    radii = 0.003 + 0.001 * np.cos(30 * s)
    e1 = np.array([0.3, -0.2, 0.9])
    path = _core.Polyline3(v, e1, radii)
    n = 2
    lengths = np.full(n, L_CAT / n)
    psi = np.radians([0.0, 90.0])
    chain = _core.ArcChain(lengths, EI, psi)
    ev = _core.StepEvaluator3(chain, path, 0.7, motion, True, wall_offset=0.0005)
    samples = np.sort(rng.uniform(1e-4, L_CAT, 30))
    for depth in (0.0, 0.03):
        frame = path.frames_at(np.array([depth]))[0]
        base = path.points_at(np.array([depth]))[0]
        moments = rng.uniform(-2e-5, 2e-5, n)
        u = actions(rng, n, 20, roll=True)
        target = depth + L_CAT + 0.003
        got = ev.evaluate(moments, depth, 0.0, base, frame, target, samples, u)
        want = ref3.reference_evaluate3(
            lengths, EI, psi, v, e1, moments, depth, 0.0, base, frame, target, samples, u,
            gamma=0.7, base_motion=motion, roll=True, radii=radii, wall_offset=0.0005,
        )  # fmt: skip
        for key in (*KEYS, "wall_excess"):
            np.testing.assert_allclose(got[key], want[key], rtol=1e-9, atol=1e-13, err_msg=key)


@pytest.mark.parametrize("motion", ["rail", "straight"])
def test_2d_and_3d_agree_on_planar_input(motion: str) -> None:
    rng = np.random.default_rng(2)
    v, radii = tube(400)  # dense: the certified paths
    p2 = _core.Polyline(v, radii)
    p3 = _core.Polyline3(np.column_stack([v, np.zeros(len(v))]), None, radii)
    chain = _core.ArcChain(np.full(2, L_CAT / 2), EI)
    e2 = _core.StepEvaluator(chain, p2, 1.0, motion, wall_offset=0.001)
    e3 = _core.StepEvaluator3(chain, p3, 1.0, motion, False, wall_offset=0.001)
    samples = (np.arange(100) + 0.5) * L_CAT / 100
    for depth in (0.0, 0.02):
        base, heading = state_on(p2, depth)
        u = actions(rng, 2, 100)
        target = depth + L_CAT + 0.002
        a = e2.evaluate(np.zeros(2), depth, base, heading, target, samples, u)
        b = e3.evaluate(
            np.zeros(2), depth, 0.0, np.append(base, 0.0), planar_frame(heading), target, samples, u
        )
        for key in (*KEYS, "wall_excess"):
            np.testing.assert_allclose(b[key], a[key], rtol=1e-12, atol=1e-16, err_msg=key)


def test_the_wall_term_changes_no_other_value_to_the_bit() -> None:
    rng = np.random.default_rng(9)
    v, radii = tube(400)
    chain = _core.ArcChain(np.full(2, L_CAT / 2), EI)
    plain = _core.StepEvaluator(chain, _core.Polyline(v), 1.0, "rail")
    carrying = _core.StepEvaluator(chain, _core.Polyline(v, radii), 1.0, "rail")
    walled = _core.StepEvaluator(chain, _core.Polyline(v, radii), 1.0, "rail", wall_offset=0.001)
    assert (plain.wall_offset, walled.wall_offset) == (None, 0.001)
    samples = (np.arange(100) + 0.5) * L_CAT / 100
    base, heading = state_on(_core.Polyline(v), 0.01)
    u = actions(rng, 2, 300)
    args = (np.zeros(2), 0.01, base, heading, 0.033, samples, u)
    a, b, c = plain.evaluate(*args), carrying.evaluate(*args), walled.evaluate(*args)
    assert set(a) == set(b) == set(KEYS)
    for key in KEYS:
        assert np.array_equal(a[key], b[key]) and np.array_equal(a[key], c[key]), key
    # Threads change nothing either.
    d = walled.evaluate(*args, n_threads=2)
    assert np.array_equal(c["wall_excess"], d["wall_excess"])


def test_circle_vertices_have_their_own_arc_length_and_radius() -> None:
    """A point radially outside vertex k of a polyline inscribed in a circle has
    its nearest point at vertex k (both neighbouring chords bend inwards), so its
    wall excess is delta + c - rho_k exactly."""
    R, n = 0.03, 41
    a = np.linspace(0.0, math.pi / 2, n)
    v = R * np.column_stack([np.cos(a), np.sin(a)])
    radii = np.linspace(0.004, 0.002, n)
    path = _core.Polyline(v, radii)
    k, delta = 17, 0.0015
    p = (R + delta) * np.array([[math.cos(a[k]), math.sin(a[k])]])
    s = path.nearest_arc_length(p, path.length)
    assert s[0] == pytest.approx(path.arc_lengths[k], abs=1e-15)
    assert path.radius_at(s)[0] == pytest.approx(radii[k], abs=1e-15)


def test_radius_on_a_segment_is_linear_in_arc_length() -> None:
    v = np.array([[0.0, 0.0], [0.03, 0.0], [0.03, 0.04]])
    path = _core.Polyline(v, np.array([0.004, 0.001, 0.003]))
    got = path.radius_at(np.array([0.0, 0.01, 0.03, 0.05, 0.07, -1.0, 1.0]))
    want = [0.004, 0.003, 0.001, 0.002, 0.003, 0.004, 0.003]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)
    assert _core.Polyline(v).radii is None
    np.testing.assert_array_equal(path.radii, [0.004, 0.001, 0.003])


@pytest.mark.parametrize(
    ("radii", "message"),
    [
        (np.array([0.001, 0.001]), "radii must have 3 entries"),
        (np.array([0.001, np.nan, 0.001]), "radii contains a non-finite value"),
        (np.array([0.001, -0.001, 0.001]), "radii[1] must be >= 0"),
        ([0.001, 0.001, 0.001], "radii must be a numpy.ndarray"),
    ],
)
def test_bad_radii_are_refused_naming_the_field(radii: object, message: str) -> None:
    v = np.array([[0.0, 0.0], [0.03, 0.0], [0.03, 0.04]])
    with pytest.raises((ValueError, TypeError), match=message.replace("[", r"\[")):
        _core.Polyline(v, radii)  # type: ignore[arg-type]
    with pytest.raises((ValueError, TypeError), match=message.replace("[", r"\[")):
        _core.Polyline3(np.column_stack([v, np.zeros(3)]), None, radii)  # type: ignore[arg-type]


def test_a_wall_offset_needs_radii_and_a_valid_value() -> None:
    v = np.array([[0.0, 0.0], [0.03, 0.0]])
    chain = _core.ArcChain(np.array([L_CAT]), EI)
    with pytest.raises(ValueError, match="wall_offset needs a path with radii"):
        _core.StepEvaluator(chain, _core.Polyline(v), wall_offset=0.001)
    with pytest.raises(ValueError, match="wall_offset must be finite and >= 0"):
        _core.StepEvaluator(chain, _core.Polyline(v, np.ones(2) * 0.003), wall_offset=-1.0)
    with pytest.raises(ValueError, match="wall_offset needs a path with radii"):
        _core.StepEvaluator3(chain, _core.Polyline3(np.column_stack([v, [0, 0]])), wall_offset=0.0)


def test_centerline_carries_radii_in_cm_and_the_access_takes_the_first() -> None:
    c = Centerline(np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]]), radii=[0.4, 0.1, 0.3])
    assert c.radius(1.0) == pytest.approx(0.3)
    ext = c.with_access(2.0)
    np.testing.assert_array_equal(ext.radii, [0.4, 0.4, 0.1, 0.3])
    assert ext.radius(1.0) == pytest.approx(0.4)
    assert ext.radius(2.0 + 3.0 + 2.0) == pytest.approx(0.2)
    np.testing.assert_array_equal(c.as_3d().radii, [0.4, 0.1, 0.3])
    with pytest.raises(ValueError, match=r"radii\[1\] must be >= 0 cm"):
        Centerline(np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]]), radii=[0.4, -0.1, 0.3])
    with pytest.raises(ValueError, match="radii must have shape"):
        Centerline(np.array([[0.0, 0.0], [3.0, 0.0]]), radii=[0.4])
    with pytest.raises(ValueError, match="has no radii"):
        Centerline(np.array([[0.0, 0.0], [3.0, 0.0]])).radius(1.0)


def test_step_models_return_the_wall_excess_in_cm() -> None:
    """A straight catheter (no moments) pushed along a straight tube of constant
    radius 0.3 cm: b_j = 0, so w = r + m - 0.3 for every candidate."""
    cat = Catheter(length=2.0, n_actuators=1, radius=0.1, youngs_modulus=1e6)
    c = Centerline(np.array([[0.0, 0.0], [10.0, 0.0]]), radii=[0.3, 0.3]).with_access(2.0)
    samples = (np.arange(10) + 0.5) * 0.2
    u = np.array([[0.0, 0.5], [0.0, 1.0]])
    m2 = StepModel(cat, c, 1.0, "rail", wall_offset=0.15)
    r2 = m2.evaluate(np.zeros(1), 2.0, np.array([0.0, 0.0]), 0.0, 5.0, samples, u)
    np.testing.assert_allclose(r2["wall_excess"], [0.15 - 0.3] * 2, atol=1e-12)
    m3 = StepModel3(cat, c, 1.0, "rail", False, wall_offset=0.15)
    r3 = m3.evaluate(np.zeros(1), 2.0, 0.0, np.zeros(3), c.as_3d().frame(2.0), 5.0, samples, u)
    np.testing.assert_allclose(r3["wall_excess"], [0.15 - 0.3] * 2, atol=1e-12)
    with pytest.raises(ValueError, match="wall_offset needs a path with lumen radii"):
        StepModel(cat, Centerline(np.array([[0.0, 0.0], [10.0, 0.0]])), 1.0, "rail", 0.1)
