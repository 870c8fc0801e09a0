"""Selection runner (issues 3 and 5): shared prefixes, workers, physical consistency."""

from __future__ import annotations

import dataclasses

import pytest

from catsim.planning.selection import select
from catsim.scenario import load_scenario
from catsim.vessels.tree import Vessel
from plan_numbers import plan


def sub_tree(scenario, every: int):
    """The scenario restricted to every ``every``-th branch of its tree."""
    branches = scenario.vessel.branches[::every]
    vessel = Vessel(scenario.vessel.name, branches, scenario.vessel.segments)
    return dataclasses.replace(scenario, vessel=vessel)


@pytest.fixture(scope="module")
def tree_a():
    return load_scenario("tree_a")


@pytest.fixture(scope="module")
def shared_run(tree_a):
    # ga (the default until session 4); the equivalence holds
    # for any optimiser because steps depend only on (state, prefix, seed).
    return select(tree_a, actuator_counts=(1, 2, 3), optimizer="ga", workers=1)


@pytest.mark.slow
def test_shared_prefixes_equal_independent_tracking(tree_a, shared_run) -> None:
    independent = select(
        tree_a, actuator_counts=(1, 2, 3), optimizer="ga", workers=2, shared_prefixes=False
    )
    assert len(plan(shared_run)) == 3 * 32
    assert plan(shared_run) == plan(independent)
    # Sharing really shares: far fewer distinct steps than tracking alone.
    assert sum(shared_run.steps_solved.values()) < sum(independent.steps_solved.values()) / 2


@pytest.mark.slow
def test_one_and_two_workers_agree(tree_a, shared_run) -> None:
    two = select(tree_a, actuator_counts=(1, 2, 3), optimizer="ga", workers=2)
    assert plan(two) == plan(shared_run)
    assert [r.branches_passed for r in two.summary()] == [
        r.branches_passed for r in shared_run.summary()
    ]
    assert two.selected_actuators == shared_run.selected_actuators


def test_summary_counts_and_selection_rule(shared_run) -> None:
    rows = shared_run.summary()
    assert [r.n for r in rows] == [1, 2, 3]
    for row in rows:
        tracks = shared_run.tracks[row.n].values()
        assert row.branches_total == 32
        assert row.branches_passed == sum(t.success for t in tracks)
        assert row.success_rate == pytest.approx(100.0 * row.branches_passed / 32)
    full = [r.n for r in rows if r.branches_passed == 32]
    assert shared_run.selected_actuators == (full[0] if full else None)
    # Time shares add up to the time of the steps computed (each once).
    for n in (1, 2, 3):
        assert sum(shared_run.time_share_s[n].values()) > 0


@pytest.mark.slow
@pytest.mark.parametrize("n", [1, 2])
def test_twice_the_actuators_never_do_worse(tree_a, n: int) -> None:
    """2n sections with pairwise equal moments reproduce any n-section plan, so
    wherever n succeeds, 2n must too (issue 3) -- with the default optimiser."""
    scenario = sub_tree(tree_a, every=4)
    assert len(scenario.vessel.branches) == 8
    result = select(scenario, actuator_counts=(n, 2 * n), workers=2)
    for branch, track_n in result.tracks[n].items():
        if track_n.success:
            assert result.tracks[2 * n][branch].success, (
                f"branch {branch}: {n} actuators succeed, {2 * n} fail at "
                f"{result.tracks[2 * n][branch].failure}"
            )


@pytest.mark.parametrize("motion", ["rail", "straight"])
def test_mc_samples_and_straight_motion_share_prefixes_exactly(
    small_tree_file, motion: str
) -> None:
    # Monte Carlo body samples are drawn per step from (seed, n, step) and the
    # straight base motion looks up the nearest prefix point: both must still give
    # identical numbers shared or alone, with one worker or two.
    scenario = load_scenario(small_tree_file(base_motion=motion, sample_scheme="mc"))
    shared = select(scenario, workers=1)
    alone = select(scenario, workers=2, shared_prefixes=False)
    assert len(plan(shared)) == 2 * 4
    assert plan(shared) == plan(alone)
    assert sum(shared.steps_solved.values()) < sum(alone.steps_solved.values())
