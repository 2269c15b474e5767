"""The controller: terms → projection → law → torque QP → u, for any plant, simulated or real."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from pa_osc.core.laws import Law
from pa_osc.core.model import RobotModel
from pa_osc.core.projection import ProjectedState, project
from pa_osc.core.qp import QPResult, QPSettings, TorqueQP
from pa_osc.core.tasks import Task

__all__ = ["ControlStep", "OperationalSpaceController"]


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
        robot: RobotModel,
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
