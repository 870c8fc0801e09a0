"""Candidate evaluations per second: the C++ batch step evaluator against NumPy.

Compares, in one run with interleaved repetitions (the median of each is
reported), three evaluators of the same tracking step (method.md section 3):

* ``C++``: ``catsim._core.StepEvaluator.evaluate`` on one thread;
* ``NumPy batched``: ``catsim.reference.reference_evaluate_batched``, vectorised
  over the whole batch (candidates x samples x segments, chunked);
* ``NumPy per-cand``: ``catsim.reference.reference_evaluate``, one candidate per
  call, vectorised over samples and segments, as the paper's fitness function.

The step: a tree_a-like branch (root 4 cm along +y, then 5 segments of the tree
recursion, lambda 0.75 / 0.8, phi 5pi/12 / -pi/6) behind a straight access
segment of the catheter length, and the SAME geometry resampled to a
10^4-vertex centerline (only the vertex count differs). Catheter: l = 2 cm,
r = 0.4 cm, E = 1e8 Pa, n = 1..4 equal actuators; S = 100 grid body samples.
The catheter lies about on the path with its tip 2 mm (one tree_a step) before a
mid-path target; K = 10^4 candidate actions are drawn uniformly within
``_core.action_bounds`` (M_max = 5 N·m). The slow references are timed on a
subset of the candidates and reported per candidate.

Usage::

    python benchmarks/bench_evaluator.py          # full run, about 1.5 minutes
    python benchmarks/bench_evaluator.py --quick  # smoke run, a few seconds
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
from dataclasses import dataclass, field

import numpy as np

try:
    from catsim import _core
    from catsim.testing import reference as ref
except ImportError as exc:  # pragma: no cover - depends on the installation
    sys.exit(f"bench_evaluator: cannot import catsim ({exc}); install the package first")

#: First line of the results table (the smoke test looks for it).
TABLE_HEADER = (
    "| centerline | n | C++ evals/s | NumPy batched evals/s | NumPy per-cand evals/s "
    "| C++ / batched | C++ / per-cand |"
)

CM = 0.01  # m
LENGTH = 2 * CM  # catheter length l (tree_a)
EI = 1e8 * math.pi * (0.4 * CM) ** 4 / 4.0  # r = 0.4 cm, E = 1e8 Pa
MOMENT_STEP_MAX = 5.0  # N m (tree_a)
STEP = 0.2 * CM  # tree_a nominal point spacing
BRANCH = "01101"  # left/right choices below the root ("0" = phi_1 child)
SAMPLES = 100


def tree_branch() -> np.ndarray:
    """Vertices (m) of one root-to-leaf branch of a tree_a-like tree (6 segments)."""
    theta, length = math.pi / 2, 4 * CM
    pts = [np.zeros(2)]
    pts.append(pts[-1] + length * np.array([math.cos(theta), math.sin(theta)]))
    for choice in BRANCH:
        if choice == "0":
            theta, length = theta + 5 * math.pi / 12, 0.75 * length
        else:
            theta, length = theta - math.pi / 6, 0.8 * length
        pts.append(pts[-1] + length * np.array([math.cos(theta), math.sin(theta)]))
    return np.array(pts)


def resample(vertices: np.ndarray, n_vertices: int) -> np.ndarray:
    """The same polyline with ``n_vertices`` vertices: every corner kept, the
    segments split evenly, each into a share of pieces proportional to its length."""
    seg = np.hypot(*np.diff(vertices, axis=0).T)
    pieces_total = n_vertices - 1
    share = seg / seg.sum() * pieces_total
    pieces = np.maximum(1, np.floor(share).astype(int))
    # Largest remainders get the pieces still missing.
    for i in np.argsort(share - np.floor(share))[::-1][: pieces_total - pieces.sum()]:
        pieces[i] += 1
    out = [vertices[:1]]
    for i, k in enumerate(pieces):
        f = np.arange(1, k + 1)[:, None] / k
        out.append(vertices[i] + f * (vertices[i + 1] - vertices[i]))
    result = np.vstack(out)
    assert result.shape[0] == n_vertices
    return result


def curved_vessel(n_vertices: int) -> np.ndarray:
    """Vertices (m) of a smooth, tortuous vessel of about 16 cm made of arcs, with
    ``n_vertices`` vertices spread evenly along it: a dense centerline as imaging
    gives one, where no two consecutive segments are collinear."""
    from catsim.vessels.pieces import pieces_to_polyline

    fine = pieces_to_polyline(
        ["line 3", "arc 3 +70", "arc 2 -110", "arc 4 +60", "line 1", "arc 2.5 -80", "arc 3 +90"],
        max_sagitta_cm=1e-7,
    )
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(fine, axis=0).T))])
    s = np.linspace(0.0, arc[-1], n_vertices)
    return np.column_stack([np.interp(s, arc, fine[:, 0]), np.interp(s, arc, fine[:, 1])]) * CM


def with_access(centerline: np.ndarray) -> np.ndarray:
    """Prepend the straight access segment of length l along the initial tangent."""
    t0 = centerline[1] - centerline[0]
    return np.vstack([centerline[0] - LENGTH * t0 / np.linalg.norm(t0), centerline])


@dataclass
class Case:
    """One timed configuration: a path and an actuator count, with its step state."""

    label: str
    vertices: np.ndarray
    n: int
    k_batched: int  # candidates timed with the batched reference
    k_single: int  # candidates timed with the per-candidate reference
    seed: int
    times: dict[str, list[float]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        rng = np.random.default_rng(self.seed)
        self.lengths = np.full(self.n, LENGTH / self.n)
        path = _core.Polyline(self.vertices)
        self.evaluator = _core.StepEvaluator(_core.ArcChain(self.lengths, EI), path)
        # Mid-path target; the tip one step before it, the body on the path.
        self.target = LENGTH + 0.5 * (path.length - LENGTH)
        self.depth = self.target - STEP - LENGTH
        self.base = path.points_at(np.array([self.depth]))[0]
        tangent = path.tangents_at(np.array([self.depth]))[0]
        self.heading = math.atan2(tangent[1], tangent[0])
        self.moments = rng.uniform(-0.2, 0.2, self.n)
        tip, _ = _core.ArcChain(self.lengths, EI).tip(self.moments, self.base, self.heading)
        d_tn = float(np.linalg.norm(path.points_at(np.array([self.target]))[0] - tip))
        lower, upper = _core.action_bounds(self.moments, d_tn, MOMENT_STEP_MAX)
        self.body = (np.arange(1, SAMPLES + 1) - 0.5) * LENGTH / SAMPLES
        self.rng = rng
        self.bounds = (lower, upper)

    def draw(self, K: int) -> None:
        self.actions = self.rng.uniform(*self.bounds, (K, self.n + 1))

    def step_args(self, actions: np.ndarray) -> tuple:
        return (self.moments, self.depth, self.base, self.heading, self.target, self.body, actions)

    def ref_args(self, actions: np.ndarray) -> tuple:
        return (self.lengths, EI, self.vertices, *self.step_args(actions))

    def runners(self) -> dict[str, tuple[int, Callable[[], object]]]:
        a = self.actions
        sub_b = np.ascontiguousarray(a[: self.k_batched])
        sub_s = np.ascontiguousarray(a[: self.k_single])
        return {
            "cpp": (len(a), lambda: self.evaluator.evaluate(*self.step_args(a), n_threads=1)),
            "batched": (
                self.k_batched,
                lambda: ref.reference_evaluate_batched(*self.ref_args(sub_b)),
            ),
            "single": (self.k_single, lambda: ref.reference_evaluate(*self.ref_args(sub_s))),
        }

    def check(self) -> float:
        """Largest difference (m) between C++ and the reference on the timed subset."""
        sub = np.ascontiguousarray(self.actions[: self.k_single])
        got = self.evaluator.evaluate(*self.step_args(sub))
        want = ref.reference_evaluate(*self.ref_args(sub))
        return max(float(np.max(np.abs(got[k] - want[k]))) for k in got)

    def rate(self, name: str, count: int) -> float:
        return count / statistics.median(self.times[name])


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="smoke run: small K, one repetition")
    parser.add_argument("--reps", type=int, default=None, help="repetitions (default 5, quick 1)")
    args = parser.parse_args(argv)
    quick = args.quick
    reps = args.reps if args.reps is not None else (1 if quick else 5)
    if reps < 1:
        parser.error("--reps must be >= 1")
    K = 500 if quick else 10_000

    coarse = with_access(tree_branch())
    dense = with_access(resample(tree_branch(), 10_000))
    cases = []
    for n in range(1, 5):
        cases.append(Case("6-segment", coarse, n, min(K, 10_000), 100 if quick else 300, seed=n))
        cases.append(
            Case("10^4-vertex", dense, n, 20 if quick else 100, 5 if quick else 30, seed=n)
        )
    # A curved dense centerline, C++ only (the references would take minutes).
    curved = with_access(curved_vessel(10_000))
    curved_cases = [Case("curved 10^4-vertex", curved, n, 5, 5, seed=n) for n in range(1, 5)]
    for case in cases + curved_cases:
        case.draw(K)

    print("catsim evaluator benchmark" + (" (--quick)" if quick else ""))
    print(f"machine: {os.cpu_count()} logical CPUs, {cpu_model()}")
    print(f"python {platform.python_version()}, numpy {np.__version__}")
    print(
        f"step: l = 2 cm, S = {SAMPLES} grid samples, K = {K} candidates (C++), "
        f"{reps} interleaved repetitions, median reported"
    )
    print(
        f"paths: 6-segment branch + access ({len(coarse)} vertices); "
        f"10^4-vertex resampling + access ({len(dense)} vertices)"
    )
    for case in cases + curved_cases:
        diff = case.check()
        assert diff < 1e-9, f"C++ and the reference disagree by {diff} m on {case.label} n={case.n}"
    print("check: C++ equals the reference to < 1e-9 m on every timed case")
    print()

    # Warm-up (caches, first-call costs), not timed; check() above ran the references.
    for case in cases:
        case.evaluator.evaluate(*case.step_args(case.actions))
        ref.reference_evaluate_batched(*case.ref_args(np.ascontiguousarray(case.actions[:5])))
    for _ in range(reps):
        for case in cases:
            for name, (_, run) in case.runners().items():
                t0 = time.perf_counter()
                run()
                case.times.setdefault(name, []).append(time.perf_counter() - t0)
        for case in curved_cases:
            t0 = time.perf_counter()
            case.runners()["cpp"][1]()
            case.times.setdefault("cpp", []).append(time.perf_counter() - t0)

    print(TABLE_HEADER)
    print("|---|---|---:|---:|---:|---:|---:|")
    for case in cases:
        counts = {name: count for name, (count, _) in case.runners().items()}
        cpp, bat, one = (case.rate(k, counts[k]) for k in ("cpp", "batched", "single"))
        print(
            f"| {case.label} | {case.n} | {cpp:,.0f} | {bat:,.0f} | {one:,.0f} "
            f"| {cpp / bat:,.1f}x | {cpp / one:,.1f}x |"
        )
    print()
    k_b = {c.label: c.k_batched for c in cases}
    k_s = {c.label: c.k_single for c in cases}
    print(
        "timed candidates: C++ all K; NumPy batched "
        + ", ".join(f"{label} {k}" for label, k in k_b.items())
        + "; per-cand "
        + ", ".join(f"{label} {k}" for label, k in k_s.items())
    )
    print()

    print(
        "| n | C++ 6-segment evals/s | C++ 10^4-vertex evals/s | slowdown "
        "| NumPy batched slowdown |"
    )
    print("|---|---:|---:|---:|---:|")
    slow = []
    for n in range(1, 5):
        c6, c4 = (
            next(c for c in cases if c.n == n and c.label == lab)
            for lab in ("6-segment", "10^4-vertex")
        )
        r6, r4 = c6.rate("cpp", K), c4.rate("cpp", K)
        b6, b4 = c6.rate("batched", c6.k_batched), c4.rate("batched", c4.k_batched)
        slow.append(r6 / r4)
        print(f"| {n} | {r6:,.0f} | {r4:,.0f} | {r6 / r4:.2f}x | {b6 / b4:.0f}x |")
    print()

    print("| n | C++ curved 10^4-vertex evals/s | vs 6-segment |")
    print("|---|---:|---:|")
    for case in curved_cases:
        c6 = next(c for c in cases if c.n == case.n and c.label == "6-segment")
        rc = case.rate("cpp", K)
        print(f"| {case.n} | {rc:,.0f} | {c6.rate('cpp', K) / rc:.2f}x slower |")
    print()

    coarse_cases = [c for c in cases if c.label == "6-segment"]
    vs_single = min(c.rate("cpp", K) / c.rate("single", c.k_single) for c in coarse_cases)
    vs_batched = min(c.rate("cpp", K) / c.rate("batched", c.k_batched) for c in coarse_cases)
    lines = [
        (">= 50x the per-candidate NumPy reference", vs_single, vs_single >= 50),
        (">= 50x the batched NumPy reference", vs_batched, vs_batched >= 50),
        ("<= 2x slower on 10^4 vertices (C++)", max(slow), max(slow) <= 2),
    ]
    print("targets (6-segment centerline for the ratios; worst n):")
    for text, value, met in lines:
        print(f"  {text + ':':<44} {value:.2f}x, {'met' if met else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
