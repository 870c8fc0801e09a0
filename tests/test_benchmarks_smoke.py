"""Smoke test of the evaluator benchmark: ``--quick`` runs and prints its tables.

No timing is asserted (the machine is shared); only that the script runs to the
end, checks C++ against the reference, and prints the table it documents.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_evaluator.py"
HEADER = (
    "| centerline | n | C++ evals/s | NumPy batched evals/s | NumPy per-cand evals/s "
    "| C++ / batched | C++ / per-cand |"
)


def test_bench_evaluator_quick_prints_the_table():
    done = subprocess.run(
        [sys.executable, str(BENCH), "--quick"],
        capture_output=True,
        text=True,
        timeout=180,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert HEADER in lines
    assert "check: C++ equals the reference to < 1e-9 m on every timed case" in lines
    # One row per (centerline, n): 2 centerlines x n = 1..4.
    rows = [line for line in lines if line.startswith(("| 6-segment |", "| 10^4-vertex |"))]
    assert len(rows) == 8
    assert any(line.startswith("  <= 2x slower on 10^4 vertices (C++):") for line in lines)


def test_bench_evaluator_rejects_bad_repetitions():
    done = subprocess.run(
        [sys.executable, str(BENCH), "--quick", "--reps", "0"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert done.returncode == 2
    assert "--reps must be >= 1" in done.stderr
