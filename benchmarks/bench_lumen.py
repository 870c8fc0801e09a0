"""Cost of the lumen clearance term (method.md section 8) in the step evaluators.

Side by side in one run, interleaved repetitions, medians reported, on the geometry
and step of ``bench_evaluator.py`` (a tree_a-like branch behind a 2 cm access segment,
and the same resampled to 10^4 vertices; l = 2 cm, S = 100, K = 10^4, one thread):

* ``plain``: the evaluator on a path without radii (what every scenario without
  radii runs);
* ``radii``: the same path carrying radii, no wall offset (must cost the same);
* ``wall``: radii and a wall offset (the extra ``wall_excess``: one nearest-point
  search per body sample).

For 2D (``StepEvaluator``) and 3D (``StepEvaluator3`` on the path lifted to z = 0).
Before timing it checks that ``plain`` and ``wall`` give the same objective and
distances, to the bit.

``--against DIR`` also times ``plain`` with another build (``DIR/python`` on
``sys.path``, e.g. an export of main with its ``_core`` built) in alternating
subprocesses, to show that the path without radii is not slower than before.

Usage::

    python benchmarks/bench_lumen.py [--quick] [--reps N] [--against DIR]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

try:
    from catsim import _core
except ImportError as exc:  # pragma: no cover - depends on the installation
    sys.exit(f"bench_lumen: cannot import catsim ({exc}); install the package first")

from bench_evaluator import (  # the same geometry and step (this directory)
    EI,
    LENGTH,
    MOMENT_STEP_MAX,
    SAMPLES,
    STEP,
    cpu_model,
    resample,
    tree_branch,
    with_access,
)

KEYS = ("objective", "d_tip", "d_body_mean", "d_body_max")
WALL_OFFSET = 0.004  # catheter radius 0.4 cm, no margin


def planar_frame(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[-s, 0.0, c], [c, 0.0, s], [0.0, 1.0, 0.0]])


class Case:
    """One geometry and actuator count, with evaluators with and without radii."""

    def __init__(self, label: str, vertices: np.ndarray, n: int, K: int, plain_only: bool) -> None:
        rng = np.random.default_rng(n)
        self.label, self.n = label, n
        chain = _core.ArcChain(np.full(n, LENGTH / n), EI)
        lifted = np.column_stack([vertices, np.zeros(len(vertices))])
        path = _core.Polyline(vertices)
        self.runs = {
            "2d plain": self._2d(_core.StepEvaluator(chain, path)),
            "3d plain": self._3d(_core.StepEvaluator3(chain, _core.Polyline3(lifted))),
        }
        if not plain_only:
            s = np.asarray(path.arc_lengths)
            radii = 0.005 + 0.001 * np.sin(200.0 * s) ** 2
            p2 = _core.Polyline(vertices, radii)
            p3 = _core.Polyline3(lifted, None, radii)
            self.runs["2d radii"] = self._2d(_core.StepEvaluator(chain, p2))
            self.runs["2d wall"] = self._2d(_core.StepEvaluator(chain, p2, wall_offset=WALL_OFFSET))
            self.runs["3d radii"] = self._3d(_core.StepEvaluator3(chain, p3))
            self.runs["3d wall"] = self._3d(
                _core.StepEvaluator3(chain, p3, wall_offset=WALL_OFFSET)
            )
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
        self.times: dict[str, list[float]] = {name: [] for name in self.runs}

    def _2d(self, ev: _core.StepEvaluator):
        return lambda: ev.evaluate(
            self.moments, self.depth, self.base, self.heading, self.target, self.body,
            self.actions,
        )  # fmt: skip

    def _3d(self, ev: _core.StepEvaluator3):
        return lambda: ev.evaluate(
            self.moments, self.depth, 0.0, np.append(self.base, 0.0),
            planar_frame(self.heading), self.target, self.body, self.actions,
        )  # fmt: skip

    def check(self) -> None:
        for dim in ("2d", "3d"):
            a, b, c = (self.runs[f"{dim} {kind}"]() for kind in ("plain", "radii", "wall"))
            assert set(a) == set(b) == set(KEYS) and "wall_excess" in c
            for key in KEYS:
                assert np.array_equal(a[key], b[key]) and np.array_equal(a[key], c[key]), key

    def time_all(self) -> None:
        for name, run in self.runs.items():
            t0 = time.perf_counter()
            run()
            self.times[name].append(time.perf_counter() - t0)

    def median(self, name: str) -> float:
        return statistics.median(self.times[name])


def cases(K: int, plain_only: bool) -> list[Case]:
    coarse = with_access(tree_branch())
    dense = with_access(resample(tree_branch(), 10_000))
    return [
        Case(label, verts, n, K, plain_only)
        for n in (1, 3)
        for label, verts in (("6-segment", coarse), ("10^4-vertex", dense))
    ]


def plain_json(K: int, reps: int) -> None:
    """Medians of the plain evaluators, as JSON on stdout (for --against)."""
    all_cases = cases(K, plain_only=True)
    for case in all_cases:
        case.time_all()  # warm-up
        case.times = {name: [] for name in case.runs}
    for _ in range(reps):
        for case in all_cases:
            case.time_all()
    medians = {f"{c.label} n={c.n} {name}": c.median(name) for c in all_cases for name in c.runs}
    print(json.dumps(medians))


def against(other: Path, K: int, rounds: int) -> None:
    """Plain evaluation with this build and another, in alternating subprocesses."""
    here = Path(__file__).resolve().parent
    builds = {"this": os.environ.get("PYTHONPATH", ""), "other": str(other / "python")}
    got: dict[str, list[dict[str, float]]] = {"this": [], "other": []}
    for _ in range(rounds):
        for name, pythonpath in builds.items():
            env = {**os.environ, "PYTHONPATH": os.pathsep.join([pythonpath, str(here)])}
            done = subprocess.run(
                [sys.executable, str(here / "bench_lumen.py"), "--plain-json", "--K", str(K)],
                capture_output=True, text=True, env=env, check=True, timeout=600,
            )  # fmt: skip
            got[name].append(json.loads(done.stdout))
    print(f"\nplain evaluation, this build vs {other} ({rounds} alternating rounds, medians):")
    print("| case | this evals/s | other evals/s | this / other time |")
    print("|---|---:|---:|---:|")
    for key in got["this"][0]:
        a = statistics.median(r[key] for r in got["this"])
        b = statistics.median(r[key] for r in got["other"])
        print(f"| {key} | {K / a:,.0f} | {K / b:,.0f} | {a / b:.3f} |")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="smoke run: small K, one repetition")
    parser.add_argument("--reps", type=int, default=None, help="repetitions (default 5, quick 1)")
    parser.add_argument("--K", type=int, default=None, help=argparse.SUPPRESS)
    parser.add_argument("--plain-json", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--against", type=Path, default=None, help="another build's tree")
    args = parser.parse_args(argv)
    reps = args.reps if args.reps is not None else (1 if args.quick else 5)
    if reps < 1:
        parser.error("--reps must be >= 1")
    K = args.K or (500 if args.quick else 10_000)
    if args.plain_json:
        plain_json(K, reps)
        return 0
    print("catsim lumen clearance benchmark" + (" (--quick)" if args.quick else ""))
    print(f"machine: {os.cpu_count()} logical CPUs, {cpu_model()}")
    print(f"step: l = 2 cm, S = {SAMPLES}, K = {K}, one thread, {reps} interleaved repetitions")
    all_cases = cases(K, plain_only=False)
    for case in all_cases:
        case.check()
        case.time_all()  # warm-up (clearance indexes built here)
        case.times = {name: [] for name in case.runs}
    print("check: plain, radii and wall give the same objective and distances, to the bit")
    for _ in range(reps):
        for case in all_cases:
            case.time_all()
    print()
    print(
        "| centerline | n | 2D plain evals/s | 2D radii / plain | 2D wall / plain "
        "| 3D plain evals/s | 3D radii / plain | 3D wall / plain |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for c in all_cases:
        cells = []
        for dim in ("2d", "3d"):
            plain = c.median(f"{dim} plain")
            cells += [
                f"{K / plain:,.0f}",
                f"{c.median(f'{dim} radii') / plain:.2f}",
                f"{c.median(f'{dim} wall') / plain:.2f}",
            ]
        print(f"| {c.label} | {c.n} | " + " | ".join(cells) + " |")
    if args.against is not None:
        against(args.against, K, max(3, reps))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
