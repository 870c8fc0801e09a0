"""Wall time of `catsim select` (issue 5): shared vs independent, 1 vs 2 workers.

Usage::

    python benchmarks/bench_select.py                 # tree_a all modes, tree_b shared
    python benchmarks/bench_select.py --tree-b-independent   # also tree_b alone-mode (long)

Prints one row per run: wall time, distinct steps solved, selected design. The
steps an independent run would solve are also derived exactly from a shared run
(each branch needs its completed steps plus a failing one), since both modes give
identical per-branch results (tests/test_selection.py checks that).
"""

from __future__ import annotations

import argparse
import os
import resource
import time

from catsim.planning.selection import SelectionResult, select
from catsim.scenario import load_scenario


def independent_steps(result: SelectionResult) -> int:
    return sum(
        t.steps_completed + (t.failure is not None)
        for tracks in result.tracks.values()
        for t in tracks.values()
    )


def cpu_seconds() -> float:
    """CPU seconds of this process and its finished worker processes."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    workers = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + workers.ru_utime + workers.ru_stime


def run(tree: str, shared: bool, workers: int, counts: tuple[int, ...]) -> SelectionResult:
    scenario = load_scenario(tree)
    load = os.getloadavg()[0]
    started, cpu = time.perf_counter(), cpu_seconds()
    result = select(scenario, actuator_counts=counts, workers=workers, shared_prefixes=shared)
    wall = time.perf_counter() - started
    cpu = cpu_seconds() - cpu
    rates = " ".join(f"{r.success_rate:5.1f}" for r in result.summary())
    print(
        f"| {tree} | {'shared' if shared else 'independent'} | {workers} | {wall:8.2f} | "
        f"{cpu:6.2f} | {load:4.1f} | "
        f"{sum(result.steps_solved.values()):6d} | {independent_steps(result):6d} | {rates} | "
        f"{result.selected_actuators} |",
        flush=True,
    )
    return result


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("--actuators", default="1-4", help="range, e.g. 1-4")
    parser.add_argument(
        "--tree-b-independent", action="store_true", help="also run tree_b alone-mode"
    )
    parser.add_argument("--skip-tree-b", action="store_true")
    parser.add_argument("--skip-independent", action="store_true", help="no tree_a alone-mode")
    args = parser.parse_args()
    lo, _, hi = args.actuators.partition("-")
    counts = tuple(range(int(lo), int(hi or lo) + 1))
    print(f"cores: {os.cpu_count()}, actuators {counts}, default optimiser of each scenario")
    print(
        "| tree | mode | workers | wall (s) | CPU (s) | load | steps solved "
        "| steps if independent | success % by n | selected |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---|---|")
    run("tree_a", True, 1, counts)
    run("tree_a", True, 2, counts)
    if not args.skip_independent:
        run("tree_a", False, 2, counts)
    if not args.skip_tree_b:
        run("tree_b", True, 2, counts)
        run("tree_b", True, 1, counts)
        if args.tree_b_independent:
            run("tree_b", False, 2, counts)


if __name__ == "__main__":
    main()
