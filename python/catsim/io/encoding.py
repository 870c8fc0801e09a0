"""Records to and from JSON values: strict JSON, any record dataclass read back field
by field from its type hints (no hand-written list of its fields), and trajectories.

Strict JSON has no NaN or infinity: non-finite numbers are written as ``null`` and
read back as NaN.

Files of 2D, planar runs stay as they were before 3D existed: a record field marked
``only_3d`` (the base frame and roll of a :class:`~catsim.planning.records.StepRecord`)
is written only for a 3D step, and a trajectory's ``pattern`` and
``bending_directions_deg`` only for a non-planar design; missing, they read back as
their defaults (2D, planar).
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import operator
import types
import typing
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import orjson

from catsim.io.memo import SaveMemo, once
from catsim.planning.records import TrackResult

__all__ = [
    "RecordFieldError",
    "json_bytes",
    "raw_record",
    "raw_track",
    "read_float",
    "read_int",
    "record_from_dict",
    "record_to_dict",
    "strict_json",
    "track_from_dict",
    "track_to_dict",
]

R = TypeVar("R")


class RecordFieldError(ValueError):
    """A value of a record that cannot be read, with the dotted path to it inside
    the record (``steps[3].d_tip``) and the reason."""

    def __init__(self, path: str, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"{path}: {reason}")

    def within(self, outer: str) -> RecordFieldError:
        """The same error one level up (``outer`` is a field name or ``[i]``)."""
        sep = "" if self.path.startswith("[") else "."
        return RecordFieldError(f"{outer}{sep}{self.path}", self.reason)


def _at(path: str, read: Callable[[Any], Any], value: Any) -> Any:
    """``read(value)``, a failure re-raised as a :class:`RecordFieldError` at ``path``."""
    try:
        return read(value)
    except RecordFieldError as exc:
        raise exc.within(path) from None
    except (TypeError, ValueError) as exc:
        raise RecordFieldError(path, str(exc)) from None


def _items(value: Any) -> Any:
    if not isinstance(value, (list, tuple)):
        raise TypeError(f"expected an array, got {value!r}")
    return value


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


def read_float(value: Any) -> float:
    """A float read from JSON: ``null`` (written for NaN/inf) reads as NaN."""
    if value is None:
        return math.nan
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"expected a number or null, got {value!r}")
    return float(value)


def read_int(value: Any) -> int:
    """An integer read from JSON (a boolean is not one)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise TypeError(f"expected an integer, got {value!r}")
    return value


def _read_str(value: Any) -> str:
    return str(value)


def _read_bool(value: Any) -> bool:
    if not isinstance(value, bool):
        raise TypeError(f"expected true or false, got {value!r}")
    return value


_SCALAR_READERS: dict[Any, Callable[[Any], Any]] = {
    bool: _read_bool,
    float: read_float,
    int: read_int,
    str: _read_str,
}


def _reader(hint: Any) -> Callable[[Any], Any]:
    """How to read one JSON value of type ``hint``: a scalar, a tuple or list of them,
    a record dataclass, or one of these or None."""
    if hint in _SCALAR_READERS:
        return _SCALAR_READERS[hint]
    if dataclasses.is_dataclass(hint):
        return lambda value: record_from_dict(hint, value)
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType) and type(None) in args:
        (inner,) = (a for a in args if a is not type(None))
        read = _reader(inner)
        return lambda value: None if value is None else read(value)
    if origin is list:
        item = _reader(args[0])
        return lambda value: [_at(f"[{i}]", item, v) for i, v in enumerate(_items(value))]
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            item = _reader(args[0])
            return lambda value: tuple(_at(f"[{i}]", item, v) for i, v in enumerate(_items(value)))
        items = [_reader(a) for a in args]

        def fixed(value: Any) -> tuple[Any, ...]:
            if len(_items(value)) != len(items):
                raise ValueError(f"expected {len(items)} values, got {len(value)}")
            return tuple(
                _at(f"[{i}]", read, v) for i, (read, v) in enumerate(zip(items, value, strict=True))
            )

        return fixed
    raise TypeError(f"no JSON reader for the type {hint!r}")


@functools.cache
def _readers(cls: type) -> tuple[tuple[str, Callable[[Any], Any], bool], ...]:
    """(name, reader, required) per field of the record dataclass ``cls``."""
    hints = typing.get_type_hints(cls)
    return tuple(
        (
            f.name,
            _reader(hints[f.name]),
            f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING,
        )
        for f in dataclasses.fields(cls)
    )


def _json_fields(value: Any) -> Any:
    """:func:`strict_json` of a value that may hold dataclasses, in one pass.

    The same result as ``strict_json(dataclasses.asdict(value))`` without the deep
    copy that ``asdict`` makes first.
    """
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _json_fields(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (list, tuple)):
        return [_json_fields(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _json_fields(v) for k, v in value.items()}
    return strict_json(value)


def _strict(value: Any) -> Any:
    """:func:`_json_fields` with the types of record fields first (exact type checks:
    a store converts every field of every step it keeps)."""
    kind = type(value)
    if kind is float:
        return value if _isfinite(value) else None
    if kind is int or kind is str or kind is bool or value is None:
        return value
    if kind is tuple or kind is list:
        return [_strict(v) for v in value]
    return _json_fields(value)


_isfinite = math.isfinite


@functools.cache
def _layout(
    cls: type, keep_3d: bool
) -> tuple[Callable[[Any], tuple[Any, ...]], tuple[str, ...], tuple[str, ...]]:
    """How to read a record of ``cls`` into a dict, computed once per record type:
    (getter of the kept fields, their names, the ``only_lumen`` names among them)."""
    names = tuple(
        f.name for f in dataclasses.fields(cls) if keep_3d or not f.metadata.get("only_3d")
    )
    lumen = tuple(
        f.name for f in dataclasses.fields(cls) if f.metadata.get("only_lumen") and f.name in names
    )
    get = operator.attrgetter(*names)
    if len(names) == 1:  # attrgetter of one name returns the value itself
        return (lambda r, get=get: (get(r),)), names, lumen
    return get, names, lumen


def raw_record(record: Any) -> dict[str, Any]:
    """The fields :func:`record_to_dict` writes, values as they are (tuples, NaN,
    nested dataclasses): what :func:`json_bytes` turns into the same JSON."""
    get, names, lumen = _layout(type(record), bool(getattr(record, "is_3d", True)))
    out = dict(zip(names, get(record), strict=True))
    for name in lumen:  # lumen-clearance fields of other runs
        if out[name] is None:
            del out[name]
    return out


def record_to_dict(record: Any) -> dict[str, Any]:
    """A record dataclass as a JSON-ready dict with its field names.

    Fields marked ``only_3d`` are left out of a record that is not 3D (one with an
    ``is_3d`` that is False), and fields marked ``only_lumen`` when they are None
    (a run without the lumen clearance).
    """
    return {k: _strict(v) for k, v in raw_record(record).items()}


def _default(value: Any) -> Any:
    """What :func:`json_bytes` writes for a type orjson has no rule for (the rules of
    :func:`strict_json`)."""
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, tuple):  # a named tuple
        return list(value)
    if isinstance(value, Mapping):
        return {str(k): v for k, v in value.items()}
    if isinstance(value, float):
        return float(value)
    if hasattr(value, "tolist"):  # numpy scalar or array
        return value.tolist()
    raise TypeError(f"cannot write {type(value).__name__} to results.json: {value!r}")


def json_bytes(value: Any) -> bytes:
    """Strict JSON of ``value`` as UTF-8 bytes, without indentation: what
    ``json.dumps(strict_json(value))`` writes (non-finite numbers as null), read back
    equal, but written by orjson (a selection's results are tens of megabytes).

    ``value`` may hold tuples, NaN, numpy values, dataclasses and paths. A value
    orjson refuses (an integer beyond 64 bits, a key that is not a string) is
    written by the standard library instead: the same JSON, only slower.
    """
    try:
        return orjson.dumps(value, default=_default, option=orjson.OPT_SERIALIZE_NUMPY)
    except TypeError:
        pass
    text = json.dumps(
        _json_fields(value), allow_nan=False, ensure_ascii=False, separators=(",", ":")
    )
    return text.encode("utf-8")


def record_from_dict(cls: type[R], data: Mapping[str, Any]) -> R:
    """Inverse of :func:`record_to_dict`: every field read by its type hint.

    Keys that are not fields are ignored; a field with a default may be missing.

    Raises
    ------
    KeyError
        A required field is missing.
    RecordFieldError
        A value of the wrong type or length (a ValueError naming the field).
    """
    if not isinstance(data, Mapping):
        raise TypeError(f"expected an object, got {data!r}")
    values = {}
    for name, read, required in _readers(cls):
        if name in data:
            values[name] = _at(name, read, data[name])
        elif required:
            raise KeyError(name)
    return cls(**values)


def track_to_dict(
    track: TrackResult, time_share_s: float | None = None, strain_per_moment: float = math.nan
) -> dict[str, Any]:
    """One trajectory: its fields (the plan, the failure), then its derived numbers.

    Parameters
    ----------
    track : TrackResult
    time_share_s : float, optional
        The branch's share of the computation time when steps were shared with
        other branches (default: its full time).
    strain_per_moment : float, optional
        r / (E I) in 1/(N·m), for the largest strain of the plan (method.md section 9).
    """
    return orjson.loads(json_bytes(raw_track(track, time_share_s, strain_per_moment)))


@functools.cache
def _track_fields() -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(TrackResult))


def raw_track(
    track: TrackResult,
    time_share_s: float | None = None,
    strain_per_moment: float = math.nan,
    memo: SaveMemo | None = None,
) -> dict[str, Any]:
    """:func:`track_to_dict` with values as they are, for :func:`json_bytes`.

    ``memo`` (the :class:`~catsim.io.memo.SaveMemo` of a save) holds the track's
    derived numbers, which the CSV files write too, and the dicts of step records:
    branches that share a prefix share its record objects (a selection's tracks hold
    each shared step once per branch), so each is converted once.
    """
    memo = SaveMemo() if memo is None else memo
    facts, steps = memo.facts(track), memo.steps
    plan = [once(steps, s, raw_record) for s in track.steps]
    fields: dict[str, Any] = {}
    for name in _track_fields():
        if name == "steps":
            fields[name] = plan
        elif name == "failure":
            failure = track.failure
            fields[name] = None if failure is None else _raw_failure(failure)
        else:
            fields[name] = getattr(track, name)
    if track.pattern == "planar" and not any(track.bending_directions_deg):
        del fields["pattern"], fields["bending_directions_deg"]
    if track.clearance == "fixed":  # files of runs without the lumen clearance stay as they were
        del fields["clearance"]
    fields["success"] = facts.success
    fields["steps_completed"] = facts.steps_completed
    fields["total_time_s"] = facts.total_time_s
    fields["time_share_s"] = facts.total_time_s if time_share_s is None else time_share_s
    fields["evaluations"] = facts.evaluations
    fields["discrepancy_cm"] = facts.discrepancy
    fields["plan_csv"] = facts.plan_csv.as_posix()
    fields["max_moment_Nm"] = facts.max_moment_Nm
    fields["max_strain"] = facts.max_moment_Nm * strain_per_moment
    return fields


def _raw_failure(failure: Any) -> dict[str, Any]:
    """Every field of a :class:`StepFailure` (``wall_excess`` and ``impassable`` only
    when set: the files of other runs stay as they were)."""
    get, names, _ = _layout(type(failure), True)
    out = dict(zip(names, get(failure), strict=True))
    for key in ("wall_excess", "impassable"):
        if key in out and out[key] is None:
            del out[key]
    return out


def track_from_dict(data: Mapping[str, Any]) -> TrackResult:
    """Inverse of :func:`track_to_dict`: the :class:`TrackResult` (derived keys ignored)."""
    return record_from_dict(TrackResult, data)
