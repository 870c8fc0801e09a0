"""Lumen walls and the impassable mark on a real 2D run whose centerline carries radii."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from catsim import plotting
from catsim.cli import main
from catsim.io import RunResults, load_results

TUBE = """\
description = "straight tube narrowing below the catheter radius"
seed = 1
[catheter]
length_cm = 2.0
radius_cm = 0.4
youngs_modulus_pa = 1.0e8
actuator_count_min = 1
actuator_count_max = 1
[vessel]
points_cm = [[0.0, 0.0], [0.0, 1.0], [0.0, 2.0], [0.0, 3.0]]
radius_cm = [0.6, 0.5, 0.45, 0.3]
[tracking]
tip_threshold_cm = 0.1
body_threshold_cm = 0.2
moment_step_max_Nm = 5.0
spacing_cm = 0.5
body_samples = 10
clearance = "fixed"  # tracked with the fixed threshold: with "lumen" it is impassable
[optimizer]
name = "cobyla"
options = {random_starts = 1}
"""
RADIUS = np.array([0.6, 0.5, 0.45, 0.3])
Y = np.array([0.0, 1.0, 2.0, 3.0])


@pytest.fixture(scope="module")
def tube(tmp_path_factory: pytest.TempPathFactory) -> RunResults:
    d = tmp_path_factory.mktemp("tube")
    (d / "tube.toml").write_text(TUBE, encoding="utf-8")
    assert main(["select", "--tree", str(d / "tube.toml"), "--out", str(d / "run"), "--quiet"]) == 0
    return load_results(d / "run")


def _lines(ax: object) -> list[np.ndarray]:
    return [np.column_stack(ln.get_data()).astype(float) for ln in ax.get_lines()]  # type: ignore[attr-defined]


def test_geometry_reads_the_radii(tube: RunResults) -> None:
    geo = plotting.trajectory_geometry(tube, 1, "main")
    np.testing.assert_array_equal(geo.radius, RADIUS)
    np.testing.assert_array_equal(geo.narrow, [False, False, False, True])  # 0.3 <= 0.4 cm
    np.testing.assert_array_equal(geo.impassable_point, [0.0, 3.0])


def test_shapes_figure_draws_both_walls(tube: RunResults, tmp_path: Path) -> None:
    fig = plotting.plot_shapes(tube, 1, "main")
    ax = fig.axes[0]
    drawn = _lines(ax)
    # A centerline along +y: its left normal is -x, so the walls are x = -r and x = +r.
    for side in (-1.0, 1.0):
        wall = np.column_stack([side * RADIUS, Y])
        assert any(p.shape == wall.shape and np.allclose(p, wall, atol=1e-12) for p in drawn)
    assert any(p.shape == (1, 2) and np.allclose(p, [[0.0, 3.0]]) for p in drawn)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "lumen wall" in labels
    assert "impassable: lumen 0.3 cm ≤ catheter 0.4 cm" in labels
    plotting.save_figure(fig, tmp_path / "shapes", formats=("png",))


def test_tree_figure_draws_walls_and_the_narrowest_point(tube: RunResults) -> None:
    fig = plotting.plot_tree(tube)
    (ax,) = fig.axes
    drawn = _lines(ax)
    wall = np.column_stack([-RADIUS, Y])
    assert any(p.shape == wall.shape and np.allclose(p, wall, atol=1e-12) for p in drawn)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "lumen wall" in labels
    assert "impassable (1): lumen ≤ catheter radius\nnarrowest 0.3 cm on main" in labels
