"""The true plant: the original dynamics M q̈ + C q̇ = B u − τ_f, never the projected one."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pa_osc.config.robot import Robot
from pa_osc.errors import ConfigError

__all__ = ["Friction", "Plant"]

_TWO = np.array(2.0)


@dataclass(frozen=True)
class Friction:
    """Joint friction τ_f = b q̇ + c tanh(q̇ / v_s), on every joint (the passive one too).

    Attributes:
        viscous: b per joint in [N·m·s/rad] (one number or N).
        coulomb: c per joint in [N·m] (one number or N).
        smoothing: v_s in [rad/s]; the Coulomb term is smoothed below this speed so
            that a fixed-step integrator stays stable.
    """

    viscous: float | tuple[float, ...] = 0.0
    coulomb: float | tuple[float, ...] = 0.0
    smoothing: float = 1e-3

    def __post_init__(self) -> None:
        for name in ("viscous", "coulomb"):
            values = np.atleast_1d(np.asarray(getattr(self, name), dtype=float))
            if np.any(values < 0) or not np.all(np.isfinite(values)):
                raise ConfigError(f"friction {name} must be finite and ≥ 0, got {values}")
        if not self.smoothing > 0:
            raise ConfigError(f"friction smoothing must be > 0 [rad/s], got {self.smoothing}")

    def is_zero(self) -> bool:
        """True when both coefficients are zero everywhere."""
        return not (np.any(np.asarray(self.viscous)) or np.any(np.asarray(self.coulomb)))

    def torque(self, dq: np.ndarray) -> np.ndarray:
        """Friction torque in [N·m] opposing the joint velocities ``dq`` [rad/s]."""
        viscous = np.asarray(self.viscous, dtype=float)
        coulomb = np.asarray(self.coulomb, dtype=float)
        return viscous * dq + coulomb * np.tanh(dq / self.smoothing)


class Plant:
    """Forward dynamics of a robot (ABA) with zero-order-hold input and fixed-step RK4.

    Args:
        robot: the arm being simulated (may differ from the controller's model).
        friction: joint friction, or None for none.
    """

    def __init__(self, robot: Robot, friction: Friction | None = None) -> None:
        self.robot = robot
        self.friction = None if friction is None or friction.is_zero() else friction
        self._data = robot.model.createData()

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) of the true plant in [kg·m²], (N, N): ``pinocchio.crba`` on the plant's own
        data (the one its RK4 stages use, so that a period touches one Pinocchio data)."""
        return pin.crba(self.robot.model, self._data, q)

    def balance(self, q: np.ndarray, dq: np.ndarray) -> tuple[float, float, float]:
        """(p1, E, Σⱼ|M₁ⱼ q̇ⱼ|) at (q, q̇): the momentum A q̇ [kg·m²/s], the kinetic energy
        ½ q̇ᵀ M q̇ [J] and p1's rounding scale, from one :meth:`mass_matrix` (written out
        on floats for a PA²)."""
        mass = self.mass_matrix(q)
        if self.robot.n == 3:
            (m00, m01, m02), (_, m11, m12), (_, _, m22) = mass.tolist()
            v0, v1, v2 = dq.tolist()
            r0, r1, r2 = m00 * v0, m01 * v1, m02 * v2
            energy = 0.5 * (
                m00 * v0 * v0 + m11 * v1 * v1 + m22 * v2 * v2
                + 2.0 * (m01 * v0 * v1 + m02 * v0 * v2 + m12 * v1 * v2)
            )  # fmt: skip
            return r0 + r1 + r2, energy, abs(r0) + abs(r1) + abs(r2)
        row = (mass[0] * dq).tolist()
        return sum(row), 0.5 * dq.dot(mass.dot(dq)).item(), sum(map(abs, row))

    def acceleration(self, q: np.ndarray, dq: np.ndarray, u: np.ndarray) -> np.ndarray:
        """q̈ in [rad/s²] under motor torques ``u`` [N·m] (length N−1)."""
        return self._aba(q, dq, self._input(u))

    def _input(self, u: np.ndarray) -> np.ndarray:
        """B u: the generalized force of the motors, joint 1 unactuated (a fresh array)."""
        tau = np.zeros(self.robot.n)
        tau[1:] = u
        return tau

    def _aba(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        if self.friction is not None:
            tau = tau - self.friction.torque(dq)
        return pin.aba(self.robot.model, self._data, q, dq, tau)

    def step(
        self, q: np.ndarray, dq: np.ndarray, u: np.ndarray, dt: float, substeps: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        """Advance (q, q̇) by ``dt`` [s] holding ``u``, with ``substeps`` RK4 steps.

        B u is formed once (u is held over the period); without friction each stage
        is one ``pinocchio.aba`` call on it. The step sizes are 0-d arrays: numpy
        multiplies an array by a 0-d array faster than by a Python number, with the
        same IEEE product.
        """
        q, dq, _, _ = self.integrate(q, dq, u, dt, substeps)
        return q, dq

    def integrate(
        self, q: np.ndarray, dq: np.ndarray, u: np.ndarray, dt: float, substeps: int = 1
    ) -> tuple[np.ndarray, np.ndarray, float, float]:
        """:meth:`step`, and what friction took over the period.

        Returns:
            (q, q̇, impulse, dissipated): the state after ``dt`` [s]; ∫ τ_f,1 dt
            [N·m·s], the friction impulse on the passive joint (p1 changes by minus
            it); ∫ q̇ᵀ τ_f dt [J], the energy friction dissipated. Both are RK4
            quadratures on the stages the state was advanced with, 0 without friction.
        """
        h = dt / substeps
        tau = self._input(u)
        if self.friction is None and self.robot.n == 3:
            q, dq = self._integrate_pa2(q, dq, tau, h, substeps)
            return q, dq, 0.0, 0.0
        full, half, sixth = np.array(h), np.array(0.5 * h), np.array(h / 6.0)
        two = _TWO
        if self.friction is None:
            model, data, aba = self.robot.model, self._data, pin.aba
            for _ in range(substeps):
                k1q, k1v = dq, aba(model, data, q, dq, tau)
                k2q = dq + half * k1v
                k2v = aba(model, data, q + half * k1q, k2q, tau)
                k3q = dq + half * k2v
                k3v = aba(model, data, q + half * k2q, k3q, tau)
                k4q = dq + full * k3v
                k4v = aba(model, data, q + full * k3q, k4q, tau)
                q = q + sixth * (k1q + two * k2q + two * k3q + k4q)
                dq = dq + sixth * (k1v + two * k2v + two * k3v + k4v)
            return q, dq, 0.0, 0.0
        return self._integrate_with_friction(self.friction, q, dq, tau, h, substeps)

    def _integrate_pa2(
        self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray, h: float, substeps: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """RK4 of :meth:`integrate` for a PA² without friction, the stages on floats.

        The same stages and weights as the general loop; only the combinations of
        3-vectors are written out (at N = 3 a numpy operation costs more than its
        arithmetic), so the result agrees with it to round-off.
        """
        model, data, aba = self.robot.model, self._data, pin.aba
        q0, q1, q2 = q.tolist()
        v0, v1, v2 = dq.tolist()
        half, sixth = 0.5 * h, h / 6.0
        for _ in range(substeps):
            a0, a1, a2 = aba(
                model, data, np.array((q0, q1, q2)), np.array((v0, v1, v2)), tau
            ).tolist()
            # stage 2 at (q + h/2 q̇, q̇ + h/2 k1v)
            w0, w1, w2 = v0 + half * a0, v1 + half * a1, v2 + half * a2
            stage = (q0 + half * v0, q1 + half * v1, q2 + half * v2)
            b0, b1, b2 = aba(model, data, np.array(stage), np.array((w0, w1, w2)), tau).tolist()
            # stage 3 at (q + h/2 k2q, q̇ + h/2 k2v), k2q = w
            x0, x1, x2 = v0 + half * b0, v1 + half * b1, v2 + half * b2
            stage = (q0 + half * w0, q1 + half * w1, q2 + half * w2)
            c0, c1, c2 = aba(model, data, np.array(stage), np.array((x0, x1, x2)), tau).tolist()
            # stage 4 at (q + h k3q, q̇ + h k3v), k3q = x
            y0, y1, y2 = v0 + h * c0, v1 + h * c1, v2 + h * c2
            stage = (q0 + h * x0, q1 + h * x1, q2 + h * x2)
            d0, d1, d2 = aba(model, data, np.array(stage), np.array((y0, y1, y2)), tau).tolist()
            q0 += sixth * (v0 + 2.0 * w0 + 2.0 * x0 + y0)
            q1 += sixth * (v1 + 2.0 * w1 + 2.0 * x1 + y1)
            q2 += sixth * (v2 + 2.0 * w2 + 2.0 * x2 + y2)
            v0 += sixth * (a0 + 2.0 * b0 + 2.0 * c0 + d0)
            v1 += sixth * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
            v2 += sixth * (a2 + 2.0 * b2 + 2.0 * c2 + d2)
        return np.array((q0, q1, q2)), np.array((v0, v1, v2))

    def _integrate_with_friction(
        self,
        friction: Friction,
        q: np.ndarray,
        dq: np.ndarray,
        tau: np.ndarray,
        h: float,
        substeps: int,
    ) -> tuple[np.ndarray, np.ndarray, float, float]:
        model, data = self.robot.model, self._data
        impulse = dissipated = 0.0

        def stage(q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            f = friction.torque(dq)
            return pin.aba(model, data, q, dq, tau - f), f

        for _ in range(substeps):
            k1q = dq
            k1v, f1 = stage(q, k1q)
            k2q = dq + 0.5 * h * k1v
            k2v, f2 = stage(q + 0.5 * h * k1q, k2q)
            k3q = dq + 0.5 * h * k2v
            k3v, f3 = stage(q + 0.5 * h * k2q, k3q)
            k4q = dq + h * k3v
            k4v, f4 = stage(q + h * k3q, k4q)
            q = q + h / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q)
            dq = dq + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
            impulse += h / 6.0 * float(f1[0] + 2.0 * f2[0] + 2.0 * f3[0] + f4[0])
            dissipated += h / 6.0 * float(k1q @ f1 + 2.0 * (k2q @ f2) + 2.0 * (k3q @ f3) + k4q @ f4)
        return q, dq, impulse, dissipated
