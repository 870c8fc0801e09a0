"""Running the units of one or more walks on a Dask cluster (issue 13).

The task is the one every runner runs, :func:`catsim.planning.walk.run_group` ("track
this branch group"); only how it travels differs. Each walk is a :class:`Job`: its
:class:`~catsim.planning.walk.WalkContext`, its root tasks, the size below which a
group is solved depth-first in one task, and the assembler that takes its outcomes
(in this process, where the durable store is written). A ``select`` run is one job;
a sweep is one job per (design, vessel, seed).

The contexts reach each worker once, in a :class:`~distributed.WorkerPlugin`, which
the scheduler also gives to every worker that joins later (a replacement for a lost
one). Each worker thread builds its own trackers from them, so a worker started
with several threads is still correct. A worker lost mid-run loses nothing: the
scheduler runs its tasks again elsewhere; a task that was running on
``distributed.scheduler.allowed-failures`` + 1 workers that all died ends the run
with :class:`~catsim.planning.runners.WorkerLostError`, everything else kept.

Outcomes are accepted as they finish, in any order (results do not depend on it),
so they stream into the store while the cluster works on the rest.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import threading
import time
import uuid
from collections.abc import Iterator, Sequence
from concurrent.futures import CancelledError
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from distributed.diagnostics.plugin import WorkerPlugin

from catsim.errors import CatsimError
from catsim.planning.process_guard import die_with_parent
from catsim.planning.records import TrackState
from catsim.planning.walk import GroupOutcome, Task, WalkContext, run_group, unit_key

if TYPE_CHECKING:
    from distributed import Client

    from catsim.planning.selection import Assembler

__all__ = [
    "Contexts",
    "Job",
    "SchedulerError",
    "check_workers",
    "cluster_size",
    "dashboard",
    "dask_client",
    "run_jobs",
    "worker_versions",
]

#: Seconds to wait for a scheduler before saying it cannot be reached.
CONNECT_TIMEOUT_S = 15


class SchedulerError(CatsimError):
    """A Dask scheduler that cannot be used (bad address, not reachable, no workers)."""


@dataclass
class Job:
    """One walk to run: see the module docstring."""

    ctx: WalkContext
    roots: list[Task]
    small: int
    assembler: Assembler


# ----------------------------------------------------------------- worker side

#: run name -> job index -> the context sent with the plugin (worker processes).
_REGISTRY: dict[str, dict[int, WalkContext]] = {}
#: (run, job, thread id) -> the context a worker thread builds its trackers in.
_THREAD_CONTEXTS: dict[tuple[str, int, int], WalkContext] = {}
_LOCK = threading.Lock()


class Contexts(WorkerPlugin):  # type: ignore[misc]
    """Holds the contexts of one run on a worker (see the module docstring).

    ``die_with``: the pid of a LocalCluster's parent, which its workers must not
    outlive (a SIGKILLed sweep); None on a cluster of its own.
    """

    def __init__(self, run: str, contexts: dict[int, WalkContext], die_with: int | None):
        self.run = run
        self.contexts = contexts
        self.die_with = die_with

    def setup(self, worker: Any) -> None:
        if self.die_with is not None and os.getppid() == self.die_with:
            die_with_parent(self.die_with)
        with _LOCK:
            _REGISTRY[self.run] = self.contexts

    def teardown(self, worker: Any) -> None:
        with _LOCK:
            _REGISTRY.pop(self.run, None)
            for key in [k for k in _THREAD_CONTEXTS if k[0] == self.run]:
                del _THREAD_CONTEXTS[key]


def _context(run: str, job: int) -> WalkContext:
    key = (run, job, threading.get_ident())
    with _LOCK:
        ctx = _THREAD_CONTEXTS.get(key)
        if ctx is None:
            proto = _REGISTRY[run][job]
            # Every field (the hints of a staged selection included), but trackers of
            # this thread's own: a tracker is not shared between threads.
            ctx = dataclasses.replace(proto, centerlines=[], trackers={})
            _THREAD_CONTEXTS[key] = ctx
    return ctx


def dask_task(
    run: str, job: int, n: int, group: tuple[int, ...], state: TrackState | None, depth_first: bool
) -> GroupOutcome:
    """The task a Dask worker runs: :func:`~catsim.planning.walk.run_group`."""
    return run_group(_context(run, job), n, group, state, depth_first)


# ----------------------------------------------------------------- client side


@contextmanager
def dask_client(
    scheduler: str | None = None, n_workers: int | None = None, field: str = "--scheduler"
) -> Iterator[Client]:
    """A client of the scheduler at ``scheduler``, or of a new LocalCluster.

    Parameters
    ----------
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:8786``). None starts a
        LocalCluster of ``n_workers`` processes (default: one per core), one thread
        each, closed on exit.
    field : str
        The option named in errors.

    Raises
    ------
    SchedulerError
        The address is malformed or no scheduler answers there within
        :data:`CONNECT_TIMEOUT_S` seconds.
    """
    from distributed import Client, LocalCluster

    if scheduler is None:
        workers = int(n_workers) if n_workers is not None else (os.cpu_count() or 1)
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",
            silence_logs=logging.ERROR,
        )
        try:
            with Client(cluster) as client:
                client.catsim_local = True  # type: ignore[attr-defined]
                yield client
        finally:
            cluster.close()
        return
    if not isinstance(scheduler, str) or not scheduler.strip():
        raise SchedulerError("must be a scheduler address such as tcp://host:8786", field=field)
    try:
        client = Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
    except (OSError, ValueError, TypeError) as exc:
        raise SchedulerError(
            f"no Dask scheduler reachable there ({type(exc).__name__}: {exc})",
            field=field,
            value=scheduler,
        ) from None
    try:
        check_workers(client)  # before the caller touches any folder
        yield client
    finally:
        client.close()


def cluster_size(client: Client) -> int:
    """Workers connected to the client's scheduler now."""
    return len(client.scheduler_info(n_workers=-1).get("workers", {}))


def dashboard(client: Client) -> str | None:
    """The dashboard link, or None when it is not served (no ``bokeh`` installed)."""
    try:
        import bokeh  # noqa: F401
    except ImportError:
        return None
    return str(client.dashboard_link)


def worker_versions() -> dict[str, str]:
    """What decides a worker's numbers: the catsim and NumPy versions it imports."""
    import numpy

    import catsim

    return {"catsim": catsim.__version__, "numpy": numpy.__version__}


def check_workers(client: Client) -> None:
    """Every worker must import this catsim (same versions as here), or nothing runs.

    Raises
    ------
    SchedulerError
        A worker cannot import :mod:`catsim.planning.dask_runner`, or has other versions.
    """
    here = worker_versions()
    try:
        found = client.run(worker_versions)
    except Exception as exc:  # the worker's own error, e.g. ModuleNotFoundError
        raise SchedulerError(
            f"a Dask worker cannot run catsim tasks ({type(exc).__name__}: {exc}); "
            "install this catsim (with the dask extra) on every worker"
        ) from None
    for worker, versions in found.items():
        if versions != here:
            raise SchedulerError(
                f"Dask worker {worker} runs {versions}, this process {here}: "
                "install the same catsim and NumPy on every worker"
            )


def _next_done(finished: Any, client: Client, pending: dict[str, Any]) -> Any:
    """The next future that is done, from ``finished`` (an ``as_completed``) or, should
    it miss one, from ``pending`` itself (checked each second)."""
    checked = time.monotonic()
    while not finished.has_ready():
        if client.status in ("closing", "closed"):  # it gave up reconnecting
            raise CancelledError("the client lost its scheduler")
        if time.monotonic() - checked > 1.0:
            checked = time.monotonic()
            for fut, _, _ in pending.values():
                if fut.done():
                    return fut
        time.sleep(0.002)
    return next(finished)


def _outcome(fut: Any) -> Any:
    """A done future's outcome, its task's exception, or None when its result was
    lost with its worker (the scheduler computes it again: wait for it once more)."""
    if fut.status == "error":
        return fut.exception()
    if fut.cancelled():
        raise CancelledError(f"the scheduler dropped task {fut.key}")
    if fut.status != "finished":  # "lost": its worker died after it finished
        return None
    try:
        return fut.result()
    except (OSError, CancelledError):
        raise
    except Exception:
        if fut.status in ("error", "finished"):
            raise
        return None  # lost while it was being fetched


def run_jobs(client: Client, jobs: Sequence[Job], retries: int = 1) -> None:
    """Run every job's walk on the cluster of ``client`` (see the module docstring).

    Raises
    ------
    WorkerLostError
        A task's workers died too often (the scheduler gave up on it).
    KeyboardInterrupt
        Ctrl-C or SIGTERM: the tasks in flight are cancelled, the outcomes accepted
        so far are kept by the assemblers.
    """
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    from catsim.planning.runners import WorkerLostError

    check_workers(client)
    run = f"catsim-{uuid.uuid4().hex[:12]}"
    local = getattr(client, "catsim_local", False)
    plugin = Contexts(
        run, {i: job.ctx for i, job in enumerate(jobs)}, os.getpid() if local else None
    )
    client.register_plugin(plugin, name=run)
    ready: list[tuple[int, Task]] = [(i, task) for i, job in enumerate(jobs) for task in job.roots]
    pending: dict[str, tuple[Any, int, Task]] = {}
    # On this client's event loop: as_completed() alone takes the default client's,
    # another one when a process holds several clients.
    finished = as_completed(loop=client.loop)
    try:
        while ready or pending:
            while ready:
                i, task = ready.pop(0)
                n, group, state = task
                assembler = jobs[i].assembler
                out = assembler.replay(n, group)
                if out is not None:
                    ready.extend((i, t) for t in assembler.accept(out, computed=False))
                    continue
                fut = client.submit(
                    dask_task,
                    run,
                    i,
                    n,
                    group,
                    state,
                    len(group) <= jobs[i].small,
                    key=f"{run}-{i}-{unit_key(n, group)}",
                    pure=False,
                    retries=retries,
                )
                pending[fut.key] = (fut, i, task)
                finished.add(fut)
            if not pending:
                break
            try:
                fut = _next_done(finished, client, pending)
                if fut.key not in pending:  # already taken (from pending, see _next_done)
                    continue
                out = _outcome(fut)
            except (OSError, CancelledError) as exc:  # CommClosedError is an OSError
                raise WorkerLostError(
                    f"lost the Dask scheduler ({type(exc).__name__}: {exc}); "
                    "everything finished before is kept"
                ) from None
            if out is None:
                finished.add(fut)
                continue
            _, i, task = pending.pop(fut.key)
            if isinstance(out, BaseException):
                if isinstance(out, KilledWorker):
                    n, group, _ = task
                    raise WorkerLostError(
                        f"Dask workers died {out.allowed_failures + 1} times while tracking "
                        f"{n} actuator(s), {len(group)} branch(es); everything else "
                        "finished and is kept"
                    )
                raise out
            fut.release()
            ready.extend((i, t) for t in jobs[i].assembler.accept(out, computed=True))
    finally:
        with suppress(Exception):
            client.cancel([f for f, _, _ in pending.values()], force=True)
        with suppress(Exception):
            client.unregister_worker_plugin(run)
