"""success(2n) contains success(n) on every branch, by construction (issue 14 item 5
acceptance): tree_a and tree_b, n = 1 and 2 (counts 1, 2, 4), every built-in optimiser."""

from __future__ import annotations

import pytest

from catsim.planning.designs import Design
from catsim.planning.selection import select
from catsim.scenario import load_scenario

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("optimizer", ["ga", "cmaes", "cobyla", "slsqp"])
@pytest.mark.parametrize("tree", ["tree_a", "tree_b"])
def test_success_of_twice_the_sections_contains_success(tree, optimizer):
    result = select(load_scenario(tree), [1, 2, 4], optimizer=optimizer, workers=2)
    assert result.complete
    ok = {d: {b for b, t in result.tracks[d].items() if t.success} for d in result.designs}
    for n in (1, 2):
        small, large = Design(n), Design(2 * n)
        lost = ok[small] - ok[large]
        assert not lost, f"{tree} {optimizer}: {large} loses {sorted(lost)} that {small} tracks"
    assert result.non_monotone() == []
