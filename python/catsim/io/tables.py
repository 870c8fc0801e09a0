"""The CSV files of a results folder: ``summary.csv``, ``branches.csv`` and one plan
per trajectory under ``plans/``.

A plan's columns come from the fields of :class:`~catsim.planning.tracking.StepRecord`
(:func:`plan_header`): a new field becomes a new column. Names carry the unit of the
scenario (method.md section 0): a point ``p`` gives ``p_x_cm, p_y_cm`` (and ``p_z_cm``
in a 3D run), the moments one column per actuator (``M_1, M_2, ...`` and ``dM_1, ...``
for their changes). A 3D run adds the base frame (``base_frame_11 .. base_frame_33``,
row and column of the 3x3 matrix whose columns are e1 e2 t) and the roll in degrees;
a 2D run's plan has exactly the columns it had before 3D existed.

A run with non-planar designs (method.md section 7) adds a ``pattern`` column after
``n`` to ``summary.csv`` and ``branches.csv``, and writes its plans under
``plans/n<N>-<pattern>/``; a planar run's files are as before.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import io
import math
import operator
import re
import typing
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from catsim.io.atomic import atomic_open, atomic_write
from catsim.io.memo import SaveMemo, once
from catsim.planning.records import StepFailure, StepRecord, TrackResult

if TYPE_CHECKING:
    from catsim.planning.records import ActuatorSummary

__all__ = [
    "BRANCHES_FILE",
    "BRANCH_COLUMNS",
    "SUMMARY_FILE",
    "SUMMARY_KEYS",
    "SUMMARY_KEYS_REQUIRED",
    "branch_columns",
    "plan_csv_path",
    "plan_header",
    "plan_rows",
    "plan_text",
    "summary_keys",
    "write_csv",
    "write_tables",
]

SUMMARY_FILE = "summary.csv"
BRANCHES_FILE = "branches.csv"

#: Keys every ``by_actuators`` row of ``results.json`` has, also in files written
#: before designs had patterns and plans reported their largest moment and strain.
SUMMARY_KEYS_REQUIRED = (
    "n",
    "success_rate",
    "mean_time_s",
    "mean_full_time_s",
    "mean_discrepancy_cm",
    "branches_passed",
    "branches_total",
    "steps_solved",
)

#: Columns of ``summary.csv`` and keys of a ``by_actuators`` row in ``results.json``:
#: the :class:`~catsim.planning.selection.ActuatorSummary` fields and its success rate,
#: in the order of the printed table (a run with patterns adds ``pattern``, see
#: :func:`summary_keys`). ``max_strain`` is r |M| / (E I), a fraction (method.md 9).
SUMMARY_KEYS = (*SUMMARY_KEYS_REQUIRED, "max_moment_Nm", "max_strain")


def summary_keys(patterned: bool) -> tuple[str, ...]:
    """The summary columns of a run: with ``pattern`` after ``n`` when it has
    non-planar designs."""
    return (SUMMARY_KEYS[0], "pattern", *SUMMARY_KEYS[1:]) if patterned else SUMMARY_KEYS


#: Per-actuator columns: field -> column prefix (1-based actuator index appended).
_PER_ACTUATOR = {"moments": "M", "moment_change": "dM"}
#: Fields whose name already says their unit, or that have none of their own.
_NO_UNIT_SUFFIX = ("step", "evaluations", "objective", "time_s")


def _unit_suffix(name: str) -> str:
    if name in _NO_UNIT_SUFFIX or name.endswith("_deg"):
        return ""
    return "_rad" if name.endswith("heading") else "_cm"


#: The 3x3 base frame, row-major: columns base_frame_<row><column>.
_FRAME_COLUMNS = [f"{r}{c}" for r in "123" for c in "123"]


def _plan_columns(
    n_actuators: int, dim: int = 2, lumen: bool = False
) -> list[tuple[str, Callable[[StepRecord], Any]]]:
    """(column, value) per plan column, from the fields of :class:`StepRecord`."""
    hints = typing.get_type_hints(StepRecord)
    columns: list[tuple[str, Callable[[StepRecord], Any]]] = []
    for f in dataclasses.fields(StepRecord):
        if f.metadata.get("only_3d") and dim != 3:
            continue
        if f.metadata.get("only_lumen") and not lumen:
            continue
        get = operator.attrgetter(f.name)
        if f.name in _PER_ACTUATOR:
            names = [f"{_PER_ACTUATOR[f.name]}_{i}" for i in range(1, n_actuators + 1)]
        elif f.name == "base_frame":
            names = [f"{f.name}_{rc}" for rc in _FRAME_COLUMNS]
        elif typing.get_origin(hints[f.name]) is tuple:  # a point (x, y) or (x, y, z)
            names = [f"{f.name}_{axis}{_unit_suffix(f.name)}" for axis in "xyz"[:dim]]
        else:
            columns.append((f.name + _unit_suffix(f.name), get))
            continue
        columns += [(name, lambda s, get=get, i=i: get(s)[i]) for i, name in enumerate(names)]
    return columns


def plan_header(n_actuators: int, dim: int = 2, lumen: bool = False) -> list[str]:
    """Columns of a plan CSV for ``n_actuators`` actuators in a ``dim``-D run (moments
    in N·m, lengths in cm, roll in degrees; ``wall_excess_cm`` with the lumen clearance)."""
    return [name for name, _ in _plan_columns(int(n_actuators), int(dim), bool(lumen))]


def _dim(track: TrackResult) -> int:
    return 3 if any(s.is_3d for s in track.steps) else 2


def plan_rows(track: TrackResult) -> list[list[Any]]:
    """Rows of the plan CSV of ``track``, one per :class:`StepRecord`, in header order."""
    columns = _plan_columns(track.n_actuators, _dim(track), track.clearance == "lumen")
    return [[value(s) for _, value in columns] for s in track.steps]


#: Field types whose cells are numbers (or empty): written without the csv module.
_NUMERIC = {int, float, float | None, tuple[float, ...], tuple[float, ...] | None}


@functools.cache
def _plan_layout(
    n_actuators: int, dim: int, lumen: bool
) -> tuple[str, Callable[[StepRecord], tuple[Any, ...]], tuple[int | None, ...]] | None:
    """A plan's header line, the getter of its fields and, per field, the number of
    values it has in a row (None: one value); None when a field is not numeric (its
    cells may need the quoting of the csv module)."""
    hints = typing.get_type_hints(StepRecord)
    names, widths = [], []
    for f in dataclasses.fields(StepRecord):
        if (f.metadata.get("only_3d") and dim != 3) or (f.metadata.get("only_lumen") and not lumen):
            continue
        if hints[f.name] not in _NUMERIC:
            return None
        names.append(f.name)
        if f.name in _PER_ACTUATOR:
            widths.append(n_actuators)
        elif f.name == "base_frame":
            widths.append(len(_FRAME_COLUMNS))
        elif typing.get_origin(hints[f.name]) is tuple:
            widths.append(dim)
        else:
            widths.append(None)
    header = ",".join(plan_header(n_actuators, dim, lumen))
    return header, operator.attrgetter(*names), tuple(widths)


def _plan_line(values: tuple[Any, ...], widths: tuple[int | None, ...]) -> str:
    """One plan row as csv.writer writes it (the cells of :func:`_cell`)."""
    cells: list[Any] = []
    for v, k in zip(values, widths, strict=True):
        if k is None:
            cells.append(v)
        elif len(v) == k:
            cells.extend(v)
        else:  # the columns of the header, as plan_rows would index them
            raise IndexError(f"expected {k} values, got {v!r}")
    line = ",".join(map(str, cells))
    # Only nan, inf and None hold an "n" among str() of numbers: those cells are empty.
    if "n" in line:
        line = ",".join(str(_cell(c)) for c in cells)
    return line


def plan_text(
    track: TrackResult,
    lines: dict[int, tuple[StepRecord, str]] | None = None,
    dim: int | None = None,
) -> str:
    """The plan CSV of ``track`` as text: what :func:`write_csv` writes for
    :func:`plan_header` and :func:`plan_rows`, a row at a time.

    ``lines`` memoises rows by the ``id`` of their step record (branches that share a
    prefix share its records; each entry keeps its record, so an id is never reused
    while the memo lives); only for tracks of one plan layout (count, ``dim``,
    clearance). ``dim`` is the track's dimension when the caller knows it.
    """
    dim, lumen = _dim(track) if dim is None else dim, track.clearance == "lumen"
    layout = _plan_layout(track.n_actuators, dim, lumen)
    if layout is None:
        out = io.StringIO(newline="")
        writer = csv.writer(out)
        writer.writerow(plan_header(track.n_actuators, dim, lumen))
        for row in plan_rows(track):
            writer.writerow([_cell(v) for v in row])
        return out.getvalue()
    header, get, widths = layout
    memo: dict[int, tuple[StepRecord, str]] = {} if lines is None else lines

    def line(s: StepRecord) -> str:
        return _plan_line(get(s), widths)

    rows = [header, *(once(memo, s, line) for s in track.steps)]
    rows.append("")  # the last row ends with a line break too
    return "\r\n".join(rows)


def _failure_value(key: str) -> Callable[[TrackResult, float], Any]:
    def value(track: TrackResult, share: float) -> Any:
        f: StepFailure | None = track.failure
        return "" if f is None else getattr(f, key)

    return value


#: Columns of ``branches.csv`` before the largest moment and strain: (name, value of
#: a trajectory and its time share). See :func:`branch_columns` for the full list.
BRANCH_COLUMNS: tuple[tuple[str, Callable[[TrackResult, float], Any]], ...] = (
    ("n", lambda t, share: t.n_actuators),
    ("branch", lambda t, share: t.branch),
    ("success", lambda t, share: int(t.success)),
    ("steps_completed", lambda t, share: t.steps_completed),
    ("n_targets", lambda t, share: t.n_targets),
    ("total_time_s", lambda t, share: t.total_time_s),
    ("time_share_s", lambda t, share: share),
    ("discrepancy_cm", lambda t, share: t.discrepancy),
    ("plan_source", lambda t, share: t.plan_source),
    ("failed_step", _failure_value("step")),
    ("broken", lambda t, share: "" if t.failure is None else "+".join(t.failure.broken)),
    ("failure_d_tip_cm", _failure_value("d_tip")),
    ("failure_d_body_mean_cm", _failure_value("d_body_mean")),
    ("failure_d_body_max_cm", _failure_value("d_body_max")),
)


def branch_columns(
    patterned: bool, strain_per_moment: float
) -> list[tuple[str, Callable[[TrackResult, float], Any]]]:
    """The columns of ``branches.csv``: :data:`BRANCH_COLUMNS` (with ``pattern`` after
    ``n`` for a run with patterns), then the plan's largest |M_i| (N·m) and surface
    strain r |M_i| / (E I) (``strain_per_moment`` = r / (E I), 1/(N·m))."""
    cols = list(BRANCH_COLUMNS)
    if patterned:
        cols.insert(1, ("pattern", lambda t, share: t.pattern))
    cols.append(("max_moment_Nm", lambda t, share: t.max_moment_Nm))
    cols.append(("max_strain", lambda t, share: t.max_moment_Nm * strain_per_moment))
    return cols


def _branch_file_id(branch: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", branch) or "_"


def plan_csv_path(n: int, branch: str) -> Path:
    """Relative path of the plan CSV of ``branch`` with design ``n`` (an actuator
    count: ``plans/n3/``; a design with a pattern: ``plans/n3-helical/``)."""
    from catsim.planning.designs import Design

    design_id = _branch_file_id(Design(n).file_id)
    return Path("plans") / f"n{design_id}" / f"branch_{_branch_file_id(branch)}.csv"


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
    strain_per_moment: float = math.nan,
    memo: SaveMemo | None = None,
) -> None:
    """Write ``summary.csv``, ``branches.csv`` and every plan CSV into ``out``.

    ``strain_per_moment`` is r / (E I) in 1/(N·m) for the strain column of
    ``branches.csv``. ``memo`` is the :class:`SaveMemo` of the save (one is made when
    not given).

    Reusing a results folder: the plans of an earlier run, which may hold actuator
    counts or branches this run does not have, are removed first -- only plan CSVs
    written by catsim, and only where an earlier ``results.json`` marks the folder.
    """
    if (out / "results.json").is_file():
        for old in (out / "plans").glob("n*/branch_*.csv"):  # n3/ and n3-helical/
            old.unlink(missing_ok=True)  # another writer may have removed it already
    patterned = any(row.pattern != "planar" for row in summary) or any(
        t.pattern != "planar" for by_branch in tracks.values() for t in by_branch.values()
    )
    keys = summary_keys(patterned)
    write_csv(out / SUMMARY_FILE, keys, [[getattr(row, k) for k in keys] for row in summary])
    columns = branch_columns(patterned, strain_per_moment)
    memo = SaveMemo() if memo is None else memo
    branch_rows = []
    made: set[Path] = set()
    for n, by_branch in tracks.items():
        for b, track in by_branch.items():
            share = time_share_s.get(n, {}).get(b, math.nan)
            facts = memo.facts(track)
            branch_rows.append([value(facts, share) for _, value in columns])
            same = track.design == n and track.branch == b  # the facts' path is the track's
            path = out / (facts.plan_csv if same else plan_csv_path(n, b))
            if path.parent not in made:
                path.parent.mkdir(parents=True, exist_ok=True)
                made.add(path.parent)
            key = (track.n_actuators, facts.dim, track.clearance == "lumen")
            text = plan_text(track, memo.lines.setdefault(key, {}), facts.dim)
            atomic_write(path, text.encode("utf-8"))
    write_csv(out / BRANCHES_FILE, [name for name, _ in columns], branch_rows)
