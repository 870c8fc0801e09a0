"""End-to-end `select` on a dense centerline: certified dense path vs plain hierarchy.

Usage::

    python benchmarks/bench_dense_select.py                  # 10^3, 10^4, 10^5 vertices
    python benchmarks/bench_dense_select.py --sizes 1000 --reps 1

scenario_1 (catheter, tracking settings, ga optimiser, seed) with its vessel given
as a centerline file resampled by the scenario loader (``[vessel.centerline]
resample_spacing_cm``) to each vertex count; ``select`` through the public Python
API with one worker (in this process, so the core's process-wide distance mode
applies), n = 1..4. Each size runs in both distance modes of the core
(``catsim._core.set_distance_mode``): ``"hierarchy"``, the bounding-volume
hierarchy alone, and ``"certified"`` (the default), the clearance index built
lazily on the first dense query, with the hierarchy behind it. The modes alternate
within each repetition; the median wall and CPU time (of this process) are reported:
on a shared machine the CPU time is the steadier figure. Every result must be the
same in both modes, field for field except times (the script checks this).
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
from typing import Any

import numpy as np

from catsim import _core, load_scenario, select

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "scenario_1.toml"
MODES = ("hierarchy", "certified")


def dense_scenario_file(vertices: int, folder: Path) -> Path:
    """scenario_1 with its centerline resampled to `vertices` vertices, written to `folder`."""
    points = load_scenario("scenario_1").vessel.branches[0].points
    length = float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))
    np.save(folder / "centerline.npy", points)
    text = SCENARIO.read_text()
    head, rest = text.split("[vessel]", 1)
    tail = rest[rest.index("[tracking]") :]
    # The loader makes ceil(L / spacing) segments: spacing L / (vertices - 1) gives `vertices`.
    spacing = length / (vertices - 1)
    vessel = (
        "[vessel.centerline]\n"
        'file = "centerline.npy"\n'
        'units = "cm"\n'
        f"resample_spacing_cm = {spacing!r}\n\n"
    )
    out = folder / f"scenario_1_{vertices}.toml"
    out.write_text(head + vessel + tail)
    return out


def fingerprint(value: Any) -> Any:
    """A result's values as nested tuples, without times (which differ run to run)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return tuple(
            (f.name, fingerprint(getattr(value, f.name)))
            for f in dataclasses.fields(value)
            if "time" not in f.name and f.name != "scenario"
        )
    if isinstance(value, dict):
        return tuple((k, fingerprint(v)) for k, v in sorted(value.items()))
    if isinstance(value, (list, tuple)):
        return tuple(fingerprint(v) for v in value)
    return value


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument(
        "--sizes", default="1000,10000,100000", help="vertex counts, comma-separated"
    )
    parser.add_argument("--actuators", default="1-4", help="range, e.g. 1-4")
    parser.add_argument("--reps", type=int, default=3, help="repetitions per mode (median)")
    args = parser.parse_args()
    if args.reps < 1:
        parser.error("--reps must be >= 1")
    sizes = [int(s) for s in args.sizes.split(",")]
    lo, _, hi = args.actuators.partition("-")
    counts = tuple(range(int(lo), int(hi or lo) + 1))
    print(f"cores: {os.cpu_count()}, workers: 1, actuators {counts}, {args.reps} reps (median)")
    print(
        "| vertices | hierarchy wall (s) | certified wall (s) | hierarchy CPU (s) "
        "| certified CPU (s) | certified / hierarchy (CPU) | identical |"
    )
    print("|---:|---:|---:|---:|---:|---:|---|")
    all_ok = True
    slower = []
    with tempfile.TemporaryDirectory() as tmp:
        for vertices in sizes:
            scenario = load_scenario(dense_scenario_file(vertices, Path(tmp)))
            n_vertices = len(scenario.vessel.branches[0].points)
            walls: dict[str, list[float]] = {m: [] for m in MODES}
            cpus: dict[str, list[float]] = {m: [] for m in MODES}
            prints: dict[str, Any] = {}
            for rep in range(args.reps):
                for mode in MODES if rep % 2 == 0 else MODES[::-1]:
                    _core.set_distance_mode(mode)
                    started, cpu = time.perf_counter(), time.process_time()
                    result = select(scenario, actuator_counts=counts, workers=1)
                    walls[mode].append(time.perf_counter() - started)
                    cpus[mode].append(time.process_time() - cpu)
                    prints.setdefault(mode, fingerprint(result))
                    if fingerprint(result) != prints[mode]:
                        prints[mode] = None  # not even reproducible within a mode
            _core.set_distance_mode("certified")
            same = prints["hierarchy"] is not None and prints["hierarchy"] == prints["certified"]
            all_ok = all_ok and same
            wh, wc = (statistics.median(walls[m]) for m in MODES)
            ch, cc = (statistics.median(cpus[m]) for m in MODES)
            if cc > ch:
                slower.append(n_vertices)
            print(
                f"| {n_vertices:,} | {wh:.2f} | {wc:.2f} | {ch:.2f} | {cc:.2f} | {cc / ch:.2f} "
                f"| {'yes' if same else 'NO'} |",
                flush=True,
            )
    print(f"check: results identical in both modes at every size: {'yes' if all_ok else 'NO'}")
    verdict = "met" if not slower else "NOT met at " + ", ".join(f"{v:,}" for v in slower)
    print(f"dense path no slower than the plain hierarchy (CPU) at every size: {verdict}")
    return 0 if all_ok else 1


if __name__ == "__main__":
    sys.exit(main())
