"""Termination signals take the Ctrl-C path.

Inside :func:`stop_on_signals` (main thread only), SIGINT, SIGTERM and SIGHUP raise
:class:`~pa_osc.hardware.safety.StopSignal`, a :class:`KeyboardInterrupt`: the loop's
stop path sends zero current to every motor, saves the log with the signal in its
metadata, and the command exits with 128 + the signal number, whichever signal it was.

Only the first signal raises. Later ones, and any that arrive once the loop has begun
to stop (:attr:`SignalScope.deferring`: zero current, saving the log), are recorded and
not raised, so a second Ctrl-C or a ``kill`` repeated by a supervisor cannot interrupt
the zero-current commands.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator, Sequence
from typing import Any

from pa_osc.hardware.safety import StopSignal

__all__ = ["STOP_SIGNALS", "SignalScope", "stop_on_signals"]

STOP_SIGNALS: tuple[signal.Signals, ...] = tuple(
    s
    for s in (signal.SIGINT, getattr(signal, "SIGTERM", None), getattr(signal, "SIGHUP", None))
    if s is not None
)
"""The signals that stop a run: Ctrl-C, ``kill`` and a closed terminal."""


class SignalScope:
    """What the handlers of one :func:`stop_on_signals` scope saw.

    Attributes:
        received: every signal number that arrived, in order.
        raised: the signal that was raised as :class:`StopSignal`, or None.
        deferring: while > 0, signals are recorded and not raised (the stop path).
        installed: the handlers are in place (False outside the main thread).
    """

    def __init__(self) -> None:
        self.received: list[int] = []
        self.raised: int | None = None
        self.deferring = 0
        self.installed = False

    def handle(self, signum: int, frame: Any) -> None:
        """The signal handler: raise the first signal unless deferring; record every one."""
        self.received.append(signum)
        if self.raised is None and self.deferring == 0:
            self.raised = signum
            raise StopSignal(signum)


@contextlib.contextmanager
def stop_on_signals(signals: Sequence[int] = STOP_SIGNALS) -> Iterator[SignalScope]:
    """Make ``signals`` raise :class:`StopSignal` while the block runs.

    Outside the main thread (where Python cannot install handlers) the block runs with
    the handlers unchanged (``scope.installed`` is False). The previous handlers come
    back at the end of the block.
    """
    scope = SignalScope()
    if threading.current_thread() is not threading.main_thread():
        yield scope
        return
    previous = {s: signal.signal(s, scope.handle) for s in signals}
    scope.installed = True
    try:
        yield scope
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
