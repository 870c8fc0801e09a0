"""Same numbers: today's catsim against an earlier revision, field for field.

Runs ``catsim select --tree tree_a``, ``catsim select --tree tree_b`` and ``catsim
track --scenario scenario_1 --actuators 2`` with the installed catsim and with catsim
built from ``--baseline-rev`` (in a throw-away virtual environment), then compares the
two results folders of each run: every field of ``results.json`` and every cell of the
CSV files, except times, versions, dates, the command line and file paths. Keys the
restructure renamed (``_nm`` -> ``_Nm``) are compared under their new name; fields only
the new run has (e.g. the base pose of every step) are listed, not counted as
differences. Exit status 0 when everything else is identical, 1 otherwise.

Usage (about 3 minutes on 2 cores, most of it building the baseline)::

    python benchmarks/same_numbers.py --baseline-rev 0a24afe
    python benchmarks/same_numbers.py --baseline-dir /tmp/baseline   # folders made before

A baseline folder holds ``tree_a/``, ``tree_b/`` and ``s1/`` results folders.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import re
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

RUNS = {
    "tree_a": ["select", "--tree", "tree_a", "--quiet"],
    "tree_b": ["select", "--tree", "tree_b", "--quiet"],
    "s1": ["track", "--scenario", "scenario_1", "--actuators", "2"],
}
#: Keys whose values are allowed to differ: times, dates, versions, paths, the command.
IGNORED_KEYS = {"created", "command", "versions", "source", "workers", "path"}
RENAMED_KEYS = {"moment_step_max_nm": "moment_step_max_Nm", "moment_limit_nm": "moment_limit_Nm"}


def ignored(key: str) -> bool:
    # Every time field (time_s, total_time_s, time_share_s, mean_time_s, ...).
    return key in IGNORED_KEYS or "time" in key


def normalise_key(key: str) -> str:
    return RENAMED_KEYS.get(key, key)


def compare(old: Any, new: Any, where: str = "") -> Iterator[tuple[str, str]]:
    """Yield (kind, message) for every difference; kind is 'diff' or 'added'."""
    if isinstance(old, dict) and isinstance(new, dict):
        old_n = {normalise_key(k): v for k, v in old.items()}
        new_n = {normalise_key(k): v for k, v in new.items()}
        for key in old_n:
            if ignored(key):
                continue
            if key not in new_n:
                yield "diff", f"{where}.{key}: missing in the new results"
                continue
            yield from compare(old_n[key], new_n[key], f"{where}.{key}")
        for key in new_n.keys() - old_n.keys():
            if not ignored(key):
                yield "added", f"{where}.{key}"
        return
    if isinstance(old, list) and isinstance(new, list):
        if len(old) != len(new):
            yield "diff", f"{where}: {len(old)} items before, {len(new)} now"
            return
        for i, (a, b) in enumerate(zip(old, new, strict=True)):
            yield from compare(a, b, f"{where}[{i}]")
        return
    same = old == new or (
        isinstance(old, float) and isinstance(new, float) and math.isnan(old) and math.isnan(new)
    )
    if not same:
        yield "diff", f"{where}: {old!r} before, {new!r} now"


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def compare_folders(old: Path, new: Path) -> tuple[list[str], set[str]]:
    diffs: list[str] = []
    added: set[str] = set()
    old_json = json.loads((old / "results.json").read_text())
    new_json = json.loads((new / "results.json").read_text())
    for kind, message in compare(old_json, new_json, "results.json"):
        if kind == "diff":
            diffs.append(message)
        else:  # one line per new field: tracks.1.00000.steps[3].base -> tracks.*.*.steps[].base
            message = re.sub(r"\[\d+\]", "[]", message)
            added.add(re.sub(r"(tracks)\.[^.]+\.[^.]+", r"\1.*.*", message))
    for old_csv in sorted(old.rglob("*.csv")):
        rel = old_csv.relative_to(old)
        new_csv = new / rel
        if not new_csv.exists():
            diffs.append(f"{rel}: missing in the new results")
            continue
        rows_old, rows_new = read_csv(old_csv), read_csv(new_csv)
        if len(rows_old) != len(rows_new):
            diffs.append(f"{rel}: {len(rows_old)} rows before, {len(rows_new)} now")
            continue
        for i, (a, b) in enumerate(zip(rows_old, rows_new, strict=True)):
            for kind, message in compare(a, b, f"{rel} row {i + 1}"):
                if kind == "diff":
                    diffs.append(message)
                else:  # one line per new column: plans/n2/branch_main.csv row 3.base_x_cm
                    message = re.sub(
                        r"plans/n\d+/branch_[^.]+\.csv", "plans/n*/branch_*.csv", message
                    )
                    added.add(re.sub(r"row \d+", "row *", message))
    for new_csv in sorted(new.rglob("*.csv")):
        if not (old / new_csv.relative_to(new)).exists():
            diffs.append(f"{new_csv.relative_to(new)}: only in the new results")
    return diffs, added


def run_all(catsim: list[str], out: Path, env: dict[str, str] | None = None) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for name, args in RUNS.items():
        target = out / name
        cmd = [*catsim, *args, "--out", str(target)]
        print("  $", " ".join(cmd), flush=True)
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, env=env)


def build_baseline(rev: str, work: Path) -> list[str]:
    repo = Path(__file__).resolve().parents[1]
    src = work / "src"
    subprocess.run(["git", "clone", "-q", str(repo), str(src)], check=True)
    subprocess.run(["git", "-C", str(src), "checkout", "-q", rev], check=True)
    venv = work / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)], check=True)
    py = str(venv / "bin" / "python")
    subprocess.run(
        [py, "-m", "pip", "install", "-q", "--no-build-isolation", "--no-deps", str(src)],
        check=True,
    )
    return [py, "-m", "catsim"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--baseline-rev", help="git revision to build and run as the baseline")
    group.add_argument("--baseline-dir", type=Path, help="folder with tree_a/, tree_b/, s1/")
    parser.add_argument("--work", type=Path, help="working folder (default: a temporary one)")
    parser.add_argument("--new-dir", type=Path, help="compare these folders instead of running")
    args = parser.parse_args()
    work = args.work or Path(tempfile.mkdtemp(prefix="catsim-same-numbers-"))
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    if args.baseline_dir is not None:
        base = args.baseline_dir
    else:
        print(f"baseline: building {args.baseline_rev} in {work}", flush=True)
        base = work / "base"
        run_all(build_baseline(args.baseline_rev, work), base, env)
    new = args.new_dir
    if new is None:
        print("new: the installed catsim", flush=True)
        new = work / "new"
        run_all([sys.executable, "-m", "catsim"], new)
    failed = False
    for name in RUNS:
        diffs, added = compare_folders(base / name, new / name)
        status = "identical" if not diffs else f"{len(diffs)} differences"
        print(f"{name}: {status} (times, versions, dates, paths ignored)")
        for message in diffs[:20]:
            print("   ", message)
        for message in sorted(added)[:10]:
            print("    new field:", message)
        failed |= bool(diffs)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
