"""Termination signals take the Ctrl-C path: one signal policy for every long command.

Inside :func:`stop_on_signals` (main thread only), SIGINT, SIGTERM and SIGHUP raise
:class:`StopSignal`, a :class:`KeyboardInterrupt`, so every path that handles Ctrl-C
handles them too: a simulation keeps the rows computed so far, a sweep writes its
finished rows, the rig loop sends zero current to every motor and saves its log with the
signal in its metadata; ``pa-osc`` then prints one line and exits with 128 + the signal
number (:func:`exit_code`), whichever signal it was.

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

__all__ = [
    "STOP_SIGNALS",
    "Interrupted",
    "SignalScope",
    "StopSignal",
    "exit_code",
    "signal_name",
    "signal_number",
    "stop_on_signals",
]


class StopSignal(KeyboardInterrupt):
    """A termination signal (SIGTERM, SIGHUP…) raised in the main thread like Ctrl-C.

    A :class:`KeyboardInterrupt` so that every path that handles Ctrl-C handles it too.

    Attributes:
        signum: the signal number.
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)


class Interrupted(KeyboardInterrupt):
    """A stop (Ctrl-C or a stop signal) that carries what was computed before it.

    Attributes:
        signum: the signal number (SIGINT for Ctrl-C).
        partial: the partial result (e.g. the rollout of the rows simulated so far).
    """

    def __init__(self, stop: BaseException, partial: Any) -> None:
        super().__init__(str(stop))
        self.signum = signal_number(stop)
        self.partial = partial


def signal_number(stop: BaseException) -> int:
    """The signal behind a :class:`KeyboardInterrupt`: its ``signum``, else SIGINT (Ctrl-C)."""
    return int(getattr(stop, "signum", signal.SIGINT))


def signal_name(stop: BaseException) -> str:
    """``"SIGTERM"``, or ``"SIGINT (Ctrl-C)"``, for a :class:`KeyboardInterrupt`."""
    signum = signal_number(stop)
    name = signal.Signals(signum).name
    return f"{name} (Ctrl-C)" if signum == signal.SIGINT else name


def exit_code(stop: BaseException) -> int:
    """The exit status of a command a signal stopped: 128 + the signal number."""
    return 128 + signal_number(stop)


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
