"""The fast writers of a results folder (issue 14): ``results.json`` by orjson, plan
CSVs a row at a time, shared step records converted once, store units as text.

Every expected value is written here by hand or comes from a reference written here
from the standard library (``json.dumps``, ``csv.writer``, ``dataclasses.asdict``),
not from the code under test.
"""

from __future__ import annotations

import collections
import csv
import dataclasses
import io
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from catsim.io import load_results, save_selection
from catsim.io.encoding import json_bytes, strict_json
from catsim.io.run_units import decode_outcome, encode_outcome, encode_outcome_text
from catsim.io.store import RunStore
from catsim.io.tables import branch_columns, plan_header, plan_rows, plan_text
from catsim.planning.records import Impassable, TrackState
from catsim.planning.selection import SelectionResult, select
from catsim.planning.tracking import StepFailure, StepRecord, TrackResult
from catsim.planning.walk import GroupOutcome
from catsim.scenario import load_scenario


@pytest.fixture(scope="module")
def live(
    small_tree_file: Callable[..., Path], tmp_path_factory: pytest.TempPathFactory
) -> tuple[SelectionResult, Path, list[GroupOutcome]]:
    units: list[GroupOutcome] = []
    result = select(load_scenario(small_tree_file("tree4")), workers=1, on_unit=units.append)
    out = save_selection(result, tmp_path_factory.mktemp("results") / "run")
    return result, out, units


def _same_float(a: float, b: float) -> bool:
    """Bit for bit, NaN equal to NaN and -0.0 not equal to 0.0."""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)


# ------------------------------------------------------------------------ json_bytes


def test_json_bytes_writes_strict_json_of_every_kind_of_value() -> None:
    @dataclasses.dataclass
    class Part:
        a: float
        b: tuple[int, ...]

    point = collections.namedtuple("point", "x y")
    value = {
        "nan": math.nan,
        "inf": (math.inf, -math.inf, 1.0),
        "np": [np.float64(0.5), np.int64(7), np.array([1.0, np.nan]), np.bool_(True)],
        "path": Path("plans") / "n3",
        "part": Part(2.5, (1, 2)),
        "named": point(1, 2),
        "text": "N·m",
        "none": None,
        "flag": False,
    }
    expected = {
        "nan": None,
        "inf": [None, None, 1.0],
        "np": [0.5, 7, [1.0, None], True],
        "path": "plans/n3",
        "part": {"a": 2.5, "b": [1, 2]},
        "named": [1, 2],
        "text": "N·m",
        "none": None,
        "flag": False,
    }
    data = json_bytes(value)
    assert b"NaN" not in data and b"Infinity" not in data
    assert json.loads(data.decode("utf-8")) == expected
    assert "N·m".encode() in data  # UTF-8, not \\u escapes


def test_json_bytes_floats_read_back_bit_for_bit() -> None:
    hard = [0.1 + 0.2, -0.0, 5e-324, 1.7976931348623157e308, 1 / 3, 1e-5, 1e22, 2.0**-1074]
    got = json.loads(json_bytes(hard))
    assert all(_same_float(a, b) for a, b in zip(hard, got, strict=True))


def test_json_bytes_falls_back_to_the_standard_library() -> None:
    # orjson refuses integers beyond 64 bits and keys that are not strings: the same
    # JSON is then written by json (what strict_json would give).
    value = {"big": 2**70, 3: [math.nan], "x": (1.5,)}
    assert json.loads(json_bytes(value)) == {"big": 1180591620717411303424, "3": [None], "x": [1.5]}


def test_json_bytes_refuses_unknown_types() -> None:
    with pytest.raises(TypeError, match="cannot write object"):
        json_bytes({"x": object()})


# --------------------------------------------------------------------- results.json


def test_live_run_shares_step_records(live: tuple[SelectionResult, Path, list[Any]]) -> None:
    # The premise of the memo: branches of a shared prefix hold the same objects.
    steps = [s for by in live[0].tracks.values() for t in by.values() for s in t.steps]
    assert len({id(s) for s in steps}) < len(steps)


def test_results_json_steps_are_the_strict_json_of_each_record(
    live: tuple[SelectionResult, Path, list[Any]],
) -> None:
    """Every step of every track in the file equals strict_json(asdict(record)) (the
    reference, from the standard library) without the 3D and lumen fields of a planar
    run, shared records included."""
    result, out, _ = live
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    left_out = {"base_frame", "roll_deg", "roll_change_deg", "wall_excess"}
    for n, by_branch in result.tracks.items():
        for b, track in by_branch.items():
            written = data["tracks"][str(n)][b]["steps"]
            assert len(written) == len(track.steps)
            for got, record in zip(written, track.steps, strict=True):
                ref = strict_json(dataclasses.asdict(record))
                assert got == {k: v for k, v in ref.items() if k not in left_out}


def test_results_json_track_keys_and_derived_numbers(
    live: tuple[SelectionResult, Path, list[Any]],
) -> None:
    result, out, _ = live
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    for n, by_branch in result.tracks.items():
        for b, track in by_branch.items():
            got = data["tracks"][str(n)][b]
            moments = [abs(m) for s in track.steps for m in s.moments]
            assert got["max_moment_Nm"] == (max(moments) if moments else 0.0)
            assert got["steps_completed"] == len(track.steps)
            assert got["evaluations"] == sum(s.evaluations for s in track.steps) + (
                track.failure.evaluations if track.failure else 0
            )
            assert got["plan_csv"] == f"plans/n{n}/branch_{b}.csv"
            assert got["success"] == (track.failure is None and len(track.steps) == track.n_targets)
            if track.failure is None:
                assert got["failure"] is None
            else:
                ref = strict_json(dataclasses.asdict(track.failure))
                assert got["failure"] == {
                    k: v
                    for k, v in ref.items()
                    if k not in ("wall_excess", "impassable") or v is not None
                }


def test_results_json_written_by_the_old_writer_still_loads(
    live: tuple[SelectionResult, Path, list[Any]], tmp_path: Path
) -> None:
    # Files written before (json.dumps with indent=1) read back to the same run.
    _, out, _ = live
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    (tmp_path / "results.json").write_text(
        json.dumps(data, indent=1, allow_nan=False, ensure_ascii=False) + "\n", encoding="utf-8"
    )
    old, new = load_results(tmp_path), load_results(out)
    assert old.tracks == new.tracks
    assert old.by_actuators == new.by_actuators
    assert old.to_dict() == new.to_dict() == data


# ------------------------------------------------------------------------ plan CSVs


def _csv_reference(track: TrackResult) -> str:
    """The plan CSV as csv.writer writes it, non-finite numbers and None as empty cells."""
    out = io.StringIO(newline="")
    writer = csv.writer(out)
    dim = 3 if track.steps[0].is_3d else 2
    writer.writerow(plan_header(track.n_actuators, dim, track.clearance == "lumen"))
    for row in plan_rows(track):
        writer.writerow(
            ["" if v is None or (isinstance(v, float) and not math.isfinite(v)) else v for v in row]
        )
    return out.getvalue()


def _record(step: int, **changes: Any) -> StepRecord:
    base = StepRecord(
        step=step,
        target_arc=0.1 * step,
        target=(0.1 * step, 1 / 3),
        moments=(0.5, -0.0),
        moment_change=(1e-300, 2.5e-17),
        insertion_step=0.2,
        depth=0.2 * step,
        base=(0.0, -1.8),
        base_heading=math.pi / 2,
        tip=(0.1, 0.2),
        tip_heading=1.5,
        d_tip=1e-3,
        d_body_mean=0.01,
        d_body_max=0.03,
        objective=0.011,
        evaluations=40 + step,
        time_s=0.25,
    )
    return dataclasses.replace(base, **changes)


def test_plan_text_equals_the_csv_module_with_empty_non_finite_cells() -> None:
    track = TrackResult(
        "01",
        2,
        3,
        [
            _record(1),
            _record(2, d_tip=math.nan, d_body_max=math.inf, objective=-math.inf),
            _record(3, base=(math.nan, math.nan), base_heading=math.nan),
        ],
    )
    text = plan_text(track)
    assert text == _csv_reference(track)
    lines = text.split("\r\n")
    assert lines[-1] == "" and len(lines) == 5  # header, 3 rows, the last line break
    # d_tip_cm, d_body_max_cm and objective of row 2 are empty; the rest is str(value).
    header = lines[0].split(",")
    row2 = dict(zip(header, lines[2].split(","), strict=True))
    assert (row2["d_tip_cm"], row2["d_body_max_cm"], row2["objective"]) == ("", "", "")
    assert (row2["M_1"], row2["M_2"], row2["dM_1"]) == ("0.5", "-0.0", "1e-300")


def test_plan_text_of_a_3d_run() -> None:
    frame = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    steps = [
        _record(
            i,
            target=(0.1, 0.2, 0.3),
            base=(0.0, 0.0, -1.8),
            tip=(0.1, 0.2, 0.3),
            base_frame=frame,
            roll_deg=5.0 * i,
            roll_change_deg=5.0,
        )
        for i in (1, 2)
    ]
    track = TrackResult("0", 2, 2, steps)
    text = plan_text(track)
    assert text == _csv_reference(track)
    assert "base_frame_33" in text.split("\r\n")[0] and "roll_deg" in text.split("\r\n")[0]


def test_plan_text_of_a_lumen_run_leaves_an_unset_wall_excess_empty() -> None:
    steps = [_record(1, wall_excess=-0.0125), _record(2, wall_excess=None)]
    track = TrackResult("0", 2, 2, steps, clearance="lumen")
    text = plan_text(track)
    assert text == _csv_reference(track)
    rows = [line.split(",") for line in text.split("\r\n")[:3]]
    assert rows[0][-1] == "wall_excess_cm" and [rows[1][-1], rows[2][-1]] == ["-0.0125", ""]


def test_plan_text_memo_gives_each_track_its_own_rows() -> None:
    # Two branches sharing their first two records, then each its own third step.
    shared = [_record(1), _record(2)]
    a = TrackResult("a", 2, 3, [*shared, _record(3, d_tip=0.5)])
    b = TrackResult("b", 2, 3, [*shared, _record(3, d_tip=0.7)])
    memo: dict[int, tuple[StepRecord, str]] = {}
    texts = [plan_text(a, memo), plan_text(b, memo)]
    assert texts == [_csv_reference(a), _csv_reference(b)]
    assert len(memo) == 4  # two shared rows, one own row each


def test_saved_plan_files_equal_the_csv_module(
    live: tuple[SelectionResult, Path, list[Any]],
) -> None:
    result, out, _ = live
    for n, by_branch in result.tracks.items():
        for b, track in by_branch.items():
            if track.steps:
                written = (out / f"plans/n{n}/branch_{b}.csv").read_bytes().decode("utf-8")
                assert written == _csv_reference(track)


def test_branches_csv_equals_the_columns_of_each_track(
    live: tuple[SelectionResult, Path, list[Any]],
) -> None:
    # The columns read from each TrackResult itself, written by csv.writer (the
    # reference), against the file written from the save's precomputed facts.
    result, out, _ = live
    run = load_results(out)
    columns = branch_columns(False, run.strain_per_moment)
    ref = io.StringIO(newline="")
    writer = csv.writer(ref)
    writer.writerow([name for name, _ in columns])
    for n, by_branch in result.tracks.items():
        for b, track in by_branch.items():
            row = [value(track, run.time_share_s[n][b]) for _, value in columns]
            writer.writerow(
                [
                    "" if v is None or (isinstance(v, float) and not math.isfinite(v)) else v
                    for v in row
                ]
            )
    assert (out / "branches.csv").read_bytes().decode("utf-8") == ref.getvalue()


# --------------------------------------------------------------------- store units


def _as_json(value: Any) -> str:
    # The store's own writer before put_text (compact, NaN kept).
    return json.dumps(value, separators=(",", ":"), ensure_ascii=False)


def _same_json(a: Any, b: Any) -> bool:
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same_json(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same_json(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float):
        return _same_float(a, b)
    return type(a) is type(b) and a == b


def test_encode_outcome_text_is_the_json_of_encode_outcome(
    live: tuple[SelectionResult, Path, list[GroupOutcome]],
) -> None:
    units = live[2]
    assert units  # the run computed its units
    for unit in units:
        assert _same_json(
            json.loads(encode_outcome_text(unit)), json.loads(_as_json(encode_outcome(unit)))
        )


def test_encode_outcome_text_keeps_a_non_finite_state_and_a_failure(tmp_path: Path) -> None:
    state = TrackState(
        moments=np.array([math.nan, -0.0]),
        depth=math.inf,
        base=np.array([0.1 + 0.2, 5e-324]),
        heading=1 / 3,
        steps_done=2,
        last_action=np.array([1.0, 2.0, 0.2]),
    )
    failure = StepFailure.from_impassable(Impassable(7.8, 10.0, 10.0, 0.05, 0.15))
    child = GroupOutcome(2, (1,), [_record(3)], failure, state, [])
    unit = GroupOutcome(
        2, (0, 1), [_record(1), _record(2, d_tip=math.nan)], None, state, [(1,)], [child]
    )
    text = encode_outcome_text(unit)
    assert "NaN" in text and "Infinity" in text  # in the state, as the store keeps it
    assert _same_json(json.loads(text), json.loads(_as_json(encode_outcome(unit))))
    with RunStore.create(tmp_path, {"h": 1}) as store:
        store.put_text("group", unit.key, text)
    with RunStore.open(tmp_path) as store:
        back = decode_outcome(store.units("group")[unit.key])
    assert math.isnan(back.state.moments[0]) and _same_float(back.state.moments[1], -0.0)
    assert back.state.depth == math.inf and back.state.base[1] == 5e-324
    assert back.solved[0].failure == failure
    assert back.records[0] == unit.records[0]
    assert math.isnan(back.records[1].d_tip)  # written null (strict), read back NaN
