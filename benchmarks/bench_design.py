"""``catsim design`` against a plain sweep of the same cases (issue 13, item 4).

Usage::

    python benchmarks/bench_design.py                    # tree_a, 2 actuators, P 4, G 3
    python benchmarks/bench_design.py --population 6 --generations 2 --workers 2

The design run evaluates generation after generation: each generation's cases go to
the cluster together, and the next generation waits for the last case of this one
(a barrier per generation). The same cases -- every design the run evaluated, on
every vessel -- are then run as one sweep, all submitted at once, on the same
LocalCluster. The ratio of the two wall times is the cost of the generations'
barriers (and of CMA-ES's ask and tell, below a millisecond a generation here). The
script checks that both runs give the same case summaries (times aside), and prints
the best design.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from catsim.io.store import RunStore
from catsim.planning.dask_runner import cluster_size, dask_client
from catsim.sweep import Study, load_study
from catsim.sweep.design import DesignSettings, base_cases, run_design
from catsim.sweep.design_space import DesignSpace
from catsim.sweep.run import run_sweep
from catsim.sweep.study import derived_case
from catsim.sweep.summary import without_times


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vessel", default="tree_a", help="built-in scenario (default tree_a)")
    parser.add_argument("--count", type=int, default=2)
    parser.add_argument("--population", type=int, default=4)
    parser.add_argument("--generations", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--reps", type=int, default=1, help="runs of each, alternating")
    args = parser.parse_args()
    if args.reps < 1:
        parser.error("--reps must be at least 1")

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        study_file = root / "study.toml"
        study_file.write_text(f'[vessels]\nbuiltin = ["{args.vessel}"]\n', encoding="utf-8")
        study = load_study(study_file)
        cat = base_cases(study)[0].scenario.catheter
        space = DesignSpace.build(
            args.count,
            ("section_lengths",),
            {
                "length_cm": cat.length_cm,
                "radius_cm": cat.radius_cm,
                "youngs_modulus_pa": cat.youngs_modulus_pa,
            },
        )
        settings = DesignSettings(space, args.population, args.generations, 0)
        started = time.perf_counter()
        with dask_client(None, args.workers) as client:
            print(
                f"LocalCluster start-up: {time.perf_counter() - started:.1f} s, "
                f"{cluster_size(client)} workers"
            )
            design_times: list[float] = []
            sweep_times: list[float] = []
            same = True
            for rep in range(args.reps):  # alternating: design, sweep, design, sweep, ...
                (root / f"design{rep}").mkdir()
                with RunStore.create(root / f"design{rep}", {"kind": "bench"}) as store:
                    t0 = time.perf_counter()
                    outcome = run_design(study, settings, store, client=client)
                    design_times.append(time.perf_counter() - t0)
                    design_cases = {k: without_times(v) for k, v in store.units("case").items()}
                assert outcome.best is not None and outcome.equal is not None
                cases = [
                    derived_case(study_file, c, e.id, e.values, "bench")
                    for e in outcome.evaluated
                    for c in base_cases(study)
                ]
                flat = Study(
                    study.name,
                    study.description,
                    study.file,
                    tuple({c.design.id: c.design for c in cases}.values()),
                    study.vessels,
                    study.seeds,
                    tuple(cases),
                    uncertainty=study.uncertainty,
                )
                (root / f"sweep{rep}").mkdir()
                with RunStore.create(root / f"sweep{rep}", {"kind": "bench"}) as store:
                    t0 = time.perf_counter()
                    swept = run_sweep(flat, store, client=client)
                    sweep_times.append(time.perf_counter() - t0)
                    sweep_cases = {k: without_times(v) for k, v in store.units("case").items()}
                same = same and design_cases == sweep_cases
    design_s, sweep_s = statistics.median(design_times), statistics.median(sweep_times)
    n = len(outcome.evaluated)
    print(
        f"## catsim design: {args.vessel}, {args.count} actuators, population "
        f"{args.population} x {args.generations} generations + baseline(s): {n} designs, "
        f"{len(cases)} cases, LocalCluster of {args.workers}"
    )
    print(f"{args.reps} run(s) each, median wall time")
    print("| run | wall (s) | units | cases/s |")
    print("|---|---:|---:|---:|")
    print(
        f"| design (a barrier per generation) | {design_s:.1f} | {outcome.computed_units} "
        f"| {len(cases) / design_s:.2f} |"
    )
    print(
        f"| one sweep of the same cases | {sweep_s:.1f} | {swept.computed_units} "
        f"| {len(cases) / sweep_s:.2f} |"
    )
    print(f"design / sweep wall time: {design_s / sweep_s:.2f}")
    print(f"same case summaries in every run (times aside): {'yes' if same else 'NO'}")
    b, e = outcome.best.score, outcome.equal.score
    lengths = ", ".join(
        f"{v:.3f}" for v in outcome.best.values["section_lengths_cm"][str(args.count)]
    )
    print(
        f"best {outcome.best.id}: sections [{lengths}] cm, {b.tracked}/{b.total} branches "
        f"(equal sections {e.tracked}/{e.total})"
    )
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
