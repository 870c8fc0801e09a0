"""The durable results store (catsim.io.store): transactions, exact floats, locks."""

from __future__ import annotations

import math
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from catsim.errors import CatsimError
from catsim.io.store import (
    LOCK_FILE,
    STORE_FILE,
    FolderLock,
    FolderLockedError,
    RunStore,
    StoreError,
    header_differences,
)

HEADER = {"scenario": {"name": "tree_a", "seed": 0}, "optimizer": {"name": "ga"}, "counts": [1, 2]}


def test_units_read_back_bit_for_bit(tmp_path: Path) -> None:
    # Hard floats: not representable in decimal, negative zero, subnormal, huge, NaN, inf.
    values = [0.1 + 0.2, -0.0, 5e-324, 1.7976931348623157e308, 1 / 3, math.nan, -math.inf]
    with RunStore.create(tmp_path, HEADER) as store:
        store.put("group", "1:0,1", {"x": values, "nested": {"k": [1, 2]}})
        store.put("group", "1:2", {"x": [2.0]})
    with RunStore.open(tmp_path) as store:
        units = store.units("group")
        assert list(units) == ["1:0,1", "1:2"]  # stored order
        got = units["1:0,1"]["x"]
        for a, b in zip(values, got, strict=True):
            assert (math.isnan(a) and math.isnan(b)) or (
                a == b and math.copysign(1, a) == math.copysign(1, b)
            )
        assert units["1:0,1"]["nested"] == {"k": [1, 2]}
        assert store.header == HEADER
        assert store.complete is False
        store.mark_complete()
    with RunStore.open(tmp_path) as store:
        assert store.complete is True


def test_put_replaces_an_equal_key(tmp_path: Path) -> None:
    with RunStore.create(tmp_path, HEADER) as store:
        store.put("group", "k", {"v": 1})
        store.put("group", "k", {"v": 2})
        assert store.units("group") == {"k": {"v": 2}}
        assert store.units("other") == {}


def test_create_replaces_an_old_store(tmp_path: Path) -> None:
    with RunStore.create(tmp_path, HEADER) as store:
        store.put("group", "k", {"v": 1})
    with RunStore.create(tmp_path, {"other": True}) as store:
        assert store.units("group") == {}
        assert store.header == {"other": True}


def test_header_differences_name_the_key_and_both_values() -> None:
    wanted = {"scenario": {"name": "tree_a", "seed": 1}, "optimizer": {"name": "ga"}, "x": 1}
    diffs = header_differences(HEADER, wanted)
    assert diffs == [
        "counts: [1, 2] before, not set now",
        "scenario.seed: 0 before, 1 now",
        "x: not set before, 1 now",
    ]
    assert header_differences(HEADER, dict(HEADER)) == []


def test_open_without_a_store_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(StoreError, match="no results store here") as info:
        RunStore.open(tmp_path)
    assert isinstance(info.value, CatsimError)
    assert info.value.file == tmp_path / STORE_FILE


def test_a_corrupt_store_is_a_clear_error(tmp_path: Path) -> None:
    (tmp_path / STORE_FILE).write_bytes(b"this is not a database" * 100)
    with pytest.raises(StoreError, match="not a readable catsim results store"):
        RunStore.open(tmp_path)


def test_a_store_of_another_schema_is_refused(tmp_path: Path) -> None:
    with RunStore.create(tmp_path, HEADER):
        pass
    db = sqlite3.connect(tmp_path / STORE_FILE)
    db.execute("UPDATE meta SET value = '99' WHERE key = 'schema_version'")
    db.commit()
    db.close()
    with pytest.raises(StoreError, match="schema 99, expected 1") as info:
        RunStore.open(tmp_path)
    assert info.value.field == "meta.schema_version"


_WRITER = textwrap.dedent(
    """
    import os, signal, sys
    from catsim.io.store import RunStore
    store = RunStore.create(sys.argv[1], {"h": 1})
    for i in range(int(sys.argv[2])):
        store.put("group", str(i), {"i": i, "x": i / 7})
    os.kill(os.getpid(), signal.SIGKILL)  # no close, no exit handlers
    """
)


def test_units_committed_before_sigkill_survive(tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, "-c", _WRITER, str(tmp_path), "25"], check=False)
    assert proc.returncode == -signal.SIGKILL
    with RunStore.open(tmp_path) as store:
        units = store.units("group")
    assert [u["i"] for u in units.values()] == list(range(25))
    assert [u["x"] for u in units.values()] == [i / 7 for i in range(25)]


_HOLDER = textwrap.dedent(
    """
    import sys, time
    from catsim.io.store import FolderLock
    lock = FolderLock(sys.argv[1]).acquire()
    print("locked", flush=True)
    time.sleep(60)
    """
)


def test_a_second_run_is_refused_with_the_holders_pid(tmp_path: Path) -> None:
    holder = subprocess.Popen(
        [sys.executable, "-c", _HOLDER, str(tmp_path)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "locked"
        with pytest.raises(FolderLockedError, match=f"pid {holder.pid}\\b") as info:
            FolderLock(tmp_path).acquire()
        assert info.value.file == tmp_path
        # The kernel releases the lock when the holder dies, even by SIGKILL.
        holder.kill()
        holder.wait(timeout=10)
        deadline = time.monotonic() + 5
        while True:
            try:
                lock = FolderLock(tmp_path).acquire()
                break
            except FolderLockedError:
                assert time.monotonic() < deadline, "lock not released after SIGKILL"
                time.sleep(0.05)
        assert (tmp_path / LOCK_FILE).read_text().strip() == str(os.getpid())
        lock.release()
        assert (tmp_path / LOCK_FILE).read_text() == ""
    finally:
        holder.kill()
        holder.wait(timeout=10)
        if holder.stdout is not None:
            holder.stdout.close()


def test_lock_is_a_context_manager_and_reentrant_after_release(tmp_path: Path) -> None:
    with FolderLock(tmp_path):
        with pytest.raises(FolderLockedError):
            FolderLock(tmp_path).acquire()  # flock: a second open file in one process too
    with FolderLock(tmp_path):
        pass
