"""Figures from results folders: tree, catheter shapes, plan, animation."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.figure import Figure
from PIL import Image

from catsim import plotting
from catsim.io import RunResults, load_results, save_selection, save_track
from catsim.model.catheter import Catheter
from catsim.model.centerline import Centerline
from catsim.optimizers import create_optimizer
from catsim.planning.selection import select
from catsim.planning.tracking import StepRecord, TrackResult, track
from catsim.scenario import load_scenario

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _raw(results: RunResults) -> dict[str, Any]:
    """The results.json a figure was drawn from, as plain JSON (for expected values)."""
    return json.loads((results.folder / "results.json").read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def data(
    small_tree_file: Callable[..., Path], tmp_path_factory: pytest.TempPathFactory
) -> RunResults:
    path = small_tree_file(base_motion="rail")
    out = save_selection(select(load_scenario(path), workers=1), tmp_path_factory.mktemp("plot"))
    return load_results(out)


@pytest.fixture(scope="module")
def raw(data: RunResults) -> dict[str, Any]:
    return _raw(data)


@pytest.fixture(scope="module")
def straight(
    small_tree_file: Callable[..., Path], tmp_path_factory: pytest.TempPathFactory
) -> RunResults:
    """One trajectory with the paper's straight base motion (P 8)."""
    d = tmp_path_factory.mktemp("straight")
    sc = load_scenario(small_tree_file(base_motion="straight"))
    branch = sc.vessel.branch("11")
    spec = sc.catheter
    cat = Catheter(
        spec.length_cm, spec.radius_cm, spec.youngs_modulus_pa, section_lengths=spec.sections_for(2)
    )
    result = track(
        Centerline(branch.points),
        cat,
        sc.tracking,
        create_optimizer("cobyla", {"random_starts": 2}),
        seed=1,
        branch="11",
    )
    assert result.steps, "the straight-motion trajectory must complete some steps"
    out = save_track(
        result,
        sc,
        d / "run",
        optimizer="cobyla",
        optimizer_options={"random_starts": 2},
        seed=1,
        wall_time_s=0.0,
    )
    return load_results(out)


def _check_files(paths: list[Path]) -> None:
    for p in paths:
        assert p.is_file() and p.stat().st_size > 1000, p
        head = p.read_bytes()[:400]
        if p.suffix == ".png":
            assert head.startswith(PNG_MAGIC)
        elif p.suffix == ".svg":
            assert b"<svg" in head


def test_first_success_by_hand(data: RunResults, raw: dict[str, Any]) -> None:
    expected = {}
    for b in raw["branch_ids"]:
        ok = [
            int(n)
            for n in sorted(raw["tracks"], key=int)
            if raw["tracks"][n][b]["failure"] is None
            and len(raw["tracks"][n][b]["steps"]) == raw["tracks"][n][b]["n_targets"]
        ]
        expected[b] = ok[0] if ok else None
    assert plotting.first_success(data) == expected
    assert set(expected.values()) == {1, 2}  # this tree needs two actuators somewhere


def test_tree_figure(data: RunResults, tmp_path: Path) -> None:
    fig = plotting.plot_tree(data)
    assert isinstance(fig, Figure)
    (ax,) = fig.axes
    assert ax.get_xlabel() == "x (cm)" and ax.get_ylabel() == "y (cm)"
    assert ax.get_aspect() == 1.0
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    first = plotting.first_success(data)
    n1 = sum(v == 1 for v in first.values())
    assert f"1 actuator ({n1})" in labels
    assert "none up to n = 2 (0)" in labels
    _check_files(plotting.save_figure(fig, tmp_path / "tree"))


def test_geometry_reproduces_recorded_tips_rail(data: RunResults, raw: dict[str, Any]) -> None:
    # The shapes drawn from the recorded moments and base poses must end at the
    # tips the tracker recorded.
    for n, branch in ((1, "00"), (2, "01"), (2, "11")):
        geo = plotting.trajectory_geometry(data, n, branch)
        recorded = np.array([s["tip"] for s in raw["tracks"][str(n)][branch]["steps"]])
        np.testing.assert_allclose([s[-1] for s in geo.shapes[1:]], recorded, atol=1e-9)
        np.testing.assert_allclose(geo.tips[1:], recorded, atol=1e-9)
        # Rail motion: the base is the extended path point at the depth, here on
        # the straight access segment (0, d - 2) while d < 2 cm.
        for s, base in zip(raw["tracks"][str(n)][branch]["steps"], geo.bases[1:], strict=True):
            if s["depth"] < 2.0:
                np.testing.assert_allclose(base, [0.0, s["depth"] - 2.0], atol=1e-12)
        # Initial state: straight in the access vessel, tip at the vessel start (0, 0).
        np.testing.assert_allclose(geo.tips[0], [0.0, 0.0], atol=1e-12)
        np.testing.assert_allclose(geo.bases[0], [0.0, -2.0], atol=1e-12)
        assert len(geo.shapes) == len(recorded) + 1


def test_geometry_reproduces_recorded_tips_straight(straight: RunResults) -> None:
    geo = plotting.trajectory_geometry(straight, 2, "11")
    steps = _raw(straight)["tracks"]["2"]["11"]["steps"]
    recorded = np.array([s["tip"] for s in steps])
    np.testing.assert_allclose([s[-1] for s in geo.shapes[1:]], recorded, atol=1e-9)
    np.testing.assert_allclose(geo.tips[1:], recorded, atol=1e-9)
    # Straight motion moves the base along the previous heading by the insertion step.
    for k, s in enumerate(steps):
        h = geo.headings[k]
        step = geo.bases[k] + s["insertion_step"] * np.array([math.cos(h), math.sin(h)])
        np.testing.assert_allclose(geo.bases[k + 1], step, atol=1e-12)


@pytest.mark.parametrize(("n", "branch"), [(1, "00"), (2, "11")])
def test_shapes_and_plan_figures(data: RunResults, tmp_path: Path, n: int, branch: str) -> None:
    fig = plotting.plot_shapes(data, n, branch, every=2)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "x (cm)" and ax.get_aspect() == 1.0
    assert "step" in fig.axes[1].get_ylabel()  # the colour bar
    _check_files(plotting.save_figure(fig, tmp_path / f"shapes_{n}_{branch}"))

    fig = plotting.plot_plan(data, n, branch)
    ax_m, ax_d, ax_e, ax_s = fig.axes
    assert ax_m.get_ylabel() == "moment (N·m)"
    assert ax_d.get_ylabel() == "insertion depth d (cm)"
    assert ax_s.get_ylabel() == "insertion step Δd (cm)"
    assert ax_e.get_ylabel() == "distance (cm)" and ax_e.get_xlabel() == "step"
    # Threshold lines at the scenario's values.
    horizontal = {
        round(line.get_ydata()[0], 12)
        for line in ax_e.get_lines()
        if len(set(line.get_ydata())) == 1 and len(line.get_ydata()) == 2
    }
    assert {0.1, 0.2} <= horizontal
    assert len(ax_m.get_legend().get_texts()) == n
    _check_files(plotting.save_figure(fig, tmp_path / f"plan_{n}_{branch}"))


def test_plan_figure_marks_failure(data: RunResults, raw: dict[str, Any]) -> None:
    t = raw["tracks"]["1"]["00"]
    assert t["failure"] is not None
    fig = plotting.plot_plan(data, 1, "00")
    labels = [x.get_text() for x in fig.axes[2].get_legend().get_texts()]
    assert f"best found at failing step {t['failure']['step']}" in labels


def test_animation_gif(data: RunResults, raw: dict[str, Any], tmp_path: Path) -> None:
    path = plotting.animate_branch(data, 2, "01", tmp_path / "a.gif", fps=4)
    steps = len(raw["tracks"]["2"]["01"]["steps"])
    with Image.open(path) as im:
        assert im.format == "GIF"
        assert im.n_frames == steps + 1  # initial state + one frame per step


def test_make_figures(data: RunResults, tmp_path: Path) -> None:
    written = plotting.make_figures(data, tmp_path / "figs", n=2, branch="10", animate="10")
    names = sorted(p.name for p in written)
    assert names == [
        "animation_n2_10.gif",
        "plan_n2_10.png",
        "plan_n2_10.svg",
        "shapes_n2_10.png",
        "shapes_n2_10.svg",
        "tree.png",
        "tree.svg",
    ]
    _check_files([p for p in written if p.suffix != ".gif"])


def test_tree_figure_of_a_track_run(straight: RunResults) -> None:
    # A track run stores one branch of the tree: the others are drawn as not tracked.
    fig = plotting.plot_tree(straight)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "not tracked" in labels
    assert "2 actuators (1)" in labels or "none up to n = 2 (1)" in labels


def test_single_centerline_figures(tmp_path: Path) -> None:
    # A pieces vessel (one branch "main") and a hand-made two-step plan with zero
    # moments: the catheter stays straight, its tip on the straight first piece.
    path = tmp_path / "line.toml"
    path.write_text(
        "[catheter]\nlength_cm = 2.0\nradius_cm = 0.4\nyoungs_modulus_pa = 1e8\n"
        '[vessel]\npieces = ["line 3", "arc 2 +90"]\n'
        "[tracking]\ntip_threshold_cm = 0.1\nbody_threshold_cm = 0.2\n"
        "moment_step_max_Nm = 1.0\nspacing_cm = 0.5\n",
        encoding="utf-8",
    )
    sc = load_scenario(path)
    steps = [
        StepRecord(
            step=k,
            target_arc=0.5 * k,
            target=(0.0, 0.5 * k),
            moments=(0.0,),
            moment_change=(0.0,),
            insertion_step=0.5,
            depth=0.5 * k,
            tip=(0.0, 0.5 * k),
            tip_heading=math.pi / 2,
            d_tip=0.0,
            d_body_mean=0.0,
            d_body_max=0.0,
            objective=0.0,
            evaluations=1,
            time_s=0.01,
        )
        for k in (1, 2)
    ]
    result = TrackResult("main", 1, 10, steps)
    data = load_results(
        save_track(
            result,
            sc,
            tmp_path / "run",
            optimizer="cobyla",
            optimizer_options={},
            seed=0,
            wall_time_s=0.0,
            complete=False,
        )
    )
    geo = plotting.trajectory_geometry(data, 1, "main")
    # By hand: base at depth d on the access path is (0, d - 2); the tip is 2 cm ahead.
    np.testing.assert_allclose(geo.bases, [[0, -2], [0, -1.5], [0, -1]], atol=1e-12)
    np.testing.assert_allclose(geo.tips, [[0, 0], [0, 0.5], [0, 1]], atol=1e-12)
    written = plotting.make_figures(data, tmp_path / "figs", n=1, branch="main")
    _check_files(written)
    labels = [t.get_text() for t in plotting.plot_tree(data).axes[0].get_legend().get_texts()]
    assert "none up to n = 1 (1)" in labels


def test_bad_every(data: RunResults) -> None:
    with pytest.raises(ValueError, match="every must be >= 1"):
        plotting.plot_shapes(data, 2, "00", every=0)
