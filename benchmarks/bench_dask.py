"""Dask against the process pool (issue 13): `select --tree tree_b`, and a sweep.

Usage::

    python benchmarks/bench_dask.py                  # tree_b: pool vs LocalCluster, 2 workers
    python benchmarks/bench_dask.py --tree tree_a --reps 1
    python benchmarks/bench_dask.py --sweep          # also 24 designs on tree_a + the aorta
    python benchmarks/bench_dask.py --skip-select --robust 4   # a robustness study

The select runs use the same settings and the same number of worker processes (one
per core by default); the LocalCluster is started once before its runs (its start-up
is reported on its own line). Runs alternate (pool, Dask, pool, Dask, ...) and the
median wall time of each is reported, with the units of work per second. Both must
give the same plans (checked). The sweep runs ``catsim sweep`` on a LocalCluster and
reports its wall time, units and units per second. ``--robust SAMPLES`` times the
open-loop reading per sample in one process, then runs a robustness study (tree_a, 2
and 3 actuators, every sample re-planned) serially and on a LocalCluster, checks
that both give the same summary and reports both wall times.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from catsim.planning.dask_runner import cluster_size, dask_client
from catsim.planning.selection import SelectionResult, select
from catsim.scenario import load_scenario

AORTA = Path(__file__).resolve().parents[2] / "shared" / "data" / "vmtk-aorta"


def plan(result: SelectionResult) -> dict:
    return {
        (n, b): (
            [dataclasses.replace(s, time_s=0.0) for s in t.steps],
            None if t.failure is None else dataclasses.replace(t.failure, time_s=0.0),
        )
        for n, tracks in result.tracks.items()
        for b, t in tracks.items()
    }


def timed_select(tree: str, workers: int, client=None) -> tuple[float, int, SelectionResult]:
    units: list = []
    started = time.perf_counter()
    result = select(load_scenario(tree), workers=workers, scheduler=client, on_unit=units.append)
    return time.perf_counter() - started, len(units), result


def bench_select(tree: str, workers: int, reps: int) -> None:
    print(f"## select --tree {tree}: {workers} worker processes, {reps} run(s) each")
    started = time.perf_counter()
    with dask_client(None, workers) as client:
        print(
            f"LocalCluster start-up: {time.perf_counter() - started:.1f} s, "
            f"{cluster_size(client)} workers"
        )
        walls: dict[str, list[float]] = {"process pool": [], "Dask LocalCluster": []}
        units: dict[str, int] = {}
        reference = None
        for _ in range(reps):
            for name, c in (("process pool", None), ("Dask LocalCluster", client)):
                wall, n_units, result = timed_select(tree, workers, c)
                walls[name].append(wall)
                units[name] = n_units
                numbers = plan(result)
                if reference is None:
                    reference = numbers
                elif numbers != reference:
                    sys.exit(f"error: {name} gave other plans than the first run")
    print("| runner | wall (s), median | units | units/s |")
    print("|---|---:|---:|---:|")
    medians = {k: statistics.median(v) for k, v in walls.items()}
    for name, wall in medians.items():
        print(f"| {name} | {wall:.2f} | {units[name]} | {units[name] / wall:.1f} |")
    overhead = medians["Dask LocalCluster"] / medians["process pool"] - 1.0
    verdict = "met" if overhead <= 0.15 else "NOT met"
    print(f"Dask overhead over the pool: {100 * overhead:+.1f} % (target <= 15 %: {verdict})")
    print("plans identical in every run: yes")


def sweep_study(aorta_scenario: Path, aorta: Path) -> str:
    """24 designs (2 and 3 actuators, 12 section splits each) on tree_a and the aorta.

    Both vessels' catheters are 2 cm long, so the same section lengths fit both; each
    vessel keeps its own radius, modulus and tracking settings.
    """
    lines = [
        'name = "bench24"',
        "[vessels]",
        'builtin = ["tree_a"]',
        f'base = "{aorta_scenario}"',
        "[[vessels.networks]]",
        'name = "aorta"',
        f'files = "{aorta}"',
        'units = "mm"',
        'projection = "best_fit_plane"',
    ]
    for first in (0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6):
        rest = round(2.0 - first, 10)
        lines += ["[[designs.list]]", f'name = "2:{first}"', "actuator_counts = [2]"]
        lines.append(f"section_lengths_cm = {{2 = [{first}, {rest}]}}")
    for first in (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4):
        rest = round((2.0 - first) / 2, 10)
        lines += ["[[designs.list]]", f'name = "3:{first}"', "actuator_counts = [3]"]
        lines.append(f"section_lengths_cm = {{3 = [{first}, {rest}, {rest}]}}")
    return "\n".join(lines) + "\n"


def bench_sweep(workers: int) -> None:
    import sqlite3

    from catsim.cli import main

    examples = Path(__file__).resolve().parents[1] / "examples" / "aorta_network.toml"
    aorta = AORTA / "aorta-centerline.vtp"
    if not aorta.is_file():
        sys.exit(f"error: the aorta network {aorta} is missing")
    with tempfile.TemporaryDirectory() as tmp:
        study = Path(tmp) / "bench.toml"
        study.write_text(sweep_study(examples, aorta), encoding="utf-8")
        print(f"## sweep: 24 designs x (tree_a, vmtk aorta), LocalCluster of {workers}")
        started = time.perf_counter()
        status = main(["sweep", str(study), "--workers", str(workers), "--out", f"{tmp}/out"])
        wall = time.perf_counter() - started
        with sqlite3.connect(f"{tmp}/out/results.sqlite") as db:
            n_units = db.execute("SELECT count(*) FROM units WHERE kind = 'unit'").fetchone()[0]
        verdict = "met" if wall <= 300 else "NOT met"
        print(
            f"exit status {status}; wall {wall:.1f} s including the cluster start-up "
            f"(target <= 300 s: {verdict}); {n_units} units, {n_units / wall:.1f} units/s"
        )


ROBUST_STUDY = """\
name = "robust"
[vessels]
builtin = ["tree_a"]
[[designs.list]]
name = "n23"
actuator_counts = [2, 3]
[uncertainty]
modulus_rel_sd = 0.05
centerline_amplitude_cm = 0.01
centerline_correlation_cm = 2.0
samples = {samples}
seed = 0
"""


def bench_robust(workers: int, samples: int) -> None:
    """Open-loop throughput, and a robustness sweep serial against a LocalCluster."""
    import json
    import sqlite3

    from catsim.cli import main
    from catsim.sweep.summary import without_times
    from catsim.sweep.uncertainty import Uncertainty
    from catsim.sweep.uncertainty_reading import open_loop_sample

    print(f"## robustness: tree_a, 2 and 3 actuators, {samples} samples")
    scenario = load_scenario("tree_a")
    result = select(scenario, actuator_counts=(2, 3), workers=1)
    tracks = {d: result.tracks[d] for d in result.designs}
    spec = Uncertainty(
        modulus_rel_sd=0.05,
        centerline_amplitude_cm=0.01,
        centerline_correlation_cm=2.0,
        samples=samples,
    )
    open_loop_sample(spec, 0, scenario, tracks)  # imports, first-use costs
    nominal = Uncertainty(samples=samples)
    plans = sum(t.success for d in tracks for t in tracks[d].values())
    steps = sum(len(t.steps) for d in tracks for t in tracks[d].values() if t.success)
    for name, s in (("no spread (every step evaluated)", nominal), ("the study's spreads", spec)):
        started = time.perf_counter()
        for j in range(samples):
            open_loop_sample(s, j, scenario, tracks)
        wall = (time.perf_counter() - started) / samples
        print(
            f"open loop, {name}: {wall:.3f} s per sample ({plans} plans, {steps} steps when "
            f"all pass: {steps / wall:,.0f} steps/s), one process"
        )
    walls, found = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        study = Path(tmp) / "robust.toml"
        study.write_text(ROBUST_STUDY.format(samples=samples), encoding="utf-8")
        for label, n in (("serial (--workers 1)", 1), (f"LocalCluster of {workers}", workers)):
            out = f"{tmp}/{n}"
            started = time.perf_counter()
            status = main(["sweep", str(study), "--workers", str(n), "--out", out, "--quiet"])
            walls[label] = time.perf_counter() - started
            with sqlite3.connect(f"{out}/results.sqlite") as db:
                (value,) = db.execute("SELECT value FROM units WHERE kind = 'case'").fetchone()
                kinds = dict(db.execute("SELECT kind, count(*) FROM units GROUP BY kind"))
            found[label] = without_times(json.loads(value))
            print(f"sweep {label}: exit {status}, wall {walls[label]:.1f} s, stored {kinds}")
    first, second = found.values()
    print(f"serial and LocalCluster summaries identical: {'yes' if first == second else 'NO'}")
    serial, cluster = walls.values()
    print(f"LocalCluster / serial wall: {cluster / serial:.2f}")
    print("robust_success:", json.dumps(first["robust_success"]))


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("--tree", default="tree_b")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--reps", type=int, default=2)
    parser.add_argument("--sweep", action="store_true", help="also the 24-design sweep")
    parser.add_argument("--skip-select", action="store_true")
    parser.add_argument(
        "--robust", type=int, metavar="SAMPLES", help="also a robustness study (tree_a)"
    )
    args = parser.parse_args()
    if args.reps < 1 or args.workers < 1:
        parser.error("--reps and --workers must be >= 1")
    print(f"cores: {os.cpu_count()}")
    if not args.skip_select:
        bench_select(args.tree, args.workers, args.reps)
    if args.sweep:
        bench_sweep(args.workers)
    if args.robust:
        bench_robust(args.workers, args.robust)


if __name__ == "__main__":
    main()
