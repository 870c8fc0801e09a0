"""Optimiser options: a typed frozen dataclass built from loosely typed user values.

Options reach an optimiser from a scenario file (``[optimizer] options = {...}``) or
the command line (``--opt population_size=80``), so values may be strings.
:meth:`OptimizerOptions.from_mapping` coerces each value to its declared type
(``"80"`` for an int, ``"true"`` for a bool, ``"none"`` for an optional), rejects
unknown names with the valid ones and a did-you-mean hint, and runs the subclass's
range checks (:func:`check_positive`, :func:`check_at_least`, :func:`check_fraction`
or its own).
"""

from __future__ import annotations

import functools
import math
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from typing import Any, TypeVar

import numpy as np

from catsim._checks import did_you_mean

__all__ = ["OptimizerOptions", "check_at_least", "check_fraction", "check_positive"]

_TRUE = {"true", "yes", "on", "1"}
_FALSE = {"false", "no", "off", "0"}
_NONE = {"none", "null", ""}

_O = TypeVar("_O", bound="OptimizerOptions")


def _is_optional(tp: Any) -> tuple[bool, Any]:
    """Split ``X | None`` into ``(True, X)``; other types give ``(False, tp)``."""
    origin = typing.get_origin(tp)
    if origin is typing.Union or origin is types.UnionType:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1 and len(typing.get_args(tp)) == 2:
            return True, args[0]
    return False, tp


def _to_bool(value: Any, where: str) -> bool:
    """``True``/``False``, ``"true"``/``"yes"``/``"on"``/``"1"`` (and the negatives), 0 or 1."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, str) and value.strip().lower() in _TRUE | _FALSE:
        return value.strip().lower() in _TRUE
    if isinstance(value, (int, np.integer)) and value in (0, 1):
        return bool(value)
    raise ValueError(f"{where} must be a boolean (true/false), got {value!r}")


def _to_int(value: Any, where: str) -> int:
    """An integer, or a string or float holding an integral finite number (``"1e2"``)."""
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{where} must be an integer, got {value!r}")
    if isinstance(value, (int, np.integer)):
        return int(value)
    num: float
    if isinstance(value, str):
        text = value.strip()
        try:
            return int(text)
        except ValueError:
            pass
        try:
            num = float(text)
        except ValueError:
            raise ValueError(f"{where} must be an integer, got {value!r}") from None
    elif isinstance(value, (float, np.floating)):
        num = float(value)
    else:
        raise ValueError(f"{where} must be an integer, got {value!r}")
    if not math.isfinite(num) or not num.is_integer():
        raise ValueError(f"{where} must be an integer, got {value!r}")
    return int(num)


def _to_float(value: Any, where: str) -> float:
    """A finite number, or a string holding one."""
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{where} must be a number, got {value!r}")
    num: float
    if isinstance(value, str):
        try:
            num = float(value.strip())
        except ValueError:
            raise ValueError(f"{where} must be a number, got {value!r}") from None
    elif isinstance(value, (int, float, np.integer, np.floating)):
        num = float(value)
    else:
        raise ValueError(f"{where} must be a number, got {value!r}")
    if not math.isfinite(num):
        raise ValueError(f"{where} must be finite, got {value!r}")
    return num


def _to_str(value: Any, where: str) -> str:
    """A string, unchanged."""
    if isinstance(value, str):
        return value
    raise ValueError(f"{where} must be a string, got {value!r}")


_COERCE: dict[type, Callable[[Any, str], Any]] = {
    bool: _to_bool,
    int: _to_int,
    float: _to_float,
    str: _to_str,
}


def _coerce(value: Any, tp: Any, where: str) -> Any:
    """Coerce one option value to the declared type ``tp`` or raise ``ValueError``."""
    optional, base = _is_optional(tp)
    if value is None or (optional and isinstance(value, str) and value.strip().lower() in _NONE):
        if optional:
            return None
        raise ValueError(f"{where} must not be None")
    coerce = _COERCE.get(base) if isinstance(base, type) else None
    if coerce is None:
        raise TypeError(f"{where}: unsupported option type {tp!r} (use int, float, bool, str)")
    return coerce(value, where)


@functools.cache
def _type_hints(cls: type) -> dict[str, Any]:
    """The resolved field types of an options class, once per class: resolving the
    string annotations costs about 1 ms, and every tracker and every fallback builds
    its optimiser's options."""
    return typing.get_type_hints(cls)


@dataclass(frozen=True)
class OptimizerOptions:
    """Base class for an optimiser's options: a frozen dataclass with typed defaults.

    Subclass it with fields of type ``int``, ``float``, ``bool``, ``str`` or
    ``X | None`` and build instances with :meth:`from_mapping`, which accepts the
    loosely typed values of scenario files and the command line (``"80"`` for an
    int, ``"true"`` for a bool, ``"none"`` for an optional). Override
    :meth:`validate` for range checks.
    """

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Names of the declared options, in declaration order."""
        return tuple(f.name for f in fields(cls) if f.init)

    @classmethod
    def from_mapping(
        cls: type[_O], options: Mapping[str, Any] | None = None, *, context: str = "optimizer"
    ) -> _O:
        """Build options from a mapping of names to (possibly string) values.

        Parameters
        ----------
        options : mapping, optional
            Option name -> value. Dashes in names are read as underscores
            (``population-size`` = ``population_size``).
        context : str
            Prefix for error messages, e.g. ``"optimizer 'ga'"`` or a file and table.

        Returns
        -------
        OptimizerOptions
            An instance of ``cls`` with every value coerced to its declared type.

        Raises
        ------
        ValueError
            For an unknown name (with the valid names and a did-you-mean
            suggestion), a value that cannot be coerced, or a failed :meth:`validate`.
        """
        names = cls.field_names()
        hints = _type_hints(cls)
        if options is None:
            options = {}
        if not isinstance(options, Mapping):
            raise ValueError(
                f"{context}: options must be a table of name = value, got {type(options).__name__}"
            )
        values: dict[str, Any] = {}
        for key, value in options.items():
            if not isinstance(key, str):
                raise ValueError(f"{context}: option names must be strings, got {key!r}")
            name = key.strip().replace("-", "_")
            if name in values:
                raise ValueError(f"{context}: option {name!r} is given twice")
            if name not in names:
                close = did_you_mean(name, names)
                hint = f" (did you mean {close!r}?)" if close else ""
                valid = ", ".join(names) if names else "(none)"
                raise ValueError(f"{context}: unknown option {key!r}{hint}; valid options: {valid}")
            values[name] = _coerce(value, hints[name], f"{context}: option {name!r}")
        obj = cls(**values)
        try:
            obj.validate()
        except ValueError as exc:
            raise ValueError(f"{context}: {exc}") from None
        return obj

    def validate(self) -> None:
        """Check value ranges; raise ``ValueError`` naming the option. Default: no checks."""

    def as_dict(self) -> dict[str, Any]:
        """Options as a plain dict (for result files)."""
        return {name: getattr(self, name) for name in self.field_names()}


def check_positive(options: OptimizerOptions, *names: str, allow_none: bool = True) -> None:
    """Raise ``ValueError`` unless each named option is > 0 (or None when allowed)."""
    for name in names:
        value = getattr(options, name)
        if value is None and allow_none:
            continue
        if value is None or not value > 0:
            raise ValueError(f"option {name!r} must be > 0, got {value!r}")


def check_fraction(options: OptimizerOptions, *names: str) -> None:
    """Raise ``ValueError`` unless each named option lies in [0, 1]."""
    for name in names:
        value = getattr(options, name)
        if not 0.0 <= value <= 1.0:
            raise ValueError(f"option {name!r} must lie in [0, 1], got {value!r}")


def check_at_least(options: OptimizerOptions, minimum: float, *names: str) -> None:
    """Raise ``ValueError`` unless each named option is >= ``minimum``; None is skipped."""
    for name in names:
        value = getattr(options, name)
        if value is not None and value < minimum:
            raise ValueError(f"option {name!r} must be >= {minimum}, got {value}")
