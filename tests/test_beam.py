"""Look-ahead by backtracking (issue 14 item 4; catsim.planning.beam)."""

from __future__ import annotations

import pytest

from catsim.planning.beam import BeamPlan, candidate_seed, look_ahead, parse_plan
from catsim.planning.records import StepFailure, StepRecord, TrackResult


def test_parse_plan():
    assert parse_plan("greedy") is None
    assert parse_plan(None) is None
    assert parse_plan("beam:4") == BeamPlan(4, 100)
    assert parse_plan("Beam:2:7") == BeamPlan(2, 7)
    assert parse_plan("beam:4").label == "beam:4"
    assert parse_plan("beam:4:7").label == "beam:4:7"


@pytest.mark.parametrize("text", ["beam", "beam:1", "beam:17", "beam:x", "beam:4:0", "dfs:4", ""])
def test_parse_plan_refuses(text):
    with pytest.raises(ValueError) as info:
        parse_plan(text)
    assert str(info.value) == (
        "--plan: expected 'greedy', 'beam:K' or 'beam:K:B' (K candidates per step from 2 "
        f"to 16, B step solves per branch >= 1), got {text!r}"
    )


def test_candidate_seeds():
    assert candidate_seed(7, 0) == 7
    seeds = [candidate_seed(7, k) for k in range(1, 6)]
    assert len(set(seeds)) == 5 and 7 not in seeds
    assert all(0 <= s < 2**63 for s in seeds)
    assert seeds == [candidate_seed(7, k) for k in range(1, 6)]  # a function of (seed, k)
    assert candidate_seed(8, 1) != candidate_seed(7, 1)


def _record(step: int, k: int) -> StepRecord:
    return StepRecord(
        step=step,
        target_arc=0.0,
        target=(0.0, 0.0),
        moments=(0.0,),
        moment_change=(0.0,),
        insertion_step=float(k),  # the fake encodes the candidate taken here
        depth=0.0,
        tip=(0.0, 0.0),
        tip_heading=0.0,
        d_tip=0.0,
        d_body_mean=0.0,
        d_body_max=0.0,
        objective=0.0,
        evaluations=1,
        time_s=0.0,
    )


class _Motion:
    n_variables = 2


class FakeTracker:
    """A branch of 3 steps; a state is the tuple of candidates taken; step t with
    candidate k is feasible iff the path with k appended is in ``allowed``."""

    seed = 11
    n_targets = 3
    motion = _Motion()

    def __init__(self, allowed: set[tuple[int, ...]]) -> None:
        self.allowed = allowed
        self.solves: list[tuple[int, ...]] = []
        self.seeds = [candidate_seed(self.seed, k) for k in range(16)]

    def initial_state(self):
        return ()

    def new_result(self) -> TrackResult:
        return TrackResult("b", 1, self.n_targets)

    def apply_action(self, state, action):
        k = int(action[1])
        return _record(len(state) + 1, k), (*state, k)

    def step(self, state, seed=None):
        k = self.seeds.index(seed)
        path = (*state, k)
        self.solves.append(path)
        if path in self.allowed:
            return _record(len(path), k), path
        return StepFailure(len(path), 0.0, 1.0, 1.0, 1.0, ("d_tip",), (0.0, 0.0), 1, 0.0), state


def _greedy(path: tuple[int, ...]) -> TrackResult:
    t = TrackResult("b", 1, 3)
    t.steps = [_record(i + 1, k) for i, k in enumerate(path)]
    t.failure = StepFailure(len(path) + 1, 0.0, 1.0, 1.0, 1.0, ("d_tip",), (0.0, 0.0), 1, 0.0)
    return t


# Greedy took candidate 0 at steps 1 and 2 and failed step 3. Step 3 is feasible only
# after candidate 1 at step 2, and then only with candidate 2.
ALLOWED = {(0,), (0, 0), (0, 1), (0, 1, 2)}


def test_backtracks_in_depth_first_order():
    fake = FakeTracker(ALLOWED)
    found = look_ahead(fake, _greedy((0, 0)), BeamPlan(3, 100))  # type: ignore[arg-type]
    assert found is not None and found.success
    assert found.plan_source == "beam:3:100"
    assert [int(s.insertion_step) for s in found.steps] == [0, 1, 2]
    # By hand: candidates 1, 2 of step 3 after (0, 0); back to step 2, candidate 1;
    # then step 3 candidates 0, 1, 2.
    assert fake.solves == [(0, 0, 1), (0, 0, 2), (0, 1), (0, 1, 0), (0, 1, 1), (0, 1, 2)]


def test_budget_and_width_and_depth_bound_the_search():
    assert look_ahead(FakeTracker(ALLOWED), _greedy((0, 0)), BeamPlan(3, 5)) is None  # type: ignore[arg-type]
    # Width 2 never tries candidate 2, which step 3 needs.
    assert look_ahead(FakeTracker(ALLOWED), _greedy((0, 0)), BeamPlan(2, 100)) is None  # type: ignore[arg-type]
    # Depth 0: no backtracking behind the step greedy failed.
    fake = FakeTracker(ALLOWED)
    assert look_ahead(fake, _greedy((0, 0)), BeamPlan(3, 100, depth=0)) is None  # type: ignore[arg-type]
    assert fake.solves == [(0, 0, 1), (0, 0, 2)]


def test_a_successful_greedy_plan_is_left_alone():
    done = TrackResult("b", 1, 1)
    done.steps = [_record(1, 0)]
    assert look_ahead(FakeTracker(set()), done, BeamPlan(2, 10)) is None  # type: ignore[arg-type]


def test_cli_refuses_a_bad_plan(tmp_path):
    import subprocess
    import sys

    out = tmp_path / "out"
    done = subprocess.run(
        [sys.executable, "-m", "catsim", "select", "--tree", "tree_a", "--plan", "beam:1",
         "--out", str(out)],
        capture_output=True,
        text=True,
    )  # fmt: skip
    assert done.returncode == 2
    assert "--plan: expected 'greedy', 'beam:K' or 'beam:K:B'" in done.stderr
    assert not out.exists()


def test_look_ahead_tracks_a_tree_a_branch_greedy_fails():
    """tree_a, 2 actuators, ga, branch 00000: the greedy walk fails it, beam:4 tracks
    it; its plan, replayed action by action on a fresh tracker, passes every check."""
    from catsim.optimizers import create_optimizer
    from catsim.planning.monotone import plan_actions
    from catsim.planning.tracking import Tracker
    from catsim.scenario import load_scenario

    scenario = load_scenario("tree_a")
    tracker = Tracker.from_scenario(scenario, 2, "00000", create_optimizer("ga"))
    greedy = tracker.track()
    assert not greedy.success
    found = look_ahead(tracker, greedy, BeamPlan(4, 100))
    assert found is not None and found.success and found.plan_source == "beam:4"
    # The search starts on the greedy path: it keeps a prefix of it.
    kept = 0
    while found.steps[kept].moment_change == greedy.steps[kept].moment_change:
        kept += 1
    assert kept >= greedy.steps_completed - 8
    fresh = Tracker.from_scenario(scenario, 2, "00000", None)
    state = fresh.initial_state()
    limits = (scenario.tracking.tip_threshold_cm, scenario.tracking.body_threshold_cm)
    for action, step in zip(plan_actions(found), found.steps, strict=True):
        outcome, state = fresh.apply_action(state, action[:3])
        assert isinstance(outcome, StepRecord)
        assert outcome.d_tip <= limits[0]
        assert outcome.tip == step.tip
    assert state.steps_done == fresh.n_targets
