"""The output side of ``catsim select`` (issue 14): saving a results folder and the
store's per-unit puts, old code against this tree, side by side.

A stored run is made once per tree (``catsim select --tree T --quiet`` with this
tree). Then, alternating old and new ``--reps`` times, a child process with that side's
``python/`` on PYTHONPATH replays the stored run (``select(..., finished=...)``: the
same :class:`SelectionResult` a run ends with, its shared step records included) and
times

- ``save``: :func:`catsim.io.folder.save_selection` into a fresh folder (the JSON,
  ``summary.csv``, ``branches.csv`` and every plan CSV), best of ``--saves``;
- ``put``: every unit of the run encoded and put into a fresh store, one put each, as
  ``catsim select`` does (per unit, in ms: encoding and the SQLite commit, whose
  ``synchronous=FULL`` syncs the write-ahead log), and the encoding alone.

Afterwards the folders written by the two sides are compared, every key of
``results.json`` parsed and every CSV file byte for byte (or cell for cell where bytes
differ): the stored run's own ``results.json`` read back and saved again by each side
(the same :class:`RunResults`: must be identical), and the two replays (identical
apart from times, dates and paths: each replay measures its own time shares).

Usage::

    python benchmarks/bench_output.py --old-rev 9fe8d32          # git archive of a revision
    python benchmarks/bench_output.py --old /tmp/old-checkout    # a folder with python/
    python benchmarks/bench_output.py --old-rev 9fe8d32 --trees tree_a --reps 5
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent.parent
#: Keys of results.json the two sides may differ in: when the replay ran, and how long.
DIFFERING = ("created", "wall_time_s")


def child(tree: str, store: Path, out: Path, saves: int) -> dict[str, Any]:
    """Replay the stored run, time its saves and puts (runs in the side's process)."""
    from catsim.io import run_units
    from catsim.io.folder import load_results, save_results, save_selection
    from catsim.io.run_units import decode_outcome, encode_outcome
    from catsim.io.store import RunStore
    from catsim.planning.selection import select
    from catsim.scenario import load_scenario

    with RunStore.open(store) as st:
        header = st.header
        finished = {k: decode_outcome(v) for k, v in st.units("group").items()}
    result = select(load_scenario(tree), workers=1, finished=finished)
    times = []
    for i in range(saves):
        folder = out if i == 0 else out.with_name(f"{out.name}-{i}")
        started = time.perf_counter()
        save_selection(result, folder)
        times.append(time.perf_counter() - started)
        if i:
            shutil.rmtree(folder)
    # The same RunResults saved by both sides: the run's own results.json read back.
    save_results(load_results(store), out.with_name(out.name + "-check"))
    units = list(finished.values())
    # As `catsim select` stores a unit: encode_outcome_text + put_text where they exist.
    text = getattr(run_units, "encode_outcome_text", None)
    if text is None:
        from catsim.io.store import _dumps

        def encode(unit: Any) -> str:
            return _dumps(encode_outcome(unit))
    else:
        encode = text
    started = time.perf_counter()
    for unit in units:
        encode(unit)
    encoding = time.perf_counter() - started
    with tempfile.TemporaryDirectory(prefix="output-bench-store-", dir=out.parent) as tmp:
        db = RunStore.create(tmp, header)
        started = time.perf_counter()
        for unit in units:
            if text is None:
                db.put("group", unit.key, encode_outcome(unit))
            else:
                db.put_text("group", unit.key, text(unit))
        put = time.perf_counter() - started
        db.close()
    return {
        "save": min(times),
        "put_ms": 1e3 * put / len(units),
        "encode_ms": 1e3 * encoding / len(units),
        "units": len(units),
    }


def run_child(side: Path, tree: str, store: Path, out: Path, saves: int) -> dict[str, Any]:
    env = {**os.environ, "PYTHONPATH": str(side / "python")}
    cmd = [sys.executable, __file__, "--child", tree, str(store), str(out), str(saves)]
    done = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def _without(value: Any, ignored: Any) -> Any:
    """``value`` with the keys for which ``ignored(key)`` holds removed, at any depth."""
    if isinstance(value, dict):
        return {k: _without(v, ignored) for k, v in value.items() if not ignored(k)}
    if isinstance(value, list):
        return [_without(v, ignored) for v in value]
    return value


def _csv_cells(path: Path, ignored: Any) -> list[list[str]]:
    with path.open(newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    keep = [i for i, name in enumerate(rows[0]) if not ignored(name)] if rows else []
    return [[row[i] for i in keep] for row in rows]


def same_content(old: Path, new: Path, ignored: Any = lambda key: False) -> str:
    """'identical' or what differs between two results folders; keys and CSV columns
    for which ``ignored(name)`` holds are left out (every CSV file is otherwise
    compared byte for byte)."""
    read = (old / "results.json").read_text, (new / "results.json").read_text
    a, b = (_without(json.loads(r(encoding="utf-8")), ignored) for r in read)
    problems = [f"results.json key {k!r}" for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
    files_a = sorted(p.relative_to(old) for p in old.rglob("*.csv"))
    files_b = sorted(p.relative_to(new) for p in new.rglob("*.csv"))
    if files_a != files_b:
        problems.append(f"CSV files: {len(files_a)} old, {len(files_b)} new")
    differing = [
        p
        for p in files_a
        if p in files_b
        and (old / p).read_bytes() != (new / p).read_bytes()
        and _csv_cells(old / p, ignored) != _csv_cells(new / p, ignored)
    ]
    if differing:
        problems.append(f"{len(differing)} CSV files differ, e.g. {differing[0]}")
    return "; ".join(problems) or f"identical ({len(files_a)} CSV files)"


def _replay_key(key: str) -> bool:
    """Keys two replays of one stored run differ in: when and where they ran, how long
    they took (a replay measures its own time shares)."""
    return key in ("created", "source") or "time" in key


def main() -> int:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        tree, store, out, saves = sys.argv[2:6]
        print(json.dumps(child(tree, Path(store), Path(out), int(saves))))
        return 0
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--old", type=Path, help="a folder with the old code's python/")
    group.add_argument("--old-rev", help="a git revision of this repository (git archive)")
    parser.add_argument("--trees", nargs="+", default=["tree_a", "tree_b"])
    parser.add_argument("--reps", type=int, default=3, help="alternating old/new children")
    parser.add_argument("--saves", type=int, default=3, help="saves per child (best taken)")
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="output-bench-"))
    old = args.old
    if old is None:  # the revision's python/ with this tree's compiled core
        old = work / "old"
        old.mkdir()
        archive = subprocess.run(
            ["git", "-C", str(HERE), "archive", args.old_rev, "python", "scenarios"],
            check=True,
            capture_output=True,
        ).stdout
        subprocess.run(["tar", "-x", "-C", str(old)], input=archive, check=True)
        for so in (HERE / "python" / "catsim").glob("_core*.so"):
            shutil.copy(so, old / "python" / "catsim")
    print(f"old: {args.old_rev or old}, new: {HERE}; load {os.getloadavg()[0]:.2f}")
    print(
        "| tree | units | save old (s) | new (s) | ratio "
        "| put old (ms/unit) | new | ratio | of which encoding old | new |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for tree in args.trees:
        store = work / f"{tree}-run"
        env = {**os.environ, "PYTHONPATH": str(HERE / "python")}
        subprocess.run(
            [
                sys.executable,
                "-m",
                "catsim",
                "select",
                "--tree",
                tree,
                "--quiet",
                "--out",
                str(store),
            ],
            env=env,
            check=True,
            capture_output=True,
        )
        got: dict[str, list[dict[str, Any]]] = {"old": [], "new": []}
        for rep in range(args.reps):
            for label, side in (("old", old), ("new", HERE)):
                out = work / f"{tree}-{label}-{rep}"
                got[label].append(run_child(side, tree, store, out, args.saves))
        med = {
            label: {
                k: statistics.median(r[k] for r in rows) for k in ("save", "put_ms", "encode_ms")
            }
            for label, rows in got.items()
        }
        o, n = med["old"], med["new"]
        print(
            f"| {tree} | {got['new'][0]['units']} | {o['save']:.3f} | {n['save']:.3f} | "
            f"{o['save'] / n['save']:.1f}x | {o['put_ms']:.2f} | {n['put_ms']:.2f} | "
            f"{o['put_ms'] / n['put_ms']:.1f}x | {o['encode_ms']:.2f} | {n['encode_ms']:.2f} |"
        )
        old_0, new_0 = work / f"{tree}-old-0", work / f"{tree}-new-0"
        check = same_content(
            old_0.with_name(old_0.name + "-check"), new_0.with_name(new_0.name + "-check")
        )
        print(f"  {tree}, the stored results.json saved again by each side: {check}")
        replay = same_content(old_0, new_0, _replay_key)
        print(f"  {tree}, the replayed runs (times, dates, paths aside): {replay}")
    print(f"load {os.getloadavg()[0]:.2f}; folders in {work}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
