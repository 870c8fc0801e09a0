"""Why slsqp fails a branch that ga tracks (issue 14; benchmarks/README.md, "parity").

For each branch: slsqp's failing step; whether full-budget searches (ga, cmaes,
slsqp with ``fallback_share`` = 1) find a feasible action at slsqp's failing state;
whether re-solving the last 1-8 steps with ga rescues it; and from which step of
ga's plan slsqp, going on alone, tracks the branch.

    PYTHONPATH=python python benchmarks/diag_slsqp_vs_ga.py tree_b 2 00010110 11100011
    PYTHONPATH=python python benchmarks/diag_slsqp_vs_ga.py tree_b 2 --rescue-all

``--rescue-all``: for every branch slsqp fails, whether ga re-solving the failing
step and the 1, 2, 4 or 8 steps before it (then slsqp) tracks it, and the CPU cost.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from catsim.optimizers import create_optimizer
from catsim.optimizers.slsqp import Slsqp
from catsim.planning.records import StepFailure, TrackState
from catsim.planning.tracking import Tracker
from catsim.scenario import load_scenario


def walk(tracker: Tracker) -> tuple[list[TrackState], StepFailure | None]:
    """The states before every step (the initial one first) and the failure, if any."""
    states = [tracker.initial_state()]
    for outcome, state in tracker.iter_steps():
        if isinstance(outcome, StepFailure):
            return states, outcome
        states.append(state)
    return states, None


def feasible(tracker: Tracker, state: TrackState, optimizer: object) -> bool:
    """Does ``optimizer`` find a feasible action for the step after ``state``?"""
    problem, measure = tracker.problem(state)
    result = optimizer.minimize(problem)  # type: ignore[attr-defined]
    m = measure(np.clip(result.x, problem.lower, problem.upper)[None, :])
    s = tracker.settings
    return bool(m["d_tip"][0] <= s.tip_threshold_cm and m["d_body_max"][0] <= s.body_threshold_cm)


def finishes(tracker: Tracker, state: TrackState) -> bool:
    """Does ``tracker`` go from ``state`` to the end without a failing step?"""
    result = tracker.track(state)
    return result.failure is None and not result.interrupted


def rescue_all(scenario: object, n: int, backs: tuple[int, ...]) -> None:
    """Every branch slsqp fails: does re-solving the failing step and b steps before
    it with ga, then slsqp, track it (first b that does), and at what CPU cost?"""
    rescued, failing, cpu_walk, cpu_rescue = [], 0, 0.0, 0.0
    for branch in scenario.vessel.branch_ids:  # type: ignore[attr-defined]
        t0 = time.process_time()
        slsqp = Tracker.from_scenario(scenario, n, branch, Slsqp())  # type: ignore[arg-type]
        states, failure = walk(slsqp)
        cpu_walk += time.process_time() - t0
        if failure is None:
            continue
        failing += 1
        t0 = time.process_time()
        for back in backs:
            if back >= len(states):
                break
            ga = Tracker.from_scenario(scenario, n, branch, create_optimizer("ga"))  # type: ignore[arg-type]
            state, ok = states[-1 - back], True
            for _ in range(back + 1):
                outcome, state = ga.step(state)
                if isinstance(outcome, StepFailure):
                    ok = False
                    break
            if ok and finishes(slsqp, state):
                rescued.append((branch, back))
                break
        cpu_rescue += time.process_time() - t0
    print(f"slsqp fails {failing} branches; ga re-solves of b in {backs} steps rescue")
    print(f"{len(rescued)}: {rescued}")
    print(f"CPU: slsqp walks {cpu_walk:.1f} s (one tracker per branch), rescues {cpu_rescue:.1f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("tree")
    parser.add_argument("n", type=int)
    parser.add_argument("branches", nargs="*", help="default: --rescue-all")
    parser.add_argument("--rescue-all", action="store_true", help="every branch, rescues only")
    args = parser.parse_args()
    scenario = load_scenario(args.tree)
    if args.rescue_all or not args.branches:
        rescue_all(scenario, args.n, (1, 2, 4, 8))
        return
    for branch in args.branches:
        slsqp = Tracker.from_scenario(scenario, args.n, branch, Slsqp())
        states, failure = walk(slsqp)
        if failure is None:
            print(f"{branch}: slsqp tracks it")
            continue
        print(f"{branch}: slsqp fails step {failure.step} (d_tip {failure.d_tip:.4f} cm)")
        last = states[-1]
        for name, opt in (
            ("ga", create_optimizer("ga")),
            ("cmaes", create_optimizer("cmaes")),
            ("slsqp fallback_share=1", Slsqp(fallback_share=1.0)),
        ):
            print(f"  full budget at the failing state, {name}: {feasible(slsqp, last, opt)}")
        for back in (1, 2, 4, 8):
            ga = Tracker.from_scenario(scenario, args.n, branch, create_optimizer("ga"))
            state, ok = states[-1 - back], True
            for _ in range(back + 1):
                outcome, state = ga.step(state)
                if isinstance(outcome, StepFailure):
                    ok = False
                    break
            ok = ok and finishes(slsqp, state)
            print(f"  last {back} steps and the failing one by ga, then slsqp: {ok}")
        ga = Tracker.from_scenario(scenario, args.n, branch, create_optimizer("ga"))
        ga_states, ga_failure = walk(ga)
        steps = len(ga_states) - 1 if ga_failure is None else None
        if steps is None:
            print("  ga fails it too")
            continue
        from_k = [k for k in range(steps) if finishes(slsqp, ga_states[k])]
        print(f"  slsqp after k steps of ga's plan tracks it for k in {from_k} (of {steps})")


if __name__ == "__main__":
    main()
