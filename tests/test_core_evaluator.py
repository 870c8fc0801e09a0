"""The C++ batch step evaluator against the NumPy reference and hand calculations.

``catsim.testing.reference`` recomputes every candidate from the paper's (P 4-5) form and
brute-force distances to every segment of the path prefix; the core uses the sinc
form, chord recurrences along the body and a bounding-volume hierarchy. The
reference itself is checked against closed forms below and in test_core_geometry.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from catsim import _core
from catsim.testing import reference as ref

EI = 1e8 * math.pi * 0.004**4 / 4.0  # r = 0.4 cm, E = 1e8 Pa, in N m^2
L_CAT = 0.02  # catheter length, m
KEYS = ("objective", "d_tip", "d_body_mean", "d_body_max")


def heading_of(v: np.ndarray) -> float:
    return math.atan2(v[1], v[0])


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


def curved() -> np.ndarray:
    """Access segment, then a 90-degree arc of radius 3 cm as 80 segments, in m."""
    a = np.linspace(0.0, math.pi / 2, 81)
    arc = np.column_stack([0.03 * (np.cos(a) - 1.0), 0.03 * np.sin(a)])
    return np.vstack([[0.0, -L_CAT], arc])


def hairpin() -> np.ndarray:
    """Access, 3 cm up, a U-turn of radius 2 mm, then back down: legs 4 mm apart."""
    a = np.linspace(math.pi, 0.0, 25)[1:-1]
    turn = np.column_stack([0.002 + 0.002 * np.cos(a), 0.03 + 0.002 * np.sin(a)])
    return np.vstack([[0.0, -L_CAT], [0.0, 0.0], [0.0, 0.03], turn, [0.004, 0.03], [0.004, 0.0]])


def dense_s_curve() -> np.ndarray:
    """Access, then two arcs of radius 1.5 cm turning +100 and -100 degrees, as
    3000 segments: a dense centerline, which takes the certified fast path."""
    a = np.linspace(0.0, math.radians(100), 1501)
    first = np.column_stack([0.015 * (np.cos(a) - 1.0), 0.015 * np.sin(a)])
    # The second arc mirrors the first through its end point.
    second = 2 * first[-1] - first[::-1][1:]
    return np.vstack([[0.0, -L_CAT], first, second])


PATHS = {"tree": tree_branch, "curved": curved, "hairpin": hairpin}
#: Target arc length on each extended path: mid-path, and past the U-turn of the
#: hairpin so that the prefix holds part of the returning leg.
TARGETS = {"tree": 0.085, "curved": 0.045, "hairpin": 0.06}


def samples(kind: str, S: int, n: int, rng: np.random.Generator) -> np.ndarray:
    if kind == "grid":  # method.md: midpoints (j - 1/2) l / S
        return (np.arange(1, S + 1) - 0.5) * L_CAT / S
    if kind == "mc":  # uniform in (0, l]
        return L_CAT * (1.0 - rng.random(S))
    # Section ends, the tip and a few points: the boundaries between arcs.
    return np.concatenate([np.arange(1, n + 1) * L_CAT / n, rng.uniform(0.0, L_CAT, 5)])


def step_state(vertices: np.ndarray, n: int, target: float, rng: np.random.Generator):
    """Catheter about on the path, its tip 2 mm before the target; actions within bounds."""
    lengths = np.full(n, L_CAT / n)
    depth = target - 0.002 - L_CAT
    base = ref.reference_path_point(vertices, [depth])[0]
    heading = float(ref.reference_path_heading(vertices, [depth])[0])
    moments = rng.uniform(-1.0, 1.0, n)
    tip, _ = ref.reference_tip(lengths, EI, moments, base, heading)
    tip_to_target = float(np.hypot(*(ref.reference_path_point(vertices, [target])[0] - tip)))
    return lengths, depth, base, heading, moments, tip_to_target


def random_actions(moments, tip_to_target, K, rng, moment_step_max=5.0):
    lower, upper = _core.action_bounds(moments, tip_to_target, moment_step_max)
    return rng.uniform(lower, upper, (K, lower.size))


@pytest.mark.parametrize("n", [1, 2, 3, 4])
@pytest.mark.parametrize("motion", ["rail", "straight"])
@pytest.mark.parametrize("sampling", ["grid", "mc", "edges"])
@pytest.mark.parametrize("path_name", list(PATHS))
def test_evaluator_equals_reference(path_name, sampling, motion, n):
    seed = [n, len(path_name), len(sampling), len(motion)]
    rng = np.random.default_rng(seed)
    vertices = PATHS[path_name]()
    target = TARGETS[path_name]
    lengths, depth, base, heading, moments, d_tn = step_state(vertices, n, target, rng)
    body = samples(sampling, 100, n, rng)
    actions = random_actions(moments, d_tn, 150, rng)
    gamma = 0.7
    evaluator = _core.StepEvaluator(
        _core.ArcChain(lengths, EI), _core.Polyline(vertices), gamma, motion
    )
    got = evaluator.evaluate(moments, depth, base, heading, target, body, actions)
    args = (
        lengths,
        EI,
        vertices,
        moments,
        depth,
        base,
        heading,
        target,
        body,
        actions,
        gamma,
        motion,
    )
    expected = ref.reference_evaluate(*args)
    batched = ref.reference_evaluate_batched(*args)
    assert set(got) == set(KEYS)
    for key in KEYS:
        assert got[key].shape == (150,)
        np.testing.assert_allclose(
            got[key], expected[key], rtol=1e-9, atol=1e-9 * L_CAT, err_msg=key
        )
        np.testing.assert_allclose(batched[key], expected[key], rtol=1e-12, atol=1e-14, err_msg=key)
    # The candidates really differ and some of them leave the vessel.
    assert np.ptp(got["d_tip"]) > 1e-4
    assert got["d_body_max"].max() > 1e-3


@pytest.mark.parametrize("gamma", [0.0, 1.0, 3.25])
def test_objective_weights_the_mean_body_distance(gamma):
    rng = np.random.default_rng(11)
    vertices = tree_branch()
    lengths, depth, base, heading, moments, d_tn = step_state(vertices, 3, 0.08, rng)
    body = samples("grid", 100, 3, rng)
    actions = random_actions(moments, d_tn, 64, rng)
    ev = _core.StepEvaluator(_core.ArcChain(lengths, EI), _core.Polyline(vertices), gamma)
    got = ev.evaluate(moments, depth, base, heading, 0.08, body, actions)
    np.testing.assert_allclose(
        got["objective"], got["d_tip"] + gamma * got["d_body_mean"], rtol=1e-15
    )
    expected = ref.reference_evaluate(
        lengths, EI, vertices, moments, depth, base, heading, 0.08, body, actions, gamma
    )
    np.testing.assert_allclose(
        got["objective"], expected["objective"], rtol=1e-9, atol=1e-9 * L_CAT
    )


def test_straight_path_hand_calculation():
    # One actuator on the straight path x = 0 (access from y = -2 cm). Base at the
    # start, push 4 mm: the base sits at y = -1.6 cm, heading +y. The target is at
    # arc length 3 cm, i.e. (0, 1 cm); the prefix is the line from y = -2 cm to y = 1 cm.
    vertices = np.array([[0.0, -0.02], [0.0, 0.05]])
    ev = _core.StepEvaluator(_core.ArcChain(np.array([L_CAT]), EI), _core.Polyline(vertices), 0.5)
    base, heading = np.array([0.0, -0.02]), math.pi / 2
    M = 0.2  # after the action; small enough that the body stays below y = 1 cm
    k = M / EI
    body = (np.arange(1, 51) - 0.5) * L_CAT / 50
    actions = np.array([[0.0, 0.004], [M, 0.004]])
    got = ev.evaluate(np.zeros(1), 0.0, base, heading, 0.03, body, actions)
    # Straight: the tip is at y = 0.4 cm, 6 mm short of the target; the body lies on the path.
    assert got["d_tip"][0] == pytest.approx(0.006, rel=1e-13)
    assert got["d_body_max"][0] == pytest.approx(0.0, abs=1e-17)
    # Bent: point sigma is at x = -(1 - cos(k sigma)) / k, y = -1.6 cm + sin(k sigma) / k;
    # its distance to the line x = 0 is |x| (all y stay within the prefix).
    x = -(1.0 - np.cos(k * body)) / k
    y = -0.016 + np.sin(k * body) / k
    assert y.max() < 0.01
    tip = np.array([-(1 - math.cos(k * L_CAT)) / k, -0.016 + math.sin(k * L_CAT) / k])
    d_tip = float(np.hypot(*(tip - [0.0, 0.01])))
    assert got["d_tip"][1] == pytest.approx(d_tip, rel=1e-12)
    assert got["d_body_mean"][1] == pytest.approx(np.abs(x).mean(), rel=1e-12)
    assert got["d_body_max"][1] == pytest.approx(np.abs(x).max(), rel=1e-12)
    assert got["objective"][1] == pytest.approx(d_tip + 0.5 * np.abs(x).mean(), rel=1e-12)


def test_base_after_hand_values():
    # Access up to the origin, 3 cm up, then 45 degrees to the upper right.
    vertices = np.array([[0.0, -0.02], [0.0, 0.0], [0.0, 0.03], [0.02, 0.05]])
    chain = _core.ArcChain(np.array([L_CAT]), EI)
    rail = _core.StepEvaluator(chain, _core.Polyline(vertices), 1.0, "rail")
    straight = _core.StepEvaluator(chain, _core.Polyline(vertices), 1.0, "straight")
    base, heading, m = np.array([0.0, 0.025]), math.pi / 2, np.zeros(1)
    # Rail: d + dd = 5.5 cm is 5 mm past the corner (at 5 cm) along (1, 1)/sqrt(2).
    p, h = rail.base_after(m, 0.045, base, heading, 0.01, 0.06)
    np.testing.assert_allclose(p, [0.005 / math.sqrt(2), 0.03 + 0.005 / math.sqrt(2)], rtol=1e-14)
    assert h == pytest.approx(math.pi / 4, rel=1e-14)
    # Straight: the base goes up to (0, 3.5 cm), 5 mm past the corner. The diagonal is
    # 5 mm / sqrt(2) away, the corner 5 mm: the diagonal's heading is taken.
    p, h = straight.base_after(m, 0.045, base, heading, 0.01, 0.06)
    np.testing.assert_allclose(p, [0.0, 0.035], rtol=0, atol=1e-17)
    assert h == pytest.approx(math.pi / 4, rel=1e-14)
    # With the target before the corner the diagonal is not in the prefix: still +y.
    p, h = straight.base_after(m, 0.045, base, heading, 0.01, 0.049)
    assert h == pytest.approx(math.pi / 2, rel=1e-14)
    assert rail.base_motion == "rail" and straight.base_motion == "straight"
    assert rail.gamma == 1.0 and rail.n_actuators == 1


@pytest.mark.parametrize("motion", ["rail", "straight"])
def test_base_after_equals_reference(motion):
    rng = np.random.default_rng(3)
    vertices = curved()
    ev = _core.StepEvaluator(
        _core.ArcChain(np.full(2, 0.01), EI), _core.Polyline(vertices), 1.0, motion
    )
    for _ in range(50):
        depth = rng.uniform(0.0, 0.05)
        base = ref.reference_path_point(vertices, [depth])[0] + rng.normal(0.0, 1e-3, 2)
        heading = rng.uniform(-math.pi, math.pi)
        dd = rng.uniform(0.0, 0.02)  # may run past the path end (it extends straight)
        target = rng.uniform(0.005, 0.07)
        p, h = ev.base_after(np.zeros(2), depth, base, heading, dd, target)
        p_ref, h_ref = ref.reference_base_after(vertices, depth, base, heading, dd, target, motion)
        np.testing.assert_allclose(p, p_ref, rtol=0, atol=1e-15)
        assert h == pytest.approx(h_ref, abs=1e-13)


@pytest.mark.parametrize("n", [1, 3])
@pytest.mark.parametrize("sampling", ["grid", "mc"])
def test_evaluator_equals_reference_on_a_dense_centerline(sampling, n):
    rng = np.random.default_rng([n, len(sampling), 3000])
    vertices = dense_s_curve()
    assert len(vertices) > 3000
    target = 0.045  # past the inflection: the body spans both bends
    lengths, depth, base, heading, moments, d_tn = step_state(vertices, n, target, rng)
    body = samples(sampling, 100, n, rng)
    actions = random_actions(moments, d_tn, 60, rng)
    evaluator = _core.StepEvaluator(_core.ArcChain(lengths, EI), _core.Polyline(vertices), 0.7)
    got = evaluator.evaluate(moments, depth, base, heading, target, body, actions)
    expected = ref.reference_evaluate(
        lengths, EI, vertices, moments, depth, base, heading, target, body, actions, 0.7
    )
    for key in KEYS:
        np.testing.assert_allclose(
            got[key], expected[key], rtol=1e-9, atol=1e-9 * L_CAT, err_msg=key
        )
    assert np.ptp(got["d_body_max"]) > 1e-3  # some bodies leave the vessel far behind
    # Same numbers in any batch and on any number of threads (which split
    # batches of at least 64 candidates each).
    many = np.vstack([actions, random_actions(moments, d_tn, 400, rng)])
    one = evaluator.evaluate(moments, depth, base, heading, target, body, many)
    three = evaluator.evaluate(moments, depth, base, heading, target, body, many, n_threads=3)
    alone = evaluator.evaluate(moments, depth, base, heading, target, body, many[7:8].copy())
    for key in KEYS:
        np.testing.assert_array_equal(one[key][:60], got[key], err_msg=key)
        np.testing.assert_array_equal(three[key], one[key], err_msg=key)
        assert alone[key][0] == got[key][7]


@pytest.mark.parametrize("motion", ["rail", "straight"])
def test_threads_give_bit_identical_results(motion):
    rng = np.random.default_rng(8)
    vertices = hairpin()
    lengths, depth, base, heading, moments, d_tn = step_state(vertices, 3, TARGETS["hairpin"], rng)
    ev = _core.StepEvaluator(_core.ArcChain(lengths, EI), _core.Polyline(vertices), 0.9, motion)
    actions = random_actions(moments, d_tn, 1001, rng)  # odd: uneven chunks
    for body in (samples("grid", 100, 3, rng), samples("mc", 100, 3, rng)):
        args = (moments, depth, base, heading, TARGETS["hairpin"], body, actions)
        one = ev.evaluate(*args, n_threads=1)
        for threads in (2, 3, 16):
            other = ev.evaluate(*args, n_threads=threads)
            for key in KEYS:
                np.testing.assert_array_equal(other[key], one[key], err_msg=f"{key}, {threads}")
        # A candidate's result does not depend on its batch either.
        alone = ev.evaluate(*args[:-1], np.ascontiguousarray(actions[500:501]))
        for key in KEYS:
            assert alone[key][0] == one[key][500]


def test_empty_batch():
    ev = _core.StepEvaluator(_core.ArcChain(np.full(2, 0.01), EI), _core.Polyline(curved()))
    got = ev.evaluate(np.zeros(2), 0.0, np.array([0.0, -L_CAT]), math.pi / 2, 0.03,
                      samples("grid", 10, 2, None), np.zeros((0, 3)), n_threads=2)  # fmt: skip
    assert all(got[key].shape == (0,) for key in KEYS)


# ---------------------------------------------------------------- action bounds


def test_action_bounds_hand_values():
    moments = np.array([0.5, -3.0, 2.0])
    lower, upper = _core.action_bounds(moments, 0.004, 1.0)
    # [min(-M_max, -|M_i|), max(M_max, |M_i|)] with M_max = 1; dd in [0.5, 2] * 4 mm.
    np.testing.assert_array_equal(lower, [-1.0, -3.0, -2.0, 0.002])
    np.testing.assert_array_equal(upper, [1.0, 3.0, 2.0, 0.008])
    # |M_i + dM_i| <= 2.5: dM in [-2.5 - M_i, 2.5 - M_i], intersected with the above.
    lower, upper = _core.action_bounds(moments, 0.004, 1.0, 2.5)
    np.testing.assert_array_equal(lower, [-1.0, 0.5, -2.0, 0.002])
    np.testing.assert_array_equal(upper, [1.0, 3.0, 0.5, 0.008])
    lower, upper = _core.action_bounds(np.zeros(2), 0.0, 5.0, math.inf)
    np.testing.assert_array_equal(lower, [-5.0, -5.0, 0.0])
    np.testing.assert_array_equal(upper, [5.0, 5.0, 0.0])


BAD_BOUNDS = [
    ((np.zeros(2, np.float32), 0.01, 1.0), TypeError, "moments must have dtype float64"),
    (([0.0], 0.01, 1.0), TypeError, "moments must be a numpy.ndarray of float64, got list"),
    ((np.zeros((1, 2)), 0.01, 1.0), ValueError, "moments must be 1-dimensional"),
    ((np.array([np.nan]), 0.01, 1.0), ValueError, "moments contains a non-finite value"),
    ((np.zeros(1), -0.01, 1.0), ValueError, "tip_to_target must be >= 0"),
    ((np.zeros(1), np.inf, 1.0), ValueError, "tip_to_target must be finite"),
    ((np.zeros(1), 0.01, 0.0), ValueError, "moment_step_max must be positive"),
    ((np.zeros(1), 0.01, np.nan), ValueError, "moment_step_max must be finite"),
    (
        (np.zeros(1), 0.01, 1.0, 0.0),
        ValueError,
        r"moment_limit must be positive \(inf for no limit\)",
    ),
    ((np.zeros(1), 0.01, 1.0, np.nan), ValueError, "moment_limit must be positive"),
]


@pytest.mark.parametrize(("args", "exc", "match"), BAD_BOUNDS)
def test_action_bounds_rejects_bad_input(args, exc, match):
    with pytest.raises(exc, match=match):
        _core.action_bounds(*args)


# ---------------------------------------------------------------- bad input


@pytest.fixture
def evaluator() -> _core.StepEvaluator:
    return _core.StepEvaluator(_core.ArcChain(np.full(2, 0.01), EI), _core.Polyline(curved()))


GOOD = {
    "moments": np.zeros(2),
    "depth": 0.0,
    "base": np.array([0.0, -L_CAT]),
    "heading": math.pi / 2,
    "target_arc": 0.03,
    "body_samples": np.array([0.005, 0.01, L_CAT]),
    "actions": np.zeros((4, 3)),
}

BAD_EVALUATE = [
    ({"moments": np.zeros(3)}, ValueError, r"moments must have 2 entries, got shape \(3,\)"),
    ({"moments": np.zeros(1)}, ValueError, r"moments must have 2 entries, got shape \(1,\)"),
    (
        {"moments": np.zeros(2, np.float32)},
        TypeError,
        "moments must have dtype float64, got float32",
    ),
    ({"moments": np.zeros(2, np.int64)}, TypeError, "moments must have dtype float64, got int64"),
    ({"moments": np.zeros(2, object)}, TypeError, "moments must have dtype float64, got object"),
    ({"moments": np.zeros(2, ">f8")}, TypeError, "moments must have dtype float64, got >f8"),
    ({"moments": np.zeros(4)[::2]}, ValueError, "moments must be C-contiguous"),
    ({"moments": np.array([0.0, np.nan])}, ValueError, "moments contains a non-finite value"),
    ({"moments": [0.0, 0.0]}, TypeError, "moments must be a numpy.ndarray of float64, got list"),
    ({"base": np.zeros(3)}, ValueError, r"base must have 2 entries, got shape \(3,\)"),
    ({"base": np.array([np.inf, 0.0])}, ValueError, "base contains a non-finite value"),
    ({"base": np.zeros(2, np.int64)}, TypeError, "base must have dtype float64"),
    ({"depth": np.nan}, ValueError, "depth must be finite"),
    ({"heading": np.inf}, ValueError, "heading must be finite"),
    ({"target_arc": np.nan}, ValueError, "target_arc must be finite"),
    (
        {"body_samples": np.array([0.0, 0.01])},
        ValueError,
        r"body_samples must lie in \(0, catheter length\]",
    ),
    ({"body_samples": np.array([-0.01])}, ValueError, r"body_samples\[0\] = -0.01"),
    ({"body_samples": np.array([0.01, 0.0201])}, ValueError, r"body_samples\[1\] = 0.0201"),
    ({"body_samples": np.array([])}, ValueError, "body_samples must not be empty"),
    ({"body_samples": np.array([np.nan])}, ValueError, "body_samples contains a non-finite value"),
    ({"body_samples": np.full((2, 1), 0.01)}, ValueError, "body_samples must be 1-dimensional"),
    ({"body_samples": np.full(4, 0.01)[::2]}, ValueError, "body_samples must be C-contiguous"),
    (
        {"body_samples": np.full(2, 0.01, np.float32)},
        TypeError,
        "body_samples must have dtype float64",
    ),
    ({"actions": np.zeros((4, 2))}, ValueError, r"actions must have 3 columns, got shape \(4, 2\)"),
    ({"actions": np.zeros((4, 4))}, ValueError, r"actions must have 3 columns, got shape \(4, 4\)"),
    ({"actions": np.zeros(3)}, ValueError, r"actions must be 2-dimensional, got shape \(3,\)"),
    (
        {"actions": np.zeros((4, 3), np.float32)},
        TypeError,
        "actions must have dtype float64, got float32",
    ),
    (
        {"actions": np.zeros((4, 3), np.int64)},
        TypeError,
        "actions must have dtype float64, got int64",
    ),
    (
        {"actions": np.zeros((4, 3), object)},
        TypeError,
        "actions must have dtype float64, got object",
    ),
    ({"actions": np.zeros((4, 6))[:, ::2]}, ValueError, "actions must be C-contiguous"),
    ({"actions": np.asfortranarray(np.zeros((4, 3)))}, ValueError, "actions must be C-contiguous"),
    (
        {"actions": np.array([[0.0, 0.0, np.inf]])},
        ValueError,
        "actions contains a non-finite value",
    ),
    (
        {"actions": np.array([[np.nan, 0.0, 0.0]])},
        ValueError,
        "actions contains a non-finite value",
    ),
    ({"n_threads": 0}, ValueError, "n_threads must be >= 1"),
    ({"n_threads": -2}, ValueError, "n_threads must be >= 1"),
    ({"n_threads": 1.5}, TypeError, "incompatible function arguments"),
]


@pytest.mark.parametrize(("change", "exc", "match"), BAD_EVALUATE)
def test_evaluate_rejects_bad_input(evaluator, change, exc, match):
    with pytest.raises(exc, match=match):
        evaluator.evaluate(**{**GOOD, **change})


BAD_BASE_AFTER = [
    ({"moments": np.zeros(3)}, ValueError, "moments must have 2 entries"),
    ({"base": np.zeros(2, np.float32)}, TypeError, "base must have dtype float64"),
    ({"dd": np.nan}, ValueError, "dd must be finite"),
    ({"depth": np.inf}, ValueError, "depth must be finite"),
    ({"target_arc": np.nan}, ValueError, "target_arc must be finite"),
    ({"heading": np.nan}, ValueError, "heading must be finite"),
]


@pytest.mark.parametrize(("change", "exc", "match"), BAD_BASE_AFTER)
def test_base_after_rejects_bad_input(evaluator, change, exc, match):
    good = {"moments": np.zeros(2), "depth": 0.0, "base": np.zeros(2), "heading": 0.0}
    good |= {"dd": 0.001, "target_arc": 0.03}
    with pytest.raises(exc, match=match):
        evaluator.base_after(**{**good, **change})


def test_evaluator_rejects_bad_construction():
    chain, path = _core.ArcChain(np.full(2, 0.01), EI), _core.Polyline(curved())
    with pytest.raises(TypeError, match="path must be a Polyline"):
        _core.StepEvaluator(chain, None)
    with pytest.raises(TypeError, match="incompatible constructor arguments"):
        _core.StepEvaluator(chain, curved())  # an array is not a Polyline
    with pytest.raises(TypeError, match="incompatible constructor arguments"):
        _core.StepEvaluator(None, path)
    for gamma in (-0.1, np.nan, np.inf):
        with pytest.raises(ValueError, match="gamma must be finite and >= 0"):
            _core.StepEvaluator(chain, path, gamma)
    with pytest.raises(ValueError, match="base_motion must be 'rail' or 'straight', got 'curvy'"):
        _core.StepEvaluator(chain, path, 1.0, "curvy")


BAD_REFERENCE = [
    ({"moments": np.zeros(3)}, ValueError, r"moments must have shape \(2,\), got \(3,\)"),
    ({"actions": np.zeros((4, 2))}, ValueError, r"actions must have shape \(N, 3\)"),
    (
        {"body_samples": np.array([0.0])},
        ValueError,
        r"body_samples must lie in \(0, catheter length",
    ),
    (
        {"body_samples": np.array([0.03])},
        ValueError,
        r"body_samples must lie in \(0, catheter length",
    ),
    ({"vertices": np.zeros((1, 2))}, ValueError, "vertices must have at least 2 rows"),
    ({"vertices": np.zeros((2, 2))}, ValueError, "vertices 0 and 1 coincide"),
    ({"vertices": [[0.0, 0.0], ["a", 1.0]]}, TypeError, "vertices must be an array of numbers"),
    ({"section_lengths": np.array([0.01, -0.01])}, ValueError, "section_lengths must be positive"),
    ({"EI": 0.0}, ValueError, "EI must be positive"),
    ({"depth": np.nan}, ValueError, "depth must be finite"),
    ({"gamma": -1.0}, ValueError, "gamma must be >= 0"),
    ({"base_motion": "curvy"}, ValueError, "base_motion must be 'rail' or 'straight'"),
]


@pytest.mark.parametrize("batched", [False, True])
@pytest.mark.parametrize(("change", "exc", "match"), BAD_REFERENCE)
def test_reference_rejects_bad_input(change, exc, match, batched):
    good = {"section_lengths": np.full(2, 0.01), "EI": EI, "vertices": curved()} | GOOD
    fn = ref.reference_evaluate_batched if batched else ref.reference_evaluate
    with pytest.raises(exc, match=match):
        fn(**{**good, **change})


# ---------------------------------------------------------------- distance modes


@pytest.fixture
def hierarchy_mode():
    """Switch the core to the hierarchy-only distance mode for one test."""
    assert _core.distance_mode() == "certified"
    _core.set_distance_mode("hierarchy")
    try:
        yield
    finally:
        _core.set_distance_mode("certified")


@pytest.mark.parametrize("n", [1, 3])
def test_distance_modes_give_bit_identical_evaluations(n):
    # The certified dense path and the hierarchy alone: the same values, to the
    # bit, on a dense centerline where most body samples are certified.
    rng = np.random.default_rng([n, 77])
    vertices = dense_s_curve()
    lengths, depth, base, heading, moments, d_tn = step_state(vertices, n, 0.045, rng)
    body = samples("grid", 100, n, rng)
    actions = random_actions(moments, d_tn, 200, rng)
    args = (moments, depth, base, heading, 0.045, body, actions)
    chain = _core.ArcChain(lengths, EI)
    certified = _core.StepEvaluator(chain, _core.Polyline(vertices), 0.7).evaluate(*args)
    _core.set_distance_mode("hierarchy")
    try:
        path = _core.Polyline(vertices)
        plain = _core.StepEvaluator(chain, path, 0.7).evaluate(*args, n_threads=2)
        assert not path.has_clearance_index  # the hierarchy mode never builds it
    finally:
        _core.set_distance_mode("certified")
    for key in KEYS:
        np.testing.assert_array_equal(plain[key], certified[key], err_msg=key)


def test_clearance_index_is_built_lazily_on_the_first_dense_query():
    path = _core.Polyline(dense_s_curve())
    pts = np.array([[0.001, 0.002], [-0.01, 0.01]])
    assert not path.has_clearance_index
    path.points_at(np.array([0.01]))
    path.tangents_at(np.array([0.01]))
    path.nearest_arc_length(pts, path.length)
    path.distance(pts, 0.0005)  # a prefix of a few segments is scanned
    assert not path.has_clearance_index
    path.distance(pts, path.length)
    assert path.has_clearance_index
    # The evaluator builds it before its threads start, once.
    other = _core.Polyline(dense_s_curve())
    rng = np.random.default_rng(5)
    lengths, depth, base, heading, moments, d_tn = step_state(dense_s_curve(), 2, 0.045, rng)
    ev = _core.StepEvaluator(_core.ArcChain(lengths, EI), other)
    ev.evaluate(moments, depth, base, heading, 0.045, samples("grid", 20, 2, rng),
                random_actions(moments, d_tn, 300, rng), n_threads=3)  # fmt: skip
    assert other.has_clearance_index


def test_hierarchy_mode_distances_equal_certified_ones(hierarchy_mode):
    rng = np.random.default_rng(3)
    vertices = dense_s_curve()
    pts = vertices[rng.integers(0, len(vertices), 500)] + rng.normal(0, 0.002, (500, 2))
    plain = _core.Polyline(vertices).distance(pts, 0.04)
    _core.set_distance_mode("certified")
    certified = _core.Polyline(vertices).distance(pts, 0.04)
    np.testing.assert_array_equal(plain, certified)


@pytest.mark.parametrize(
    ("mode", "exc", "match"),
    [
        ("fast", ValueError, "mode must be 'certified' or 'hierarchy', got 'fast'"),
        (b"hierarchy", TypeError, "mode must be a str, 'certified' or 'hierarchy', got bytes"),
        (1, TypeError, "mode must be a str"),
    ],
)
def test_set_distance_mode_rejects_bad_modes(mode, exc, match):
    with pytest.raises(exc, match=match):
        _core.set_distance_mode(mode)
    assert _core.distance_mode() == "certified"


# ---------------------------------------------------------------- strict scalars, finite results


def test_evaluator_takes_ints_and_numpy_numbers_as_numbers(evaluator):
    good = {**GOOD, "depth": 0, "heading": np.float32(math.pi / 2), "target_arc": np.float64(0.03)}
    got = evaluator.evaluate(**good, n_threads=np.int64(2))
    want = evaluator.evaluate(**GOOD)
    for key in KEYS:
        np.testing.assert_array_equal(got[key], want[key])
    chain = _core.ArcChain(np.full(2, 0.01), EI)
    assert _core.StepEvaluator(chain, _core.Polyline(curved()), 1).gamma == 1.0


BAD_SCALARS = [
    ({"depth": True}, "depth must be a real number \\(int or float\\), got bool"),
    ({"heading": 1 + 2j}, "heading must be a real number \\(int or float\\), got complex"),
    ({"heading": np.complex128(1.0)}, "heading must be a real number .* got complex128"),
    ({"target_arc": "0.03"}, "target_arc must be a real number .* got str"),
    ({"target_arc": np.bool_(True)}, "target_arc must be a real number .* got bool"),
    ({"n_threads": True}, "n_threads must be an int, got bool"),
    ({"n_threads": 2.0}, "n_threads must be an int, got float"),
]


@pytest.mark.parametrize(("change", "match"), BAD_SCALARS)
def test_evaluate_rejects_bool_complex_and_str_numbers(evaluator, change, match):
    with pytest.raises(TypeError, match=match):
        evaluator.evaluate(**{**GOOD, **change})


def test_scalar_type_errors_name_the_argument_everywhere(evaluator):
    chain = _core.ArcChain(np.full(2, 0.01), EI)
    path = _core.Polyline(curved())
    with pytest.raises(
        TypeError, match="base_motion must be a str, 'rail' or 'straight', got bytes"
    ):
        _core.StepEvaluator(chain, path, 1.0, b"rail")
    with pytest.raises(TypeError, match=r"gamma must be a real number .* got bool"):
        _core.StepEvaluator(chain, path, True)
    with pytest.raises(TypeError, match=r"bending_stiffness must be a real number .* got bool"):
        _core.ArcChain(np.full(2, 0.01), True)
    with pytest.raises(TypeError, match=r"heading must be a real number .* got complex"):
        chain.tip(np.zeros(2), np.zeros(2), 1j)
    with pytest.raises(TypeError, match=r"s_max must be a real number .* got bool"):
        path.distance(np.zeros((1, 2)), True)
    with pytest.raises(TypeError, match=r"s_max must be a real number .* got complex"):
        path.nearest_arc_length(np.zeros((1, 2)), 1j)
    with pytest.raises(TypeError, match=r"tip_to_target must be a real number .* got complex128"):
        _core.action_bounds(np.zeros(2), np.complex128(0.01), 1.0)
    with pytest.raises(TypeError, match=r"moment_limit must be a real number .* got bool"):
        _core.action_bounds(np.zeros(2), 0.01, 1.0, True)
    with pytest.raises(TypeError, match=r"dd must be a real number .* got str"):
        evaluator.base_after(np.zeros(2), 0.0, np.zeros(2), 0.0, "1", 0.03)


def test_polyline_rejects_non_finite_lengths():
    # The length of [0, 0] -> [1e200, 0] overflows: refused, not inf.
    with pytest.raises(ValueError, match="vertices 0 and 1 are too far apart"):
        _core.Polyline(np.array([[0.0, 0.0], [1e200, 0.0]]))
    with pytest.raises(ValueError, match="vertices 1 and 2 are too close"):
        _core.Polyline(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1e-170]]))
    with pytest.raises(ValueError, match="vertices span too large a range"):
        _core.Polyline(np.array([[-1e154, 0.0], [0.0, 0.0], [1e154, 0.0]]))


def test_arc_chain_rejects_a_stiffness_whose_inverse_overflows():
    with pytest.raises(ValueError, match="bending_stiffness is too small"):
        _core.ArcChain(np.full(2, 0.01), 5e-324)


def test_huge_moments_are_refused_not_nan(evaluator):
    bad = {**GOOD, "moments": np.array([1e308, 0.0]), "actions": np.array([[1e308, 0.0, 0.0]])}
    with pytest.raises(ValueError, match=r"moments \+ actions\[0\] too large"):
        evaluator.evaluate(**bad)
    # Large but finite turning is fine: the shape wraps around, finite.
    big = {**GOOD, "moments": np.array([1e12, 0.0])}
    got = evaluator.evaluate(**big)
    assert all(np.isfinite(got[key]).all() for key in KEYS)
    with pytest.raises(ValueError, match="not finite"):
        _core.action_bounds(np.array([1e308]), 1e308, 1.7e308, 1.7e308)
