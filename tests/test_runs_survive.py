"""Runs that survive (issue 12): the results folder checked before any work, one
run per folder, kill -9 at any moment followed by --resume, SIGTERM, a killed
worker, and no process left behind. Every expectation is an uninterrupted run of
the same command (compared field by field except times)."""

from __future__ import annotations

import json
import math
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from catsim.cli import main
from catsim.io.store import STORE_FILE, FolderLock

CATSIM = [sys.executable, "-m", "catsim"]
TIME_KEYS = {"created", "command", "workers", "versions"}


def same_but_times(a: Any, b: Any, where: str = "") -> list[str]:
    """Every difference between two results.json values, times and run facts ignored."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for key in sorted(set(a) | set(b)):
            if key in TIME_KEYS or "time" in key:
                continue
            if key not in a or key not in b:
                out.append(f"{where}.{key}: only in one")
            else:
                out += same_but_times(a[key], b[key], f"{where}.{key}")
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{where}: {len(a)} vs {len(b)} items"]
        return [
            d
            for i, (x, y) in enumerate(zip(a, b, strict=True))
            for d in same_but_times(x, y, f"{where}[{i}]")
        ]
    equal = a == b or (
        isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b)
    )
    return [] if equal else [f"{where}: {a!r} vs {b!r}"]


def results(folder: Path) -> dict[str, Any]:
    return json.loads((folder / "results.json").read_text())


def children(pid: int) -> list[int]:
    """Direct children of ``pid`` (Linux /proc)."""
    out: list[int] = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            pass
    return out


def alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"  # a zombie is dead


def run_cli(*args: str) -> tuple[int, str]:
    proc = subprocess.run([*CATSIM, *args], capture_output=True, text=True, timeout=600)
    return proc.returncode, proc.stderr


# ga, not the default slsqp: the kill, SIGTERM and worker-loss tests need a run of
# several seconds to interrupt (slsqp selects these two counts in about one).
SELECT_A = ["select", "--tree", "tree_a", "--actuators", "1-2", "--quiet", "--optimizer", "ga"]


@pytest.fixture(scope="module")
def uninterrupted_a(tmp_path_factory) -> dict[str, Any]:
    out = tmp_path_factory.mktemp("whole") / "a"
    code, err = run_cli(*SELECT_A, "--workers", "2", "--out", str(out))
    assert code == 3, err  # 2 actuators do not track every branch of tree_a
    return results(out)


# ------------------------------------------------------------------ the folder first


def test_an_out_under_a_file_is_refused_before_any_work(tmp_path, capsys) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    started = time.perf_counter()
    code = main([*SELECT_A, "--out", str(blocker / "sub")])
    assert code == 2
    err = capsys.readouterr().err
    assert f"{blocker / 'sub'}: --out: cannot be used as a results folder: Not a directory" in err
    assert time.perf_counter() - started < 20  # refused at once, not after the run


@pytest.mark.parametrize("where", ["/proc/catsim-no", "/proc/self/status/x"])
def test_an_unwritable_out_is_refused(where, capsys) -> None:
    assert main([*SELECT_A, "--out", where]) == 2
    assert "cannot be used as a results folder" in capsys.readouterr().err


def test_an_out_that_is_a_file_is_refused(tmp_path, capsys) -> None:
    path = tmp_path / "results.txt"
    path.write_text("keep me")
    assert main([*SELECT_A, "--out", str(path)]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err
    assert path.read_text() == "keep me"


def test_a_folder_holding_a_run_is_refused_then_overwritten_on_request(
    small_tree_file, tmp_path, capsys
) -> None:
    tree = str(small_tree_file())
    out = tmp_path / "run"
    assert main(["select", "--tree", tree, "--workers", "1", "--out", str(out), "--quiet"]) == 0
    first = results(out)
    assert first["complete"] is True
    # Again into the same folder: refused, nothing touched.
    assert main(["select", "--tree", tree, "--seed", "5", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "holds the results of an earlier run" in err and "--resume" in err
    assert results(out) == first
    # --overwrite replaces it.
    assert (
        main(["select", "--tree", tree, "--seed", "5", "--out", str(out), "--overwrite", "--quiet"])
        == 0
    )
    assert results(out)["seed"] == 5


def test_a_second_run_on_a_locked_folder_exits_2_naming_the_holder(
    small_tree_file, tmp_path, capsys
) -> None:
    out = tmp_path / "run"
    out.mkdir()
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys,time\nfrom catsim.io.store import FolderLock\n"
            "FolderLock(sys.argv[1]).acquire(); print('ok', flush=True); time.sleep(60)",
            str(out),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "ok"
        code = main(["select", "--tree", str(small_tree_file()), "--out", str(out), "--quiet"])
        assert code == 2
        assert f"pid {holder.pid}" in capsys.readouterr().err
        assert not (out / STORE_FILE).exists()
    finally:
        holder.kill()
        holder.wait()
        holder.stdout.close()


def test_resume_with_other_settings_is_refused_naming_the_difference(
    small_tree_file, tmp_path, capsys
) -> None:
    tree = str(small_tree_file())
    out = tmp_path / "run"
    assert main(["select", "--tree", tree, "--workers", "1", "--out", str(out), "--quiet"]) == 0
    capsys.readouterr()
    assert main(["select", "--tree", tree, "--seed", "9", "--resume", str(out), "--quiet"]) == 2
    assert "seed: 1 before, 9 now" in capsys.readouterr().err
    assert main(["select", "--resume", str(tmp_path / "nothing"), "--quiet"]) == 2
    assert "no run to resume here" in capsys.readouterr().err


def test_resuming_a_complete_run_recomputes_nothing_and_rewrites_the_same(
    small_tree_file, tmp_path
) -> None:
    tree = str(small_tree_file())
    out = tmp_path / "run"
    assert main(["select", "--tree", tree, "--workers", "1", "--out", str(out), "--quiet"]) == 0
    before = results(out)
    assert main(["select", "--resume", str(out), "--workers", "1", "--quiet"]) == 0
    after = results(out)
    assert same_but_times(before, after) == []
    assert after["steps_solved"] == before["steps_solved"]


# ------------------------------------------------------------------ kill and resume


def kill_at(
    args: list[str], seconds: float, sig: int = signal.SIGKILL, folder: Path | None = None
) -> tuple[int, list[int]]:
    """Start ``catsim args``, send ``sig`` ``seconds`` after its run started (its
    store exists in ``folder``; from the start when ``folder`` is None); return its
    exit status and the worker pids it had."""
    proc = subprocess.Popen([*CATSIM, *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers: set[int] = set()
    if folder is not None:  # wait for the run itself (start-up costs a second or two)
        while not (folder / STORE_FILE).exists() and proc.poll() is None:
            time.sleep(0.02)
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and proc.poll() is None:
        workers.update(children(proc.pid))
        time.sleep(0.05)
    if proc.poll() is None:
        workers.update(children(proc.pid))
        proc.send_signal(sig)
    return proc.wait(timeout=120), sorted(workers)


@pytest.mark.slow
def test_kill_9_at_random_moments_then_resume_gives_the_uninterrupted_results(
    tmp_path, uninterrupted_a
) -> None:
    rng = random.Random(12)
    out = tmp_path / "a"
    kills = 0
    for attempt in range(4):
        args = [*SELECT_A, "--workers", "2"]
        args += ["--resume", str(out)] if (out / STORE_FILE).exists() else ["--out", str(out)]
        code, workers = kill_at(args, rng.uniform(0.2, 2.5), folder=out)
        if code == 3:  # finished before the kill
            break
        assert code == -signal.SIGKILL, attempt
        kills += 1
        # The workers die with their parent (no orphans left computing).
        deadline = time.monotonic() + 5
        while any(alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not any(alive(w) for w in workers), "workers outlived their parent"
    assert kills >= 1
    code, err = run_cli("select", "--resume", str(out), "--workers", "2", "--quiet")
    assert code == 3, err
    assert same_but_times(uninterrupted_a, results(out)) == []


@pytest.mark.slow
def test_sigterm_saves_partial_results_exit_143_and_resume_finishes(
    tmp_path, uninterrupted_a
) -> None:
    out = tmp_path / "a"
    code, _ = kill_at(
        [*SELECT_A, "--workers", "2", "--out", str(out)], 1.0, signal.SIGTERM, folder=out
    )
    assert code == 143
    partial = results(out)
    assert partial["complete"] is False
    code, err = run_cli("select", "--resume", str(out), "--quiet")
    assert code == 3, err
    assert same_but_times(uninterrupted_a, results(out)) == []


@pytest.mark.slow
def test_a_worker_killed_mid_run_is_retried_and_nothing_is_lost(tmp_path, uninterrupted_a) -> None:
    out = tmp_path / "a"
    proc = subprocess.Popen(
        [*CATSIM, *SELECT_A, "--workers", "2", "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    victim = None
    err = ""
    try:
        deadline = time.monotonic() + 30
        while victim is None and time.monotonic() < deadline and proc.poll() is None:
            kids = children(proc.pid)
            if not kids:
                time.sleep(0.2)
                continue
            time.sleep(0.5)  # let it start a task
            try:
                os.kill(kids[0], signal.SIGKILL)  # as the out-of-memory killer does
                victim = kids[0]
            except ProcessLookupError:
                continue  # that worker has just ended: take another
        assert victim is not None, "no worker seen alive"
    finally:  # a failed check above must not leave the run going (nor its pipe open)
        if victim is None and proc.poll() is None:
            proc.kill()
        _, err = proc.communicate(timeout=300)
    assert proc.returncode == 3, err
    assert same_but_times(uninterrupted_a, results(out)) == []


def test_track_killed_then_resumed_gives_the_uninterrupted_plan(tmp_path) -> None:
    # ga, not the default slsqp: its ~0.3 s plan outlasts the 0.1 s before the kill
    # (slsqp tracks these 18 steps in a few hundredths of a second).
    args = ["track", "--scenario", "scenario_1", "--actuators", "2", "--quiet"]
    args += ["--optimizer", "ga"]
    whole = tmp_path / "whole"
    code, err = run_cli(*args, "--out", str(whole))
    assert code == 0, err
    out = tmp_path / "killed"
    code, _ = kill_at([*args, "--out", str(out)], 0.1, folder=out)
    assert code == -signal.SIGKILL  # 0.1 s into an 18-step plan of ~0.3 s or more
    assert not (out / "results.json").exists()
    # report on the killed run: exit 2, and it says how to continue.
    code, err = run_cli("report", str(out))
    assert code == 2
    assert f"continue it with 'catsim select --resume {out}'" in err
    code, err = run_cli("track", "--resume", str(out), "--quiet")
    assert code == 0, err
    assert same_but_times(results(whole), results(out)) == []


def test_lock_is_released_after_a_run(small_tree_file, tmp_path) -> None:
    out = tmp_path / "run"
    assert main(["select", "--tree", str(small_tree_file()), "--out", str(out), "--quiet"]) == 0
    with FolderLock(out):
        pass


@pytest.mark.slow
def test_ten_kill_9_moments_on_tree_b_each_resumed_equal_one_uninterrupted_run(tmp_path) -> None:
    # The acceptance test: ten independent runs of `select --tree tree_b`, each
    # SIGKILLed at a random moment of its run and resumed; all ten end identical to one
    # uninterrupted run (times aside).
    args = ["select", "--tree", "tree_b", "--workers", "2", "--quiet"]
    started = time.monotonic()
    code, err = run_cli(*args, "--out", str(tmp_path / "whole"))
    whole_s = time.monotonic() - started
    assert code == 0, err
    whole = results(tmp_path / "whole")
    rng = random.Random(2026)
    killed = 0
    for i in range(10):
        out = tmp_path / f"run{i}"
        # Within the first half: whole_s counts the start-up too, and a loaded machine
        # makes one run slower than the next.
        moment = rng.uniform(0.05, 0.5) * whole_s
        code, workers = kill_at([*args, "--out", str(out)], moment, folder=out)
        killed += code == -signal.SIGKILL
        deadline = time.monotonic() + 5
        while any(alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not any(alive(w) for w in workers), f"run {i}: workers outlived their parent"
        code, err = run_cli("select", "--resume", str(out), "--workers", "2", "--quiet")
        assert code == 0, err
        assert same_but_times(whole, results(out)) == [], f"run {i}"
    assert killed >= 8  # the moments fall inside the runs (a run can be quicker than the first)


_SAVER = """
import sys
from catsim.io import load_results, save_results
results = load_results(sys.argv[1])
for _ in range(15):
    save_results(results, sys.argv[2])
"""


def test_concurrent_save_results_never_fail_and_leave_whole_files(small_tree_file, tmp_path):
    source = tmp_path / "source"
    assert main(["select", "--tree", str(small_tree_file()), "--out", str(source), "--quiet"]) == 0
    shared = tmp_path / "shared"
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _SAVER, str(source), str(shared)],
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(6)
    ]
    for proc in procs:
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err
    assert same_but_times(results(source), results(shared)) == []
    assert not list(shared.glob("results.json.*.tmp"))


def test_a_corrupt_store_is_refused_on_resume(small_tree_file, tmp_path, capsys) -> None:
    out = tmp_path / "run"
    assert main(["select", "--tree", str(small_tree_file()), "--out", str(out), "--quiet"]) == 0
    (out / STORE_FILE).write_bytes(b"garbage" * 1000)
    for suffix in ("-wal", "-shm"):
        (out / (STORE_FILE + suffix)).unlink(missing_ok=True)
    capsys.readouterr()
    assert main(["select", "--resume", str(out), "--quiet"]) == 2
    assert "not a readable catsim results store" in capsys.readouterr().err
