"""Geometry of the core: the arc chain and the centerline, against closed forms.

Expected values come from formulas written out in this file (the paper's
(P 3)-(P 5) radius-of-curvature form, rotated and moved by (P 10)-(P 11), hand
computed polyline values) or from the brute-force NumPy reference
``catsim.testing.reference``, which is itself checked here against hand values. The core
uses the sinc form and a bounding-volume hierarchy, so agreement is not a
tautology.
"""

from __future__ import annotations

import ast
import math
import pickle
from pathlib import Path

import numpy as np
import pytest

from catsim import Catheter, Centerline, _core
from catsim.testing import reference as ref

R_CM, E_PA = 0.4, 1e8
#: EI of the method.md section 0 catheter, written out: E pi r^4 / 4 with r in metres.
EI = E_PA * math.pi * 0.004**4 / 4.0


# ---------------------------------------------------------------- closed forms


def paper_local(M: float, ei: float, s: float) -> tuple[float, float]:
    """(P 4-5) in the section frame (heading +y); curvature > 0 turns towards -x."""
    rho = ei / M
    return -rho * (1.0 - math.cos(M * s / ei)), rho * math.sin(M * s / ei)


def to_world(local: tuple[float, float], origin: np.ndarray, theta: float) -> np.ndarray:
    """(P 10-11): rotate the +y frame to heading theta, then translate."""
    a = theta - math.pi / 2.0
    x, y = local
    return origin + np.array([math.cos(a) * x - math.sin(a) * y, math.sin(a) * x + math.cos(a) * y])


def chained(lengths, moments, ei, base, theta, s_values) -> tuple[np.ndarray, float]:
    """Chain (P 4-5) over the sections; points at s_values (in [0, l]) and tip heading."""
    starts = np.concatenate([[0.0], np.cumsum(lengths)])
    origins, headings = [np.asarray(base, dtype=float)], [theta]
    for li, Mi in zip(lengths, moments, strict=True):
        origins.append(to_world(paper_local(Mi, ei, li), origins[-1], headings[-1]))
        headings.append(headings[-1] + Mi * li / ei)
    out = []
    for s in s_values:
        i = min(int(np.searchsorted(starts[1:], s)), len(lengths) - 1)
        out.append(to_world(paper_local(moments[i], ei, s - starts[i]), origins[i], headings[i]))
    return np.array(out), headings[-1]


# ---------------------------------------------------------------- arc chain


@pytest.mark.parametrize("M", [-9.0, -5.0, -1.0, -0.01, 0.3, 2.0, 5.0, 9.0])
@pytest.mark.parametrize(("base", "heading"), [((0.0, 0.0), math.pi / 2), ((1.5, -2.0), 0.3)])
def test_one_actuator_tip_is_paper_P3(M, base, heading):
    cat = Catheter(length=2.0, radius=R_CM, youngs_modulus=E_PA, n_actuators=1)
    tip, tip_heading = cat.tip([M], base=base, heading=heading)
    # (P 3) in cm: radius of curvature rho = EI / M (m) = 100 EI / M (cm), l = 2 cm.
    rho = 100.0 * EI / M
    local = (-rho * (1.0 - math.cos(2.0 / rho)), rho * math.sin(2.0 / rho))
    expected = to_world(local, np.array(base), heading)
    np.testing.assert_allclose(tip, expected, rtol=0, atol=1e-12 * 4.0)
    assert tip_heading == pytest.approx(heading + M * 0.02 / EI, rel=0, abs=1e-12)


@pytest.mark.parametrize("impl", ["catheter", "reference"])
@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_n_actuators_match_chained_paper_form(impl, n):
    rng = np.random.default_rng(100 + n)
    for trial in range(10):
        lengths_cm = rng.uniform(0.2, 1.0, n)
        moments = rng.uniform(0.05, 8.0, n) * rng.choice([-1.0, 1.0], n)
        base_cm = rng.uniform(-2.0, 2.0, 2)
        theta = rng.uniform(-math.pi, math.pi)
        l_cm = float(lengths_cm.sum())
        ends = np.cumsum(lengths_cm)
        s_cm = np.sort(np.concatenate([[0.0], ends, rng.uniform(0.0, l_cm, 20)]))
        expected, heading = chained(lengths_cm / 100, moments, EI, base_cm / 100, theta, s_cm / 100)
        if impl == "catheter":
            cat = Catheter(l_cm, R_CM, E_PA, section_lengths=lengths_cm)
            got = cat.shape(moments, s=s_cm, base=base_cm, heading=theta) / 100
            tip_heading = cat.tip(moments, base=base_cm, heading=theta)[1]
        else:
            got = ref.reference_shape(
                lengths_cm / 100, EI, moments, s_cm / 100, base_cm / 100, theta
            )
            tip_heading = ref.reference_tip(lengths_cm / 100, EI, moments, base_cm / 100, theta)[1]
        # 1e-12 relative to the scale of the coordinates (catheter length, base offset).
        scale = max(l_cm, float(np.abs(base_cm).max())) / 100
        np.testing.assert_allclose(
            got, expected, rtol=0, atol=1e-12 * scale, err_msg=f"trial {trial}"
        )
        assert tip_heading == pytest.approx(heading, rel=1e-13, abs=1e-13)


@pytest.mark.parametrize("eps", [1e-9, -1e-9])
def test_tiny_moments_approach_the_straight_limit(eps):
    cat = Catheter(2.0, R_CM, E_PA, n_actuators=3)
    s = np.linspace(0.0, 2.0, 41)
    for moments in ([eps, eps, eps], [eps, -eps, 0.0], [0.0, eps, 0.0]):
        pts = cat.shape(moments, s=s, base=(0.0, 0.0), heading=math.pi / 2)
        assert np.all(np.isfinite(pts))
        straight = np.column_stack([np.zeros_like(s), s])
        # A curve of |curvature| <= k departs from its tangent line by at most k s^2 / 2.
        k = abs(eps) / EI / 100.0  # 1/cm
        bound = k * s**2 / 2.0 * (1.0 + 1e-9) + 1e-15
        assert np.all(np.hypot(*(pts - straight).T) <= bound)
    # Same sign everywhere: the tip is off the line by k l^2 / 2 to first order, to the left
    # (-x) for a counter-clockwise (positive) bend.
    tip, _ = cat.tip([eps] * 3)
    k = eps / EI / 100.0
    assert tip[0] == pytest.approx(-k * 2.0**2 / 2.0, rel=1e-6)


def test_zero_moments_are_straight_without_nan():
    cat = Catheter(2.0, R_CM, E_PA, n_actuators=4)
    s = np.linspace(0.0, 2.0, 9)
    pts = cat.shape(np.zeros(4), s=s, base=(1.0, 1.0), heading=0.25)
    expected = np.array([1.0, 1.0]) + s[:, None] * np.array([math.cos(0.25), math.sin(0.25)])
    np.testing.assert_allclose(pts, expected, rtol=0, atol=1e-15)
    # A relaxed section between bent ones: the paper's form is undefined there (EI/0),
    # the core and the reference must still give the chained answer.
    lengths = np.full(3, 0.02 / 3)
    moments = np.array([2.0, 0.0, -3.0])
    s_m = np.linspace(0.0, 0.02, 13)
    base_pose = (np.zeros(2), math.pi / 2)
    core = _core.ArcChain(lengths, EI).points(moments, s_m, *base_pose)
    reference = ref.reference_shape(lengths, EI, moments, s_m, *base_pose)
    # Chain by hand: section 2 is the straight continuation of section 1's end pose.
    p1 = to_world(paper_local(2.0, EI, lengths[0]), np.zeros(2), math.pi / 2)
    h1 = math.pi / 2 + 2.0 * lengths[0] / EI
    mid = p1 + 0.5 * lengths[1] * np.array([math.cos(h1), math.sin(h1)])
    j = int(np.argmin(np.abs(s_m - 1.5 * lengths[0])))
    assert s_m[j] == pytest.approx(1.5 * lengths[0], rel=1e-14)
    for got in (core, reference):
        assert np.all(np.isfinite(got))
        np.testing.assert_allclose(got[j], mid, rtol=0, atol=1e-15)


def test_inextensible_polyline_length():
    cat = Catheter(2.0, R_CM, E_PA, section_lengths=[0.5, 0.7, 0.8])
    pts = cat.shape([3.0, -6.0, 4.5], s=np.linspace(0.0, 2.0, 10_000))
    length = np.hypot(*np.diff(pts, axis=0).T).sum()
    assert length == pytest.approx(2.0, rel=1e-6)


@pytest.mark.parametrize("a", [0.5, 3.0, -4.0])
def test_opposite_moments_make_an_s_curve(a):
    cat = Catheter(2.0, R_CM, E_PA, n_actuators=2)
    base, theta = np.array([0.3, -0.4]), 1.1
    tip, tip_heading = cat.tip([a, -a], base=base, heading=theta)
    assert tip_heading == pytest.approx(theta, abs=1e-13)
    # Two mirrored arcs of curvature k over h = 1 cm: the tip lies at
    # (-2 (1 - cos kh) / k, 2 sin(kh) / k) in the base frame (heading +y).
    k, h = a / EI / 100.0, 1.0
    expected = to_world((-2 * (1 - math.cos(k * h)) / k, 2 * math.sin(k * h) / k), base, theta)
    np.testing.assert_allclose(tip, expected, rtol=0, atol=1e-12)
    assert abs(-2 * (1 - math.cos(k * h)) / k) > 1e-3  # really an S, not a straight line


def test_unit_check_value_of_method_section_0():
    cat = Catheter(length=2.0, radius=0.4, youngs_modulus=1e8, n_actuators=1)
    assert cat.bending_stiffness == pytest.approx(0.020106, rel=1e-5)
    kappa = cat.curvature([5.0])
    assert kappa.shape == (1,)
    assert kappa[0] == pytest.approx(2.487, rel=2e-4)  # the rounded value of method.md
    assert kappa[0] == pytest.approx(5.0 / EI / 100.0, rel=1e-12)
    # The same through the shape: the tip turns by kappa l = 2.487 1/cm * 2 cm.
    _, heading = cat.tip([5.0], heading=math.pi / 2)
    assert (heading - math.pi / 2) / 2.0 == pytest.approx(2.487, rel=2e-4)


# ---------------------------------------------------------------- centerline: hand values

#: Two segments, lengths 5 and 6: (0,0) -> (3,4) -> (3,10), in cm.
BENT = [[0.0, 0.0], [3.0, 4.0], [3.0, 10.0]]


def test_centerline_queries_against_hand_values():
    cl = Centerline(BENT)
    assert len(cl) == 3
    assert cl.length == pytest.approx(11.0, rel=1e-15)
    np.testing.assert_allclose(cl.arc_lengths, [0.0, 5.0, 11.0], rtol=1e-15)
    np.testing.assert_allclose(cl.point(2.5), [1.5, 2.0], rtol=1e-15)
    np.testing.assert_allclose(cl.point(8.0), [3.0, 7.0], rtol=1e-15)
    np.testing.assert_allclose(cl.point([0.0, 5.0, 11.0]), BENT, rtol=0, atol=1e-15)
    # Beyond the ends the end segments continue straight.
    np.testing.assert_allclose(cl.point(-1.0), [-0.6, -0.8], rtol=1e-15)
    np.testing.assert_allclose(cl.point(12.0), [3.0, 11.0], rtol=1e-15)
    np.testing.assert_allclose(cl.tangent(2.5), [0.6, 0.8], rtol=1e-15)
    np.testing.assert_allclose(cl.tangent(5.0), [0.6, 0.8], rtol=1e-15)  # incoming at a vertex
    np.testing.assert_allclose(cl.tangent(5.0 + 1e-9), [0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(cl.tangent([-3.0, 20.0]), [[0.6, 0.8], [0.0, 1.0]], atol=1e-15)
    assert cl.point(2.5).shape == (2,)
    assert cl.point([2.5]).shape == (1, 2)


def test_with_access_prepends_a_straight_segment():
    ext = Centerline(BENT).with_access(2.0)
    np.testing.assert_allclose(ext.points[0], [-1.2, -1.6], rtol=1e-15)
    np.testing.assert_allclose(ext.points[1:], BENT, rtol=0)
    assert ext.length == pytest.approx(13.0, rel=1e-15)
    np.testing.assert_allclose(ext.point(2.0), [0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(ext.tangent(1.0), [0.6, 0.8], rtol=1e-15)


#: (point, s_max, distance, nearest arc length) on BENT, worked out by hand.
BENT_CASES = [
    ((-3.0, -4.0), 11.0, 5.0, 0.0),  # behind the start: distance to the first vertex
    ((4.0, -3.0), 11.0, 5.0, 0.0),  # perpendicular to the first segment at its start
    ((3.0, 4.0), 2.5, 2.5, 2.5),  # prefix ends mid-segment, at (1.5, 2)
    ((3.0, 8.0), 5.0, 4.0, 5.0),  # prefix ends exactly at the corner
    ((3.0, 8.0), 7.0, 2.0, 7.0),  # prefix ends inside the second segment, at (3, 6)
    ((4.0, 8.0), 11.0, 1.0, 9.0),  # beside the second segment
    ((3.0, 14.0), 11.0, 4.0, 11.0),  # beyond the end
    ((3.0, 14.0), 50.0, 4.0, 11.0),  # s_max beyond the length is clamped
    ((6.0, 8.0), -1.0, 10.0, 0.0),  # s_max below 0: the prefix is the start point
]


@pytest.mark.parametrize(("point", "s_max", "dist", "arc"), BENT_CASES)
@pytest.mark.parametrize("impl", ["centerline", "polyline", "reference"])
def test_prefix_distance_hand_values(impl, point, s_max, dist, arc):
    pts = np.array([point])
    if impl == "centerline":
        cl = Centerline(BENT)
        got_d, got_s = cl.distance(pts, s_max), cl.nearest_arc_length(pts, s_max)
    elif impl == "polyline":
        poly = _core.Polyline(np.array(BENT))
        got_d, got_s = poly.distance(pts, s_max), poly.nearest_arc_length(pts, s_max)
    else:
        got_d = ref.reference_prefix_distance(BENT, pts, s_max)
        got_s = ref.reference_nearest_arc_length(BENT, pts, s_max)
    assert got_d.shape == (1,)
    assert got_d[0] == pytest.approx(dist, rel=1e-14, abs=1e-14)
    assert got_s[0] == pytest.approx(arc, rel=1e-14, abs=1e-14)


#: Up 10, across 0.5, down 10: a hairpin whose legs are 0.5 apart.
HAIRPIN = [[0.0, 0.0], [0.0, 10.0], [0.5, 10.0], [0.5, 0.0]]


@pytest.mark.parametrize(
    ("s_max", "dist", "arc"),
    [
        (20.5, 0.1, 15.5),  # whole path: the return leg at (0.5, 5) is nearest
        (15.0, 0.4, 5.0),  # return leg ends at y = 5.5: (0.5, 5.5) is 0.51 away, the first leg wins
        (10.25, 0.4, 5.0),  # the prefix stops on the crossing segment
        (16.0, 0.1, 15.5),  # return leg reaches y = 4.5, past the foot (0.5, 5)
    ],
)
def test_hairpin_prefix_hand_values(s_max, dist, arc):
    cl = Centerline(HAIRPIN)
    pts = np.array([[0.4, 5.0]])
    assert cl.distance(pts, s_max)[0] == pytest.approx(dist, rel=1e-13)
    assert cl.nearest_arc_length(pts, s_max)[0] == pytest.approx(arc, rel=1e-13)
    assert ref.reference_prefix_distance(HAIRPIN, pts, s_max)[0] == pytest.approx(dist, rel=1e-13)


# ---------------------------------------------------------------- centerline: brute force


def random_polyline(rng: np.random.Generator, n: int, kind: str) -> np.ndarray:
    """Random test paths in cm: a wiggly walk, a dense hairpin, or a dense spiral."""
    if kind == "walk":
        turns = np.cumsum(rng.normal(0.0, 0.8, n - 1))
        steps = rng.uniform(0.05, 1.0, n - 1)[:, None] * np.column_stack(
            [np.cos(turns), np.sin(turns)]
        )
        return np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)]) + rng.uniform(-1, 1, 2)
    t = np.linspace(0.0, 1.0, n)
    if kind == "hairpin":  # up, a tight U-turn, back down 0.3 cm away from the way up
        u = np.clip((t - 0.45) / 0.1, 0.0, 1.0) * math.pi
        y = np.where(t < 0.45, t / 0.45, np.where(t > 0.55, (1.0 - t) / 0.45, 1.0)) * 5.0
        return np.column_stack([0.15 - 0.15 * np.cos(u), y + 0.15 * np.sin(u)])
    angle = 6.0 * math.pi * t  # spiral: three turns, so each point has several near passes
    return np.column_stack([(1.0 + 2.0 * t) * np.cos(angle), (1.0 + 2.0 * t) * np.sin(angle)])


@pytest.mark.parametrize(
    ("kind", "n"), [("walk", 2), ("walk", 7), ("walk", 60), ("hairpin", 400), ("spiral", 3000)]
)
def test_prefix_distance_equals_brute_force(kind, n):
    rng = np.random.default_rng(n)
    v = random_polyline(rng, n, kind)
    cl = Centerline(v)
    poly = _core.Polyline(v / 100.0)
    lo, hi = v.min(axis=0) - 1.0, v.max(axis=0) + 1.0
    pts = rng.uniform(lo, hi, (300, 2))
    # Points behind the start, on the path and exactly on vertices too.
    back = v[0] - (v[1] - v[0]) * rng.uniform(0.1, 3.0, (20, 1))
    pts = np.vstack([pts, back, cl.point(rng.uniform(0, cl.length, 20)), v[:: max(1, n // 10)]])
    arcs = cl.arc_lengths
    mids = arcs[:-1] + rng.uniform(0.0, 1.0, arcs.size - 1) * np.diff(arcs)
    s_values = [-1.0, 0.0, cl.length, 2 * cl.length, *arcs[1:-1][:5], *rng.choice(mids, 8)]
    scale = float(np.abs(v).max()) + 1.0
    for s_max in s_values:
        expected = ref.reference_prefix_distance(v, pts, s_max)
        np.testing.assert_allclose(cl.distance(pts, s_max), expected, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(
            poly.distance(pts / 100, s_max / 100), expected / 100, rtol=0, atol=1e-14 * scale
        )
        # The nearest arc length is checked through the point it names: at that arc
        # length the path is exactly as far away as the distance (ties are then harmless).
        s_near = cl.nearest_arc_length(pts, s_max)
        assert np.all(s_near >= -1e-12) and np.all(
            s_near <= min(max(s_max, 0.0), cl.length) + 1e-12
        )
        np.testing.assert_allclose(
            np.hypot(*(cl.point(s_near) - pts).T), expected, rtol=0, atol=1e-11 * scale
        )


def test_reference_path_lookups_match_hand_values():
    np.testing.assert_allclose(
        ref.reference_path_point(BENT, [-1.0, 2.5, 5.0, 8.0, 12.0]),
        [[-0.6, -0.8], [1.5, 2.0], [3.0, 4.0], [3.0, 7.0], [3.0, 11.0]],
        rtol=1e-15,
        atol=1e-15,
    )
    np.testing.assert_allclose(
        ref.reference_path_heading(BENT, [0.0, 2.5, 5.0, 5.5, 30.0]),
        [math.atan2(4, 3)] * 3 + [math.pi / 2] * 2,
        rtol=1e-15,
    )


# ---------------------------------------------------------------- bad input: _core

F64 = np.float64


def _arc_chain() -> _core.ArcChain:
    return _core.ArcChain(np.full(2, 0.01), EI)


BAD_ARC_CHAIN = [
    ([0.01], EI, TypeError, "section_lengths must be a numpy.ndarray of float64, got list"),
    (
        np.array([0.01], np.float32),
        EI,
        TypeError,
        "section_lengths must have dtype float64, got float32",
    ),
    (np.array([1]), EI, TypeError, "section_lengths must have dtype float64, got int64"),
    (
        np.array([0.01], dtype=object),
        EI,
        TypeError,
        "section_lengths must have dtype float64, got object",
    ),
    (np.ones((1, 1)), EI, ValueError, r"section_lengths must be 1-dimensional, got shape \(1, 1\)"),
    (np.ones(4)[::2], EI, ValueError, "section_lengths must be C-contiguous"),
    (np.array([]), EI, ValueError, "section_lengths must not be empty"),
    (np.array([0.01, 0.0]), EI, ValueError, r"section_lengths\[1\] must be positive"),
    (np.array([-0.01]), EI, ValueError, r"section_lengths\[0\] must be positive"),
    (np.array([0.01, np.nan]), EI, ValueError, "section_lengths contains a non-finite value"),
    (np.array([np.inf]), EI, ValueError, "section_lengths contains a non-finite value"),
    (np.array([0.01]), 0.0, ValueError, "bending_stiffness must be positive"),
    (np.array([0.01]), -1.0, ValueError, "bending_stiffness must be positive"),
    (np.array([0.01]), np.nan, ValueError, "bending_stiffness must be finite"),
    (np.array([0.01]), np.inf, ValueError, "bending_stiffness must be finite"),
]


@pytest.mark.parametrize(("lengths", "ei", "exc", "match"), BAD_ARC_CHAIN)
def test_core_arc_chain_rejects_bad_construction(lengths, ei, exc, match):
    with pytest.raises(exc, match=match):
        _core.ArcChain(lengths, ei)


Z2 = np.zeros(2)
BAD_POINTS_ARGS = [
    # (moments, s, base, heading, exception, message)
    (np.zeros(3), Z2, Z2, 0.0, ValueError, r"moments must have 2 entries, got shape \(3,\)"),
    (np.zeros(1), Z2, Z2, 0.0, ValueError, r"moments must have 2 entries, got shape \(1,\)"),
    (np.zeros((2, 1)), Z2, Z2, 0.0, ValueError, "moments must be 1-dimensional"),
    (
        np.zeros(2, np.float32),
        Z2,
        Z2,
        0.0,
        TypeError,
        "moments must have dtype float64, got float32",
    ),
    (np.zeros(2, np.int64), Z2, Z2, 0.0, TypeError, "moments must have dtype float64, got int64"),
    (np.zeros(2, object), Z2, Z2, 0.0, TypeError, "moments must have dtype float64, got object"),
    (np.zeros(4)[::2], Z2, Z2, 0.0, ValueError, "moments must be C-contiguous"),
    (np.array([0.0, np.nan]), Z2, Z2, 0.0, ValueError, "moments contains a non-finite value"),
    (Z2, np.zeros((2, 1)), Z2, 0.0, ValueError, "s must be 1-dimensional"),
    (Z2, np.array([np.inf]), Z2, 0.0, ValueError, "s contains a non-finite value"),
    (Z2, np.zeros(2, np.float32), Z2, 0.0, TypeError, "s must have dtype float64"),
    (Z2, Z2, np.zeros(3), 0.0, ValueError, r"base must have 2 entries, got shape \(3,\)"),
    (Z2, Z2, [0.0, 0.0], 0.0, TypeError, "base must be a numpy.ndarray of float64, got list"),
    (Z2, Z2, np.array([np.nan, 0.0]), 0.0, ValueError, "base contains a non-finite value"),
    (Z2, Z2, Z2, np.nan, ValueError, "heading must be finite"),
    (Z2, Z2, Z2, np.inf, ValueError, "heading must be finite"),
    (Z2, Z2, Z2, "up", TypeError, "incompatible function arguments"),
]


@pytest.mark.parametrize(("moments", "s", "base", "heading", "exc", "match"), BAD_POINTS_ARGS)
def test_core_arc_chain_rejects_bad_queries(moments, s, base, heading, exc, match):
    chain = _arc_chain()
    with pytest.raises(exc, match=match):
        chain.points(moments, s, base, heading)
    if s is Z2:  # tip takes the same arguments without s
        with pytest.raises(exc, match=match):
            chain.tip(moments, base, heading)


BAD_VERTICES = [
    ([[0.0, 0.0], [1.0, 0.0]], TypeError, "vertices must be a numpy.ndarray of float64, got list"),
    (np.zeros((1, 2)), ValueError, r"vertices must have at least 2 rows, got shape \(1, 2\)"),
    (np.zeros((0, 2)), ValueError, r"vertices must have at least 2 rows, got shape \(0, 2\)"),
    (np.zeros((3, 3)), ValueError, r"vertices must have 2 columns, got shape \(3, 3\)"),
    (np.zeros(4), ValueError, "vertices must be 2-dimensional"),
    (np.array([[0, 0], [1, 0]]), TypeError, "vertices must have dtype float64, got int64"),
    (
        np.array([[0, 0], [1, 0]], np.float32),
        TypeError,
        "vertices must have dtype float64, got float32",
    ),
    (np.array([[0, 0], [1, 0]], object), TypeError, "vertices must have dtype float64, got object"),
    # Big-endian float64 is the right kind but the wrong byte order: rejected, not misread.
    (np.array([[0, 0], [1, 0]], ">f8"), TypeError, "vertices must have dtype float64, got >f8"),
    (
        np.asfortranarray([[0.0, 0.0], [1.0, 0.0], [2.0, 1.0]]),
        ValueError,
        "vertices must be C-contiguous",
    ),
    (np.array([[0.0, 0.0], [np.nan, 0.0]]), ValueError, "vertices contains a non-finite value"),
    (np.array([[0.0, 0.0], [np.inf, 0.0]]), ValueError, "vertices contains a non-finite value"),
    (np.array([[0.0, 0.0], [0.0, 0.0]]), ValueError, "vertices 0 and 1 coincide"),
    (np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0]]), ValueError, "vertices 1 and 2 coincide"),
]


@pytest.mark.parametrize(("vertices", "exc", "match"), BAD_VERTICES)
def test_core_polyline_rejects_bad_vertices(vertices, exc, match):
    with pytest.raises(exc, match=match):
        _core.Polyline(vertices)


BAD_POLYLINE_QUERIES = [
    ("distance", (np.zeros(2), 0.1), ValueError, "points must be 2-dimensional"),
    ("distance", (np.zeros((1, 3)), 0.1), ValueError, "points must have 2 columns"),
    ("distance", (np.zeros((1, 2), np.float32), 0.1), TypeError, "points must have dtype float64"),
    ("distance", (np.zeros((2, 4))[:, ::2], 0.1), ValueError, "points must be C-contiguous"),
    ("distance", (np.full((1, 2), np.nan), 0.1), ValueError, "points contains a non-finite value"),
    ("distance", (np.zeros((1, 2)), np.nan), ValueError, "s_max must be finite"),
    ("nearest_arc_length", (np.zeros((1, 2)), np.inf), ValueError, "s_max must be finite"),
    ("nearest_arc_length", (np.zeros((1, 2), np.int64), 0.1), TypeError, "points must have dtype"),
    ("points_at", (np.array([np.nan]),), ValueError, "s contains a non-finite value"),
    ("points_at", (np.zeros((1, 1)),), ValueError, "s must be 1-dimensional"),
    ("tangents_at", (np.array([1], dtype=object),), TypeError, "s must have dtype float64"),
    ("tangents_at", ([0.0],), TypeError, "s must be a numpy.ndarray of float64, got list"),
]


@pytest.mark.parametrize(("method", "args", "exc", "match"), BAD_POLYLINE_QUERIES)
def test_core_polyline_rejects_bad_queries(method, args, exc, match):
    poly = _core.Polyline(np.array([[0.0, 0.0], [0.0, 0.01]]))
    with pytest.raises(exc, match=match):
        getattr(poly, method)(*args)


def test_core_accepts_unpickled_float64_arrays():
    # Arrays sent to worker processes are unpickled; their dtype equals float64 but is
    # a distinct dtype object. The core must take them (it is what a worker pool sends).
    vertices = pickle.loads(pickle.dumps(np.array([[0.0, 0.0], [0.0, 0.01]])))
    lengths = pickle.loads(pickle.dumps(np.array([0.01, 0.01])))
    assert vertices.dtype == np.float64
    try:
        poly = _core.Polyline(vertices)
        chain = _core.ArcChain(lengths, EI)
    except TypeError as exc:
        pytest.fail(f"_core rejected an unpickled float64 array: {exc}")
    assert poly.length == pytest.approx(0.01, rel=1e-15)
    assert chain.length == pytest.approx(0.02, rel=1e-15)


# ---------------------------------------------------------------- bad input: public API

CAT = {"length": 2.0, "radius": 0.4, "youngs_modulus": 1e8, "n_actuators": 2}
BAD_CATHETERS = [
    ({"length": 0.0}, ValueError, r"length must be a positive finite number \(cm\), got 0"),
    ({"length": -1.0}, ValueError, "length must be a positive finite number"),
    ({"length": np.nan}, ValueError, "length must be a positive finite number"),
    ({"length": "2"}, TypeError, "length must be a number, got str"),
    ({"radius": 0.0}, ValueError, r"radius must be a positive finite number \(cm\)"),
    ({"radius": -0.4}, ValueError, "radius must be a positive finite number"),
    ({"radius": np.inf}, ValueError, "radius must be a positive finite number"),
    (
        {"youngs_modulus": 0.0},
        ValueError,
        r"youngs_modulus must be a positive finite number \(Pa\)",
    ),
    ({"youngs_modulus": -1e8}, ValueError, "youngs_modulus must be a positive finite number"),
    ({"youngs_modulus": None}, TypeError, "youngs_modulus must be a number"),
    ({"n_actuators": 0}, ValueError, "n_actuators must be >= 1, got 0"),
    ({"n_actuators": 2.0}, TypeError, "n_actuators must be an integer"),
    ({"n_actuators": True}, TypeError, "n_actuators must be an integer"),
    ({"n_actuators": None}, ValueError, "give n_actuators or section_lengths"),
    (
        {"n_actuators": 3, "section_lengths": [1.0, 1.0]},
        ValueError,
        "n_actuators = 3 does not match 2",
    ),
    ({"n_actuators": None, "section_lengths": [1.0, 1.5]}, ValueError, "section_lengths sum to"),
    (
        {"n_actuators": None, "section_lengths": [3.0, -1.0]},
        ValueError,
        "section_lengths must be positive",
    ),
    (
        {"n_actuators": None, "section_lengths": [2.0, 0.0]},
        ValueError,
        "section_lengths must be positive",
    ),
    ({"n_actuators": None, "section_lengths": []}, ValueError, "section_lengths must be positive"),
    (
        {"n_actuators": None, "section_lengths": [[1.0, 1.0]]},
        ValueError,
        "section_lengths must have shape",
    ),
    (
        {"n_actuators": None, "section_lengths": [1.0, np.nan]},
        ValueError,
        "section_lengths contains NaN",
    ),
    (
        {"n_actuators": None, "section_lengths": ["a", "b"]},
        TypeError,
        "section_lengths must be an array",
    ),
]


@pytest.mark.parametrize(("change", "exc", "match"), BAD_CATHETERS)
def test_catheter_rejects_bad_parameters(change, exc, match):
    with pytest.raises(exc, match=match):
        Catheter(**{**CAT, **change})


BAD_CATHETER_CALLS = [
    (
        "tip",
        {"moments": [1.0, 2.0, 3.0]},
        ValueError,
        r"moments must have shape \(2,\), got \(3,\)",
    ),
    ("tip", {"moments": [1.0]}, ValueError, r"moments must have shape \(2,\), got \(1,\)"),
    ("tip", {"moments": 1.0}, ValueError, r"moments must have shape \(2,\)"),
    ("tip", {"moments": [1.0, np.nan]}, ValueError, "moments contains NaN or infinite values"),
    ("tip", {"moments": [1.0, np.inf]}, ValueError, "moments contains NaN or infinite values"),
    ("tip", {"moments": np.array(["x", 1], dtype=object)}, TypeError, "moments must be an array"),
    ("tip", {"moments": [1.0, 2.0], "base": [0.0] * 4}, ValueError, "base must have shape"),
    ("tip", {"moments": [1.0, 2.0], "base": [0.0, np.nan]}, ValueError, "base contains NaN"),
    ("tip", {"moments": [1.0, 2.0], "heading": np.nan}, ValueError, "heading must be finite"),
    ("shape", {"moments": [1.0, 2.0], "s": [0.0, np.nan]}, ValueError, "s contains NaN"),
    ("shape", {"moments": [1.0, 2.0], "s": [[0.0, 1.0]]}, ValueError, r"s must have shape \(N,\)"),
    ("shape", {"moments": [1.0, 2.0, 3.0]}, ValueError, "moments must have shape"),
    ("curvature", {"moments": [1.0, 2.0, 3.0]}, ValueError, "moments must have shape"),
    ("curvature", {"moments": [[1.0, 2.0]]}, ValueError, "moments must have shape"),
]


@pytest.mark.parametrize(("method", "kwargs", "exc", "match"), BAD_CATHETER_CALLS)
def test_catheter_rejects_bad_queries(method, kwargs, exc, match):
    with pytest.raises(exc, match=match):
        getattr(Catheter(**CAT), method)(**kwargs)


@pytest.mark.parametrize("method", ["tip", "shape"])
@pytest.mark.parametrize("heading", ["up", None])
def test_catheter_rejects_non_numeric_heading_by_name(method, heading):
    with pytest.raises(TypeError, match="heading"):
        getattr(Catheter(**CAT), method)([1.0, 2.0], heading=heading)


def test_catheter_converts_other_dtypes_and_layouts():
    # The public API takes any array of numbers: the core's strict float64 /
    # C-contiguous contract is met by converting, never by a different answer.
    cat = Catheter(**CAT)
    expected = cat.shape(np.array([1.0, -2.0]), s=np.array([0.0, 1.0, 2.0]))
    for moments in (
        np.array([1, -2]),
        np.array([1.0, -2.0], np.float32),
        np.array([1.0, 9.0, -2.0])[::2],
    ):
        np.testing.assert_array_equal(cat.shape(moments, s=[0, 1, 2]), expected)
    np.testing.assert_array_equal(
        cat.shape([1.0, -2.0], s=np.array([0.0, 7.0, 1.0, 7.0, 2.0])[::2]), expected
    )


BAD_CENTERLINES = [
    ([[0.0, 0.0]], ValueError, "a centerline needs at least 2 points, got 1"),
    (np.zeros((0, 2)), ValueError, "a centerline needs at least 2 points, got 0"),
    (np.zeros((3, 4)), ValueError, r"points must have shape \(N, 2\) or \(N, 3\), got \(3, 4\)"),
    ([0.0, 1.0, 2.0], ValueError, r"points must have shape \(N, 2\) or \(N, 3\), got \(3,\)"),
    ([[0.0, 0.0], [1.0, 1.0], [1.0, 1.0]], ValueError, "points 1 and 2 coincide"),
    ([[0.0, 0.0], [0.0, 0.0]], ValueError, "points 0 and 1 coincide"),
    ([[0.0, 0.0], [1.0, np.nan]], ValueError, "points contains NaN or infinite values"),
    ([[0.0, 0.0], [1.0, np.inf]], ValueError, "points contains NaN or infinite values"),
    ("abc", TypeError, "points must be an array of numbers"),
    ([[0.0, 0.0], [1.0]], TypeError, "points must be an array of numbers"),
    (np.array([[0, 0], ["a", 1]], dtype=object), TypeError, "points must be an array of numbers"),
]


@pytest.mark.parametrize(("points", "exc", "match"), BAD_CENTERLINES)
def test_centerline_rejects_bad_points(points, exc, match):
    with pytest.raises(exc, match=match):
        Centerline(points)


BAD_CENTERLINE_CALLS = [
    ("point", (np.nan,), ValueError, "s contains NaN or infinite values"),
    ("point", ([[1.0, 2.0]],), ValueError, r"s must have shape \(N,\)"),
    ("tangent", (np.inf,), ValueError, "s contains NaN or infinite values"),
    ("distance", ([1.0, 2.0],), ValueError, r"points must have shape \(N, 2\)"),
    ("distance", ([[1.0, np.nan]],), ValueError, "points contains NaN"),
    ("distance", ([[1.0, 2.0]], np.nan), ValueError, "s_max must be finite"),
    ("nearest_arc_length", ([[1.0, 2.0]], np.inf), ValueError, "s_max must be finite"),
    ("nearest_arc_length", ([[1.0, 2.0, 3.0]],), ValueError, "points must have shape"),
    ("with_access", (0.0,), ValueError, r"access_length must be a positive finite number \(cm\)"),
    ("with_access", (np.nan,), ValueError, "access_length must be a positive finite number"),
    ("with_access", ("1",), TypeError, "access_length must be a number"),
]


@pytest.mark.parametrize(("method", "args", "exc", "match"), BAD_CENTERLINE_CALLS)
def test_centerline_rejects_bad_queries(method, args, exc, match):
    with pytest.raises(exc, match=match):
        getattr(Centerline(BENT), method)(*args)


@pytest.mark.parametrize("method", ["point", "tangent"])
@pytest.mark.parametrize("s", ["a", np.array(["a", 1.0], dtype=object)])
def test_centerline_rejects_non_numeric_arc_length_by_name(method, s):
    with pytest.raises(TypeError, match=r"\bs\b"):
        getattr(Centerline(BENT), method)(s)


@pytest.mark.parametrize("method", ["distance", "nearest_arc_length"])
def test_centerline_rejects_non_numeric_s_max_by_name(method):
    with pytest.raises(TypeError, match="s_max"):
        getattr(Centerline(BENT), method)([[1.0, 2.0]], "end")


def test_centerline_converts_other_dtypes_and_layouts():
    cl = Centerline(BENT)
    pts = np.array([[1.0, 2.0], [4.0, 8.0]])
    expected = cl.distance(pts, 7.0)
    for alt in (pts.astype(np.float32), pts.astype(np.int64), np.asfortranarray(pts)):
        np.testing.assert_array_equal(cl.distance(alt, 7.0), expected)
    np.testing.assert_array_equal(
        Centerline(np.array(BENT, dtype=np.int64)).distance(pts, 7.0), expected
    )


# ---------------------------------------------------------------- the stub file


def _stub_members() -> dict[str, set[str]]:
    stub = Path(_core.__file__).with_name("_core.pyi")
    if not stub.exists():  # an editable install keeps the stub in the source tree
        stub = Path(__file__).resolve().parents[1] / "python" / "catsim" / "_core.pyi"
    tree = ast.parse(stub.read_text(encoding="utf-8"))
    out: dict[str, set[str]] = {"": set()}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            out[""].add(node.name)
            out[node.name] = {item.name for item in node.body if isinstance(item, ast.FunctionDef)}
        elif isinstance(node, ast.FunctionDef):
            out[""].add(node.name)
    return out


def test_stub_covers_every_export():
    stub = _stub_members()
    exported = {name for name in dir(_core) if not name.startswith("_")}
    assert exported == stub[""]
    for name in exported:
        obj = getattr(_core, name)
        if isinstance(obj, type):
            members = {m for m in vars(obj) if not m.startswith("_")} | {"__init__"}
            assert members == stub[name], name
