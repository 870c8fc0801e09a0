"""A selection without stage barriers: each design starts as soon as its source is final.

The numbers must be those of the stage-by-stage run (the sweep still drives runs that
way), whatever the number of workers; only the order of the work changes.
"""

from __future__ import annotations

import pytest

from catsim.planning.designs import Design
from catsim.planning.runners import run_serial
from catsim.planning.selection import SelectionRun, _chain_heights, select
from catsim.scenario import load_scenario
from catsim.sweep.summary import plan_digest
from test_selection import sub_tree


@pytest.fixture(scope="module")
def small_tree():
    # Every 4th branch of tree_a, counts 1-4: the chain 1 -> 2 -> 4 and 3 alone.
    return sub_tree(load_scenario("tree_a"), 4)


def _staged(scenario) -> SelectionRun:
    """The stage-by-stage run, driven exactly as the sweep drives it."""
    run = SelectionRun(scenario, actuator_counts=(1, 2, 3, 4), workers=1)
    for k in range(len(run.stages)):
        run_serial(run.ctx, run.roots(k), run.assembler)
        run.finish_stage(k)
    run.finish()
    return run


def test_chain_heights_by_hand() -> None:
    d1, d2, d3, d4 = (Design(n) for n in (1, 2, 3, 4))
    # 4 embeds 2 embeds 1; 3 embeds nothing: two designs wait on 1, one on 2.
    heights = _chain_heights([d1, d2, d3, d4], {d2: d1, d4: d2})
    assert heights == {d1: 2, d2: 1, d3: 0, d4: 0}


def test_serial_order_follows_sources_not_stages(small_tree) -> None:
    designs: list[int] = []
    select(
        small_tree,
        actuator_counts=(1, 2, 3, 4),
        workers=1,
        on_unit=lambda out: designs.append(int(out.n)),
    )
    order = [n for i, n in enumerate(designs) if i == 0 or designs[i - 1] != n]
    # Depth-first: 1, then what 1 opens (2), then what 2 opens (4), then 3. The
    # stages {1, 3}, {2}, {4} would give 1, 3, 2, 4.
    assert order == [1, 2, 4, 3]


@pytest.mark.slow
def test_chained_equals_staged_for_one_two_three_workers(small_tree) -> None:
    staged = _staged(small_tree)
    want = plan_digest(staged.result)
    for workers in (1, 2, 3):
        got = select(small_tree, actuator_counts=(1, 2, 3, 4), workers=workers)
        assert got.complete
        assert plan_digest(got) == want, workers
        # The saved plan's source too (search or mapped from the smaller design).
        assert {
            (int(n), b): t.plan_source for n, tr in got.tracks.items() for b, t in tr.items()
        } == {
            (int(n), b): t.plan_source
            for n, tr in staged.result.tracks.items()
            for b, t in tr.items()
        }
