"""The figures and the page of a real 3D run: a twisted tree (twist_deg = 90), base roll,
planar and helical designs."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from catsim import plotting
from catsim.cli import main
from catsim.io import RunResults, load_results
from catsim.plotting.html import page_data


def _twisted(text: str) -> str:
    return (
        text.replace("root_length_cm = 1.0", "root_length_cm = 1.0\ntwist_deg = 90.0")
        .replace("[tracking]", "[tracking]\nroll = true")
        .replace(
            "actuator_count_max = 2",
            'actuator_count_max = 2\nbending_patterns = ["planar", "helical"]',
        )
    )


@pytest.fixture(scope="module")
def run(
    small_tree_file: Callable[..., Path], tmp_path_factory: pytest.TempPathFactory
) -> tuple[RunResults, dict[str, Any]]:
    out = tmp_path_factory.mktemp("run3d") / "run"
    path = small_tree_file(name="twisted", edit=_twisted)
    # 3: no design tracks every branch of this sharp little tree (the figures need none)
    assert main(["select", "--tree", str(path), "--out", str(out), "--quiet"]) in (0, 3)
    raw = json.loads((out / "results.json").read_text(encoding="utf-8"))
    return load_results(out), raw


def test_shapes_end_at_the_recorded_3d_tips(run: tuple[RunResults, dict[str, Any]]) -> None:
    data, raw = run
    assert set(raw["tracks"]) == {"1", "1/helical", "2", "2/helical"}
    rolled = 0
    for key, tracks in data.tracks.items():
        for branch, track in tracks.items():
            steps = raw["tracks"][str(key)][branch]["steps"]
            geo = plotting.trajectory_geometry(data, int(key), branch, track=track)
            assert geo.dim == 3 and geo.frames is not None
            if not steps:
                continue
            recorded = np.array([s["tip"] for s in steps])
            assert recorded.shape[1] == 3
            np.testing.assert_allclose([s[-1] for s in geo.shapes[1:]], recorded, atol=1e-9)
            frames = np.array([s["base_frame"] for s in steps]).reshape(-1, 3, 3)
            np.testing.assert_allclose(geo.frames[1:], frames, atol=0)
            rolled += any(abs(s["roll_deg"]) > 1.0 for s in steps)
    assert rolled, "some plan of a twisted tree rolls its base"


def test_3d_figures_and_page(run: tuple[RunResults, dict[str, Any]], tmp_path: Path) -> None:
    data, raw = run
    written = plotting.make_figures(data, tmp_path, n=2, branch="11", animate="11")
    assert {p.suffix for p in written} == {".png", ".svg", ".gif"}
    fig = plotting.plot_shapes(data, 2, "11")
    assert sum(ax.name == "3d" for ax in fig.axes) == 1
    assert [ax.get_title() for ax in fig.axes if ax.name != "3d"][:3] == [
        "x-y projection",
        "x-z projection",
        "y-z projection",
    ]
    out = tmp_path / "page.html"
    assert main(["plot", str(data.folder), "--html", str(out)]) == 0
    content = page_data(data)
    assert content["dim"] == 3
    assert [d["key"] for d in content["designs"]] == ["1", "1/helical", "2", "2/helical"]
    assert [d["label"] for d in content["designs"]][-1] == "2 actuators, helical"
    for key in ("2/helical|11", "2|11"):
        steps = content["trajectories"][key]["steps"]
        rec = raw["tracks"][key.split("|")[0]]["11"]["steps"]
        np.testing.assert_allclose(
            [c[0] for c in steps[-1]["tip"]], rec[-1]["tip"], rtol=0, atol=5e-6
        )
        assert steps[-1]["roll_deg"] == pytest.approx(rec[-1]["roll_deg"], rel=1e-5, abs=1e-9)


def test_plot_picks_the_pattern_and_names_it_in_the_files(
    run: tuple[RunResults, dict[str, Any]], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data, raw = run
    out = tmp_path / "fig"
    args = ["plot", str(data.folder), "--actuators", "2", "--branch", "11", "--out", str(out)]
    assert main([*args, "--bending", "helical"]) == 0
    printed = capsys.readouterr().out.split()
    assert str(out / "shapes_n2-helical_11.png") in printed
    assert str(out / "plan_n2-helical_11.svg") in printed
    assert main(args) == 0  # the planar design keeps the names it always had
    assert str(out / "shapes_n2_11.png") in capsys.readouterr().out.split()
    # the helical figure draws the helical plan: its shapes end at that plan's tips
    helical = data.design(2, "helical")
    geo = plotting.trajectory_geometry(data, helical, "11", track=data.track(2, "11", "helical"))
    recorded = [s["tip"] for s in raw["tracks"]["2/helical"]["11"]["steps"]]
    np.testing.assert_allclose([s[-1] for s in geo.shapes[1:]], recorded, atol=1e-9)
    assert main([*args, "--bending", "helix"]) == 2
    assert "helix" in capsys.readouterr().err
    assert main([*args, "--bending", "planar,helical"]) == 2
    assert "one pattern" in capsys.readouterr().err
