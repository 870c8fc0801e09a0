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
import math
import types
import typing
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

from catsim.io.tables import plan_csv_path
from catsim.planning.records import TrackResult

__all__ = [
    "RecordFieldError",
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


def _only_3d(cls: type) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(cls) if f.metadata.get("only_3d"))


def _json_fields(value: Any) -> Any:
    """:func:`strict_json` of a value that may hold dataclasses, in one pass.

    The same result as ``strict_json(dataclasses.asdict(value))`` without the deep
    copy that ``asdict`` makes first (a results file converts every step of every
    plan: the copy was most of the time of saving a selection).
    """
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _json_fields(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (list, tuple)):
        return [_json_fields(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _json_fields(v) for k, v in value.items()}
    return strict_json(value)


def record_to_dict(record: Any) -> dict[str, Any]:
    """A record dataclass as a JSON-ready dict with its field names.

    Fields marked ``only_3d`` are left out of a record that is not 3D (one with an
    ``is_3d`` that is False), and fields marked ``only_lumen`` when they are None
    (a run without the lumen clearance).
    """
    out = _json_fields(record)
    if not getattr(record, "is_3d", True):
        for name in _only_3d(type(record)):
            out.pop(name, None)
    for f in dataclasses.fields(record):  # lumen-clearance fields of other runs
        if f.metadata.get("only_lumen") and out.get(f.name, 0) is None:
            del out[f.name]
    return out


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
    derived = {
        "success": track.success,
        "steps_completed": track.steps_completed,
        "total_time_s": track.total_time_s,
        "time_share_s": track.total_time_s if time_share_s is None else time_share_s,
        "evaluations": track.evaluations,
        "discrepancy_cm": track.discrepancy,
        "plan_csv": plan_csv_path(track.design, track.branch).as_posix(),
        "max_moment_Nm": track.max_moment_Nm,
        "max_strain": track.max_moment_Nm * strain_per_moment,
    }
    fields = {
        f.name: (
            [record_to_dict(s) for s in track.steps]
            if f.name == "steps"
            else _json_fields(getattr(track, f.name))
        )
        for f in dataclasses.fields(track)
    }
    if track.pattern == "planar" and not any(track.bending_directions_deg):
        del fields["pattern"], fields["bending_directions_deg"]
    if track.clearance == "fixed":  # files of runs without the lumen clearance stay as they were
        del fields["clearance"]
    if fields["failure"] is not None:
        for key in ("wall_excess", "impassable"):
            if fields["failure"][key] is None:
                del fields["failure"][key]
    return {**fields, **strict_json(derived)}


def track_from_dict(data: Mapping[str, Any]) -> TrackResult:
    """Inverse of :func:`track_to_dict`: the :class:`TrackResult` (derived keys ignored)."""
    return record_from_dict(TrackResult, data)
