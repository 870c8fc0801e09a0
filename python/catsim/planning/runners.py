"""Running the units of a selection: in this process, or on a pool of workers.

Workers die with their parent (:func:`~catsim.planning.process_guard.die_with_parent`).
A worker that dies while it runs a task (killed, out of memory) breaks the pool:
the finished tasks are kept, the lost ones are retried once in a new pool, and a
task lost twice ends the run with :class:`WorkerLostError`.
"""

from __future__ import annotations

import os
import signal
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import TYPE_CHECKING

from catsim.planning.process_guard import die_with_parent
from catsim.planning.records import TrackState
from catsim.planning.walk import GroupOutcome, Task, WalkContext, run_group, unit_key

if TYPE_CHECKING:
    from catsim.planning.selection import Assembler

__all__ = ["WorkerLostError", "run_pool", "run_serial"]


class WorkerLostError(RuntimeError):
    """A worker process died twice while its task was running (see the module docstring)."""


_WORKER_CONTEXT: WalkContext | None = None


def _init_worker(ctx: WalkContext, parent_pid: int) -> None:
    global _WORKER_CONTEXT
    die_with_parent(parent_pid)  # never outlive the run, even if it is SIGKILLed
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and stops us
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _WORKER_CONTEXT = ctx


def _worker_task(
    n: int, group: tuple[int, ...], state: TrackState | None, depth_first: bool
) -> GroupOutcome:
    assert _WORKER_CONTEXT is not None
    return run_group(_WORKER_CONTEXT, n, group, state, depth_first)


def run_serial(ctx: WalkContext, roots: list[Task], assembler: Assembler) -> None:
    """Depth-first in this process, one group at a time, so that an interrupt
    keeps every branch finished so far."""
    todo = list(reversed(roots))
    while todo:
        n, group, state = todo.pop()
        out = assembler.replay(n, group)
        computed = out is None
        if out is None:
            out = run_group(ctx, n, group, state, depth_first=False)
        todo.extend(reversed(assembler.accept(out, computed=computed)))


def _stop_workers(pool: ProcessPoolExecutor) -> None:
    """Stop a pool's workers now rather than after their queue."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        proc.kill()
    for proc in processes:
        proc.join(timeout=5)


def run_pool(
    ctx: WalkContext, roots: list[Task], small: int, n_workers: int, assembler: Assembler
) -> None:
    ready = list(roots)  # tasks whose parent is done, not yet submitted
    attempts: dict[str, int] = {}  # pool breaks seen by each task
    while ready:
        pool = ProcessPoolExecutor(
            max_workers=n_workers, initializer=_init_worker, initargs=(ctx, os.getpid())
        )
        pending: dict[Future[GroupOutcome], Task] = {}
        try:
            while ready or pending:
                while ready:
                    n, group, state = ready.pop(0)
                    out = assembler.replay(n, group)
                    if out is not None:
                        ready.extend(assembler.accept(out, computed=False))
                    else:
                        fut = pool.submit(_worker_task, n, group, state, len(group) <= small)
                        pending[fut] = (n, group, state)
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    task = pending.pop(fut)
                    try:
                        out = fut.result()
                    except BrokenProcessPool:
                        pending[fut] = task  # lost with its worker: retried below
                        raise
                    ready.extend(assembler.accept(out, computed=True))
        except BrokenProcessPool:
            # A worker died (killed, out of memory): keep what finished, retry the
            # rest once in a new pool; a task lost twice ends the run.
            _stop_workers(pool)
            lost: list[Task] = []
            for fut, task in pending.items():
                if fut.done() and not fut.cancelled() and fut.exception() is None:
                    ready.extend(assembler.accept(fut.result(), computed=True))
                    continue
                key = unit_key(task[0], task[1])
                attempts[key] = attempts.get(key, 0) + 1
                if attempts[key] >= 2:
                    ids = assembler.result.branch_ids
                    raise WorkerLostError(
                        f"a worker process died twice while tracking {len(task[1])} "
                        f"branch(es) ({', '.join(ids[b] for b in task[1][:4])}"
                        f"{', ...' if len(task[1]) > 4 else ''}) with {task[0]} actuator(s); "
                        "everything finished is kept"
                    ) from None
                lost.append(task)
            ready = lost + ready
            continue
        except BaseException:
            # Ctrl-C, SIGTERM or a failing task: stop the workers now.
            _stop_workers(pool)
            raise
        pool.shutdown(wait=True)
