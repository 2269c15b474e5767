"""The safety monitor: the checks of every period, and what each failure is called.

Each period the loop asks, in order: are the encoder samples and VESC STATUS frames
younger than ``staleness_timeout`` (:meth:`SafetyMonitor.check_sensors`)? Are the joint
positions and velocities inside the envelope (:meth:`SafetyMonitor.check_envelope`)? Did
the torque QP solve to finite torques (:meth:`SafetyMonitor.check_control`)? A failure
raises a :class:`~pa_osc.hardware.errors.RigFault` of a named
:class:`~pa_osc.hardware.errors.FaultKind` carrying the device and the evidence.

Whatever else stops a run (an exception, a signal) is turned into a fault by
:func:`classify`, which also gives the exit code: 1 for a fault, 128 + the signal number
for a signal (130 for Ctrl-C).
"""

from __future__ import annotations

import signal
import traceback
from typing import Any

import numpy as np

from pa_osc.config.rig import RigConfig
from pa_osc.errors import QPError
from pa_osc.hardware.encoders import EncoderSource
from pa_osc.hardware.errors import FaultKind, RigError, RigFault
from pa_osc.hardware.timing import MissedDeadline
from pa_osc.hardware.transport import VescBus
from pa_osc.signals import StopSignal

__all__ = [
    "EXIT_FAULT",
    "EXIT_INTERRUPT",
    "EXIT_OK",
    "SafetyMonitor",
    "classify",
]

EXIT_OK = 0
EXIT_FAULT = 1
EXIT_INTERRUPT = 128 + signal.SIGINT  # 130, as a shell reports Ctrl-C


def _signal_label(signum: int) -> str:
    name = signal.Signals(signum).name
    return f"{name} (Ctrl-C)" if signum == signal.SIGINT else name


class SafetyMonitor:
    """The per-period checks of one rig.

    Args:
        config: the rig config (limits, staleness timeout, names).
        bus: the VESC bus whose STATUS times are checked.
        encoders: the encoder source, for its names and its hint when a sample is stale.
    """

    def __init__(self, config: RigConfig, bus: VescBus, encoders: EncoderSource) -> None:
        self.config = config
        self.bus = bus
        self.encoders = encoders
        self.timeout = config.staleness_timeout
        self.lower = np.array(config.safety.position_lower)
        self.upper = np.array(config.safety.position_upper)
        self.vmax = np.array(config.safety.velocity_limit)
        self.names = [j.name for j in config.joints]
        self.where = config.source or "rig config"

    def _stale(self, name: str, heard: str, t: float, fix: str, evidence: dict[str, Any]) -> None:
        raise RigFault(
            f"{name} is silent: {heard} at t = {t:.3f} s (staleness_timeout "
            f"{self.timeout * 1e3:.1f} ms); {fix}",
            kind=FaultKind.STALE,
            device=name,
            t=t,
            evidence={"timeout": self.timeout, **evidence},
        )

    def check_sensors(
        self, ages: np.ndarray, now: float, t0: float, t: float, start: MissedDeadline
    ) -> None:
        """Refuse a stale encoder sample or a VESC silent for longer than the timeout.

        Args:
            ages: age of each encoder sample in [s].
            now: the clock time [s]; ``t0`` the run's start on it; ``t`` the run time [s].
            start: how late this step started; when the loop itself woke late, the
                message says so, since then the process was starved, not the device.
        """
        late = ""
        if start.late_by > 0.5 * self.timeout:
            late = (
                f"; the loop itself was late: {start.describe()}, so the process was not "
                "scheduled in time (CPU load?) rather than the device being silent"
            )
        timing = {"step": start.step, "deadline": start.deadline, "late_by": start.late_by}
        for i, age in enumerate(ages):
            if age > self.timeout:
                name = self.config.encoder_name(i, self.encoders.source)
                heard = (
                    f"its newest sample is {age * 1e3:.1f} ms old"
                    if np.isfinite(age)
                    else "no sample has arrived"
                )
                evidence = {"age": float(age), "channel": i, **timing}
                self._stale(name, heard, t, self.encoders.hint + late, evidence)
        for motor in self.config.motors:
            state = self.bus.state[motor.can_id]
            last = state.t_status if state.t_status is not None else t0
            if now - last > self.timeout:
                name = self.config.motor_name(motor)
                heard = (
                    f"last STATUS {(now - last) * 1e3:.1f} ms ago"
                    if state.t_status is not None
                    else "no STATUS since the start"
                )
                fix = (
                    "check its power, CAN wiring and that STATUS broadcasting is enabled in "
                    "VESC Tool" + late
                )
                evidence = {"age": now - last, "can_id": motor.can_id, **timing}
                self._stale(name, heard, t, fix, evidence)

    def check_envelope(self, q: np.ndarray, dq: np.ndarray, t: float) -> None:
        """Refuse a joint outside its position limits or faster than its velocity limit.

        Args:
            q: joint angles [rad]; ``dq`` velocities [rad/s]; ``t`` run time [s].
        """
        for i, name in enumerate(self.names):
            lo, hi = float(self.lower[i]), float(self.upper[i])
            if not lo <= q[i] <= hi:
                raise RigFault(
                    f"envelope violation: {name} at {q[i]:+.3f} rad left [{lo:g}, {hi:g}] rad "
                    f"at t = {t:.3f} s ({self.where}: safety.position_limit.{name})",
                    kind=FaultKind.ENVELOPE,
                    device=name,
                    t=t,
                    evidence={"q": float(q[i]), "lower": lo, "upper": hi},
                )
            if abs(dq[i]) > self.vmax[i]:
                raise RigFault(
                    f"envelope violation: {name} moving at {dq[i]:+.2f} rad/s exceeds "
                    f"{self.vmax[i]:g} rad/s at t = {t:.3f} s "
                    f"({self.where}: safety.velocity_limit.{name})",
                    kind=FaultKind.ENVELOPE,
                    device=name,
                    t=t,
                    evidence={"dq": float(dq[i]), "limit": float(self.vmax[i])},
                )

    def check_control(self, step: Any, t: float) -> None:
        """Refuse a QP that did not solve, or torques that are not finite.

        Args:
            step: the controller's :class:`~pa_osc.core.controller.ControlStep`.
            t: run time [s].
        """
        qp = step.qp
        evidence = {"status": str(qp.status), "iterations": int(qp.iterations)}
        if qp.status_code != 0:
            raise RigFault(
                f"the torque QP did not solve at t = {t:.3f} s (status {qp.status}, "
                f"{qp.iterations} iterations)",
                kind=FaultKind.QP,
                device="torque QP",
                t=t,
                evidence=evidence,
            )
        if not np.all(np.isfinite(step.u)):
            raise RigFault(
                f"the controller returned non-finite torques {step.u} at t = {t:.3f} s "
                f"(σ_min(J) = {step.sigma_min:.3g}); check the encoder readings",
                kind=FaultKind.QP,
                device="torque QP",
                t=t,
                evidence={**evidence, "u": [float(v) for v in step.u]},
            )


def classify(exc: BaseException, stage: str, t: float) -> tuple[RigFault, int]:
    """The fault and exit code for whatever ended a run at run time ``t`` [s].

    Args:
        exc: the exception that left the loop (a :class:`RigFault` is kept as it is).
        stage: what the loop was doing (e.g. ``"computing the control (PD law + QP)"``).
        t: run time [s].
    """
    if isinstance(exc, RigFault):
        if exc.t is None:
            exc.t = t
        exc.evidence.setdefault("stage", stage)
        return exc, EXIT_FAULT
    if isinstance(exc, KeyboardInterrupt):
        signum = exc.signum if isinstance(exc, StopSignal) else int(signal.SIGINT)
        label = _signal_label(signum)
        fault = RigFault(
            f"interrupted by {label} at t = {t:.3f} s while {stage}",
            kind=FaultKind.SIGNAL,
            device="operator" if signum == signal.SIGINT else "system",
            t=t,
            evidence={"signal": signal.Signals(signum).name, "signum": signum, "stage": stage},
        )
        return fault, 128 + signum
    if isinstance(exc, QPError):
        fault = RigFault(
            f"the torque QP failed at t = {t:.3f} s: {exc}",
            kind=FaultKind.QP,
            device="torque QP",
            t=t,
            evidence={"status": str(getattr(exc, "status", "")), "stage": stage},
        )
        return fault, EXIT_FAULT
    frames = traceback.extract_tb(exc.__traceback__)
    where = {"file": frames[-1].filename, "line": frames[-1].lineno} if frames else {}
    place = f"{where['file']}:{where['line']}" if where else "unknown place"
    fault = RigFault(
        f"{type(exc).__name__} at t = {t:.3f} s while {stage} ({place}): {exc}",
        kind=FaultKind.BUS if isinstance(exc, RigError) else FaultKind.EXCEPTION,
        device=stage,
        t=t,
        evidence={"type": type(exc).__name__, "stage": stage, **where},
    )
    return fault, EXIT_FAULT
