"""The near-miss rescue (catsim.planning.rescue): which failures it attempts, that a
rescued plan is a certificate, and that a selection with it only gains branches and
does not depend on the number of workers.

Thresholds by hand from scenarios/tree_b.toml: d_tip <= 0.1 cm, d_body <= 0.2 cm;
the default near miss (near_excess 0.15, near_steps 8): d_tip <= 0.115 cm,
d_body_max <= 0.23 cm, failing step at most 8 before the last.
"""

from __future__ import annotations

import contextlib
import io

import pytest

from catsim import cli
from catsim.io.store import RunStore
from catsim.optimizers.slsqp import Slsqp
from catsim.planning.monotone import plan_actions
from catsim.planning.records import StepFailure, StepRecord, TrackResult
from catsim.planning.rescue import (
    DEFAULT_RESCUE,
    Attempt,
    RescuePlan,
    near_miss,
    rescue_branch,
    rescue_plan,
)
from catsim.planning.selection import select
from catsim.planning.tracking import Tracker
from catsim.scenario import load_scenario

TIP, BODY = 0.1, 0.2  # scenarios/tree_b.toml

# Branches of tree_b that 2 actuators fail near their end when each is tracked alone
# (no n = 1 hint) and that the rescue tracked when this test was written
# (benchmarks/README.md, "parity2"); which ones it tracks is chaotic in the last
# digits of the step solves, so the test asks for at least one of them.
CANDIDATES = ("00010110", "11011000", "11000011")


@pytest.fixture(scope="module")
def tree_b():
    return load_scenario("tree_b")


def _failed(n_targets: int, step: int, d_tip: float, d_body_max: float, broken=("d_tip",)):
    failure = StepFailure(
        step=step,
        target_arc=1.0,
        d_tip=d_tip,
        d_body_mean=0.05,
        d_body_max=d_body_max,
        broken=tuple(broken),
        action=(0.0, 0.0, 0.1),
        evaluations=1,
        time_s=0.0,
    )
    return TrackResult("00010110", 2, n_targets, [], failure)


def test_near_miss_by_hand(tree_b) -> None:
    geometry = Tracker.from_scenario(tree_b, 2, "00010110", None)
    assert geometry.settings.tip_threshold_cm == TIP
    assert geometry.settings.body_threshold_cm == BODY
    plan = DEFAULT_RESCUE
    assert plan.near_steps == 8 and plan.near_excess == 0.15
    yes = [
        _failed(70, 70, 0.1001, 0.2),  # the last step, by a hair
        _failed(70, 62, 0.1149, 0.2),  # 8 steps before the end, d_tip < 0.115
        _failed(70, 66, 0.1, 0.2299, ("d_body",)),  # d_body_max < 0.23
    ]
    no = [
        _failed(70, 61, 0.1001, 0.2),  # 9 steps before the end
        _failed(70, 70, 0.1151, 0.2),  # d_tip > 0.115
        _failed(70, 70, 0.1, 0.2301, ("d_body",)),  # d_body_max > 0.23
        _failed(70, 70, 0.1, 0.2, ("bounds",)),  # a replayed action out of its box
    ]
    assert [near_miss(t, geometry, plan) for t in yes] == [True] * 3
    assert [near_miss(t, geometry, plan) for t in no] == [False] * 4
    done = TrackResult("00010110", 2, 70, [], None)  # a success is never attempted
    assert not near_miss(done, geometry, plan)
    wider = RescuePlan(near_steps=9, near_excess=0.2)
    assert near_miss(no[0], geometry, wider) and near_miss(no[1], geometry, wider)


def test_attempt_labels() -> None:
    assert Attempt(1, gamma=4.0).label == "rescue: last 1 step, gamma 4"
    assert Attempt(8, body_factor=0.8).label == "rescue: last 8 steps, body 0.8 thr"


def test_rescue_is_on_by_default_with_slsqp_only() -> None:
    assert rescue_plan(None, "slsqp") is DEFAULT_RESCUE
    assert rescue_plan(None, "ga") is None and rescue_plan(None, "cobyla") is None
    assert rescue_plan(True, "ga") is DEFAULT_RESCUE
    assert rescue_plan(False, "slsqp") is None
    custom = RescuePlan(budget=5)
    assert rescue_plan(custom, "ga") is custom
    with pytest.raises(TypeError, match="rescue must be True or False"):
        rescue_plan("on", "slsqp")  # type: ignore[arg-type]


def _replays_feasibly(tree_b, branch: str, plan: TrackResult) -> None:
    """Replay ``plan``'s actions on a fresh geometry-only tracker from the initial state:
    every step is feasible under tree_b's thresholds and the plan reaches the end."""
    fresh = Tracker.from_scenario(tree_b, 2, branch, None)
    state = fresh.initial_state()
    for record, action in zip(plan.steps, plan_actions(plan)[:, :3], strict=True):
        outcome, state = fresh.apply_action(state, action)
        assert isinstance(outcome, StepRecord), (branch, outcome)
        assert outcome.d_tip <= TIP and outcome.d_body_max <= BODY
        assert outcome.d_tip == record.d_tip and outcome.d_body_max == record.d_body_max
    assert state.steps_done == fresh.n_targets == plan.n_targets


def test_rescued_plan_is_a_certificate(tree_b) -> None:
    rescued = 0
    for branch in CANDIDATES:
        tracker = Tracker.from_scenario(tree_b, 2, branch, Slsqp())
        greedy = tracker.track()
        if greedy.success or not near_miss(greedy, tracker, DEFAULT_RESCUE):
            continue  # the solver moved this branch (see CANDIDATES)
        found = rescue_branch(tracker, greedy, DEFAULT_RESCUE)
        if found is None:
            continue
        rescued += 1
        assert found.success and found.plan_source.startswith("rescue: last ")
        # The steps before the re-planned ones are the greedy plan's own records.
        back = int(found.plan_source.split()[2])
        kept = greedy.steps_completed - back
        assert all(a is b for a, b in zip(found.steps[:kept], greedy.steps[:kept], strict=True))
        _replays_feasibly(tree_b, branch, found)
    assert rescued >= 1


@pytest.mark.slow
def test_selection_with_rescue_only_gains_and_ignores_workers(tree_b) -> None:
    off = select(tree_b, [2], workers=1, rescue=False)
    on = select(tree_b, [2], workers=1)
    on2 = select(tree_b, [2], workers=2)
    (d,) = on.designs
    gained = [b for b, t in on.tracks[d].items() if t.plan_source.startswith("rescue")]
    assert gained
    for branch, track in off.tracks[d].items():
        mine = on.tracks[d][branch]
        if track.success:  # a branch the greedy walk tracks keeps its plan
            assert mine.plan_source == "search"
            assert (plan_actions(mine) == plan_actions(track)).all()
        elif branch in gained:
            assert mine.success
            _replays_feasibly(tree_b, branch, mine)
        else:
            assert not mine.success
    for branch, track in on.tracks[d].items():
        other = on2.tracks[d][branch]
        assert other.plan_source == track.plan_source
        assert (plan_actions(other) == plan_actions(track)).all()


def test_cli_rescue_off_is_recorded(tmp_path) -> None:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        code = cli.main(
            [
                "select",
                "--tree",
                "scenario_1",
                "--actuators",
                "1",
                "--workers",
                "1",
                "--rescue",
                "off",
                "--out",
                str(tmp_path / "run"),
            ]
        )
    assert code == 0
    store = RunStore.open(tmp_path / "run")
    try:  # the run's header (compared on --resume) says the rescue was off
        assert store.header["settings"]["rescue"] == "off"
    finally:
        store.close()
