"""Pool workers that never outlive the driver process.

A worker of the local pool blocks on its task queue or runs a rollout; if the
driver dies without a shutdown (``kill -9``, out of memory), nothing would tell it
to stop: it holds both ends of its queue's pipe, so it never sees end-of-file.
:func:`die_with_parent` gives each worker two lifelines:

* on Linux, the kernel's parent-death signal (``prctl(PR_SET_PDEATHSIG, SIGKILL)``):
  the kernel kills the worker the moment its parent exits;
* everywhere, a daemon thread that polls ``os.getppid()`` and exits the process
  once the parent is gone (the worker was re-parented).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys
import threading

__all__ = ["WATCH_INTERVAL", "die_with_parent", "set_parent_death_signal"]

WATCH_INTERVAL = 0.5
"""Seconds between two checks of the parent by the watchdog thread [s]."""

_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def set_parent_death_signal(signum: int = signal.SIGKILL) -> bool:
    """Ask the Linux kernel to send ``signum`` to this process when its parent exits.

    Returns:
        True if the kernel accepted it; False on other systems or without libc.
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        return int(libc.prctl(_PR_SET_PDEATHSIG, int(signum), 0, 0, 0)) == 0
    except (OSError, AttributeError):  # no libc or no prctl: the watchdog remains
        return False


def _watch(parent_pid: int, interval: float) -> None:
    event = threading.Event()
    while os.getppid() == parent_pid:
        event.wait(interval)
    os._exit(1)  # the driver is gone: nobody will read this worker's results


def die_with_parent(parent_pid: int, *, interval: float = WATCH_INTERVAL) -> None:
    """Make this process exit as soon as ``parent_pid`` (its parent) is gone.

    Call it first thing in a pool worker's initializer. If the parent already died
    before this call, the process exits at once.

    Args:
        parent_pid: the pid of the driver that started this worker.
        interval: watchdog polling interval in [s].
    """
    set_parent_death_signal(signal.SIGKILL)
    if os.getppid() != parent_pid:  # died between our start and the prctl call
        os._exit(1)
    threading.Thread(
        target=_watch, args=(parent_pid, interval), name="pa-osc-parent-watch", daemon=True
    ).start()
