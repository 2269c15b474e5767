"""Excitation for identification: periodic joint references tracked by a joint-space PD.

:class:`FourierExcitation` is a Fourier-series reference on the active joints (Swevers
et al., "Optimal robot excitation and identification", IEEE T-RA 1997): joint ``j``
follows

    q_j(t) = q0_j + w(t) Σ_k a_jk sin(k ω_f t + φ_jk),   ω_f = 2π / period,

windowed by ``w(t)``, a quintic ramp from 0 to 1 over ``ramp`` seconds at the start and
back to 0 at the end, so the run starts and ends at rest at the start pose (position,
velocity and acceleration continuous). Each harmonic ``k`` drives one active joint only
(``k`` cycles over the joints): with disjoint harmonics the loop the active joints
draw encloses no area over a period, so the passive joint, pushed only by the dynamic
coupling (its momentum is conserved up to friction), does not drift from period to
period (to first order) out of the envelope.

:class:`JointPD` tracks the reference with u = Kp (q_d − q) + Kd (q̇_d − q̇) on the active
joints, clipped to the rig's torque box; it speaks the controller interface the rig loop
(:meth:`~pa_osc.hardware.loop.RigRunner.run`) and the model preflight
(:func:`~pa_osc.hardware.preflight_model.simulate_run`) use, so an excitation run takes
the same safety path as ``rig run``. The excitation is designed and checked by
:mod:`pa_osc.hardware.excitation_plan`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from pa_osc.core.model import RobotModel
from pa_osc.core.step_work import StepDiagnostics
from pa_osc.errors import PaOscError

__all__ = ["FourierExcitation", "JointPD", "JointStep", "NoQP"]


def _window(t: np.ndarray, duration: float, ramp: float) -> tuple[np.ndarray, ...]:
    """w(t), ẇ, ẅ: quintic ramps up over [0, ramp] and down over [duration − ramp, duration]."""
    s = np.clip(np.minimum(t, duration - t) / ramp, 0.0, 1.0)
    sign = np.where(t <= duration / 2, 1.0, -1.0)
    inside = (s > 0.0) & (s < 1.0)
    w = s**3 * (10 - 15 * s + 6 * s**2)
    dw = np.where(inside, 30 * s**2 * (1 - s) ** 2 / ramp, 0.0) * sign
    ddw = np.where(inside, 60 * s * (1 - s) * (1 - 2 * s) / ramp**2, 0.0)
    return w, dw, ddw


@dataclass(frozen=True)
class FourierExcitation:
    """A windowed Fourier-series reference on the active joints (see the module docstring).

    Attributes:
        start: the active joints' start (and end) angles q0 in [rad], (N−1,).
        period: period of the fundamental 2π / ω_f in [s].
        amplitudes: a_jk in [rad], (N−1, K): joint j, harmonic k = 1..K.
        phases: φ_jk in [rad], (N−1, K).
        duration: run length in [s].
        ramp: length of the window's ramp in and out in [s].
    """

    start: tuple[float, ...]
    period: float
    amplitudes: tuple[tuple[float, ...], ...]
    phases: tuple[tuple[float, ...], ...]
    duration: float
    ramp: float

    def __post_init__(self) -> None:
        a, p = np.asarray(self.amplitudes, float), np.asarray(self.phases, float)
        if a.ndim != 2 or a.shape != p.shape or a.shape[0] != len(self.start):
            raise PaOscError(
                f"excitation: amplitudes {a.shape} and phases {p.shape} must both be "
                f"(active joints {len(self.start)}, harmonics)"
            )
        if not (self.period > 0 and self.duration > 0 and 0 < self.ramp <= self.duration / 2):
            raise PaOscError(
                f"excitation: need period > 0, duration > 0 and 0 < ramp ≤ duration / 2, got "
                f"period {self.period}, duration {self.duration}, ramp {self.ramp} [s]"
            )

    @property
    def omega(self) -> float:
        """ω_f = 2π / period in [rad/s]."""
        return 2 * math.pi / self.period

    def reference(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q_d [rad], q̇_d [rad/s], q̈_d [rad/s²] of the active joints at time(s) ``t`` [s].

        A scalar ``t`` gives arrays of shape (N−1,); an array of M times gives (M, N−1).
        Outside [0, duration] the reference is the start pose at rest.
        """
        times = np.atleast_1d(np.asarray(t, dtype=float))
        a = np.asarray(self.amplitudes, float)
        k = np.arange(1, a.shape[1] + 1) * self.omega  # (K,)
        angle = times[:, None, None] * k[None, None, :] + np.asarray(self.phases)[None]
        f = np.sum(a * np.sin(angle), axis=2)
        df = np.sum(a * k * np.cos(angle), axis=2)
        ddf = -np.sum(a * k**2 * np.sin(angle), axis=2)
        w, dw, ddw = (v[:, None] for v in _window(times, self.duration, self.ramp))
        q = np.asarray(self.start)[None] + w * f
        dq = dw * f + w * df
        ddq = ddw * f + 2 * dw * df + w * ddf
        if np.ndim(t) == 0:
            return q[0], dq[0], ddq[0]
        return q, dq, ddq

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready, for the log's metadata (``excitation``)."""
        return {
            "kind": "fourier",
            "start": list(self.start),
            "period": self.period,
            "amplitudes": [list(row) for row in self.amplitudes],
            "phases": [list(row) for row in self.phases],
            "duration": self.duration,
            "ramp": self.ramp,
        }


@dataclass(frozen=True)
class NoQP:
    """The QP fields a log row and the safety monitor read, for a law without a QP."""

    saturated: np.ndarray
    iterations: int = 0
    status_code: int = 0
    status: str = "no QP (joint-space PD, clipped to the box)"
    refinement: str = ""


@dataclass(frozen=True)
class JointStep:
    """One step of :class:`JointPD`, with the fields of a ControlStep the rig logs.

    ``x_des`` is the tip where the active joints' reference would put it (with the
    measured passive angle); ``sigma_min`` is NaN (no task Jacobian in the joint law).
    """

    t: float
    u: np.ndarray
    tau_osc: np.ndarray
    x: np.ndarray
    x_des: np.ndarray
    err: float
    sigma_min: float
    p1: float
    qp: NoQP
    compute_time: float


class JointPD:
    """u = clip(Kp (q_d − q) + Kd (q̇_d − q̇), u_min, u_max) on the active joints.

    Args:
        robot: the controller's model (for the logged tip position and momentum).
        reference: the active joints' reference.
        kp: joint stiffness per active joint in [N·m/rad], (N−1,).
        kd: joint damping per active joint in [N·m·s/rad], (N−1,).
        torque_limits: (u_min, u_max) in [N·m], each (N−1,).
    """

    def __init__(
        self,
        robot: RobotModel,
        reference: FourierExcitation,
        kp: np.ndarray,
        kd: np.ndarray,
        torque_limits: tuple[np.ndarray, np.ndarray],
    ) -> None:
        self.robot = robot
        self.reference = reference
        self.kp = np.asarray(kp, dtype=float)
        self.kd = np.asarray(kd, dtype=float)
        self.lower, self.upper = (np.asarray(v, dtype=float) for v in torque_limits)
        self._data = robot.model.createData()
        self._ee = robot.ee_frame_id
        self._last: tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float] | None
        self._last = None

    def reset(self) -> None:
        """Forget the last step (the law has no other state)."""
        self._last = None

    def torques(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """u (N−1,) in [N·m] at ``t`` [s], ``q`` [rad], ``dq`` [rad/s]."""
        start = time.perf_counter()
        q = np.array(q, dtype=float)
        dq = np.array(dq, dtype=float)
        q_d, dq_d, _ = self.reference.reference(t)
        raw = self.kp * (q_d - q[1:]) + self.kd * (dq_d - dq[1:])
        u = np.clip(raw, self.lower, self.upper)
        self._last = (t, q, dq, raw, u, time.perf_counter() - start)
        return u

    def _tip(self, q: np.ndarray) -> np.ndarray:
        pin.framesForwardKinematics(self.robot.model, self._data, q)
        return np.array(self._data.oMf[self._ee].translation[:2])

    def diagnostics(self) -> StepDiagnostics:
        """The last step's numbers, as the operational-space controller reports them."""
        if self._last is None:
            raise RuntimeError("no control step yet: call torques() or step() first")
        t, q, dq, raw, u, elapsed = self._last
        q_ref = q.copy()
        q_ref[1:] = self.reference.reference(t)[0]
        x, x_des = self._tip(q), self._tip(q_ref)
        p1 = float(pin.crba(self.robot.model, self._data, q)[0].dot(dq))
        tol = 1e-12 * np.maximum(1.0, np.abs(self.upper))
        saturated = (u >= self.upper - tol) | (u <= self.lower + tol)
        return StepDiagnostics(
            t, u, np.concatenate(([0.0], raw)), x, x_des, float(np.linalg.norm(x_des - x)),
            math.nan, p1, 0, 0, saturated, elapsed,
        )  # fmt: skip

    def step(self, t: float, q: np.ndarray, dq: np.ndarray) -> JointStep:
        """One step with what the rig log records."""
        self.torques(t, q, dq)
        d = self.diagnostics()
        x = d.x.copy()
        x.flags.writeable = False
        return JointStep(
            t=d.t, u=d.u, tau_osc=d.tau_osc, x=x, x_des=d.x_des, err=d.err,
            sigma_min=d.sigma_min, p1=d.p1, qp=NoQP(saturated=d.saturated),
            compute_time=d.compute_time,
        )  # fmt: skip
