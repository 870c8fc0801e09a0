"""Units of work on Dask (issue 13): ``select`` and ``sweep`` on a LocalCluster and on a
real ``dask scheduler`` + two ``dask worker`` processes on 127.0.0.1, a worker killed
mid-sweep, the sweep process SIGKILLed and resumed. The expectation of each is the
same work run serially in this process; every number but the times must agree.

The real cluster is started by these tests (the ``dask`` command of the
``catsim[dask]`` extra). Without it they skip, except under ``CI=true``, where a
missing cluster is a failure.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import psutil
import pytest

import catsim
from catsim.cli import main
from catsim.io.store import RunStore
from catsim.planning.dask_runner import SchedulerError, cluster_size, dask_client
from catsim.planning.selection import select
from catsim.scenario import load_scenario
from catsim.sweep import load_study
from catsim.sweep.folder import read_sweep
from catsim.sweep.run import run_sweep
from catsim.sweep.summary import without_times
from plan_numbers import plan

pytestmark = pytest.mark.slow

#: The package's folder on PYTHONPATH, so that workers import this catsim.
SOURCE = str(Path(catsim.__file__).resolve().parents[1])
ON_CI = os.environ.get("CI", "").lower() == "true"

STUDY = """\
name = "tiny"
seeds = [1]
[vessels]
scenarios = ["{tree}"]
[designs]
grid = {{radius_cm = [0.3, 0.4], actuator_counts = [[1, 2]]}}
"""


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([SOURCE, *filter(None, [env.get("PYTHONPATH")])])
    return env


@pytest.fixture(scope="module")
def study_file(small_tree_file, tmp_path_factory) -> Path:
    tree = small_tree_file("tree")
    path = tmp_path_factory.mktemp("study") / "study.toml"
    path.write_text(STUDY.format(tree=tree), encoding="utf-8")
    return path


def _sweep(study_file: Path, folder: Path, client=None, store_wrapper=None) -> dict:
    """Run the study into ``folder``; return its summaries without times."""
    study = load_study(study_file)
    folder.mkdir(parents=True, exist_ok=True)
    with RunStore.create(folder, study.header()) as store:
        used = store if store_wrapper is None else store_wrapper(store)
        outcome = run_sweep(study, used, client=client)
        assert outcome.complete and outcome.stopped_by is None
    return _summaries(folder)


def _summaries(folder: Path) -> dict:
    return {k: without_times(v) for k, v in read_sweep(folder).summaries.items()}


@pytest.fixture(scope="module")
def serial(study_file, tmp_path_factory) -> dict:
    summaries = _sweep(study_file, tmp_path_factory.mktemp("serial"))
    assert len(summaries) == 2
    # The tiny tree: one actuator tracks only some branches, two track all four.
    for s in summaries.values():
        assert s["by_count"]["2"]["passed"] == 4 and s["selected"] == 2
        assert s["by_count"]["1"]["passed"] < 4
    return summaries


@pytest.fixture(scope="module")
def local_client() -> Iterator:
    with dask_client(None, 2) as client:
        yield client


#: One thread each, no nanny: a killed worker stays dead (the kill test counts them).
WORKER_OPTIONS = ("--nthreads", "1", "--no-nanny", "--no-dashboard", "--host", "127.0.0.1")


class DaskCluster:
    """``dask scheduler`` and ``dask worker`` processes on 127.0.0.1, owned by a test."""

    def __init__(self, folder: Path, n_workers: int) -> None:
        exe = shutil.which("dask")
        if exe is None:
            message = "the 'dask' command (pip install catsim[dask]) is not installed"
            if ON_CI:
                pytest.fail(message)
            pytest.skip(message)
        self.file = folder / "scheduler.json"
        self.procs: list[subprocess.Popen] = []
        self.log = (folder / "cluster.log").open("w")
        common = {"env": _env(), "stdout": self.log, "stderr": subprocess.STDOUT}
        self.procs.append(
            subprocess.Popen(
                [
                    exe,
                    "scheduler",
                    "--host",
                    "127.0.0.1",
                    "--port",
                    "0",
                    "--no-dashboard",
                    "--scheduler-file",
                    str(self.file),
                ],
                **common,
            )
        )
        try:
            self.address = self._address(folder)
            # Workers get the address only once the scheduler listens (never a half file).
            self.workers = [
                subprocess.Popen(
                    [exe, "worker", self.address, *WORKER_OPTIONS],
                    **common,
                )
                for _ in range(n_workers)
            ]
            self.procs += self.workers
        except BaseException:
            self.close()
            raise

    def _address(self, folder: Path) -> str:
        # The scheduler writes its file once it listens; read it once it parses.
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                return str(json.loads(self.file.read_text())["address"])
            except (OSError, ValueError, KeyError):
                time.sleep(0.2)
        pytest.fail(f"the dask scheduler did not start: {(folder / 'cluster.log').read_text()}")

    def wait_for_workers(self, client, n: int) -> None:
        client.wait_for_workers(n, timeout=60)

    def close(self) -> None:
        for p in self.procs:
            if p.poll() is None:
                p.kill()
        for p in self.procs:
            p.wait(timeout=30)
        self.log.close()


@pytest.fixture
def real_cluster(tmp_path) -> Iterator[DaskCluster]:
    cluster = DaskCluster(tmp_path, 2)
    try:
        yield cluster
    finally:
        cluster.close()


# ------------------------------------------------------------------------- select


def test_select_on_a_local_cluster_equals_serial(local_client) -> None:
    scenario = load_scenario("tree_a")
    import dataclasses

    small = dataclasses.replace(
        scenario,
        vessel=dataclasses.replace(scenario.vessel, branches=scenario.vessel.branches[::8]),
    )
    serial = select(small, actuator_counts=(1, 2), workers=1)
    on_dask = select(small, actuator_counts=(1, 2), workers=2, scheduler=local_client)
    assert on_dask.complete and on_dask.stopped_by is None
    assert plan(on_dask) == plan(serial)
    assert on_dask.steps_solved == serial.steps_solved


def test_catsim_select_scheduler_runs_on_a_real_cluster(
    real_cluster, small_tree_file, tmp_path, capsys
) -> None:
    tree = str(small_tree_file("tree"))
    assert main(["select", "--tree", tree, "--workers", "1", "--out", str(tmp_path / "s")]) == 0
    serial = capsys.readouterr().out
    out = tmp_path / "d"
    assert (
        main(["select", "--tree", tree, "--scheduler", real_cluster.address, "--out", str(out)])
        == 0
    )
    captured = capsys.readouterr()
    assert f"Dask cluster {real_cluster.address}" in captured.err
    assert captured.out.splitlines()[-1] == serial.splitlines()[-1]  # the selected design
    a = json.loads((tmp_path / "s" / "results.json").read_text())
    b = json.loads((out / "results.json").read_text())
    assert _no_times(a["tracks"]) == _no_times(b["tracks"])


def _no_times(value):
    if isinstance(value, dict):
        return {k: _no_times(v) for k, v in value.items() if "time" not in k}
    if isinstance(value, list):
        return [_no_times(v) for v in value]
    return value


def test_an_unreachable_scheduler_is_a_usage_error_that_touches_no_folder(
    tmp_path, capsys, monkeypatch
) -> None:
    import catsim.planning.dask_runner as dask_runner

    monkeypatch.setattr(dask_runner, "CONNECT_TIMEOUT_S", 1)
    out = tmp_path / "never"
    status = main(
        ["select", "--tree", "tree_a", "--scheduler", "tcp://127.0.0.1:9", "--out", str(out)]
    )
    assert status == 2
    err = capsys.readouterr().err
    assert err.startswith(
        'catsim select: error: --scheduler = "tcp://127.0.0.1:9": no Dask scheduler reachable '
        "there (OSError: Timed out trying to connect to tcp://127.0.0.1:9 after 1 s)"
    )
    assert not out.exists()


def test_a_blank_scheduler_address_is_refused() -> None:
    with pytest.raises(SchedulerError, match="must be a scheduler address"):
        with dask_client("  "):
            pass


def test_workers_with_another_catsim_are_refused_before_any_work(local_client, monkeypatch):
    from catsim.planning import dask_runner

    real = dask_runner.worker_versions()
    # This process pretends to be another version; the workers keep the real one.
    monkeypatch.setattr(catsim, "__version__", "0.0.0-other")
    with pytest.raises(SchedulerError) as info:
        dask_runner.check_workers(local_client)
    assert "install the same catsim and NumPy on every worker" in str(info.value)
    assert f"runs {real}, this process {{'catsim': '0.0.0-other'" in str(info.value)


# -------------------------------------------------------------------------- sweep


def test_a_sweep_on_a_local_cluster_of_two_equals_serial(
    study_file, serial, local_client, tmp_path
) -> None:
    assert cluster_size(local_client) == 2
    assert _sweep(study_file, tmp_path / "local", client=local_client) == serial


def test_catsim_sweep_on_a_real_cluster_equals_serial(
    study_file, serial, real_cluster, tmp_path, capsys
) -> None:
    with dask_client(real_cluster.address) as client:
        real_cluster.wait_for_workers(client, 2)
    out = tmp_path / "real"
    assert (
        main(["sweep", str(study_file), "--scheduler", real_cluster.address, "--out", str(out)])
        == 0
    )
    err = capsys.readouterr().err
    assert f"Dask cluster {real_cluster.address}: 2 worker(s), dashboard " in err
    assert _summaries(out) == serial


class _KillAfter:
    """A store that SIGKILLs a busy worker once ``after`` units were stored."""

    def __init__(self, store, client, after: int) -> None:
        self.store, self.client, self.after = store, client, after
        self.killed: int | None = None
        self.puts = 0

    def units(self, kind):
        return self.store.units(kind)

    def put(self, kind, key, value):
        self.store.put(kind, key, value)
        self.puts += kind == "unit"
        if self.killed is None and self.puts >= self.after:
            busy = [w for w, keys in self.client.processing().items() if keys]
            if not busy:  # between tasks: wait for the next unit
                return
            pids = self.client.run(os.getpid, workers=busy[:1])
            self.killed = next(iter(pids.values()))
            os.kill(self.killed, signal.SIGKILL)


def test_a_worker_killed_mid_sweep_loses_nothing(study_file, serial, real_cluster, tmp_path):
    with dask_client(real_cluster.address) as client:
        real_cluster.wait_for_workers(client, 2)
        wrappers: list[_KillAfter] = []

        def wrap(store):
            wrappers.append(_KillAfter(store, client, after=3))
            return wrappers[0]

        assert _sweep(study_file, tmp_path / "killed", client=client, store_wrapper=wrap) == serial
        killed = wrappers[0].killed
        assert killed in [w.pid for w in real_cluster.workers]
        assert not psutil.pid_exists(killed) or psutil.Process(killed).status() == "zombie"
        assert cluster_size(client) == 1  # the sweep finished on the worker left


def _stored_units(folder: Path) -> int:
    import sqlite3

    try:
        # Read-only: a plain connect would create an empty results.sqlite before the
        # sweep makes its store, which would then refuse the folder (exit 2).
        uri = f"file:{folder / 'results.sqlite'}?mode=ro"
        with sqlite3.connect(uri, uri=True, timeout=5) as db:
            return int(db.execute("SELECT count(*) FROM units WHERE kind = 'unit'").fetchone()[0])
    except sqlite3.Error:
        return 0


def test_a_sweep_sigkilled_and_resumed_equals_an_uninterrupted_one(
    study_file, serial, tmp_path, capsys
) -> None:
    out = tmp_path / "sweep"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "catsim",
            "sweep",
            str(study_file),
            "--workers",
            "2",
            "--out",
            str(out),
            "--quiet",
        ],
        env=_env(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 120
        while _stored_units(out) < 3 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert proc.poll() is None, "the sweep ended before it could be killed"
        workers = psutil.Process(proc.pid).children(recursive=True)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    # Its LocalCluster's workers die with it (PR_SET_PDEATHSIG), none is left running.
    _, alive = psutil.wait_procs(workers, timeout=30)
    assert alive == []
    with RunStore.open(out) as store:
        assert not store.complete
        assert len(store.units("case")) < 2  # killed mid-sweep
    assert main(["sweep", str(study_file), "--resume", str(out), "--workers", "1"]) == 0
    assert "resuming" in capsys.readouterr().err
    assert _summaries(out) == serial
