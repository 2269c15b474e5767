"""Joint-space ↔ device-space mapping: counts ↔ angles, torques ↔ currents, velocity estimate.

Conventions (one place, used by the runner and the emulated rig alike):

* Encoder: ``q = direction · 2π (c − zero_offset) / counts_per_turn`` [rad], where ``c`` is
  the count tracked over several turns. A raw reading is one turn only (0 ≤ raw <
  counts_per_turn); :class:`TurnTracker` unwraps it by assuming the joint moved less than
  half a turn between two readings (at 500 Hz: less than 1570 rad/s). The first reading is
  placed in the turn that puts the joint angle in (−π, π].
* Motor (ros2_control's simple transmission with an explicit sign):
  ``τ_joint = direction · reduction · k_t · I`` [N·m] for motor current ``I`` [A], and
  ``θ_motor = direction · reduction · q`` [rad].
* Joint velocity: a backward difference of consecutive unwrapped angles over their sample
  timestamps, through a first-order low-pass with cutoff ``f_c`` [Hz] (discretised exactly:
  ``α = 1 − exp(−2π f_c Δt)``, ``v ← v + α (Δq/Δt − v)``). The low-pass is there because
  one 14-bit count (0.38 mrad) over a 2 ms period is a 0.19 rad/s step; at 40 Hz it adds
  about 4 ms of lag.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from pa_osc.config.rig import EncoderSpec, MotorSpec

__all__ = [
    "CurrentCommand",
    "TurnTracker",
    "VelocityFilter",
    "angle_from_counts",
    "counts_from_angle",
    "current_from_torque",
    "erpm_from_joint_velocity",
    "joint_velocity_from_erpm",
    "motor_angle_from_joint",
    "torque_from_current",
]

TWO_PI = 2.0 * math.pi


def angle_from_counts(spec: EncoderSpec, counts: float) -> float:
    """Joint angle in [rad] of an (unwrapped) encoder count."""
    return spec.direction * TWO_PI * (counts - spec.zero_offset) / spec.counts_per_turn


def counts_from_angle(spec: EncoderSpec, angle: float) -> int:
    """The raw one-turn reading (0 ≤ counts < counts_per_turn) an encoder gives at ``angle``.

    Quantizes like the sensor: the count is the floor of the continuous position, so a
    reading is at most one count (2π / counts_per_turn rad) below the true angle.
    """
    continuous = spec.zero_offset + spec.direction * angle * spec.counts_per_turn / TWO_PI
    return math.floor(continuous) % spec.counts_per_turn


def torque_from_current(spec: MotorSpec, current: float) -> float:
    """Joint torque in [N·m] of motor current ``current`` [A]."""
    return spec.direction * spec.reduction * spec.torque_constant * current


def current_from_torque(spec: MotorSpec, torque: float) -> float:
    """Motor current in [A] that gives joint torque ``torque`` [N·m] (not clipped)."""
    return torque / (spec.direction * spec.reduction * spec.torque_constant)


def motor_angle_from_joint(spec: MotorSpec, angle: float) -> float:
    """Motor shaft angle in [rad] at joint angle ``angle`` [rad]."""
    return spec.direction * spec.reduction * angle


def erpm_from_joint_velocity(spec: MotorSpec, velocity: float) -> float:
    """Electrical RPM the VESC reports at joint velocity ``velocity`` [rad/s]."""
    return spec.direction * spec.reduction * velocity * 60.0 / TWO_PI * spec.pole_pairs


def joint_velocity_from_erpm(spec: MotorSpec, erpm: float) -> float:
    """Joint velocity in [rad/s] from the VESC's electrical RPM."""
    return erpm * TWO_PI / 60.0 / spec.pole_pairs / (spec.direction * spec.reduction)


class CurrentCommand:
    """Motor currents for joint torques, clipped at each motor's current limit.

    Args:
        motors: the motors of joints 2..N, in order.
    """

    def __init__(self, motors: Sequence[MotorSpec]) -> None:
        self.motors = tuple(motors)

    def currents(self, torques: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(currents [A], clipped)`` for joint torques [N·m] of the active joints."""
        torques = np.asarray(torques, dtype=float)
        raw = np.array(
            [current_from_torque(m, t) for m, t in zip(self.motors, torques, strict=True)]
        )
        limits = np.array([m.current_limit for m in self.motors])
        clipped = np.abs(raw) > limits
        return np.clip(raw, -limits, limits), clipped

    def torques(self, currents: np.ndarray) -> np.ndarray:
        """Joint torques [N·m] of motor currents [A]."""
        return np.array(
            [torque_from_current(m, i) for m, i in zip(self.motors, currents, strict=True)]
        )


class TurnTracker:
    """Multi-turn tracking of one-turn encoder readings (see the module docstring).

    Args:
        specs: one :class:`EncoderSpec` per joint.
    """

    def __init__(self, specs: Sequence[EncoderSpec]) -> None:
        self.specs = tuple(specs)
        self._cpt = np.array([s.counts_per_turn for s in self.specs], dtype=np.int64)
        self._last_raw: np.ndarray | None = None
        self._unwrapped = np.zeros(len(self.specs), dtype=np.int64)

    def reset(self) -> None:
        """Forget the turn count: the next reading is placed nearest zero again."""
        self._last_raw = None

    def update(self, raw: np.ndarray) -> np.ndarray:
        """Unwrapped counts (int64) of the raw one-turn readings ``raw``."""
        raw = np.asarray(raw, dtype=np.int64) % self._cpt
        if self._last_raw is None:
            unwrapped = raw.copy()
            for i, spec in enumerate(self.specs):
                half = spec.counts_per_turn // 2
                # shift by whole turns so that the angle lies in (−π, π]
                offset = (raw[i] - spec.zero_offset) * spec.direction
                while offset > half:
                    offset -= spec.counts_per_turn
                    unwrapped[i] -= spec.counts_per_turn * spec.direction
                while offset <= -half:
                    offset += spec.counts_per_turn
                    unwrapped[i] += spec.counts_per_turn * spec.direction
        else:
            delta = (raw - self._last_raw + self._cpt // 2) % self._cpt - self._cpt // 2
            unwrapped = self._unwrapped + delta
        self._last_raw = raw
        self._unwrapped = unwrapped
        return unwrapped.copy()

    def angles(self, raw: np.ndarray) -> np.ndarray:
        """Joint angles in [rad] of the raw readings (updates the turn count)."""
        counts = self.update(raw)
        return np.array(
            [angle_from_counts(s, float(c)) for s, c in zip(self.specs, counts, strict=True)]
        )


class VelocityFilter:
    """Joint velocities from successive angles: backward difference + first-order low-pass.

    Args:
        n: number of joints.
        cutoff: low-pass cutoff f_c in [Hz].
    """

    def __init__(self, n: int, cutoff: float) -> None:
        self.n = n
        self.cutoff = float(cutoff)
        self.reset()

    def reset(self) -> None:
        """Start again from zero velocity."""
        self._last_q: np.ndarray | None = None
        self._last_t = 0.0
        self._v = np.zeros(self.n)

    def update(self, t: float, q: np.ndarray) -> np.ndarray:
        """Velocity estimate in [rad/s] after the sample ``q`` [rad] taken at ``t`` [s]."""
        q = np.asarray(q, dtype=float)
        if self._last_q is None:
            self._last_q, self._last_t = q.copy(), t
            return self._v.copy()
        dt = t - self._last_t
        if dt > 0:
            alpha = 1.0 - math.exp(-TWO_PI * self.cutoff * dt)
            self._v = self._v + alpha * ((q - self._last_q) / dt - self._v)
            self._last_q, self._last_t = q.copy(), t
        return self._v.copy()
