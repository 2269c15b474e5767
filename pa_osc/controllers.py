"""Operational-space laws (paper §III-A) and the controller that turns them into motor torques.

A law takes the projected state and the reference and returns τ_osc; it knows
nothing about the QP. :class:`OperationalSpaceController` chains
terms → projection → law → QP → u for any plant, simulated or real.
"""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from pa_osc.errors import ConfigError
from pa_osc.model import Robot
from pa_osc.projection import ProjectedState, project
from pa_osc.qp import QPResult, QPSettings, TorqueQP
from pa_osc.tasks import JointRangeObjective, Reference, Task

__all__ = [
    "ControlStep",
    "InverseDynamicsLaw",
    "Law",
    "OperationalSpaceController",
    "PDLaw",
    "gain_matrix",
]


def gain_matrix(value: float | list[float] | np.ndarray, name: str = "gain") -> np.ndarray:
    """A 2×2 gain from a scalar (k I), a pair (diag) or a 2×2 matrix; must be PSD."""
    array = np.asarray(value, dtype=float)
    if array.ndim == 0:
        matrix = float(array) * np.eye(2)
    elif array.shape == (2,):
        matrix = np.diag(array)
    elif array.shape == (2, 2):
        matrix = array.copy()
    else:
        raise ConfigError(f"{name} must be a number, two numbers or a 2×2 matrix, got {value!r}")
    if not np.all(np.isfinite(matrix)) or np.min(np.linalg.eigvalsh(0.5 * (matrix + matrix.T))) < 0:
        raise ConfigError(f"{name} must be finite and positive semi-definite, got {value!r}")
    matrix.flags.writeable = False
    return matrix


class Law(ABC):
    """An operational-space law: projected state + reference → τ_osc (N,) in [N·m].

    Attributes:
        uses_inverse_inertia: the law reads ``state.terms.Minv`` at every step, so the
            controller has :meth:`Robot.terms <pa_osc.model.Robot.terms>` compute M⁻¹
            in its pass rather than on first access.
    """

    uses_inverse_inertia: ClassVar[bool] = False

    @abstractmethod
    def tau_osc(self, state: ProjectedState, ref: Reference) -> np.ndarray:
        """The desired generalized force."""


@dataclass(frozen=True)
class PDLaw(Law):
    """PD stabilizer, eq. 15: τ_osc = Jᵀ Kp e − Jᵀ Kd J q̇, with e = x_d − x.

    Attributes:
        kp: position gain Kp, 2×2 in [N/m].
        kd: damping gain Kd, 2×2 in [N·s/m].
    """

    kp: np.ndarray
    kd: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "kp", gain_matrix(self.kp, "kp"))
        object.__setattr__(self, "kd", gain_matrix(self.kd, "kd"))

    def tau_osc(self, state: ProjectedState, ref: Reference) -> np.ndarray:
        """Eq. 15 (the reference velocity is not used: this is a stabilizer)."""
        J = state.J
        e = ref.x - state.x
        return J.T.dot(self.kp.dot(e) - self.kd.dot(J.dot(state.terms.dq)))


@dataclass(frozen=True)
class InverseDynamicsLaw(Law):
    """Inverse-dynamics tracker, eq. 20, with the null-space term of eq. 22.

    Λ = (J M̄⁻¹ Jᵀ)⁻¹, F = Λ(ẍ_d + Kd ė + Kp e) + Λ(J M̄⁻¹ c̄ − J̇ q̇),
    J^T# = Λ J M̄⁻¹ P, τ_osc = Jᵀ F + (I − Jᵀ J^T#) τ0,
    τ0 = M̄ q̈0 + c̄ with q̈0 = −k0 ∇²H q̇ (+ kv (q̇0 − q̇) if ``kv`` > 0).

    Attributes:
        kp: position gain Kp, 2×2 in [1/s²].
        kd: velocity gain Kd, 2×2 in [1/s].
        secondary: joint-range objective H for τ0, or None for τ0 = 0.
        kv: optional velocity feedback [1/s] pulling q̇ toward q̇0 = −k0 ∇H (0 in the
            paper's form, which feeds only d/dt q̇0 forward).
    """

    kp: np.ndarray
    kd: np.ndarray
    secondary: JointRangeObjective | None = None
    kv: float = 0.0
    _gains: tuple[float, ...] = field(init=False, repr=False, compare=False)
    uses_inverse_inertia: ClassVar[bool] = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "kp", gain_matrix(self.kp, "kp"))
        object.__setattr__(self, "kd", gain_matrix(self.kd, "kd"))
        if self.kv < 0:
            raise ConfigError(f"secondary-task kv must be ≥ 0 [1/s], got {self.kv}")
        # Kp and Kd as Python floats (kp00, kp01, kp10, kp11, kd00, ...), for tau_osc
        object.__setattr__(
            self, "_gains", tuple(self.kp.ravel().tolist() + self.kd.ravel().tolist())
        )

    def tau_osc(self, state: ProjectedState, ref: Reference) -> np.ndarray:
        """Eq. 20 with τ0 from eq. 22.

        M̄⁻¹ is never formed. Because A = e₁ᵀM, the constrained inverse inertia
        N_c = M⁻¹ − e₁e₁ᵀ/M₁₁ satisfies A N_c = 0, N_c = P N_c P and M̄ N_c b = b for
        every b in the range of P, while M̄ is the identity on the span of A⁺ (which J
        annihilates). Hence J M̄⁻¹ Jᵀ = Jx N_c Jxᵀ, J M̄⁻¹ c̄ = Jx N_c (h + M Ṗ q̇) and
        J M̄⁻¹ P = Jx N_c, with M⁻¹ from the terms (Pinocchio's ``computeMinverse``).

        Ṗ and J̇ are not formed either. With w = P q̇, J̇ q̇ = J̇x w + Jx Ṗ q̇, and
        N_c M = I − e₁A/M₁₁ with A Ṗ q̇ = −Ȧ w (A P = 0), so the bias term is
        J M̄⁻¹ c̄ − J̇ q̇ = Jx M⁻¹ h − J̇x w + Jx e₁ (Ȧ w − h₁)/M₁₁ with
        Ȧ w = (C w)₁ + (Cᵀ w)₁ (Ṁ = C + Cᵀ). Everything past the three N-vector
        products is 2-vector arithmetic, done on Python floats: at small N a numpy call
        on a (2,) array costs more than the arithmetic.
        """
        terms = state.terms
        C, dq, Jx = terms.C, terms.dq, terms.Jx
        h = C.dot(dq)  # = terms.h, without the deferred-field lookup
        w = state.P.dot(dq)  # P q̇ (= q̇ along admissible motion)
        JM = Jx.dot(terms.Minv)  # Jx M⁻¹
        (r00, r01), (r10, r11) = JM.dot(Jx.T).tolist()  # Jx M⁻¹ Jxᵀ
        jx, jy = Jx.item(0, 0), Jx.item(1, 0)  # Jx e₁
        inv_m11 = 1.0 / terms.M.item(0, 0)
        # Λ = (Jx N_c Jxᵀ)⁻¹
        l00, l01, l10, l11 = _inverse_2x2(
            r00 - jx * jx * inv_m11,
            r01 - jx * jy * inv_m11,
            r10 - jy * jx * inv_m11,
            r11 - jy * jy * inv_m11,
        )
        k = (C.dot(w).item(0) + w.dot(C).item(0) - h.item(0)) * inv_m11  # (Ȧ w − h₁)/M₁₁
        bx, by = JM.dot(h).tolist()  # Jx M⁻¹ h
        djx, djy = terms.dJx.dot(w).tolist()  # J̇x w
        vx, vy = Jx.dot(w).tolist()  # J q̇ = Jx P q̇
        (xdx, xdy), (xx, xy) = ref.x.tolist(), terms.x.tolist()
        ex, ey = xdx - xx, xdy - xy  # e = x_d − x
        dxdx, dxdy = ref.dx.tolist()
        dex, dey = dxdx - vx, dxdy - vy  # ė = ẋ_d − J q̇
        ax, ay = ref.ddx.tolist()
        kp00, kp01, kp10, kp11, kd00, kd01, kd10, kd11 = self._gains
        # ẍ_d + Kd ė + Kp e + J M̄⁻¹ c̄ − J̇ q̇
        fx = ax + kd00 * dex + kd01 * dey + kp00 * ex + kp01 * ey + bx - djx + jx * k
        fy = ay + kd10 * dex + kd11 * dey + kp10 * ex + kp11 * ey + by - djy + jy * k
        J = state.J
        tau = J.T.dot((l00 * fx + l01 * fy, l10 * fx + l11 * fy))  # Jᵀ Λ (…)
        if self.secondary is not None:
            dq0, ddq0 = self.secondary.desired_motion(terms.q, dq)
            if self.kv > 0:
                ddq0 = ddq0 + self.kv * (dq0 - dq)
            tau0 = state.Mbar.dot(ddq0) + state.cbar
            # (I − Jᵀ J^T#) τ0 with J^T# = Λ J M̄⁻¹ P = Λ Jx N_c
            JN = JM.copy()
            JN[:, 0] -= Jx[:, 0] * inv_m11  # Jx N_c
            Lambda = np.array([[l00, l01], [l10, l11]])
            tau = tau + tau0 - J.T.dot(Lambda.dot(JN.dot(tau0)))
        return tau


def _inverse_2x2(a: float, b: float, c: float, d: float) -> tuple[float, float, float, float]:
    """Inverse of [[a, b], [c, d]] as four floats; the pseudo-inverse when it is singular."""
    det = a * d - b * c
    scale = max(abs(a), abs(d), 1e-300)
    if abs(det) < 1e-12 * scale * scale:
        (a, b), (c, d) = np.linalg.pinv(np.array([[a, b], [c, d]]), rcond=1e-10).tolist()
        return a, b, c, d
    return d / det, -b / det, -c / det, a / det


@dataclass(frozen=True, init=False)
class ControlStep:
    """What one control step computed.

    Attributes:
        t: time in [s].
        u: motor torques in [N·m], (N−1,).
        tau_osc: the law's desired generalized force in [N·m], (N,).
        x: end-effector position in [m], (2,).
        x_des: reference position in [m], (2,).
        err: ‖x_des − x‖ in [m].
        sigma_min: smallest singular value of the task Jacobian J.
        p1: momentum A q̇ in [kg·m²/s].
        qp: the QP's result.
        compute_time: wall time of the step in [s].
        state: the projected state (for inspection).
    """

    t: float
    u: np.ndarray
    tau_osc: np.ndarray
    x: np.ndarray
    x_des: np.ndarray
    err: float
    sigma_min: float
    p1: float
    qp: QPResult
    compute_time: float
    state: ProjectedState = field(repr=False)

    def __init__(
        self,
        t: float,
        u: np.ndarray,
        tau_osc: np.ndarray,
        x: np.ndarray,
        x_des: np.ndarray,
        err: float,
        sigma_min: float,
        p1: float,
        qp: QPResult,
        compute_time: float,
        state: ProjectedState,
    ) -> None:
        # written straight into __dict__: the same frozen instance the generated
        # __init__ builds through object.__setattr__, field by field, at twice the cost
        self.__dict__.update(
            t=t,
            u=u,
            tau_osc=tau_osc,
            x=x,
            x_des=x_des,
            err=err,
            sigma_min=sigma_min,
            p1=p1,
            qp=qp,
            compute_time=compute_time,
            state=state,
        )


class OperationalSpaceController:
    """terms → projection → law → torque QP → u, for any plant.

    Args:
        robot: the controller's model of the arm.
        law: :class:`PDLaw` or :class:`InverseDynamicsLaw`.
        task: the end-effector reference.
        qp: QP settings (mode, r, tolerances).
        torque_limits: (u_min, u_max) in [N·m], each (N−1,); default the robot's.
    """

    def __init__(
        self,
        robot: Robot,
        law: Law,
        task: Task,
        qp: QPSettings | None = None,
        torque_limits: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        self.robot = robot
        self.law = law
        self.task = task
        self.qp_settings = qp or QPSettings()
        lower, upper = torque_limits if torque_limits is not None else robot.torque_limits
        self.torque_limits = (np.asarray(lower, float), np.asarray(upper, float))
        self._qp = TorqueQP(robot.n - 1, lower, upper, self.qp_settings)
        self._inverse_inertia = law.uses_inverse_inertia
        self.last: ControlStep | None = None

    def reset(self) -> None:
        """Forget the previous step (a fresh QP, no warm start from an old run)."""
        lower, upper = self.torque_limits
        self._qp = TorqueQP(self.robot.n - 1, lower, upper, self.qp_settings)
        self.last = None

    def step(self, t: float, q: np.ndarray, dq: np.ndarray) -> ControlStep:
        """One control step at time ``t`` [s], state ``q`` [rad], ``dq`` [rad/s]."""
        start = time.perf_counter()
        terms = self.robot.terms(q, dq, inverse_inertia=self._inverse_inertia)
        state = project(terms)
        ref = self.task.reference(t)
        tau = self.law.tau_osc(state, ref)
        result = self._qp(state.P, tau)
        x = terms.x
        (xdx, xdy), (xx, xy) = ref.x.tolist(), x.tolist()
        err = math.hypot(xdx - xx, xdy - xy)
        sigma_min = state.sigma_min()
        elapsed = time.perf_counter() - start
        step = ControlStep(
            t=t,
            u=result.u,
            tau_osc=tau,
            x=x,
            x_des=ref.x,
            err=err,
            sigma_min=sigma_min,
            p1=state.p1,
            qp=result,
            compute_time=elapsed,
            state=state,
        )
        self.last = step
        return step

    def torques(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Motor torques u (N−1,) in [N·m] for state (q, q̇) at time ``t``."""
        return self.step(t, q, dq).u
