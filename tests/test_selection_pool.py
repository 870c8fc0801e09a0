"""The selection's orchestration work, made cheaper or moved off the critical path
(issue 14 speed): the same numbers as before, however the work is ordered.

- mapped plans replayed as one group walk (shared prefixes once) equal the replay
  of each branch alone, record for record;
- the mapped hints of all rows at once equal :func:`map_action` row by row;
- on a pool, with the replay done beside the search, the plans are those of a run
  in one process, and each source's plans are replayed once.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import catsim.planning.selection as selection
from catsim.planning.designs import Design
from catsim.planning.monotone import (
    map_action,
    mapped_hints,
    mapped_plan,
    mapped_plans,
    plan_actions,
)
from catsim.planning.runners import run_serial
from catsim.planning.selection import SelectionRun, select
from catsim.scenario import load_scenario
from catsim.sweep.summary import plan_digest
from test_selection import sub_tree

COUNTS = (1, 2, 3)


@pytest.fixture(scope="module")
def small_tree():
    # Every 4th branch of tree_a: 8 branches, the chain 1 -> 2 and 3 alone.
    return sub_tree(load_scenario("tree_a"), 4)


@pytest.fixture(scope="module")
def serial_digest(small_tree) -> str:
    return plan_digest(select(small_tree, actuator_counts=COUNTS, workers=1))


@pytest.fixture(scope="module")
def two_four(small_tree) -> SelectionRun:
    """A finished one-process run of designs 2 and 4 (4 embeds 2): its context holds
    the mapped hints of 4."""
    run = SelectionRun(small_tree, actuator_counts=(2, 4), workers=1)
    run.run(lambda ctx, roots, small, assembler: run_serial(ctx, roots, assembler), chained=True)
    return run


def _numbers(outcome) -> dict:
    """Every field of a step record or failure except its time."""
    return {k: v for k, v in dataclasses.asdict(outcome).items() if k != "time_s"}


def test_group_replay_equals_each_branch_alone(two_four) -> None:
    run = two_four
    ids = run.result.branch_ids
    source = run.result.tracks[Design(2)]
    # The final plans of 2 that succeed are the ones replayed on 4.
    replayed = [b for b, branch in enumerate(ids) if source[branch].success]
    assert len(replayed) >= 2  # else nothing is shared
    plans, shares = mapped_plans(run.ctx, Design(4), replayed, "mapped from 2")
    assert sorted(plans) == replayed
    distinct = {}
    for b in replayed:
        alone = mapped_plan(run.ctx.tracker(Design(4), b), source[ids[b]], "mapped from 2")
        got = plans[b]
        assert got.branch == ids[b] and got.plan_source == "mapped from 2"
        assert [_numbers(s) for s in got.steps] == [_numbers(s) for s in alone.steps]
        assert (got.failure is None) == (alone.failure is None)
        if got.failure is not None:
            assert _numbers(got.failure) == _numbers(alone.failure)
        assert got.success == alone.success
        for o in [*got.steps, *([got.failure] if got.failure else [])]:
            distinct[id(o)] = o
    # The shared prefix was replayed once: fewer distinct steps than steps, and the
    # time shares add up to the time of the distinct steps (each split, not copied).
    total = sum(len(plans[b].steps) + (plans[b].failure is not None) for b in replayed)
    assert len(distinct) < total
    assert math.isclose(
        sum(shares.values()), sum(o.time_s for o in distinct.values()), rel_tol=1e-9
    )


def test_mapped_hints_of_all_rows_equal_map_action_row_by_row(two_four) -> None:
    source = two_four.result.tracks[Design(2)]
    for track in source.values():
        rows = plan_actions(track)
        want = np.vstack([map_action(a, 2) for a in rows])  # (dM1, dM1, dM2, dM2, dd, droll)
        assert want.shape == (len(track.steps), 6)
        for width in (5, 6, 7):  # trimmed (no roll), as is, padded with zeros
            got = mapped_hints(track, width=width)
            ref = want[:, :width] if width <= 6 else np.hstack([want, np.zeros((len(want), 1))])
            assert got.shape == ref.shape and got.tobytes() == ref.tobytes()
        assert mapped_hints(track, two_four.ctx.tracker(Design(4), 0)).shape[1] == 5


def test_pool_run_replays_once_and_equals_one_process(
    small_tree, serial_digest, monkeypatch
) -> None:
    replays: list[Design] = []
    replay_source = selection._replay_source

    def counted(ctx, result, d, sources):
        replays.append(d)
        return replay_source(ctx, result, d, sources)

    monkeypatch.setattr(selection, "_replay_source", counted)
    got = select(small_tree, actuator_counts=COUNTS, workers=2)
    assert got.complete
    # 1's plans were replayed on 2 once (beside 2's search, or when 2 was final).
    assert replays == [Design(2)]
    assert plan_digest(got) == serial_digest
