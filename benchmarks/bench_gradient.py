"""The gradient-based ``slsqp`` against ``ga``, side by side in one run (issue 14 item 2),
and huge moment bounds (item 3).

Usage::

    python benchmarks/bench_gradient.py [--scenarios tree_a,tree_b,scenario_1,scenario_2,tree_a_3d]
        [--optimizers ga,slsqp] [--moment-step-max 5] [--workers 1] [--branches]

``--optimizers`` takes names or ``name:key=value;key=value`` (plugin options).

For every scenario, optimiser, moment bound and actuator count of the scenario:
branches tracked, evaluations per step (evaluations of every branch's steps over
its steps) and the wall time of the whole selection. ``--moment-step-max 5,1e6``
runs each setting with both bounds (item 3: success with 1e6 at least that with 5).

``slsqp`` is registered in this checkout's pyproject.toml; an interpreter whose
installed catsim metadata predates it gets a development entry point here (a
``*.dist-info`` folder in a temporary directory on ``sys.path``, the way
``importlib.metadata`` finds any distribution), so that the registry, and the
worker processes, find it by name.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import tempfile
import time
from importlib.metadata import entry_points
from pathlib import Path


def _register_slsqp() -> None:
    """A development entry point for ``slsqp`` when the installed metadata lacks it."""
    if any(ep.name == "slsqp" for ep in entry_points(group="catsim.optimizers")):
        return
    root = Path(tempfile.mkdtemp(prefix="catsim-slsqp-ep-"))
    info = root / "catsim_slsqp_dev-0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: catsim-slsqp-dev\nVersion: 0\n")
    (info / "entry_points.txt").write_text(
        "[catsim.optimizers]\nslsqp = catsim.optimizers.slsqp:Slsqp\n"
    )
    sys.path.append(str(root))
    os.environ["PYTHONPATH"] = os.pathsep.join(
        p for p in (os.environ.get("PYTHONPATH", ""), str(root)) if p
    )


def _spec(spec: str) -> tuple[str, dict[str, str] | None]:
    """``name`` or ``name:key=value;key=value`` (options separated by ``;``)."""
    name, _, rest = spec.partition(":")
    options = dict(kv.split("=", 1) for kv in rest.split(";") if kv)
    return name, options or None


def _children_cpu() -> float:
    """CPU seconds of finished worker processes so far (for the CPU column)."""
    import resource

    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("--scenarios", default="tree_a,tree_b,scenario_1,scenario_2,tree_a_3d")
    parser.add_argument("--optimizers", default="ga,slsqp")
    parser.add_argument(
        "--moment-step-max", default="", help="e.g. 5,1e6 (default: the scenario's)"
    )
    parser.add_argument("--actuators", default="", help="e.g. 1-4 (default: the scenario's)")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument(
        "--branches", action="store_true", help="also print each design's branch outcomes"
    )
    args = parser.parse_args()
    _register_slsqp()

    from catsim.planning.selection import select
    from catsim.scenario import load_scenario

    bounds = [float(b) for b in args.moment_step_max.split(",") if b] or [None]
    counts = None
    if args.actuators:
        lo, _, hi = args.actuators.partition("-")
        counts = tuple(range(int(lo), int(hi or lo) + 1))
    print(
        "| scenario | M_max (N·m) | optimiser | n | branches tracked | evals / step "
        "| wall (s) | CPU (s) | load |"
    )
    print("|---|---:|---|---:|---:|---:|---:|---:|---:|")
    for name in args.scenarios.split(","):
        base = load_scenario(name)
        for bound in bounds:
            scenario = base
            if bound is not None:
                tracking = dataclasses.replace(base.tracking, moment_step_max_Nm=bound)
                scenario = dataclasses.replace(base, tracking=tracking)
            m_max = scenario.tracking.moment_step_max_Nm
            for spec in args.optimizers.split(","):
                opt, options = _spec(spec)
                started = time.perf_counter()
                cpu = time.process_time() + _children_cpu()
                result = select(
                    scenario,
                    actuator_counts=counts,
                    optimizer=opt,
                    optimizer_options=options,
                    workers=args.workers,
                )
                wall = time.perf_counter() - started
                cpu = time.process_time() + _children_cpu() - cpu
                load = os.getloadavg()[0]
                for design, row in zip(result.designs, result.summary(), strict=True):
                    tracks = list(result.tracks[design].values())
                    steps = sum(len(t.steps) + (t.failure is not None) for t in tracks)
                    evals = sum(t.evaluations for t in tracks)
                    print(
                        f"| {name} | {m_max:g} | {opt} | {row.n} {row.pattern} | "
                        f"{row.branches_passed} / {row.branches_total} | "
                        f"{evals / max(steps, 1):.0f} | {wall:.1f} | {cpu:.1f} | {load:.1f} |",
                        flush=True,
                    )
                if args.branches:
                    for design, tracks in result.tracks.items():
                        passed = "".join(str(int(t.success)) for t in tracks.values())
                        print(f"<!-- {name} {spec} {design} {passed} -->", flush=True)


if __name__ == "__main__":
    main()
