"""The pre-flight check: is the target reachable, does every device answer?

* :func:`check_target` refuses a target outside the arm's workspace annulus, and
  :func:`check_duration` a run length that is not a positive number or whose log would
  not fit in memory, before anything is opened.
* :func:`run_check` reads every encoder and pings every motor (PING → PONG, plus a STATUS
  frame, so a VESC with status broadcasting disabled is caught before the run), and checks
  that every joint starts inside the envelope. Nothing is commanded.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from pa_osc.config.rig import RigConfig
from pa_osc.errors import PaOscError
from pa_osc.hardware.clock import Clock
from pa_osc.hardware.encoders import EncoderSource
from pa_osc.hardware.errors import RigError
from pa_osc.hardware.mapping import TurnTracker
from pa_osc.hardware.transport import VescBus

__all__ = ["CheckReport", "check_duration", "check_target", "run_check"]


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

    Args:
        target: the end-effector set-point (x, y) in [m].

    Raises:
        TargetError: naming the target and the annulus.
    """
    from pa_osc.core.tasks import SetPoint, check_reachable

    check_reachable(SetPoint(np.asarray(target, dtype=float)), config.robot.reach(), 0.0)


def check_duration(config: RigConfig, duration: float, *, truth: bool = True) -> int:
    """Refuse a run length that is not positive and finite, or whose log would not fit.

    Args:
        duration: the run length in [s].
        truth: the emulated rig's true angles are logged too.

    Returns:
        The number of control steps.

    Raises:
        RigError: naming the duration and the longest run that fits.
    """
    from pa_osc.hardware.rig_log import MAX_LOG_BYTES, bytes_per_step

    if not (math.isfinite(duration) and duration > 0):
        raise RigError(f"the run's duration must be a positive number of seconds, got {duration}")
    steps = max(1, round(duration / config.period))
    per_step = bytes_per_step(config.n, truth=truth)
    if steps * per_step > MAX_LOG_BYTES:
        longest = MAX_LOG_BYTES // per_step * config.period
        raise RigError(
            f"a {duration:g} s run at {config.loop_rate:g} Hz would need "
            f"{steps * per_step / 2**30:.1f} GiB of log in memory; run at most "
            f"{longest:.0f} s at a time"
        )
    return steps


def _wait_for_answers(
    bus: VescBus, clock: Clock, t_start: float, wait: float, period: float
) -> None:
    """PING every motor and poll until all answered (PONG and STATUS) or ``wait`` [s]."""
    bus.poll()
    bus.ping_all()
    deadline = t_start + wait
    while clock.now() < deadline:
        clock.wait_until(min(deadline, clock.now() + period))
        bus.poll()
        if all(
            s.t_pong is not None
            and s.t_pong >= t_start
            and s.t_status is not None
            and s.t_status >= t_start
            for s in bus.state.values()
        ):
            return


def _check_encoders(
    config: RigConfig, encoders: EncoderSource, clock: Clock
) -> tuple[list[str], list[str]]:
    lines: list[str] = []
    problems: list[str] = []
    try:
        reading = encoders.read()
    except PaOscError as exc:
        return lines, [f"encoders: {exc}"]
    now = clock.now()
    angles = TurnTracker([j.encoder for j in config.joints]).angles(reading.counts)
    for i, joint in enumerate(config.joints):
        name = config.encoder_name(i, encoders.source)
        age = now - float(reading.stamps[i])
        lines.append(
            f"{name}: raw {int(reading.counts[i])} counts → {angles[i]:+.4f} rad "
            f"(sample age {age * 1e3:.2f} ms)"
        )
        if age > config.staleness_timeout:
            problems.append(f"{name}: sample is {age:.3f} s old (stale)")
        lo, hi = config.safety.position_lower[i], config.safety.position_upper[i]
        if not lo <= angles[i] <= hi:
            problems.append(
                f"{name}: {joint.name} at {angles[i]:+.3f} rad is outside the envelope "
                f"[{lo:g}, {hi:g}] rad; move it in before running"
            )
    return lines, problems


def run_check(
    config: RigConfig,
    bus: VescBus,
    encoders: EncoderSource,
    clock: Clock,
    timeout: float | None = None,
) -> CheckReport:
    """Read every encoder and ping every motor (PING → PONG, plus a STATUS frame).

    Args:
        config: the rig config.
        bus: the VESC motors on their CAN bus.
        encoders: the encoder source, one channel per joint.
        clock: the loop's clock.
        timeout: how long to wait for the answers in [s] (default 1 s, or the staleness
            timeout if longer); the check ends as soon as all have answered.
    """
    wait = timeout if timeout is not None else max(1.0, config.staleness_timeout)
    t_start = clock.now()
    _wait_for_answers(bus, clock, t_start, wait, config.period)
    lines, problems = _check_encoders(config, encoders, clock)
    for motor in config.motors:
        name = config.motor_name(motor)
        state = bus.state[motor.can_id]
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
