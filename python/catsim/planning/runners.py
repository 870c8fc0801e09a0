"""Running the units of a selection: in this process, on a pool of workers, or on a
Dask cluster (:func:`run_dask`, :mod:`catsim.planning.dask_runner`). All three run the
same task, :func:`~catsim.planning.walk.run_group`.

Workers die with their parent (:func:`~catsim.planning.process_guard.die_with_parent`).
One pool serves a whole run: the assembler opens the tasks of a design as soon as
its source is final, and each task carries its branches' hints; while the workers
run, this process does the assembler's background work (the replay of a design's
mapped plans, :attr:`~catsim.planning.selection.Assembler.background`).
A worker that dies while it runs a task (killed, out of memory) breaks the pool:
the finished tasks are kept, the lost ones are retried once in a new pool, and a
task lost twice ends the run with :class:`WorkerLostError`.
"""

from __future__ import annotations

import os
import signal
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import TYPE_CHECKING, Any

from catsim.planning.designs import Design
from catsim.planning.process_guard import die_with_parent
from catsim.planning.records import TrackState
from catsim.planning.walk import GroupOutcome, Task, WalkContext, run_group

if TYPE_CHECKING:
    from catsim.planning.selection import Assembler

__all__ = ["WorkerLostError", "run_dask", "run_pool", "run_serial"]


class WorkerLostError(RuntimeError):
    """A worker process died twice while its task was running (see the module docstring)."""


_WORKER_CONTEXT: WalkContext | None = None


def _init_worker(ctx: WalkContext, parent_pid: int) -> None:
    global _WORKER_CONTEXT
    die_with_parent(parent_pid)  # never outlive the run, even if it is SIGKILLed
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and stops us
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _WORKER_CONTEXT = ctx


Hints = dict[int, Any]  # per branch index of a task's group: its hint actions


def _task_hints(ctx: WalkContext, n: int, group: tuple[int, ...]) -> Hints:
    """The hints of a task's branches (its subgroups are subsets of its group): sent
    with the task, since a design's hints exist only once its source is final,
    after the pool (and its copy of ``ctx``) started."""
    d = Design(n)
    return {b: ctx.hints[(d, b)] for b in group if (d, b) in ctx.hints}


def _worker_task(
    n: int, group: tuple[int, ...], state: TrackState | None, depth_first: bool, hints: Hints
) -> GroupOutcome:
    ctx = _WORKER_CONTEXT
    assert ctx is not None
    d = Design(n)
    for b, h in hints.items():
        ctx.hints[(d, b)] = h
        if (d, b) in ctx.trackers:
            ctx.trackers[(d, b)].hint_actions = h
    return run_group(ctx, n, group, state, depth_first)


def _submit(
    pool: ProcessPoolExecutor, ctx: WalkContext, task: Task, small: int
) -> Future[GroupOutcome]:
    n, group, state = task
    return pool.submit(
        _worker_task, n, group, state, len(group) <= small, _task_hints(ctx, n, group)
    )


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


def _new_pool(ctx: WalkContext, n_workers: int) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(
        max_workers=n_workers, initializer=_init_worker, initargs=(ctx, os.getpid())
    )


def _first(ready: list[Task], assembler: Assembler, small: int = 0) -> int:
    """Index of the task to start next: the highest :attr:`Assembler.priority` of its
    design; on a tie a task that splits (more than ``small`` branches: it runs their
    shared steps, then opens its subgroups) before one solved whole, and among
    those the largest, so that the last tasks are the short ones; the earliest on a
    full tie (order never changes a number, only the wall time)."""

    def rank(t: Task) -> tuple[int, bool, int]:
        size = len(t[1])
        return (assembler.priority.get(Design(t[0]), 0), size > small, size)

    ranks = [rank(t) for t in ready]
    return ranks.index(max(ranks))


def _run_batch(
    ctx: WalkContext, ready: list[Task], small: int, n_workers: int, assembler: Assembler
) -> list[Task]:
    """Run ``ready`` and every task it opens on one pool; return the tasks lost if a
    worker dies (the pool is then broken), else []. Tasks not yet submitted stay
    in ``ready``."""
    pool = _new_pool(ctx, n_workers)
    pending: dict[Future[GroupOutcome], Task] = {}
    try:
        while ready or pending:
            # At most two tasks per worker in flight (one running, one queued, so that
            # no worker waits while this process stores a result), the next one chosen
            # when a slot is free: the design with the longest chain waiting on it first.
            while ready and len(pending) < 2 * n_workers:
                task = ready.pop(_first(ready, assembler, small))
                out = assembler.replay(task[0], task[1])
                if out is not None:
                    ready.extend(assembler.accept(out, computed=False))
                else:
                    pending[_submit(pool, ctx, task, small)] = task
            if not pending:
                continue
            done, _ = wait(pending, timeout=0, return_when=FIRST_COMPLETED)
            if not done and assembler.background:
                # This process's own work, while the workers run theirs (never while
                # a finished task waits: the tasks it opens come first); then take
                # whatever finished meanwhile without waiting.
                assembler.background.pop(0)()
                done, _ = wait(pending, timeout=0, return_when=FIRST_COMPLETED)
            elif not done:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                if fut.exception() is not None and isinstance(fut.exception(), BrokenProcessPool):
                    raise BrokenProcessPool()
                task = pending.pop(fut)
                ready.extend(assembler.accept(fut.result(), computed=True))
    except BrokenProcessPool:
        _stop_workers(pool)
        lost = []
        for fut, task in pending.items():  # keep what finished before the break
            if fut.done() and not fut.cancelled() and fut.exception() is None:
                ready.extend(assembler.accept(fut.result(), computed=True))
            else:
                lost.append(task)
        return lost
    except BaseException:  # Ctrl-C, SIGTERM or a failing task: stop the workers now
        _stop_workers(pool)
        raise
    pool.shutdown(wait=True)
    return []


def _run_alone(ctx: WalkContext, task: Task, small: int) -> GroupOutcome | None:
    """Retry one lost task alone in a fresh one-worker pool: None if it kills its
    worker again (so it, not a task beside it, is what kills workers)."""
    pool = _new_pool(ctx, 1)
    try:
        return _submit(pool, ctx, task, small).result()
    except BrokenProcessPool:
        return None
    finally:
        _stop_workers(pool)


def run_pool(
    ctx: WalkContext, roots: list[Task], small: int, n_workers: int, assembler: Assembler
) -> None:
    """Run the walk on ``n_workers`` processes (see the module docstring)."""
    ready = list(roots)  # tasks whose parent is done, not yet submitted
    suspects: list[Task] = []  # tasks lost with a worker, to retry once, alone
    lost_twice: list[Task] = []
    while ready or suspects:
        if suspects:
            task = suspects.pop(0)
            out = _run_alone(ctx, task, small)
            if out is None:
                lost_twice.append(task)
            else:
                ready.extend(assembler.accept(out, computed=True))
            continue
        suspects.extend(_run_batch(ctx, ready, small, n_workers, assembler))
    if lost_twice:
        ids = assembler.result.branch_ids
        named = "; ".join(
            f"{n} actuator(s), branches {', '.join(ids[b] for b in group[:4])}"
            f"{', ...' if len(group) > 4 else ''}"
            for n, group, _ in lost_twice
        )
        raise WorkerLostError(
            f"a worker process died twice while tracking ({named}); "
            "everything else finished and is kept"
        )


def run_dask(
    ctx: WalkContext, roots: list[Task], small: int, scheduler: Any, assembler: Assembler
) -> None:
    """Run the walk on a Dask cluster: ``scheduler`` is a ``distributed.Client`` or the
    address of a running scheduler (see :mod:`catsim.planning.dask_runner`)."""
    from catsim.planning.dask_runner import Job, dask_client, run_jobs

    job = Job(ctx, roots, small, assembler)
    if isinstance(scheduler, str):
        with dask_client(scheduler, field="scheduler") as client:
            run_jobs(client, [job])
    else:
        run_jobs(scheduler, [job])
