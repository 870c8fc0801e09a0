"""One error family for every input catsim rejects.

A :class:`CatsimError` names where the problem is (the file, the dotted field, the
line), the offending value and the reason, so that the command line can print one
line and exit with status 2. Subclasses say which kind of input was wrong; they add
no behaviour, so pickling (errors travel back from worker processes) is written once,
here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

__all__ = ["NO_VALUE", "CatsimError", "show_value"]


class _NoValue:
    """Marker for 'no offending value' (None is a value a user can write)."""

    _instance: _NoValue | None = None

    def __new__(cls) -> _NoValue:
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __reduce__(self) -> str:
        return "NO_VALUE"

    def __repr__(self) -> str:
        return "NO_VALUE"


NO_VALUE: Any = _NoValue()


def show_value(value: Any, limit: int = 60) -> str:
    """A value as it would be written in TOML, shortened for messages."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, str):
        text = '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    elif isinstance(value, float):
        text = (
            "nan"
            if math.isnan(value)
            else ("inf" if value == math.inf else "-inf" if value == -math.inf else repr(value))
        )
    elif isinstance(value, Mapping):
        text = "{" + ", ".join(f"{k} = {show_value(v, limit)}" for k, v in value.items()) + "}"
    elif isinstance(value, (list, tuple)):
        text = "[" + ", ".join(show_value(v, limit) for v in value) + "]"
    elif isinstance(value, int) and abs(value).bit_length() > 128:
        # str() of a huge int is slow and refused past 4300 digits: say its size.
        digits = int(abs(value).bit_length() * 0.30103) + 1
        text = f"{'-' if value < 0 else ''}an integer of about {digits} digits"
    else:
        text = str(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


class CatsimError(ValueError):
    """Bad input: ``str()`` reads ``"FILE[:LINE]: FIELD = VALUE: REASON"``.

    Attributes
    ----------
    file : Path or None
        The file the input came from, when there is one.
    field : str or None
        Dotted path of the offending field (``"catheter.radius_cm"``), or None for
        whole-input problems.
    value : object
        The offending value, or None when there is none (see :attr:`has_value`).
    reason : str
        What is wrong and what is allowed.
    line : int or None
        1-based line in a text file, when the problem is on one line.
    """

    def __init__(
        self,
        reason: str,
        *,
        file: str | Path | None = None,
        field: str | None = None,
        value: Any = NO_VALUE,
        line: int | None = None,
        display: str | None = None,
    ) -> None:
        self.file = None if file is None else Path(file)
        self.field = field
        self.has_value = value is not NO_VALUE
        self.value = value if self.has_value else None
        self.reason = reason
        self.line = line
        self.display = display
        super().__init__(self._message())

    def _where(self) -> str | None:
        where = self.display if self.display is not None else self.file
        if where is None:
            return None
        return f"{where}:{self.line}" if self.line is not None else str(where)

    def _message(self) -> str:
        parts = []
        where = self._where()
        if where is not None:
            parts.append(where)
        if self.field is not None:
            parts.append(
                f"{self.field} = {show_value(self.value)}" if self.has_value else self.field
            )
        parts.append(self.reason)
        return ": ".join(parts)

    def __reduce__(self) -> tuple[Any, ...]:
        # Errors cross process boundaries (worker pools); keep every attribute,
        # whatever the subclass's constructor signature.
        return (_rebuild, (type(self), dict(self.__dict__), self.args))


def _rebuild(cls: type[CatsimError], state: dict[str, Any], args: tuple[Any, ...]) -> CatsimError:
    err = cls.__new__(cls)
    Exception.__init__(err, *args)
    err.__dict__.update(state)
    return err
