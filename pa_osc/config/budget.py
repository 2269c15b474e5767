"""One resource estimate before any work: memory and time from the config, refused with
the estimate, the limit and the fix.

Every command that allocates in proportion to something a user typed (steps × state size,
rows × row cost, grid points, frames) computes the need first and calls
:func:`check_memory` (or :func:`check_time`), so a run that cannot fit is one line naming
both numbers instead of a process the kernel kills after minutes.
"""

from __future__ import annotations

import os

from pa_osc.errors import ConfigError, PaOscError

__all__ = [
    "MEMORY_LIMIT",
    "STEP_SECONDS",
    "TIME_LIMIT",
    "check_memory",
    "check_time",
    "duration_text",
    "memory_limit",
    "size_text",
]

MEMORY_LIMIT = 4 * 2**30
"""The most memory [bytes] a command allocates without asking (also capped by half the
free memory)."""
TIME_LIMIT = 30 * 86400.0
"""The longest estimated CPU time [s] a command starts (30 days): longer is a typo."""
STEP_SECONDS = 20e-6
"""A lower bound of one control step's cost [s] (the PA² step is ~40 µs on a 2-vCPU
machine): estimates made with it can only be too short, so they refuse no honest run."""


def memory_limit() -> int:
    """:data:`MEMORY_LIMIT`, or half the free memory if that is less [bytes]."""
    try:
        free = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, OSError, ValueError):
        return MEMORY_LIMIT
    return min(MEMORY_LIMIT, int(free) // 2) if free > 0 else MEMORY_LIMIT


def size_text(count: float) -> str:
    """``count`` bytes as ``"179 GiB"``."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if count < 1024 or unit == "PiB":
            return f"{count:.3g} {unit}"
        count /= 1024
    return f"{count:.3g} PiB"  # pragma: no cover


def duration_text(seconds: float) -> str:
    """``seconds`` as ``"3.2 h"`` or ``"41 days"``."""
    for unit, span in (("years", 365 * 86400.0), ("days", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if seconds >= span:
            return f"{seconds / span:.3g} {unit}"
    return f"{seconds:.3g} s"


def check_memory(
    need: float, *, what: str, fix: str, error: type[PaOscError] = ConfigError
) -> None:
    """Refuse ``what`` if it needs more than :func:`memory_limit` bytes.

    Args:
        need: the estimate [bytes].
        what: what needs it, e.g. ``"duration 1e+06 s at dt = 0.001 s is 1e+09 steps, a"``
            completed by the size ("… a 179 GiB rollout" reads from ``what`` + size).
        fix: what to give instead.
    """
    limit = memory_limit()
    if need > limit:
        raise error(
            f"{what} needs about {size_text(need)} of memory (over the {size_text(limit)} "
            f"this machine allows); {fix}"
        )


def check_time(
    seconds: float, *, what: str, fix: str, error: type[PaOscError] = ConfigError
) -> None:
    """Refuse ``what`` if its estimated CPU time passes :data:`TIME_LIMIT`."""
    if seconds > TIME_LIMIT:
        raise error(
            f"{what} would take at least {duration_text(seconds)} of computing (over the "
            f"{duration_text(TIME_LIMIT)} a command starts); {fix}"
        )
