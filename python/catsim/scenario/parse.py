"""From a scenario table to a :class:`~catsim.scenario.spec.Scenario`: the
``[catheter]``, ``[tracking]`` and ``[optimizer]`` tables and the top level, read
with the field table of :mod:`catsim.scenario.fields`, plus the rules that tie
keys together. The ``[vessel]`` table is :mod:`catsim.scenario.vessel_forms`.

Pure Python + numpy: this module does not need the compiled core.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from catsim._checks import did_you_mean, is_integer, number_fault
from catsim.scenario.bending import BENDING_PATTERNS
from catsim.scenario.checker import (
    Context,
    check_keys,
    join,
    json_ready,
    kind_of,
    read_field,
    read_fields,
    read_table,
)
from catsim.scenario.fields import (
    CATHETER,
    OPTIMIZER,
    TOP,
    TRACKING,
    field_of,
)
from catsim.scenario.limits import check_catheter, check_work
from catsim.scenario.spec import (
    MAX_ACTUATORS,
    MAX_LENGTH_CM,
    MIN_LENGTH_CM,
    SECTION_SUM_RTOL,
    CatheterSpec,
    FrozenMapping,
    OptimizerSpec,
    Scenario,
    TrackingSettings,
)
from catsim.scenario.vessel_forms import parse_vessel, shortest_branch

__all__ = ["build_scenario", "parse_catheter", "parse_optimizer", "parse_tracking"]


def _actuator_counts(ctx: Context, t: Mapping[str, Any], p: str) -> tuple[int, ...]:
    if "actuator_counts" not in t:
        n_min = read_field(ctx, t, p, field_of(CATHETER, "actuator_count_min"))
        n_max = read_field(
            ctx,
            t,
            p,
            field_of(CATHETER, "actuator_count_max").but(
                minimum=n_min, default=max(4, n_min), what="at least catheter.actuator_count_min"
            ),
        )
        return tuple(range(n_min, n_max + 1))
    for key in ("actuator_count_min", "actuator_count_max"):
        if key in t:
            raise ctx.error(
                join(p, key),
                "give either catheter.actuator_counts or catheter.actuator_count_min/max, not both",
                t[key],
            )
    raw = t["actuator_counts"]
    field = join(p, "actuator_counts")
    if not isinstance(raw, list) or not raw:
        raise ctx.error(
            field, f"must be a non-empty array of integers from 1 to {MAX_ACTUATORS}", raw
        )
    for i, n in enumerate(raw):
        if not is_integer(n, numpy_scalars=False) or not 1 <= n <= MAX_ACTUATORS:
            raise ctx.error(f"{field}[{i}]", f"must be an integer from 1 to {MAX_ACTUATORS}", n)
    if len(set(raw)) != len(raw) or raw != sorted(raw):
        raise ctx.error(field, "must be strictly increasing (no repeats)", raw)
    return tuple(raw)


def _section_lengths(
    ctx: Context, t: Mapping[str, Any], p: str, counts: tuple[int, ...], length: float
) -> dict[int, tuple[float, ...]]:
    sections: dict[int, tuple[float, ...]] = {}
    table = read_table(ctx, t, p, CATHETER, "section_lengths_cm") or {}
    sp = join(p, "section_lengths_cm")
    for key, value in table.items():
        field = join(sp, str(key))
        n = _count_key(ctx, field, key, value, counts)
        if not isinstance(value, list) or len(value) != n:
            got = f"{len(value)} values" if isinstance(value, list) else kind_of(value)
            raise ctx.error(
                field,
                f"must be an array of {n} section lengths in cm (one per actuator), got {got}",
                value,
            )
        for i, x in enumerate(value):
            if number_fault(x, "positive", numpy_scalars=False) is not None:
                raise ctx.error(f"{field}[{i}]", "must be a positive number (cm)", x)
            if not MIN_LENGTH_CM <= x <= MAX_LENGTH_CM:
                raise ctx.error(
                    f"{field}[{i}]",
                    f"must be from {MIN_LENGTH_CM:g} to {MAX_LENGTH_CM:g} cm (10 nm to 10 km)",
                    x,
                )
        lengths = tuple(float(x) for x in value)
        total = math.fsum(lengths)
        if abs(total - length) > SECTION_SUM_RTOL * length:
            raise ctx.error(
                field,
                f"sections sum to {total:.10g} cm but catheter.length_cm is "
                f"{length:.10g} cm; they must match within a relative "
                f"{SECTION_SUM_RTOL:g}",
                value,
            )
        sections[n] = lengths
    return sections


def _count_key(ctx: Context, field: str, key: Any, value: Any, counts: tuple[int, ...]) -> int:
    """An actuator count written as a table key ("3"), among the scenario's counts."""
    try:
        n = int(key)
    except ValueError:
        n = 0
    if n < 1 or str(n) != str(key).strip():
        raise ctx.error(
            field, f"key must be an actuator count (an integer such as 2), got {key!r}", value
        )
    if n not in counts:
        raise ctx.error(
            field,
            f"actuator count {n} is not among the scenario's actuator counts {list(counts)}",
            value,
        )
    return n


def _bending_directions(
    ctx: Context, t: Mapping[str, Any], p: str, counts: tuple[int, ...]
) -> dict[int, tuple[float, ...]] | None:
    table = read_table(ctx, t, p, CATHETER, "bending_directions_deg")
    if table is None:
        return None
    bp = join(p, "bending_directions_deg")
    out: dict[int, tuple[float, ...]] = {}
    for key, value in table.items():
        field = join(bp, str(key))
        n = _count_key(ctx, field, key, value, counts)
        if not isinstance(value, list) or len(value) != n:
            got = f"{len(value)} values" if isinstance(value, list) else kind_of(value)
            raise ctx.error(
                field,
                f"must be an array of {n} bending directions in degrees (one per actuator), "
                f"got {got}",
                value,
            )
        for i, x in enumerate(value):
            fault = number_fault(x, "any", numpy_scalars=False)
            if fault == "type":
                raise ctx.error(f"{field}[{i}]", f"must be a number (degrees), got {kind_of(x)}", x)
            if fault is not None:
                raise ctx.error(
                    f"{field}[{i}]",
                    "must be a finite number (degrees); NaN and inf are not allowed",
                    x,
                )
        out[n] = tuple(float(x) for x in value)
    return out or None


def _bending_patterns(ctx: Context, t: Mapping[str, Any], p: str) -> tuple[str, ...]:
    raw = read_field(ctx, t, p, field_of(CATHETER, "bending_patterns"))
    if raw is None:
        return ("planar",)
    field = join(p, "bending_patterns")
    allowed = ", ".join(f'"{n}"' for n in BENDING_PATTERNS)
    if isinstance(raw, str):
        raw = [raw]
    if not isinstance(raw, list) or not raw:
        raise ctx.error(field, f"must be a non-empty array of pattern names ({allowed})", raw)
    for i, name in enumerate(raw):
        where = f"{field}[{i}]"
        if isinstance(name, list):
            raise ctx.error(
                where,
                "explicit directions go in [catheter.bending_directions_deg], per actuator "
                f"count (e.g. 3 = [0, 90, 0]); bending_patterns takes names: {allowed}",
                name,
            )
        if name not in BENDING_PATTERNS:
            close = (
                did_you_mean(name, BENDING_PATTERNS, cutoff=0.5) if isinstance(name, str) else None
            )
            hint = f"did you mean {close!r}? " if close else ""
            raise ctx.error(where, f"unknown bending pattern; {hint}allowed: {allowed}", name)
        if name in raw[:i]:
            raise ctx.error(where, "is listed twice", name)
    return tuple(raw)


def parse_catheter(ctx: Context, data: Mapping[str, Any]) -> CatheterSpec:
    """The ``[catheter]`` table."""
    p = "catheter"
    t = read_table(ctx, data, "", TOP, "catheter")
    assert t is not None
    check_keys(ctx, t, p, CATHETER, ("length_cm", "radius_cm", "youngs_modulus_pa"))
    size = read_fields(ctx, t, p, CATHETER, ("length_cm", "radius_cm", "youngs_modulus_pa"))
    counts = _actuator_counts(ctx, t, p)
    sections = _section_lengths(ctx, t, p, counts, size["length_cm"])
    directions = _bending_directions(ctx, t, p, counts)
    patterns = _bending_patterns(ctx, t, p)
    return CatheterSpec(
        **size,
        actuator_counts=counts,
        section_lengths_cm=sections,
        bending_directions_deg=directions,
        bending_patterns=patterns,
    )


def parse_tracking(ctx: Context, data: Mapping[str, Any]) -> TrackingSettings:
    """The ``[tracking]`` table (old ``_nm`` moment keys accepted, see the fields)."""
    p = "tracking"
    t = read_table(ctx, data, "", TOP, "tracking")
    assert t is not None
    check_keys(ctx, t, p, TRACKING, ("tip_threshold_cm", "body_threshold_cm", "moment_step_max_Nm"))
    keys = [f.key for f in TRACKING]
    values = read_fields(ctx, t, p, TRACKING, keys[:4])
    if ("spacing_cm" in t) == ("n_points" in t):
        got = "both" if "spacing_cm" in t else "neither"
        raise ctx.error(
            join(p, "spacing_cm"),
            f"give exactly one of tracking.spacing_cm (cm) and tracking.n_points, got {got}",
        )
    values.update(read_fields(ctx, t, p, TRACKING, keys[4:]))
    return TrackingSettings.from_file_values(values)


def parse_optimizer(ctx: Context, data: Mapping[str, Any]) -> OptimizerSpec:
    """The optional ``[optimizer]`` table."""
    p = "optimizer"
    t = read_table(ctx, data, "", TOP, "optimizer")
    if t is None:
        return OptimizerSpec()
    check_keys(ctx, t, p, OPTIMIZER)
    name = read_field(ctx, t, p, field_of(OPTIMIZER, "name"))
    options = read_table(ctx, t, p, OPTIMIZER, "options") or {}
    return OptimizerSpec(name, json_ready(ctx, options, join(p, "options")))


def check_clearance(ctx: Context, vessel: Any, tracking: TrackingSettings) -> None:
    """The lumen clearance (method.md section 8) needs radii and the max body metric."""
    has_radii = all(b.radius_cm is not None for b in vessel.branches)
    if tracking.clearance == "lumen" and not has_radii:
        raise ctx.error(
            "tracking.clearance",
            "needs a vessel with lumen radii (a radius per centerline vertex: radius_cm, a "
            'radius column or MaximumInscribedSphereRadius); use clearance = "fixed" with '
            "tracking.body_threshold_cm",
            "lumen",
        )
    if tracking.clearance == "lumen" and tracking.body_metric == "mean":
        raise ctx.error(
            "tracking.body_metric",
            'must be "max" with the lumen clearance (every body sample stays inside the '
            'lumen); use clearance = "fixed" for the mean body distance',
            "mean",
        )


def build_scenario(
    ctx: Context, data: Mapping[str, Any], name: str, source: Path | None
) -> Scenario:
    """Check a whole scenario table and build the :class:`Scenario`."""
    if not isinstance(data, Mapping):
        raise ctx.error(None, f"a scenario must be a table, got {kind_of(data)}")
    check_keys(ctx, data, "", TOP, ("catheter", "vessel", "tracking"))
    top = read_fields(ctx, data, "", TOP, ("description", "seed"))
    if top["seed"] >= 2**63:
        raise ctx.error("seed", "must be an integer from 0 to 2^63 - 1", top["seed"])
    catheter = parse_catheter(ctx, data)
    tracking = parse_tracking(ctx, data)
    vessel, spec = parse_vessel(ctx, data, name, tracking)
    # The catheter starts straight in the access vessel with its tip at the start;
    # a vessel shorter than the catheter is never entered by the whole body.
    shortest, which = shortest_branch(vessel)
    if shortest < catheter.length_cm:
        raise ctx.error(
            "vessel",
            f"is shorter than the catheter: {which} is "
            f"{shortest:.6g} cm long, catheter.length_cm = "
            f"{catheter.length_cm:.6g} cm",
            shortest,
        )
    check_catheter(ctx, catheter, tracking)
    check_clearance(ctx, vessel, tracking)
    check_work(ctx, vessel, tracking)
    optimizer = parse_optimizer(ctx, data)
    return Scenario(
        name,
        source,
        top["description"],
        catheter,
        vessel,
        tracking,
        optimizer,
        top["seed"],
        FrozenMapping(spec),
    )
