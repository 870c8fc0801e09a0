"""catsim's tracking against a plain NumPy + ``cma`` tracking loop, side by side (issue 14).

Usage::

    python benchmarks/bench_numpy_loop.py [--branches 4] [--counts 2,3] [--tree tree_a]
        [--optimizers ga,slsqp]

The baseline is what a researcher writes without catsim: the step of method.md
section 3 solved by CMA-ES (``cma``, the library's ask/tell loop, constraints as a
penalty) on the NumPy reference evaluator (:mod:`catsim.testing.reference`,
vectorised over each population, written from method.md independently of the
core). Everything else is plain NumPy: the extended path, the targets, the bounds,
the base update. It is run on the same branches with the same catheter as
``catsim``'s tracker (the scenario's default optimiser, one process), and the table
gives per branch: success, steps, evaluations per step and seconds, and the speed
ratio. Both loops run in this one process, one after the other, branch by branch,
so that machine noise hits both alike.
"""

from __future__ import annotations

import argparse
import math
import os
import time

import cma
import numpy as np

from catsim.model.catheter import Catheter
from catsim.model.centerline import Centerline
from catsim.optimizers import resolve_optimizer
from catsim.planning.tracking import Tracker
from catsim.scenario import load_scenario
from catsim.testing.reference import reference_base_after, reference_evaluate_batched

PENALTY = 1e3  # per cm of a broken limit: any feasible candidate beats an infeasible one


def numpy_track(points_cm, catheter, settings, seed, max_evals_per_step=3000):
    """Track one branch with NumPy + cma; returns (success, steps, evaluations)."""
    cm = 0.01
    pts = np.asarray(points_cm, dtype=np.float64) * cm
    lengths = np.full(catheter.n_actuators, catheter.length * cm / catheter.n_actuators)
    ei = catheter.youngs_modulus * math.pi * (catheter.radius * cm) ** 4 / 4.0
    t0 = (pts[1] - pts[0]) / np.linalg.norm(pts[1] - pts[0])
    access = catheter.length * cm
    path = np.vstack([pts[0] - access * t0, pts])
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    total = float(seg.sum())
    spacing = settings.spacing_cm * cm
    targets = list(np.arange(1, math.floor(total / spacing + 1e-9) + 1) * spacing)
    if not targets or total - targets[-1] > 1e-12:
        targets.append(total)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    samples = (np.arange(settings.body_samples) + 0.5) * access / settings.body_samples
    n = catheter.n_actuators
    moments, depth = np.zeros(n), 0.0
    base, heading = path[0].copy(), math.atan2(t0[1], t0[0])
    tip_th, body_th = settings.tip_threshold_cm * cm, settings.body_threshold_cm * cm
    m_max = settings.moment_step_max_Nm
    evaluations = 0
    rng = np.random.default_rng(seed)
    for step, s_target in enumerate(targets):
        k = min(np.searchsorted(cum, s_target) - 1, len(seg) - 1)
        q = pts[k] + (s_target - cum[k]) / seg[k] * (pts[k + 1] - pts[k])
        target_arc = access + s_target
        lo = np.concatenate([np.minimum(-m_max, -np.abs(moments)), [0.0]])
        hi = np.concatenate([np.maximum(m_max, np.abs(moments)), [0.0]])
        tip_now = _tip(lengths, ei, moments, base, heading)
        d_tn = float(np.linalg.norm(q - tip_now))
        lo[n], hi[n] = 0.5 * d_tn, max(2.0 * d_tn, 0.5 * d_tn + 1e-12)

        def penalised(u, moments=moments, depth=depth, base=base, heading=heading, ta=target_arc):
            r = reference_evaluate_batched(
                lengths, ei, path, moments, depth, base, heading, ta, samples, u,
                settings.gamma,
            )  # fmt: skip
            excess = np.maximum(r["d_tip"] - tip_th, 0) + np.maximum(r["d_body_max"] - body_th, 0)
            return r["objective"] + PENALTY * excess, r

        es = cma.CMAEvolutionStrategy(
            np.full(n + 1, 0.5),
            0.3,
            {"bounds": [0, 1], "seed": int(rng.integers(1, 2**31)), "verbose": -9,
             "maxfevals": max_evals_per_step, "tolfun": 1e-11},
        )  # fmt: skip
        best_u, best_f, feasible = None, math.inf, False
        while not es.stop():
            z = np.asarray(es.ask())
            u = lo + z * (hi - lo)
            f, r = penalised(u)
            evaluations += len(u)
            es.tell(list(z), f.tolist())
            i = int(np.argmin(f))
            if f[i] < best_f:
                best_f, best_u = float(f[i]), u[i]
                feasible = r["d_tip"][i] <= tip_th and r["d_body_max"][i] <= body_th
        if not feasible:
            return False, step, evaluations
        moments = moments + best_u[:n]
        base, heading = reference_base_after(path, depth, base, heading, best_u[n], target_arc)
        depth += best_u[n]
    return True, len(targets), evaluations


def _tip(lengths, ei, moments, base, heading):
    """Tip of the arc chain (method.md section 1, sinc form), m."""
    p, th = np.array(base, dtype=np.float64), float(heading)
    for length, m in zip(lengths, moments, strict=True):
        kappa = m / ei
        half = 0.5 * kappa * length
        chord = length * (np.sinc(half / np.pi))
        p = p + chord * np.array([math.cos(th + half), math.sin(th + half)])
        th += kappa * length
    return p


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("--tree", default="tree_a")
    parser.add_argument("--branches", type=int, default=4, help="every k-th branch, this many")
    parser.add_argument("--counts", default="2,3")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--optimizers", default="", help="catsim optimisers, e.g. ga,slsqp (default the scenario's)"
    )
    args = parser.parse_args()
    scenario = load_scenario(args.tree)
    all_branches = scenario.vessel.branches
    stride = max(1, len(all_branches) // args.branches)
    branches = all_branches[::stride][: args.branches]
    names = [o for o in args.optimizers.split(",") if o] or [scenario.optimizer.name]
    own = dict(scenario.optimizer.options)
    choices = [resolve_optimizer(o, own if o == scenario.optimizer.name else {}) for o in names]
    print(f"{args.tree}: branches {', '.join(b.id for b in branches)}; catsim optimisers {names}")
    print(
        "| n | branch | catsim optimiser | catsim ok | catsim steps | catsim evals/step "
        "| catsim s (CPU s) | numpy+cma ok | numpy+cma steps | numpy+cma evals/step "
        "| numpy+cma s (CPU s) | ratio wall (CPU) | load |"
    )
    print("|---:|---|---|---|---:|---:|---:|---|---:|---:|---:|---:|---:|")
    for n in (int(c) for c in args.counts.split(",")):
        catheter = Catheter.from_spec(scenario.catheter, n)
        for b in branches:
            centerline = Centerline(b.points)
            # Both loops branch by branch in this one process: noise hits them alike.
            t, c = time.perf_counter(), time.process_time()
            ok, steps, evals = numpy_track(b.points, catheter, scenario.tracking, args.seed)
            t_np, c_np = time.perf_counter() - t, time.process_time() - c
            for choice in choices:
                tracker = Tracker(
                    centerline, catheter, scenario.tracking, choice.create(), args.seed, None, b.id
                )
                t, c = time.perf_counter(), time.process_time()
                result = tracker.track()
                t_cat, c_cat = time.perf_counter() - t, time.process_time() - c
                cat_steps = max(result.steps_completed + (result.failure is not None), 1)
                print(
                    f"| {n} | {b.id} | {choice.name} | {result.success} | {result.steps_completed} "
                    f"| {result.evaluations / cat_steps:.0f} | {t_cat:.3f} ({c_cat:.3f}) "
                    f"| {ok} | {steps} | {evals / max(steps, 1):.0f} | {t_np:.2f} ({c_np:.2f}) "
                    f"| {t_np / t_cat:.0f}x ({c_np / c_cat:.0f}x) | {os.getloadavg()[0]:.1f} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
