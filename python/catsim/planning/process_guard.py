"""Worker processes that die with their parent, and SIGTERM read as an interrupt.

A worker pool must not outlive the run that started it: when the parent is killed
(SIGKILL gives it no chance to clean up), Linux's ``PR_SET_PDEATHSIG`` makes the
kernel send each worker SIGKILL. SIGTERM (what ``kill``, systemd and batch schedulers
send) is handled like Ctrl-C: the run stops, keeps what is finished and says so.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

__all__ = ["Terminated", "die_with_parent", "sigterm_as_interrupt"]

_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


class Terminated(KeyboardInterrupt):
    """The run received SIGTERM; handled like Ctrl-C (exit status 143, not 130)."""


def die_with_parent(parent_pid: int) -> None:
    """In a worker: ask the kernel to SIGKILL this process when its parent dies.

    Checks the parent afterwards: if it died before the request took effect, the
    worker has been re-parented already and exits at once.
    """
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl(PR_SET_PDEATHSIG) failed")
    if os.getppid() != parent_pid:
        os._exit(1)


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Within the block, SIGTERM raises :class:`Terminated` in the main thread."""

    def handler(signum: int, frame: FrameType | None) -> None:
        raise Terminated()

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
