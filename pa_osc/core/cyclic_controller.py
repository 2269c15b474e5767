"""The controller for cyclic robots: terms → projection (any k) → law → torque QP on P B → u.

:class:`~pa_osc.core.qp.TorqueQP` with B = the robot's ``actuated`` columns of the
identity: H = BᵀPB (+ I and the weight 2r in ``"paper"`` mode), g = −BᵀPτ.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from pa_osc.core.cyclic_laws import CyclicLaw
from pa_osc.core.cyclic_model import CyclicRobotModel
from pa_osc.core.cyclic_projection import CyclicProjectedState, project_cyclic
from pa_osc.core.qp import QPSettings, TorqueQP
from pa_osc.core.tasks import Task

__all__ = ["CyclicController", "CyclicDiagnostics"]


@dataclass(frozen=True)
class CyclicDiagnostics:
    """The numbers of one control step.

    Attributes:
        t: time [s].
        u: motor torques [N·m], (m,).
        tau_osc: the law's force [N·m], (nv,).
        x: end-effector position [m], (d,).
        x_des: reference position [m], (d,).
        err: ‖x_des − x‖ [m].
        sigma_min: smallest singular value of J.
        momentum: ‖S M v‖, the passive momenta's norm (kg·m/s and kg·m²/s mixed).
        qp_iterations: ProxQP iterations.
        qp_status: QP status code (0 solved).
        saturated: torque at a limit, (m,) bool.
        compute_time: wall time of the step [s].
        state: the projected state.
    """

    t: float
    u: np.ndarray
    tau_osc: np.ndarray
    x: np.ndarray
    x_des: np.ndarray
    err: float
    sigma_min: float
    momentum: float
    qp_iterations: int
    qp_status: int
    saturated: np.ndarray
    compute_time: float
    state: CyclicProjectedState


class CyclicController:
    """Operational-space control of a :class:`CyclicRobotModel`: ``torques(t, q, v) -> u``.

    Args:
        robot: the model.
        law: :class:`~pa_osc.core.cyclic_laws.CyclicPDLaw` or ``CyclicIDLaw``.
        task: a point task of the robot's task dimension.
        qp: QP settings (``"exact"`` realizes the law where the limits allow).
        torque_limits: (u_min, u_max) [N·m], (m,) each; default the robot's.
    """

    def __init__(
        self,
        robot: CyclicRobotModel,
        law: CyclicLaw,
        task: Task,
        qp: QPSettings | None = None,
        torque_limits: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        self.robot, self.law, self.task = robot, law, task
        self.settings = qp or QPSettings()
        self.torque_limits = torque_limits or robot.torque_limits
        self.qp = TorqueQP(robot.actuated, *self.torque_limits, self.settings)
        self._last: CyclicDiagnostics | None = None

    def reset(self) -> None:
        """Forget the warm start and the last step."""
        self.qp = TorqueQP(self.robot.actuated, *self.torque_limits, self.settings)
        self._last = None

    def torques(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Motor torques u [N·m], (m,), at time ``t`` [s] and state (q (nq,), v (nv,))."""
        start = time.perf_counter()
        state = project_cyclic(self.robot.terms(q, v), self.robot.passive)
        ref = self.task.reference(t)
        tau = self.law.tau_osc(state, ref)
        u = self.qp.solve(self.qp.build(state.P, tau))
        iterations, status = self.qp.iterations, self.qp.report.status_code
        saturated = self.qp.saturated(u)
        self._last = CyclicDiagnostics(
            t,
            u,
            tau,
            state.x,
            np.asarray(ref.x),
            float(np.linalg.norm(ref.x - state.x)),
            state.sigma_min(),
            float(np.linalg.norm(state.momentum)),
            iterations,
            status,
            saturated,
            time.perf_counter() - start,
            state,
        )
        return u

    def diagnostics(self) -> CyclicDiagnostics:
        """The last step's numbers (after :meth:`torques`)."""
        if self._last is None:
            raise RuntimeError("call torques() first")
        return self._last
