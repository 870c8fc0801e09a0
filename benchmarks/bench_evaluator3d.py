"""Per-evaluation time of the 3D step evaluator against the 2D one, same geometry.

Side by side in one run, with interleaved repetitions (medians reported):

* ``2D``: ``catsim._core.StepEvaluator`` (the planar evaluator every 2D scenario runs);
* ``3D z=0``: ``catsim._core.StepEvaluator3`` on the same path given as 3D points in
  the plane z = 0, psi = 0, no roll (what a 2D scenario run through the 3D code does);
* ``3D rotated``: the same path and state rotated rigidly out of the plane z = 0 (a
  path in a general plane: the polyline finds its plane at load and answers
  distances through the planar index after rotating each query point into it);
* ``2D hierarchy``: the 2D evaluator with ``_core.set_distance_mode("hierarchy")``,
  the 2D code without its certified index, for scale.

Geometry and step as ``bench_evaluator.py``: a tree_a-like branch behind a 2 cm
access segment (8 vertices), the same geometry resampled to 10^4 vertices, and the
smooth, tortuous 16 cm vessel of arcs sampled at 10^4 vertices (``curved 10^4``);
l = 2 cm, r = 0.4 cm, E = 1e8 Pa, n = 1..4; S = 100 grid samples; K = 10^4
candidates within ``_core.action_bounds``. Before timing the script checks that the
3D evaluators give the 2D numbers (z = 0: 1e-12 relative + 1e-16 m, a few ulps of
the coordinates, which matters for distances of a few micrometres; rotated: 1e-11 m).

Usage::

    python benchmarks/bench_evaluator3d.py          # full run, about a minute
    python benchmarks/bench_evaluator3d.py --quick  # smoke run, a few seconds
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable

import numpy as np

try:
    from catsim import _core
except ImportError as exc:  # pragma: no cover - depends on the installation
    sys.exit(f"bench_evaluator3d: cannot import catsim ({exc}); install the package first")

from bench_evaluator import (  # the same geometry and step (this directory)
    EI,
    LENGTH,
    MOMENT_STEP_MAX,
    SAMPLES,
    STEP,
    cpu_model,
    curved_vessel,
    resample,
    tree_branch,
    with_access,
)

TABLE_HEADER = (
    "| centerline | n | 2D evals/s | 3D z=0 evals/s | 3D z=0 / 2D time | 3D rotated evals/s "
    "| 3D rotated / 2D time | 2D hierarchy evals/s |"
)
TARGET = 1.5
#: A fixed rotation out of the plane z = 0 (about (1, 2, 3) by 50 degrees).
_AXIS = np.array([1.0, 2.0, 3.0]) / math.sqrt(14.0)


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


ROTATION = _rotation(_AXIS, math.radians(50.0))


def planar_frame(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[-s, 0.0, c], [c, 0.0, s], [0.0, 1.0, 0.0]])


class Case:
    """One geometry and actuator count: the 2D and both 3D evaluators of one step."""

    def __init__(self, label: str, vertices: np.ndarray, n: int, K: int, seed: int) -> None:
        rng = np.random.default_rng(seed)
        self.label, self.n = label, n
        chain = _core.ArcChain(np.full(n, LENGTH / n), EI)
        path = _core.Polyline(vertices)
        lifted = np.column_stack([vertices, np.zeros(len(vertices))])
        t0 = (vertices[1] - vertices[0]) / np.linalg.norm(vertices[1] - vertices[0])
        self.e2 = _core.StepEvaluator(chain, path)
        self.e3 = _core.StepEvaluator3(chain, _core.Polyline3(lifted))
        rotated = _core.Polyline3(lifted @ ROTATION.T, ROTATION @ np.array([-t0[1], t0[0], 0.0]))
        assert not rotated.is_planar_z
        self.e3r = _core.StepEvaluator3(chain, rotated)
        self.target = LENGTH + 0.5 * (path.length - LENGTH)
        self.depth = self.target - STEP - LENGTH
        self.base = path.points_at(np.array([self.depth]))[0]
        tangent = path.tangents_at(np.array([self.depth]))[0]
        self.heading = math.atan2(tangent[1], tangent[0])
        self.moments = rng.uniform(-0.2, 0.2, n)
        tip, _ = chain.tip(self.moments, self.base, self.heading)
        d_tn = float(np.linalg.norm(path.points_at(np.array([self.target]))[0] - tip))
        lower, upper = _core.action_bounds(self.moments, d_tn, MOMENT_STEP_MAX)
        self.actions = rng.uniform(lower, upper, (K, n + 1))
        self.body = (np.arange(1, SAMPLES + 1) - 0.5) * LENGTH / SAMPLES
        self.times: dict[str, list[float]] = {}

    def run_2d(self) -> dict:
        return self.e2.evaluate(
            self.moments, self.depth, self.base, self.heading, self.target, self.body, self.actions
        )

    def run_3d(self) -> dict:
        point = np.append(self.base, 0.0)
        return self.e3.evaluate(
            self.moments, self.depth, 0.0, point, planar_frame(self.heading), self.target,
            self.body, self.actions,
        )  # fmt: skip

    def run_3d_rotated(self) -> dict:
        point = ROTATION @ np.append(self.base, 0.0)
        return self.e3r.evaluate(
            self.moments, self.depth, 0.0, point, ROTATION @ planar_frame(self.heading),
            self.target, self.body, self.actions,
        )  # fmt: skip

    def run_2d_hierarchy(self) -> dict:
        _core.set_distance_mode("hierarchy")
        try:
            return self.run_2d()
        finally:
            _core.set_distance_mode("certified")

    def runners(self) -> dict[str, Callable[[], dict]]:
        return {
            "2d": self.run_2d,
            "3d": self.run_3d,
            "3d_rotated": self.run_3d_rotated,
            "2d_hierarchy": self.run_2d_hierarchy,
        }

    def check(self) -> tuple[float, float, float]:
        """Excess of the z = 0 difference over 1e-12 relative + 1e-16 m (<= 0 when
        within), its largest absolute difference (m), and the rotated one's (m)."""
        a, b, c = self.run_2d(), self.run_3d(), self.run_3d_rotated()
        excess = max(float(np.max(np.abs(b[k] - a[k]) - 1e-12 * np.abs(a[k]) - 1e-16)) for k in a)
        ab3 = max(float(np.max(np.abs(b[k] - a[k]))) for k in a)
        abr = max(float(np.max(np.abs(c[k] - a[k]))) for k in a)
        return excess, ab3, abr

    def seconds(self, name: str) -> float:
        return statistics.median(self.times[name])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="smoke run: small K, one repetition")
    parser.add_argument("--reps", type=int, default=None, help="repetitions (default 5, quick 1)")
    args = parser.parse_args(argv)
    reps = args.reps if args.reps is not None else (1 if args.quick else 5)
    if reps < 1:
        parser.error("--reps must be >= 1")
    K = 500 if args.quick else 10_000

    coarse = with_access(tree_branch())
    dense = with_access(resample(tree_branch(), 10_000))
    curved = with_access(curved_vessel(10_000))
    cases = [
        Case(label, verts, n, K, seed=n)
        for n in range(1, 5)
        for label, verts in (("6-segment", coarse), ("10^4-vertex", dense), ("curved 10^4", curved))
    ]
    print("catsim 3D evaluator benchmark" + (" (--quick)" if args.quick else ""))
    print(f"machine: {os.cpu_count()} logical CPUs, {cpu_model()}")
    print(f"python {platform.python_version()}, numpy {np.__version__}")
    print(
        f"step: l = 2 cm, S = {SAMPLES} grid samples, K = {K} candidates, one thread, "
        f"{reps} interleaved repetitions, median reported"
    )
    checks = [case.check() for case in cases]
    excess = max(c[0] for c in checks)
    flat, rotated = max(c[1] for c in checks), max(c[2] for c in checks)
    assert excess <= 0.0, "3D (z = 0) differs from 2D by more than 1e-12 relative + 1e-16 m"
    assert rotated <= 1e-11, f"3D (rotated) differs from 2D by {rotated} m"
    print(
        f"check: 3D z=0 equals 2D to 1e-12 relative + 1e-16 m (largest difference "
        f"{flat:.1e} m); 3D rotated to {rotated:.1e} m (limit 1e-11 m)"
    )
    print()
    for case in cases:  # warm-up (the dense path's clearance index is built here)
        for run in case.runners().values():
            run()
    for _ in range(reps):
        for case in cases:
            for name, run in case.runners().items():
                t0 = time.perf_counter()
                run()
                case.times.setdefault(name, []).append(time.perf_counter() - t0)

    print(TABLE_HEADER)
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    ratios: dict[str, list[float]] = {"3d": [], "3d_rotated": []}
    for case in cases:
        t2, t3, t3r, t2h = (case.seconds(k) for k in ("2d", "3d", "3d_rotated", "2d_hierarchy"))
        ratios["3d"].append(t3 / t2)
        ratios["3d_rotated"].append(t3r / t2)
        print(
            f"| {case.label} | {case.n} | {K / t2:,.0f} | {K / t3:,.0f} | {t3 / t2:.2f}x "
            f"| {K / t3r:,.0f} | {t3r / t2:.2f}x | {K / t2h:,.0f} |"
        )
    print()
    worst = max(ratios["3d"])
    print(f"target: 3D within {TARGET}x of 2D per evaluation on the same planar geometry")
    print(
        f"  3D z=0 (the 2D scenarios through the 3D code), worst case: {worst:.2f}x, "
        f"{'met' if worst <= TARGET else 'NOT met'}"
    )
    for label in ("6-segment", "10^4-vertex", "curved 10^4"):
        rot = max(r for r, c in zip(ratios["3d_rotated"], cases, strict=True) if c.label == label)
        print(
            f"  3D rotated out of z = 0, {label}, worst case: {rot:.2f}x, "
            f"{'met' if rot <= TARGET else 'NOT met'}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
