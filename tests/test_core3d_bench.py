"""Smoke test of the 3D evaluator benchmark: ``--quick`` runs, checks the 3D evaluators
against the 2D one and prints its table. No timing is asserted (the machine is shared)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_evaluator3d.py"
HEADER = (
    "| centerline | n | 2D evals/s | 3D z=0 evals/s | 3D z=0 / 2D time | 3D rotated evals/s "
    "| 3D rotated / 2D time | 2D hierarchy evals/s |"
)


def test_bench_evaluator3d_quick_prints_the_table() -> None:
    done = subprocess.run(
        [sys.executable, str(BENCH), "--quick"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert HEADER in lines
    check = "check: 3D z=0 equals 2D to 1e-12 relative + 1e-16 m"
    assert any(line.startswith(check) for line in lines)
    labels = ("| 6-segment |", "| 10^4-vertex |", "| curved 10^4 |")
    assert len([line for line in lines if line.startswith(labels)]) == 12
    assert any(line.startswith("  3D z=0 (the 2D scenarios through the 3D code)") for line in lines)
