"""Physical limits of a catheter (method.md section 9, issue 11 item 7): the moment
capacity and the strain limit bound the moments after each action; every result
reports its largest |moment| and strain; moments print at any scale."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from catsim import cli
from catsim.cli import render
from catsim.model.catheter import Catheter
from catsim.model.centerline import Centerline
from catsim.optimizers import create_optimizer
from catsim.planning.records import TrackResult
from catsim.planning.step_problem import moment_limit
from catsim.planning.tracking import Tracker, track
from catsim.scenario import ScenarioError, TrackingSettings, load_scenario

# r = 0.4 cm, E = 1e8 Pa: EI = E pi r^4 / 4 with r in metres (method.md section 0).
R_M = 0.004
EI = 1e8 * math.pi * R_M**4 / 4.0  # 0.020106 N·m²
PER_MOMENT = R_M / EI  # strain per N·m, 0.19894


def settings(**overrides: object) -> TrackingSettings:
    base: dict[str, object] = dict(
        tip_threshold_cm=0.1,
        body_threshold_cm=0.2,
        moment_step_max_Nm=5.0,
        spacing_cm=0.2,
        body_samples=40,
    )
    base.update(overrides)
    return TrackingSettings(**base)  # type: ignore[arg-type]


def test_check_value_of_the_strain_per_moment() -> None:
    # method.md section 0: EI = 0.020106 N·m²; 5 N·m gives kappa = 248.7 1/m, i.e. a
    # surface strain r kappa = 0.004 * 248.7 = 0.995.
    assert EI == pytest.approx(0.020106, rel=1e-4)
    assert 5.0 * PER_MOMENT == pytest.approx(0.004 * 248.7, rel=1e-3)


def test_the_tighter_of_moment_and_strain_limits_wins() -> None:
    assert moment_limit(settings(), PER_MOMENT) == math.inf
    assert moment_limit(settings(moment_limit_Nm=2.0), PER_MOMENT) == 2.0
    by_strain = 0.5 * EI / R_M  # |M| at which r |M| / EI = 0.5: 2.5133 N·m
    assert by_strain == pytest.approx(2.5133, rel=1e-4)
    assert moment_limit(settings(strain_max=0.5), PER_MOMENT) == pytest.approx(by_strain)
    both = settings(strain_max=0.5, moment_limit_Nm=3.0)
    assert moment_limit(both, PER_MOMENT) == pytest.approx(by_strain, rel=1e-14)


def test_strain_max_bounds_the_moments_after_the_action() -> None:
    path = Centerline([[0.0, 0.0], [0.0, 1.0], [1.0, 2.0]])
    cat = Catheter(2.0, 0.4, 1e8, n_actuators=2)
    tracker = Tracker(path, cat, settings(strain_max=0.5), create_optimizer("cobyla"))
    state = dataclasses.replace(tracker.initial_state(), moments=np.array([1.0, -2.0]))
    problem, _ = tracker.problem(state)
    limit = 0.5 * EI / R_M
    # dM_i in [-5, 5] (M_max = 5 > |M_i|) intersected with |M_i + dM_i| <= limit.
    assert problem.lower[:2] == pytest.approx([-limit - 1.0, -limit + 2.0], rel=1e-12)
    assert problem.upper[:2] == pytest.approx([limit - 1.0, limit + 2.0], rel=1e-12)
    assert limit + 2.0 < 5.0 and limit - 1.0 < 5.0  # both are tighter than M_max


def test_a_strain_limited_plan_stays_below_the_limit() -> None:
    path = Centerline([[0.0, 0.0], [0.0, 1.0], [1.2, 1.6]])
    cat = Catheter(2.0, 0.4, 1e8, n_actuators=2)
    free = track(path, cat, settings(), create_optimizer("cobyla"), seed=2)
    free_strain = free.max_moment_Nm * PER_MOMENT
    assert free.steps and free_strain > 0.2  # the corner needs a real bend
    cap = 0.6 * free_strain
    limited = track(path, cat, settings(strain_max=cap), create_optimizer("cobyla"), seed=2)
    for s in limited.steps:
        assert max(abs(m) for m in s.moments) * PER_MOMENT <= cap * (1 + 1e-12)
    failure = limited.failure
    assert limited.success or (failure is not None and failure.broken)


def test_scenario_strain_max_is_read_and_checked(
    small_tree_file: Callable[..., Path],
) -> None:
    def with_strain(value: str) -> Callable[[str], str]:
        return lambda text: text.replace(
            "moment_step_max_Nm = 5.0", f"moment_step_max_Nm = 5.0\nstrain_max = {value}"
        )

    path = small_tree_file("strain", edit=with_strain("0.3"))
    assert load_scenario(path).tracking.strain_max == 0.3
    assert "strain_max" not in load_scenario(small_tree_file("plain")).tracking.to_dict()
    for bad in ("-0.1", "nan", '"high"'):
        with pytest.raises(ScenarioError) as info:
            load_scenario(small_tree_file("bad", edit=with_strain(bad)))
        assert info.value.field == "tracking.strain_max"


# ------------------------------------------------------------------------ reporting them


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (0.0, "+0.0000"),
        (1.23456, "+1.2346"),
        (-0.05, "-0.0500"),
        (1e-5, "+1.0000e-05"),
        (-2.5e-7, "-2.5000e-07"),
        (0.009999, "+9.9990e-03"),
        (12345.0, "+1.2345e+04"),
    ],
)
def test_moments_print_with_significant_digits_at_any_scale(value: float, text: str) -> None:
    assert render.moment(value) == text


def _tiny_track() -> TrackResult:
    """A plan of a soft catheter with moments of 1e-5 N·m (written by hand)."""
    from catsim.planning.records import StepRecord

    step = StepRecord(
        step=1,
        target_arc=0.1,
        target=(0.0, 0.1),
        moments=(1.2e-5, -3.0e-6),
        moment_change=(1.2e-5, -3.0e-6),
        insertion_step=0.1,
        depth=0.1,
        tip=(0.0, 0.1),
        tip_heading=1.5,
        d_tip=1e-3,
        d_body_mean=1e-3,
        d_body_max=2e-3,
        objective=2e-3,
        evaluations=5,
        time_s=0.1,
    )
    return TrackResult("main", 2, 1, [step])


def test_a_plan_of_tiny_moments_prints_them() -> None:
    header, rows = render.plan_table(_tiny_track())
    assert header[2:4] == ["M_1 (N·m)", "M_2 (N·m)"]
    assert rows[0][2:4] == ["+1.2000e-05", "-3.0000e-06"]
    assert _tiny_track().max_moment_Nm == 1.2e-5
    line = render.track_outcome(
        _tiny_track(), {"tip_threshold_cm": 0.1, "body_threshold_cm": 0.2}, PER_MOMENT
    )
    assert f"max |M| 1.2e-05 N·m (strain {100 * 1.2e-5 * PER_MOMENT:.3g} %)" in line


@pytest.fixture(scope="module")
def run_dir(small_tree_file: Callable[..., Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("runs") / "tree"
    code = cli.main(
        ["select", "--tree", str(small_tree_file("tree4")), "--out", str(out), "--quiet"]
    )
    assert code in (cli.EXIT_OK, cli.EXIT_NONE)
    return out


def _by_hand(out: Path) -> dict[str, dict[str, float]]:
    """Largest |M| of every plan from the raw records, and its strain r |M| / EI."""
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    return {
        n: {
            b: max((abs(m) for s in t["steps"] for m in s["moments"]), default=0.0)
            for b, t in by_branch.items()
        }
        for n, by_branch in data["tracks"].items()
    }


def test_results_report_the_largest_moment_and_strain(run_dir: Path) -> None:
    data = json.loads((run_dir / "results.json").read_text(encoding="utf-8"))
    moments = _by_hand(run_dir)
    for row in data["by_actuators"]:
        largest = max(moments[str(row["n"])].values())
        assert row["max_moment_Nm"] == largest
        assert row["max_strain"] == pytest.approx(largest * PER_MOMENT, rel=1e-12)
        for b, t in data["tracks"][str(row["n"])].items():
            assert t["max_moment_Nm"] == moments[str(row["n"])][b]
            assert t["max_strain"] == pytest.approx(t["max_moment_Nm"] * PER_MOMENT, rel=1e-12)
    header = (run_dir / "branches.csv").read_text(encoding="utf-8").splitlines()[0]
    assert header.endswith(",max_moment_Nm,max_strain")


def test_report_flags_plans_above_a_strain(run_dir: Path, capsys: pytest.CaptureFixture) -> None:
    moments = _by_hand(run_dir)
    strains = sorted(m * PER_MOMENT for by in moments.values() for m in by.values())
    cut = strains[len(strains) // 2]  # about half the plans are above it
    assert cli.main(["report", str(run_dir), "--strain-max", repr(cut)]) == cli.EXIT_OK
    lines = [x for x in capsys.readouterr().out.splitlines() if x.startswith("strain above")]
    expected = []
    for n, by in moments.items():
        above = {b: m * PER_MOMENT for b, m in by.items() if m * PER_MOMENT > cut}
        if above:
            worst = max(above, key=lambda b: above[b])
            expected.append(
                f"strain above {100 * cut:.3g} %: {n} actuator{'s' if n != '1' else ''}: "
                f"{len(above)} of {len(by)} plans (largest {100 * above[worst]:.3g} %, "
                f"branch {worst})"
            )
    assert lines == expected and expected
    assert cli.main(["report", str(run_dir), "--strain-max", "1000%"]) == cli.EXIT_OK
    assert "no plan above strain 1e+03 %" in capsys.readouterr().out
    assert cli.main(["report", str(run_dir), "--strain-max", "-1"]) == cli.EXIT_USAGE


def test_a_slack_strain_limit_changes_no_plan() -> None:
    # A limit far above every moment leaves the plan bit-identical.
    path = Centerline([[0.0, 0.0], [0.0, 1.0], [0.6, 1.8]])
    cat = Catheter(2.0, 0.4, 1e8, n_actuators=2)
    free = track(path, cat, settings(), create_optimizer("cobyla"), seed=4)
    slack = track(path, cat, settings(strain_max=9.0), create_optimizer("cobyla"), seed=4)
    assert free.max_moment_Nm * PER_MOMENT < 9.0 / 4
    assert [s.moments for s in slack.steps] == [s.moments for s in free.steps]
