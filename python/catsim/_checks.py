"""Argument checks: numbers, arrays, choices and the did-you-mean hint, the only copy.

Every public function that takes numbers from a user checks them with these, so
that the rules (real numbers only, finite, positive where required) and the
wording of the messages are the same everywhere.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from catsim.errors import show_value

#: What :func:`number_fault` accepts for ``sign``.
SIGNS = ("positive", "nonnegative", "any")


def is_number(value: object, *, numpy_scalars: bool = True) -> bool:
    """Whether ``value`` is a real number (int or float; bool is not a number).

    ``numpy_scalars=False`` accepts only Python ``int`` and ``float``, as a TOML
    file can hold.
    """
    types: tuple[type, ...] = (
        (int, float, np.integer, np.floating) if numpy_scalars else (int, float)
    )
    return not isinstance(value, bool) and isinstance(value, types)


def is_integer(value: object, *, numpy_scalars: bool = True) -> bool:
    """Whether ``value`` is an integer (bool is not)."""
    types: tuple[type, ...] = (int, np.integer) if numpy_scalars else (int,)
    return not isinstance(value, bool) and isinstance(value, types)


def number_fault(value: object, sign: str = "any", *, numpy_scalars: bool = True) -> str | None:
    """What keeps ``value`` from being a finite number of the given sign.

    Parameters
    ----------
    value : object
        The value to check.
    sign : {"positive", "nonnegative", "any"}
        Required sign.
    numpy_scalars : bool
        Whether numpy scalars count as numbers.

    Returns
    -------
    None when ``value`` passes, else ``"type"`` (not a number), ``"finite"`` (NaN or
    inf) or ``"sign"`` (wrong sign). Callers word the message.
    """
    if sign not in SIGNS:
        raise ValueError(f"sign must be one of {SIGNS}, got {sign!r}")
    if not is_number(value, numpy_scalars=numpy_scalars):
        return "type"
    v = as_float(value)
    if not math.isfinite(v):
        return "finite"
    if (sign == "positive" and v <= 0.0) or (sign == "nonnegative" and v < 0.0):
        return "sign"
    return None


def as_float(value: object) -> float:
    """``float(value)`` of a number, with an int beyond the float range as +-inf (so
    that it fails the finiteness check instead of raising OverflowError)."""
    try:
        return float(value)  # type: ignore[arg-type]
    except OverflowError:
        return math.inf if value > 0 else -math.inf  # type: ignore[operator]


def positive(value: float, name: str, unit: str = "") -> float:
    """Return ``value`` as float, or raise ValueError naming ``name``."""
    if not is_number(value):
        raise TypeError(f"{name} must be a number, got {type(value).__name__}")
    v = as_float(value)
    if not math.isfinite(v) or v <= 0.0:
        suffix = f" {unit}" if unit else ""
        raise ValueError(
            f"{name} must be a positive finite number{suffix}, got {show_value(value)}"
        )
    return v


#: Names of the numpy dtype kinds that are not real numbers, for messages.
_NOT_REAL_KINDS = {
    "b": "booleans",
    "c": "complex numbers",
    "U": "strings",
    "S": "bytes",
    "O": "objects",
    "M": "dates",
    "m": "time differences",
    "V": "records",
}


def _has_bool(value: object) -> bool:
    """Whether a (nested) list or tuple holds a bool."""
    if isinstance(value, (bool, np.bool_)):
        return True
    if isinstance(value, (list, tuple)):
        return any(_has_bool(v) for v in value)
    return False


def finite_array(value: ArrayLike, name: str, shape: tuple[int | None, ...]) -> NDArray[np.float64]:
    """Convert to a C-contiguous float64 array of the given shape (None = any size).

    Only real numbers are accepted: booleans, complex numbers (whose imaginary part
    would be dropped), strings (``"1.5"``) and other objects raise TypeError naming
    ``name``; a wrong shape or a NaN / inf raises ValueError.
    """
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of numbers: {exc}") from None
    kind = raw.dtype.kind
    if kind == "O" and all(is_number(x) for x in raw.flat):
        kind = "f"  # an object array of Python / numpy real numbers
    if kind in "iuf" and not isinstance(value, np.ndarray) and _has_bool(value):
        kind = "b"  # numpy turns [True, 0.5] into [1.0, 0.5]
    if kind not in "iuf":
        what = _NOT_REAL_KINDS.get(kind, f"dtype {raw.dtype}")
        raise TypeError(f"{name} must be an array of numbers, got {what} (real numbers only)")
    arr = np.ascontiguousarray(raw, dtype=np.float64)
    if arr.ndim != len(shape) or any(
        s is not None and s != a for s, a in zip(shape, arr.shape, strict=True)
    ):
        want = (
            "("
            + ", ".join("N" if s is None else str(s) for s in shape)
            + ("," if len(shape) == 1 else "")
            + ")"
        )
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return arr


def finite_scalar(value: object, name: str) -> float:
    """Return ``value`` as a finite float, or raise TypeError / ValueError naming ``name``."""
    if not is_number(value):
        raise TypeError(f"{name} must be a number, got {type(value).__name__}")
    v = as_float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {show_value(value)}")
    return v


def integer(
    value: object, name: str, minimum: int | None = None, maximum: int | None = None
) -> int:
    """Return ``value`` as an int, or raise TypeError (not an integer: a float such as
    1.5 or 2.0, a bool, a string) / ValueError (outside ``minimum..maximum``) naming
    ``name``."""
    if not is_integer(value):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__} {value!r}")
    v = int(value)  # type: ignore[call-overload]
    if (minimum is not None and v < minimum) or (maximum is not None and v > maximum):
        if maximum is None:
            allowed = f">= {minimum}"
        elif minimum is None:
            allowed = f"<= {maximum}"
        else:
            allowed = f"from {minimum} to {maximum}"
        raise ValueError(f"{name} must be an integer {allowed}, got {v}")
    return v


def optional_integer(
    value: object, name: str, minimum: int | None = None, maximum: int | None = None
) -> int | None:
    """None, or :func:`integer`."""
    return None if value is None else integer(value, name, minimum, maximum)


def flag(value: object, name: str) -> bool:
    """Return ``value`` if it is a bool, else raise TypeError naming ``name``."""
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be True or False, got {type(value).__name__} {value!r}")
    return bool(value)


def did_you_mean(word: object, choices: Iterable[str], cutoff: float = 0.6) -> str | None:
    """The choice closest to ``word`` (difflib ratio >= ``cutoff``), or None."""
    close = difflib.get_close_matches(str(word), list(choices), n=1, cutoff=cutoff)
    return close[0] if close else None


def choice_fault(value: object, choices: Iterable[str]) -> str | None:
    """None when ``value`` is one of ``choices``; else ``"type"`` (not a string) or
    ``"unknown"``. Callers word the message (with :func:`did_you_mean`)."""
    if not isinstance(value, str):
        return "type"
    return None if value in tuple(choices) else "unknown"
