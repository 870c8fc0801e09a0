"""Is a ga re-track of a branch inside select the same as ga's select? (issue 14, "parity2")

For each branch: a ga tracker of n = 2 with, as hint, ga's own n = 1 plan, slsqp's n = 1
plan, or none; does it track the branch, and is its plan identical (every action) to
the n = 2 plan of ga's ``select``? Reads two results folders of ``catsim select --tree
T --actuators 1-4`` (``--optimizer ga`` and the default).

    PYTHONPATH=python python benchmarks/diag_ga_retrack.py tree_b GA_DIR SLSQP_DIR 11011000
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from catsim.io.results import RunResults
from catsim.optimizers import create_optimizer
from catsim.planning.designs import Design
from catsim.planning.monotone import mapped_hints, plan_actions
from catsim.planning.tracking import Tracker
from catsim.scenario import load_scenario


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("tree")
    parser.add_argument("ga", type=Path)
    parser.add_argument("slsqp", type=Path)
    parser.add_argument("branches", nargs="+")
    args = parser.parse_args()
    scenario = load_scenario(args.tree)
    ga = RunResults.from_dict(json.loads((args.ga / "results.json").read_text()))
    sl = RunResults.from_dict(json.loads((args.slsqp / "results.json").read_text()))
    for branch in args.branches:
        want = plan_actions(ga.tracks[Design(2)][branch])
        for name, hint in (
            ("ga's n = 1 plan", ga.tracks[Design(1)][branch]),
            ("slsqp's n = 1 plan", sl.tracks[Design(1)][branch]),
            ("no hint", None),
        ):
            tracker = Tracker.from_scenario(scenario, 2, branch, create_optimizer("ga"))
            if hint is not None:
                tracker.hint_actions = mapped_hints(hint, tracker)
            got = tracker.track()
            a = plan_actions(got)
            same = a.shape == want.shape and bool((a == want).all())
            print(
                f"{branch}, hint {name}: success {got.success} "
                f"({got.steps_completed} / {got.n_targets}), identical to ga's select: {same}"
            )


if __name__ == "__main__":
    main()
