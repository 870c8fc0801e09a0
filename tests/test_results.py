"""Results folders: results.json content, strict JSON, CSV files, round trips."""

from __future__ import annotations

import csv
import json
import math
import pickle
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from catsim.errors import CatsimError
from catsim.io import ResultsError, RunResults, load_results, save_selection, save_track
from catsim.io.encoding import strict_json, track_from_dict, track_to_dict
from catsim.planning.selection import SelectionResult, select
from catsim.planning.tracking import StepFailure, StepRecord, TrackResult
from catsim.scenario import load_scenario

# A 4-branch tree (n_br = 3) with a sharp first fork: one actuator tracks only
# some branches, two track all of them (fast: a few dozen COBYLA steps).
SUMMARY_KEYS = {
    "n",
    "success_rate",
    "mean_time_s",
    "mean_full_time_s",
    "mean_discrepancy_cm",
    "branches_passed",
    "branches_total",
    "steps_solved",
    "max_moment_Nm",  # issue 11 item 7: largest |M_i| and strain of the plans
    "max_strain",
}


@pytest.fixture(scope="module")
def scenario_file(small_tree_file: Callable[..., Path]) -> Path:
    return small_tree_file("tree4")


@pytest.fixture(scope="module")
def live(
    scenario_file: Path, tmp_path_factory: pytest.TempPathFactory
) -> tuple[SelectionResult, Path]:
    result = select(load_scenario(scenario_file), workers=1)
    out = save_selection(
        result, tmp_path_factory.mktemp("results") / "run", command=["catsim", "select"]
    )
    return result, out


def _record(step: int, n: int, d_body_mean: float = 0.01) -> StepRecord:
    """A hand-made step record with distinct, exactly representable-in-repr values."""
    return StepRecord(
        step=step,
        target_arc=0.4 * step,
        target=(0.1 * step, 0.4 * step),
        moments=tuple(0.5 * (i + 1) * step for i in range(n)),
        moment_change=tuple(0.5 * (i + 1) for i in range(n)),
        insertion_step=0.4,
        depth=0.4 * step,
        tip=(0.1 * step + 1e-3, 0.4 * step),
        tip_heading=1.5,
        d_tip=1e-3,
        d_body_mean=d_body_mean,
        d_body_max=3 * d_body_mean,
        objective=1e-3 + d_body_mean,
        evaluations=40 + step,
        time_s=0.25,
    )


def _failure(step: int, n: int) -> StepFailure:
    return StepFailure(
        step=step,
        target_arc=0.4 * step,
        d_tip=0.3,
        d_body_mean=0.1,
        d_body_max=0.5,
        broken=("d_tip", "d_body"),
        action=(0.1,) * n + (0.2,),
        evaluations=500,
        time_s=1.5,
    )


# ------------------------------------------------------------------------- strict JSON


def test_strict_json_writes_null_for_non_finite_numbers() -> None:
    data = {"a": math.nan, "b": [1.0, math.inf, -math.inf], "c": (np.float64(2.5), np.int64(3))}
    out = strict_json(data)
    assert out == {"a": None, "b": [1.0, None, None], "c": [2.5, 3]}
    json.dumps(out, allow_nan=False)  # raises on NaN / inf


def test_strict_json_rejects_unknown_types() -> None:
    with pytest.raises(TypeError, match="cannot write object"):
        strict_json({"x": object()})


def test_results_json_is_strict(live: tuple[SelectionResult, Path]) -> None:
    text = (live[1] / "results.json").read_text(encoding="utf-8")

    def reject(name: str) -> None:
        raise AssertionError(f"non-strict JSON constant {name}")

    json.loads(text, parse_constant=reject)
    assert "NaN" not in text and "Infinity" not in text


def test_track_without_steps_writes_null_discrepancy() -> None:
    # No completed step: the discrepancy (a mean over zero steps) is NaN -> null.
    track = TrackResult("0", 2, 5, [], _failure(1, 2))
    d = track_to_dict(track)
    assert d["discrepancy_cm"] is None
    json.dumps(d, allow_nan=False)
    assert math.isnan(track_from_dict(d).discrepancy)


# -------------------------------------------------------------------- required content


def test_saved_json_has_the_required_keys(live: tuple[SelectionResult, Path]) -> None:
    out = live[1]
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    for key in (
        "scenario",
        "versions",
        "optimizer",
        "seed",
        "shared_prefixes",
        "workers",
        "wall_time_s",
        "complete",
        "by_actuators",
        "selected_actuators",
        "tracks",
    ):
        assert key in data, key
    assert set(data["versions"]) >= {"catsim", "numpy", "cma", "nlopt", "python", "platform"}
    assert data["optimizer"]["name"] == "cobyla"
    assert data["optimizer"]["options"] == {"random_starts": 2}
    assert data["seed"] == 1 and data["workers"] == 1 and data["shared_prefixes"] is True
    assert data["complete"] is True and data["kind"] == "selection"
    assert data["scenario"]["vessel"]["tree"]["n_br"] == 3
    assert data["scenario"]["tracking"]["tip_threshold_cm"] == 0.1
    assert [row["n"] for row in data["by_actuators"]] == [1, 2]
    for row in data["by_actuators"]:
        assert set(row) == SUMMARY_KEYS
    assert set(data["tracks"]) == {"1", "2"}
    for by_branch in data["tracks"].values():
        assert set(by_branch) == {"00", "01", "10", "11"}
        for t in by_branch.values():
            assert {"steps", "failure", "success", "n_targets"} <= set(t)
            if t["failure"] is not None:
                assert set(t["failure"]["broken"]) <= {"d_tip", "d_body"}
                assert t["failure"]["step"] == len(t["steps"]) + 1


def test_summary_in_json_matches_hand_computation(live: tuple[SelectionResult, Path]) -> None:
    # Recompute the table from the raw per-branch records, independently of the code.
    data = json.loads((live[1] / "results.json").read_text(encoding="utf-8"))
    for row in data["by_actuators"]:
        tracks = data["tracks"][str(row["n"])].values()
        passed = [t for t in tracks if t["failure"] is None and len(t["steps"]) == t["n_targets"]]
        assert row["branches_passed"] == len(passed)
        assert row["branches_total"] == 4
        assert row["success_rate"] == pytest.approx(100.0 * len(passed) / 4)
        disc = [np.mean([s["d_body_mean"] for s in t["steps"]]) for t in tracks if t["steps"]]
        assert row["mean_discrepancy_cm"] == pytest.approx(np.mean(disc), rel=1e-12)
        assert row["mean_time_s"] == pytest.approx(np.mean([t["time_share_s"] for t in tracks]))
    ok = [r["n"] for r in data["by_actuators"] if r["branches_passed"] == r["branches_total"]]
    assert data["selected_actuators"] == (min(ok) if ok else None)


# ------------------------------------------------------------------------- round trips


def test_table_rebuilt_from_json_equals_live(live: tuple[SelectionResult, Path]) -> None:
    result, out = live
    data = load_results(out)
    assert isinstance(data, RunResults)
    assert data.by_actuators == result.summary()
    rebuilt = data.to_selection()
    # summary() recomputes the table from the stored trajectories.
    assert rebuilt.summary() == result.summary()
    assert rebuilt.selected_actuators == result.selected_actuators
    assert data.selected_actuators == result.selected_actuators
    assert data.folder == out


def test_tracks_rebuilt_from_json_equal_live(live: tuple[SelectionResult, Path]) -> None:
    result, out = live
    assert load_results(out).tracks == result.tracks


def test_track_dict_round_trip_with_failure() -> None:
    track = TrackResult("01", 2, 6, [_record(1, 2), _record(2, 2, 0.03)], _failure(3, 2))
    assert track_from_dict(json.loads(json.dumps(track_to_dict(track)))) == track


def test_plan_csv_rows_equal_step_records(live: tuple[SelectionResult, Path]) -> None:
    result, out = live
    for n, by_branch in result.tracks.items():
        for branch, track in by_branch.items():
            path = out / "plans" / f"n{n}" / f"branch_{branch}.csv"
            with path.open(newline="", encoding="utf-8") as fh:
                rows = list(csv.DictReader(fh))
            assert len(rows) == len(track.steps)
            for row, rec in zip(rows, track.steps, strict=True):
                expected = {
                    "step": rec.step,
                    "target_arc_cm": rec.target_arc,
                    "target_x_cm": rec.target[0],
                    "target_y_cm": rec.target[1],
                    "insertion_step_cm": rec.insertion_step,
                    "depth_cm": rec.depth,
                    "base_x_cm": rec.base[0],
                    "base_y_cm": rec.base[1],
                    "base_heading_rad": rec.base_heading,
                    "tip_x_cm": rec.tip[0],
                    "tip_y_cm": rec.tip[1],
                    "tip_heading_rad": rec.tip_heading,
                    "d_tip_cm": rec.d_tip,
                    "d_body_mean_cm": rec.d_body_mean,
                    "d_body_max_cm": rec.d_body_max,
                    "objective": rec.objective,
                    "evaluations": rec.evaluations,
                    "time_s": rec.time_s,
                }
                for i in range(n):
                    expected[f"M_{i + 1}"] = rec.moments[i]
                    expected[f"dM_{i + 1}"] = rec.moment_change[i]
                assert set(row) == set(expected)
                for key, value in expected.items():
                    assert float(row[key]) == value, (path, key)  # exact: repr round trip


def test_summary_csv_matches_table(live: tuple[SelectionResult, Path]) -> None:
    result, out = live
    with (out / "summary.csv").open(newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert [int(r["n"]) for r in rows] == [1, 2]
    for row, live_row in zip(rows, result.summary(), strict=True):
        assert int(row["branches_passed"]) == live_row.branches_passed
        assert float(row["mean_discrepancy_cm"]) == live_row.mean_discrepancy_cm


def test_hand_built_selection_round_trip(scenario_file: Path, tmp_path: Path) -> None:
    scenario = load_scenario(scenario_file)
    ids = ("00", "01", "10", "11")
    tracks = {
        1: {b: TrackResult(b, 1, 3, [_record(1, 1)], _failure(2, 1)) for b in ids},
        2: {b: TrackResult(b, 2, 3, [_record(k, 2, 0.01 * k) for k in (1, 2, 3)]) for b in ids},
    }
    shares = {n: {b: 0.5 for b in ids} for n in (1, 2)}
    result = SelectionResult(
        scenario, "cobyla", {}, 1, (1, 2), True, 1, tracks, shares, {1: 2, 2: 6}, 1.25, True
    )
    data = load_results(save_selection(result, tmp_path / "hand"))
    rows = data.by_actuators
    # By hand: n = 1 passes nothing; n = 2 passes all, discrepancy mean(0.01, 0.02, 0.03).
    assert [(r.n, r.branches_passed, r.branches_total) for r in rows] == [(1, 0, 4), (2, 4, 4)]
    assert rows[1].mean_discrepancy_cm == pytest.approx(0.02)
    assert rows[0].mean_discrepancy_cm == pytest.approx(0.01)
    assert rows[1].mean_time_s == pytest.approx(0.5)
    assert rows[1].mean_full_time_s == pytest.approx(0.75)  # 3 steps x 0.25 s
    assert data.selected_actuators == 2
    assert data.track(1, "10") == tracks[1]["10"]


def test_partial_results_are_marked_incomplete(scenario_file: Path, tmp_path: Path) -> None:
    scenario = load_scenario(scenario_file)
    tracks = {1: {"00": TrackResult("00", 1, 3, [_record(k, 1) for k in (1, 2, 3)])}}
    result = SelectionResult(
        scenario,
        "cobyla",
        {},
        1,
        (1, 2),
        True,
        1,
        tracks,
        {1: {"00": 0.75}},
        {1: 3},
        0.5,
        complete=False,
    )
    out = save_selection(result, tmp_path / "partial")
    raw = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert raw["complete"] is False
    assert raw["selected_actuators"] is None
    assert raw["tracks"]["2"] == {}
    assert [r["branches_passed"] for r in raw["by_actuators"]] == [1, 0]
    assert raw["by_actuators"][1]["mean_discrepancy_cm"] is None  # no branch: NaN -> null
    data = load_results(out)
    assert data.complete is False and data.selected_actuators is None
    assert data.tracks[2] == {}
    assert [r.branches_passed for r in data.by_actuators] == [1, 0]
    assert math.isnan(data.by_actuators[1].mean_discrepancy_cm)


def test_save_track_writes_one_branch(scenario_file: Path, tmp_path: Path) -> None:
    scenario = load_scenario(scenario_file)
    track = TrackResult("10", 2, 4, [_record(1, 2, 0.02), _record(2, 2, 0.04)], _failure(3, 2))
    out = save_track(
        track,
        scenario,
        tmp_path / "one",
        optimizer="cobyla",
        optimizer_options={"random_starts": "3"},
        seed=5,
        wall_time_s=2.0,
    )
    raw = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert raw["kind"] == "track" and raw["branch_ids"] == ["10"]
    assert raw["optimizer"]["resolved_options"]["random_starts"] == 3
    (row,) = raw["by_actuators"]
    assert (row["n"], row["branches_passed"], row["branches_total"]) == (2, 0, 1)
    assert row["mean_discrepancy_cm"] == pytest.approx(0.03)
    assert row["mean_time_s"] == pytest.approx(0.25 + 0.25 + 1.5)
    assert row["steps_solved"] == 3
    assert (out / "plans" / "n2" / "branch_10.csv").is_file()
    data = load_results(out)
    assert data.kind == "track" and data.branch_ids == ("10",)
    assert data.track(2, "10") == track


# ------------------------------------------------------------------------- bad folders


def test_load_results_missing_folder(tmp_path: Path) -> None:
    with pytest.raises(ResultsError, match="results folder not found"):
        load_results(tmp_path / "nope")
    with pytest.raises(ResultsError, match=r"no results\.json"):
        load_results(tmp_path)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("{not json", "not valid strict JSON"),
        ('{"format": NaN}', "not valid strict JSON"),
        ("[1, 2]", "must hold a JSON object"),
        ('{"format": "other"}', "format: must be 'catsim-results'"),
    ],
)
def test_load_results_bad_file(tmp_path: Path, text: str, message: str) -> None:
    (tmp_path / "results.json").write_text(text, encoding="utf-8")
    with pytest.raises(ResultsError, match=message) as info:
        load_results(tmp_path)
    assert "results.json" in str(info.value)


def test_load_results_names_the_broken_field(
    live: tuple[SelectionResult, Path], tmp_path: Path
) -> None:
    data = json.loads((live[1] / "results.json").read_text(encoding="utf-8"))
    del data["tracks"]["2"]["01"]["steps"][0]["d_tip"]
    (tmp_path / "results.json").write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(
        ResultsError,
        match=r"tracks\.2\.01: not a valid trajectory record: "
        r"missing key 'd_tip'",
    ):
        load_results(tmp_path)
    data["tracks"]["2"]["01"]["steps"][0]["d_tip"] = 0.0
    data["complete"] = "yes"
    (tmp_path / "results.json").write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(ResultsError, match="complete: must be a JSON boolean, got str"):
        load_results(tmp_path)
    data["complete"] = True
    del data["by_actuators"][0]["steps_solved"]
    (tmp_path / "results.json").write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(ResultsError, match=r"by_actuators\[0\]\.steps_solved: missing"):
        load_results(tmp_path)


def test_track_from_results_lists_what_exists(live: tuple[SelectionResult, Path]) -> None:
    data = load_results(live[1])
    with pytest.raises(ResultsError, match="no trajectories with 5 actuators"):
        data.track(5, "00")
    with pytest.raises(ResultsError, match=r"no branch '22'.*'00'"):
        data.track(1, "22")


def test_reused_out_folder_keeps_no_stale_plans(scenario_file: Path, tmp_path: Path) -> None:
    scenario = load_scenario(scenario_file)
    out = tmp_path / "out"
    save_selection(select(scenario, actuator_counts=(1, 2), workers=1), out)
    assert {p.parent.name for p in (out / "plans").glob("n*/*.csv")} == {"n1", "n2"}
    save_selection(select(scenario, actuator_counts=(2,), workers=1), out)
    # 4 branches, one plan each, for the one count of the second run.
    plans = sorted((out / "plans").glob("n*/*.csv"))
    assert {p.parent.name for p in plans} == {"n2"} and len(plans) == 4


def test_results_error_is_a_catsim_error(tmp_path: Path) -> None:
    # One error family: same message as before, the file and field kept, pickled whole.
    err = ResultsError(tmp_path / "results.json", "tracks.2", "no branch '22'")
    assert isinstance(err, CatsimError)
    assert str(err) == f"{tmp_path / 'results.json'}: tracks.2: no branch '22'"
    assert str(ResultsError(tmp_path, None, "results folder not found")) == (
        f"{tmp_path}: results folder not found"
    )
    again = pickle.loads(pickle.dumps(err))
    assert type(again) is ResultsError and str(again) == str(err)
    assert (again.file, again.field, again.reason) == (err.file, err.field, err.reason)


def test_results_json_round_trip_is_exact(live: tuple[SelectionResult, Path]) -> None:
    # Read and written again, results.json is the same JSON (the format is unchanged).
    raw = json.loads((live[1] / "results.json").read_text(encoding="utf-8"))
    assert load_results(live[1]).to_dict() == raw


def test_track_dict_is_the_strict_json_of_the_dataclass(live: tuple[SelectionResult, Path]) -> None:
    """The one-pass conversion gives what ``strict_json(dataclasses.asdict(...))`` gives
    (the reference form, written here from the standard library), for every live track
    and a failure with an impassable part."""
    import dataclasses

    from catsim.planning.records import Impassable

    result, _ = live
    failed = TrackResult("b", 1, 3)
    failed.add(StepFailure.from_impassable(Impassable(7.8, 10.0, 10.0, 0.05, 0.15)))
    tracks = [t for by in result.tracks.values() for t in by.values()] + [failed]
    for track in tracks:
        got = track_to_dict(track)
        ref = strict_json(dataclasses.asdict(track))
        # Keys left out on purpose (3D-only fields of planar records, lumen fields of
        # other runs, a planar design's pattern) are absent; every key written agrees.
        for key, value in ref.items():
            if key == "steps":
                for g, r in zip(got["steps"], value, strict=True):
                    assert g == {k: v for k, v in r.items() if k in g}
            elif isinstance(value, dict):
                assert got[key] == {k: v for k, v in value.items() if k in got[key]}, key
                assert all(value[k] is None for k in value if k not in got[key]), key
            elif key in got:
                assert got[key] == value, key
