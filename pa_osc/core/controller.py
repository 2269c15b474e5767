"""The controller: terms → projection → law → torque QP on P B → u, for any robot and plant.

One :class:`OperationalSpaceController`, parametrised by the robot's actuation map B.
For B = [0; I] with a 2-D task (a PA^(N-1) arm) it takes the lean path below; for any
other B (a floating base, named passive joints, a 3-D task) each step projects the terms
(:func:`~pa_osc.core.projection.project`, any k), runs the law on the projected state and
solves the same :class:`~pa_osc.core.qp.TorqueQP` on B's columns. The choice is made
once, at construction, from what the robot is (``passive``, ``task_dim``), never from
its type.

For the arm, two entry points share one lean computation (docs/performance.md):

* :meth:`OperationalSpaceController.torques` computes only what u needs: the Pinocchio
  pass on the controller's own ``pinocchio.Data``, P and J, the law's kernel on the plain
  arrays, and the QP through :meth:`TorqueQP.solve <pa_osc.core.qp.TorqueQP.solve>`
  (no QPResult, no read-only flags, no diagnostics);
* :meth:`OperationalSpaceController.step` does the same and returns the
  :class:`ControlStep` (u, τ_osc, ‖e‖, σ_min, p1, the QP's report, the state), which
  :attr:`OperationalSpaceController.last` also gives after either call, built on demand.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from pa_osc.core.laws import Law
from pa_osc.core.model import RobotModel, Terms
from pa_osc.core.pa2_kernel import pa2_kernel
from pa_osc.core.projection import ProjectedState, project, projector
from pa_osc.core.qp import QPResult, QPSettings, TorqueQP, TorqueQPProblem
from pa_osc.core.step_work import PA2StepArrays, StepArrays, StepDiagnostics, StepRecord
from pa_osc.core.tasks import Reference, Task
from pa_osc.errors import ConfigError

__all__ = ["ControlStep", "OperationalSpaceController"]

_LOCAL_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class ControlStep:
    """What one control step computed.

    Attributes:
        t: time in [s].
        u: motor torques in [N·m], (N−1,).
        tau_osc: the law's desired generalized force in [N·m], (N,).
        x: end-effector position in [m], (2,), read-only.
        x_des: reference position in [m], (2,).
        err: ‖x_des − x‖ in [m].
        sigma_min: smallest singular value of the task Jacobian J.
        p1: momentum A q̇ in [kg·m²/s].
        qp: the QP's result.
        compute_time: wall time of the step in [s].
        arrays: the step's own arrays as the law saw them
            (:class:`~pa_osc.core.step_work.StepArrays`; no other step writes to them).

    :attr:`terms` and :attr:`state` (the step's read-only value objects) are built from
    :attr:`arrays` on first access.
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
    arrays: StepArrays = field(repr=False, compare=False)

    @functools.cached_property
    def terms(self) -> Terms:
        """The step's :class:`~pa_osc.core.model.Terms`."""
        return self.arrays.terms()

    @functools.cached_property
    def state(self) -> ProjectedState:
        """The projected state (for inspection)."""
        terms = self.terms
        arrays = self.arrays
        for array in (arrays.P, arrays.J):
            array.setflags(write=False)
        return ProjectedState(terms, arrays.P, arrays.J, self.p1)


class OperationalSpaceController:
    """terms → projection → law → torque QP on P B → u, for any robot and plant.

    Args:
        robot: the controller's model of the robot (its ``B`` selects the motors).
        law: :class:`PDLaw` or :class:`InverseDynamicsLaw` (or any :class:`Law`) of the
            robot's task dimension.
        task: the end-effector reference.
        qp: QP settings (mode, r, tolerances; ``"exact"`` realizes the law where the
            limits allow).
        torque_limits: (u_min, u_max) in [N·m], each (m,); default the robot's.
    """

    def __init__(
        self,
        robot: RobotModel,
        law: Law,
        task: Task,
        qp: QPSettings | None = None,
        torque_limits: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        dim = getattr(task, "dim", 2)
        if dim != robot.task_dim:
            raise ConfigError(
                f"the task is {dim}-D but the robot's task is {robot.task_dim}-D "
                f"(its {robot.ee_frame} position); give {robot.task_dim} numbers per point"
            )
        self.robot = robot
        self._law = law
        self.task = task
        self.qp_settings = qp or QPSettings()
        lower, upper = torque_limits if torque_limits is not None else robot.torque_limits
        self.torque_limits = (np.asarray(lower, float), np.asarray(upper, float))
        # B = [0; I] and a 2-D task (a PA^(N-1) arm): the lean path on the step's arrays
        self._lean = robot.passive == (0,) and robot.nq == robot.nv and robot.task_dim == 2
        self._qp = self._new_qp()
        self._inverse_inertia = law.uses_inverse_inertia
        # the controller's own Pinocchio data: its pass never touches the robot's
        self._model = robot.model
        self._data = robot.model.createData()
        self._ee = robot.ee_frame_id
        self._shape = (robot.n,)
        # a PA² with a law in its default form: the step on floats (core/pa2_kernel.py),
        # rebuilt whenever the law or the QP is (the law setter, reset)
        self._pa2 = self._float_kernel()
        self._record: tuple[Any, ...] | None = None
        self._problem: TorqueQPProblem | None = None  # the last step's
        self._last: ControlStep | None = None
        self._formed: StepDiagnostics | None = None  # the last step of the formed path

    def _new_qp(self) -> TorqueQP:
        lower, upper = self.torque_limits
        return TorqueQP(self.robot.actuated, lower, upper, self.qp_settings)

    def _float_kernel(self) -> Any:
        """The N = 3 float step (:mod:`~pa_osc.core.pa2_kernel`) where it covers the law."""
        return pa2_kernel(self._law, self._qp, self.robot.n) if self._lean else None

    @property
    def law(self) -> Law:
        """The operational-space law; assigning one takes effect at the next step."""
        return self._law

    @law.setter
    def law(self, law: Law) -> None:
        self._law = law
        self._inverse_inertia = law.uses_inverse_inertia
        self._pa2 = self._float_kernel()

    def reset(self) -> None:
        """Forget the previous step (a fresh QP from ``qp_settings`` and ``torque_limits``,
        no warm start from an old run)."""
        self._qp = self._new_qp()
        self._pa2 = self._float_kernel()
        self._record = None
        self._last = None
        self._formed = None

    @property
    def last(self) -> ControlStep | None:
        """The last step's :class:`ControlStep` (after :meth:`step` or :meth:`torques`), or None.

        After :meth:`torques` it is built on first access from what the step kept; read
        it before the next step. None for a robot other than a PA^(N-1) arm (its numbers
        are :meth:`diagnostics`).
        """
        if self._last is None and self._record is not None:
            self._last = self._diagnose(*self._record)
        return self._last

    def diagnostics(self) -> StepDiagnostics:
        """The last step's :class:`StepDiagnostics` (after :meth:`torques` or :meth:`step`).

        The same numbers as :attr:`last` (``qp_iterations``, ``qp_status`` and
        ``saturated`` are ``last.qp``'s), computed without building the value objects;
        call it before the next step.

        Raises:
            RuntimeError: no step was made since the controller was built or reset.
        """
        if not self._lean:
            if self._formed is None:
                raise RuntimeError("no control step yet: call torques() first")
            return self._formed
        last = self._last
        if last is not None:
            qp = last.qp
            return StepDiagnostics(
                last.t,
                last.u,
                last.tau_osc,
                last.x,
                last.x_des,
                last.err,
                last.sigma_min,
                last.p1,
                qp.iterations,
                qp.status_code,
                qp.saturated,
                last.compute_time,
                qp.refinement,
            )
        if self._record is None:
            raise RuntimeError("no control step yet: call torques() or step() first")
        t, arrays, ref, tau, u, elapsed = self._record
        xx, xy = arrays.xx, arrays.xy
        x_des = _desired(arrays, ref)
        xdx, xdy = x_des.tolist()
        torque_qp = self._qp
        return StepDiagnostics(
            t,
            u,
            tau,
            np.array((xx, xy)),
            x_des,
            math.hypot(xdx - xx, xdy - xy),
            arrays.sigma_min(),
            arrays.momentum(),
            torque_qp.iterations,
            torque_qp.report.status_code,
            torque_qp.saturated(u),
            elapsed,
            torque_qp.report.refinement,
        )

    def record(self) -> StepRecord:
        """The last :meth:`torques` step as a :class:`StepRecord` (the rollout's lean path).

        Raises:
            RuntimeError: no :meth:`torques` step was made since the controller was
                built or reset.
        """
        if self._record is None:
            raise RuntimeError("no control step yet: call torques() first")
        t, arrays, ref, tau, u, elapsed = self._record
        # the PA² float step keeps its reference values, the numpy path its Reference
        x_des = arrays.reference[:2] if ref is None else tuple(ref.x.tolist())
        qp = self._qp
        return StepRecord(
            t,
            u,
            tau,
            (arrays.xx, arrays.xy),
            x_des,
            arrays.momentum(),
            qp.iterations,
            qp.report.status_code,
            elapsed,
            arrays.Jx,
            arrays.M[0],
        )

    def saturated(self, u: np.ndarray) -> np.ndarray:
        """Which torques of ``u`` (..., N−1) sit at a limit, within the QP's tolerance."""
        return self._qp.saturated(u)

    def torques(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Motor torques u (N−1,) in [N·m] at time ``t`` [s], state ``q`` [rad], ``dq`` [rad/s].

        The lean step: only what u needs (see the module docstring).

        Raises:
            ModelError: q or q̇ has the wrong shape.
            QPError: τ_osc is not finite (the QP answers for every finite τ_osc).
        """
        start = time.perf_counter()
        if not self._lean:
            return self._formed_step(t, q, dq, start)
        arrays, ref, tau, u = self._compute(t, q, dq)
        self._record = (t, arrays, ref, tau, u, time.perf_counter() - start)
        self._last = None
        return u

    def _formed_step(self, t: float, q: np.ndarray, v: np.ndarray, start: float) -> np.ndarray:
        """One step for any B: project the terms (any k), the law on the state, the QP."""
        state = project(self.robot.terms(q, v))
        ref = self.task.reference(t)
        tau = self._law.tau_osc(state, ref)
        torque_qp = self._qp
        self._problem = problem = torque_qp.build(state.P, tau)
        u = torque_qp.solve(problem)
        report = torque_qp.report
        self._formed = StepDiagnostics(
            t,
            u,
            tau,
            state.x,
            np.asarray(ref.x),
            float(np.linalg.norm(ref.x - state.x)),
            state.sigma_min(),
            float(np.linalg.norm(state.momentum)),
            torque_qp.iterations,
            report.status_code,
            torque_qp.saturated(u),
            time.perf_counter() - start,
            report.refinement,
        )
        return u

    def step(self, t: float, q: np.ndarray, dq: np.ndarray) -> ControlStep:
        """One control step at ``t`` [s], ``q`` [rad], ``dq`` [rad/s], with its diagnostics.

        Raises:
            RuntimeError: the robot is not a PA^(N-1) arm (use :meth:`torques` and
                :meth:`diagnostics` there).
        """
        if not self._lean:
            raise RuntimeError(
                "step() builds a PA^(N-1) arm's ControlStep; for this robot call torques() "
                "and then diagnostics()"
            )
        start = time.perf_counter()
        arrays, ref, tau, u = self._compute(t, q, dq)
        step = self._diagnose(t, arrays, ref, tau, u, None, start)
        self._record = None
        self._last = step
        return step

    def _compute(
        self, t: float, q: np.ndarray, dq: np.ndarray
    ) -> tuple[StepArrays | PA2StepArrays, Reference | None, np.ndarray, np.ndarray]:
        """The lean step: Pinocchio pass, P and J, the law's kernel, the QP's u (on floats
        for a PA² where :mod:`~pa_osc.core.pa2_kernel` covers the state)."""
        q = np.array(q, dtype=float)  # own copies: the step's arrays outlive the call
        dq = np.array(dq, dtype=float)
        if q.shape != self._shape or dq.shape != self._shape:
            self.robot.check_state(q, dq)  # raises ModelError naming the shape
        # the calls of RobotModel.pinocchio_pass, inline (one Python frame less)
        model, data, ee = self._model, self._data, self._ee
        M = pin.crba(model, data, q)
        C = pin.computeCoriolisMatrix(model, data, q, dq)
        xx, xy, _ = pin.updateFramePlacement(model, data, ee).translation.tolist()
        Jx = pin.getFrameJacobian(model, data, ee, _LOCAL_WORLD_ALIGNED)[:2]
        dJx = pin.getFrameJacobianTimeVariation(model, data, ee, _LOCAL_WORLD_ALIGNED)[:2]
        # after the Jacobian reads: computeMinverse runs a pass of its own on the data
        Minv = pin.computeMinverse(model, data, q) if self._inverse_inertia else None
        if self._pa2 is not None:
            values = self.task.reference_values(t)
            done = self._pa2(M, C, Jx, dJx, Minv, dq, xx, xy, values)
            if done is not None:
                problem, p1 = done
                self._problem = problem
                tau, u = problem.tau_osc, self._qp.solve(problem, checked=True)
                floats = PA2StepArrays(q, dq, M, C, xx, xy, Jx, dJx, Minv, p1, values)
                return floats, None, tau, u
            # declined: the matrix path, on the same reference (the task runs once a step)
            ref = Reference(np.array(values[:2]), np.array(values[2:4]), np.array(values[4:]))
        else:
            ref = self.task.reference(t)
        P = projector(M)[0]
        arrays = StepArrays(q, dq, M, C, xx, xy, Jx, dJx, Minv, P, Jx.dot(P))
        tau = self._law.tau_osc_arrays(arrays, ref)
        self._problem = problem = self._qp.build(P, tau)
        return arrays, ref, tau, self._qp.solve(problem)

    def _diagnose(
        self,
        t: float,
        record: StepArrays | PA2StepArrays,
        ref: Reference | None,
        tau: np.ndarray,
        u: np.ndarray,
        elapsed: float | None,
        start: float = 0.0,
    ) -> ControlStep:
        """The :class:`ControlStep` of a step whose QP was the last one solved."""
        arrays = record.full()
        xx, xy = arrays.xx, arrays.xy
        x_des = _desired(record, ref)
        xdx, xdy = x_des.tolist()
        err = math.hypot(xdx - xx, xdy - xy)
        sigma = record.sigma_min()
        p1 = record.momentum()
        problem = self._problem
        assert problem is not None  # the step's, solved last
        if problem.P is None:  # the float step's: no P, H its work array
            problem = problem._replace(H=problem.H.copy(), P=arrays.P)
        result = self._qp.result(u, problem)
        x = np.array((xx, xy))
        x.setflags(write=False)
        if elapsed is None:
            elapsed = time.perf_counter() - start
        return ControlStep(t, u, tau, x, x_des, err, sigma, p1, result, elapsed, arrays)


def _desired(record: StepArrays | PA2StepArrays, ref: Reference | None) -> np.ndarray:
    """x_d of a step: its :class:`Reference`'s, or from the float step's reference values."""
    if ref is not None:
        return ref.x
    assert isinstance(record, PA2StepArrays)  # only the float step keeps no Reference
    x_des = np.array(record.reference[:2])
    x_des.setflags(write=False)
    return x_des
