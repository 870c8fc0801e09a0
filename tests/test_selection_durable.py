"""Selection units of work: replay of finished units, durable-before-reported,
workers lost and retried (issue 12). Expectations are uninterrupted runs."""

from __future__ import annotations

import dataclasses
import os
import signal
from pathlib import Path

import pytest

import catsim.planning.runners as runners
from catsim.planning.selection import GroupOutcome, select, unit_key
from catsim.scenario import load_scenario
from plan_numbers import plan


@pytest.fixture(scope="module")
def scenario():
    # tree_a restricted to 8 branches and 1-2 actuators: a tree walk with forks, quick.
    full = load_scenario("tree_a")
    vessel = dataclasses.replace(full.vessel, branches=full.vessel.branches[::4])
    return dataclasses.replace(full, vessel=vessel)


@pytest.fixture(scope="module")
def uninterrupted(scenario):
    units: list[GroupOutcome] = []
    result = select(scenario, actuator_counts=(1, 2), workers=1, on_unit=units.append)
    return result, units


def test_unit_key_names_count_and_branches() -> None:
    assert unit_key(3, (0, 1, 2)) == "3:0-1-2"
    assert unit_key(1, (7,)) == "1:7"


def test_every_unit_is_handed_over_before_its_branches_are_reported(scenario) -> None:
    seen: list[str] = []
    reported: list[tuple[int, int]] = []

    def on_unit(out: GroupOutcome) -> None:
        seen.append(out.key)

    def on_progress(n: int, k: int) -> None:
        # Each report follows the unit that finished those branches.
        reported.append((n, len(seen)))

    result = select(
        scenario, actuator_counts=(1, 2), workers=1, on_unit=on_unit, on_progress=on_progress
    )
    assert result.complete
    assert len(seen) == len(set(seen)) > 2  # the walk forks: several units, none twice
    assert reported and all(count >= 1 for _, count in reported)


def test_replaying_every_unit_computes_nothing_and_gives_the_same_plan(
    scenario, uninterrupted
) -> None:
    result, units = uninterrupted
    computed: list[GroupOutcome] = []
    again = select(
        scenario,
        actuator_counts=(1, 2),
        workers=1,
        on_unit=computed.append,
        finished={u.key: u for u in units},
    )
    assert computed == []
    assert again.complete
    assert plan(again) == plan(result)
    assert again.steps_solved == result.steps_solved


@pytest.mark.parametrize("kept", [1, 3, 5])
@pytest.mark.parametrize("workers", [1, 2])
def test_a_run_resumed_from_some_units_equals_the_uninterrupted_run(
    scenario, uninterrupted, kept, workers
) -> None:
    result, units = uninterrupted
    assert len(units) > 5
    finished = {u.key: u for u in units[:kept]}
    computed: list[GroupOutcome] = []
    resumed = select(
        scenario,
        actuator_counts=(1, 2),
        workers=workers,
        on_unit=computed.append,
        finished=finished,
    )
    assert resumed.complete
    assert plan(resumed) == plan(result)
    assert not ({u.key for u in computed} & set(finished))  # nothing computed twice


def _killing_run_group(marker: Path, always: bool):
    real = runners.run_group

    def run_group(ctx, n, group, state, depth_first):
        # In a worker (forked: it inherits this patch), die as the OOM killer would.
        if os.getpid() != PARENT and n == 2 and len(group) > 1:
            if always or not marker.exists():
                marker.touch()
                os.kill(os.getpid(), signal.SIGKILL)
        return real(ctx, n, group, state, depth_first)

    return run_group


PARENT = os.getpid()


def test_a_worker_killed_once_is_retried_and_the_results_are_the_same(
    scenario, uninterrupted, tmp_path, monkeypatch
) -> None:
    result, _ = uninterrupted
    marker = tmp_path / "killed"
    monkeypatch.setattr(runners, "run_group", _killing_run_group(marker, always=False))
    again = select(scenario, actuator_counts=(1, 2), workers=2)
    assert marker.exists()  # a worker really died
    assert again.complete and again.stopped_by is None
    assert plan(again) == plan(result)


def test_a_task_that_kills_its_worker_twice_ends_the_run_keeping_finished_work(
    scenario, uninterrupted, tmp_path, monkeypatch
) -> None:
    result, _ = uninterrupted
    monkeypatch.setattr(runners, "run_group", _killing_run_group(tmp_path / "k", always=True))
    stored: list[GroupOutcome] = []
    again = select(scenario, actuator_counts=(1, 2), workers=2, on_unit=stored.append)
    assert not again.complete
    assert again.stopped_by is not None and "died twice" in again.stopped_by
    assert "(2 actuator(s), branches" in again.stopped_by
    # n = 1 is unaffected and complete; its plans equal the uninterrupted run's.
    ones = {k: v for k, v in plan(again).items() if k[0] == 1}
    assert ones == {k: v for k, v in plan(result).items() if k[0] == 1}
    assert len(ones) == len(scenario.vessel.branches)
    assert all(u.n == 1 for u in stored)
    assert again.selected_actuators is None
