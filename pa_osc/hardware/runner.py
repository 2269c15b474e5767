"""The rig runner: a fixed-rate control loop on the real (or emulated) rig, with safety.

Each period: drain the CAN receive queue → read every encoder → check staleness (encoder
sample older than ``staleness_timeout``, or no VESC STATUS for that long) → counts →
angles (multi-turn) → filtered velocities → check the envelope (joint position and
velocity limits) → PD law (eq. 15) and torque QP with the envelope's torque box →
currents (clipped at each motor's limit) → SET_CURRENT → log.

Safety: any exception, Ctrl-C, stale sensor, envelope violation or QP failure sends zero
current to every motor first, then records the fault (kind, device, time, stage of the
loop) and saves the log. The log is a :class:`pa_osc.simulation.Rollout` (``source:
"rig"``) with ``extra/counts`` (raw encoder counts), ``extra/current_cmd`` and
``extra/current_meas`` [A], ``extra/erpm``, ``extra/encoder_age`` [s], and with an
emulated rig ``extra/q_true`` [rad]; it is saved on every exit path.

The loop is the same code for the real rig and the lock-step emulation: only the clock
(:mod:`pa_osc.hardware.clock`) differs.
"""

from __future__ import annotations

import math
import time
import traceback
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pa_osc.config.rig import EmulatorSpec, RigConfig
from pa_osc.errors import PaOscError, QPError
from pa_osc.hardware.clock import Clock, SteppedClock, WallClock
from pa_osc.hardware.encoders import BusEncoders, EmulatedEncoders, EncoderSource, SpiAS5047D
from pa_osc.hardware.errors import RigError, RigFault
from pa_osc.hardware.mapping import CurrentCommand, TurnTracker, VelocityFilter
from pa_osc.hardware.transport import VescBus, open_bus

__all__ = [
    "CheckReport",
    "RigRunner",
    "RigSession",
    "RunResult",
    "TimingReport",
    "check_target",
    "default_channel",
    "open_session",
]

EXIT_OK = 0
EXIT_FAULT = 1
EXIT_INTERRUPT = 130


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
        overruns: steps whose work ended after the next deadline; the loop then skips to the
            next period boundary instead of running late steps back to back.
        compute_max: longest step computation (wall time) in [s].
        wall_time: wall time of the whole run in [s].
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

    def summary(self) -> str:
        """One line for the end of a run."""
        return (
            f"loop ({self.mode}): {self.steps} steps, rate {self.achieved_rate:.1f} Hz "
            f"(nominal {1 / self.period:.0f} Hz), jitter rms {self.jitter_rms * 1e6:.0f} µs "
            f"max {self.jitter_max * 1e6:.0f} µs, overruns {self.overruns}, "
            f"longest step {self.compute_max * 1e3:.2f} ms, wall {self.wall_time:.2f} s"
        )

    def as_dict(self) -> dict[str, Any]:
        """For the log's metadata."""
        return dict(self.__dict__)


@dataclass(frozen=True)
class RunResult:
    """The outcome of :meth:`RigRunner.run`.

    Attributes:
        rollout: the log (possibly partial).
        log_path: where it was saved, or None.
        fault: the fault that stopped the run, or None for a clean end.
        timing: loop timing.
        exit_code: 0 clean, 1 fault, 130 Ctrl-C.
        zero_failures: motors the final zero-current command could not reach.
    """

    rollout: Any
    log_path: Path | None
    fault: RigFault | None
    timing: TimingReport
    exit_code: int
    zero_failures: tuple[str, ...] = ()

    def final_error(self) -> float:
        """‖x_d − x‖ at the last logged step in [m] (from the encoders)."""
        return float(self.rollout.err[-1]) if len(self.rollout) else float("nan")


@dataclass(frozen=True)
class CheckReport:
    """The pre-flight check: every encoder read, every motor pinged.

    Attributes:
        ok: all encoders read and every motor answered PING and sent STATUS.
        lines: human-readable results, one per device.
        problems: the failures, one per device.
    """

    ok: bool
    lines: tuple[str, ...]
    problems: tuple[str, ...] = field(default=())


def check_target(config: RigConfig, target: Sequence[float]) -> None:
    """Refuse a target outside the arm's workspace annulus before anything is opened.

    Raises:
        TargetError: naming the target and the annulus.
    """
    from pa_osc.core.tasks import SetPoint, check_reachable

    check_reachable(SetPoint(np.asarray(target, dtype=float)), config.robot.reach(), 0.0)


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
    ) -> None:
        self.config = config
        self.bus = bus
        self.encoders = encoders
        self.clock = clock
        self.truth = truth
        self.out = out or print
        self.currents = CurrentCommand(config.motors)

    # ------------------------------------------------------------- controller
    def make_controller(self, target: Sequence[float]) -> Any:
        """The PD law (eq. 15) + torque QP with the rig's gains and torque envelope."""
        from pa_osc.core.controller import OperationalSpaceController
        from pa_osc.core.laws import PDLaw
        from pa_osc.core.qp import QPSettings
        from pa_osc.core.tasks import SetPoint

        spec = self.config.controller
        task = SetPoint(np.asarray(target, dtype=float))
        check_target(self.config, target)
        return OperationalSpaceController(
            self.config.robot,
            law=PDLaw(kp=np.diag(spec.kp), kd=np.diag(spec.kd)),
            task=task,
            qp=QPSettings(r=spec.r, mode=spec.qp_mode),
            torque_limits=self.config.torque_limits(),
        )

    # ------------------------------------------------------------------ check
    def check(self, timeout: float | None = None) -> CheckReport:
        """Read every encoder and ping every motor (PING → PONG, plus a STATUS frame).

        Args:
            timeout: how long to wait for the answers in [s] (default 1 s, or the
                staleness timeout if longer); the check ends as soon as all have answered.
        """
        config = self.config
        wait = timeout if timeout is not None else max(1.0, config.staleness_timeout)
        lines: list[str] = []
        problems: list[str] = []
        t_start = self.clock.now()
        self.bus.poll()
        self.bus.ping_all()
        deadline = t_start + wait
        while self.clock.now() < deadline:
            self.clock.wait_until(min(deadline, self.clock.now() + config.period))
            self.bus.poll()
            if all(
                s.t_pong is not None
                and s.t_pong >= t_start
                and s.t_status is not None
                and s.t_status >= t_start
                for s in self.bus.state.values()
            ):
                break
        try:
            reading = self.encoders.read()
        except PaOscError as exc:
            problems.append(f"encoders: {exc}")
            reading = None
        now = self.clock.now()
        if reading is not None:
            tracker = TurnTracker([j.encoder for j in config.joints])
            angles = tracker.angles(reading.counts)
            for i, joint in enumerate(config.joints):
                name = config.encoder_name(i, self.encoders.source)
                age = now - float(reading.stamps[i])
                line = (
                    f"{name}: raw {int(reading.counts[i])} counts → {angles[i]:+.4f} rad "
                    f"(sample age {age * 1e3:.2f} ms)"
                )
                lines.append(line)
                if age > config.staleness_timeout:
                    problems.append(f"{name}: sample is {age:.3f} s old (stale)")
                lo, hi = config.safety.position_lower[i], config.safety.position_upper[i]
                if not lo <= angles[i] <= hi:
                    problems.append(
                        f"{name}: {joint.name} at {angles[i]:+.3f} rad is outside the envelope "
                        f"[{lo:g}, {hi:g}] rad; move it in before running"
                    )
        for motor in config.motors:
            name = config.motor_name(motor)
            state = self.bus.state[motor.can_id]
            pong = state.t_pong is not None and state.t_pong >= t_start
            status = state.t_status is not None and state.t_status >= t_start
            detail = (
                f"STATUS erpm {state.status.erpm}, {state.status.current:+.1f} A"
                if state.status is not None
                else "no STATUS"
            )
            lines.append(f"{name}: PING {'answered' if pong else 'NO ANSWER'}, {detail}")
            if not pong:
                problems.append(
                    f"{name}: no PONG within {wait:.3f} s; check the CAN id in VESC Tool, the "
                    "wiring, termination and that the VESC is powered"
                )
            if not status:
                problems.append(
                    f"{name}: no STATUS within {wait:.3f} s; enable 'CAN status message mode' "
                    "STATUS 1–4 in VESC Tool (App Settings → General)"
                )
        return CheckReport(ok=not problems, lines=tuple(lines), problems=tuple(problems))

    # -------------------------------------------------------------------- run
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
    ) -> RunResult:
        """Stabilize the end effector at ``target`` (x, y) [m] for ``duration`` [s].

        Args:
            dry_run: read the sensors and print the currents it would command; send none
                (except the zero current at the end).
            log_path: where to save the log (always saved when given).
            on_step: called as ``on_step(k, t)`` after each step (tests, monitoring).
            print_every: dry-run print interval in [s].
            meta: extra metadata for the log.

        Returns:
            A :class:`RunResult`; a fault is reported there, after zero current was sent.
        """
        from pa_osc.simulation import RolloutBuffer

        config = self.config
        n, period = config.n, config.period
        steps = max(1, round(duration / period))
        controller = self.make_controller(target)
        controller.reset()
        extra_shapes = {
            "counts": (n,),
            "current_cmd": (n - 1,),
            "current_meas": (n - 1,),
            "erpm": (n - 1,),
            "encoder_age": (),
        }
        if self.truth is not None:
            extra_shapes["q_true"] = (n,)
        buffer = RolloutBuffer(steps, n, extra=extra_shapes)
        tracker = TurnTracker([j.encoder for j in config.joints])
        velocity = VelocityFilter(n, config.velocity_filter)
        lower = np.array(config.safety.position_lower)
        upper = np.array(config.safety.position_upper)
        vmax = np.array(config.safety.velocity_limit)
        motors = config.motors
        lateness = np.zeros(steps)
        starts = np.zeros(steps)
        compute = np.zeros(steps)
        overruns = 0
        stage = "start"
        k = 0
        t = 0.0
        next_print = 0.0
        fault: RigFault | None = None
        exit_code = EXIT_OK
        wall_start = time.perf_counter()
        self.bus.poll()
        t0 = self.clock.now()
        try:
            deadline = t0
            for k in range(steps):
                stage = "waiting for the period"
                self.clock.wait_until(deadline)
                now = self.clock.now()
                t = now - t0
                if t > duration:  # overruns skipped periods: the time is up before the steps
                    break
                lateness[k] = now - deadline
                starts[k] = now
                work_start = time.perf_counter()
                stage = "reading the CAN bus"
                self.bus.poll()
                stage = "reading the encoders"
                reading = self.encoders.read()
                ages = now - reading.stamps
                stage = "checking sensor staleness"
                self._check_stale(ages, now, t0, t)
                stage = "mapping counts to angles"
                q = tracker.angles(reading.counts)
                dq = velocity.update(float(np.max(reading.stamps)), q)
                stage = "checking the safety envelope"
                self._check_envelope(q, dq, lower, upper, vmax, t)
                stage = "computing the control (PD law + QP)"
                step = controller.step(t, q, dq)
                if step.qp.status_code != 0:
                    raise RigFault(
                        f"the torque QP did not solve at t = {t:.3f} s (status {step.qp.status}, "
                        f"{step.qp.iterations} iterations)",
                        kind="qp",
                        device="torque QP",
                        t=t,
                    )
                if not np.all(np.isfinite(step.u)):
                    raise RigFault(
                        f"the controller returned non-finite torques {step.u} at t = {t:.3f} s "
                        f"(σ_min(J) = {step.sigma_min:.3g}); check the encoder readings",
                        kind="qp",
                        device="torque QP",
                        t=t,
                    )
                currents, _ = self.currents.currents(step.u)
                if not dry_run:
                    stage = "sending SET_CURRENT"
                    self.bus.send_currents(currents)
                stage = "logging"
                states = [self.bus.state[m.can_id] for m in motors]
                row: dict[str, Any] = {
                    "t": t,
                    "q": q,
                    "dq": dq,
                    "u": step.u,
                    "tau_osc": step.tau_osc,
                    "x": step.x,
                    "x_des": step.x_des,
                    "err": step.err,
                    "p1": step.p1,
                    "sigma_min": step.sigma_min,
                    "qp_iters": step.qp.iterations,
                    "qp_status": step.qp.status_code,
                    "saturated": step.qp.saturated,
                    "step_time": time.perf_counter() - work_start,
                    "counts": reading.counts,
                    "current_cmd": currents if not dry_run else np.zeros(n - 1),
                    "current_meas": [s.status.current if s.status else np.nan for s in states],
                    "erpm": [s.status.erpm if s.status else np.nan for s in states],
                    "encoder_age": float(np.max(ages)),
                }
                if self.truth is not None:
                    row["q_true"] = self.truth()
                buffer.append(**row)
                if dry_run and t >= next_print - 1e-12:
                    next_print += print_every
                    self.out(
                        f"t={t:6.2f} s q=[{', '.join(f'{v:+.3f}' for v in q)}] rad "
                        f"x=({step.x[0]:+.4f}, {step.x[1]:+.4f}) m would command "
                        + ", ".join(
                            f"VESC {m.can_id}: {c:+.3f} A ({u:+.4f} N·m)"
                            for m, c, u in zip(motors, currents, step.u, strict=True)
                        )
                    )
                if on_step is not None:
                    stage = "running the on_step hook"
                    on_step(k, t)
                compute[k] = time.perf_counter() - work_start
                deadline += period
                late = self.clock.now() - deadline
                if not self.clock.stepped and late > 0:
                    # skip, don't burst: the next step waits for the next period boundary
                    # rather than running back to back on stale samples
                    overruns += 1
                    deadline += period * math.ceil(late / period)
        except BaseException as exc:  # every exit path stops the motors
            zero_failures = tuple(self.bus.zero_all())  # first: stop the motors
            fault, exit_code = self._classify(exc, stage, t)
            if not isinstance(exc, (Exception, KeyboardInterrupt)):
                self._finish(buffer, target, dry_run, fault, log_path, meta, zero_failures)
                raise
        else:
            zero_failures = tuple(self.bus.zero_all())
        wall = time.perf_counter() - wall_start
        done = buffer.size
        late_starts = lateness[:done]
        span = float(starts[done - 1] - starts[0]) if done > 1 else 0.0
        timing = TimingReport(
            mode="stepped" if self.clock.stepped else "realtime",
            steps=buffer.size,
            period=period,
            achieved_rate=(done - 1) / span if span > 0 else 0.0,
            jitter_rms=float(np.sqrt(np.mean(late_starts**2))) if done else 0.0,
            jitter_max=float(np.max(late_starts)) if done else 0.0,
            overruns=overruns,
            compute_max=float(np.max(compute[:done])) if done else 0.0,
            wall_time=wall,
        )
        rollout, path = self._finish(
            buffer, target, dry_run, fault, log_path, meta, zero_failures, timing
        )
        return RunResult(
            rollout=rollout,
            log_path=path,
            fault=fault,
            timing=timing,
            exit_code=exit_code,
            zero_failures=zero_failures,
        )

    # ---------------------------------------------------------------- helpers
    def _check_stale(self, ages: np.ndarray, now: float, t0: float, t: float) -> None:
        config = self.config
        timeout = config.staleness_timeout
        for i, age in enumerate(ages):
            if age > timeout:
                name = config.encoder_name(i, self.encoders.source)
                heard = (
                    f"its newest sample is {age * 1e3:.1f} ms old"
                    if np.isfinite(age)
                    else "no sample has arrived"
                )
                raise RigFault(
                    f"{name} is silent: {heard} at t = {t:.3f} s (staleness_timeout "
                    f"{timeout * 1e3:.1f} ms); {self.encoders.hint}",
                    kind="stale",
                    device=name,
                    t=t,
                )
        for motor in config.motors:
            state = self.bus.state[motor.can_id]
            last = state.t_status if state.t_status is not None else t0
            if now - last > timeout:
                name = config.motor_name(motor)
                heard = (
                    f"last STATUS {(now - last) * 1e3:.1f} ms ago"
                    if state.t_status is not None
                    else "no STATUS since the start"
                )
                raise RigFault(
                    f"{name} is silent: {heard} at t = {t:.3f} s (staleness_timeout "
                    f"{timeout * 1e3:.1f} ms); check its power, CAN wiring and that STATUS "
                    "broadcasting is enabled in VESC Tool",
                    kind="stale",
                    device=name,
                    t=t,
                )

    def _check_envelope(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        vmax: np.ndarray,
        t: float,
    ) -> None:
        names = [j.name for j in self.config.joints]
        where = self.config.source or "rig config"
        for i, name in enumerate(names):
            if not lower[i] <= q[i] <= upper[i]:
                raise RigFault(
                    f"envelope violation: {name} at {q[i]:+.3f} rad left "
                    f"[{lower[i]:g}, {upper[i]:g}] rad at t = {t:.3f} s "
                    f"({where}: safety.position_limit.{name})",
                    kind="envelope",
                    device=name,
                    t=t,
                )
            if abs(dq[i]) > vmax[i]:
                raise RigFault(
                    f"envelope violation: {name} moving at {dq[i]:+.2f} rad/s exceeds "
                    f"{vmax[i]:g} rad/s at t = {t:.3f} s ({where}: safety.velocity_limit.{name})",
                    kind="envelope",
                    device=name,
                    t=t,
                )

    def _classify(self, exc: BaseException, stage: str, t: float) -> tuple[RigFault, int]:
        if isinstance(exc, RigFault):
            if exc.t is None:
                exc.t = t
            return exc, EXIT_FAULT
        if isinstance(exc, KeyboardInterrupt):
            return (
                RigFault(
                    f"interrupted (Ctrl-C) at t = {t:.3f} s while {stage}",
                    kind="interrupt",
                    device="operator",
                    t=t,
                ),
                EXIT_INTERRUPT,
            )
        if isinstance(exc, QPError):
            return (
                RigFault(
                    f"the torque QP failed at t = {t:.3f} s: {exc}",
                    kind="qp",
                    device="torque QP",
                    t=t,
                ),
                EXIT_FAULT,
            )
        frames = traceback.extract_tb(exc.__traceback__)
        place = f"{frames[-1].filename}:{frames[-1].lineno}" if frames else "unknown place"
        kind = "bus" if isinstance(exc, RigError) else "exception"
        return (
            RigFault(
                f"{type(exc).__name__} at t = {t:.3f} s while {stage} ({place}): {exc}",
                kind=kind,
                device=stage,
                t=t,
            ),
            EXIT_FAULT,
        )

    def _finish(
        self,
        buffer: Any,
        target: Sequence[float],
        dry_run: bool,
        fault: RigFault | None,
        log_path: str | Path | None,
        meta: dict[str, Any] | None,
        zero_failures: tuple[str, ...],
        timing: TimingReport | None = None,
    ) -> tuple[Any, Path | None]:
        config, robot = self.config, self.config.robot
        lower, upper = config.torque_limits()
        info: dict[str, Any] = {
            "source": "rig",
            "robot_urdf": robot.urdf,
            "ee_frame": robot.ee_frame,
            "scenario": f"rig:{robot.name}",
            "dt": config.period,
            "torque_limits": [lower.tolist(), upper.tolist()],
            "rig_config": config.source,
            "target": [float(v) for v in target],
            "kp": list(config.controller.kp),
            "kd": list(config.controller.kd),
            "qp_mode": config.controller.qp_mode,
            "r": config.controller.r,
            "dry_run": dry_run,
            "can_ids": [m.can_id for m in config.motors],
            "fault": None
            if fault is None
            else {"kind": fault.kind, "device": fault.device, "t": fault.t, "message": str(fault)},
            "zero_failures": list(zero_failures),
            "timing": timing.as_dict() if timing is not None else None,
            **(meta or {}),
        }
        rollout = buffer.freeze(info)
        path = Path(log_path) if log_path is not None else None
        if path is not None:
            rollout.save(path)
        return rollout, path


# ------------------------------------------------------------------ sessions
def default_channel(interface: str) -> str:
    """The channel used when ``--bus`` differs from the config's and no ``--channel`` is given.

    ``udp_multicast``: python-can's default IPv4 group; ``virtual``: ``pa-osc-rig``;
    ``socketcan``: ``can0``.
    """
    if interface == "udp_multicast":
        return "239.74.163.2"  # python-can's UdpMulticastBus.DEFAULT_GROUP_IPv4
    if interface == "virtual":
        return "pa-osc-rig"
    return "can0"


@dataclass
class RigSession:
    """A runner wired to its bus, encoders and clock (and the twin when emulating).

    Use as a context manager; :meth:`close` stops the twin and shuts the buses down.
    """

    config: RigConfig
    runner: RigRunner
    clock: Clock
    bus: VescBus
    encoders: EncoderSource
    twin: Any = None
    twin_bus: Any = None
    channel: str = ""

    def close(self) -> None:
        """Stop the twin's thread, close the encoders and shut the buses down."""
        if self.twin is not None:
            self.twin.stop()
        self.encoders.close()
        self.bus.close()
        if self.twin_bus is not None:
            self.twin_bus.shutdown()

    def __enter__(self) -> RigSession:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_session(
    config: RigConfig,
    *,
    emulate: bool = False,
    stepped: bool = False,
    interface: str | None = None,
    channel: str | None = None,
    q0: Sequence[float] | None = None,
    emulator: EmulatorSpec | None = None,
    remote_emulator: bool = False,
    out: Callable[[str], None] | None = None,
) -> RigSession:
    """Open the bus and encoders of a rig, or of its emulated twin.

    Args:
        config: the rig config.
        emulate: run against the twin (emulated VESCs on the bus, emulated encoders).
        stepped: with ``emulate``, lock-step the twin with the loop (simulated time).
        interface: python-can interface; default ``virtual`` when emulating, else the
            config's ``bus.interface``.
        channel: bus channel; default a fresh virtual channel when emulating, else the
            config's ``bus.channel``.
        q0: the twin's initial joint angles [rad] (default the config's ``emulator.q0``).
        emulator: the twin's physics/timing (default the config's).
        remote_emulator: the twin runs in another process (``pa-osc rig emulate``) on this
            bus; read its encoders from its ``EMU_ENCODER`` frames instead of SPI.
    """
    if stepped and not emulate:
        raise RigError("stepped (lock-step) mode runs against the emulated rig only; add --emulate")
    if emulate and remote_emulator:
        raise RigError("--emulate runs the twin in this process; drop --remote-emulator")
    if interface is not None and channel is None and interface != config.bus.interface:
        channel = default_channel(interface)
    if remote_emulator:
        clock_r = WallClock()
        raw = open_bus(
            interface or config.bus.interface, channel or config.bus.channel, config.bus.bitrate
        )
        bus_r = VescBus(raw, config.motors, clock_r)
        bus_encoders = BusEncoders(bus_r, [j.encoder.channel for j in config.joints])
        runner = RigRunner(config, bus_r, bus_encoders, clock_r, out=out)
        return RigSession(config, runner, clock_r, bus_r, bus_encoders, channel=channel or "")
    if not emulate:
        sources = {j.encoder.source for j in config.joints}
        if sources != {"spi"}:
            raise RigError(
                f"{config.source}: encoder source(s) {sorted(sources - {'spi'})} need the emulated "
                "rig; run with --emulate or set every encoder's source to spi"
            )
        clock: Clock = WallClock()
        raw = open_bus(
            interface or config.bus.interface, channel or config.bus.channel, config.bus.bitrate
        )
        bus = VescBus(raw, config.motors, clock)
        try:
            encoders: EncoderSource = SpiAS5047D(
                [j.encoder.channel for j in config.joints],
                bus=config.spi_bus,
                speed_hz=config.spi_speed_hz,
                clock=clock.now,
            )
        except BaseException:
            bus.close()
            raise
        runner = RigRunner(config, bus, encoders, clock, out=out)
        return RigSession(config, runner, clock, bus, encoders, channel=channel or "")
    from pa_osc.hardware.emulator import RigTwin

    interface = interface or "virtual"
    channel = channel or f"pa-osc-rig-{uuid.uuid4().hex[:12]}"
    twin_raw = open_bus(interface, channel)
    host_raw = open_bus(interface, channel)
    wall = None if stepped else WallClock()
    twin = RigTwin(
        config,
        twin_raw,
        emulator=emulator,
        q0=None if q0 is None else np.asarray(q0, float),
        t0=0.0 if wall is None else wall.now(),
    )
    if wall is None:
        clock = SteppedClock(advance=twin.advance_to)
    else:
        clock = wall
        twin.start(wall)
    bus = VescBus(host_raw, config.motors, clock)
    encoders = EmulatedEncoders(twin)
    runner = RigRunner(config, bus, encoders, clock, truth=lambda: twin.q.copy(), out=out)
    return RigSession(config, runner, clock, bus, encoders, twin, twin_raw, channel)
