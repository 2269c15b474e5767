"""The floor of a control step: its Pinocchio and ProxQP calls alone (``pa-osc bench``)."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pinocchio as pin

from pa_osc.core.qp import QPSettings, proxqp_solver

__all__ = ["Floor"]

_LOCAL_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class Floor:
    """The floor at one state: exactly the library calls one lean control step makes.

    Pinocchio: the calls of :meth:`RobotModel.pinocchio_pass
    <pa_osc.core.model.RobotModel.pinocchio_pass>` (``crba``, ``computeCoriolisMatrix``,
    ``updateFramePlacement``, ``getFrameJacobian``, ``getFrameJacobianTimeVariation``),
    and ``computeMinverse`` when ``minverse`` is set (for a law that reads M⁻¹, as the
    inverse-dynamics law does). ProxQP: the ``init`` (first step) or ``update`` with
    ``update_preconditioner=False``, the ``solve`` and the reads of the status and the
    solution that :meth:`TorqueQP.solve <pa_osc.core.qp.TorqueQP.solve>` makes, on a
    solver of its own made by :func:`~pa_osc.core.qp.proxqp_solver` (the library's), fed
    the controller's H and g in the controller's order. ``tests/tools/test_bench.py`` checks
    the Pinocchio outputs equal the control step's.

    Args:
        robot: the arm.
        settings: the QP settings of the controller.
        lower: u_min in [N·m], (N−1,).
        upper: u_max in [N·m], (N−1,).
        minverse: include ``computeMinverse``.
    """

    def __init__(
        self,
        robot: Any,
        settings: QPSettings,
        lower: np.ndarray,
        upper: np.ndarray,
        minverse: bool = False,
    ) -> None:
        self.model = robot.model
        self.data = self.model.createData()
        self.ee = robot.ee_frame_id
        self.settings = settings
        self.lower, self.upper = lower, upper
        self.n_active = robot.n - 1
        self.minverse = minverse
        self.reset()

    def reset(self) -> None:
        """A fresh solver, as :meth:`OperationalSpaceController.reset` makes."""
        self.solver = proxqp_solver(self.n_active, self.settings)
        self.initialized = False

    def __call__(
        self, q: np.ndarray, dq: np.ndarray, H: np.ndarray, g: np.ndarray
    ) -> tuple[float, float, tuple[Any, ...]]:
        """(Pinocchio seconds, ProxQP seconds, the Pinocchio outputs) at one state."""
        model, data, ee, solver = self.model, self.data, self.ee, self.solver
        perf = time.perf_counter
        start = perf()
        M = pin.crba(model, data, q)
        C = pin.computeCoriolisMatrix(model, data, q, dq)
        x = pin.updateFramePlacement(model, data, ee).translation
        Jx = pin.getFrameJacobian(model, data, ee, _LOCAL_WORLD_ALIGNED)
        dJx = pin.getFrameJacobianTimeVariation(model, data, ee, _LOCAL_WORLD_ALIGNED)
        Minv = pin.computeMinverse(model, data, q) if self.minverse else None
        middle = perf()
        if self.initialized:
            solver.update(H=H, g=g, update_preconditioner=False)
        else:
            solver.init(H, g, None, None, None, None, None, self.lower, self.upper)
            self.initialized = True
        solver.solve()
        results = solver.results
        _ = (results.info.status, results.x)
        end = perf()
        return middle - start, end - middle, (M, C, x, Jx, dJx, Minv)
