"""Centerline construction time, including the clearance index (issue 12, item 6).

Usage::

    python benchmarks/bench_construction.py                      # 10^4, 10^5, 10^6 vertices
    python benchmarks/bench_construction.py --sizes 10000,100000

scenario_1's centerline resampled to uniform arc length at each vertex count (in
metres, as the core holds it). Times, CPU seconds of this process, best of
``--reps``: ``catsim._core.Polyline(vertices)`` (arc lengths, hierarchy, buckets),
then its first distance query to the whole path, which builds the clearance
index (lazily, once), then a second one (the index already built).
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from catsim import _core, load_scenario


def resampled(vertices: int) -> np.ndarray:
    """scenario_1's centerline (m) at `vertices` vertices, uniform in arc length."""
    pts = load_scenario("scenario_1").vessel.branches[0].points / 100.0
    s = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))))
    new = np.linspace(0.0, s[-1], vertices)
    return np.ascontiguousarray(np.column_stack([np.interp(new, s, pts[:, d]) for d in (0, 1)]))


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("--sizes", default="10000,100000,1000000", help="comma-separated")
    parser.add_argument("--reps", type=int, default=2, help="repetitions (best reported)")
    args = parser.parse_args()
    if args.reps < 1:
        parser.error("--reps must be >= 1")
    print("| vertices | Polyline (s) | first dense query (s) | total (s) | next query (ms) |")
    print("|---:|---:|---:|---:|---:|")
    for n in (int(v) for v in args.sizes.split(",")):
        vertices = resampled(n)
        probe = np.ascontiguousarray(vertices[n // 2 : n // 2 + 1] + 1e-4)
        best = [np.inf, np.inf, np.inf]
        for _ in range(args.reps):
            t0 = time.process_time()
            path = _core.Polyline(vertices)
            t1 = time.process_time()
            path.distance(probe, path.length)
            t2 = time.process_time()
            path.distance(probe, path.length)
            t3 = time.process_time()
            assert path.has_clearance_index
            best = [min(b, t) for b, t in zip(best, (t1 - t0, t2 - t1, t3 - t2), strict=True)]
        print(
            f"| {n:,} | {best[0]:.3f} | {best[1]:.3f} | {best[0] + best[1]:.3f} "
            f"| {1e3 * best[2]:.3f} |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
