"""Honest integration: the plant's invariants watched every control period, substeps on demand.

The passive joint is unactuated and q1 is cyclic, so its momentum p1 = A q̇ (the first
row of M times q̇) is conserved, less the friction impulse on joint 1; the kinetic
energy E = ½ q̇ᵀ M q̇ changes over a period with held u by exactly uᵀ Δq_active, less
what friction dissipates (both friction terms are RK4 quadratures on the integrator's
own stages, so they are approximate to the integrator's order). An :class:`Integrator`
evaluates M once per period (one ``pinocchio.crba`` through
:meth:`Plant.balance <pa_osc.simulation.plant.Plant.balance>`, at the period's
end; the start's values are cached from the period before) and measures both balances.

With ``substeps="auto"`` it also chooses the RK4 substeps of each period a posteriori:
integrate, and if the period's p1 jump exceeds :data:`P1_PERIOD_TOL` (or the rounding
floor of p1 at that state) redo the period with twice the substeps, up to
:data:`MAX_SUBSTEPS`; when a period's jump is below 1/64 of the tolerance the next
period tries half (RK4's error falls 16× per halving of the step). See
``docs/mathematics.md`` (Plant).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pa_osc.core.model import RobotModel
from pa_osc.errors import PaOscError
from pa_osc.simulation.plant import Plant

__all__ = [
    "AUTO",
    "MAX_SUBSTEPS",
    "P1_DRIFT_BOUND",
    "P1_PERIOD_TOL",
    "IntegrationReport",
    "IntegrationWarning",
    "Integrator",
    "NonFiniteStateError",
]

AUTO = "auto"
"""The ``substeps`` value that lets the integrator choose per period."""
P1_PERIOD_TOL = 2e-14
"""Largest accepted p1 jump over one control period [kg·m²/s] under ``substeps: auto``."""
MAX_SUBSTEPS = 64
"""Most RK4 substeps ``auto`` uses in one control period."""
P1_DRIFT_BOUND = 1e-8
"""A run whose max |p1 − p1(0)| (friction impulse added back) exceeds this [kg·m²/s] warns."""
_RELAX = 1.0 / 64.0
_ROUNDING = 4.0 * np.finfo(float).eps


class IntegrationWarning(UserWarning):
    """The plant's momentum p1 drifted past :data:`P1_DRIFT_BOUND`: the integrator lagged."""


class NonFiniteStateError(PaOscError, ArithmeticError):
    """The plant's state became NaN or infinite over a control period."""


@dataclass(frozen=True)
class IntegrationReport:
    """What the integrator saw over a run.

    Attributes:
        max_p1_drift: max |p1(t) − p1(0) + ∫τ_f,1| [kg·m²/s] (the plant's own model).
        t_max_p1_drift: when it was reached [s].
        max_energy_residual: max |E(t) − E(0) − Σ uᵀΔq_active + ∫q̇ᵀτ_f| [J].
        substeps_max: most substeps used in a period.
        substeps_mean: mean substeps per period.
        redone: periods integrated again with more substeps.
        periods: control periods integrated.
    """

    max_p1_drift: float
    t_max_p1_drift: float
    max_energy_residual: float
    substeps_max: int
    substeps_mean: float
    redone: int
    periods: int

    def as_meta(self) -> dict[str, float | int]:
        """The report as rollout metadata entries (``integration_*`` keys)."""
        return {
            "p1_drift_max": self.max_p1_drift,
            "p1_drift_max_t": self.t_max_p1_drift,
            "energy_residual_max": self.max_energy_residual,
            "substeps_max": self.substeps_max,
            "substeps_mean": self.substeps_mean,
            "substeps_redone": self.redone,
        }

    def drift_message(self) -> str:
        """A warning text if the drift exceeded :data:`P1_DRIFT_BOUND`, else ''."""
        if not self.max_p1_drift > P1_DRIFT_BOUND:
            return ""
        return (
            f"the plant's momentum p1 drifted by {self.max_p1_drift:.3g} kg·m²/s "
            f"(bound {P1_DRIFT_BOUND:g}) at t = {self.t_max_p1_drift:.4f} s: the integrator "
            "could not follow the motion; use substeps: auto (the default), more substeps "
            "or a shorter dt, and check the gains"
        )


class Integrator:
    """The plant advanced one control period at a time, its invariants measured.

    Args:
        plant: the true plant.
        dt: control period [s].
        substeps: RK4 steps per period (an int ≥ 1), or :data:`AUTO`.
        q: initial joint angles [rad].
        dq: initial joint velocities [rad/s].
    """

    def __init__(
        self, plant: Plant, dt: float, substeps: int | str, q: np.ndarray, dq: np.ndarray
    ) -> None:
        self.plant = plant
        self.dt = float(dt)
        self.auto = substeps == AUTO
        self.substeps = 1 if self.auto else int(substeps)
        self.last_substeps = self.substeps
        self._p1, self._energy, self._scale = self.plant.balance(q, dq)
        self._p1_origin, self._energy_origin = self._p1, self._energy
        self._impulse = self._work = 0.0
        self._max_drift = self._max_residual = self._t_max = 0.0
        self._used = self._redone = self._periods = 0
        self._most = 0

    def advance(
        self, q: np.ndarray, dq: np.ndarray, u: np.ndarray, t: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """(q, q̇) one period after ``t`` [s] under held ``u`` [N·m].

        Raises:
            NonFiniteStateError: the state became NaN or infinite (even with the most
                substeps); the message names the period and the torques.
        """
        n = self.substeps
        q1, dq1, impulse, dissipated = self.plant.integrate(q, dq, u, self.dt, n)
        p1, energy, scale = self.plant.balance(q1, dq1)
        jump = abs(p1 - self._p1 + impulse)
        if self.auto:
            tolerance = self._tolerance(scale)
            while not jump <= tolerance and n < MAX_SUBSTEPS:
                n *= 2
                self._redone += 1
                finer = self.plant.integrate(q, dq, u, self.dt, n)
                p1_f, energy_f, scale_f = self.plant.balance(finer[0], finer[1])
                jump_f = abs(p1_f - self._p1 + finer[2])
                converging = not math.isfinite(jump) or jump_f < 0.5 * jump
                q1, dq1, impulse, dissipated = finer
                p1, energy, scale, jump = p1_f, energy_f, scale_f, jump_f
                tolerance = self._tolerance(scale)
                if not converging:  # rounding, not truncation: more substeps do not help
                    break
            relax = jump < _RELAX * tolerance and n > 1
            self.substeps = n // 2 if relax else n
        if not (math.isfinite(energy) and math.isfinite(p1)):  # E, p1 see every q, q̇
            raise NonFiniteStateError(
                f"the plant's state became non-finite between t = {t:.6g} s and "
                f"t = {t + self.dt:.6g} s under u = {np.asarray(u).tolist()} N·m with "
                f"{n} RK4 substeps; the torques or the speeds were too large for the "
                "integrator: lower the gains or the torque limits, or shorten dt"
            )
        self._account(t, n, p1, energy, impulse, dissipated, u.dot(q1[1:] - q[1:]).item())
        self._p1, self._energy, self._scale = p1, energy, scale
        self.last_substeps = n
        return q1, dq1

    def _tolerance(self, scale: float) -> float:
        return max(P1_PERIOD_TOL, _ROUNDING * max(scale, self._scale))

    def _account(
        self, t: float, n: int, p1: float, energy: float, impulse: float, dissipated: float,
        work: float,
    ) -> None:  # fmt: skip
        self._impulse += impulse
        self._work += work - dissipated
        drift = abs(p1 - self._p1_origin + self._impulse)
        if drift > self._max_drift:
            self._max_drift, self._t_max = drift, t + self.dt
        residual = abs(energy - self._energy_origin - self._work)
        self._max_residual = max(self._max_residual, residual)
        self._used += n
        self._most = max(self._most, n)
        self._periods += 1

    def report(self) -> IntegrationReport:
        """The run so far: max drift and energy residual, substeps used."""
        periods = self._periods
        return IntegrationReport(
            max_p1_drift=self._max_drift,
            t_max_p1_drift=self._t_max,
            max_energy_residual=self._max_residual,
            substeps_max=self._most,
            substeps_mean=self._used / periods if periods else 0.0,
            redone=self._redone,
            periods=periods,
        )


_ARG1 = pin.ArgumentPosition.ARG1


class GroupPlant:
    """Forward dynamics on the configuration's Lie group with held motor torques, RKMK4.

    Runge–Kutta–Munthe-Kaas of order 4 for any base: the stages live in the tangent
    space at the period's start, q_i = q ⊕ θ_i (``pinocchio.integrate``), and each
    stage's velocity is pulled back to that tangent space with the inverse of
    ``pinocchio.dIntegrate`` (for a free flyer, the inverse of SE(3)'s right Jacobian),
    so the quaternion stays unit and the method keeps order 4 on the group (on a vector
    space it is RK4). Accelerations are ``pinocchio.aba`` with B u held (zero-order hold).

    Args:
        robot: the robot simulated.
    """

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        self._data = robot.model.createData()

    def acceleration(self, q: np.ndarray, v: np.ndarray, u: np.ndarray) -> np.ndarray:
        """v̇ (nv,) under motor torques ``u`` [N·m] (m,)."""
        return pin.aba(self.robot.model, self._data, q, v, self.robot.B.dot(u))

    def step(
        self, q: np.ndarray, v: np.ndarray, u: np.ndarray, dt: float, substeps: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        """Advance (q, v) by ``dt`` [s] holding ``u``, in ``substeps`` RKMK4 steps."""
        model, data = self.robot.model, self._data
        tau = self.robot.B.dot(u)
        h = dt / substeps

        def tangent(theta: np.ndarray, velocity: np.ndarray) -> np.ndarray:
            # θ̇ with d/dt (q ⊕ θ) = velocity: solve dIntegrate/dθ · θ̇ = velocity
            jac = pin.dIntegrate(model, q, theta, _ARG1)
            return np.linalg.solve(jac, velocity)

        for _ in range(substeps):
            k1, a1 = v, pin.aba(model, data, q, v, tau)
            th2 = 0.5 * h * k1
            v2 = v + 0.5 * h * a1
            k2, a2 = tangent(th2, v2), pin.aba(model, data, pin.integrate(model, q, th2), v2, tau)
            th3 = 0.5 * h * k2
            v3 = v + 0.5 * h * a2
            k3, a3 = tangent(th3, v3), pin.aba(model, data, pin.integrate(model, q, th3), v3, tau)
            th4 = h * k3
            v4 = v + h * a3
            k4, a4 = tangent(th4, v4), pin.aba(model, data, pin.integrate(model, q, th4), v4, tau)
            theta = h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            q = pin.integrate(model, q, theta)
            v = v + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        if not (np.isfinite(q).all() and np.isfinite(v).all()):
            raise NonFiniteStateError(
                "the plant's state became non-finite over a control period; reduce dt or the gains"
            )
        return q, v
