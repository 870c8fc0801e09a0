"""Monotone selection by construction (issue 14 item 5; catsim.planning.monotone)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from catsim.cli.render import monotone_lines
from catsim.io.results import RunResults
from catsim.optimizers import create_optimizer
from catsim.planning.designs import Design
from catsim.planning.monotone import (
    better,
    embeddings,
    embeds,
    map_action,
    mapped_plan,
    non_monotone,
    stages,
)
from catsim.planning.records import StepFailure, TrackResult
from catsim.planning.selection import select
from catsim.planning.tracking import Tracker
from catsim.scenario import load_scenario


@pytest.fixture(scope="module")
def tree_a():
    return load_scenario("tree_a")


def test_planar_embeds_twice_the_count_only(tree_a):
    spec = tree_a.catheter
    assert embeds(spec, Design(1), Design(2))
    assert embeds(spec, Design(2), Design(4))
    assert not embeds(spec, Design(2), Design(3))
    assert not embeds(spec, Design(1), Design(3))
    assert not embeds(spec, Design(2), Design(2))


def test_named_patterns_other_than_planar_do_not_embed(tree_a):
    spec = tree_a.catheter
    # alternating 4 = (0, 90, 0, 90), helical 4 = (0, 90, 180, 270): no pair repeats.
    for small in ("planar", "alternating", "helical"):
        for large in ("alternating", "helical"):
            assert not embeds(spec, Design(2, small), Design(4, large))
    assert not embeds(spec, Design(2, "alternating"), Design(4, "planar"))


def test_custom_directions_repeated_pairwise_embed():
    import dataclasses

    spec = load_scenario("tree_a").catheter
    given = {2: (0.0, 90.0), 4: (0.0, 360.0, 90.0, 90.0), 3: (0.0, 0.0, 0.0)}
    custom = dataclasses.replace(spec, bending_directions_deg=given)
    assert embeds(custom, Design(2, "custom"), Design(4, "custom"))
    other = dataclasses.replace(
        spec, bending_directions_deg={2: (0.0, 90.0), 4: (0.0, 90.0, 0.0, 90.0)}
    )
    assert not embeds(other, Design(2, "custom"), Design(4, "custom"))


def test_sections_must_halve():
    import dataclasses

    spec = load_scenario("tree_a").catheter
    length = spec.length_cm
    # 2 sections of 0.6 l and 0.4 l do not halve the single section l; 4 equal
    # sections halve neither of them.
    uneven = dataclasses.replace(spec, section_lengths_cm={2: (0.6 * length, 0.4 * length)})
    assert not embeds(uneven, Design(1), Design(2))
    assert not embeds(uneven, Design(2), Design(4))


def test_stages_put_a_source_first():
    d = [Design(n) for n in (1, 2, 3, 4)]
    sources = {Design(2): Design(1), Design(4): Design(2)}
    assert stages(d, sources) == [[Design(1), Design(3)], [Design(2)], [Design(4)]]
    assert embeddings(load_scenario("tree_a").catheter, d) == sources


def test_map_action_repeats_moments_pairwise():
    np.testing.assert_array_equal(
        map_action([0.1, -0.2, 0.5], 2), np.array([0.1, 0.1, -0.2, -0.2, 0.5])
    )
    np.testing.assert_array_equal(map_action([0.1, 0.5, 0.01], 1), np.array([0.1, 0.1, 0.5, 0.01]))


def _track(success: bool, steps: int, disc: float, source: str = "search") -> TrackResult:
    class S:
        d_body_mean = disc

    t = TrackResult("b", 2, steps if success else steps + 1, plan_source=source)
    t.steps = [S()] * steps  # type: ignore[list-item]
    if not success:
        t.failure = StepFailure(steps + 1, 0.0, 1.0, 1.0, 1.0, ("d_tip",), (0.0,), 1, 0.0)
    return t


def test_better_is_success_then_steps_then_discrepancy():
    ok_bad = _track(True, 5, 0.3)
    ok_good = _track(True, 5, 0.1, "mapped from 1")
    fail_far = _track(False, 4, 0.01, "mapped from 1")
    fail_near = _track(False, 2, 0.0)
    assert better(ok_bad, ok_good) is ok_good
    assert better(ok_good, ok_bad) is ok_good
    assert better(fail_far, ok_bad) is ok_bad
    assert better(fail_near, fail_far) is fail_far
    same = _track(True, 5, 0.3, "mapped from 1")
    assert better(ok_bad, same) is ok_bad  # a tie keeps the search


def test_non_monotone_lists_lost_branches():
    d1, d2, d3 = Design(1), Design(2), Design(3)
    tracks = {
        d1: {"a": _track(True, 1, 0.1), "b": _track(False, 1, 0.1)},
        d2: {"a": _track(True, 1, 0.1), "b": _track(True, 1, 0.1)},
        d3: {"a": _track(False, 1, 0.1), "b": _track(True, 1, 0.1)},
    }
    assert non_monotone(tracks, [d1, d2, d3], ["a", "b"]) == [
        {"pattern": "planar", "fewer": "1", "more": "3", "branches": ["a"]},
        {"pattern": "planar", "fewer": "2", "more": "3", "branches": ["a"]},
    ]
    assert non_monotone({d1: tracks[d1], d2: tracks[d2]}, [d1, d2], ["a", "b"]) == []


def _arc_tip(base, heading, kappa_per_m, length_cm):
    """A planar arc of constant curvature kappa (1/m) and length L (cm) from base,
    heading: the closed form (a straight segment when kappa = 0)."""
    s = length_cm / 100.0
    if kappa_per_m == 0.0:
        return np.array(base) + length_cm * np.array([math.cos(heading), math.sin(heading)])
    end = heading + kappa_per_m * s
    dx = (math.sin(end) - math.sin(heading)) / kappa_per_m
    dy = (math.cos(heading) - math.cos(end)) / kappa_per_m
    return np.array(base) + 100.0 * np.array([dx, dy])


def test_mapped_plan_has_the_same_shapes_hand_check(tree_a):
    """One step of a 1-section plan, mapped to 2 sections: the tip is the closed-form
    arc of the 1-section moment (M / EI on the whole length), the same as the plan's."""
    branch = tree_a.vessel.branches[0]
    one = Tracker.from_scenario(tree_a, 1, branch, create_optimizer("cobyla"), seed=0)
    two = Tracker.from_scenario(tree_a, 2, branch, None, seed=0)
    plan = TrackResult(branch.id, 1, one.n_targets)
    state = one.initial_state()
    for _ in range(3):
        outcome, state = one.step(state)
        assert not isinstance(outcome, StepFailure)
        plan.add(outcome)
    mapped = mapped_plan(two, plan, "mapped from 1")
    assert mapped.plan_source == "mapped from 1"
    assert len(mapped.steps) == 3 and mapped.failure is None
    spec = tree_a.catheter
    ei = spec.bending_stiffness_nm2
    for a, b in zip(plan.steps, mapped.steps, strict=True):
        (m,) = a.moments
        assert b.moments == (m, m)
        assert b.moment_change == (a.moment_change[0],) * 2
        hand = _arc_tip(b.base, b.base_heading, m / ei, spec.length_cm)
        np.testing.assert_allclose(b.tip, hand, rtol=0, atol=1e-9)
        np.testing.assert_allclose(b.tip, a.tip, rtol=0, atol=1e-9)
        np.testing.assert_allclose(b.base, a.base, rtol=0, atol=1e-9)
        assert b.d_tip == pytest.approx(a.d_tip, abs=1e-9)
        assert b.d_body_mean == pytest.approx(a.d_body_mean, abs=1e-9)


def _plans(result):
    return {
        (str(d), b): (t.plan_source, t.success, [s.moment_change for s in t.steps])
        for d, by in result.tracks.items()
        for b, t in by.items()
    }


def test_selection_superset_and_independent_of_workers_and_resume(tree_a):
    """tree_a, ga on a small budget, counts 1, 2, 4: success(2n) contains success(n)
    on every branch; the plans are the same with 1 or 2 workers, and a run resumed
    from half of the stored units ends with the same plans."""
    units = []
    kw = {"optimizer": "ga", "max_evaluations": 300}
    serial = select(tree_a, [1, 2, 4], workers=1, on_unit=units.append, **kw)
    ok = {d: {b for b, t in serial.tracks[d].items() if t.success} for d in serial.designs}
    assert ok[Design(2)] >= ok[Design(1)]
    assert ok[Design(4)] >= ok[Design(2)]
    assert serial.embedded == {Design(2): Design(1), Design(4): Design(2)}
    for d, by in serial.tracks.items():
        for t in by.values():
            assert t.plan_source in ("search", f"mapped from {int(d) // 2}")
            if t.plan_source != "search":
                assert t.success
    assert any(t.plan_source != "search" for by in serial.tracks.values() for t in by.values())
    pooled = select(tree_a, [1, 2, 4], workers=2, **kw)
    assert _plans(pooled) == _plans(serial)
    half = {u.key: u for u in units[: len(units) // 2]}
    resumed = select(tree_a, [1, 2, 4], workers=1, finished=half, **kw)
    assert _plans(resumed) == _plans(serial)
    # results.json says which designs embed which, and where the count was not monotone.
    data = json.loads(json.dumps(RunResults.from_selection(serial).to_dict()))
    assert data["embedded_designs"] == {"2": "1", "4": "2"}
    assert data["non_monotone"] == []
    back = RunResults.from_dict(data)
    assert back.embedded == {Design(2): Design(1), Design(4): Design(2)}
    assert _plans(back.to_selection()) == _plans(serial)


def test_monotone_notes_are_literal():
    lines = monotone_lines(
        {Design(2): Design(1)},
        [{"pattern": "planar", "fewer": "2", "more": "3", "branches": ["00000"]}],
    )
    assert lines == [
        "note: monotone by construction: success(2) ⊇ success(1) (twice the sections, "
        "each tried with the smaller design's plan)",
        "note: non-monotone in the count: 3 actuators lose 1 branch that 2 track (00000); "
        "these counts do not embed each other",
    ]
