"""SLSQP runs in the core against runs through NLopt's Python wrapper (issue 14).

Tracks every branch of a tree with the default optimiser (slsqp) twice per round,
once with the runs inside the core (``catsim._core.NloptLibrary``, the default when
the nlopt wheel exports NLopt's C API) and once through NLopt's Python wrapper,
alternating, one tracker per branch and count, and reports the CPU seconds of each
and their ratio; the plans must be identical (exit status 1 otherwise).

    PYTHONPATH=python python benchmarks/bench_slsqp_loop.py --tree tree_a --counts 1 2 3 --rounds 3
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from catsim.optimizers import slsqp_runs
from catsim.optimizers.slsqp import Slsqp
from catsim.planning.tracking import Tracker
from catsim.scenario import load_scenario


def track_all(scenario: object, counts: list[int], compiled: bool) -> tuple[float, list[bytes]]:
    """CPU seconds to track every branch at every count, and each plan's bytes."""
    library = slsqp_runs.compiled_nlopt()
    if not compiled:
        slsqp_runs.compiled_nlopt = lambda: None  # type: ignore[assignment]
    try:
        plans = []
        t0 = time.process_time()
        for n in counts:
            for branch in scenario.vessel.branch_ids:  # type: ignore[attr-defined]
                result = Tracker.from_scenario(scenario, n, branch, Slsqp()).track()  # type: ignore[arg-type]
                actions = [(*s.moment_change, s.insertion_step) for s in result.steps]
                plans.append(np.asarray(actions).tobytes() + bytes(result.failure is None))
        return time.process_time() - t0, plans
    finally:
        slsqp_runs.compiled_nlopt = _original  # type: ignore[assignment]
        assert slsqp_runs.compiled_nlopt() is library


_original = slsqp_runs.compiled_nlopt


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tree", default="tree_a")
    parser.add_argument("--counts", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    if slsqp_runs.compiled_nlopt() is None:
        print("NLopt's C API could not be loaded: nothing to compare", file=sys.stderr)
        return 1
    scenario = load_scenario(args.tree)
    print(f"{args.tree}, counts {args.counts}, NLopt {slsqp_runs.compiled_nlopt().version}")
    print("| round | in the core (CPU s) | Python wrapper (CPU s) | ratio |")
    print("|---|---|---|---|")
    same = True
    for r in range(args.rounds):
        t_core, p_core = track_all(scenario, args.counts, compiled=True)
        t_wrap, p_wrap = track_all(scenario, args.counts, compiled=False)
        same &= p_core == p_wrap
        print(f"| {r + 1} | {t_core:.2f} | {t_wrap:.2f} | {t_wrap / t_core:.2f} |")
    print("plans identical" if same else "PLANS DIFFER")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
