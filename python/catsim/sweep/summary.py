"""The record a finished case leaves in the store, and the study table built from them.

A case summary holds, per actuator count, the branches tracked and the largest
surface strain of the plans (method.md section 9: ε = r |M| / (E I), the largest
over every step and section); the selected count (the smallest that tracks every
branch); and a digest of every number of every plan but the wall-clock times, so
that two sweeps can be compared (serial, on a cluster, resumed) exactly.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from catsim.planning.records import SelectionResult, TrackResult
    from catsim.sweep.study import Case

__all__ = [
    "ROBUST_HEADER",
    "ROBUST_ROWS_HEADER",
    "TABLE_HEADER",
    "case_summary",
    "headline_design",
    "max_strain",
    "plan_digest",
    "robust_cells",
    "robust_rows",
    "table_header",
    "table_rows",
]


def max_strain(track: TrackResult, radius_cm: float, stiffness_nm2: float) -> float:
    """Largest surface strain r |M_i| / (E I) over the steps of a plan (0 with no step)."""
    moments = [abs(m) for s in track.steps for m in s.moments]
    return (radius_cm / 100.0) * max(moments, default=0.0) / stiffness_nm2


def plan_digest(result: SelectionResult) -> str:
    """SHA-256 of every number of every plan of ``result`` except the times."""
    items = []
    for n in sorted(result.tracks):
        for branch in sorted(result.tracks[n]):
            t = result.tracks[n][branch]
            steps = [dataclasses.asdict(dataclasses.replace(s, time_s=0.0)) for s in t.steps]
            failure = (
                None
                if t.failure is None
                else dataclasses.asdict(dataclasses.replace(t.failure, time_s=0.0))
            )
            items.append([n, branch, t.n_targets, steps, failure])
    text = json.dumps(items, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def case_summary(case: Case, result: SelectionResult) -> dict[str, Any]:
    """The stored record of a finished case (JSON-ready; see the module docstring)."""
    spec = case.scenario.catheter
    by_count: dict[str, Any] = {}
    for row in result.summary():
        tracks = list(result.tracks.get(row.design, {}).values())
        strains = [max_strain(t, spec.radius_cm, spec.bending_stiffness_nm2) for t in tracks]
        by_count[str(row.design)] = {  # "2" for a planar design, "2/helical" else
            "passed": row.branches_passed,
            "total": row.branches_total,
            "max_strain": max(strains, default=0.0),
            "discrepancy_cm": row.mean_discrepancy_cm,
            "steps_solved": row.steps_solved,
            "time_s": float(sum(t.total_time_s for t in tracks)),
        }
    return {
        "design": case.design.id,
        "vessel": case.vessel.id,
        "seed": case.seed,
        "counts": list(result.actuator_counts),
        "by_count": by_count,
        "selected": result.selected_actuators,
        "selected_design": None if result.selected_design is None else str(result.selected_design),
        "plan_digest": plan_digest(result),
    }


def without_times(summary: Mapping[str, Any]) -> dict[str, Any]:
    """A summary with its wall-clock times removed (what must agree between runs)."""
    out = dict(summary)
    out["by_count"] = {
        n: {k: v for k, v in row.items() if k != "time_s"} for n, row in summary["by_count"].items()
    }
    return out


def headline_design(summary: Mapping[str, Any]) -> str:
    """The design a case is summed up by: the selected one, else the one tracking the
    most branches (the smaller count on a tie)."""
    rows = summary["by_count"]
    best = max(rows, key=lambda n: (rows[n]["passed"], -int(n.split("/")[0])))
    selected = summary["selected"]
    chosen = summary.get("selected_design", None if selected is None else str(selected))
    return str(chosen) if chosen is not None else str(best)


def headline(summary: Mapping[str, Any]) -> tuple[float, int | None, float]:
    """(success share, selected count, largest strain) of a case.

    The success share is that of the best count (1.0 when a count was selected); the
    strain is that of the selected count's plans, else of the best count's.
    """
    rows = summary["by_count"]
    best = max(rows, key=lambda n: (rows[n]["passed"], -int(n.split("/")[0])))
    share = rows[best]["passed"] / rows[best]["total"] if rows[best]["total"] else 0.0
    strain = rows[headline_design(summary)]["max_strain"]
    return share, summary["selected"], strain


TABLE_HEADER = ("design", "vessel", "seed", "success", "selected", "largest strain")
#: The columns a robustness study adds (:func:`robust_cells`).
ROBUST_HEADER = ("robust open loop", "robust re-planned")


def table_header(summaries: Mapping[str, Mapping[str, Any]]) -> tuple[str, ...]:
    """The table's columns: the robust ones too when a case has them."""
    robust = any("robust" in s for s in summaries.values())
    return TABLE_HEADER + (ROBUST_HEADER if robust else ())


def _robust_cell(reading: Mapping[str, Any] | None) -> str:
    """``"0.94; worst 0.80 [0.71, 0.87]"``: the mean over the branches of the success
    probability, and the least robust branch with its 95 % Wilson interval."""
    if reading is None:
        return "-"
    branches = reading["branches"]
    if not branches:
        return f"{reading['p']:.2f}"
    worst = min(branches.values(), key=lambda v: v["successes"])
    p = worst["successes"] / worst["samples"] if worst["samples"] else 0.0
    return f"{reading['p']:.2f}; worst {p:.2f} [{worst['low']:.2f}, {worst['high']:.2f}]"


def robust_cells(summary: Mapping[str, Any]) -> list[str]:
    """The robust columns of a case, for its headline design (empty without them)."""
    robust = summary.get("robust")
    if robust is None:
        return ["-", "-"]
    entry = robust["by_design"].get(headline_design(summary), {})
    return [_robust_cell(entry.get("open_loop")), _robust_cell(entry.get("replanned"))]


def table_rows(
    summaries: Mapping[str, Mapping[str, Any]], order: Sequence[str] | None = None
) -> list[list[str]]:
    """One row per case: the design x vessel table (``order``: case keys, default sorted);
    with the robust columns when a case has them (:func:`table_header`)."""
    robust = len(table_header(summaries)) > len(TABLE_HEADER)
    rows = []
    for key in order if order is not None else sorted(summaries):
        if key not in summaries:
            continue
        s = summaries[key]
        share, selected, strain = headline(s)
        rows.append(
            [
                str(s["design"]),
                str(s["vessel"]),
                str(s["seed"]),
                f"{100.0 * share:.0f} %",
                "none" if selected is None else str(selected),
                "n/a" if not math.isfinite(strain) else f"{100.0 * strain:.1f} %",
            ]
            + (robust_cells(s) if robust else [])
        )
    return rows


ROBUST_ROWS_HEADER = (
    "design",
    "vessel",
    "seed",
    "count",
    "branch",
    "reading",
    "successes",
    "samples",
    "probability",
    "wilson_low",
    "wilson_high",
)


def robust_rows(
    summaries: Mapping[str, Mapping[str, Any]], order: Sequence[str] | None = None
) -> list[list[Any]]:
    """One row per (case, design count, branch, reading) of a robustness study: the
    successes over the samples, their share and its 95 % Wilson interval."""
    rows: list[list[Any]] = []
    for key in order if order is not None else sorted(summaries):
        s = summaries.get(key)
        if s is None or "robust" not in s:
            continue
        for design, entry in s["robust"]["by_design"].items():
            for reading in ("open_loop", "replanned"):
                if reading not in entry:
                    continue
                for branch, v in entry[reading]["branches"].items():
                    p = v["successes"] / v["samples"] if v["samples"] else 0.0
                    case = [s["design"], s["vessel"], s["seed"], design, branch, reading]
                    rows.append([*case, v["successes"], v["samples"], p, v["low"], v["high"]])
    return rows
