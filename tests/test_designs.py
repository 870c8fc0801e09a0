"""Designs = (actuator count, bending pattern) through selection, results files and the
command line (issue 10 item 3), checked without the 3D model: the planar case stays
exactly today's, a run with patterns round-trips, a pattern this build cannot model
is a clear error, never a planar stand-in."""

from __future__ import annotations

import csv
import json
import math
import pickle
from collections.abc import Callable
from pathlib import Path

import pytest

from catsim import cli
from catsim.io import RunResults, load_results, save_selection
from catsim.io.results import ResultsError
from catsim.model import catheter as catheter_module
from catsim.planning.designs import Design, check_patterns, simplest_design
from catsim.planning.records import ActuatorSummary, SelectionResult, StepRecord, TrackResult
from catsim.planning.selection import select
from catsim.scenario import load_scenario

# ------------------------------------------------------------------------------ Design


def test_a_planar_design_is_its_count() -> None:
    assert Design(3) == 3 and hash(Design(3)) == hash(3)
    assert {3: "x"}[Design(3)] == "x" and {Design(3): "y"}[3] == "y"
    assert str(Design(3)) == "3" and f"{Design(3)}" == "3" and Design(3).label == "3 actuators"


def test_a_design_with_a_pattern_is_another_key() -> None:
    d = Design(3, "helical")
    assert d != 3 and d != Design(3) and d == Design(3, "helical") and int(d) == 3
    assert {Design(3): 1, d: 2} == {3: 1, Design(3, "helical"): 2}
    assert str(d) == "3/helical" and f"{d}" == "3/helical" and f"{d:d}" == "3"
    assert d.label == "3 actuators, helical" and d.file_id == "3-helical"
    assert Design.parse("3/helical") == d and Design.parse("3") == 3
    assert pickle.loads(pickle.dumps(d)) == d and pickle.loads(pickle.dumps(d)).pattern == "helical"
    assert Design(d) == d  # a design given again keeps its pattern


@pytest.mark.parametrize("text", ["", "x", "3/", "03", "-1", "3/a/b", "2.0"])
def test_design_text_that_is_not_a_design_is_refused(text: str) -> None:
    with pytest.raises(ValueError, match="expected a design '3' or '3/helical'"):
        Design.parse(text)


def test_pattern_names_are_checked() -> None:
    assert check_patterns(["planar", "Helical", "custom"]) == ("planar", "helical", "custom")
    with pytest.raises(ValueError, match="unknown bending pattern '0,90'; one of planar,"):
        check_patterns(["0,90"])
    with pytest.raises(
        ValueError, match=r"unknown bending pattern 'helicl' \(did you mean 'helical'"
    ):
        check_patterns(["helicl"])
    with pytest.raises(ValueError, match="'planar' is given twice"):
        check_patterns(["planar", "planar"])
    with pytest.raises(ValueError, match="give one bending pattern at least"):
        check_patterns([])


def _row(n: int, pattern: str, passed: int, disc: float, total: int = 4) -> ActuatorSummary:
    return ActuatorSummary(n, passed, total, 0.1, 0.1, disc, 5, pattern=pattern)


def test_the_simplest_design_is_fewest_actuators_then_lowest_discrepancy() -> None:
    rows = [
        _row(1, "planar", 3, 0.01),
        _row(1, "helical", 3, 0.01),
        _row(2, "planar", 4, 0.05),
        _row(2, "alternating", 4, 0.03),  # same count, lower discrepancy: chosen
        _row(2, "helical", 4, 0.04),
        _row(3, "planar", 4, 0.001),  # lower still, but more actuators
    ]
    assert simplest_design(rows) == Design(2, "alternating")
    assert simplest_design(rows[:2]) is None
    # A tie keeps the earlier pattern.
    assert simplest_design([_row(2, "planar", 4, 0.03), _row(2, "helical", 4, 0.03)]) == 2


# --------------------------------------------------------- results with patterns, by hand


def _step(step: int, n: int) -> StepRecord:
    return StepRecord(
        step=step,
        target_arc=0.5 * step,
        target=(0.0, 0.5 * step),
        moments=tuple(0.25 * (i + 1) * step for i in range(n)),
        moment_change=tuple(0.25 * (i + 1) for i in range(n)),
        insertion_step=0.5,
        depth=0.5 * step,
        tip=(0.0, 0.5 * step),
        tip_heading=1.5,
        d_tip=1e-3,
        d_body_mean=0.01 * step,
        d_body_max=0.02 * step,
        objective=0.1,
        evaluations=10,
        time_s=0.5,
    )


def _patterned_result(scenario_file: Path) -> SelectionResult:
    """A selection result over (1, 2) x (planar, helical) written by hand: every design
    tracks both steps of every branch; (2, helical) has the lower discrepancy."""
    scenario = load_scenario(scenario_file)
    ids = [b.id for b in scenario.vessel.branches]
    result = SelectionResult(
        scenario, "cobyla", {}, 1, (1, 2), True, 1, patterns=("planar", "helical")
    )
    for n in (1, 2):
        for pattern, scale in (("planar", 1.0), ("helical", 0.5 if n == 2 else 1.0)):
            d = Design(n, pattern)
            steps = [_step(1, n), _step(2, n)]
            steps = [type(s)(**{**s.__dict__, "d_body_mean": s.d_body_mean * scale}) for s in steps]
            result.tracks[d] = {b: TrackResult(b, n, 2, list(steps), pattern=pattern) for b in ids}
            result.time_share_s[d] = {b: 1.0 for b in ids}
            result.steps_solved[d] = 2
    return result


@pytest.fixture(scope="module")
def tree_file(small_tree_file: Callable[..., Path]) -> Path:
    return small_tree_file("tree4")


def test_a_run_with_patterns_round_trips(tree_file: Path, tmp_path: Path) -> None:
    result = _patterned_result(tree_file)
    assert result.selected_design == Design(1, "planar")  # 1 actuator passes: fewest wins
    out = save_selection(result, tmp_path / "run")
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert data["bending_patterns"] == ["planar", "helical"]
    assert set(data["tracks"]) == {"1", "1/helical", "2", "2/helical"}
    assert [(r["n"], r["pattern"]) for r in data["by_actuators"]] == [
        (1, "planar"),
        (1, "helical"),
        (2, "planar"),
        (2, "helical"),
    ]
    assert data["selected_actuators"] == 1 and data["selected_pattern"] == "planar"
    helical = data["tracks"]["2/helical"]["00"]
    assert (
        helical["pattern"] == "helical" and helical["plan_csv"] == "plans/n2-helical/branch_00.csv"
    )
    assert (out / "plans" / "n2-helical" / "branch_00.csv").is_file()
    assert (out / "plans" / "n2" / "branch_00.csv").is_file()
    with open(out / "summary.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:2] == ["n", "pattern"] and [r[1] for r in rows[1:]] == [
        "planar",
        "helical",
        "planar",
        "helical",
    ]
    back = load_results(out)
    assert back.tracks == result.tracks and back.patterns == ("planar", "helical")
    assert back.by_actuators == result.summary()
    assert back.track(2, "00", "helical").pattern == "helical"
    assert back.track(2, "00").pattern == "planar"


def test_selected_pattern_is_checked_against_the_table(tree_file: Path, tmp_path: Path) -> None:
    out = save_selection(_patterned_result(tree_file), tmp_path / "run")
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    data["selected_pattern"] = "helical"
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(ResultsError, match=r"selected_actuators: is 1/helical, but by_actuators"):
        RunResults.from_dict(json.loads(path.read_text()), path)
    data["selected_pattern"] = "wavy"
    with pytest.raises(ResultsError, match="selected_pattern: must be one of the run's"):
        RunResults.from_dict(data, path)
    data["selected_pattern"] = "planar"
    data["tracks"]["3/helical"] = {}
    with pytest.raises(ResultsError, match=r"tracks.3/helical: must be one of the run's designs"):
        RunResults.from_dict(data, path)


def test_report_prints_the_table_per_design(tree_file: Path, tmp_path: Path, capsys) -> None:
    out = save_selection(_patterned_result(tree_file), tmp_path / "run")
    assert cli.main(["report", str(out)]) == cli.EXIT_OK
    lines = capsys.readouterr().out.splitlines()
    assert [c.strip() for c in lines[0].split("|")][:2] == ["actuators", "bending"]
    assert [[c.strip() for c in line.split("|")][:2] for line in lines[2:6]] == [
        ["1", "planar"],
        ["1", "helical"],
        ["2", "planar"],
        ["2", "helical"],
    ]
    assert lines[6].startswith("selected design: 1 actuator, planar bending (fewest actuators")
    assert cli.main(["report", str(out), "--actuators", "2", "--bending", "helical"]) == 0
    text = capsys.readouterr().out
    assert "branch 00, 2 actuators, helical: success" in text


# ---------------------------------------------------------------- the planar case as before


def test_a_planar_run_writes_no_pattern_or_3d_key(tree_file: Path, tmp_path: Path) -> None:
    out = save_selection(select(load_scenario(tree_file), workers=1), tmp_path / "run")
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert "bending_patterns" not in data and "selected_pattern" not in data
    assert all("pattern" not in row for row in data["by_actuators"])
    assert set(data["tracks"]) == {"1", "2"}
    for by_branch in data["tracks"].values():
        for t in by_branch.values():
            assert "pattern" not in t and "bending_directions_deg" not in t
            for s in t["steps"]:
                assert not {"base_frame", "roll_deg", "roll_change_deg"} & set(s)
                assert len(s["tip"]) == 2 and len(s["base"]) == 2
    with open(out / "plans" / "n2" / "branch_00.csv", newline="") as fh:
        header = next(csv.reader(fh))
    assert header == [
        "step", "target_arc_cm", "target_x_cm", "target_y_cm", "M_1", "M_2", "dM_1", "dM_2",
        "insertion_step_cm", "depth_cm", "base_x_cm", "base_y_cm", "base_heading_rad",
        "tip_x_cm", "tip_y_cm", "tip_heading_rad", "d_tip_cm", "d_body_mean_cm",
        "d_body_max_cm", "objective", "evaluations", "time_s",
    ]  # fmt: skip
    # A file written before patterns, moments and strains existed loads as planar.
    for row in data["by_actuators"]:
        del row["max_moment_Nm"], row["max_strain"]
    for by_branch in data["tracks"].values():
        for t in by_branch.values():
            del t["max_moment_Nm"], t["max_strain"]
    old = RunResults.from_dict(data, out / "results.json")
    assert old.patterns == ("planar",) and set(old.tracks) == {1, 2}
    assert all(math.isnan(r.max_strain) for r in old.by_actuators)
    assert old.track(2, "00").bending_directions_deg == (0.0, 0.0)


# ------------------------------------------------------------ no 3D model: a clear error


def test_a_pattern_without_the_3d_model_is_a_clear_error(
    tree_file: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    monkeypatch.delattr(catheter_module, "bending_directions", raising=False)
    with pytest.raises(ValueError, match=r"design 2/helical \(bending pattern 'helical', "):
        select(load_scenario(tree_file), patterns=["planar", "helical"], workers=1)
    out = tmp_path / "run"
    code = cli.main(["select", "--tree", str(tree_file), "--bending", "helical", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == cli.EXIT_USAGE
    assert (
        "--bending: design 2/helical (bending pattern 'helical', directions [0.0, 90.0] deg) "
        "needs the 3D catheter model, which this catsim build does not have"
    ) in err
    assert not out.exists()  # refused before any folder was made


def test_bad_bending_option_is_a_usage_error(tree_file: Path, capsys) -> None:
    code = cli.main(["select", "--tree", str(tree_file), "--bending", "planar,helicl"])
    assert code == cli.EXIT_USAGE
    assert "unknown bending pattern 'helicl' (did you mean 'helical'?)" in capsys.readouterr().err
    code = cli.main(["select", "--tree", str(tree_file), "--bending", "planar,"])
    assert code == cli.EXIT_USAGE
    assert "expected pattern names separated by commas" in capsys.readouterr().err


# ------------------------------------------------------ the scenario's designs and rules


def test_named_patterns_follow_the_scenario_rule() -> None:
    from catsim.bending import BENDING_PATTERNS, pattern_directions
    from catsim.planning.designs import NAMED_PATTERNS, named_directions

    assert NAMED_PATTERNS == BENDING_PATTERNS
    # Written out: planar 0...; alternating 0, 90, ...; helical 0, 90, 180, 270, 0, ...
    assert named_directions("alternating", 5) == (0.0, 90.0, 0.0, 90.0, 0.0)
    assert named_directions("helical", 5) == (0.0, 90.0, 180.0, 270.0, 0.0)
    for name in NAMED_PATTERNS:
        for n in range(1, 9):
            assert named_directions(name, n) == pattern_directions(name, n)


def test_explicit_directions_make_a_counts_one_design_custom(
    small_tree_file: Callable[..., Path], tmp_path: Path
) -> None:
    # Directions [0, 0] for 2 actuators: design (2, custom), buildable without the 3D
    # model, and the same catheter as the planar one: the same plan, bit for bit.
    def custom(text: str) -> str:
        return text.replace(
            "actuator_count_max = 2",
            'actuator_count_max = 2\nbending_patterns = ["planar", "helical"]\n'
            "[catheter.bending_directions_deg]\n2 = [0.0, 0.0]",
        )

    scenario = load_scenario(small_tree_file("custom", edit=custom))
    result = select(scenario, workers=1)
    # n = 1: planar and helical (helical with one section is psi = 0); n = 2: custom only.
    assert result.designs == (Design(1), Design(1, "helical"), Design(2, "custom"))
    plain = select(load_scenario(small_tree_file("plain")), workers=1)
    for b, t in result.tracks[Design(2, "custom")].items():
        assert t.pattern == "custom" and t.bending_directions_deg == (0.0, 0.0)
        assert [s.moments for s in t.steps] == [s.moments for s in plain.tracks[2][b].steps]
    for b, t in result.tracks[Design(1, "helical")].items():
        assert [s.moments for s in t.steps] == [s.moments for s in plain.tracks[1][b].steps]
    out = save_selection(result, tmp_path / "run")
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert data["designs"] == ["1", "1/helical", "2/custom"]
    assert data["selected_actuators"] == plain.selected_actuators
    back = load_results(out)
    assert back.designs == result.designs and back.tracks == result.tracks


def test_the_selection_line_names_the_design() -> None:
    from catsim.cli import render

    rows = [_row(4, "planar", 3, 0.01), _row(4, "helical", 4, 0.02)]
    assert render.selection_line(rows, Design(4, "helical"), True) == (
        "selected design: 4 actuators, helical bending (fewest actuators with 100 % "
        "success; among those, the lowest mean discrepancy)"
    )
    assert render.selection_line(rows, None, True) == (
        "selected design: none up to n = 4 (no design reaches 100 % success)"
    )
