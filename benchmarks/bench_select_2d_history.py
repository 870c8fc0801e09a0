"""End-to-end time of ``catsim select`` on the 2D scenarios: this code against an older commit.

Issue 10 asks that the 2D scenarios be no slower end to end than before the 3D work.
This script runs ``catsim select`` on each scenario with the code of this checkout
and with the code of another checkout (a detached worktree of the old commit, built
in place, its ``_core`` copied into its ``python/catsim/``), alternating old and new
(old first in odd repetitions, new first in even ones, so drift in the machine's load
hits both), same optimiser, seed and number of workers. Reported per scenario: the
median wall time and the median CPU time (user + system of the run and its worker
processes) of each, their ratios new / old, the load average around the runs, and
whether both printed the same table of branches passed.

Usage::

    git worktree add --detach ../wt-old 173e42a   # and build it (see README)
    python benchmarks/bench_select_2d_history.py --old ../wt-old --reps 3
    python benchmarks/bench_select_2d_history.py --old ../wt-old --scenarios tree_a --reps 1
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent
SCENARIOS = ("tree_a", "tree_b", "scenario_1", "scenario_2")


def run_once(code: Path, scenario: str, optimizer: str, workers: int, seed: int) -> dict:
    """One ``catsim select`` run with the package of ``code``: wall, CPU, table."""
    env = dict(os.environ, PYTHONPATH=str(code / "python"))
    with tempfile.TemporaryDirectory(prefix="bench-history-") as tmp:
        cmd = [sys.executable, "-m", "catsim", "select", "--tree", scenario, "--quiet"]
        cmd += ["--optimizer", optimizer, "--seed", str(seed), "--workers", str(workers)]
        cmd += ["--out", str(Path(tmp) / "out")]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        load = os.getloadavg()[0]
        t = time.perf_counter()
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
        wall = time.perf_counter() - t
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode not in (0, 3):
        sys.exit(f"{code}: select --tree {scenario} failed ({proc.returncode}):\n{proc.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    rows = [line for line in proc.stdout.splitlines() if line.count("|") >= 3]
    passed = [(r.split("|")[0].strip(), r.split("|")[-1].strip()) for r in rows[1:]]
    return {"wall": wall, "cpu": cpu, "load": (load + os.getloadavg()[0]) / 2, "passed": passed}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", type=Path, required=True, help="checkout of the old commit, built")
    ap.add_argument("--new", type=Path, default=HERE, help="checkout of the new code (this one)")
    ap.add_argument("--scenarios", default=",".join(SCENARIOS))
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--optimizer", default="ga")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    codes = {"old": args.old.resolve(), "new": args.new.resolve()}
    for name, code in codes.items():
        if not any((code / "python" / "catsim").glob("_core*.so")):
            sys.exit(f"{name} checkout {code} has no built _core in python/catsim/")
    print(f"old: {codes['old']}\nnew: {codes['new']}")
    print(f"cores: {os.cpu_count()}; optimizer {args.optimizer}, seed {args.seed}, ", end="")
    print(f"{args.workers} workers, {args.reps} repetition(s), alternating")
    results: dict[tuple[str, str], list[dict]] = {}
    for rep in range(args.reps):
        order = ("old", "new") if rep % 2 == 0 else ("new", "old")
        for scenario in args.scenarios.split(","):
            for name in order:
                r = run_once(codes[name], scenario, args.optimizer, args.workers, args.seed)
                results.setdefault((scenario, name), []).append(r)
                print(
                    f"  rep {rep + 1} {scenario:<10} {name}: wall {r['wall']:7.1f} s, "
                    f"cpu {r['cpu']:7.1f} s, load {r['load']:.1f}",
                    flush=True,
                )
    print()
    print(
        "| scenario | old wall (s) | new wall (s) | new / old wall | old CPU (s) | new CPU (s) "
        "| new / old CPU | load | same table |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---|")
    for scenario in args.scenarios.split(","):
        old, new = results[(scenario, "old")], results[(scenario, "new")]
        med = {
            k: {n: statistics.median(r[k] for r in rs) for n, rs in (("old", old), ("new", new))}
            for k in ("wall", "cpu")
        }
        load = statistics.mean(r["load"] for r in old + new)
        same = all(r["passed"] == old[0]["passed"] for r in old + new)
        print(
            f"| {scenario} | {med['wall']['old']:.1f} | {med['wall']['new']:.1f} "
            f"| {med['wall']['new'] / med['wall']['old']:.2f}x | {med['cpu']['old']:.1f} "
            f"| {med['cpu']['new']:.1f} | {med['cpu']['new'] / med['cpu']['old']:.2f}x "
            f"| {load:.1f} | {'yes' if same else 'no'} |"
        )
    for scenario in args.scenarios.split(","):
        old, new = results[(scenario, "old")][0], results[(scenario, "new")][0]
        if old["passed"] != new["passed"]:
            print(f"{scenario}: branches passed, old {old['passed']} / new {new['passed']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
