"""Rescue configurations on one selection's failures (issue 14, benchmarks/README.md "parity2").

Runs ``select`` once with the rescue off (one process), then, for each configuration
(a JSON list: the rescue's slsqp options, the attempts as [back, body_factor, gamma],
and optionally ``excess``, ``steps``, ``budget``), re-plans every failed branch of every
design with it: the CPU of the pass and the branches it tracks.

    PYTHONPATH=python python benchmarks/diag_rescue.py tree_b 1,2 '[{"solver": {"fallback":
      "none", "random_starts": 16, "random_runs": 2, "random_evaluations_per_start": 40},
      "attempts": [[1, 1.0, 4], [1, 0.8], [8, 1.0, 0.25]]}]'
"""

from __future__ import annotations

import argparse
import json
import time

from catsim.planning import rescue
from catsim.planning.runners import run_serial
from catsim.planning.selection import SelectionRun
from catsim.scenario import load_scenario


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("tree")
    parser.add_argument("counts", help="actuator counts, e.g. 1,2")
    parser.add_argument("configs", help="JSON list of configurations (module docstring)")
    args = parser.parse_args()
    scenario = load_scenario(args.tree)
    run = SelectionRun(scenario, [int(c) for c in args.counts.split(",")], workers=1, rescue=False)
    t0 = time.process_time()
    res = run.run(lambda ctx, roots, small, asm: run_serial(ctx, roots, asm), chained=True)
    print(f"select (rescue off): {time.process_time() - t0:.2f} s CPU")
    for cfg in json.loads(args.configs):
        rescue.RESCUE_SOLVER = cfg.get("solver", rescue.RESCUE_SOLVER)
        plan = rescue.RescuePlan(
            attempts=tuple(rescue.Attempt(*a) for a in cfg["attempts"]),
            near_excess=cfg.get("excess", 0.15),
            near_steps=cfg.get("steps", 8),
            budget=cfg.get("budget", 64),
        )
        t0, got = time.process_time(), []
        for d in run.designs:
            replayed: rescue.Replayed = {}
            for b, branch in enumerate(res.branch_ids):
                track = res.tracks[d][branch]
                if not track.success:
                    found = rescue.rescue_branch(run.ctx.tracker(d, b), track, plan, replayed)
                    if found is not None:
                        got.append(f"{d}|{branch}|{found.plan_source[8:]}")
        print(f"{json.dumps(cfg)}: {time.process_time() - t0:.2f} s CPU, rescued {len(got)}: {got}")


if __name__ == "__main__":
    main()
