"""``catsim validate NETWORK`` (issue 11 item 6): the summary of a centerline network.

Expected numbers come from the raw files read with vtk directly (tests/network_oracle.py)
or from geometry written by the test, never from catsim's readers or tree code.
"""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import numpy as np
import pytest

from catsim import cli
from network_oracle import (
    AORTA,
    ARCH,
    expected_second_branch,
    polyline_length,
    vtk_lines_mm,
    write_vmtk_csv,
)


def run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(argv)
    return code, out.getvalue(), err.getvalue()


def test_aorta_summary_matches_the_file_read_with_vtk() -> None:
    lines, radii = vtk_lines_mm(AORTA)
    code, out, err = run(["validate", str(AORTA), "--units", "mm"])
    assert code == 0, err
    assert "2 line(s) in mm" in out
    assert "network: 2 branch(es)" in out
    # the second line takes the first one's vertices up to where it leaves it (method.md 8)
    second, second_r, _ = expected_second_branch(lines[0], radii[0], lines[1], radii[1])
    branches = [(lines[0], radii[0]), (second, second_r)]
    for k, (line, rad) in enumerate(branches):
        # cm, 4 significant digits as printed; radii printed in mm
        assert f"branch '{k}': {polyline_length(line) / 10:.4g} cm" in out
        assert f"lumen radius {rad.min():.4g}-{rad.max():.4g} mm" in out
    # the best-fit plane of the tree's vertices (each once), by an SVD written here
    every = np.unique(np.vstack([lines[0], second]), axis=0) / 10.0
    centred = every - every.mean(axis=0)
    normal = np.linalg.svd(centred)[2][-1]
    assert f"best-fit plane: {np.max(np.abs(centred @ normal)):.4g} cm" in out


def _tube(tmp_path: Path) -> Path:
    """Two lines from one inlet (mm): A along +x, 0..10 mm, radius 3 - 0.25 x mm; B shares
    A's first 5 vertices, then turns to +y for 6 mm with radius 2 mm."""
    xa = np.arange(11.0)
    a = np.column_stack([xa, np.zeros(11), np.zeros(11)])
    ra = 3.0 - 0.25 * xa
    b = np.vstack([a[:5], np.column_stack([np.full(6, 4.0), np.arange(1.0, 7.0), np.zeros(6)])])
    rb = np.concatenate([ra[:5], np.full(6, 2.0)])
    path = tmp_path / "tube.csv"
    write_vmtk_csv(path, [a, b], [ra, rb])
    return path


def test_narrow_runs_where_the_hand_calculation_says(tmp_path: Path) -> None:
    path = _tube(tmp_path)
    # catheter radius 0.1 cm = 1 mm: A's radius 3 - 0.25 x <= 1 for x >= 8 mm, i.e. the
    # vertices at 8, 9, 10 mm (0.8-1.0 cm), narrowest 0.5 mm at 1.0 cm; B (2 mm) is wide.
    code, out, err = run(["validate", str(path), "--units", "mm", "--catheter-radius", "0.1"])
    assert code == 0, err
    assert (
        "impassable for a catheter of radius 0.1 cm: 0.8-1 cm from the inlet, "
        "lumen radius down to 0.5 mm at 1 cm"
    ) in out
    assert out.count("impassable") == 1
    assert "largest distance from the best-fit plane: 0 cm" in out
    # with a 0.05 cm margin the limit is 1.5 mm: x >= 6 mm on A; B's 2 mm stays wide
    code, out, _ = run(
        ["validate", str(path), "--units", "mm", "--catheter-radius", "0.1", "--margin", "0.05"]
    )
    assert code == 0
    assert "+ margin 0.05 cm: 0.6-1 cm from the inlet" in out
    # a catheter thinner than every lumen
    code, out, _ = run(["validate", str(path), "--units", "mm", "--catheter-radius", "0.01"])
    assert code == 0
    assert "every branch is wider than a catheter of radius 0.01 cm" in out


def test_slicer_pieces_with_inlet_and_outlets() -> None:
    code, out, err = run(
        [
            "validate",
            str(ARCH),
            "--units",
            "mm",
            "--inlet",
            "(14):end",
            "--outlets",
            "LCCA,RCCA,LVA,RVA",
        ]
    )
    assert code == 0, err
    assert "network: 4 branch(es)" in out
    for name in ("LCCA", "RCCA", "LVA", "RVA"):
        assert f"branch '{name}':" in out


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ([], "a network file needs --units (mm, cm or m; imaging data are usually in mm"),
        (["--units", "mm", "--catheter-radius", "-1"], "--catheter-radius must be a positive"),
        (["--units", "mm", "--catheter-radius", "nan"], "--catheter-radius must be a positive"),
        (["--units", "mm", "--margin", "-0.1"], "--margin must be a non-negative"),
        (["--units", "mm", "--inlet", "a,b,c"], "--inlet 'a,b,c': give auto"),
        (["--units", "mm", "--outlets", "nowhere"], "nowhere"),
    ],
)
def test_bad_network_options_exit_2(tmp_path: Path, extra: list[str], message: str) -> None:
    code, out, err = run(["validate", str(_tube(tmp_path)), *extra])
    assert code == 2
    assert out == ""
    assert message in err
    assert "Traceback" not in err


def test_network_flags_on_a_scenario_are_refused() -> None:
    code, _, err = run(["validate", "tree_a", "--units", "mm"])
    assert code == 2
    assert "are for network files" in err
