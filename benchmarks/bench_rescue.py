"""The near-miss rescue's cost and gains, side by side in one run (issue 14, "parity2").

For each tree, ``select`` with the rescue off and on, alternating, ``--reps`` times:
wall and CPU seconds (this process and its pool workers, ``getrusage``), then per
design the branches tracked off and on, the rescued ones, and, with ``--ga DIR``
(a ``catsim select --optimizer ga`` results folder per tree, ``DIR/<tree>``), the
branches ga tracks that each run loses.

    PYTHONPATH=python python benchmarks/bench_rescue.py tree_b tree_a --workers 2 --reps 3
    PYTHONPATH=python python benchmarks/bench_rescue.py tree_b --ga /tmp/ga
"""

from __future__ import annotations

import argparse
import csv
import resource
import statistics
import time
from pathlib import Path

from catsim.planning.records import SelectionResult
from catsim.planning.selection import select
from catsim.scenario import load_scenario


def cpu_seconds() -> float:
    """User + system CPU of this process and of its finished children (pool workers)."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def ga_successes(folder: Path) -> set[tuple[str, str]]:
    """(design label as in branches.csv: n or n/pattern, branch) that ga tracks."""
    out = set()
    with (folder / "branches.csv").open() as fh:
        for row in csv.DictReader(fh):
            if row["success"] == "1":
                pattern = row.get("pattern", "planar")
                label = row["n"] if pattern == "planar" else f"{row['n']}/{pattern}"
                out.add((label, row["branch"]))
    return out


def compare(off: SelectionResult, on: SelectionResult, ga: set[tuple[str, str]] | None) -> None:
    for d in on.designs:
        a = {b for b, t in off.tracks[d].items() if t.success}
        b = {b for b, t in on.tracks[d].items() if t.success}
        rescued = sorted(k for k, t in on.tracks[d].items() if t.plan_source.startswith("rescue"))
        line = f"  {d}: off {len(a)}, on {len(b)} / {len(on.tracks[d])}; rescued {rescued}"
        if a - b:
            line += f"; LOST {sorted(a - b)}"
        if ga is not None:
            g = {br for (label, br) in ga if label == str(d)}
            line += f"; ga {len(g)}, ga-only off {sorted(g - a)}, on {sorted(g - b)}"
        print(line)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("trees", nargs="+")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--reps", type=int, default=1)
    parser.add_argument("--ga", type=Path, help="folder of ga results folders, one per tree")
    args = parser.parse_args()
    for tree in args.trees:
        scenario = load_scenario(tree)
        times: dict[bool, list[tuple[float, float]]] = {False: [], True: []}
        last: dict[bool, SelectionResult] = {}
        for _ in range(args.reps):
            for on in (False, True):
                c0, w0 = cpu_seconds(), time.perf_counter()
                last[on] = select(scenario, workers=args.workers, rescue=on)
                times[on].append((time.perf_counter() - w0, cpu_seconds() - c0))
        for on in (False, True):
            walls = [w for w, _ in times[on]]
            cpus = [c for _, c in times[on]]
            print(
                f"{tree} rescue {'on ' if on else 'off'}: wall {min(walls):.2f}-{max(walls):.2f} s "
                f"(median {statistics.median(walls):.2f}), CPU {min(cpus):.2f}-{max(cpus):.2f} s "
                f"(median {statistics.median(cpus):.2f})"
            )
        extra = [c1 - c0 for (_, c0), (_, c1) in zip(times[False], times[True], strict=True)]
        base = statistics.median(c for _, c in times[False])
        print(
            f"{tree}: CPU added by the rescue, per pair: "
            + ", ".join(f"{x:+.2f} s" for x in extra)
            + f" (median {100 * statistics.median(extra) / base:+.1f} % of the select)"
        )
        ga = ga_successes(args.ga / tree) if args.ga is not None else None
        compare(last[False], last[True], ga)


if __name__ == "__main__":
    main()
