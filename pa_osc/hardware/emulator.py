"""The emulated rig: a twin of the PA² rig that answers on the CAN bus as its VESCs do.

:class:`RigTwin` runs the true plant (:class:`pa_osc.simulation.Plant`, ABA + RK4, with
viscous + Coulomb joint friction) and plays one VESC node per motor. The true plant is the
rig config's ``emulator.plant`` when given (a robot config with other link parameters
than the controller's model, :attr:`~pa_osc.config.rig.RigConfig.twin_robot`), else the
robot itself; :meth:`RigTwin.truth_meta` is what the twin's logs record of it.

* ``SET_CURRENT`` → after ``command_latency`` the joint torque becomes
  ``k_t · I · direction · reduction`` with ``I`` clipped at the motor's current limit; with
  no command for ``command_timeout`` the node releases the motor (VESC app timeout);
* ``PING`` → ``PONG`` to the sender;
* every ``status_period``: ``STATUS`` (ERPM, current, duty); every tenth period also
  ``STATUS_4`` (temperatures, input current, PID position), which the loop does not need
  at full rate.

The encoders are emulated too: :meth:`RigTwin.encoder_sample` is the plant's angle
``encoder_latency`` ago, quantized to the encoder's counts (14 bit on the paper's rig) and
stamped with the time it was taken; :class:`pa_osc.hardware.encoders.EmulatedEncoders`
reads it.

Two ways to run it: lock-step (the runner's :class:`~pa_osc.hardware.clock.SteppedClock`
calls :meth:`RigTwin.advance_to` each period; deterministic, faster than real time) or
free-running in a thread against the wall clock (:meth:`RigTwin.start`).

Fault injection for tests: :meth:`RigTwin.silence` makes a motor node, the encoders or
everything stop answering from a given time on.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from pa_osc.config.rig import EmulatorSpec, MotorSpec, RigConfig
from pa_osc.hardware import vesc
from pa_osc.hardware.clock import Clock
from pa_osc.hardware.errors import RigError
from pa_osc.hardware.mapping import (
    counts_from_angle,
    erpm_from_joint_velocity,
    motor_angle_from_joint,
    torque_from_current,
)
from pa_osc.simulation import Friction, Plant

__all__ = ["ReceivedCommand", "RigTwin"]

_EPS = 1e-9

STATUS4_EVERY = 10
"""STATUS_4 (temperatures, input current, PID position) goes out every 10th STATUS."""

REST_ROUNDS = 500
"""An arm at rest jumps over a stretch of time sending at most this many STATUS rounds
(the newest; 1 s at the PA² twin's 2 ms status period)."""


@dataclass(frozen=True)
class ReceivedCommand:
    """A SET_CURRENT frame as the twin's bus saw it: time [s], controller id, current [A]."""

    t: float
    can_id: int
    current: float


class _Node:
    def __init__(self, motor: MotorSpec, joint: int) -> None:
        self.motor = motor
        self.joint = joint
        self.current = 0.0
        self.pending: deque[tuple[float, float]] = deque()
        self.t_command = 0.0
        self.silent_from = math.inf


class RigTwin:
    """The emulated rig (see the module docstring).

    Args:
        config: the rig config (robot, motors, encoders, emulator section).
        bus: a python-can bus on which the twin plays the VESC nodes.
        emulator: physics and timing; default ``config.emulator``.
        q0: initial joint angles in [rad]; default ``emulator.q0``.
        t0: initial time in [s].
        publish_encoders: also send the encoder samples on the bus as ``EMU_ENCODER``
            frames every status period (for a runner in another process).
    """

    def __init__(
        self,
        config: RigConfig,
        bus: Any,
        *,
        emulator: EmulatorSpec | None = None,
        q0: np.ndarray | None = None,
        t0: float = 0.0,
        publish_encoders: bool = False,
    ) -> None:
        self.config = config
        self.publish_encoders = publish_encoders
        self.spec = emulator or config.emulator
        self.bus = bus
        friction = Friction(
            viscous=self.spec.viscous,
            coulomb=self.spec.coulomb,
            smoothing=self.spec.friction_smoothing,
        )
        self.plant = Plant(config.twin_robot, friction)
        start = q0 if q0 is not None else (self.spec.q0 or np.zeros(config.n))
        self.q = np.array(start, dtype=float)
        if self.q.shape != (config.n,):
            raise RigError(
                f"the twin's q0 needs {config.n} joint angles [rad], got shape {self.q.shape}"
            )
        self.dq = np.zeros(config.n)
        self.t = float(t0)
        self.nodes = {
            j.motor.can_id: _Node(j.motor, i)
            for i, j in enumerate(config.joints)
            if j.motor is not None
        }
        self.received: deque[ReceivedCommand] = deque(maxlen=200_000)
        self._encoder_specs = [j.encoder for j in config.joints]
        self._history: deque[tuple[float, np.ndarray]] = deque()
        self._history.append((self.t, self.q.copy()))
        self._sample_q = (self.q.copy(), self.t)
        self._status_count = 0
        self._encoders_silent_from = math.inf
        self._next_status = self.t
        self._lock = threading.RLock()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._clock: Clock | None = None

    # ------------------------------------------------------------------ faults
    def silence(self, target: str | int = "all", at: float | None = None) -> None:
        """Stop answering from time ``at`` [s] (default now).

        Args:
            target: a VESC CAN id, ``"encoders"`` or ``"all"``.

        Raises:
            RigError: ``target`` is neither a CAN id of this rig nor a group name.
        """
        if target not in ("all", "encoders") and target not in self.nodes:
            raise RigError(
                f"cannot silence {target!r}: the emulated rig has VESC CAN ids "
                f"{', '.join(str(i) for i in self.nodes)}; give one of them, 'encoders' or 'all'"
            )
        when = self.t if at is None else float(at)
        with self._lock:
            if target in ("all", "encoders"):
                self._encoders_silent_from = when
            for can_id, node in self.nodes.items():
                if target == "all" or target == can_id:
                    node.silent_from = when

    def truth_meta(self) -> dict[str, Any]:
        """What the twin really is, for the log's metadata (key ``twin``; JSON-ready).

        ``robot``: the true plant as a robot config mapping with the twin's friction
        (None for a URDF plant); ``links``: each link's mass [kg], COM (``com`` along the
        link, ``com_y`` beside it) [m]
        and inertia about the COM [kg·m²], read from the Pinocchio model, and its length
        [m] (joint to joint, the last to the tip); ``friction``:
        the twin's viscous [N·m·s/rad], Coulomb [N·m] and smoothing [rad/s] per joint;
        ``plant``: where the true plant came from.
        """
        robot = self.plant.robot
        friction = {
            "viscous": list(self.spec.viscous),
            "coulomb": list(self.spec.coulomb),
            "smoothing": self.spec.friction_smoothing,
        }
        config = robot.config
        mapping = None
        if config is not None:
            mapping = {**config.to_mapping(), "friction": self.spec.friction.to_mapping()}
        links = [
            {
                "mass": float(inertia.mass),
                "com": float(inertia.lever[0]),
                "com_y": float(inertia.lever[1]),
                "inertia": float(inertia.inertia[2, 2]),
                "length": float(length),
            }
            for inertia, length in zip(robot.model.inertias[1:], robot.link_lengths(), strict=True)
        ]
        return {
            "twin": {
                "plant": robot.source or robot.name,
                "differs_from_model": self.config.plant is not None,
                "robot": mapping,
                "links": links,
                "friction": friction,
            }
        }

    # ---------------------------------------------------------------- sampling
    def _quantize(self, q: np.ndarray) -> np.ndarray:
        return np.array(
            [counts_from_angle(s, float(a)) for s, a in zip(self._encoder_specs, q, strict=True)],
            dtype=np.int64,
        )

    def encoder_sample(self) -> tuple[np.ndarray, float]:
        """``(raw counts, stamp [s])``: the angle ``encoder_latency`` ago, quantized."""
        with self._lock:
            q, stamp = self._sample_q
            return self._quantize(q), stamp

    def ee_position(self) -> np.ndarray:
        """The true end-effector position in [m] (not what the encoders say)."""
        with self._lock:
            return self.plant.robot.ee_position(self.q)

    def motor_currents(self) -> np.ndarray:
        """Currents [A] the nodes apply now, joints 2..N."""
        with self._lock:
            return np.array([node.current for node in self.nodes.values()])

    # --------------------------------------------------------------------- bus
    def _send(self, frame: vesc.Frame) -> None:
        self.bus.send(vesc.to_message(frame))

    def _arrival(self, message: Any) -> float:
        """When ``message`` reached the twin, on the twin's time axis [s].

        Lock-step: the twin's own time (the loop sent it during the period that ends
        now). Free-running (:meth:`start`): the bus's receive stamp (``time.time()``
        seconds) mapped to the clock, so a command the loop sent while the twin was
        still integrating an earlier stretch acts at the time it was sent, not at the
        twin's older time (which would apply it before it was sent) nor at the end of
        that stretch.
        """
        clock = self._clock
        stamp = getattr(message, "timestamp", None)
        if clock is None or not stamp:
            return self.t
        return max(self.t, clock.now() - (time.time() - float(stamp)))

    def service_bus(self) -> None:
        """Handle every frame waiting on the bus, each at the time it arrived."""
        with self._lock:
            while True:
                message = self.bus.recv(timeout=0.0)
                if message is None:
                    return
                frame = vesc.from_message(message)
                if frame is None:
                    continue
                try:
                    value = vesc.decode(frame)
                except Exception:
                    continue
                node = self.nodes.get(frame.controller_id)
                if node is None:
                    continue
                if isinstance(value, vesc.SetCurrent):
                    arrived = self._arrival(message)
                    self.received.append(
                        ReceivedCommand(arrived, frame.controller_id, value.current)
                    )
                    if arrived >= node.silent_from:
                        continue
                    limit = node.motor.current_limit
                    current = min(max(value.current, -limit), limit)
                    node.pending.append((arrived + self.spec.command_latency, current))
                    node.t_command = arrived
                elif isinstance(value, vesc.Ping) and self.t < node.silent_from:
                    self._send(vesc.encode_pong(value.sender_id, frame.controller_id, hw_type=0))

    def _broadcast_status(self) -> None:
        if self.publish_encoders and self.t < self._encoders_silent_from:
            q, stamp = self._sample_q
            for spec, counts in zip(self._encoder_specs, self._quantize(q), strict=True):
                self._send(vesc.encode_emu_encoder(spec.channel, int(counts), self.t - stamp))
        for node in self.nodes.values():
            if self.t >= node.silent_from:
                continue
            motor, j = node.motor, node.joint
            erpm = erpm_from_joint_velocity(motor, float(self.dq[j]))
            omega = motor.direction * motor.reduction * float(self.dq[j])
            duty = max(-0.95, min(0.95, omega * motor.torque_constant / self.spec.bus_voltage))
            angle = math.degrees(motor_angle_from_joint(motor, float(self.q[j]))) % 360.0
            self._send(vesc.encode_status(motor.can_id, erpm, node.current, duty))
            if self._status_count % STATUS4_EVERY == 0:
                self._send(
                    vesc.encode_status4(motor.can_id, 30.0, 30.0, node.current * abs(duty), angle)
                )
        self._status_count += 1

    # ----------------------------------------------------------------- physics
    def _torques(self) -> np.ndarray:
        u = np.zeros(self.config.n - 1)
        for node in self.nodes.values():
            while node.pending and node.pending[0][0] <= self.t + _EPS:
                node.current = node.pending.popleft()[1]
            if self.t - node.t_command > self.spec.command_timeout:
                node.current = 0.0
            u[node.joint - 1] = torque_from_current(node.motor, node.current)
        return u

    def _at_rest(self) -> bool:
        """Nothing can move: zero velocity, zero current, no command pending, no silence
        scheduled (so a stretch of time changes nothing but the clock)."""
        return (
            not np.any(self.dq)
            and math.isinf(self._encoders_silent_from)
            and all(
                node.current == 0.0 and not node.pending and math.isinf(node.silent_from)
                for node in self.nodes.values()
            )
        )

    def _rest_until(self, t_end: float) -> None:
        """Jump an arm at rest to ``t_end``: exact (with no velocity and no torque the
        plant stays where it is; friction is zero at zero velocity), and free, so a twin
        thread starved while the host computed (a preflight's model runs) is at once on
        time instead of integrating the lost stretch slower than real time. The newest
        samples and the STATUS rounds are the device's, each at its time (of a long
        stretch only the last :data:`REST_ROUNDS`, as a bus would drop a backlog)."""
        period = self.spec.status_period
        rounds = max(0, math.floor((t_end - self._next_status) / period + _EPS) + 1)
        if rounds > REST_ROUNDS:
            self._next_status += period * (rounds - REST_ROUNDS)
        while self._next_status <= t_end + _EPS:
            self._rest_at(self._next_status)
            self._broadcast_status()
            self._next_status += period
        self._rest_at(t_end)

    def _rest_at(self, t: float) -> None:
        self.t = float(t)
        self._history.clear()
        self._history.append((self.t, self.q.copy()))
        self._sample_q = (self.q.copy(), self.t - self.spec.encoder_latency)

    def advance_to(self, t_end: float) -> None:
        """Integrate the plant and play the bus up to time ``t_end`` [s]."""
        with self._lock:
            self.service_bus()
            if self._at_rest() and t_end - self.t > self.spec.physics_dt:
                self._rest_until(t_end)
                return
            dt = self.spec.physics_dt
            latency = self.spec.encoder_latency
            while self.t < t_end - _EPS:
                h = min(dt, t_end - self.t)
                u = self._torques()
                self.q, self.dq = self.plant.step(self.q, self.dq, u, h)
                self.t += h
                self._history.append((self.t, self.q.copy()))
                while len(self._history) > 1 and self._history[1][0] <= self.t - latency + _EPS:
                    self._history.popleft()
                if self.t < self._encoders_silent_from:
                    stamp, q_old = self._history[0]
                    if stamp <= self.t - latency + _EPS:
                        self._sample_q = (q_old, stamp)
                if self.t >= self._next_status - _EPS:
                    self._broadcast_status()
                    self._next_status += self.spec.status_period

    # --------------------------------------------------------------- threaded
    def start(self, clock: Clock) -> None:
        """Run free against ``clock`` (wall time) in a daemon thread until :meth:`stop`."""
        if self._thread is not None:
            return
        self._stop.clear()
        self._clock = clock

        def loop() -> None:
            while not self._stop.is_set():
                self.advance_to(clock.now())
                self._stop.wait(self.spec.physics_dt)

        self._thread = threading.Thread(target=loop, name="pa-osc-rig-twin", daemon=True)
        self._thread.start()

    def thread_ids(self) -> tuple[int, ...]:
        """The native id of the sampling thread started by :meth:`start` (empty if none)."""
        thread = self._thread
        if thread is None or thread.native_id is None:
            return ()
        return (thread.native_id,)

    def stop(self) -> None:
        """Stop the thread started by :meth:`start` (bounded wait)."""
        if self._thread is None:
            return
        self._stop.set()
        self._thread.join(timeout=5.0)
        self._thread = None
        self._clock = None
