"""Results folders on disk: where a run goes, writing one, reading one back.

A results folder holds everything needed to reproduce and inspect a run:

``results.json``
    The run (:class:`~catsim.io.results.RunResults`), written last.
``summary.csv``
    The summary table, one row per actuator count.
``branches.csv``
    One row per (actuator count, branch): outcome, failing step, broken limit.
``plans/n<N>/branch_<ID>.csv``
    The executed plan of one trajectory, one row per completed step.
"""

from __future__ import annotations

import datetime
import json
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from catsim.io.atomic import atomic_write
from catsim.io.memo import SaveMemo
from catsim.io.results import RESULTS_FILE, ResultsError, RunResults
from catsim.io.store import STORE_FILE
from catsim.io.tables import write_tables

if TYPE_CHECKING:
    from catsim.planning.records import SelectionResult, TrackResult
    from catsim.scenario import Scenario

__all__ = ["default_out_dir", "load_results", "save_results", "save_selection", "save_track"]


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


def save_results(results: RunResults, out_dir: str | Path) -> Path:
    """Write ``results.json``, ``summary.csv``, ``branches.csv`` and one plan CSV per
    trajectory under ``plans/``.

    The JSON is written last, through a temporary file, so a folder with a
    ``results.json`` always has all its CSV files.

    Returns
    -------
    Path
        The output folder.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    memo = SaveMemo()  # what the CSV files and the JSON both write, computed once
    write_tables(
        out,
        results.by_actuators,
        results.tracks,
        results.time_share_s,
        results.strain_per_moment,
        memo,
    )
    # A reader sees the old file or the new one, never half of one.
    atomic_write(out / RESULTS_FILE, results.to_json(memo) + b"\n")
    return out


def save_selection(
    result: SelectionResult, out_dir: str | Path, *, command: Sequence[str] | None = None
) -> Path:
    """Save a selection run (complete or partial) to ``out_dir``; see :func:`save_results`."""
    return save_results(RunResults.from_selection(result, command=command), out_dir)


def save_track(track: TrackResult, scenario: Scenario, out_dir: str | Path, **run: Any) -> Path:
    """Save one trajectory to ``out_dir``.

    ``run`` holds the keywords of :meth:`RunResults.from_track`: ``optimizer``,
    ``optimizer_options``, ``seed``, ``wall_time_s`` (required), ``complete`` and
    ``command``.
    """
    return save_results(RunResults.from_track(track, scenario, **run), out_dir)


def load_results(out_dir: str | Path) -> RunResults:
    """Read and check ``results.json`` of a results folder.

    Parameters
    ----------
    out_dir : str or Path
        The folder (or the ``results.json`` file itself).

    Raises
    ------
    ResultsError
        Missing folder or file, invalid JSON, another format, a missing or
        ill-typed key, or a trajectory record that cannot be read; the message
        names the file and the field.
    """
    p = Path(out_dir)
    path = p if p.name == RESULTS_FILE and p.is_file() else p / RESULTS_FILE
    if not path.parent.is_dir():
        raise ResultsError(path.parent, None, "results folder not found")
    if not path.is_file():
        if (path.parent / STORE_FILE).is_file():  # a run stopped before writing its results
            raise ResultsError(
                path,
                None,
                "no results.json yet: the run in this folder was stopped before it wrote its "
                f"results (its finished work is in {STORE_FILE}); continue it with "
                f"'catsim select --resume {path.parent}' (or 'catsim track --resume ...')",
            )
        raise ResultsError(path, None, "no results.json here (not a catsim results folder)")
    try:
        data = json.loads(path.read_text(encoding="utf-8"), parse_constant=_reject_constant)
    except (UnicodeDecodeError, json.JSONDecodeError, ValueError) as exc:
        raise ResultsError(path, None, f"not valid strict JSON: {exc}") from None
    return RunResults.from_dict(data, path)


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not allowed in strict JSON")
