"""Keeping the loop's rate: deadlines, lateness, overruns, and the timing report.

:class:`RateKeeper` owns the deadlines of a fixed-rate loop on a
:class:`~pa_osc.hardware.clock.Clock`. Step ``k`` is due at ``t0 + k·period`` unless an
overrun moved the schedule: when a step's work ends after the next deadline, the loop
skips to the next period boundary instead of running late steps back to back on stale
samples (on a stepped clock time only moves when the loop waits, so nothing overruns).

The :class:`TimingReport` says how well the rate was kept: achieved rate, start jitter
(lateness of each step's start against its deadline), overruns, the longest step, and
*which* deadlines were missed (:class:`MissedDeadline`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from pa_osc.hardware.clock import Clock

__all__ = ["MISSED_KEPT", "MissedDeadline", "RateKeeper", "TimingReport"]

MISSED_KEPT = 20
"""The timing report keeps the first this many overruns (the count is exact)."""


@dataclass(frozen=True)
class MissedDeadline:
    """One deadline the loop did not meet.

    Attributes:
        step: the index of the step that was due.
        deadline: when it was due, in [s] of run time.
        late_by: by how much it was missed in [s].
        what: ``"start"`` (the step began late: the process was not scheduled in time) or
            ``"overrun"`` (the previous step's work was still running at the deadline).
    """

    step: int
    deadline: float
    late_by: float
    what: str

    def describe(self) -> str:
        """E.g. ``"step 9 (due at t = 0.018 s) started 14.2 ms late"``."""
        verb = "started" if self.what == "start" else "was overrun by the previous step,"
        return (
            f"step {self.step} (due at t = {self.deadline:.3f} s) {verb} "
            f"{self.late_by * 1e3:.1f} ms late"
        )


@dataclass(frozen=True)
class TimingReport:
    """How well the loop kept its rate.

    Attributes:
        mode: ``"realtime"`` (wall clock) or ``"stepped"`` (lock-step, simulated time).
        steps: control steps run.
        period: nominal period in [s].
        achieved_rate: steps per second of loop time in [Hz].
        jitter_rms: RMS lateness of step starts against their deadlines in [s].
        jitter_max: largest lateness in [s].
        lateness_p50: median lateness of the step starts in [s].
        lateness_p99: 99th percentile of the lateness in [s].
        overruns: steps whose work ended after the next deadline; the loop then skips to the
            next period boundary instead of running late steps back to back.
        compute_max: longest step computation (wall time) in [s].
        wall_time: wall time of the whole run in [s].
        worst: the latest step start, when any step started late, else None.
        missed: the first :data:`MISSED_KEPT` overruns, in order.
        scheduling: what the loop ran under (e.g. ``"SCHED_FIFO 50, memory locked"``), or "".
    """

    mode: str
    steps: int
    period: float
    achieved_rate: float
    jitter_rms: float
    jitter_max: float
    overruns: int
    compute_max: float
    wall_time: float
    worst: MissedDeadline | None = None
    missed: tuple[MissedDeadline, ...] = ()
    scheduling: str = ""
    lateness_p50: float = 0.0
    lateness_p99: float = 0.0

    def summary(self) -> str:
        """One line for the end of a run (two when a deadline was missed badly)."""
        line = (
            f"loop ({self.mode}): {self.steps} steps, rate {self.achieved_rate:.1f} Hz "
            f"(nominal {1 / self.period:.0f} Hz), jitter rms {self.jitter_rms * 1e6:.0f} µs, "
            f"lateness p50 {self.lateness_p50 * 1e6:.0f} p99 {self.lateness_p99 * 1e6:.0f} "
            f"max {self.jitter_max * 1e6:.0f} µs, overruns {self.overruns}, "
            f"longest step {self.compute_max * 1e3:.2f} ms, wall {self.wall_time:.2f} s"
        )
        if self.scheduling:
            line += f"; {self.scheduling}"
        if self.worst is not None and self.worst.late_by > self.period:
            line += f"\n  latest start: {self.worst.describe()}"
        return line

    def as_dict(self) -> dict[str, Any]:
        """For the log's metadata (JSON-ready)."""
        return dataclasses.asdict(self)


class RateKeeper:
    """The deadlines of one run: :meth:`wait` before each step, :meth:`done` after it.

    Args:
        clock: the loop's clock (wall or stepped).
        period: the control period in [s].
        steps: the most steps the run can take (sizes the records).
    """

    def __init__(self, clock: Clock, period: float, steps: int) -> None:
        self.clock = clock
        self.period = float(period)
        self.lateness = np.zeros(steps)
        self.starts = np.zeros(steps)
        self.compute = np.zeros(steps)
        self.overruns = 0
        self.missed: list[MissedDeadline] = []
        self.t0 = 0.0
        self.deadline = 0.0
        self._work_start = 0.0
        self._wall_start = 0.0

    def start(self) -> float:
        """Start the schedule now; return the start time ``t0`` [s] on the clock."""
        self._wall_start = time.perf_counter()
        self.t0 = self.deadline = self.clock.now()
        return self.t0

    def wait(self, k: int) -> float:
        """Wait for step ``k``'s deadline; return the clock time [s] it starts at."""
        self.clock.wait_until(self.deadline)
        now = self.clock.now()
        late = now - self.deadline
        self.lateness[k] = late
        self.starts[k] = now
        self._work_start = time.perf_counter()
        return now

    def late_start(self, k: int) -> MissedDeadline:
        """How late step ``k`` started (``late_by`` may be 0)."""
        return MissedDeadline(
            step=k,
            deadline=float(self.starts[k] - self.lateness[k] - self.t0),
            late_by=float(self.lateness[k]),
            what="start",
        )

    def elapsed(self) -> float:
        """Wall time since the current step started, in [s]."""
        return time.perf_counter() - self._work_start

    def done(self, k: int) -> None:
        """Step ``k``'s work is over: schedule the next deadline, counting an overrun."""
        self.compute[k] = self.elapsed()
        self.deadline += self.period
        late = self.clock.now() - self.deadline
        if not self.clock.stepped and late > 0:
            # skip, don't burst: the next step waits for the next period boundary rather
            # than running back to back on stale samples
            self.overruns += 1
            if len(self.missed) < MISSED_KEPT:
                self.missed.append(
                    MissedDeadline(k + 1, self.deadline - self.t0, float(late), "overrun")
                )
            self.deadline += self.period * math.ceil(late / self.period)

    def report(self, steps: int, scheduling: str = "") -> TimingReport:
        """The timing of the first ``steps`` steps (those that were logged)."""
        late = self.lateness[:steps]
        span = float(self.starts[steps - 1] - self.starts[0]) if steps > 1 else 0.0
        k_worst = int(np.argmax(late)) if steps else -1
        worst = self.late_start(k_worst) if steps and late[k_worst] > 0 else None
        return TimingReport(
            mode="stepped" if self.clock.stepped else "realtime",
            steps=steps,
            period=self.period,
            achieved_rate=(steps - 1) / span if span > 0 else 0.0,
            jitter_rms=float(np.sqrt(np.mean(late**2))) if steps else 0.0,
            jitter_max=float(np.max(late)) if steps else 0.0,
            overruns=self.overruns,
            compute_max=float(np.max(self.compute[:steps])) if steps else 0.0,
            wall_time=time.perf_counter() - self._wall_start,
            worst=worst,
            missed=tuple(self.missed),
            scheduling=scheduling,
            lateness_p50=float(np.percentile(late, 50)) if steps else 0.0,
            lateness_p99=float(np.percentile(late, 99)) if steps else 0.0,
        )
