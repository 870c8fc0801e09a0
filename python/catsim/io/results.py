"""Results folders: ``results.json`` plus CSV tables, written and read back.

A results folder holds everything needed to reproduce and inspect a run:

``results.json``
    The scenario as loaded (:meth:`Scenario.to_dict`), the catsim and dependency
    versions, the optimiser and its options, the seed and run settings, the summary
    table (``by_actuators``), the selected design, and for every actuator count and
    branch the full per-step plan, the distances and the failure, if any. Strict JSON:
    non-finite numbers are written as ``null`` and read back as NaN.
``summary.csv``
    The summary table, one row per actuator count.
``branches.csv``
    One row per (actuator count, branch): outcome, failing step, broken limit.
``plans/n<N>/branch_<ID>.csv``
    The executed plan of one trajectory, one row per completed step.

Everything the command line prints can be rebuilt from ``results.json`` alone
(:func:`load_results`, :func:`summary_from_results`, :func:`tracks_from_results`).

Units follow the scenario (method.md section 0): lengths in cm, moments in N·m,
angles in rad, times in s. They are also recorded under the ``units`` key.
"""

from __future__ import annotations

import csv
import dataclasses
import datetime
import json
import math
import platform
import re
from collections.abc import Mapping, Sequence
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

from catsim.planning.tracking import StepFailure, StepRecord, TrackResult

if TYPE_CHECKING:
    from catsim.planning.selection import ActuatorSummary, SelectionResult
    from catsim.scenario import Scenario

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "RESULTS_FILE",
    "ResultsError",
    "default_out_dir",
    "load_results",
    "plan_csv_path",
    "plan_header",
    "plan_rows",
    "save_results",
    "save_selection",
    "save_track",
    "selection_from_results",
    "selection_to_dict",
    "step_from_dict",
    "step_to_dict",
    "strict_json",
    "summary_from_results",
    "track_from_dict",
    "track_from_results",
    "track_run_to_dict",
    "track_summary",
    "track_to_dict",
    "tracks_from_results",
    "versions",
]

FORMAT = "catsim-results"
FORMAT_VERSION = 1
RESULTS_FILE = "results.json"

#: Units of the per-step fields of ``results.json``.
UNITS = {
    "length": "cm",
    "moment": "N·m",
    "angle": "rad",
    "time": "s",
    "objective": "cm (d_tip + gamma * d_body_mean)",
}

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

_REQUIRED = (
    "format",
    "format_version",
    "kind",
    "complete",
    "scenario",
    "optimizer",
    "seed",
    "actuator_counts",
    "branch_ids",
    "by_actuators",
    "selected_actuators",
    "tracks",
)


class ResultsError(ValueError):
    """A results folder or ``results.json`` that cannot be read.

    The message names the file and, where there is one, the offending field
    (dotted path, e.g. ``tracks.2.01101.steps[3].d_tip``).
    """

    def __init__(self, file: str | Path, field: str | None, reason: str) -> None:
        self.file = Path(file)
        self.field = field
        self.reason = reason
        where = f"{file}: {field}" if field else str(file)
        super().__init__(f"{where}: {reason}")


# ------------------------------------------------------------------------ basic pieces


def strict_json(value: Any) -> Any:
    """A deep copy of ``value`` that strict JSON can hold.

    Non-finite floats become ``None`` (JSON has no NaN), tuples become lists,
    numpy scalars and arrays become Python numbers and lists, paths become strings.
    """
    if isinstance(value, Mapping):
        return {str(k): strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(v) for v in value]
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Path):
        return str(value)
    if hasattr(value, "tolist"):  # numpy scalar or array
        return strict_json(value.tolist())
    raise TypeError(f"cannot write {type(value).__name__} to results.json: {value!r}")


def _float(value: Any) -> float:
    """A float read from JSON: ``null`` (written for NaN/inf) reads as NaN."""
    if value is None:
        return math.nan
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"expected a number or null, got {value!r}")
    return float(value)


def _int(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise TypeError(f"expected an integer, got {value!r}")
    return value


def versions() -> dict[str, str]:
    """Versions of catsim, numpy, cma, nlopt and Python, and the platform string."""
    from catsim import __version__

    out: dict[str, str] = {"catsim": __version__}  # the code actually imported
    for name in ("numpy", "cma", "nlopt", "rich", "matplotlib"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    out["python"] = platform.python_version()
    out["platform"] = platform.platform()
    return out


def default_out_dir(scenario_name: str, base: str | Path = "results") -> Path:
    """``results/<scenario>-<timestamp>``; a numeric suffix keeps it unused."""
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", scenario_name) or "scenario"
    candidate = Path(base) / f"{safe}-{stamp}"
    k = 2
    while candidate.exists():
        candidate = Path(base) / f"{safe}-{stamp}-{k}"
        k += 1
    return candidate


def _branch_file_id(branch: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", branch) or "_"


def plan_csv_path(n: int, branch: str) -> Path:
    """Relative path of the plan CSV of ``branch`` with ``n`` actuators."""
    return Path("plans") / f"n{int(n)}" / f"branch_{_branch_file_id(branch)}.csv"


# --------------------------------------------------------------- records to and from dicts


def step_to_dict(record: StepRecord) -> dict[str, Any]:
    """A :class:`StepRecord` as a JSON-ready dict with the dataclass field names."""
    return strict_json(dataclasses.asdict(record))


def step_from_dict(data: Mapping[str, Any]) -> StepRecord:
    """Inverse of :func:`step_to_dict` (``null`` reads as NaN)."""
    return StepRecord(
        step=_int(data["step"]),
        target_arc=_float(data["target_arc"]),
        target=(_float(data["target"][0]), _float(data["target"][1])),
        moments=tuple(_float(v) for v in data["moments"]),
        moment_change=tuple(_float(v) for v in data["moment_change"]),
        insertion_step=_float(data["insertion_step"]),
        depth=_float(data["depth"]),
        tip=(_float(data["tip"][0]), _float(data["tip"][1])),
        tip_heading=_float(data["tip_heading"]),
        d_tip=_float(data["d_tip"]),
        d_body_mean=_float(data["d_body_mean"]),
        d_body_max=_float(data["d_body_max"]),
        objective=_float(data["objective"]),
        evaluations=_int(data["evaluations"]),
        time_s=_float(data["time_s"]),
    )


def _failure_from_dict(data: Mapping[str, Any]) -> StepFailure:
    return StepFailure(
        step=_int(data["step"]),
        target_arc=_float(data["target_arc"]),
        d_tip=_float(data["d_tip"]),
        d_body_mean=_float(data["d_body_mean"]),
        d_body_max=_float(data["d_body_max"]),
        broken=tuple(str(b) for b in data["broken"]),
        action=tuple(_float(v) for v in data["action"]),
        evaluations=_int(data["evaluations"]),
        time_s=_float(data["time_s"]),
    )


def track_to_dict(track: TrackResult, time_share_s: float | None = None) -> dict[str, Any]:
    """One trajectory: the outcome, its derived numbers, the plan and the failure.

    Parameters
    ----------
    track : TrackResult
    time_share_s : float, optional
        The branch's share of the computation time when steps were shared with
        other branches (default: its full time).
    """
    return strict_json(
        {
            "branch": track.branch,
            "n_actuators": track.n_actuators,
            "n_targets": track.n_targets,
            "success": track.success,
            "steps_completed": track.steps_completed,
            "total_time_s": track.total_time_s,
            "time_share_s": track.total_time_s if time_share_s is None else time_share_s,
            "evaluations": track.evaluations,
            "discrepancy_cm": track.discrepancy,
            "plan_csv": plan_csv_path(track.n_actuators, track.branch).as_posix(),
            "steps": [step_to_dict(s) for s in track.steps],
            "failure": None if track.failure is None else dataclasses.asdict(track.failure),
        }
    )


def track_from_dict(data: Mapping[str, Any]) -> TrackResult:
    """Inverse of :func:`track_to_dict`: the :class:`TrackResult` (derived keys ignored)."""
    failure = data.get("failure")
    return TrackResult(
        branch=str(data["branch"]),
        n_actuators=_int(data["n_actuators"]),
        n_targets=_int(data["n_targets"]),
        steps=[step_from_dict(s) for s in data["steps"]],
        failure=None if failure is None else _failure_from_dict(failure),
    )


def _summary_to_dict(row: ActuatorSummary) -> dict[str, Any]:
    return {key: getattr(row, key) for key in SUMMARY_KEYS}


def track_summary(track: TrackResult) -> ActuatorSummary:
    """The one-row summary of a single trajectory (``catsim track``)."""
    from catsim.planning.selection import ActuatorSummary

    return ActuatorSummary(
        n=track.n_actuators,
        branches_passed=int(track.success),
        branches_total=1,
        mean_time_s=track.total_time_s,
        mean_full_time_s=track.total_time_s,
        mean_discrepancy_cm=track.discrepancy,
        steps_solved=track.steps_completed + (track.failure is not None),
    )


def _optimizer_record(name: str, options: Mapping[str, Any]) -> dict[str, Any]:
    """Optimiser name, options as given, and the plugin's full resolved options if known."""
    record: dict[str, Any] = {"name": name, "options": dict(options)}
    try:
        from catsim.optimizers.base import create_optimizer

        opts = getattr(create_optimizer(name, options), "options", None)
        if opts is not None and hasattr(opts, "as_dict"):
            record["resolved_options"] = opts.as_dict()
    except (ValueError, TypeError):  # results of a plugin no longer installed
        pass
    return record


def _header(
    kind: str, scenario: Scenario, complete: bool, command: Sequence[str] | None
) -> dict[str, Any]:
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "kind": kind,
        "complete": bool(complete),
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "command": None if command is None else list(command),
        "versions": versions(),
        "units": UNITS,
        "scenario": scenario.to_dict(),
    }


def selection_to_dict(
    result: SelectionResult, *, command: Sequence[str] | None = None
) -> dict[str, Any]:
    """The full ``results.json`` content of an actuator selection run.

    Parameters
    ----------
    result : SelectionResult
        Complete or partial (``complete`` False after Ctrl-C).
    command : sequence of str, optional
        The command line, recorded for reproduction.
    """
    data = _header("selection", result.scenario, result.complete, command)
    data.update(
        {
            "optimizer": _optimizer_record(result.optimizer, result.optimizer_options),
            "seed": result.seed,
            "actuator_counts": list(result.actuator_counts),
            "shared_prefixes": result.shared_prefixes,
            "workers": result.workers,
            "wall_time_s": result.wall_time_s,
            "branch_ids": list(result.branch_ids),
            "by_actuators": [_summary_to_dict(r) for r in result.summary()],
            "selected_actuators": result.selected_actuators,
            "tracks": {
                str(n): {
                    b: track_to_dict(t, result.time_share_s.get(n, {}).get(b))
                    for b, t in sorted(
                        result.tracks.get(n, {}).items(),
                        key=lambda kv: result.branch_ids.index(kv[0]),
                    )
                }
                for n in result.actuator_counts
            },
            "steps_solved": {str(n): v for n, v in result.steps_solved.items()},
        }
    )
    return strict_json(data)


def track_run_to_dict(
    track: TrackResult,
    scenario: Scenario,
    *,
    optimizer: str,
    optimizer_options: Mapping[str, Any],
    seed: int,
    wall_time_s: float,
    complete: bool = True,
    command: Sequence[str] | None = None,
) -> dict[str, Any]:
    """The ``results.json`` content of one trajectory (``catsim track``).

    Same schema as a selection with one actuator count and one branch;
    ``kind`` is ``"track"`` and ``selected_actuators`` is null.
    """
    data = _header("track", scenario, complete, command)
    data.update(
        {
            "optimizer": _optimizer_record(optimizer, optimizer_options),
            "seed": int(seed),
            "actuator_counts": [track.n_actuators],
            "shared_prefixes": False,
            "workers": 1,
            "wall_time_s": wall_time_s,
            "branch_ids": [track.branch],
            "by_actuators": [_summary_to_dict(track_summary(track))],
            "selected_actuators": None,
            "tracks": {str(track.n_actuators): {track.branch: track_to_dict(track)}},
            "steps_solved": {str(track.n_actuators): track_summary(track).steps_solved},
        }
    )
    return strict_json(data)


# ------------------------------------------------------------------------------ CSV files


def plan_header(n_actuators: int) -> list[str]:
    """Columns of a plan CSV for ``n_actuators`` actuators (moments in N·m, lengths in cm)."""
    n = int(n_actuators)
    return [
        "step",
        "target_arc_cm",
        "target_x_cm",
        "target_y_cm",
        *(f"M_{i}" for i in range(1, n + 1)),
        *(f"dM_{i}" for i in range(1, n + 1)),
        "insertion_step_cm",
        "depth_cm",
        "tip_x_cm",
        "tip_y_cm",
        "d_tip_cm",
        "d_body_mean_cm",
        "d_body_max_cm",
        "objective",
        "evaluations",
        "time_s",
    ]


def plan_rows(track: TrackResult) -> list[list[float | int]]:
    """Rows of the plan CSV of ``track``, one per :class:`StepRecord`, in header order."""
    return [
        [
            s.step,
            s.target_arc,
            s.target[0],
            s.target[1],
            *s.moments,
            *s.moment_change,
            s.insertion_step,
            s.depth,
            s.tip[0],
            s.tip[1],
            s.d_tip,
            s.d_body_mean,
            s.d_body_max,
            s.objective,
            s.evaluations,
            s.time_s,
        ]
        for s in track.steps
    ]


def _cell(value: Any) -> Any:
    # Python's str(float) is the shortest repr that reads back to the same float.
    if isinstance(value, float) and not math.isfinite(value):
        return ""
    if value is None:
        return ""
    return value


def _write_csv(path: Path, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        for row in rows:
            writer.writerow([_cell(v) for v in row])


def save_results(data: Mapping[str, Any], out_dir: str | Path) -> Path:
    """Write a results dict (:func:`selection_to_dict` / :func:`track_run_to_dict`).

    Writes ``results.json``, ``summary.csv``, ``branches.csv`` and one plan CSV per
    trajectory under ``plans/``. The JSON is written last, through a temporary file,
    so a folder with a ``results.json`` always has all its CSV files.

    Returns
    -------
    Path
        The output folder.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    # Reusing a results folder: drop the plans of the earlier run, which may hold
    # actuator counts or branches this run does not have. Only plan CSVs written
    # by catsim are removed, and only where an earlier results.json marks the folder.
    if (out / "results.json").is_file():
        for old in (out / "plans").glob("n*/branch_*.csv"):
            old.unlink()
    _write_csv(
        out / "summary.csv",
        SUMMARY_KEYS,
        [[row[k] for k in SUMMARY_KEYS] for row in data["by_actuators"]],
    )
    branch_rows = []
    for n_text, by_branch in data["tracks"].items():
        for b, t in by_branch.items():
            track = track_from_dict(t)
            f = track.failure
            branch_rows.append(
                [
                    int(n_text),
                    b,
                    int(track.success),
                    track.steps_completed,
                    track.n_targets,
                    track.total_time_s,
                    t.get("time_share_s"),
                    track.discrepancy,
                    "" if f is None else f.step,
                    "" if f is None else "+".join(f.broken),
                    "" if f is None else f.d_tip,
                    "" if f is None else f.d_body_mean,
                    "" if f is None else f.d_body_max,
                ]
            )
            _write_csv(
                out / plan_csv_path(track.n_actuators, b),
                plan_header(track.n_actuators),
                plan_rows(track),
            )
    _write_csv(
        out / "branches.csv",
        [
            "n",
            "branch",
            "success",
            "steps_completed",
            "n_targets",
            "total_time_s",
            "time_share_s",
            "discrepancy_cm",
            "failed_step",
            "broken",
            "failure_d_tip_cm",
            "failure_d_body_mean_cm",
            "failure_d_body_max_cm",
        ],
        branch_rows,
    )
    text = json.dumps(strict_json(data), indent=1, allow_nan=False, ensure_ascii=False)
    tmp = out / (RESULTS_FILE + ".tmp")
    tmp.write_text(text + "\n", encoding="utf-8")
    tmp.replace(out / RESULTS_FILE)
    return out


def save_selection(
    result: SelectionResult, out_dir: str | Path, *, command: Sequence[str] | None = None
) -> Path:
    """Save a selection run (complete or partial) to ``out_dir``; see :func:`save_results`."""
    return save_results(selection_to_dict(result, command=command), out_dir)


def save_track(
    track: TrackResult,
    scenario: Scenario,
    out_dir: str | Path,
    *,
    optimizer: str,
    optimizer_options: Mapping[str, Any],
    seed: int,
    wall_time_s: float,
    complete: bool = True,
    command: Sequence[str] | None = None,
) -> Path:
    """Save one trajectory to ``out_dir``; see :func:`track_run_to_dict`."""
    data = track_run_to_dict(
        track,
        scenario,
        optimizer=optimizer,
        optimizer_options=optimizer_options,
        seed=seed,
        wall_time_s=wall_time_s,
        complete=complete,
        command=command,
    )
    return save_results(data, out_dir)


# -------------------------------------------------------------------------------- reading


def _results_path(out_dir: str | Path) -> Path:
    p = Path(out_dir)
    return p if p.name == RESULTS_FILE and p.is_file() else p / RESULTS_FILE


def load_results(out_dir: str | Path) -> dict[str, Any]:
    """Read and check ``results.json`` of a results folder.

    Parameters
    ----------
    out_dir : str or Path
        The folder (or the ``results.json`` file itself).

    Returns
    -------
    dict
        The parsed JSON; the ``_path`` key holds the folder it came from.

    Raises
    ------
    ResultsError
        Missing folder or file, invalid JSON, another format, a missing or
        ill-typed key, or a trajectory record that cannot be read; the message
        names the file and the field.
    """
    path = _results_path(out_dir)
    if not path.parent.is_dir():
        raise ResultsError(path.parent, None, "results folder not found")
    if not path.is_file():
        raise ResultsError(path, None, "no results.json here (not a catsim results folder)")
    try:
        data = json.loads(path.read_text(encoding="utf-8"), parse_constant=_reject_constant)
    except (UnicodeDecodeError, json.JSONDecodeError, ValueError) as exc:
        raise ResultsError(path, None, f"not valid strict JSON: {exc}") from None
    if not isinstance(data, dict):
        raise ResultsError(path, None, "must hold a JSON object")
    if data.get("format") != FORMAT:
        raise ResultsError(path, "format", f"must be {FORMAT!r}, got {data.get('format')!r}")
    if data.get("format_version") != FORMAT_VERSION:
        raise ResultsError(
            path,
            "format_version",
            f"this catsim reads version {FORMAT_VERSION}, got {data.get('format_version')!r}",
        )
    for key in _REQUIRED:
        if key not in data:
            raise ResultsError(path, key, "missing required key")
    kinds = {bool: "boolean", dict: "object", list: "array"}
    checks = (
        ("complete", bool),
        ("scenario", dict),
        ("optimizer", dict),
        ("actuator_counts", list),
        ("branch_ids", list),
        ("by_actuators", list),
        ("tracks", dict),
    )
    for key, tp in checks:
        if not isinstance(data[key], tp):
            raise ResultsError(
                path, key, f"must be a JSON {kinds[tp]}, got {type(data[key]).__name__}"
            )
    sel = data["selected_actuators"]
    if sel is not None and (isinstance(sel, bool) or not isinstance(sel, int)):
        raise ResultsError(path, "selected_actuators", f"must be an integer or null, got {sel!r}")
    for i, row in enumerate(data["by_actuators"]):
        if not isinstance(row, dict):
            raise ResultsError(path, f"by_actuators[{i}]", "must be an object")
        for key in SUMMARY_KEYS:
            if key not in row:
                raise ResultsError(path, f"by_actuators[{i}].{key}", "missing required key")
    # Parse every trajectory once so that later readers can trust the records.
    for n_text, by_branch in data["tracks"].items():
        if not isinstance(by_branch, dict):
            raise ResultsError(path, f"tracks.{n_text}", "must be an object branch -> record")
        for b, t in by_branch.items():
            try:
                track_from_dict(t)
            except (KeyError, TypeError, IndexError, ValueError) as exc:
                detail = f"missing key {exc}" if isinstance(exc, KeyError) else str(exc)
                raise ResultsError(
                    path, f"tracks.{n_text}.{b}", f"not a valid trajectory record: {detail}"
                ) from None
    data["_path"] = str(path.parent)
    return data


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not allowed in strict JSON")


def summary_from_results(data: Mapping[str, Any]) -> list[ActuatorSummary]:
    """The summary table (one :class:`ActuatorSummary` per actuator count) from a results dict."""
    from catsim.planning.selection import ActuatorSummary

    return [
        ActuatorSummary(
            n=_int(row["n"]),
            branches_passed=_int(row["branches_passed"]),
            branches_total=_int(row["branches_total"]),
            mean_time_s=_float(row["mean_time_s"]),
            mean_full_time_s=_float(row["mean_full_time_s"]),
            mean_discrepancy_cm=_float(row["mean_discrepancy_cm"]),
            steps_solved=_int(row["steps_solved"]),
        )
        for row in data["by_actuators"]
    ]


def tracks_from_results(data: Mapping[str, Any]) -> dict[int, dict[str, TrackResult]]:
    """All trajectories of a results dict: actuator count -> branch id -> TrackResult."""
    return {
        int(n): {b: track_from_dict(t) for b, t in by_branch.items()}
        for n, by_branch in data["tracks"].items()
    }


def track_from_results(data: Mapping[str, Any], n: int, branch: str) -> TrackResult:
    """One trajectory of a results dict.

    Raises
    ------
    ResultsError
        When the run has no trajectory for (``n``, ``branch``); the message lists
        what there is.
    """
    file = Path(data.get("_path", "<results>")) / RESULTS_FILE
    by_branch = data["tracks"].get(str(int(n)))
    if by_branch is None:
        have = ", ".join(sorted(data["tracks"], key=int)) or "none"
        raise ResultsError(
            file, "tracks", f"no trajectories with {n} actuators (actuator counts here: {have})"
        )
    if branch not in by_branch:
        ids = list(by_branch)
        shown = ", ".join(repr(i) for i in ids[:12]) + (
            f", ... ({len(ids)} in all)" if len(ids) > 12 else ""
        )
        raise ResultsError(
            file,
            f"tracks.{int(n)}",
            f"no branch {branch!r} (branches with {n} actuators: {shown or 'none'})",
        )
    return track_from_dict(by_branch[branch])


def selection_from_results(data: Mapping[str, Any]) -> SelectionResult:
    """Rebuild a :class:`SelectionResult` (scenario included) from a results dict.

    Its :meth:`~SelectionResult.summary` recomputes the table from the
    trajectories, independently of the stored ``by_actuators``.
    """
    from catsim.planning.selection import SelectionResult
    from catsim.scenario import scenario_from_dict

    scenario = scenario_from_dict(data["scenario"])
    tracks = tracks_from_results(data)
    shares = {
        int(n): {b: _float(t["time_share_s"]) for b, t in by_branch.items()}
        for n, by_branch in data["tracks"].items()
    }
    return SelectionResult(
        scenario=scenario,
        optimizer=data["optimizer"]["name"],
        optimizer_options=dict(data["optimizer"].get("options", {})),
        seed=_int(data["seed"]),
        actuator_counts=tuple(int(n) for n in data["actuator_counts"]),
        shared_prefixes=bool(data.get("shared_prefixes", True)),
        workers=int(data.get("workers", 1)),
        tracks=tracks,
        time_share_s=shares,
        steps_solved={int(n): int(v) for n, v in data.get("steps_solved", {}).items()},
        wall_time_s=_float(data.get("wall_time_s")),
        complete=bool(data["complete"]),
    )
