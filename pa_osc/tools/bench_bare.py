"""The bare step: the floor's calls and the fewest numpy operations a step needs.

The floor (:class:`~pa_osc.tools.bench_floor.Floor`) times the library calls alone. A
step also pays for the arithmetic between them, and in Python each numpy operation on
a short array costs about as much as a small Pinocchio call. :class:`BareStep` times a
step cut to that arithmetic: own copies of q and q̇, the Pinocchio pass, P and J, the
law's products (eq. 15, or eq. 20 with the plain 2×2 inverse and τ0 = 0), the QP's g,
ProxQP, and a copy of its answer. It has no checks, no polish onto the box, no robust
inverse, no null-space term and no record for the diagnostics. Its ratio to the floor
is therefore a lower bound for any step in Python that keeps these calls, and the
margin between it and the real step is what those features cost
(docs/performance.md, "The bare step").
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pinocchio as pin

from pa_osc.core.projection import projector
from pa_osc.core.qp import QPSettings, proxqp_solver

__all__ = ["BareStep"]

_LOCAL_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class BareStep:
    """The bare control step of one benchmark case (B = [0; I], the QP data of its mode).

    Args:
        robot: the arm.
        law: ``"pd"`` or ``"id"``.
        kp: the position gain (a scalar gain: the benchmark's Kp = kp I).
        kd: the velocity gain (Kd = kd I).
        task: the end-effector reference.
        settings: the QP settings (mode, r, tolerances).
        lower: u_min in [N·m], (N−1,).
        upper: u_max in [N·m], (N−1,).
    """

    def __init__(
        self,
        robot: Any,
        law: str,
        kp: float,
        kd: float,
        task: Any,
        settings: QPSettings,
        lower: np.ndarray,
        upper: np.ndarray,
    ) -> None:
        self.model = robot.model
        self.data = self.model.createData()
        self.ee = robot.ee_frame_id
        self.kp, self.kd = float(kp), float(kd)
        self.task = task
        self.law = law
        self.settings = settings
        self.lower, self.upper = lower, upper
        self.n = robot.n
        self.paper = settings.mode == "paper"
        self.eye_active = np.eye(robot.n - 1)
        self.H = np.empty((robot.n - 1, robot.n - 1))
        self.two_r, self.minus_two_r = np.array(2.0 * settings.r), np.array(-2.0 * settings.r)
        self.reset()

    def reset(self) -> None:
        """A fresh solver (the first step initializes it, as the controller's does)."""
        self.solver = proxqp_solver(self.n - 1, self.settings)
        self.initialized = False

    def __call__(self, t: float, q: np.ndarray, dq: np.ndarray) -> tuple[float, np.ndarray]:
        """(seconds, u) of one bare step at ``t`` [s], ``q`` [rad], ``dq`` [rad/s]."""
        start = time.perf_counter()
        u = self._pd(t, q, dq) if self.law == "pd" else self._id(t, q, dq)
        return time.perf_counter() - start, u

    def _pd(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Eq. 15: τ = Jᵀ (Kp e − Kd Jx q̇)."""
        q, dq = np.array(q, dtype=float), np.array(dq, dtype=float)
        model, data, ee = self.model, self.data, self.ee
        M = pin.crba(model, data, q)
        pin.computeCoriolisMatrix(model, data, q, dq)
        xx, xy, _ = pin.updateFramePlacement(model, data, ee).translation.tolist()
        Jx = pin.getFrameJacobian(model, data, ee, _LOCAL_WORLD_ALIGNED)[:2]
        pin.getFrameJacobianTimeVariation(model, data, ee, _LOCAL_WORLD_ALIGNED)
        P = projector(M)[0]
        xdx, xdy = self.task.reference(t).x.tolist()
        vx, vy = Jx.dot(dq).tolist()
        kp, kd = self.kp, self.kd
        tau = Jx.dot(P).T.dot((kp * (xdx - xx) - kd * vx, kp * (xdy - xy) - kd * vy))
        return self._solve(P, tau)

    def _id(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Eq. 20 with τ0 = 0 and the plain inverse: τ = Jᵀ Λ (ẍ_d + Kd ė + Kp e + …)."""
        q, dq = np.array(q, dtype=float), np.array(dq, dtype=float)
        model, data, ee = self.model, self.data, self.ee
        M = pin.crba(model, data, q)
        C = pin.computeCoriolisMatrix(model, data, q, dq)
        xx, xy, _ = pin.updateFramePlacement(model, data, ee).translation.tolist()
        Jx = pin.getFrameJacobian(model, data, ee, _LOCAL_WORLD_ALIGNED)[:2]
        dJx = pin.getFrameJacobianTimeVariation(model, data, ee, _LOCAL_WORLD_ALIGNED)[:2]
        Minv = pin.computeMinverse(model, data, q)
        P = projector(M)[0]
        ref = self.task.reference(t)
        h = C.dot(dq)
        JM = Jx.dot(Minv)
        (r00, r01), (_, r11) = JM.dot(Jx.T).tolist()
        jx, jy = Jx.item(0, 0), Jx.item(1, 0)
        m = 1.0 / M.item(0, 0)
        g00, g01, g11 = r00 - jx * jx * m, r01 - jx * jy * m, r11 - jy * jy * m  # Jx N_c Jxᵀ
        det = g00 * g11 - g01 * g01
        l00, l01, l11 = g11 / det, -g01 / det, g00 / det
        k = C[:, 0].dot(dq).item() * m  # (Ȧ q̇ − h₁)/M₁₁
        bx, by = JM.dot(h).tolist()
        djx, djy = dJx.dot(dq).tolist()
        vx, vy = Jx.dot(dq).tolist()
        (xdx, xdy), (dxx, dxy), (ax, ay) = ref.x.tolist(), ref.dx.tolist(), ref.ddx.tolist()
        kp, kd = self.kp, self.kd
        fx = ax + kd * (dxx - vx) + kp * (xdx - xx) + bx - djx + jx * k
        fy = ay + kd * (dxy - vy) + kp * (xdy - xy) + by - djy + jy * k
        tau = Jx.dot(P).T.dot((l00 * fx + l01 * fy, l01 * fx + l11 * fy))
        return self._solve(P, tau)

    def _solve(self, P: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """H and g of the mode (paper: I + 2r P[1:, 1:] and −2r (P τ)[1:]; exact: P[1:, 1:]
        and −(P τ)[1:]), ProxQP, its answer copied."""
        g = P[1:].dot(tau)
        if self.paper:
            H = self.H
            np.multiply(P[1:, 1:], self.two_r, out=H)
            H += self.eye_active
            g *= self.minus_two_r
        else:
            H = P[1:, 1:]
            np.negative(g, out=g)
        solver = self.solver
        if self.initialized:
            solver.update(H=H, g=g, update_preconditioner=False)
        else:
            solver.init(H, g, None, None, None, None, None, self.lower, self.upper)
            self.initialized = True
        solver.solve()
        results = solver.results
        _ = results.info.status
        return results.x.copy()
