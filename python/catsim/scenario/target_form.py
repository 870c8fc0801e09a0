"""The ``[vessel.target]`` table: where each branch starts and stops (issue 11, item 3).

::

    [vessel.target]              # every branch (a single centerline: the one)
    start_offset_cm = 1.5        # start tracking at this arc length (default 0)
    reverse = false              # single centerlines: walk from the end (default false)
    stop_at_arc_cm = 12.0        # stop at this arc length (from the branch start) ...
    # stop_near_cm = [x, y, z]   # ... or at the branch's point nearest a landmark (cm)
    [vessel.target.branch.LCCA]  # per branch id (networks): its own stop
    stop_near_cm = [1.0, 2.0, 3.0]

Applied to the vessel a form built (:mod:`catsim.vessels.targets`), last, so that
the recorded form (tree keys, pieces, points, inline branches) plus this table
rebuild the same vessel. Fractal trees are tracked leaf to leaf: no target.

Pure Python + numpy: this module does not need the compiled core.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from catsim._checks import did_you_mean, number_fault
from catsim.scenario.checker import Context, check_keys, join, kind_of, read_fields
from catsim.scenario.fields import TARGET
from catsim.vessels.targets import Target, TargetError, apply_targets
from catsim.vessels.tree import Vessel

__all__ = ["apply_target_table"]

_STOPS = ("stop_at_arc_cm", "stop_near_cm")


def _landmark(ctx: Context, value: Any, field: str, dim: int) -> tuple[float, ...]:
    want = "[x, y]" if dim == 2 else "[x, y, z]"
    if not isinstance(value, list) or len(value) != dim:
        got = f"{len(value)} numbers" if isinstance(value, list) else kind_of(value)
        raise ctx.error(
            field,
            f"must be {want}: {dim} finite numbers in cm (the vessel is {dim}-D), got {got}",
            value,
        )
    for i, x in enumerate(value):
        if number_fault(x, "any", numpy_scalars=False) is not None:
            raise ctx.error(f"{field}[{i}]", "must be a finite number (cm)", x)
    return tuple(float(x) for x in value)


def _stop(ctx: Context, t: Mapping[str, Any], p: str, dim: int) -> dict[str, Any]:
    given = [k for k in _STOPS if k in t]
    if len(given) > 1:
        raise ctx.error(
            join(p, given[1]), f"give at most one of {p}.stop_at_arc_cm and {p}.stop_near_cm"
        )
    out: dict[str, Any] = {}
    if "stop_at_arc_cm" in t:
        out.update(read_fields(ctx, t, p, TARGET, ("stop_at_arc_cm",)))
    if "stop_near_cm" in t:
        out["stop_near_cm"] = _landmark(ctx, t["stop_near_cm"], join(p, "stop_near_cm"), dim)
    return out


def apply_target_table(
    ctx: Context, t: Mapping[str, Any], p: str, vessel: Vessel, form: str
) -> tuple[Vessel, dict[str, Any] | None]:
    """The vessel cut to ``[vessel.target]`` (if any) and the table's JSON record."""
    if "target" not in t:
        return vessel, None
    tp = join(p, "target")
    raw = t["target"]
    if not isinstance(raw, Mapping):
        raise ctx.error(tp, f"must be a table ([{tp}]), got {kind_of(raw)}", raw)
    if form == "tree":
        raise ctx.error(
            tp,
            "a fractal tree is tracked from its root to every leaf; targets apply to "
            "centerlines (pieces, points_cm, centerline files) and networks",
        )
    check_keys(ctx, raw, tp, TARGET)
    values = read_fields(ctx, raw, tp, TARGET, ("start_offset_cm", "reverse"))
    if values["reverse"] and len(vessel.branches) > 1:
        raise ctx.error(
            join(tp, "reverse"),
            "only for a single centerline: a network starts at its inlet "
            "(choose it with vessel.network.inlet)",
            True,
        )
    stop = _stop(ctx, raw, tp, vessel.dim)
    default = Target(**values, **stop)
    per_branch: dict[str, Target] = {}
    record: dict[str, Any] = dict(values)
    record.update({k: list(v) if isinstance(v, tuple) else v for k, v in stop.items()})
    if raw.get("branch") is not None:
        bp = join(tp, "branch")
        table = raw["branch"]
        if not isinstance(table, Mapping):
            raise ctx.error(bp, f"must be a table ([{bp}.ID]), got {kind_of(table)}", table)
        record["branch"] = {}
        for branch_id, sub in table.items():
            sp = join(bp, str(branch_id))
            if branch_id not in vessel.branch_ids:
                close = did_you_mean(branch_id, vessel.branch_ids, cutoff=0.5)
                hint = f"did you mean {close!r}? " if close else ""
                shown = ", ".join(repr(i) for i in vessel.branch_ids[:12])
                raise ctx.error(sp, f"no such branch; {hint}branches: {shown}")
            if not isinstance(sub, Mapping):
                raise ctx.error(sp, f"must be a table, got {kind_of(sub)}", sub)
            check_keys(ctx, sub, sp, [f for f in TARGET if f.key in _STOPS])
            stop = _stop(ctx, sub, sp, vessel.dim)
            per_branch[str(branch_id)] = Target(**values, **stop)
            record["branch"][str(branch_id)] = {
                k: list(v) if isinstance(v, tuple) else v for k, v in stop.items()
            }
    try:
        cut = apply_targets(vessel, default, per_branch)
    except TargetError as exc:
        if exc.branch in per_branch and exc.key in _STOPS and exc.key in raw["branch"][exc.branch]:
            field = join(join(join(tp, "branch"), str(exc.branch)), exc.key)
            value = raw["branch"][exc.branch][exc.key]
        else:
            field, value = join(tp, exc.key), raw.get(exc.key, values.get(exc.key))
        raise ctx.error(field, exc.reason, value) from None
    return cut, record
