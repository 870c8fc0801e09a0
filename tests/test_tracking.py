"""Tracking loop acceptance (issue 3): closed-form paths and predicted failures; the
tracker API of issue 9: from_scenario, iter_steps, partial results, base pose, fork tests."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from catsim import Catheter, Centerline
from catsim.optimizers import Optimizer, OptimizerResult, StepProblem, create_optimizer
from catsim.planning.records import StepFailure, StepRecord, TrackResult, TrackState
from catsim.planning.tracking import Tracker, body_samples, step_seed, track
from catsim.scenario import TrackingSettings, load_scenario
from catsim.units import bending_stiffness
from catsim.vessels.pieces import pieces_to_polyline

BUILTIN = ("ga", "cmaes", "cobyla")
BENT = [[0.0, 0.0], [0.0, 1.0], [1.0, 1.0]]  # 1 cm up, then 1 cm right


def settings(**overrides: object) -> TrackingSettings:
    base = dict(
        tip_threshold_cm=0.1,
        body_threshold_cm=0.2,
        moment_step_max_Nm=5.0,
        moment_limit_Nm=None,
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
    tracker = Tracker(path, cat, settings(moment_limit_Nm=4.0), create_optimizer("cobyla"), seed=0)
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


# ------------------------------------------------------------ the tracker API (issue 9)


def untimed(steps: list[StepRecord]) -> list[StepRecord]:
    return [dataclasses.replace(s, time_s=0.0) for s in steps]


class StopAt:
    """An optimiser that raises KeyboardInterrupt at its ``call``-th step (1-based)."""

    def __init__(self, inner: Optimizer, call: int) -> None:
        self.inner, self.call, self.calls = inner, call, 0

    def minimize(self, problem: StepProblem) -> OptimizerResult:
        self.calls += 1
        if self.calls == self.call:
            raise KeyboardInterrupt
        return self.inner.minimize(problem)


def test_records_carry_the_base_pose_fields() -> None:
    names = [f.name for f in dataclasses.fields(StepRecord)]
    assert names.index("base") == names.index("depth") + 1
    assert names.index("base_heading") == names.index("base") + 1
    assert TrackResult("main", 1, 3).interrupted is False
    # The names other rooms import from tracking and selection are the records'.
    from catsim.planning import selection, tracking

    assert (tracking.StepRecord, tracking.StepFailure) == (StepRecord, StepFailure)
    assert (tracking.TrackResult, tracking.TrackState) == (TrackResult, TrackState)
    assert selection.ActuatorSummary.__module__ == "catsim.planning.records"
    assert selection.SelectionResult.__module__ == "catsim.planning.records"


def test_rail_records_put_the_base_on_the_path_at_the_depth() -> None:
    line = Centerline(BENT)
    cat = Catheter(1.0, 0.4, 1e8, n_actuators=2)
    result = track(line, cat, settings(), create_optimizer("cobyla"), seed=0)
    assert result.steps_completed >= 5
    ext = Centerline([[0.0, -1.0], *BENT])  # the access vessel: 1 cm (the catheter) below
    for rec in result.steps:
        assert rec.base == pytest.approx(tuple(ext.point(rec.depth)), abs=1e-12)
        t = ext.tangent(rec.depth)
        assert rec.base_heading == pytest.approx(math.atan2(t[1], t[0]), abs=1e-12)
        # The recorded tip is the catheter's tip from the recorded base pose.
        tip, heading = cat.tip(rec.moments, rec.base, rec.base_heading)
        assert rec.tip == pytest.approx(tuple(tip), abs=1e-12)
        assert rec.tip_heading == pytest.approx(heading, abs=1e-12)


def test_straight_records_push_the_base_along_the_previous_heading() -> None:
    line = Centerline(BENT)
    cat = Catheter(1.0, 0.4, 1e8, n_actuators=2)
    result = track(line, cat, settings(base_motion="straight"), create_optimizer("cobyla"), seed=0)
    assert result.steps_completed >= 5
    base, heading = np.array([0.0, -1.0]), math.pi / 2
    for rec in result.steps:
        base = base + rec.insertion_step * np.array([math.cos(heading), math.sin(heading)])
        assert rec.base == pytest.approx(tuple(base), abs=1e-9)
        base, heading = np.array(rec.base), rec.base_heading


def test_iter_steps_yields_what_track_collects() -> None:
    line = Centerline(BENT)
    cat = Catheter(2.0, 0.4, 1e8, n_actuators=1)
    tight = settings(tip_threshold_cm=1e-6, body_threshold_cm=1e-6)
    tracker = Tracker(line, cat, tight, create_optimizer("cobyla"), seed=0)
    outcomes = list(tracker.iter_steps())
    assert isinstance(outcomes[-1][0], StepFailure)
    assert all(isinstance(o, StepRecord) for o, _ in outcomes[:-1])
    # Each yielded state is the one after its step; the failure's is the one before it.
    assert [s.steps_done for _, s in outcomes] == [*range(1, len(outcomes)), len(outcomes) - 1]
    calls: list[int] = []
    result = tracker.track(progress=calls.append)
    assert calls == [1] * len(outcomes)
    assert untimed(result.steps) == untimed([o for o, _ in outcomes[:-1]])
    assert dataclasses.replace(result.failure, time_s=0.0) == dataclasses.replace(
        outcomes[-1][0], time_s=0.0
    )
    assert not result.interrupted and not result.success
    again, state = tracker.run()
    assert untimed(again.steps) == untimed(result.steps) and again.failure is not None
    assert state.steps_done == len(result.steps)


def test_ctrl_c_returns_the_finished_steps_marked_interrupted() -> None:
    line = Centerline([[0.0, 0.0], [0.0, 3.0]])
    cat = Catheter(2.0, 0.4, 1e8, n_actuators=2)
    full = track(line, cat, settings(), create_optimizer("cobyla"), seed=3, branch="b")
    assert full.success and full.steps_completed == 15
    stopper = StopAt(create_optimizer("cobyla"), call=5)
    calls: list[int] = []
    partial = track(line, cat, settings(), stopper, seed=3, branch="b", progress=calls.append)
    assert partial.interrupted and not partial.success and partial.failure is None
    assert partial.branch == "b" and partial.n_targets == 15
    assert untimed(partial.steps) == untimed(full.steps[:4])
    assert calls == [1, 1, 1, 1]
    # run() lets the interrupt through (selection handles it itself).
    tracker = Tracker(line, cat, settings(), StopAt(create_optimizer("cobyla"), 2), seed=3)
    with pytest.raises(KeyboardInterrupt):
        tracker.run()


def test_from_scenario_matches_a_tracker_built_by_hand() -> None:
    scenario = load_scenario("tree_a")
    branch = scenario.vessel.branch("01101")
    built = Tracker.from_scenario(scenario, 2, "01101", create_optimizer("cobyla"))
    assert built.branch == "01101" and built.seed == scenario.seed
    line = Centerline(branch.points)
    cat = Catheter(
        scenario.catheter.length_cm,
        scenario.catheter.radius_cm,
        scenario.catheter.youngs_modulus_pa,
        section_lengths=scenario.catheter.sections_for(2),
    )
    by_hand = Tracker(line, cat, scenario.tracking, create_optimizer("cobyla"), scenario.seed)
    assert built.targets.tolist() == by_hand.targets.tolist()
    assert built.targets.tolist() == scenario.tracking.nominal_arc_lengths(line.length).tolist()
    first = [o for o, _ in itertools.islice(built.iter_steps(), 3)]
    second = [o for o, _ in itertools.islice(by_hand.iter_steps(), 3)]
    assert untimed(first) == untimed(second)
    by_object = Tracker.from_scenario(scenario, 2, branch, create_optimizer("cobyla"), seed=7)
    assert by_object.branch == "01101" and by_object.seed == 7
    geometry = Tracker.from_scenario(scenario, 2, "01101", None)
    assert geometry.targets.tolist() == built.targets.tolist()
    with pytest.raises(ValueError, match="has no optimizer"):
        geometry.step(geometry.initial_state())
    with pytest.raises(ValueError, match="has no branch '9'"):
        Tracker.from_scenario(scenario, 2, "9", create_optimizer("cobyla"))


def test_actuator_counts_share_the_extended_path_of_a_branch() -> None:
    scenario = load_scenario("tree_a")
    line = Centerline(scenario.vessel.branch("10010").points)
    trackers = [
        Tracker.from_scenario(scenario, n, "10010", create_optimizer("ga"), centerline=line)
        for n in (1, 2, 3)
    ]
    assert all(t.path is trackers[0].path for t in trackers)
    assert trackers[0].path is line.with_access(scenario.catheter.length_cm)


def test_fork_tests_in_the_cores_numbers() -> None:
    cat = Catheter(2.0, 0.4, 1e8, n_actuators=1)
    tracker = Tracker(Centerline(BENT), cat, settings(), create_optimizer("cobyla"))
    # Extended path vertices at 0, 2, 3, 4 cm; the first target at 2 + 0.2 cm.
    assert tracker.path.arc_lengths_m.tolist() == pytest.approx([0.0, 0.02, 0.03, 0.04])
    start = tracker.initial_state()
    assert tracker.target_arc_m(0) == pytest.approx(0.022, abs=1e-15)
    assert tracker.step_stays_before(start, 0.03)  # base reach 0 + 2 * 0.2 cm, target 2.2 cm
    assert not tracker.step_stays_before(start, 0.02)  # the target lies past 2 cm
    # Base at 2 cm depth, tip 2 cm further at (0, 2): 1.8 cm from the target (0, 0.2),
    # so a base could reach 2 + 3.6 cm, past the vertex at 3 cm.
    ahead = TrackState(np.zeros(1), 2.0, np.array([0.0, 0.0]), math.pi / 2)
    assert tracker.tip_to_target(ahead) == pytest.approx(1.8, abs=1e-12)
    assert not tracker.step_stays_before(ahead, 0.03)
    # Same target: a branch with the same first vertices and a shorter tail.
    short_line = Centerline([[0.0, 0.0], [0.0, 1.0], [0.2, 1.0]])
    short = Tracker(short_line, cat, settings(), create_optimizer("cobyla"))
    assert short.n_targets == 6 and tracker.n_targets == 10
    assert all(tracker.same_target(short, t) for t in range(5))
    assert not tracker.same_target(short, 6)
