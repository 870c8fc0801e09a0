"""The durable store of a run: finished units of work, one transaction each.

A results folder holds ``results.sqlite``, an SQLite database (the standard
library's embedded engine: transactional, crash-safe in WAL mode, no server, one file
that ``sqlite3`` and every data tool can open). A run writes its header (the scenario,
seed, optimiser, versions: everything that decides its numbers) when it starts, and
each finished unit of work (for ``select``: the steps a group of branches ran
together) in a transaction of its own as soon as it finishes. A process killed at any
moment therefore loses at most the units in flight; a resumed run reads the finished
units back and computes only the rest. ``results.json`` and the CSV files are views
of the store, rebuilt from it.

Values are stored as JSON text: Python writes floats with ``repr``, which reads back
to the same bits, so a resumed run continues from exactly the state it stopped in.

Two runs must not write one folder: :class:`FolderLock` holds an exclusive ``flock``
on ``<folder>/.catsim.lock`` (released by the kernel when the process dies, however it
dies) and writes the holder's pid into it so that a second run can name it.
"""

from __future__ import annotations

import fcntl
import json
import os
import sqlite3
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from catsim.errors import CatsimError

__all__ = [
    "LOCK_FILE",
    "STORE_FILE",
    "FolderLock",
    "FolderLockedError",
    "RunStore",
    "StoreError",
    "header_differences",
    "unit_json",
]

STORE_FILE = "results.sqlite"
LOCK_FILE = ".catsim.lock"
_SCHEMA_VERSION = 1
#: One prepared statement for every put (sqlite3 caches it by its text).
_PUT = "INSERT OR REPLACE INTO units VALUES (?, ?, ?)"


class StoreError(CatsimError):
    """A results store that cannot be used (corrupt, another format, another run)."""


class FolderLockedError(CatsimError):
    """Another catsim process holds the results folder."""


class FolderLock:
    """An exclusive lock on a results folder for the lifetime of a run.

    Parameters
    ----------
    folder : Path
        The results folder; it must exist.

    Raises
    ------
    FolderLockedError
        When another process holds the lock (the message names its pid).
    """

    def __init__(self, folder: str | Path) -> None:
        self.path = Path(folder) / LOCK_FILE
        self._fd: int | None = None

    def acquire(self) -> FolderLock:
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode("ascii", "replace").strip() or "unknown"
            os.close(fd)
            raise FolderLockedError(
                f"another catsim run (pid {holder}) is writing this results folder; "
                "wait for it to finish or choose another --out",
                file=self.path.parent,
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode("ascii"), 0)
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is not None:
            os.ftruncate(self._fd, 0)
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> FolderLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


def header_differences(stored: Mapping[str, Any], wanted: Mapping[str, Any]) -> list[str]:
    """The dotted keys whose values differ between two run headers, with both values."""
    out: list[str] = []

    def walk(a: Any, b: Any, where: str) -> None:
        if isinstance(a, Mapping) and isinstance(b, Mapping):
            for key in sorted(set(a) | set(b), key=str):
                sub = f"{where}.{key}" if where else str(key)
                if key not in a:
                    out.append(f"{sub}: not set before, {b[key]!r} now")
                elif key not in b:
                    out.append(f"{sub}: {a[key]!r} before, not set now")
                else:
                    walk(a[key], b[key], sub)
        elif a != b:
            out.append(f"{where}: {a!r} before, {b!r} now")

    walk(stored, wanted, "")
    return out


class RunStore:
    """The store of one run in a results folder (see the module docstring).

    Use :meth:`create` for a new run and :meth:`open` to resume or read one.
    """

    def __init__(self, path: Path, connection: sqlite3.Connection) -> None:
        self.path = path
        self._db = connection

    # ------------------------------------------------------------------ opening

    @staticmethod
    def _connect(path: Path) -> sqlite3.Connection:
        # isolation_level=None: transactions are explicit (BEGIN IMMEDIATE ... COMMIT).
        db = sqlite3.connect(path, isolation_level=None, timeout=30.0)
        db.execute("PRAGMA journal_mode=WAL")
        db.execute("PRAGMA synchronous=FULL")  # a committed unit survives a crash
        return db

    @classmethod
    def create(cls, folder: str | Path, header: Mapping[str, Any]) -> RunStore:
        """A new, empty store for a run with this ``header`` (replaces an old store)."""
        path = Path(folder) / STORE_FILE
        for suffix in ("", "-wal", "-shm"):
            Path(str(path) + suffix).unlink(missing_ok=True)
        db = cls._connect(path)
        with _transaction(db):
            db.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
            db.execute(
                "CREATE TABLE units (kind TEXT NOT NULL, key TEXT NOT NULL, "
                "value TEXT NOT NULL, PRIMARY KEY (kind, key))"
            )
            db.executemany(
                "INSERT INTO meta VALUES (?, ?)",
                [
                    ("schema_version", json.dumps(_SCHEMA_VERSION)),
                    ("header", unit_json(header)),
                    ("complete", "false"),
                ],
            )
        return cls(path, db)

    @classmethod
    def open(cls, folder: str | Path) -> RunStore:
        """The store of an earlier run in ``folder``.

        Raises
        ------
        StoreError
            When there is none, or it is not a catsim store of this schema version.
        """
        path = Path(folder) / STORE_FILE
        if not path.is_file():
            raise StoreError("no results store here (nothing to resume)", file=path)
        try:
            db = cls._connect(path)
            version = db.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
        except sqlite3.DatabaseError as exc:
            raise StoreError(f"not a readable catsim results store ({exc})", file=path) from None
        if version is None or json.loads(version[0]) != _SCHEMA_VERSION:
            db.close()
            raise StoreError(
                f"results store schema {version and version[0]}, expected {_SCHEMA_VERSION}",
                file=path,
                field="meta.schema_version",
            )
        return cls(path, db)

    # ------------------------------------------------------------------ contents

    def _meta(self, key: str) -> Any:
        try:
            row = self._db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
            return None if row is None else json.loads(row[0])
        except (sqlite3.DatabaseError, json.JSONDecodeError) as exc:
            raise StoreError(f"unreadable store ({exc})", file=self.path, field=key) from None

    @property
    def header(self) -> dict[str, Any]:
        """The header the run was started with."""
        header = self._meta("header")
        if not isinstance(header, dict):
            raise StoreError("the run header is missing", file=self.path, field="meta.header")
        return header

    @property
    def complete(self) -> bool:
        return self._meta("complete") is True

    def mark_complete(self, complete: bool = True) -> None:
        with _transaction(self._db):
            self._db.execute(
                "UPDATE meta SET value = ? WHERE key = 'complete'", (json.dumps(bool(complete)),)
            )

    def put(self, kind: str, key: str, value: Mapping[str, Any]) -> None:
        """Store one finished unit durably (its own transaction); replaces an equal key."""
        self.put_text(kind, key, unit_json(value))

    def put_text(self, kind: str, key: str, text: str) -> None:
        """:meth:`put` of a unit already written as JSON text (read back by ``json.loads``,
        so NaN and infinity may be written as Python's json writes them).

        One statement outside BEGIN ... COMMIT is a transaction of its own in SQLite:
        when it returns, the unit is committed and, with ``synchronous=FULL``, on disk
        (the write-ahead log synced), so a unit is durable before it is reported.
        """
        self._db.execute(_PUT, (kind, key, text))

    def units(self, kind: str) -> dict[str, dict[str, Any]]:
        """Every stored unit of one kind, by key, in the order they were stored."""
        try:
            rows = self._db.execute(
                "SELECT key, value FROM units WHERE kind = ? ORDER BY rowid", (kind,)
            ).fetchall()
            return {key: json.loads(value) for key, value in rows}
        except (sqlite3.DatabaseError, json.JSONDecodeError) as exc:
            raise StoreError(f"unreadable store ({exc})", file=self.path, field=kind) from None

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> RunStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _transaction:
    """BEGIN IMMEDIATE ... COMMIT, rolled back on any exception."""

    def __init__(self, db: sqlite3.Connection) -> None:
        self.db = db

    def __enter__(self) -> sqlite3.Connection:
        self.db.execute("BEGIN IMMEDIATE")
        return self.db

    def __exit__(self, exc_type: object, *rest: object) -> None:
        self.db.execute("ROLLBACK" if exc_type is not None else "COMMIT")


def unit_json(value: Any) -> str:
    """A stored value as the store writes it: compact JSON with NaN and inf kept
    (Python's json writes and reads them): the store is read back only by catsim,
    and a resumed run must see exactly what was computed."""
    return json.dumps(value, separators=(",", ":"), ensure_ascii=False)
