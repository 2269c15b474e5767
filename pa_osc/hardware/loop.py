"""The control loop on the real (or emulated) rig.

Each period (:class:`~pa_osc.hardware.timing.RateKeeper` keeps the deadlines): drain the
CAN receive queue → read every encoder → check staleness → counts → angles (multi-turn) →
filtered velocities → check the envelope (the checks are
:class:`~pa_osc.hardware.safety.SafetyMonitor`'s) → PD law (eq. 15) and torque QP with the
envelope's torque box → currents (clipped at each motor's limit) → SET_CURRENT → log
(with each encoder sample's time and the send time, :mod:`~pa_osc.hardware.rig_log`).

Any exception, signal (SIGINT, SIGTERM, SIGHUP: :mod:`pa_osc.signals`), stale
sensor, envelope violation or QP failure sends zero current to every motor first, then
records the fault (:func:`~pa_osc.hardware.safety.classify`) and saves the log
(:mod:`pa_osc.hardware.rig_log`), on every exit path. During the run the rows go to a
journal in chunks (:mod:`pa_osc.hardware.journal`), so a crash keeps what was recorded.
On the wall clock the loop runs under real-time scheduling where permitted
(:mod:`pa_osc.hardware.realtime`).

The loop is the same code for the real rig and the lock-step emulation: only the clock
(:mod:`pa_osc.hardware.clock`) differs.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pa_osc.config.rig import RigConfig
from pa_osc.hardware.clock import Clock
from pa_osc.hardware.encoders import EncoderSource
from pa_osc.hardware.errors import RigError, RigFault
from pa_osc.hardware.journal import ChunkedBuffer, Journal, journal_path
from pa_osc.hardware.mapping import CurrentCommand, TurnTracker, VelocityFilter
from pa_osc.hardware.preflight import CheckReport, check_duration, check_target, run_check
from pa_osc.hardware.realtime import realtime
from pa_osc.hardware.rig_log import extra_shapes, log_meta, log_row, save_log
from pa_osc.hardware.safety import EXIT_OK, SafetyMonitor, classify
from pa_osc.hardware.timing import RateKeeper, TimingReport
from pa_osc.hardware.transport import VescBus
from pa_osc.signals import stop_on_signals

__all__ = ["RigRunner", "RunResult"]


@dataclass(frozen=True)
class RunResult:
    """The outcome of :meth:`RigRunner.run`.

    Attributes:
        rollout: the log (possibly partial).
        log_path: where it was saved, or None.
        fault: the fault that stopped the run, or None for a clean end.
        timing: loop timing.
        exit_code: 0 clean, 1 fault, 128 + the signal number for a signal (130 Ctrl-C).
        zero_failures: motors the final zero-current command could not reach.
        log_note: what went wrong saving the log (then ``log_path`` is the fallback), or "".
    """

    rollout: Any
    log_path: Path | None
    fault: RigFault | None
    timing: TimingReport
    exit_code: int
    zero_failures: tuple[str, ...] = ()
    log_note: str = ""

    def final_error(self) -> float:
        """‖x_d − x‖ at the last logged step in [m] (from the encoders)."""
        return float(self.rollout.err[-1]) if len(self.rollout) else float("nan")


class RigRunner:
    """Drives a rig: :meth:`check` before, :meth:`run` for a set-point.

    Args:
        config: the rig config.
        bus: the VESC motors on their CAN bus.
        encoders: the encoder source (SPI or emulated), one channel per joint.
        clock: wall clock (real rig) or stepped clock (lock-step emulation).
        truth: optional callable returning the true joint angles [rad] (emulation only),
            logged as ``extra/q_true``.
        out: where progress lines go (default ``print``).
        helper_threads: returns the native ids of threads the loop depends on (the
            emulated rig's sampling thread), raised with the loop to real-time priority.
        truth_meta: what the emulated rig really is (its true plant and friction,
            :meth:`~pa_osc.hardware.emulator.RigTwin.truth_meta`), put in every log's
            metadata; None on the real rig.
    """

    def __init__(
        self,
        config: RigConfig,
        bus: VescBus,
        encoders: EncoderSource,
        clock: Clock,
        *,
        truth: Callable[[], np.ndarray] | None = None,
        out: Callable[[str], None] | None = None,
        helper_threads: Callable[[], Sequence[int]] | None = None,
        truth_meta: dict[str, Any] | None = None,
    ) -> None:
        self.config = config
        self.truth_meta = truth_meta
        self.helper_threads = helper_threads
        self.bus = bus
        self.encoders = encoders
        self.clock = clock
        self.truth = truth
        self.out = out or print
        self.currents = CurrentCommand(config.motors)

    def make_controller(self, target: Sequence[float], task: Any = None, law: str = "pd") -> Any:
        """The law (PD eq. 15, or ``law="id"`` eq. 20) + torque QP with the rig's envelope.

        ``task`` replaces the set-point at ``target`` (a trajectory, a planned move). The
        law's momentum mode is the rig config's ``controller.momentum``: by default
        ``"measured"``, p1 = A q̇ from the filtered velocity, so it damps the tip's true
        velocity (docs/mathematics.md, "Non-zero momentum").
        """
        from pa_osc.core.tasks import SetPoint
        from pa_osc.hardware.preflight_model import rig_controller

        check_target(self.config, target)
        if task is None:
            task = SetPoint(np.asarray(target, dtype=float))
        return rig_controller(self.config, task, law)

    def check(self, timeout: float | None = None, *, realtime_priority: bool = True) -> CheckReport:
        """The pre-flight check (:func:`~pa_osc.hardware.preflight.run_check`).

        Args:
            timeout: how long to wait for the answers in [s] (default 1 s, or the
                staleness timeout if longer).
            realtime_priority: on the wall clock, check under the run's real-time
                scheduling, so that a loaded machine does not make a sample look stale.
        """
        helpers = tuple(self.helper_threads()) if self.helper_threads is not None else ()
        wanted = realtime_priority and not self.clock.stepped
        with realtime(helpers, enabled=wanted):
            return run_check(self.config, self.bus, self.encoders, self.clock, timeout)

    def run(
        self,
        target: Sequence[float],
        duration: float,
        *,
        dry_run: bool = False,
        log_path: str | Path | None = None,
        on_step: Callable[[int, float], None] | None = None,
        print_every: float = 0.2,
        meta: dict[str, Any] | None = None,
        flush_every: float = 0.5,
        realtime_priority: bool = True,
        fallback_dir: str | None = None,
        task: Any = None,
        law: str = "pd",
        controller: Any = None,
    ) -> RunResult:
        """Stabilize the end effector at ``target`` (x, y) [m] for ``duration`` [s].

        Args:
            dry_run: read the sensors and print the currents it would command; send none
                (except the zero current at the end).
            log_path: where to save the log (always saved when given); its journal
                (``<log_path>.partial``) holds the rows during the run.
            on_step: called as ``on_step(k, t)`` after each step (tests, monitoring).
            print_every: dry-run print interval in [s].
            meta: extra metadata for the log.
            flush_every: run time between two journal chunks in [s].
            realtime_priority: on the wall clock, try SCHED_FIFO and locked memory.
            fallback_dir: folder of the fallback log if ``log_path`` cannot be written at
                the end (default the system's temporary directory).
            task: a reference to follow instead of the set-point (``target`` is then its
                final point); ``law``: ``pd`` (eq. 15) or ``id`` (eq. 20).
            controller: a controller to run instead of the law's (``reset()``,
                ``step(t, q, dq)`` returning the fields of a ControlStep the log records):
                the excitation's joint-space PD (:mod:`pa_osc.hardware.excitation`),
                or a friction feed-forward around the law's; ``target`` is then only
                logged.

        Returns:
            A :class:`RunResult`; a fault is reported there, after zero current was sent.

        Raises:
            RigError: the duration is not positive and finite, the log would not fit in
                memory, or the journal cannot be created (nothing was commanded).
        """
        config = self.config
        n = config.n
        meta = {**(self.truth_meta or {}), **(meta or {})}
        steps = check_duration(config, duration, truth=self.truth is not None)
        if controller is None:
            if task is None and law == "pd":
                controller = self.make_controller(target)
            else:
                controller = self.make_controller(target, task, law)
        controller.reset()
        buffer = ChunkedBuffer(steps, n, extra=extra_shapes(n, truth=self.truth is not None))
        path = Path(log_path) if log_path is not None else None
        journal = self._open_journal(path, target, dry_run, meta, flush_every)
        keeper = RateKeeper(self.clock, config.period, steps)
        helpers = tuple(self.helper_threads()) if self.helper_threads is not None else ()
        wanted = realtime_priority and not self.clock.stepped
        writer = [journal.thread_id] if journal is not None and journal.thread_id else []
        with (
            stop_on_signals() as scope,
            realtime(helpers, writer, enabled=wanted) as status,
        ):
            try:
                fault, exit_code, zero_failures = self._loop(
                    controller, buffer, keeper, journal, scope, target, duration, dry_run,
                    on_step, print_every,
                )  # fmt: skip
            except BaseException:  # SystemExit and the like: the motors are stopped, save
                self._finish(buffer, target, dry_run, None, path, meta, (), None, journal)
                raise
            scheduling = "" if self.clock.stepped else status.describe()
            timing = keeper.report(buffer.size, scheduling)
            rollout, saved, note = self._finish(
                buffer, target, dry_run, fault, path, meta, zero_failures, timing, journal,
                fallback_dir,
            )  # fmt: skip
        return RunResult(rollout, saved, fault, timing, exit_code, zero_failures, note)

    def _open_journal(
        self,
        path: Path | None,
        target: Sequence[float],
        dry_run: bool,
        meta: dict[str, Any] | None,
        flush_every: float,
    ) -> Journal | None:
        """The run's journal next to ``path`` (None without a log path)."""
        if path is None:
            return None
        where = journal_path(path)
        start = log_meta(self.config, target, dry_run=dry_run, fault=None, meta=meta)
        rows = max(1, round(flush_every / self.config.period))
        try:
            return Journal(where, start, rows)
        except OSError as exc:
            raise RigError(
                f"cannot write the log's journal {where} ({exc.strerror or exc}); choose a "
                "writable folder for --log"
            ) from exc

    def _loop(
        self,
        controller: Any,
        buffer: ChunkedBuffer,
        keeper: RateKeeper,
        journal: Journal | None,
        scope: Any,
        target: Sequence[float],
        duration: float,
        dry_run: bool,
        on_step: Callable[[int, float], None] | None,
        print_every: float,
    ) -> tuple[RigFault | None, int, tuple[str, ...]]:
        """The periods until the end or a fault; the motors are stopped when it returns.

        Returns:
            The fault (or None), the exit code and the motors zero current missed.
        """
        config = self.config
        tracker = TurnTracker([j.encoder for j in config.joints])
        velocity = VelocityFilter(config.n, config.velocity_filter)
        monitor = SafetyMonitor(config, self.bus, self.encoders)
        stage, t, next_print = "start", 0.0, 0.0
        if not self.clock.stepped:  # entering real time paused the GC for a collection:
            self.clock.wait_until(self.clock.now() + config.period)  # let the twin catch up
        self.bus.poll()
        t0 = keeper.start()
        try:
            for k in range(keeper.lateness.shape[0]):
                stage = "waiting for the period"
                now = keeper.wait(k)
                t = now - t0
                if t > duration:  # overruns skipped periods: the time is up before the steps
                    break
                stage = "reading the CAN bus"
                self.bus.poll()
                stage = "reading the encoders"
                reading = self.encoders.read()
                ages = now - reading.stamps
                stage = "checking sensor staleness"
                monitor.check_sensors(ages, now, t0, t, keeper.late_start(k))
                stage = "mapping counts to angles"
                q = tracker.angles(reading.counts)
                dq = velocity.update(float(np.max(reading.stamps)), q)
                stage = "checking the safety envelope"
                monitor.check_envelope(q, dq, t)
                stage = "computing the control (PD law + QP)"
                step = controller.step(t, q, dq)
                monitor.check_control(step, t)
                currents, _ = self.currents.currents(step.u)
                sent = np.nan
                if not dry_run:
                    stage = "sending SET_CURRENT"
                    self.bus.send_currents(currents)
                    sent = self.clock.now() - t0
                stage = "logging"
                states = [self.bus.state[m.can_id] for m in config.motors]
                row = log_row(t, q, dq, step, reading.counts, ages, currents, states, dry_run)
                row["step_time"] = keeper.elapsed()
                row["sample_t"] = reading.stamps - t0
                row["send_t"] = sent
                if self.truth is not None:
                    row["q_true"] = self.truth()
                buffer.append(**row)
                if journal is not None:
                    journal.offer(buffer)
                if dry_run and t >= next_print - 1e-12:
                    next_print += print_every
                    self.out(self._dry_run_line(t, q, step, currents))
                if on_step is not None:
                    stage = "running the on_step hook"
                    on_step(k, t)
                keeper.done(k)
        except BaseException as exc:  # every exit path stops the motors
            scope.deferring += 1  # first (no call before it): later signals wait
            zero_failures = self._stop_motors()
            fault, exit_code = classify(exc, stage, t)
            if not isinstance(exc, (Exception, KeyboardInterrupt)):
                raise
            return fault, exit_code, zero_failures
        scope.deferring += 1
        return None, EXIT_OK, self._stop_motors()

    def _stop_motors(self) -> tuple[str, ...]:
        """Zero current to every motor; return the ones it could not reach."""
        while True:
            try:
                return tuple(self.bus.zero_all())
            except KeyboardInterrupt:  # a signal outside any scope: stop the motors anyway
                continue

    def _dry_run_line(self, t: float, q: np.ndarray, step: Any, currents: np.ndarray) -> str:
        """What a dry run prints: the state and the currents it would command."""
        motors = self.config.motors
        return (
            f"t={t:6.2f} s q=[{', '.join(f'{v:+.3f}' for v in q)}] rad "
            f"x=({step.x[0]:+.4f}, {step.x[1]:+.4f}) m would command "
            + ", ".join(
                f"VESC {m.can_id}: {c:+.3f} A ({u:+.4f} N·m)"
                for m, c, u in zip(motors, currents, step.u, strict=True)
            )
        )

    def _finish(
        self,
        buffer: ChunkedBuffer,
        target: Sequence[float],
        dry_run: bool,
        fault: RigFault | None,
        path: Path | None,
        meta: dict[str, Any] | None,
        zero_failures: tuple[str, ...],
        timing: TimingReport | None,
        journal: Journal | None,
        fallback_dir: str | None = None,
    ) -> tuple[Any, Path | None, str]:
        """Freeze the log with its metadata and save it (or a fallback) when a path is given.

        The journal is removed once the log is saved, and kept when no save succeeded.
        """
        info = log_meta(
            self.config,
            target,
            dry_run=dry_run,
            fault=fault,
            zero_failures=zero_failures,
            timing=timing,
            meta=meta,
        )
        rollout = buffer.freeze(info)
        saved, note = (None, "")
        if path is not None:
            saved, note = save_log(rollout, path, fallback_dir=fallback_dir)
        if journal is not None:
            with contextlib.suppress(OSError):
                journal.close(remove=saved is not None)
            if saved is None:
                note += f"; the rows flushed during the run are in {journal.path}"
        return rollout, saved, note
