"""Real-time scheduling for the loop, where the system permits it, and what was obtained.

:func:`realtime` puts the loop's thread (and helper threads such as the emulated rig's
sampling thread, one priority above, so the sensor is never starved by the loop) under
``SCHED_FIFO``, locks the process's memory (``mlockall``) so a page fault cannot stall a
period, shortens the interpreter's thread switch interval so a thread waiting for the
GIL gets it within a fraction of a period, and pauses the cyclic garbage collector (a
full collection of this process takes over 10 ms; the loop allocates no cycles).
Background threads (the log's journal writer) get SCHED_FIFO one priority below the loop:
a thread of normal priority that holds the GIL when the machine is loaded could be
descheduled while the loop waits for it (priority inversion). Each step falls back
silently when not permitted (no ``CAP_SYS_NICE``, ``RLIMIT_RTPRIO`` 0, ``RLIMIT_MEMLOCK``
too small, not Linux); the :class:`RealtimeStatus` says what was obtained, and the run
reports it. All of it is undone at the end of the block.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import gc
import os
import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

__all__ = ["DEFAULT_PRIORITY", "SWITCH_INTERVAL", "RealtimeStatus", "realtime"]

DEFAULT_PRIORITY = 50
"""SCHED_FIFO priority of the loop (1..99; the kernel's IRQ threads run at 50)."""

SWITCH_INTERVAL = 0.0002
"""Interpreter thread switch interval during a real-time run in [s] (default 0.005)."""

_MCL_CURRENT, _MCL_FUTURE, _MCL_ONFAULT = 1, 2, 4


@dataclass(frozen=True)
class RealtimeStatus:
    """What :func:`realtime` obtained.

    Attributes:
        policy: ``"SCHED_FIFO"`` when the loop thread got it, else ``"normal"``.
        priority: the loop's SCHED_FIFO priority, or None.
        threads: helper threads that got SCHED_FIFO too.
        memory_locked: ``mlockall`` succeeded.
        notes: why something was not obtained (one note each).
    """

    policy: str
    priority: int | None
    threads: int
    memory_locked: bool
    notes: tuple[str, ...] = ()

    def describe(self) -> str:
        """E.g. ``"SCHED_FIFO 50 (+1 helper thread), memory locked"``."""
        if self.policy == "SCHED_FIFO":
            text = f"SCHED_FIFO {self.priority}"
            if self.threads:
                text += f" (+{self.threads} helper thread{'s' if self.threads > 1 else ''})"
        else:
            text = "normal scheduling"
        text += ", memory locked" if self.memory_locked else ", memory not locked"
        if self.notes:
            text += f" ({'; '.join(self.notes)})"
        return text


def _libc() -> ctypes.CDLL | None:
    name = ctypes.util.find_library("c")
    try:
        return ctypes.CDLL(name, use_errno=True) if name else None
    except OSError:
        return None


def _lock_memory() -> str | None:
    """mlockall; return None on success, else why not."""
    libc = _libc() if sys.platform.startswith("linux") else None
    if libc is None:
        return "mlockall: not available here"
    errno = 0
    for flags in (_MCL_CURRENT | _MCL_FUTURE | _MCL_ONFAULT, _MCL_CURRENT | _MCL_FUTURE):
        if libc.mlockall(flags) == 0:
            return None
        errno = ctypes.get_errno()
    return f"mlockall: {os.strerror(errno)}; raise RLIMIT_MEMLOCK (ulimit -l) or grant CAP_IPC_LOCK"


def _unlock_memory() -> None:
    libc = _libc()
    if libc is not None:
        libc.munlockall()


def _set_fifo(tid: int, priority: int) -> tuple[int, int] | str:
    """Give thread ``tid`` SCHED_FIFO; return its previous (policy, priority), or why not."""
    try:
        previous = (os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority)
        os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, AttributeError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
        return f"SCHED_FIFO: {reason}; run as root or grant CAP_SYS_NICE / RLIMIT_RTPRIO"
    return previous


@contextlib.contextmanager
def realtime(
    helpers: Sequence[int] = (),
    background: Sequence[int] = (),
    *,
    priority: int = DEFAULT_PRIORITY,
    enabled: bool = True,
) -> Iterator[RealtimeStatus]:
    """Real-time scheduling for the calling thread (and ``helpers``) during the block.

    Args:
        helpers: native thread ids (``threading.Thread.native_id``) to raise one priority
            above the loop, e.g. the emulated rig's sampling thread.
        background: native thread ids to raise one priority below the loop, e.g. the
            journal writer.
        priority: the loop thread's SCHED_FIFO priority (2..98).
        enabled: False yields a "normal scheduling" status and changes nothing.
    """
    if not enabled:
        yield RealtimeStatus("normal", None, 0, False, ("real-time scheduling not asked",))
        return
    notes: list[str] = []
    restore: list[tuple[int, tuple[int, int]]] = []
    me = 0 if not hasattr(os, "sched_setscheduler") else _native_id()
    got = _set_fifo(me, priority) if me else "SCHED_FIFO: not available here"
    if isinstance(got, str):
        notes.append(got)
    else:
        restore.append((me, got))
        others = [(tid, min(99, priority + 1)) for tid in helpers]
        others += [(tid, max(1, priority - 1)) for tid in background]
        for tid, level in others:
            helper = _set_fifo(tid, level)
            if isinstance(helper, str):
                notes.append(f"helper thread {tid}: {helper}")
            else:
                restore.append((tid, helper))
    why = _lock_memory()
    if why is not None:
        notes.append(why)
    interval = sys.getswitchinterval()
    sys.setswitchinterval(SWITCH_INTERVAL)
    collecting = gc.isenabled()
    gc.collect()
    gc.freeze()  # what exists now is never scanned again during the run
    gc.disable()
    status = RealtimeStatus(
        policy="SCHED_FIFO" if restore else "normal",
        priority=priority if restore else None,
        threads=max(0, len(restore) - 1),
        memory_locked=why is None,
        notes=tuple(notes),
    )
    try:
        yield status
    finally:
        gc.unfreeze()
        if collecting:
            gc.enable()
        sys.setswitchinterval(interval)
        if why is None:
            _unlock_memory()
        for tid, (policy, prio) in reversed(restore):
            with contextlib.suppress(OSError):  # the helper thread may have ended
                os.sched_setscheduler(tid, policy, os.sched_param(prio))


def _native_id() -> int:
    import threading

    return threading.get_native_id()
