"""Where the wall time of ``catsim select`` goes: a time budget per phase (issue 14).

Usage::

    python benchmarks/bench_select_phases.py --tree tree_a --reps 3
    python benchmarks/bench_select_phases.py --old /tmp/old-checkout --tree tree_a tree_b

Each run is a fresh ``python -m catsim select --tree T --quiet --out TMP`` process (the
command line's own code, ``--workers`` as given, default the CLI's), started from a
checkout's ``python/`` folder (``--old DIR``: that one and this tree's, interleaved, so
both see the same load). Inside the process the functions below are wrapped to time
them (no change to what they compute); the workers of the pool write their task
start and end times to a file, so that the timeline shows where a core idles.

Phases (seconds of wall time of the command):

- ``start``: interpreter start-up and ``import catsim.cli`` (what ``python -m catsim``
  imports before parsing);
- ``setup``: from ``main()`` until the first task runs: the scenario, the results
  folder, the selection's trackers, the root tasks, the pool's start-up (``pool``,
  from creating the pool to the first task running in a worker, is part of it);
- ``run``: the first task's start to the last task's end; of it, per worker, ``busy``
  (inside a task) and ``idle`` (not: workers x run - busy). The parent's work
  overlaps it: ``hints`` (mapped hints handed to the designs that embed another),
  ``replay`` (mapped plans replayed to keep the better of search and mapped plan:
  inside the assembler before, beside the search after), ``accept`` (the assembler;
  store, hints and keeping the better plan excluded) and ``store``
  (encoding and storing each unit: helper "output"'s);
- ``save``: ``save_selection`` (the results folder: helper "output"'s);
- ``after_run``: the last task's end to the end of ``main()`` (save included);
  ``exit``: from there to the process's exit.

Columns ending in ``_cpu`` are CPU seconds of the same phase (``busy_cpu``: of the
workers' tasks; ``cpu``: the whole command and its workers): on a loaded machine
they are the figures to compare.

A function that a checkout does not have is reported as 0.
"""

from __future__ import annotations

import argparse
import glob
import itertools
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent.parent


def _child(tree: str, out: str, workers: int | None, timeline: str, t_launch: float) -> None:
    """Run the CLI in this process with the phase timers; print one JSON line."""
    t_start = time.time()
    import functools

    import catsim.cli as cli

    t_imported = time.time()
    spent: dict[str, float] = {}

    def timed(owner: Any, name: str, label: str) -> None:
        fn = getattr(owner, name, None)
        if fn is None:
            return

        @functools.wraps(fn)
        def wrapper(*a: Any, **k: Any) -> Any:
            t, c = time.perf_counter(), time.process_time()
            try:
                return fn(*a, **k)
            finally:
                spent[label] = spent.get(label, 0.0) + time.perf_counter() - t
                cpu = label + "_cpu"
                spent[cpu] = spent.get(cpu, 0.0) + time.process_time() - c

        setattr(owner, name, wrapper)

    import catsim.io
    import catsim.planning.runners as runners
    import catsim.planning.selection as selection

    timed(selection, "_hand_hints", "hints")
    # The replay of mapped plans: per branch (before) or as a group walk (after).
    timed(selection, "mapped_plan", "replay")
    timed(selection, "mapped_plans", "replay")
    timed(selection, "_keep_better", "keep_better")
    timed(selection.Assembler, "accept", "accept_incl_store")
    assembler_init = selection.Assembler.__init__

    @functools.wraps(assembler_init)
    def assembler_wrapper(self: Any, *a: Any, **k: Any) -> None:
        assembler_init(self, *a, **k)
        on_unit = self.on_unit
        if on_unit is not None:

            def timed_unit(out: Any) -> Any:
                t = time.perf_counter()
                try:
                    return on_unit(out)
                finally:
                    spent["store"] = spent.get("store", 0.0) + time.perf_counter() - t

            self.on_unit = timed_unit

    selection.Assembler.__init__ = assembler_wrapper
    timed(catsim.io, "save_selection", "save")
    marks: dict[str, float] = {}
    new_pool = getattr(runners, "_new_pool", None)
    if new_pool is not None:

        @functools.wraps(new_pool)
        def pool_wrapper(*a: Any, **k: Any) -> Any:
            marks.setdefault("pool_created", time.time())
            return new_pool(*a, **k)

        runners._new_pool = pool_wrapper
    init = selection.SelectionRun.__init__

    @functools.wraps(init)
    def init_wrapper(self: Any, *a: Any, **k: Any) -> None:
        t = time.perf_counter()
        init(self, *a, **k)
        spent["selection_init"] = time.perf_counter() - t

    selection.SelectionRun.__init__ = init_wrapper
    # Task timeline: in the workers (forked after these wrappers are set) and, with
    # one worker, in this process.
    for name in ("_worker_task",):
        task = getattr(runners, name, None)
        if task is None:
            continue

        def make(fn: Any) -> Any:
            @functools.wraps(fn)
            def wrapper(*a: Any, **k: Any) -> Any:
                t0, c0 = time.time(), time.process_time()
                try:
                    return fn(*a, **k)
                finally:
                    cpu = time.process_time() - c0
                    with open(f"{timeline}.{os.getpid()}", "a", encoding="utf-8") as f:
                        f.write(f"{t0} {time.time()} {a[0]} {len(a[1])} {cpu}\n")

            return wrapper

        setattr(runners, name, make(task))
    run_group = runners.run_group

    parent = os.getpid()

    @functools.wraps(run_group)
    def serial_group(*a: Any, **k: Any) -> Any:
        if os.getpid() != parent:  # a worker's task, timed by _worker_task
            return run_group(*a, **k)
        t0, c0 = time.time(), time.process_time()
        try:
            return run_group(*a, **k)
        finally:
            cpu = time.process_time() - c0
            with open(f"{timeline}.serial", "a", encoding="utf-8") as f:
                f.write(f"{t0} {time.time()} {a[1]} {len(a[2])} {cpu}\n")

    runners.run_group = serial_group  # only run_serial calls it in this process
    argv = ["select", "--tree", tree, "--quiet", "--out", out]
    if workers is not None:
        argv += ["--workers", str(workers)]
    t_main = time.time()
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):
        status = cli.main(argv)
    t_end = time.time()
    import resource as res

    own = res.getrusage(res.RUSAGE_SELF)
    kids = res.getrusage(res.RUSAGE_CHILDREN)  # the pool's workers, joined by now
    print(
        json.dumps(
            {
                "status": status,
                "launch": t_launch,
                "start": t_start,
                "imported": t_imported,
                "main": t_main,
                "end": t_end,
                "spent": spent,
                "marks": marks,
                "parent_cpu": own.ru_utime + own.ru_stime,
                "workers_cpu": kids.ru_utime + kids.ru_stime,
            }
        )
    )


def _timeline(prefix: str) -> dict[str, list[tuple[float, float, int, int, float]]]:
    out: dict[str, list[tuple[float, float, int, int, float]]] = {}
    for path in glob.glob(prefix + ".*"):
        rows = []
        for line in Path(path).read_text(encoding="utf-8").splitlines():
            a, b, n, g, c = line.split()
            rows.append((float(a), float(b), int(n), int(g), float(c)))
        out[path.rsplit(".", 1)[1]] = sorted(rows)
    return out


def show_gaps(lines: dict[str, list[tuple[float, float, int, int, float]]], t0: float) -> None:
    """Print, per worker, each gap of 20 ms or more between its tasks (seconds from
    the first task's start) and the design of the task after it."""
    end = max(r[1] for rows in lines.values() for r in rows)
    for w, rows in sorted(lines.items()):
        gaps = [(0.0, rows[0][0] - t0, rows[0][2])]
        gaps += [(a[1] - t0, b[0] - a[1], b[2]) for a, b in itertools.pairwise(rows)]
        gaps.append((rows[-1][1] - t0, end - rows[-1][1], 0))
        text = ", ".join(f"{at:.2f}+{gap:.2f} (->{n})" for at, gap, n in gaps if gap >= 0.02)
        print(f"  worker {w}: {len(rows)} tasks; gaps >= 20 ms: {text or 'none'}")
        tail = ", ".join(
            f"{r[0] - t0:.2f}+{r[1] - r[0]:.2f} (n={r[2]}, {r[3]} br)" for r in rows[-3:]
        )
        print(f"    last tasks: {tail}")


def one_run(source: Path, tree: str, workers: int | None, gaps: bool = False) -> dict[str, float]:
    """One CLI run from ``source``'s sources; its phases in seconds."""
    env = {**os.environ, "PYTHONPATH": str(source / "python")}
    with tempfile.TemporaryDirectory(prefix="pool-phases-") as tmp:
        timeline = str(Path(tmp) / "timeline")
        load = os.getloadavg()[0]
        t_launch = time.time()
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        cmd = [sys.executable, str(Path(__file__).resolve()), "--child", tree]
        cmd += [str(Path(tmp) / "out"), str(workers or 0), timeline, repr(t_launch)]
        proc = subprocess.run(cmd, env=env, cwd=source, check=True, capture_output=True, text=True)
        t_exit = time.time()
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        info = json.loads(proc.stdout.strip().splitlines()[-1])
        lines = _timeline(timeline)
    spent = info["spent"]
    tasks = [r for rows in lines.values() for r in rows]
    first = min(r[0] for r in tasks)
    last = max(r[1] for r in tasks)
    if gaps:
        show_gaps(lines, first)
    busy = {w: sum(r[1] - r[0] for r in rows) for w, rows in lines.items()}
    run = last - first
    store = spent.get("store", 0.0)
    # The assembler finishes a design and opens the designs that embed it inside
    # its accept (a chained run): keeping the better plan (with the replay where it
    # runs there) and the hints are taken out of it.
    accept = spent.get("accept_incl_store", 0.0) - spent.get("keep_better", 0.0)
    accept -= spent.get("hints", 0.0)
    row = {
        "wall": t_exit - t_launch,
        "cpu": after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime,
        "busy_cpu": sum(r[4] for r in tasks),
        "parent_cpu": info["parent_cpu"],
        # Worker CPU outside the tasks: start-up, (un)pickling tasks and outcomes.
        "worker_extra_cpu": info["workers_cpu"] - sum(r[4] for r in tasks)
        if len(lines) > 1 or "serial" not in lines
        else 0.0,
        "replay_cpu": spent.get("replay_cpu", 0.0),
        "hints_cpu": spent.get("hints_cpu", 0.0),
        "save_cpu": spent.get("save_cpu", 0.0),
        "load": load,
        "start": info["imported"] - t_launch,
        "setup": first - info["main"],
        "selection_init": spent.get("selection_init", 0.0),
        "pool": first - info["marks"]["pool_created"] if "pool_created" in info["marks"] else 0.0,
        "run": run,
        "busy": sum(busy.values()),
        "idle": len(busy) * run - sum(busy.values()) if len(busy) > 1 else 0.0,
        "workers": len(busy),
        "tasks": len(tasks),
        "hints": spent.get("hints", 0.0),
        "replay": spent.get("replay", 0.0),
        "accept": accept - store,
        "store": store,
        "save": spent.get("save", 0.0),
        "after_run": info["end"] - last,
        "exit": t_exit - info["end"],
    }
    return row


COLUMNS = [
    "wall",
    "cpu",
    "start",
    "setup",
    "selection_init",
    "pool",
    "run",
    "busy",
    "busy_cpu",
    "worker_extra_cpu",
    "parent_cpu",
    "idle",
    "hints",
    "hints_cpu",
    "replay",
    "replay_cpu",
    "accept",
    "store",
    "save",
    "save_cpu",
    "after_run",
    "exit",
]


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        tree, out, workers, timeline, t_launch = sys.argv[2:7]
        _child(tree, out, int(workers) or None, timeline, float(t_launch))
        return
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("--tree", nargs="+", default=["tree_a"])
    parser.add_argument("--old", type=Path, help="a checkout to compare with")
    parser.add_argument("--reps", type=int, default=3)
    parser.add_argument("--workers", type=int, help="--workers of the command (default: its)")
    parser.add_argument("--gaps", action="store_true", help="print each worker's idle gaps")
    args = parser.parse_args()
    sources = [("new", HERE)] if args.old is None else [("old", args.old), ("new", HERE)]
    print(f"cores: {os.cpu_count()}; seconds of wall time; idle = workers x run - busy")
    print("| tree | code | rep | load | " + " | ".join(COLUMNS) + " |")
    print("|---|---|---:|---:|" + "---:|" * len(COLUMNS))
    for tree in args.tree:
        for rep in range(1, args.reps + 1):
            for label, source in sources:
                row = one_run(source, tree, args.workers, args.gaps)
                cells = " | ".join(f"{row[c]:.2f}" for c in COLUMNS)
                print(f"| {tree} | {label} | {rep} | {row['load']:.1f} | {cells} |", flush=True)


if __name__ == "__main__":
    main()
