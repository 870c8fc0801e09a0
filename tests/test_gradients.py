"""Exact Jacobians of one step's distances (``evaluate_jacobian``, issue 14 item 1).

The core's gradients against central finite differences of the core's own
``evaluate`` (relative 1e-6 where the distances are smooth), at random states
including relaxed actuators (M = 0), 2D and 3D with roll, and against central
finite differences of the NumPy reference evaluators (``catsim.testing``), which
share no code with the core. At a kink (the base on a path vertex, a tie) the
gradient is one of the one-sided derivatives, as the header
cpp/include/catsim/step_jacobian.hpp states.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from catsim import _core
from catsim.testing import reference as ref
from catsim.testing import reference3d as ref3
from test_core3d_evaluator import (
    EI,
    L_CAT,
    curved,
    dense,
    helix_path,
    lift,
    planar_frame,
    state_on,
    tree_branch,
)

KEYS = {
    "d_tip": "d_tip_grad",
    "d_body_mean": "d_body_mean_grad",
    "d_body_max": "d_body_max_grad",
    "objective": "objective_grad",
}
SAMPLES = (np.arange(100) + 0.5) * L_CAT / 100


def steps(n: int, roll: bool = False) -> np.ndarray:
    """Finite-difference steps: 1e-4 N·m, 1e-7 m, 1e-6 rad."""
    return np.array([1e-4] * n + [1e-7] + ([1e-6] if roll else []))


def central(evaluate, u: np.ndarray, h: np.ndarray) -> dict[str, np.ndarray]:
    """Central differences of every output of ``evaluate`` (a batch function) at u."""
    rows = [u + s * h[i] * np.eye(len(u))[i] for i in range(len(u)) for s in (1.0, -1.0)]
    out = evaluate(np.array(rows))
    return {key: (out[key][0::2] - out[key][1::2]) / (2 * h) for key in KEYS}


def assert_gradients(got: dict, fd: dict[str, np.ndarray], rtol: float = 1e-6) -> None:
    keys = KEYS
    if got["d_body_max"] < 1e-15:
        # A straight body lying on a straight path: every b_j = 0, where the
        # distance is not differentiable; the gradient given is the subgradient 0.
        np.testing.assert_array_equal(got["body_jac"], 0.0)
        keys = {"d_tip": "d_tip_grad"}
    for key, grad in keys.items():
        g = np.asarray(got[grad])
        # The floor is the differences' own rounding: coordinates of ~0.1 m carry
        # ~1e-17 m, divided by the 1e-7 m step: ~1e-10.
        atol = rtol * np.abs(g).max() + 1e-10
        np.testing.assert_allclose(g, fd[key], rtol=rtol, atol=atol, err_msg=key)


PLANAR = {"tree": tree_branch, "curved": curved, "dense": lambda: dense(tree_branch(), 10_001)}


@pytest.mark.parametrize("geometry", sorted(PLANAR))
@pytest.mark.parametrize("motion", ["rail", "straight"])
@pytest.mark.parametrize("n", [1, 3])
def test_planar_gradients_match_central_differences(geometry: str, motion: str, n: int) -> None:
    rng = np.random.default_rng(len(geometry) + 10 * n)
    v2 = PLANAR[geometry]()
    path = _core.Polyline(v2)
    ev = _core.StepEvaluator(_core.ArcChain(np.full(n, L_CAT / n), EI), path, 0.8, motion)
    h = steps(n)
    for depth, relaxed in ((0.03, True), (0.013, False), (0.045, False), (0.03, False)):
        base, heading = state_on(path, depth)
        moments = np.zeros(n) if relaxed else rng.uniform(-2, 2, n)
        u = np.append(np.zeros(n) if relaxed else rng.uniform(-1, 1, n), rng.uniform(5e-4, 1.5e-3))
        target = min(depth + L_CAT + 0.002, path.length)

        def batch(a, moments=moments, depth=depth, base=base, heading=heading, target=target):
            return ev.evaluate(moments, depth, base, heading, target, SAMPLES, a)

        got = ev.evaluate_jacobian(moments, depth, base, heading, target, SAMPLES, u)
        want = batch(u[None])
        for key in KEYS:  # the same values as evaluate()
            np.testing.assert_allclose(got[key], want[key][0], rtol=1e-12, atol=1e-17, err_msg=key)
        if relaxed and geometry != "curved":
            assert got["d_body_max"] < 1e-15  # the case assert_gradients describes
        assert_gradients(got, central(batch, u, h))


def helix_state(path: _core.Polyline3, depth: float, roll: float) -> tuple[np.ndarray, np.ndarray]:
    c, s = math.cos(roll), math.sin(roll)
    frame = path.frames_at(np.array([depth]))[0] @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    return path.points_at(np.array([depth]))[0], frame


@pytest.mark.parametrize("motion", ["rail", "straight"])
@pytest.mark.parametrize("n", [1, 2, 4])
@pytest.mark.parametrize("roll", [False, True])
def test_3d_gradients_match_central_differences(motion: str, n: int, roll: bool) -> None:
    rng = np.random.default_rng(5 * n + roll)
    path = _core.Polyline3(helix_path(), np.array([0.3, -0.2, 0.9]))
    lengths = rng.uniform(0.5, 1.5, n)
    lengths *= L_CAT / lengths.sum()
    chain = _core.ArcChain(lengths, EI, rng.uniform(-math.pi, math.pi, n))
    ev = _core.StepEvaluator3(chain, path, 0.7, motion, roll)
    h = steps(n, roll)
    for depth, relaxed in ((0.0, True), (0.03, True), (0.012, False), (0.05, False)):
        alpha = float(rng.uniform(-1, 1))
        base, frame = helix_state(path, depth, alpha)
        moments = np.zeros(n) if relaxed else rng.uniform(-3, 3, n)
        du = np.zeros(n) if relaxed else rng.uniform(-1, 1, n)
        droll = [rng.uniform(-0.5, 0.5)] if roll else []
        u = np.concatenate([du, [rng.uniform(5e-4, 2e-3)], droll])
        target = depth + L_CAT + 0.003

        state = (moments, depth, alpha, base, frame, target, SAMPLES)

        def batch(a, state=state):
            return ev.evaluate(*state, a)

        got = ev.evaluate_jacobian(moments, depth, alpha, base, frame, target, SAMPLES, u)
        want = batch(u[None])
        for key in KEYS:
            np.testing.assert_allclose(got[key], want[key][0], rtol=1e-12, atol=1e-17, err_msg=key)
        assert got["body_jac"].shape == (100, ev.n_variables)
        assert_gradients(got, central(batch, u, h))


def test_per_sample_rows_are_the_gradients_of_each_body_distance() -> None:
    """Each row of body_jac against central differences of its own b_j, and the
    mean / max gradients are the mean of the rows / the active row."""
    rng = np.random.default_rng(11)
    path = _core.Polyline3(helix_path())
    chain = _core.ArcChain(np.full(3, L_CAT / 3), EI, np.radians([0.0, 90.0, 200.0]))
    ev = _core.StepEvaluator3(chain, path, 1.0, "rail", True)
    base, frame = helix_state(path, 0.02, 0.3)
    moments = rng.uniform(-2, 2, 3)
    u = np.array([0.4, -0.3, 0.2, 1e-3, 0.1])
    args = (moments, 0.02, 0.3, base, frame, 0.045, SAMPLES)
    got = ev.evaluate_jacobian(*args, u)
    h = steps(3, True)
    fd = np.empty_like(got["body_jac"])
    for i in range(5):
        e = np.eye(5)[i] * h[i]
        up, down = ev.evaluate_jacobian(*args, u + e), ev.evaluate_jacobian(*args, u - e)
        fd[:, i] = (up["body"] - down["body"]) / (2 * h[i])
    np.testing.assert_allclose(got["body_jac"], fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())
    np.testing.assert_allclose(got["d_body_mean_grad"], fd.mean(axis=0), rtol=1e-6, atol=1e-12)
    j = int(np.argmax(got["body"]))
    assert got["body_max_sample"] == j
    np.testing.assert_array_equal(got["d_body_max_grad"], got["body_jac"][j])


def test_planar_gradients_match_the_numpy_references_differences() -> None:
    rng = np.random.default_rng(21)
    v2 = tree_branch()
    n = 3
    lengths = np.full(n, L_CAT / n)
    path = _core.Polyline(v2)
    ev = _core.StepEvaluator(_core.ArcChain(lengths, EI), path, 1.0, "rail")
    depth = 0.026
    base, heading = state_on(path, depth)
    target = depth + L_CAT + 0.002
    for _ in range(3):
        moments = rng.uniform(-2, 2, n)
        u = np.append(rng.uniform(-1, 1, n), 1e-3)
        got = ev.evaluate_jacobian(moments, depth, base, heading, target, SAMPLES, u)

        def batch(a, moments=moments):
            return ref.reference_evaluate(
                lengths, EI, v2, moments, depth, base, heading, target, SAMPLES, a
            )  # fmt: skip

        assert_gradients(got, central(batch, u, steps(n)), rtol=1e-5)


def test_3d_gradients_match_the_numpy_references_differences() -> None:
    rng = np.random.default_rng(22)
    v = helix_path()
    e1 = np.array([0.3, -0.2, 0.9])
    n = 2
    lengths = np.array([0.008, 0.012])
    psi = np.array([0.4, 2.0])
    path = _core.Polyline3(v, e1)
    ev = _core.StepEvaluator3(_core.ArcChain(lengths, EI, psi), path, 0.7, "rail", True)
    depth, alpha = 0.03, 0.2
    base, frame = helix_state(path, depth, alpha)
    target = depth + L_CAT + 0.003
    for _ in range(2):
        moments = rng.uniform(-3, 3, n)
        u = np.concatenate([rng.uniform(-1, 1, n), [1e-3, rng.uniform(-0.5, 0.5)]])
        got = ev.evaluate_jacobian(moments, depth, alpha, base, frame, target, SAMPLES, u)

        def batch(a, moments=moments):
            return ref3.reference_evaluate3(
                lengths, EI, psi, v, e1, moments, depth, alpha, base, frame, target, SAMPLES, a,
                gamma=0.7, base_motion="rail", roll=True,
            )  # fmt: skip

        assert_gradients(got, central(batch, u, steps(n, True)), rtol=1e-5)


def test_base_on_a_vertex_takes_the_incoming_segments_one_sided_derivative() -> None:
    """Rail: with d + dd exactly on a path vertex the base frame jumps; the
    evaluator uses the incoming segment there, and the gradient is its side's
    (the backward difference), not the forward one."""
    v2 = tree_branch()
    path = _core.Polyline(v2)
    n = 2
    ev = _core.StepEvaluator(_core.ArcChain(np.full(n, L_CAT / n), EI), path, 1.0, "rail")
    vertex = float(path.arc_lengths[2])  # the end of the 4 cm root: a 75 degree corner
    depth, moments = vertex - 1e-3, np.array([0.5, -0.4])
    base, heading = state_on(path, depth)
    u = np.array([0.1, 0.2, 1e-3])  # d + dd = the vertex
    target = vertex + L_CAT
    got = ev.evaluate_jacobian(moments, depth, base, heading, target, SAMPLES, u)
    hd = 1e-8

    def at(dd: float) -> float:
        a = np.array([[0.1, 0.2, dd]])
        return float(ev.evaluate(moments, depth, base, heading, target, SAMPLES, a)["d_tip"][0])

    backward = (at(1e-3) - at(1e-3 - hd)) / hd
    forward = (at(1e-3 + hd) - at(1e-3)) / hd
    assert abs(forward - backward) > 0.1  # a real kink
    assert got["d_tip_grad"][n] == pytest.approx(backward, rel=1e-5)


def test_planar_evaluator_matches_the_3d_one_on_planar_input() -> None:
    rng = np.random.default_rng(4)
    v2 = curved()
    path2, path3 = _core.Polyline(v2), _core.Polyline3(lift(v2))
    chain = _core.ArcChain(np.full(3, L_CAT / 3), EI)
    e2 = _core.StepEvaluator(chain, path2, 1.0, "rail")
    e3 = _core.StepEvaluator3(chain, path3, 1.0, "rail", False)
    base, heading = state_on(path2, 0.03)
    moments, u = rng.uniform(-2, 2, 3), np.append(rng.uniform(-1, 1, 3), 1e-3)
    a = e2.evaluate_jacobian(moments, 0.03, base, heading, 0.052, SAMPLES, u)
    base3, frame = np.append(base, 0.0), planar_frame(heading)
    b = e3.evaluate_jacobian(moments, 0.03, 0.0, base3, frame, 0.052, SAMPLES, u)
    for grad in KEYS.values():
        np.testing.assert_allclose(b[grad], a[grad], rtol=1e-10, atol=1e-14, err_msg=grad)


def test_bad_actions_are_refused_by_name() -> None:
    path = _core.Polyline(tree_branch())
    ev = _core.StepEvaluator(_core.ArcChain(np.full(2, L_CAT / 2), EI), path, 1.0, "rail")
    args = (np.zeros(2), 0.0, np.array([0.0, -L_CAT]), math.pi / 2, 0.022, SAMPLES)
    with pytest.raises(ValueError, match="action must have 3 entries, got shape \\(4,\\)"):
        ev.evaluate_jacobian(*args, np.zeros(4))
    with pytest.raises(ValueError, match="action contains a non-finite value"):
        ev.evaluate_jacobian(*args, np.array([0.0, np.nan, 1e-3]))
    with pytest.raises(TypeError, match=r"action must be a numpy\.ndarray"):
        ev.evaluate_jacobian(*args, [0.0, 0.0, 1e-3])
    with pytest.raises(ValueError, match="turning M l / EI is not finite"):
        ev.evaluate_jacobian(*args, np.array([1e308, 1e308, 1e-3]))
