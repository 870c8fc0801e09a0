"""The lumen clearance as the body constraint of a tracking step, and impassable
branches (method.md section 8), against hand calculations on a straight tube whose
radius tapers linearly: rho(x) = rho0 - a x along the x axis (the access vessel,
x < 0, takes rho0).

A straight catheter (no moments) whose base sits at (-l, delta), a distance delta
off the axis, pushed straight along +x by dd has its body samples at
x_j = -l + dd + sigma_j, y = delta: each one's nearest point of the path is
(x_j, 0), so b_j = delta and rho(s*_j) = rho(x_j). The wall excess is then
w = delta + r + m - rho(x_max), x_max = -l + dd + sigma_S, and the step passes
exactly when delta < rho(x_max) - r - m.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from catsim.optimizers import OptimizerResult, StepProblem
from catsim.planning.records import Impassable, StepFailure, StepRecord, TrackState
from catsim.planning.selection import select
from catsim.planning.tracking import Tracker
from catsim.scenario import scenario_from_dict
from catsim.scenario.checker import ScenarioError

L, R, RHO0, TAPER, MARGIN, S = 2.0, 0.1, 0.5, 0.03, 0.05, 100


def tube(taper: float = TAPER, radii: bool = True, **tracking: object) -> dict:
    x = np.linspace(0.0, 10.0, 51)  # vertices every 0.2 cm
    vessel: dict = {"points_cm": [[float(v), 0.0] for v in x]}
    if radii:
        vessel["radius_cm"] = [float(RHO0 - taper * v) for v in x]
    return {
        "catheter": {
            "length_cm": L,
            "radius_cm": R,
            "youngs_modulus_pa": 1e6,
            "actuator_counts": [1],
        },
        "vessel": vessel,
        "tracking": {
            "tip_threshold_cm": 100.0,  # only the wall decides
            "body_threshold_cm": 0.2,
            "moment_step_max_Nm": 1e-5,
            "spacing_cm": 0.5,
            "base_motion": "straight",
            "wall_margin_cm": MARGIN,
            **tracking,
        },
    }


class WarmStart:
    """An optimiser that returns the warm start (moments unchanged, dd = d_TN)."""

    name = "warm-start"

    def minimize(self, problem: StepProblem) -> OptimizerResult:
        x = np.asarray(problem.warm_start, dtype=np.float64)
        r = problem.evaluate(x[None, :])
        return OptimizerResult(x, float(r.objective[0]), r.constraints[0], 1, 1)


def first_step(delta: float, **tracking: object) -> StepRecord | StepFailure:
    scenario = scenario_from_dict(tube(**tracking), name="tube")
    tracker = Tracker.from_scenario(scenario, 1, scenario.vessel.branches[0], WarmStart())
    state = TrackState(np.zeros(1), 0.0, np.array([-L, delta]), 0.0)
    outcome, _ = tracker.step(state)
    return outcome


def hand_wall(delta: float) -> float:
    """w by hand: the tip starts at (0, delta), the first target is (0.5, 0), where
    the reference prefix ends: a sample past it has its nearest point there."""
    dd = math.hypot(0.5, delta)  # the warm start pushes by d_TN
    x = -L + dd + (np.arange(S) + 0.5) * L / S
    foot = np.minimum(x, 0.5)
    b = np.hypot(x - foot, delta)
    return float(np.max(b + R + MARGIN - (RHO0 - TAPER * np.maximum(foot, 0.0))))


def threshold() -> float:
    """The delta where w = 0, by bisection of the hand formula (w increases with delta)."""
    lo, hi = 0.0, 0.5
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if hand_wall(mid) < 0 else (lo, mid)
    return lo


def test_the_step_passes_and_fails_where_the_hand_calculation_says() -> None:
    star = threshold()
    assert 0.3 < star < 0.34  # near rho(0.5) - r - m = 0.485 - 0.15
    for delta in (0.0, 0.2, star - 1e-6):
        out = first_step(delta)
        assert isinstance(out, StepRecord), out
        assert out.wall_excess == pytest.approx(hand_wall(delta), abs=1e-9)
        assert out.wall_excess < 0
    for delta in (star + 1e-6, 0.4):
        out = first_step(delta)
        assert isinstance(out, StepFailure), out
        assert out.broken == ("d_wall",)
        assert out.wall_excess == pytest.approx(hand_wall(delta), abs=1e-9)


def test_fixed_clearance_keeps_the_body_threshold() -> None:
    out = first_step(0.25, clearance="fixed")  # 0.25 > body_threshold_cm = 0.2
    assert isinstance(out, StepFailure)
    assert out.broken == ("d_body",) and out.wall_excess is None
    ok = first_step(0.1, clearance="fixed")
    assert isinstance(ok, StepRecord) and ok.wall_excess is None


def test_the_clearance_default_follows_the_radii() -> None:
    assert scenario_from_dict(tube(), name="t").uses_lumen
    assert not scenario_from_dict(tube(radii=False), name="t").uses_lumen
    assert not scenario_from_dict(tube(body_metric="mean"), name="t").uses_lumen
    assert not scenario_from_dict(tube(clearance="fixed"), name="t").uses_lumen


def test_lumen_without_radii_or_with_the_mean_metric_is_refused() -> None:
    with pytest.raises(ScenarioError, match=r"tracking\.clearance.*needs a vessel with lumen"):
        scenario_from_dict(tube(radii=False, clearance="lumen"), name="t")
    with pytest.raises(ScenarioError, match=r"tracking\.body_metric.*must be \"max\""):
        scenario_from_dict(tube(clearance="lumen", body_metric="mean"), name="t")
    with pytest.raises(ScenarioError, match=r"tracking\.clearance"):
        scenario_from_dict(tube(clearance="wall"), name="t")
    with pytest.raises(ScenarioError, match=r"tracking\.wall_margin_cm"):
        scenario_from_dict(tube(wall_margin_cm=-0.1), name="t")


def test_a_narrow_branch_is_impassable_at_the_hand_computed_arc_length() -> None:
    """rho = 0.5 - 0.045 x <= r + m = 0.15 from x = 7.78 on: the first vertex there
    is x = 7.8 (rho 0.149), the narrowest the outlet x = 10 (rho 0.05)."""
    scenario = scenario_from_dict(tube(taper=0.045), name="narrow")
    result = select(scenario, optimizer="cobyla", workers=1)
    track = result.tracks[1][scenario.vessel.branches[0].id]
    assert not track.success and track.steps == [] and track.evaluations == 0
    assert track.clearance == "lumen"
    f = track.failure
    assert f is not None and f.step == 0 and f.broken == ("impassable",)
    assert f.impassable == Impassable(
        pytest.approx(7.8), pytest.approx(10.0), pytest.approx(10.0), pytest.approx(0.05),
        pytest.approx(0.15),
    )  # fmt: skip
    (row,) = result.summary()
    assert (row.branches_passed, row.branches_total) == (1 - 1, 1)
    assert result.selected_design is None


def test_a_wide_enough_branch_is_not_impassable() -> None:
    # rho >= 0.5 - 0.03 * 10 = 0.2 > 0.15 everywhere
    from catsim.planning.selection import impassable_branches

    scenario = scenario_from_dict(tube(), name="wide")
    assert impassable_branches(scenario, [10.0]) == {}
    narrow = scenario_from_dict(tube(taper=0.045), name="narrow")
    # rho(7.7) = 0.1535 > 0.15: the path to a target at 7.7 never meets the narrow part;
    # rho(7.79) = 0.14945 <= 0.15 between the vertices 7.6 and 7.8 (linear in s).
    assert impassable_branches(narrow, [7.7]) == {}
    assert impassable_branches(narrow, [7.79]) == {
        0: Impassable(7.79, 7.79, 7.79, pytest.approx(0.5 - 0.045 * 7.79), pytest.approx(0.15))
    }
    assert impassable_branches(narrow, [7.9])[0].start_cm == pytest.approx(7.8)


def test_records_keep_the_wall_excess_and_other_runs_files_stay_as_they_were() -> None:
    from catsim.io.encoding import track_from_dict, track_to_dict
    from catsim.io.tables import plan_header, plan_rows

    scenario = scenario_from_dict(tube(taper=0.045), name="narrow")
    tracker = Tracker.from_scenario(scenario, 1, scenario.vessel.branches[0], WarmStart())
    lumen = tracker.new_result()
    state = TrackState(np.zeros(1), 0.0, np.array([-L, 0.1]), 0.0)
    record, _ = tracker.step(state)
    assert isinstance(record, StepRecord) and record.wall_excess is not None
    lumen.add(record)
    lumen.add(StepFailure.from_impassable(Impassable(7.8, 10.0, 10.0, 0.05, 0.15)))
    data = track_to_dict(lumen)
    assert data["clearance"] == "lumen"
    assert data["steps"][0]["wall_excess"] == record.wall_excess
    assert data["failure"]["impassable"]["at_cm"] == 10.0
    back = track_from_dict(data)
    assert back.steps == lumen.steps and back.failure == lumen.failure
    assert "wall_excess_cm" in plan_header(1, 2, lumen=True)
    assert plan_rows(lumen)[0][-1] == record.wall_excess

    fixed = Tracker.from_scenario(
        scenario_from_dict(tube(radii=False), name="plain"),
        1,
        "main",
        WarmStart(),
    )
    plain = fixed.new_result()
    out, _ = fixed.step(state)
    plain.add(out)
    data = track_to_dict(plain)
    assert "clearance" not in data and "wall_excess" not in data["steps"][0]
    assert "wall_excess_cm" not in plan_header(1, 2)


def test_select_prints_impassable_branches(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    import json

    from catsim.cli import main

    data = tube(taper=0.045)
    lines = [
        f"[{k}]\n" + "\n".join(f"{a} = {json.dumps(b)}" for a, b in v.items())
        for k, v in data.items()
    ]
    (tmp_path / "narrow.toml").write_text("\n".join(lines) + "\n", encoding="utf-8")
    code = main(["select", "--tree", str(tmp_path / "narrow.toml"), "--out", str(tmp_path / "run")])
    out = capsys.readouterr().out
    assert code == 3  # no design tracks every branch
    assert (
        "branch main: failed (impassable) for every design: lumen radius 0.05 cm <= r + m = "
        "0.15 cm at s = 10 cm (from s = 7.8 to 10 cm); not tracked"
    ) in out
    assert main(["report", str(tmp_path / "run"), "--branch", "main", "--actuators", "1"]) == 0
    assert "main, 1 actuator: failed (impassable): lumen radius 0.05 cm" in capsys.readouterr().out


def test_track_reports_an_impassable_branch_without_tracking_it(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """As select does: rho = 0.5 - 0.045 x falls to r + m = 0.15 cm from the vertex
    x = 7.8 on (hand values as in the test above); no step is planned."""
    import json

    from catsim.cli import main
    from catsim.io.folder import load_results

    data = tube(taper=0.045)
    lines = [
        f"[{k}]\n" + "\n".join(f"{a} = {json.dumps(b)}" for a, b in v.items())
        for k, v in data.items()
    ]
    (tmp_path / "narrow.toml").write_text("\n".join(lines) + "\n", encoding="utf-8")
    out_dir = tmp_path / "run"
    code = main(
        ["track", "--scenario", str(tmp_path / "narrow.toml"), "--actuators", "1",
         "--out", str(out_dir)]
    )  # fmt: skip
    out = capsys.readouterr().out
    assert code == 3
    assert "failed (impassable): lumen radius 0.05 cm <= r + m = 0.15 cm" in out
    saved = load_results(out_dir)
    (track,) = [t for by_branch in saved.tracks.values() for t in by_branch.values()]
    assert track.steps == [] and track.failure is not None
    assert track.failure.broken == ("impassable",)
