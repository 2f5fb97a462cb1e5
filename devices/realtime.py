"""Real-time scheduling for the threads that keep time with a device.

A reader of the servos or of a board waits on its port, wakes when a reply is in, works for
a fraction of a millisecond and sends the next request. On a busy machine — the window's
drawing, its display server, a compiler beside the show — the scheduler can keep that
thread off the CPU for milliseconds after its reply arrived, and each one is a cycle the
armature does not get read. SCHED_FIFO, as audio servers use, runs it the moment it is
ready. Linux allows it to root or with an rtprio limit (/etc/security/limits.conf); where
it is not allowed (other users, macOS, Windows) nothing changes and the thread runs at
normal priority, as before."""
from __future__ import annotations

import contextlib
import os


def realtime_thread(priority: int = 10, *, threads_inherit: bool = False) -> tuple[int, int] | None:
    """Put the calling thread on SCHED_FIFO at `priority` where the system allows it (root,
    or an rtprio limit), as audio servers do, so a busy desktop does not keep a reader of
    the servos off the CPU between a reply and the next request. Threads and processes
    it starts do not inherit it, unless threads_inherit (then both do). Returns what to
    give restore_thread() to undo it; None (and nothing changes) where it is not allowed."""
    policy = os.SCHED_FIFO if threads_inherit else os.SCHED_FIFO | os.SCHED_RESET_ON_FORK
    try:
        old = (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority)
        os.sched_setscheduler(0, policy, os.sched_param(priority))
    except (AttributeError, OSError):
        return None
    return old


def restore_thread(old: tuple[int, int] | None) -> None:
    if old is not None:
        with contextlib.suppress(AttributeError, OSError):
            os.sched_setscheduler(0, old[0], os.sched_param(old[1]))
