"""Tracking in 3D (method.md section 7, issue 10 item 3): the 3D tracker on 2D geometry
gives today's plans; a branch that leaves the catheter's bending plane needs roll or
bending directions; 3D records, files and resumed states."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from catsim.io import load_results, save_track
from catsim.io.run_units import decode_state, encode_state
from catsim.model import Catheter, Centerline
from catsim.optimizers import create_optimizer
from catsim.planning import walk
from catsim.planning.records import SelectionResult, TrackResult
from catsim.planning.selection import select
from catsim.planning.tracking import Tracker, track
from catsim.scenario import TrackingSettings, load_scenario


def settings(**overrides: object) -> TrackingSettings:
    base: dict[str, object] = dict(
        tip_threshold_cm=0.1,
        body_threshold_cm=0.2,
        moment_step_max_Nm=5.0,
        spacing_cm=0.25,
        body_samples=40,
    )
    base.update(overrides)
    return TrackingSettings(**base)  # type: ignore[arg-type]


def _same_plan(a: TrackResult, b: TrackResult, rtol: float) -> bool:
    """Same outcome and, step by step, the same moments (to ``rtol`` x max(1 N·m, |M|))
    and insertions (to ``rtol`` relative or ``rtol`` cm)."""
    if (a.success, a.steps_completed) != (b.success, b.steps_completed):
        return False
    for s, t in zip(a.steps, b.steps, strict=True):
        scale = max(1.0, *map(abs, s.moments))
        if not np.allclose(s.moments, t.moments, rtol=0.0, atol=rtol * scale):
            return False
        if not math.isclose(s.insertion_step, t.insertion_step, rel_tol=rtol, abs_tol=rtol):
            return False
    return True


# ----------------------------------------------------------- 2D geometry through 3D code


# The 3D evaluator equals the 2D one to rounding, not bit for bit (the 2D base frame
# comes from a heading angle, the 3D one from the tangent: cos(pi/2) = 6e-17 against 0).
# CMA-ES and GA take the same path through such differences: their plans agree to
# 1e-9. COBYLA's stopping test branches on them (a different evaluation count from the
# first step), so its plans agree only to its stopping tolerance, x_tolerance = 1e-5
# of the unit box, accumulated over the steps: 1e-2 N·m on moments bounded by 5 N·m.
# That holds with COBYLA's first search sized by the box (the options below); with its
# default sizing by the useful step (smaller first simplex, starts mostly near the
# warm start) the two runs end in different local optima at step 12 of this path
# (0.17 N·m apart, both tracking): the geometry is what this test checks.
_BOX_SIZED = {"useful_steps": "1e9", "region_steps": "1e9"}


@pytest.mark.parametrize(("optimizer", "rtol"), [("cmaes", 1e-9), ("ga", 1e-9), ("cobyla", 1e-2)])
def test_a_2d_centerline_given_as_3d_gives_the_2d_plan(optimizer: str, rtol: float) -> None:
    points = np.array([[0.0, 0.0], [0.0, 1.0], [0.8, 1.6], [0.9, 2.6]])
    cat = Catheter(2.0, 0.4, 1e8, n_actuators=2)
    options = _BOX_SIZED if optimizer == "cobyla" else None
    flat = track(Centerline(points), cat, settings(), create_optimizer(optimizer, options), seed=5)
    space = Tracker(
        Centerline(points).as_3d(), cat, settings(), create_optimizer(optimizer, options), 5
    )
    assert space.is_3d
    deep = space.track()
    assert flat.success and _same_plan(flat, deep, rtol=rtol)
    if optimizer != "cobyla":
        assert [s.evaluations for s in flat.steps] == [s.evaluations for s in deep.steps]
    for s, t in zip(flat.steps, deep.steps, strict=True):
        assert len(t.tip) == 3 and t.tip[2] == pytest.approx(0.0, abs=1e-12)
        assert t.tip[:2] == pytest.approx(s.tip, abs=10 * rtol)
        assert t.base_heading == pytest.approx(s.base_heading, abs=10 * rtol)
        assert t.roll_deg == 0.0 and t.roll_change_deg == 0.0
        # The 2D embedding of the base pose (method.md section 7) is the base frame.
        c, n = math.cos(s.base_heading), math.sin(s.base_heading)
        embedded = np.array([[-n, 0.0, c], [c, 0.0, n], [0.0, 1.0, 0.0]])
        assert np.reshape(t.base_frame, (3, 3)) == pytest.approx(embedded, abs=10 * rtol)


# --------------------------------------------------------------- leaving the bending plane


def _arc(
    p0: np.ndarray, t: np.ndarray, b: np.ndarray, angle: float, length: float, k: int
) -> tuple[list[np.ndarray], np.ndarray]:
    """k points of a circular arc of ``length`` cm from ``p0`` (tangent t) turning by
    ``angle`` towards b, and the tangent at its end (written out, not the code's)."""
    radius = length / angle
    points = [
        p0 + radius * math.sin(a) * t + radius * (1 - math.cos(a)) * b
        for a in np.linspace(angle / k, angle, k)
    ]
    return points, math.cos(angle) * t + math.sin(angle) * b


def _two_planes() -> np.ndarray:
    """Up +y 1 cm; 60 degrees towards +x over 1.2 cm (in the plane z = 0); 0.5 cm
    straight; 60 degrees towards +z over 1.2 cm (out of that plane); 1 cm straight."""
    p, t = np.zeros(3), np.array([0.0, 1.0, 0.0])
    points = [p, p + t]
    bend, t = _arc(points[-1], t, np.array([1.0, 0.0, 0.0]), math.pi / 3, 1.2, 6)
    points += [*bend, bend[-1] + 0.5 * t]
    bend, t = _arc(points[-1], t, np.array([0.0, 0.0, 1.0]), math.pi / 3, 1.2, 6)
    points += [*bend, bend[-1] + 1.0 * t]
    return np.array(points)


# e1 = -x at the start: the 2D embedding of heading +y, so a planar catheter bends in
# the plane z = 0 until it rolls.
NORMAL = [-1.0, 0.0, 0.0]


@pytest.fixture(scope="module")
def out_of_plane() -> dict[str, TrackResult]:
    path = Centerline(_two_planes(), reference_normal=NORMAL)
    planar = Catheter(2.0, 0.4, 1e8, n_actuators=2)
    helical = Catheter(2.0, 0.4, 1e8, n_actuators=4, bending_directions_deg=[0, 90, 180, 270])
    opt = create_optimizer("cobyla", {"random_starts": 3})
    return {
        "planar": track(path, planar, settings(), opt, seed=1),
        "planar+roll": track(path, planar, settings(roll=True), opt, seed=1),
        "helical": track(path, helical, settings(), opt, seed=1),
    }


def test_a_planar_catheter_needs_roll_to_leave_its_plane(
    out_of_plane: dict[str, TrackResult],
) -> None:
    planar = out_of_plane["planar"]
    # It follows the first bend (in its plane) and fails in the second (out of it),
    # which starts 1 + 1.2 + 0.5 = 2.7 cm along the centerline.
    assert planar.failure is not None and planar.failure.target_arc > 2.7
    rolled = out_of_plane["planar+roll"]
    assert rolled.success
    # By the end it has turned its bending plane onto the second bend's plane: a
    # roll of 90 degrees (mod 180: bending towards -b is a negative moment).
    assert abs(rolled.steps[-1].roll_deg % 180.0 - 90.0) < 5.0
    assert out_of_plane["helical"].success  # bending directions instead of roll
    assert all(s.roll_deg == 0.0 for s in out_of_plane["helical"].steps)


def test_3d_records_are_consistent(out_of_plane: dict[str, TrackResult]) -> None:
    rolled = out_of_plane["planar+roll"]
    path = Centerline(_two_planes(), reference_normal=NORMAL).with_access(2.0)
    total = 0.0
    for s in rolled.steps:
        frame = np.reshape(s.base_frame, (3, 3))
        assert frame.T @ frame == pytest.approx(np.eye(3), abs=1e-12)
        assert np.linalg.det(frame) == pytest.approx(1.0, abs=1e-12)
        # Rail: the base sits on the path at the depth, its tangent the path's there.
        assert s.base == pytest.approx(path.point(s.depth), abs=1e-9)
        assert frame[:, 2] == pytest.approx(path.frame(s.depth)[:, 2], abs=1e-9)
        # The roll turns the transported frame about t by roll_deg.
        e1 = path.frame(s.depth)[:, 0]
        e2 = path.frame(s.depth)[:, 1]
        angle = math.degrees(math.atan2(frame[:, 0] @ e2, frame[:, 0] @ e1))
        assert (angle - s.roll_deg + 180.0) % 360.0 - 180.0 == pytest.approx(0.0, abs=1e-7)
        total += s.roll_change_deg
        assert s.roll_deg == pytest.approx(total, abs=1e-9)
        assert abs(s.roll_change_deg) <= 45.0 + 1e-9  # roll_step_max_deg default
        # d_tip is the distance between the recorded tip and target.
        assert math.dist(s.tip, s.target) == pytest.approx(s.d_tip, abs=1e-9)


def test_3d_plan_files_and_states(
    out_of_plane: dict[str, TrackResult], tmp_path: Path, small_tree_file: Callable[..., Path]
) -> None:
    rolled = out_of_plane["planar+roll"]
    scenario = load_scenario(small_tree_file("any"))
    out = save_track(
        rolled, scenario, tmp_path / "run", optimizer="cobyla", optimizer_options={},
        seed=1, wall_time_s=1.0,
    )  # fmt: skip
    back = load_results(out).track(2, rolled.branch)
    assert back == rolled
    with open(out / "plans" / "n2" / f"branch_{rolled.branch}.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:4] == ["step", "target_arc_cm", "target_x_cm", "target_y_cm"]
    assert rows[0][4] == "target_z_cm"
    assert rows[0][-11:] == [
        *(f"base_frame_{r}{c}" for r in "123" for c in "123"),
        "roll_deg",
        "roll_change_deg",
    ]
    assert float(rows[-1][-2]) == rolled.steps[-1].roll_deg
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert len(data["tracks"]["2"][rolled.branch]["steps"][0]["base_frame"]) == 9
    # A resumed run continues from the very state: roll and frame to the bit.
    path = Centerline(_two_planes(), reference_normal=NORMAL)
    tracker = Tracker(path, Catheter(2.0, 0.4, 1e8, n_actuators=2), settings(roll=True), None)
    state = tracker.initial_state()
    again = decode_state(json.loads(json.dumps(encode_state(state))))
    assert again.frame is not None and state.frame is not None
    assert np.array_equal(again.frame, state.frame) and again.roll == state.roll


# ------------------------------------------- today's scenarios through the 3D code (GA)


def _builtin(name: str) -> Path:
    return Path(__file__).resolve().parents[1] / "scenarios" / f"{name}.toml"


def _compare_selections(flat: SelectionResult, deep: SelectionResult) -> None:
    """Same table, same selected design, every plan the same to 1e-9 (GA, which the
    callers pin, takes the same path through rounding-level differences; slsqp's
    stopping tests can turn such differences into a different last iterate)."""
    assert deep.selected_actuators == flat.selected_actuators
    assert [(r.n, r.branches_passed) for r in deep.summary()] == [
        (r.n, r.branches_passed) for r in flat.summary()
    ]
    for d in flat.designs:
        for b, t in flat.tracks[d].items():
            other = deep.tracks[d][b]
            assert all(len(s.tip) == 3 and s.base_frame is not None for s in other.steps)
            assert _same_plan(t, other, rtol=1e-9), f"design {d}, branch {b}"


@pytest.mark.parametrize("name", ["scenario_1", "scenario_2"])
def test_todays_centerline_scenarios_through_the_3d_code(
    name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    scenario = load_scenario(_builtin(name))
    flat = select(scenario, workers=1, optimizer="ga")
    # The same centerline given as 3D points (z = 0).
    monkeypatch.setattr(walk, "branch_centerline", lambda sc, b: Centerline(b.points).as_3d())
    _compare_selections(flat, select(scenario, workers=1, optimizer="ga"))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["tree_a", "tree_b"])
def test_todays_trees_through_the_3d_code(name: str, tmp_path: Path) -> None:
    text = _builtin(name).read_text(encoding="utf-8")
    assert "\n[tracking]" in text
    # twist_deg present makes the tree 3D (points (N, 3)) even at beta = 0.
    flat_3d = tmp_path / f"{name}_twist0.toml"
    flat_3d.write_text(text.replace("\n[tracking]", "twist_deg = 0.0\n\n[tracking]"), "utf-8")
    deep = load_scenario(flat_3d)
    assert deep.vessel.branches[0].points.shape[1] == 3
    _compare_selections(
        select(load_scenario(_builtin(name)), optimizer="ga"), select(deep, optimizer="ga")
    )


# -------------------------------------------------- designs on a 3D tree, command line


def _tree3d(text: str) -> str:
    """The small test tree made 3D: every bifurcation plane turned by 90 degrees."""
    return text.replace("root_length_cm = 1.0", "root_length_cm = 1.0\ntwist_deg = 90.0")


def test_select_designs_on_a_3d_tree_resumes_by_design(
    small_tree_file: Callable[..., Path], tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    import sqlite3

    from catsim import cli

    tree = str(small_tree_file("tree3d", edit=_tree3d))
    out = tmp_path / "run"
    args = ["select", "--tree", tree, "--bending", "planar,alternating", "--workers", "1"]
    assert cli.main([*args, "--out", str(out), "--quiet"]) in (cli.EXIT_OK, cli.EXIT_NONE)
    lines = capsys.readouterr().out.splitlines()
    assert [[c.strip() for c in x.split("|")][:2] for x in lines[2:6]] == [
        ["1", "planar"],
        ["1", "alternating"],
        ["2", "planar"],
        ["2", "alternating"],
    ]
    before = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert before["designs"] == ["1", "1/alternating", "2", "2/alternating"]
    steps = before["tracks"]["2/alternating"]["00"]["steps"]
    assert len(steps[0]["tip"]) == 3 and len(steps[0]["base_frame"]) == 9
    # One section: alternating is psi = 0, the planar catheter; the same plans.
    for b, t in before["tracks"]["1/alternating"].items():
        plain = before["tracks"]["1"][b]["steps"]
        assert [s["moments"] for s in t["steps"]] == [s["moments"] for s in plain]
    # Lose the units of one design, as a run killed before them would: --resume
    # computes them again and ends with the same plans.
    with sqlite3.connect(out / "results.sqlite") as db:
        gone = db.execute("DELETE FROM units WHERE key LIKE '2/alternating:%'").rowcount
        db.execute("UPDATE meta SET value = 'false' WHERE key = 'complete'")
    assert gone >= 1
    assert cli.main(["select", "--resume", str(out), "--workers", "1", "--quiet"]) in (0, 3)
    after = json.loads((out / "results.json").read_text(encoding="utf-8"))
    for key in before["tracks"]:
        for b, t in before["tracks"][key].items():
            assert [s["moments"] for s in after["tracks"][key][b]["steps"]] == [
                s["moments"] for s in t["steps"]
            ]
    assert after["selected_actuators"] == before["selected_actuators"]


def test_plan_table_shows_the_roll(out_of_plane: dict[str, TrackResult]) -> None:
    from catsim.cli import render

    rolled = out_of_plane["planar+roll"]
    header, rows = render.plan_table(rolled)
    assert header[-2:] == ["roll (deg)", "Δroll (deg)"]
    last = rolled.steps[-1]
    assert rows[-1][-2:] == [f"{last.roll_deg:+.2f}", f"{last.roll_change_deg:+.2f}"]
    header, _ = render.plan_table(out_of_plane["helical"])  # no roll: no roll columns
    assert "roll (deg)" not in header


def test_track_a_design_on_a_3d_tree(
    small_tree_file: Callable[..., Path], tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    from catsim import cli

    tree = str(small_tree_file("tree3d_track", edit=_tree3d))
    args = ["track", "--scenario", tree, "--actuators", "2", "--bending", "alternating"]
    code = cli.main([*args, "--branch", "01", "--out", str(tmp_path / "t"), "--quiet"])
    assert code in (cli.EXIT_OK, cli.EXIT_NONE)
    text = capsys.readouterr().out
    assert "branch 01, 2 actuators, alternating: " in text
    data = json.loads((tmp_path / "t" / "results.json").read_text(encoding="utf-8"))
    assert list(data["tracks"]) == ["2/alternating"]
    t = data["tracks"]["2/alternating"]["01"]
    assert t["bending_directions_deg"] == [0.0, 90.0]
    assert (tmp_path / "t" / t["plan_csv"]).is_file()
    assert cli.main([*args[:-2], "--bending", "planar,helical"]) == cli.EXIT_USAGE
    assert "track takes one pattern" in capsys.readouterr().err
