"""Tracking loop acceptance (issue 3): closed-form paths and predicted failures."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from catsim import Catheter, Centerline
from catsim.optimizers.base import create_optimizer
from catsim.planning.tracking import StepFailure, Tracker, body_samples, step_seed, track
from catsim.scenario import TrackingSettings
from catsim.units import bending_stiffness
from catsim.vessels.pieces import pieces_to_polyline

BUILTIN = ("ga", "cmaes", "cobyla")


def settings(**overrides: object) -> TrackingSettings:
    base = dict(
        tip_threshold_cm=0.1,
        body_threshold_cm=0.2,
        moment_step_max_nm=5.0,
        moment_limit_nm=None,
        spacing_cm=0.2,
        n_points=None,
        body_samples=100,
        gamma=1.0,
        sample_scheme="grid",
        body_metric="max",
        base_motion="rail",
    )
    base.update(overrides)
    return TrackingSettings(**base)  # type: ignore[arg-type]


@pytest.mark.parametrize("name", BUILTIN)
def test_straight_centerline_needs_no_bending(name: str) -> None:
    path = Centerline([[0.0, 0.0], [0.0, 3.0]])
    cat = Catheter(2.0, 0.4, 1e8, n_actuators=2)
    result = track(path, cat, settings(), create_optimizer(name), seed=3)
    assert result.success and result.steps_completed == 15
    for step in result.steps:
        assert max(abs(m) for m in step.moments) < 1e-3
        assert step.d_tip <= 1e-3
    # The tip ends on the centerline end (0, 3).
    assert result.steps[-1].tip == pytest.approx((0.0, 3.0), abs=1e-3)


@pytest.mark.parametrize("name", BUILTIN)
def test_arc_centerline_recovers_curvature_moment(name: str) -> None:
    # A straight lead-in, then a circular arc of radius R = 4 cm turning 120 degrees.
    radius = 4.0
    points = pieces_to_polyline(["line 1", f"arc {radius} 120"])
    cat = Catheter(2.0, 0.4, 1e8, n_actuators=1)
    result = track(
        Centerline(points), cat, settings(tip_threshold_cm=0.05), create_optimizer(name), seed=1
    )
    assert result.success
    # Closed form: a section lying on an arc of curvature 1/R carries M = EI / R.
    expected = bending_stiffness(0.4, 1e8) / (radius / 100.0)
    # Once the whole catheter (2 cm) is on the arc, i.e. the base is past the arc start.
    on_arc = [s for s in result.steps if s.target_arc - cat.length >= 1.0 + 0.2]
    assert len(on_arc) >= 5
    assert on_arc[-1].moments[0] == pytest.approx(expected, rel=0.02)


@pytest.mark.parametrize("name", BUILTIN)
def test_impossible_thresholds_fail_where_predicted(name: str) -> None:
    # Straight for 1 cm, then a sharp 90 degree corner. Targets every 0.2 cm:
    # on the straight part the warm start (push by d_TN, keep M = 0) is exact,
    # so steps 1..5 succeed; the first target past the corner (step 6) cannot be
    # reached with the body within 1e-6 cm of an L-shaped path by a chain of arcs.
    path = Centerline([[0.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    cat = Catheter(2.0, 0.4, 1e8, n_actuators=1)
    tight = settings(tip_threshold_cm=1e-6, body_threshold_cm=1e-6)
    result = track(path, cat, tight, create_optimizer(name), seed=0)
    assert not result.success
    assert result.steps_completed == 5
    failure = result.failure
    assert isinstance(failure, StepFailure)
    assert failure.step == 6
    assert failure.target_arc == pytest.approx(1.2)
    assert failure.broken and set(failure.broken) <= {"d_tip", "d_body"}
    # Whatever is reported broken really is above its threshold.
    if "d_body" in failure.broken:
        assert failure.d_body_max > 1e-6
    if "d_tip" in failure.broken:
        assert failure.d_tip > 1e-6


def test_same_seed_same_numbers_and_seeds_depend_on_step_only() -> None:
    points = pieces_to_polyline(["line 1", "arc 3 60", "line 1"])
    cat = Catheter(2.0, 0.4, 1e8, n_actuators=2)
    mc = settings(sample_scheme="mc")
    a = track(Centerline(points), cat, mc, create_optimizer("cmaes"), seed=5)
    b = track(Centerline(points), cat, mc, create_optimizer("cmaes"), seed=5)
    strip = [dataclasses.replace(s, time_s=0.0) for s in a.steps]
    assert strip == [dataclasses.replace(s, time_s=0.0) for s in b.steps]
    # The step seed is a pure function of (seed, n, step).
    s1 = step_seed(5, 2, 7).generate_state(4)
    assert np.array_equal(s1, step_seed(5, 2, 7).generate_state(4))
    assert not np.array_equal(s1, step_seed(5, 3, 7).generate_state(4))


def test_body_sample_schemes() -> None:
    grid = body_samples("grid", 4, 2.0, np.random.default_rng(0))
    assert grid.tolist() == [0.25, 0.75, 1.25, 1.75]  # (j - 1/2) l / S by hand
    mc = body_samples("mc", 1000, 2.0, np.random.default_rng(0))
    assert mc.min() > 0.0 and mc.max() <= 2.0
    with pytest.raises(ValueError, match="sample scheme"):
        body_samples("sobol", 4, 2.0, np.random.default_rng(0))


def test_initial_state_and_bounds_follow_method() -> None:
    path = Centerline([[0.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    cat = Catheter(2.0, 0.4, 1e8, n_actuators=3)
    tracker = Tracker(path, cat, settings(moment_limit_nm=4.0), create_optimizer("cobyla"), seed=0)
    state = tracker.initial_state()
    # Straight in the access vessel, base 2 cm before the start, tip at the start.
    assert state.base.tolist() == pytest.approx([0.0, -2.0])
    assert state.heading == pytest.approx(math.pi / 2)
    tip, _ = tracker.tip(state)
    assert tip.tolist() == pytest.approx([0.0, 0.0], abs=1e-12)
    problem, _ = tracker.problem(state)
    # |dM_i| <= min(M_max, M_limit) from M = 0, dd in [0.5, 2] * 0.2 cm.
    assert problem.lower.tolist() == pytest.approx([-4.0, -4.0, -4.0, 0.1])
    assert problem.upper.tolist() == pytest.approx([4.0, 4.0, 4.0, 0.4])
    assert problem.warm_start.tolist() == pytest.approx([0.0, 0.0, 0.0, 0.2])


def test_straight_base_motion_on_a_straight_path_matches_rail() -> None:
    path = Centerline([[0.0, 0.0], [0.0, 2.0]])
    cat = Catheter(2.0, 0.4, 1e8, n_actuators=1)
    for motion in ("rail", "straight"):
        result = track(path, cat, settings(base_motion=motion), create_optimizer("cobyla"), seed=0)
        assert result.success
        assert result.steps[-1].depth == pytest.approx(2.0, abs=1e-3)
