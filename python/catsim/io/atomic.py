"""Files replaced whole: a reader (or a second writer) never sees half of one."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TextIO

__all__ = ["atomic_open", "atomic_write"]


@contextmanager
def _replacing(path: Path, mode: str, **open_args: Any) -> Iterator[Any]:
    """A temporary file of its own in ``path``'s folder, opened with ``mode``, renamed
    over ``path`` when the block succeeds (and removed when it fails)."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, mode, **open_args) as fh:
            yield fh
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


@contextmanager
def atomic_open(path: Path, newline: str | None = None) -> Iterator[TextIO]:
    """Write ``path`` through a temporary file of its own in the same folder, renamed
    over ``path`` when the block succeeds (and removed when it fails)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with _replacing(path, "w", encoding="utf-8", newline=newline) as fh:
        yield fh


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` whole, as :func:`atomic_open` does (one write call,
    no text layer: results folders write a thousand plan files and a large JSON)."""
    with _replacing(path, "wb") as fh:
        fh.write(data)
