"""Clocks for the rig loop: wall time for the real rig, stepped time for lock-step emulation.

A clock has ``now()`` in [s] and ``wait_until(t)``. The runner's loop is the same code in
both modes; only the clock differs:

* :class:`WallClock` sleeps (coarse ``time.sleep`` then a short spin) to hit deadlines.
* :class:`SteppedClock` owns simulated time: ``wait_until(t)`` first lets ``advance(t)``
  run (the emulated rig integrates its plant and answers on the bus up to ``t``), then
  sets the time to ``t``. Nothing depends on the wall clock, so runs are deterministic.
"""

from __future__ import annotations

import time
from collections.abc import Callable

__all__ = ["Clock", "SteppedClock", "WallClock"]


class Clock:
    """Interface: ``now()`` and ``wait_until(t)``, times in [s]."""

    stepped: bool = False

    def now(self) -> float:
        """Current time in [s]."""
        raise NotImplementedError

    def wait_until(self, t: float) -> None:
        """Return at time ``t`` [s] (at once if it has passed)."""
        raise NotImplementedError


class WallClock(Clock):
    """Monotonic wall time since construction, in [s].

    Args:
        spin: the last part of a wait, in [s], is spent polling rather than sleeping.
    """

    def __init__(self, spin: float = 0.0005) -> None:
        self._t0 = time.perf_counter()
        self.spin = spin

    def now(self) -> float:
        """Seconds since the clock was made."""
        return time.perf_counter() - self._t0

    def wait_until(self, t: float) -> None:
        """Sleep until ``t``, spinning for the last :attr:`spin` seconds."""
        remaining = t - self.now()
        if remaining > self.spin:
            time.sleep(remaining - self.spin)
        while self.now() < t:
            pass


class SteppedClock(Clock):
    """Simulated time advanced only by :meth:`wait_until`.

    Args:
        advance: called as ``advance(t)`` before the time becomes ``t`` (e.g.
            :meth:`pa_osc.hardware.emulator.RigTwin.advance_to`).
        t0: start time in [s].
    """

    stepped = True

    def __init__(self, advance: Callable[[float], None] | None = None, t0: float = 0.0) -> None:
        self._t = float(t0)
        self._advance = advance

    def now(self) -> float:
        """The simulated time in [s]."""
        return self._t

    def wait_until(self, t: float) -> None:
        """Advance the simulation to ``t`` and set the time."""
        if t <= self._t:
            return
        if self._advance is not None:
            self._advance(t)
        self._t = float(t)
