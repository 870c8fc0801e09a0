"""Property tests of the core's bindings and the scenario loader (issue 12, item 7).

Every call either raises a clear exception (``TypeError`` / ``ValueError`` from the
bindings, :class:`catsim.errors.CatsimError` naming the changed field from the
scenario loader) or returns a finite result equal to an independent computation:
segment sums and brute-force distances written here or in
:mod:`catsim.testing.reference`, the exact chord of a circular arc. Never a crash,
never a hang. ``scripts/run-tests.sh`` also runs this file against an
AddressSanitizer + UBSan build of the extension (``scripts/asan-pytest.sh``).

The runs are reproducible (``derandomize=True``, no example database); the number
of examples per test is ``CATSIM_HYPOTHESIS_EXAMPLES`` (default 40).
"""

from __future__ import annotations

import math
import os
import re
import signal
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from catsim import _core
from catsim.errors import CatsimError
from catsim.model import Catheter
from catsim.scenario import Scenario, load_scenario, scenario_from_dict
from catsim.testing import reference

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

EXAMPLES = int(os.environ.get("CATSIM_HYPOTHESIS_EXAMPLES", "40"))
PROPERTY = settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
EPS = sys.float_info.epsilon
TINY = sys.float_info.min  # smallest normal float

# ------------------------------------------------------------------------ strategies

#: Floats of every kind: ordinary, huge, tiny, subnormal, zero, NaN and inf.
any_float = st.one_of(
    st.floats(-1e3, 1e3),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(
        [0.0, -0.0, 5e-324, -5e-324, TINY, 1e-300, 1e300, -1e300, 1.7976931348623157e308]
    ),
)
#: Finite floats, mostly of moderate size.
finite_float = st.one_of(
    st.floats(-10.0, 10.0),
    st.floats(allow_nan=False, allow_infinity=False),
    st.sampled_from([0.0, 5e-324, -5e-324, TINY, 1e-300, 1e300, -1e300]),
)


@contextmanager
def time_limit(seconds: int) -> Iterator[None]:
    """Fail (instead of hanging) when the body runs longer than ``seconds``."""

    def expire(signum: int, frame: Any) -> None:
        raise AssertionError(f"no answer within {seconds} s (a hang)")

    old = signal.signal(signal.SIGALRM, expire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def f64(rows: list[list[float]] | list[float]) -> np.ndarray:
    return np.array(rows, dtype=np.float64)


# ------------------------------------------------------------------------ Polyline


def segment_lengths(v: np.ndarray) -> list[float]:
    return [math.hypot(*(v[i + 1] - v[i])) for i in range(len(v) - 1)]


vertex_arrays = st.integers(0, 50).flatmap(
    lambda n: hnp.arrays(
        np.float64,
        (n, 2),
        elements=st.one_of(st.floats(-1e3, 1e3), any_float),
    )
)


@PROPERTY
@given(vertex_arrays, st.booleans())
def test_polyline_any_vertices(v: np.ndarray, duplicate: bool) -> None:
    """A clear refusal or a finite length equal to the sum of the segment lengths."""
    if duplicate and len(v) >= 2:
        v = v.copy()
        v[len(v) // 2] = v[len(v) // 2 - 1]
    finite = bool(np.all(np.isfinite(v)))
    repeated = any(np.array_equal(v[i], v[i + 1]) for i in range(len(v) - 1))
    try:
        p = _core.Polyline(v)
    except ValueError as exc:
        assert str(exc)
        # Refused: for a reason the input really has. Segments whose squared length
        # overflows or leaves the normal range are refused too ("too close").
        moderate = (
            finite
            and len(v) >= 2
            and float(np.max(np.abs(v))) < 1e150
            and min(segment_lengths(v)) > 1e-150
        )
        assert not moderate, f"moderate polyline refused: {exc}"
        return
    assert finite and len(v) >= 2 and not repeated
    expected = math.fsum(segment_lengths(v))
    assert math.isfinite(p.length) and p.length > 0.0
    assert p.length == pytest.approx(expected, rel=1e-12, abs=0.0)
    arc = p.arc_lengths
    assert np.all(np.isfinite(arc)) and arc[0] == 0.0 and arc[-1] == p.length
    # Non-decreasing: a segment shorter than half an ulp of the arc length before it
    # (e.g. 3e-89 m after 1 m) adds nothing to the cumulative arc length.
    assert np.all(np.diff(arc) >= 0.0), f"arc lengths decrease: {arc.tolist()}"
    # Points and tangents at the ends and the vertices: finite, on the polyline.
    s = np.concatenate([arc, [-1.0, p.length + 1.0, 0.5 * p.length]])
    try:
        pts = p.points_at(s)
    except ValueError as exc:
        assert "not finite" in str(exc)
    else:
        assert np.all(np.isfinite(pts))
        scale = float(np.max(np.abs(v))) + p.length
        np.testing.assert_allclose(pts[: len(v)], v, rtol=0, atol=1e-12 * scale)
    tan = p.tangents_at(s)
    assert np.all(np.isfinite(tan))
    np.testing.assert_allclose(np.hypot(tan[:, 0], tan[:, 1]), 1.0, atol=1e-12)


@pytest.mark.parametrize(
    ("value", "error"),
    [
        ([[0.0, 0.0], [1.0, 0.0]], TypeError),  # a list, not an array
        (np.array([[0, 0], [1, 0]]), TypeError),  # int64
        (np.array([[0, 0], [1, 0]], dtype=np.float32), TypeError),
        (np.array([[0, 0], [1, 0]], dtype=">f8"), TypeError),  # big-endian
        (np.array([[0, 0], [1, 0]], dtype=np.complex128), TypeError),
        (np.array([[0, 0], [1, 0]], dtype=object), TypeError),
        (np.zeros((3,)), ValueError),
        (np.zeros((3, 3)), ValueError),
        (np.zeros((2, 2, 2)), ValueError),
        (np.arange(8.0).reshape(2, 4)[:, ::2], ValueError),  # not C-contiguous
        (np.zeros((0, 2)), ValueError),
        (np.zeros((1, 2)), ValueError),
        ("0 0 1 0", TypeError),
        (None, TypeError),
    ],
)
def test_polyline_wrong_types_and_shapes(value: Any, error: type[Exception]) -> None:
    with pytest.raises(error, match="vertices"):
        _core.Polyline(value)


moderate_vertices = st.integers(2, 50).flatmap(
    lambda n: hnp.arrays(np.float64, (n, 2), elements=st.floats(-100.0, 100.0, width=32))
)


@PROPERTY
@given(
    moderate_vertices,
    hnp.arrays(
        np.float64, st.tuples(st.integers(0, 20), st.just(2)), elements=st.floats(-300, 300)
    ),
    st.floats(-0.2, 1.2),
    st.sampled_from(["certified", "hierarchy"]),
)
def test_polyline_distance_equals_brute_force(
    v: np.ndarray, points: np.ndarray, fraction: float, mode: str
) -> None:
    """Distances to random prefixes equal brute force, in both distance modes."""
    assume(all(length > 0.0 for length in segment_lengths(v)))
    p = _core.Polyline(v)
    s_max = fraction * p.length
    before = _core.distance_mode()
    _core.set_distance_mode(mode)
    try:
        got = p.distance(points, s_max)
    finally:
        _core.set_distance_mode(before)
    expected = reference.reference_prefix_distance(v, points, s_max)
    assert got.shape == (len(points),)
    assert np.all(np.isfinite(got))
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-10)
    assert np.array_equal(got, p.distance(points, s_max)), "the two modes differ"


@PROPERTY
@given(moderate_vertices, any_float, any_float, any_float)
def test_polyline_distance_any_query(v: np.ndarray, x: float, y: float, s_max: float) -> None:
    """Any query point and prefix end: a clear refusal or a finite brute-force distance."""
    assume(all(length > 0.0 for length in segment_lengths(v)))
    p = _core.Polyline(v)
    q = f64([[x, y]])
    try:
        got = p.distance(q, s_max)
    except ValueError as exc:
        assert "s_max" in str(exc) or "points" in str(exc)
        assert not (math.isfinite(x) and math.isfinite(y) and math.isfinite(s_max)) or (
            max(abs(x), abs(y)) > 1e150
        ), f"refused a moderate query: {exc}"
        return
    assert np.all(np.isfinite(got))
    expected = reference.reference_prefix_distance(v, q, s_max)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-10)


# ------------------------------------------------------------------------ Polyline3


def segment_lengths3(v: np.ndarray) -> list[float]:
    return [float(np.linalg.norm(v[i + 1] - v[i])) for i in range(len(v) - 1)]


def reverses(v: np.ndarray) -> bool:
    """Whether some vertex turns back by (nearly) 180 degrees (1 + cos <= 1e-9)."""
    d = np.diff(v, axis=0)
    n = np.linalg.norm(d, axis=1)
    if len(d) < 2 or not np.all(n > 0):
        return False
    t = d / n[:, None]
    return bool(np.any(1.0 + np.einsum("ij,ij->i", t[:-1], t[1:]) <= 1e-9))


vertex_arrays3 = st.integers(0, 40).flatmap(
    lambda n: hnp.arrays(np.float64, (n, 3), elements=st.one_of(st.floats(-1e3, 1e3), any_float))
)


@PROPERTY
@given(vertex_arrays3)
def test_polyline3_any_vertices(v: np.ndarray) -> None:
    """A clear refusal, or a finite length and orthonormal right-handed frames."""
    try:
        p = _core.Polyline3(v)
    except ValueError as exc:
        assert "vert" in str(exc) or "reverses" in str(exc), str(exc)
        moderate = (
            bool(np.all(np.isfinite(v)))
            and len(v) >= 2
            and float(np.max(np.abs(v))) < 1e150
            and min(segment_lengths3(v)) > 1e-150
            and not reverses(v)
        )
        assert not moderate, f"moderate polyline refused: {exc}"
        return
    assert p.length == pytest.approx(math.fsum(segment_lengths3(v)), rel=1e-12, abs=0.0)
    frames = p.frames_at(p.arc_lengths)
    assert np.all(np.isfinite(frames))
    np.testing.assert_allclose(
        np.einsum("kji,kjl->kil", frames, frames),
        np.tile(np.eye(3), (len(frames), 1, 1)),
        atol=1e-9,
    )
    assert np.all(np.linalg.det(frames) > 0)


moderate_vertices3 = st.integers(2, 60).flatmap(
    lambda n: hnp.arrays(np.float64, (n, 3), elements=st.floats(-100.0, 100.0, width=32))
)


@PROPERTY
@given(
    moderate_vertices3,
    hnp.arrays(
        np.float64, st.tuples(st.integers(0, 20), st.just(3)), elements=st.floats(-300, 300)
    ),
    st.floats(-0.2, 1.2),
    st.sampled_from(["certified", "hierarchy"]),
)
def test_polyline3_distance_equals_brute_force(
    v: np.ndarray, points: np.ndarray, fraction: float, mode: str
) -> None:
    """3D distances to random prefixes equal brute force, in both distance modes."""
    assume(all(length > 0.0 for length in segment_lengths3(v)) and not reverses(v))
    p = _core.Polyline3(v)
    s_max = fraction * p.length
    before = _core.distance_mode()
    _core.set_distance_mode(mode)
    try:
        got = p.distance(points, s_max)
    finally:
        _core.set_distance_mode(before)
    expected = reference.reference_prefix_distance3(v, points, s_max)
    assert got.shape == (len(points),) and np.all(np.isfinite(got))
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-10)
    assert np.array_equal(got, p.distance(points, s_max)), "the two modes differ"


# ------------------------------------------------------------------------ ArcChain


def chord(kappa: float, h: float) -> float:
    """Length of the chord of an arc of curvature ``kappa`` and arc length ``h``."""
    x = kappa * h / 2.0
    if abs(x) < 1e-4:  # sin(x) / x by its series (no underflow for tiny kappa)
        return h * (1.0 - x * x / 6.0)
    return abs(2.0 * math.sin(x) / kappa)


@PROPERTY
@given(
    st.lists(any_float, min_size=0, max_size=6),
    any_float,
    st.data(),
)
def test_arc_chain_any_input(lengths: list[float], ei: float, data: st.DataObject) -> None:
    """A clear refusal, or finite points whose chords are those of the arcs (inextensible)."""
    try:
        chain = _core.ArcChain(f64(lengths), ei)
    except ValueError as exc:
        assert "section_lengths" in str(exc) or "bending_stiffness" in str(exc)
        ok = (
            lengths
            and all(math.isfinite(x) and x > 0 for x in lengths)
            and math.isfinite(sum(lengths))
            and math.isfinite(ei)
            and ei >= 1e-300
        )
        assert not ok, f"refused a valid chain: {exc}"
        return
    n = len(lengths)
    assert chain.n_sections == n and chain.length == pytest.approx(sum(lengths), rel=1e-12)
    moments = f64(data.draw(st.lists(any_float, min_size=n, max_size=n), label="moments"))
    base = f64(data.draw(st.lists(finite_float, min_size=2, max_size=2), label="base"))
    heading = data.draw(finite_float, label="heading")
    # Five points inside each section: chords between them are exact arc chords.
    ends = np.cumsum(lengths)
    starts = ends - f64(lengths)
    s = np.concatenate([np.linspace(a, b, 5) for a, b in zip(starts, ends, strict=True)])
    try:
        pts = chain.points(moments, s, base, heading)
        tip, tip_heading = chain.tip(moments, base, heading)
    except ValueError as exc:
        assert any(w in str(exc) for w in ("moments", "base", "heading")), str(exc)
        assert not np.all(np.isfinite(moments)) or "not finite" in str(exc), str(exc)
        return
    assert np.all(np.isfinite(pts)) and np.all(np.isfinite(tip)) and math.isfinite(tip_heading)
    kappa = moments / ei
    scale = chain.length + float(np.max(np.abs(base)))
    for i in range(n):
        block = pts[5 * i : 5 * i + 5]
        h = (ends[i] - starts[i]) / 4.0
        want = chord(float(kappa[i]), h)
        got = np.hypot(*np.diff(block, axis=0).T)
        # Positions carry a rounding error of about eps * (scale + turning * l), and
        # a few ulps of the coordinates (subnormal lengths).
        k_l = float(abs(kappa[i])) * lengths[i]
        tol = 1e-9 * scale + 64 * EPS * (abs(heading) + k_l) * scale + 16 * math.ulp(scale)
        if not math.isfinite(tol + h):
            continue  # angles and lengths too large for any position to be precise
        np.testing.assert_allclose(got, want, rtol=0, atol=tol, err_msg=f"section {i}")
        assert np.all(got <= h * (1 + 1e-12) + tol), "a chord longer than its arc"
    # The reference's radius form is accurate where no moment is tiny against EI / l
    # and the turning is moderate (its sin/cos of the same angles).
    with np.errstate(over="ignore"):
        turning = np.abs(kappa) * f64(lengths)
        # The reference evaluates l / EI even for straight sections.
        defined = bool(np.all(f64(lengths) / ei < 1e300))
    well_conditioned = np.all((moments == 0.0) | (turning > 1e-4))
    if defined and well_conditioned and turning.sum() + abs(heading) < 1e3:
        want_tip, want_heading = reference.reference_tip(f64(lengths), ei, moments, base, heading)
        tol = 1e-9 * scale
        np.testing.assert_allclose(tip, want_tip, rtol=0, atol=tol)
        assert tip_heading == pytest.approx(want_heading, rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(pts[-1], tip, rtol=0, atol=tol)


@PROPERTY
@given(any_float, any_float, any_float, st.integers(-2, 6), st.data())
def test_catheter_any_input(
    length: float, radius: float, modulus: float, n: int, data: st.DataObject
) -> None:
    """catsim.Catheter: a clear refusal or a finite tip equal to the reference's."""
    try:
        cat = Catheter(length=length, radius=radius, youngs_modulus=modulus, n_actuators=n)
    except (ValueError, TypeError) as exc:
        assert str(exc)
        return
    assert cat.n_actuators == n and math.isfinite(cat.bending_stiffness)
    moments = data.draw(st.lists(any_float, min_size=n, max_size=n), label="moments")
    try:
        tip, heading = cat.tip(moments)
        shape = cat.shape(moments)
    except ValueError as exc:
        assert "moments" in str(exc), str(exc)
        return
    assert np.all(np.isfinite(tip)) and math.isfinite(heading) and np.all(np.isfinite(shape))
    m = f64(moments)
    ei = cat.bending_stiffness
    lengths_m = cat.section_lengths / 100.0
    with np.errstate(over="ignore"):
        turning = np.abs(m) / ei * lengths_m
        defined = bool(np.all(lengths_m / ei < 1e300))
    if defined and np.all((m == 0.0) | (turning > 1e-4)) and turning.sum() < 1e3:
        want, want_heading = reference.reference_tip(lengths_m, ei, m, (0.0, 0.0), math.pi / 2)
        np.testing.assert_allclose(tip, want * 100.0, rtol=0, atol=1e-9 * cat.length)
        assert heading == pytest.approx(want_heading, rel=1e-12)
        np.testing.assert_allclose(shape[-1], tip, rtol=0, atol=1e-9 * cat.length)


@pytest.mark.parametrize("key", ["length", "radius", "youngs_modulus"])
def test_catheter_int_beyond_float_range(key: str) -> None:
    kwargs: dict[str, Any] = {"length": 2.0, "radius": 0.4, "youngs_modulus": 1e8}
    kwargs[key] = 10**400
    with pytest.raises(ValueError, match=key):
        Catheter(n_actuators=1, **kwargs)


# ------------------------------------------------------------------------ StepEvaluator

PATH = f64([[0.0, -0.05], [0.0, 0.0], [0.0, 0.03], [0.01, 0.05], [0.03, 0.06], [0.05, 0.06]])
LENGTHS = f64([0.008, 0.012])
EI = 1e8 * math.pi * 0.004**4 / 4.0  # E = 1e8 Pa, r = 0.4 cm
MOMENTS = f64([0.01, -0.02])
SAMPLES = np.linspace(0.001, 0.02, 7)
DEPTH, BASE, HEADING, TARGET = 0.05, f64([0.0, 0.0]), math.pi / 2, 0.075

action_element = st.one_of(st.floats(-0.2, 0.2), st.floats(0.0, 0.05), any_float)
action_batches = st.one_of(
    hnp.arrays(np.float64, st.tuples(st.integers(0, 8), st.just(3)), elements=action_element),
    hnp.arrays(
        hnp.scalar_dtypes(), hnp.array_shapes(min_dims=0, max_dims=3, max_side=4)
    ),  # every dtype and shape
)


@PROPERTY
@given(action_batches, st.sampled_from(["rail", "straight"]), st.integers(1, 3))
def test_step_evaluator_any_actions(actions: np.ndarray, motion: str, threads: int) -> None:
    """A clear refusal, or finite outputs equal to the reference evaluator."""
    ev = _core.StepEvaluator(_core.ArcChain(LENGTHS, EI), _core.Polyline(PATH), 1.0, motion)
    try:
        out = ev.evaluate(MOMENTS, DEPTH, BASE, HEADING, TARGET, SAMPLES, actions, threads)
    except TypeError as exc:
        assert "actions" in str(exc) and actions.dtype != np.float64
        return
    except ValueError as exc:
        assert "actions" in str(exc), str(exc)
        wellformed = actions.dtype == np.float64 and actions.ndim == 2 and actions.shape[1] == 3
        assert not (wellformed and np.all(np.abs(actions) < 1e3)), f"refused: {exc}"
        return
    assert actions.dtype == np.float64 and actions.shape[1:] == (3,)
    keys = ("objective", "d_tip", "d_body_mean", "d_body_max")
    assert sorted(out) == sorted(keys)
    for key in keys:
        assert out[key].shape == (len(actions),) and np.all(np.isfinite(out[key])), key
    m = MOMENTS + actions[:, :2]
    turning = np.abs(m) / EI * LENGTHS
    good = np.all((m == 0.0) | (turning > 1e-4), axis=1) & (turning.sum(axis=1) < 1e3)
    good &= np.abs(actions[:, 2]) < 1.0
    if not np.any(good):
        return
    want = reference.reference_evaluate(
        LENGTHS, EI, PATH, MOMENTS, DEPTH, BASE, HEADING, TARGET, SAMPLES, actions[good],
        1.0, motion,
    )  # fmt: skip
    for key in keys:
        np.testing.assert_allclose(out[key][good], want[key], rtol=1e-9, atol=1e-10, err_msg=key)


PATH3 = np.column_stack([PATH, np.linspace(0.0, 0.02, len(PATH)) ** 2 * 10.0])
DIRECTIONS = f64([0.3, 2.0])
action_batches3 = st.one_of(
    hnp.arrays(np.float64, st.tuples(st.integers(0, 8), st.just(4)), elements=action_element),
    hnp.arrays(hnp.scalar_dtypes(), hnp.array_shapes(min_dims=0, max_dims=3, max_side=5)),
)


@PROPERTY
@given(action_batches3, st.sampled_from(["rail", "straight"]), st.integers(1, 3), st.floats(-4, 4))
def test_step_evaluator3_any_actions(
    actions: np.ndarray, motion: str, threads: int, roll: float
) -> None:
    """3D with roll: a clear refusal, or finite outputs equal to the 3D reference."""
    path = _core.Polyline3(PATH3, f64([1.0, 0.0, 0.0]))
    chain = _core.ArcChain(LENGTHS, EI, DIRECTIONS)
    ev = _core.StepEvaluator3(chain, path, 1.0, motion, True)
    point = path.points_at(f64([DEPTH]))[0]
    c, s = math.cos(roll), math.sin(roll)
    frame = path.frames_at(f64([DEPTH]))[0] @ f64([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    try:
        out = ev.evaluate(MOMENTS, DEPTH, roll, point, frame, TARGET, SAMPLES, actions, threads)
    except TypeError as exc:
        assert "actions" in str(exc) and actions.dtype != np.float64
        return
    except ValueError as exc:
        assert "actions" in str(exc), str(exc)
        wellformed = actions.dtype == np.float64 and actions.ndim == 2 and actions.shape[1] == 4
        assert not (wellformed and np.all(np.abs(actions) < 1e3)), f"refused: {exc}"
        return
    assert actions.dtype == np.float64 and actions.shape[1:] == (4,)
    keys = ("objective", "d_tip", "d_body_mean", "d_body_max")
    for key in keys:
        assert out[key].shape == (len(actions),) and np.all(np.isfinite(out[key])), key
    m = MOMENTS + actions[:, :2]
    turning = np.abs(m) / EI * LENGTHS
    good = np.all((m == 0.0) | (turning > 1e-4), axis=1) & (turning.sum(axis=1) < 1e3)
    good &= (np.abs(actions[:, 2]) < 1.0) & (np.abs(actions[:, 3]) < 1e3)
    if not np.any(good):
        return
    want = reference.reference_evaluate3(
        LENGTHS, EI, DIRECTIONS, PATH3, f64([1.0, 0.0, 0.0]), MOMENTS, DEPTH, roll, point, frame,
        TARGET, SAMPLES, actions[good], 1.0, motion, True,
    )  # fmt: skip
    for key in keys:
        np.testing.assert_allclose(out[key][good], want[key], rtol=1e-9, atol=1e-10, err_msg=key)


# ------------------------------------------------------------------------ scenario loader


def base_scenario(vessel: str) -> dict[str, Any]:
    """A small valid scenario (validates in milliseconds) with a pieces or tree vessel."""
    vessels = {
        "pieces": {"start_cm": [0.0, 0.0], "heading_deg": 90.0, "pieces": ["line 2", "arc 3 +30"]},
        "tree": {
            "tree": {
                "n_br": 2,
                "lambda1": 0.75,
                "lambda2": 0.8,
                "phi1_deg": 40.0,
                "phi2_deg": -30.0,
                "root_length_cm": 1.0,
            }
        },
    }
    return {
        "description": "property test",
        "seed": 1,
        "catheter": {
            "length_cm": 1.5,
            "radius_cm": 0.4,
            "youngs_modulus_pa": 1.0e8,
            "actuator_count_min": 1,
            "actuator_count_max": 2,
        },
        "vessel": vessels[vessel],
        "tracking": {
            "tip_threshold_cm": 0.1,
            "body_threshold_cm": 0.2,
            "moment_step_max_Nm": 5.0,
            "moment_limit_Nm": 10.0,
            "spacing_cm": 0.5,
            "body_samples": 10,
            "gamma": 1.0,
            "sample_scheme": "grid",
            "body_metric": "max",
            "base_motion": "rail",
        },
        "optimizer": {"name": "cobyla", "options": {"random_starts": 2}},
    }


def leaf_paths(table: dict[str, Any], prefix: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    """Dotted paths of every value of a nested dict (tables themselves included)."""
    out = []
    for key, value in table.items():
        out.append((*prefix, key))
        if isinstance(value, dict) and value:
            out.extend(leaf_paths(value, (*prefix, key)))
    return out


PATHS = sorted({(v, p) for v in ("pieces", "tree") for p in leaf_paths(base_scenario(v))})

toml_text = st.text(
    st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=12
)
toml_scalar = st.one_of(
    st.integers(-(2**63), 2**63 - 1),
    st.sampled_from([0, 1, -1, 2, 17, 18, 20000, 2**31, 2**63 - 1, -(2**63)]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 5e-324, 1e-300, 1e-9, 1e-6, 1e6, 1e100, 1e300, 1.7e308]),
    st.booleans(),
    toml_text,
    st.sampled_from(["line 1e300", "arc 0 0", "line -1", "arc 1 1e300", "rail", "mc", "ga", ""]),
)
toml_key = st.sampled_from(["a", "2", "x_cm", "n_br"])
toml_value = st.one_of(
    toml_scalar,
    st.lists(toml_scalar, max_size=4),
    st.dictionaries(toml_key, toml_scalar, max_size=3),
    st.lists(st.lists(toml_scalar, max_size=3), max_size=3),
    st.dictionaries(toml_key, st.lists(toml_scalar, max_size=3), max_size=2),
)


def replaced(data: dict[str, Any], path: tuple[str, ...], value: Any) -> dict[str, Any]:
    out = {k: (replaced(v, (), None) if isinstance(v, dict) else v) for k, v in data.items()}
    if path:
        node = out
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
    return out


def check_outcome(make: Any, field: str) -> None:
    """``make()`` returns a Scenario or raises a CatsimError that names ``field``."""
    with time_limit(60):
        try:
            scenario = make()
        except CatsimError as exc:
            assert exc.field is not None, f"the error names no field: {exc}"
            leaf = field.rsplit(".", 1)[-1]
            if field in str(exc) or re.search(rf"\b{re.escape(leaf)}\b", exc.reason):
                return  # e.g. "vessel.tree.lambda1 = 0.75: ... (root_length_cm = 1e-06 ...)"
            # Two limits on implied quantities are blamed on the key that relaxes
            # them, with the numbers: a cap on the work (steps per branch, ...:
            # spacing_cm) and the turning M_max·l/EI (moment_step_max_Nm, when
            # youngs_modulus_pa or radius_cm made EI small). Anything else must name
            # the changed field.
            implied = r"more than the limit of [\d,]+ |would bend the catheter by M·l/EI"
            assert re.search(implied, exc.reason), (
                f"the error names {exc.field!r}, not the changed field {field!r}: {exc}"
            )
            return
    assert isinstance(scenario, Scenario)
    # A scenario that validates round-trips through its own dict.
    again = scenario_from_dict(scenario.to_dict())
    assert again.to_dict() == scenario.to_dict()


#: Values a dict can hold but TOML cannot: ints beyond 64 bits (ints beyond the
#: float range: test_scenario_from_dict_int_beyond_float_range).
dict_value = st.one_of(
    toml_value,
    st.integers(2**63, 2**256),
    st.just(-(2**100)),
)


@PROPERTY
@given(st.sampled_from(PATHS), dict_value)
def test_scenario_from_dict_fuzzed_field(where: tuple[str, tuple[str, ...]], value: Any) -> None:
    vessel, path = where
    data = replaced(base_scenario(vessel), path, value)
    check_outcome(lambda: scenario_from_dict(data), ".".join(path))


@pytest.mark.parametrize(
    ("path", "value"),
    [
        (("catheter", "radius_cm"), 10**400),  # OverflowError: int too large to convert
        (("tracking", "gamma"), -(10**400)),
        (("catheter",), 10**5000),  # ValueError: Exceeds the limit (4300 digits)
        (("seed",), 10**5000),
    ],
    ids=["radius-1e400", "gamma-minus-1e400", "catheter-5001-digits", "seed-5001-digits"],
)
def test_scenario_from_dict_int_beyond_float_range(path: tuple[str, ...], value: int) -> None:
    data = replaced(base_scenario("pieces"), path, value)
    with pytest.raises(CatsimError) as info:
        scenario_from_dict(data)
    assert info.value.field == ".".join(path)


def toml_repr(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        escaped = "".join(
            c if c.isprintable() and c not in '"\\' else f"\\U{ord(c):08x}" for c in value
        )
        return f'"{escaped}"'
    if isinstance(value, list):
        return "[" + ", ".join(toml_repr(v) for v in value) + "]"
    assert isinstance(value, dict)
    return "{" + ", ".join(f'"{k}" = {toml_repr(v)}' for k, v in value.items()) + "}"


def toml_document(data: dict[str, Any]) -> str:
    """TOML text of ``data``: top-level scalars first, then one table per dict."""
    lines = [f'"{k}" = {toml_repr(v)}' for k, v in data.items() if not isinstance(v, dict)]

    def table(name: str, body: dict[str, Any]) -> None:
        lines.append(f"[{name}]")
        lines.extend(f'"{k}" = {toml_repr(v)}' for k, v in body.items() if not isinstance(v, dict))
        for k, v in body.items():
            if isinstance(v, dict):
                table(f'{name}."{k}"', v)

    for k, v in data.items():
        if isinstance(v, dict):
            table(f'"{k}"', v)
    return "\n".join(lines) + "\n"


@PROPERTY
@given(st.sampled_from(PATHS), toml_value)
def test_load_scenario_fuzzed_toml(
    tmp_path_factory: pytest.TempPathFactory, where: tuple[str, tuple[str, ...]], value: Any
) -> None:
    vessel, path = where
    data = replaced(base_scenario(vessel), path, value)
    file = Path(tmp_path_factory.mktemp("toml")) / "fuzzed.toml"
    file.write_text(toml_document(data), encoding="utf-8")
    check_outcome(lambda: load_scenario(file), ".".join(path))


def test_toml_writer_round_trips() -> None:
    """The writer above spells NaN/inf, nested tables and escapes as TOML reads them."""
    data = replaced(base_scenario("tree"), ("seed",), [math.inf, -math.inf, 'a"\\\n', {"2": True}])
    back = tomllib.loads(toml_document(data))
    assert back["seed"][:2] == [math.inf, -math.inf] and back["seed"][2:] == ['a"\\\n', {"2": True}]
    assert back["vessel"]["tree"]["n_br"] == 2
    assert math.isnan(tomllib.loads(toml_document({"x": math.nan}))["x"])
    for vessel in ("pieces", "tree"):
        assert (
            load_scenario_from_text(toml_document(base_scenario(vessel))).catheter.length_cm == 1.5
        )
        assert scenario_from_dict(base_scenario(vessel)).catheter.length_cm == 1.5


def load_scenario_from_text(text: str) -> Scenario:
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        file = Path(d) / "base.toml"
        file.write_text(text, encoding="utf-8")
        return load_scenario(file)
