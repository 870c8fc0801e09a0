"""Built-in optimisers side by side on 8 branches of tree_a (issue 3).

Usage::

    python benchmarks/bench_optimizers.py [--optimizers ga,cmaes,cobyla] [--workers 2]

For every built-in optimiser and n = 1..4: success rate over the 8 branches
(every 4th branch of tree_a), evaluations per step and time per step (both
over the distinct steps solved with shared prefixes), and how often the
physical-consistency rule (n succeeds => 2n succeeds) is broken.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

from catsim.planning.selection import select
from catsim.scenario import load_scenario
from catsim.vessels.tree import Vessel


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("--optimizers", default="ga,cmaes,cobyla")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    tree = load_scenario("tree_a")
    branches = tree.vessel.branches[::4]
    scenario = dataclasses.replace(tree, vessel=Vessel("tree_a/8", branches, tree.vessel.segments))
    print(f"tree_a, {len(branches)} branches: {', '.join(b.id for b in branches)}")
    print(
        "| optimiser | n | success (%) | evals / step | time / step (ms) | wall (s) "
        "| consistency breaks |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name in args.optimizers.split(","):
        started = time.perf_counter()
        result = select(
            scenario, actuator_counts=(1, 2, 3, 4), optimizer=name, workers=args.workers
        )
        wall = time.perf_counter() - started
        for row in result.summary():
            tracks = result.tracks[row.n].values()
            steps = sum(len(t.steps) for t in tracks)
            evals = sum(t.evaluations for t in tracks)
            secs = sum(t.total_time_s for t in tracks)
            breaks = ""
            if 2 * row.n in result.tracks:
                doubled = result.tracks[2 * row.n]
                breaks = str(
                    sum(
                        t.success and not doubled[b].success
                        for b, t in result.tracks[row.n].items()
                    )
                )
            print(
                f"| {name} | {row.n} | {row.success_rate:.1f} | {evals / max(steps, 1):.0f} | "
                f"{1000 * secs / max(steps, 1):.1f} | {wall:.1f} | {breaks} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
