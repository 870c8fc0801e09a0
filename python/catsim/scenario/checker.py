"""The one checker of scenario tables: raw TOML values in, checked values or a
:class:`ScenarioError` out.

:func:`read_field` walks a :class:`~catsim.scenario.fields.Field` of the schema;
every message names the file, the dotted field, the value, what is allowed and,
for near-misses, what was probably meant::

    tree_a.toml: catheter.radius_cm = -0.4: must be a positive number (cm)
    tree_a.toml: catheter.radius: unknown key; did you mean 'radius_cm'? allowed in ...

Rules that tie several keys together (exactly one vessel form, spacing or point
count, sections summing to the length) live with the parsers that need them
(:mod:`catsim.scenario.parse`, :mod:`catsim.scenario.vessel_forms`).

Pure Python: this module does not need the compiled core.
"""

from __future__ import annotations

import datetime
import math
import sys
import warnings
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from catsim._checks import choice_fault, did_you_mean, is_integer, number_fault
from catsim.errors import NO_VALUE, CatsimError
from catsim.scenario.fields import OMIT, REQUIRED, Field, Schema, field_of

__all__ = [
    "Context",
    "ScenarioError",
    "caller_stacklevel",
    "check_keys",
    "join",
    "json_ready",
    "kind_of",
    "read_field",
    "read_fields",
    "read_table",
]


class ScenarioError(CatsimError):
    """A scenario that cannot be loaded.

    ``str()`` reads like ``"tree_a.toml: catheter.radius_cm = -0.4: must be a
    positive number (cm)"``.

    Attributes
    ----------
    file : Path or None
        The scenario file (None for a scenario built from a dict).
    field : str or None
        Dotted path of the offending field, e.g. ``"catheter.radius_cm"`` or
        ``"vessel.pieces[2]"``; None for whole-file problems (syntax, not found).
    value : object
        The offending value, when there is one (else None).
    reason : str
        What is wrong and what is allowed.
    """

    def __init__(
        self,
        file: str | Path | None,
        field: str | None,
        reason: str,
        value: Any = NO_VALUE,
        *,
        display: str | None = None,
    ) -> None:
        if display is None and file is None:
            display = "<scenario>"
        super().__init__(reason, file=file, field=field, value=value, display=display)


def caller_stacklevel() -> int:
    """The ``stacklevel`` that makes a warning raised by the calling function point
    at the first frame outside :mod:`catsim.scenario` (the user's call)."""
    frame = sys._getframe(1)
    level = 1
    while frame is not None and frame.f_globals.get("__name__", "").startswith("catsim.scenario"):
        frame = frame.f_back  # type: ignore[assignment]
        level += 1
    return level


class Context:
    """Where a scenario comes from: for messages, relative paths and warnings.

    Parameters
    ----------
    file : Path or None
        The scenario file (None for a dict).
    display : str
        How the source is named in messages.
    base_dir : Path
        Directory for relative paths in the scenario.
    warn_old_keys : bool
        Whether deprecated keys warn (files: yes; dicts from old results: no).
    """

    def __init__(
        self, file: Path | None, display: str, base_dir: Path, *, warn_old_keys: bool
    ) -> None:
        self.file = file
        self.display = display
        self.base_dir = base_dir
        self.warn_old_keys = warn_old_keys

    def error(self, field: str | None, reason: str, value: Any = NO_VALUE) -> ScenarioError:
        """A :class:`ScenarioError` at ``field`` of this scenario."""
        return ScenarioError(self.file, field, reason, value, display=self.display)


def join(prefix: str, key: str) -> str:
    """Dotted field name: ``join("catheter", "radius_cm") == "catheter.radius_cm"``."""
    return f"{prefix}.{key}" if prefix else key


def kind_of(value: Any) -> str:
    """TOML type name of a value, for 'got ...' in messages."""
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, int):
        return "integer"
    if isinstance(value, float):
        return "float"
    if isinstance(value, str):
        return "string"
    if isinstance(value, Mapping):
        return "table"
    if isinstance(value, (list, tuple)):
        return "array"
    if isinstance(value, (datetime.date, datetime.time)):
        return "date/time"
    return type(value).__name__


def check_keys(
    ctx: Context,
    table: Mapping[str, Any],
    prefix: str,
    schema: Schema,
    required: Iterable[str] = (),
) -> None:
    """Reject unknown keys (with a did-you-mean), a key given under both its names
    and missing required keys; warn about deprecated spellings."""
    allowed = [f.key for f in schema]
    old = {f.old_key: f for f in schema if f.old_key is not None}
    for key in table:
        if key not in allowed and key not in old:
            close = did_you_mean(key, allowed)
            hint = f"did you mean {close!r}? " if close else ""
            where = f"[{prefix}]" if prefix else "the top level"
            raise ctx.error(
                join(prefix, str(key)),
                f"unknown key; {hint}allowed in {where}: {', '.join(allowed)}",
            )
    for old_key, f in old.items():
        if old_key not in table:
            continue
        if f.key in table:
            raise ctx.error(
                join(prefix, old_key),
                f"give only {join(prefix, f.key)}; {old_key} is its old name",
                table[old_key],
            )
        if ctx.warn_old_keys:
            warnings.warn(
                f"{ctx.display}: {join(prefix, old_key)} is deprecated ('nm' reads as "
                f"nanometres): write {join(prefix, f.key)} ({f.unit.split(';')[0]})",
                FutureWarning,
                stacklevel=caller_stacklevel(),
            )
    for key in required:
        f = field_of(schema, key)
        if key not in table and (f.old_key is None or f.old_key not in table):
            raise ctx.error(join(prefix, key), f"missing required key ({f.help})")


def _number_words(f: Field) -> str:
    what = {
        "positive": "a positive number",
        "nonnegative": "a number >= 0",
        "any": "a finite number",
    }[f.sign]
    return what + (f" ({f.unit})" if f.unit else "")


def _integer_words(f: Field) -> str:
    rng = (
        f"an integer >= {f.minimum}"
        if f.maximum is None
        else f"an integer from {f.minimum} to {f.maximum}"
    )
    return rng + (f" ({f.what})" if f.what else "")


def _missing_words(f: Field) -> str:
    if f.kind == "number":
        return _number_words(f)
    if f.kind == "integer":
        return _integer_words(f)
    if f.kind == "string":
        return "a string"
    return f.help


def _check_number(ctx: Context, name: str, value: Any, f: Field) -> float:
    fault = number_fault(value, f.sign, numpy_scalars=False)
    if fault == "type":
        raise ctx.error(name, f"must be {_number_words(f)}, got {kind_of(value)}", value)
    if fault == "finite":
        raise ctx.error(name, f"must be {_number_words(f)}; NaN and inf are not allowed", value)
    if fault == "sign":
        raise ctx.error(name, f"must be {_number_words(f)}", value)
    if f.span is not None and not f.span[0] <= value <= f.span[1]:
        unit = f" {f.unit}" if f.unit else ""
        why = f" ({f.span_why})" if f.span_why else ""
        raise ctx.error(name, f"must be from {f.span[0]:g} to {f.span[1]:g}{unit}{why}", value)
    return float(value)


def _check_integer(ctx: Context, name: str, value: Any, f: Field) -> int:
    if not is_integer(value, numpy_scalars=False):
        raise ctx.error(name, f"must be {_integer_words(f)}, got {kind_of(value)}", value)
    low = -math.inf if f.minimum is None else f.minimum
    high = math.inf if f.maximum is None else f.maximum
    if not low <= value <= high:
        raise ctx.error(name, f"must be {_integer_words(f)}", value)
    return int(value)


def _check_choice(ctx: Context, name: str, value: Any, f: Field) -> str:
    allowed = " | ".join(f'"{c}"' for c in f.choices)
    fault = choice_fault(value, f.choices)
    if fault == "type":
        raise ctx.error(name, f"must be one of {allowed}, got {kind_of(value)}", value)
    if fault == "unknown":
        close = did_you_mean(value, f.choices, cutoff=0.5)
        hint = f"; did you mean {close!r}?" if close else ""
        raise ctx.error(name, f"must be one of {allowed}{hint}", value)
    return str(value)


def _check_string(ctx: Context, name: str, value: Any, f: Field) -> str:
    if not isinstance(value, str):
        raise ctx.error(name, f"must be a string, got {kind_of(value)}", value)
    if f.nonempty and not value.strip():
        raise ctx.error(name, "must be a non-empty string", value)
    return value


def _check_boolean(ctx: Context, name: str, value: Any, f: Field) -> bool:
    if not isinstance(value, bool):
        raise ctx.error(name, f"must be true or false, got {kind_of(value)}", value)
    return value


def _check_table(ctx: Context, name: str, value: Any, f: Field) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise ctx.error(name, f"must be a table ([{name}]), got {kind_of(value)}", value)
    return dict(value)


_CHECKERS = {
    "number": _check_number,
    "integer": _check_integer,
    "choice": _check_choice,
    "string": _check_string,
    "boolean": _check_boolean,
    "table": _check_table,
    "value": lambda ctx, name, value, f: value,
}


def read_field(ctx: Context, table: Mapping[str, Any], prefix: str, f: Field) -> Any:
    """The checked value of field ``f`` in ``table`` (under its old key if written so).

    Returns the field's default when the key is absent (:data:`OMIT` included, for
    the caller to leave out); raises :class:`ScenarioError` naming the field.
    """
    key = f.key if f.key in table or f.old_key not in table else f.old_key
    name = join(prefix, key)
    if key not in table:
        if f.default is REQUIRED:
            if f.kind == "table":
                raise ctx.error(name, "missing required table")
            raise ctx.error(name, f"missing required key ({_missing_words(f)})")
        return f.default
    return _CHECKERS[f.kind](ctx, name, table[key], f)


def read_fields(
    ctx: Context, table: Mapping[str, Any], prefix: str, schema: Schema, keys: Iterable[str]
) -> dict[str, Any]:
    """``{key: checked value}`` for ``keys`` of ``schema``, in order; absent keys
    whose default is :data:`OMIT` are left out."""
    out = {}
    for key in keys:
        value = read_field(ctx, table, prefix, field_of(schema, key))
        if value is not OMIT:
            out[key] = value
    return out


def read_table(
    ctx: Context, parent: Mapping[str, Any], prefix: str, schema: Schema, key: str
) -> dict[str, Any] | None:
    """The sub-table ``key`` of ``parent`` (None when absent and optional)."""
    return read_field(ctx, parent, prefix, field_of(schema, key))


def json_ready(ctx: Context, value: Any, field: str) -> Any:
    """Deep copy of a TOML value, refusing what JSON cannot hold (dates, NaN, inf)."""
    if isinstance(value, Mapping):
        return {str(k): json_ready(ctx, v, join(field, str(k))) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(ctx, v, f"{field}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, (datetime.date, datetime.time)):
        raise ctx.error(field, "dates and times are not allowed (use a string or a number)", value)
    if isinstance(value, float) and not math.isfinite(value):
        raise ctx.error(field, "NaN and inf are not allowed", value)
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise ctx.error(field, f"unsupported value of type {kind_of(value)}", value)
