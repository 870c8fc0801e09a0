"""The CSV files of a results folder: ``summary.csv``, ``branches.csv`` and one plan
per trajectory under ``plans/``.

A plan's columns come from the fields of :class:`~catsim.planning.tracking.StepRecord`
(:func:`plan_header`): a new field becomes a new column. Names carry the unit of the
scenario (method.md section 0): a point ``p`` gives ``p_x_cm, p_y_cm``, the moments
one column per actuator (``M_1, M_2, ...`` and ``dM_1, ...`` for their changes).
"""

from __future__ import annotations

import csv
import dataclasses
import math
import operator
import re
import typing
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from catsim.io.atomic import atomic_open
from catsim.planning.records import StepFailure, StepRecord, TrackResult

if TYPE_CHECKING:
    from catsim.planning.records import ActuatorSummary

__all__ = [
    "BRANCHES_FILE",
    "BRANCH_COLUMNS",
    "SUMMARY_FILE",
    "SUMMARY_KEYS",
    "plan_csv_path",
    "plan_header",
    "plan_rows",
    "write_csv",
    "write_tables",
]

SUMMARY_FILE = "summary.csv"
BRANCHES_FILE = "branches.csv"

#: Columns of ``summary.csv`` and keys of a ``by_actuators`` row in ``results.json``:
#: the :class:`~catsim.planning.selection.ActuatorSummary` fields and its success rate,
#: in the order of the printed table.
SUMMARY_KEYS = (
    "n",
    "success_rate",
    "mean_time_s",
    "mean_full_time_s",
    "mean_discrepancy_cm",
    "branches_passed",
    "branches_total",
    "steps_solved",
)

#: Per-actuator columns: field -> column prefix (1-based actuator index appended).
_PER_ACTUATOR = {"moments": "M", "moment_change": "dM"}
#: Fields whose name already says their unit, or that have none of their own.
_NO_UNIT_SUFFIX = ("step", "evaluations", "objective", "time_s")


def _unit_suffix(name: str) -> str:
    if name in _NO_UNIT_SUFFIX:
        return ""
    return "_rad" if name.endswith("heading") else "_cm"


def _plan_columns(n_actuators: int) -> list[tuple[str, Callable[[StepRecord], Any]]]:
    """(column, value) per plan column, from the fields of :class:`StepRecord`."""
    hints = typing.get_type_hints(StepRecord)
    columns: list[tuple[str, Callable[[StepRecord], Any]]] = []
    for f in dataclasses.fields(StepRecord):
        get = operator.attrgetter(f.name)
        if f.name in _PER_ACTUATOR:
            names = [f"{_PER_ACTUATOR[f.name]}_{i}" for i in range(1, n_actuators + 1)]
        elif typing.get_origin(hints[f.name]) is tuple:  # a point (x, y)
            names = [f"{f.name}_{axis}{_unit_suffix(f.name)}" for axis in "xy"]
        else:
            columns.append((f.name + _unit_suffix(f.name), get))
            continue
        columns += [(name, lambda s, get=get, i=i: get(s)[i]) for i, name in enumerate(names)]
    return columns


def plan_header(n_actuators: int) -> list[str]:
    """Columns of a plan CSV for ``n_actuators`` actuators (moments in N·m, lengths in cm)."""
    return [name for name, _ in _plan_columns(int(n_actuators))]


def plan_rows(track: TrackResult) -> list[list[Any]]:
    """Rows of the plan CSV of ``track``, one per :class:`StepRecord`, in header order."""
    columns = _plan_columns(track.n_actuators)
    return [[value(s) for _, value in columns] for s in track.steps]


def _failure_value(key: str) -> Callable[[TrackResult, float], Any]:
    def value(track: TrackResult, share: float) -> Any:
        f: StepFailure | None = track.failure
        return "" if f is None else getattr(f, key)

    return value


#: Columns of ``branches.csv``: (name, value of a trajectory and its time share).
BRANCH_COLUMNS: tuple[tuple[str, Callable[[TrackResult, float], Any]], ...] = (
    ("n", lambda t, share: t.n_actuators),
    ("branch", lambda t, share: t.branch),
    ("success", lambda t, share: int(t.success)),
    ("steps_completed", lambda t, share: t.steps_completed),
    ("n_targets", lambda t, share: t.n_targets),
    ("total_time_s", lambda t, share: t.total_time_s),
    ("time_share_s", lambda t, share: share),
    ("discrepancy_cm", lambda t, share: t.discrepancy),
    ("failed_step", _failure_value("step")),
    ("broken", lambda t, share: "" if t.failure is None else "+".join(t.failure.broken)),
    ("failure_d_tip_cm", _failure_value("d_tip")),
    ("failure_d_body_mean_cm", _failure_value("d_body_mean")),
    ("failure_d_body_max_cm", _failure_value("d_body_max")),
)


def _branch_file_id(branch: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", branch) or "_"


def plan_csv_path(n: int, branch: str) -> Path:
    """Relative path of the plan CSV of ``branch`` with ``n`` actuators."""
    return Path("plans") / f"n{int(n)}" / f"branch_{_branch_file_id(branch)}.csv"


def _cell(value: Any) -> Any:
    # Python's str(float) is the shortest repr that reads back to the same float.
    if isinstance(value, float) and not math.isfinite(value):
        return ""
    if value is None:
        return ""
    return value


def write_csv(path: Path, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
    """Write one CSV file (non-finite numbers and None as empty cells)."""
    with atomic_open(path, newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        for row in rows:
            writer.writerow([_cell(v) for v in row])


def write_tables(
    out: Path,
    summary: Sequence[ActuatorSummary],
    tracks: dict[int, dict[str, TrackResult]],
    time_share_s: dict[int, dict[str, float]],
) -> None:
    """Write ``summary.csv``, ``branches.csv`` and every plan CSV into ``out``.

    Reusing a results folder: the plans of an earlier run, which may hold actuator
    counts or branches this run does not have, are removed first -- only plan CSVs
    written by catsim, and only where an earlier ``results.json`` marks the folder.
    """
    if (out / "results.json").is_file():
        for old in (out / "plans").glob("n*/branch_*.csv"):
            old.unlink(missing_ok=True)  # another writer may have removed it already
    write_csv(
        out / SUMMARY_FILE,
        SUMMARY_KEYS,
        [[getattr(row, k) for k in SUMMARY_KEYS] for row in summary],
    )
    branch_rows = []
    for n, by_branch in tracks.items():
        for b, track in by_branch.items():
            share = time_share_s.get(n, {}).get(b, math.nan)
            branch_rows.append([value(track, share) for _, value in BRANCH_COLUMNS])
            write_csv(out / plan_csv_path(n, b), plan_header(n), plan_rows(track))
    write_csv(out / BRANCHES_FILE, [name for name, _ in BRANCH_COLUMNS], branch_rows)
