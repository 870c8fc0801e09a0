"""Wall time of `catsim select` (issue 5): shared vs independent, 1 vs 2 workers.

Usage::

    python benchmarks/bench_select.py                 # tree_a all modes, tree_b shared
    python benchmarks/bench_select.py --tree-b-independent   # also tree_b alone-mode (long)
    python benchmarks/bench_select.py --old ../old-checkout --reps 3   # CLI, old vs this tree

With ``--old DIR`` it runs ``catsim select --tree T --quiet`` (2 workers, the default)
from DIR's sources and from this tree's, alternating, ``--reps`` times per tree: wall
time, CPU seconds of the command and its workers, and the load average at its start.

Prints one row per run: wall time, distinct steps solved, selected design. The
steps an independent run would solve are also derived exactly from a shared run
(each branch needs its completed steps plus a failing one), since both modes give
identical per-branch results (tests/test_selection.py checks that).
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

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


def cli_run(source: Path, tree: str) -> tuple[float, float, float]:
    """Wall s, CPU s (the command and its workers) and load of ``catsim select`` from
    ``source`` (a checkout; its ``python/`` on PYTHONPATH), in a fresh folder."""
    env = {**os.environ, "PYTHONPATH": str(source / "python")}
    with tempfile.TemporaryDirectory(prefix="bench-select-") as tmp:
        load = os.getloadavg()[0]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        started = time.perf_counter()
        cmd = [sys.executable, "-m", "catsim", "select", "--tree", tree, "--quiet"]
        subprocess.run([*cmd, "--out", str(Path(tmp) / "out")], env=env, cwd=source, check=True)
        wall = time.perf_counter() - started
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    return wall, cpu, load


def compare(old: Path, trees: list[str], reps: int) -> None:
    """Old against this tree, alternating, on the same machine (module docstring)."""
    new = Path(__file__).resolve().parent.parent
    print("| tree | code | rep | wall (s) | CPU (s) | load |")
    print("|---|---|---:|---:|---:|---:|")
    for tree in trees:
        for rep in range(1, reps + 1):
            for label, source in (("old", old.resolve()), ("new", new)):
                wall, cpu, load = cli_run(source, tree)
                print(f"| {tree} | {label} | {rep} | {wall:.2f} | {cpu:.2f} | {load:.1f} |")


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
    parser.add_argument("--old", type=Path, help="a checkout to compare with (CLI runs)")
    parser.add_argument("--reps", type=int, default=3, help="with --old: runs per tree")
    args = parser.parse_args()
    if args.old is not None:
        compare(args.old, ["tree_a"] if args.skip_tree_b else ["tree_a", "tree_b"], args.reps)
        return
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
