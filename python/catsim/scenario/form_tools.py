"""What the vessel-form parsers share: a form's own sub-table and its record type."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from catsim._checks import number_fault
from catsim.scenario.checker import Context, check_keys, join, read_table
from catsim.scenario.fields import REQUIRED, VESSEL, Schema

__all__ = ["VesselSpec", "form_table", "is_finite_row"]

#: The record of a form, as kept in ``Scenario.vessel_spec``.
VesselSpec = dict[str, Any]


def form_table(
    ctx: Context, t: Mapping[str, Any], p: str, key: str, schema: Schema
) -> tuple[str, dict[str, Any]]:
    """The dotted name and the checked keys of a form's own table (``[vessel.tree]``)."""
    table = read_table(ctx, t, p, VESSEL, key)
    assert table is not None
    prefix = join(p, key)
    check_keys(ctx, table, prefix, schema, [f.key for f in schema if f.default is REQUIRED])
    return prefix, table


def is_finite_row(row: Any) -> bool:
    """A point row of an inline vessel: 2 or 3 real numbers."""
    return (
        isinstance(row, list)
        and len(row) in (2, 3)
        and all(number_fault(v, numpy_scalars=False) is None for v in row)
    )
