"""The torque QP (paper eq. 26) on ProxQP dense: τ_osc → motor torques u within limits.

Two modes:

* ``"paper"`` — eq. 26 as printed::

      min_u ½‖u‖² + r (Bu − τ)ᵀ P (Bu − τ)   s.t.  u_min ≤ u ≤ u_max
      H = I + 2r BᵀPB,  g = −2r BᵀPτ

  The ½‖u‖² damping shrinks u, so P(Bu − τ) ≠ 0 even far from the limits: the
  bias grows as r falls. Right when smaller torques matter more than exact
  realization (the paper's tuning, hardware with noisy τ).

* ``"exact"`` — realize the law exactly where the limits allow: minimize
  ‖P(Bu − τ)‖² first, then ‖u‖ among its minimizers. Because P B has full column
  rank N−1 (A's first entry M₁₁ > 0), BᵀPB is positive definite and the first
  stage has a unique minimizer in the box, so the second stage never has a
  choice to make; the QP is ``H = BᵀPB, g = −BᵀPτ`` (eq. 26 in the limit r → ∞,
  rescaled). Without active limits it gives P B u = P τ exactly. Right for
  reproducing the closed-loop properties of the laws (ë + Kd ė + Kp e = 0).

Every solve answers for finite data (docs/mathematics.md, "Torque QP polish"):

* data far outside the box (‖g‖ ≫ ‖H‖·|u|max, e.g. τ_osc = 1e16 N·m) is scaled,
  H/s and g/s, before ProxQP sees it: the minimizer is the same, ProxQP's absolute
  tolerance is met;
* where ProxQP's u has an entry within :data:`POLISH_BAND` of a bound, the answer is
  polished by :func:`~pa_osc.core.box_qp.solve_box_qp` (the active set from ProxQP's
  solution, the reduced system solved exactly, KKT verified), so u equals the bound
  exactly when the optimum lies on it;
* where ProxQP does not report success (MAX_ITER, …), the exact box solver answers
  alone (``status = "BOX_QP_SOLVED"``).

Only non-finite data raises :class:`QPError`. The QP is built once per controller and
updated in place with a warm start.
:meth:`TorqueQP.build` returns the inspectable :class:`TorqueQPProblem`;
:meth:`TorqueQP.solve` solves it; :meth:`TorqueQP.solve_u` is the control step's lean
path (the same arithmetic, u only, no result objects). See docs/mathematics.md,
"Torque QP".
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np
import proxsuite

from pa_osc.core.proxqp import proxqp_solver
from pa_osc.core.qp_polish import POLISH_BAND, REFINEMENTS, BoxPolish
from pa_osc.core.qp_values import (
    QP_MODES,
    STATUS_CODES,
    QPResult,
    QPSettings,
    TorqueQPProblem,
    checked_limits,
)
from pa_osc.errors import QPError

__all__ = [
    "POLISH_BAND",
    "QP_MODES",
    "REFINEMENTS",
    "SCALE_RATIO",
    "QPResult",
    "QPSettings",
    "TorqueQP",
    "TorqueQPProblem",
    "proxqp_solver",
]


SCALE_RATIO = 1e3
"""The data is scaled when ‖g‖ exceeds this many times max|H|·max|u_limit|."""


_SOLVED = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
_PROXQP_REPORT: tuple[str, str, str, float, Any] = ("PROXQP_SOLVED", "", "PROXQP_SOLVED", 1.0, 0)


class TorqueQP:
    """The QP of eq. 26 for an arm with N−1 motors, built once and updated in place.

    Args:
        n_active: number of motors N−1.
        lower: u_min in [N·m], (N−1,); every entry ≤ 0 ≤ upper.
        upper: u_max in [N·m], (N−1,).
        settings: mode, weight and tolerances.
    """

    RANK_ONE_HESSIAN: ClassVar[bool] = True
    """H = BᵀPB is the identity plus a rank-one term for B = [0; I] (the polish uses it)."""

    def __init__(
        self,
        n_active: int,
        lower: np.ndarray,
        upper: np.ndarray,
        settings: QPSettings | None = None,
    ) -> None:
        self.settings = settings or QPSettings()
        self.n_active = n_active
        self.lower, self.upper = checked_limits(lower, upper, n_active)
        self._solver = proxqp_solver(n_active, self.settings)
        self._initialized = False
        self._solver_lower, self._solver_upper = self.lower, self.upper
        self._eye = np.eye(n_active)
        self._paper = self.settings.mode == "paper"
        # ±2r as 0-d arrays: numpy multiplies an array by a 0-d array faster than by a
        # Python float (no scalar conversion), with the same IEEE product
        self._two_r = np.array(2.0 * self.settings.r)
        self._minus_two_r = np.array(-2.0 * self.settings.r)
        self._tol = 10 * self.settings.eps_abs + 1e-12
        self._saturation_bounds = (self.lower + self._tol, self.upper - self._tol)
        self._H = np.empty((n_active, n_active))  # the lean path's Hessian, filled in place
        self._lean: tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray] = (
            np.zeros(0),
        ) * 4
        # |H| entries are ≤ 1 (exact: H = P[1:, 1:], P an orthogonal projector) or
        # ≤ 1 + 2r (paper); with |u| ≤ u_abs, scale when gᵀg > _scale_threshold
        u_abs = float(max(np.abs(self.lower).max(), np.abs(self.upper).max()))
        h_abs = 1.0 + 2.0 * self.settings.r if self._paper else 1.0
        self._scale_unit = h_abs * u_abs
        self._scale_threshold = (SCALE_RATIO * self._scale_unit) ** 2
        self._box = BoxPolish(
            self.lower, self.upper, self.settings, self._scale_unit, self.RANK_ONE_HESSIAN
        )
        # the last solve's (status, refinement, ProxQP status, scale, ProxQP's clipped u
        # when the polish or the fallback replaced it: None for a non-finite iterate)
        self._report: tuple[str, str, str, float, Any] = _PROXQP_REPORT

    def _fill(self, P: np.ndarray, tau_osc: np.ndarray, H: np.ndarray) -> np.ndarray:
        """H of the mode into ``H`` (in place); g as a fresh array."""
        # B = [0; I] selects the active joints: Bᵀ P B = P[1:, 1:], Bᵀ P τ = (P τ)[1:]
        g = P[1:].dot(tau_osc)
        if self._paper:
            np.multiply(P[1:, 1:], self._two_r, out=H)
            H += self._eye
            g *= self._minus_two_r
        else:
            H[...] = P[1:, 1:]
            np.negative(g, out=g)
        return g

    def build(self, P: np.ndarray, tau_osc: np.ndarray) -> TorqueQPProblem:
        """The QP for projector ``P`` (N, N) and desired force ``tau_osc`` (N,) [N·m]."""
        tau_osc = np.asarray(tau_osc, dtype=float)
        H = np.empty((self.n_active, self.n_active))
        g = self._fill(P, tau_osc, H)
        return TorqueQPProblem(H, g, self.lower, self.upper, tau_osc, P, self.settings.mode)

    def solve(self, problem: TorqueQPProblem) -> QPResult:
        """Solve ``problem`` with ProxQP, warm-started from the previous solve.

        Raises:
            QPError: ``problem`` has non-finite data; carries the problem.
        """
        u = self._solve(
            problem.H, problem.g, problem.lower, problem.upper, problem.P, problem.tau_osc, problem
        )
        return self.result(u, problem)

    def solve_u(self, P: np.ndarray, tau_osc: np.ndarray) -> np.ndarray:
        """u (N−1,) in [N·m] for ``P`` and ``tau_osc``: :meth:`build` + :meth:`solve`, lean.

        The same arithmetic and solver calls, without the result objects; read the
        solver's report with :meth:`result` before the next solve.

        Raises:
            QPError: non-finite data; carries the problem.
        """
        H, g = self._lean_data(P, tau_osc)
        self._lean = (H, g, P, tau_osc)
        return self._solve(H, g, self.lower, self.upper, P, tau_osc, None)

    def solve_data(self, H: np.ndarray, g: np.ndarray, tau_osc: np.ndarray) -> np.ndarray:
        """u (N−1,) in [N·m] for H and g that the caller built as this QP's mode builds them.

        The lean path of :class:`~pa_osc.core.pa2_kernel.PA2Kernel`, which computes H
        and g on floats: the data must be finite with gᵀg below :attr:`scale_threshold`
        (the kernel checks it). :meth:`last_result` then needs the step's P.
        """
        self._lean = (H, g, None, tau_osc)
        return self._solve(H, g, self.lower, self.upper, None, tau_osc, None, screened=True)

    @property
    def scale_threshold(self) -> float:
        """The gᵀg above which the data is scaled before ProxQP (see :data:`SCALE_RATIO`)."""
        return self._scale_threshold

    def _lean_data(self, P: np.ndarray, tau_osc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """H and g of the lean path: :meth:`_fill` into the work array, except that the
        exact mode's H is P[1:, 1:] itself (a view, which ProxQP copies on update)."""
        if self._paper:
            return self._H, self._fill(P, tau_osc, self._H)
        g = P[1:].dot(tau_osc)
        np.negative(g, out=g)
        return P[1:, 1:], g

    def last_result(self, u: np.ndarray, P: np.ndarray | None = None) -> QPResult:
        """The :class:`QPResult` of the last :meth:`solve_u` or :meth:`solve_data`, whose
        solution was ``u`` (after :meth:`solve_data`, ``P`` is the step's projector)."""
        H, g, lean_P, tau_osc = self._lean
        projector = lean_P if lean_P is not None else P
        if projector is None:
            raise ValueError("last_result after solve_data needs the step's projector P")
        return self.result(u, self._problem(H, g, projector, tau_osc))

    def _solve(
        self,
        H: np.ndarray,
        g: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        P: np.ndarray | None,
        tau_osc: np.ndarray,
        problem: TorqueQPProblem | None,
        screened: bool = False,
    ) -> np.ndarray:
        # a NaN or inf anywhere in H or g reaches gᵀHg: a cheap screen before the exact
        # test. On the lean path H and g come from the same P (g = ±c P[1:] τ), and a
        # non-finite entry of H = c P[1:, 1:] (+ I) or of τ makes g non-finite: gᵀg is enough.
        scale = 1.0
        if screened:  # finite, with gᵀg below the threshold: the caller checked
            own_limits, checks = True, False
        elif problem is None:  # the lean path: own limits; gᵀg is the screen and the scale test
            own_limits = True
            gg = g.dot(g)
            checks = not gg <= self._scale_threshold  # large, inf or NaN
            if checks and not math.isfinite(gg):
                self._check_finite(H, g, P, tau_osc, problem)
        else:
            if not math.isfinite(g.dot(H.dot(g))):
                self._check_finite(H, g, P, tau_osc, problem)
            own_limits = lower is self.lower and upper is self.upper
            gg = g.dot(g)
            checks = not gg <= self._scale_threshold or not own_limits
        if checks:
            # far outside the box: divide by s so that ProxQP's absolute tolerance can
            # be met (the same minimizer)
            scale = self._scale(g, gg, lower, upper, own_limits)
            if scale > 1.0:
                H, g = H / scale, g / scale
        solver = self._solver
        if self._initialized and lower is self._solver_lower and upper is self._solver_upper:
            solver.update(H=H, g=g, update_preconditioner=False)
        else:
            # First solve, or a problem built with other limits: a fresh solver. Updating
            # the box in place is not enough: a warm start keeps the old active set's
            # multipliers, which pass ProxQP's residual test at the old solution.
            if self._initialized:
                solver = self._solver = proxqp_solver(self.n_active, self.settings)
            solver.init(H, g, None, None, None, None, None, lower, upper)
            self._initialized = True
            self._solver_lower, self._solver_upper = lower, upper
        solver.solve()
        results = solver.results
        x = results.x  # a view into the solver's storage: copied or clipped below
        box = self._box
        if results.info.status != _SOLVED:
            u = np.minimum(np.maximum(x, lower), upper)
            u, self._report = box.fallback(H, g, lower, upper, u, results.info.status.name, scale)
            return u
        if box.in_band(x, lower, upper, own_limits):
            # the solver's x is kept in the report for result() until the next solve
            u, self._report = box.polish(H, g, lower, upper, x, scale, P, own_limits)
            return u
        self._report = _PROXQP_REPORT if scale == 1.0 else (*_PROXQP_REPORT[:3], scale, 0)
        return x.copy()  # every entry inside the band, so inside the box

    def _check_finite(
        self,
        H: np.ndarray,
        g: np.ndarray,
        P: np.ndarray | None,
        tau_osc: np.ndarray,
        problem: TorqueQPProblem | None,
    ) -> None:
        """Raise :class:`QPError` naming the cause if H or g has a NaN or an infinity."""
        if np.isfinite(H).all() and np.isfinite(g).all():
            return  # finite data whose gᵀg overflowed: it is scaled
        raise QPError(
            "the torque QP has non-finite data (τ_osc or P contains NaN or inf); "
            "the state or the law diverged: check the gains, the time step and "
            "whether the arm passed through a singularity",
            problem=problem or (None if P is None else self._problem(H, g, P, tau_osc)),
            status="INVALID_DATA",
        )

    def _scale(
        self, g: np.ndarray, gg: float, lower: np.ndarray, upper: np.ndarray, own_limits: bool
    ) -> float:
        """s = ‖g‖ / unit when ‖g‖ > SCALE_RATIO · unit, else 1.

        unit = max|H| bound × max|u_limit| (see ``__init__``): after the division
        ‖g/s‖ = unit, the scale of a problem whose optimum is near the box.
        """
        unit = self._scale_unit
        if not own_limits:
            h_abs = 1.0 + 2.0 * self.settings.r if self._paper else 1.0
            unit = h_abs * float(max(np.abs(lower).max(), np.abs(upper).max()))
        if gg <= (SCALE_RATIO * unit) ** 2:
            return 1.0
        if math.isfinite(gg):
            return math.sqrt(gg) / unit
        return float(np.abs(g).max()) / unit  # gᵀg overflowed

    def _problem(
        self, H: np.ndarray, g: np.ndarray, P: np.ndarray, tau_osc: np.ndarray
    ) -> TorqueQPProblem:
        """The lean path's problem as a value (H copied out of the work array)."""
        return TorqueQPProblem(H.copy(), g, self.lower, self.upper, tau_osc, P, self.settings.mode)

    def last_report(self, u: np.ndarray) -> tuple[int, int, np.ndarray]:
        """(iterations, status code, saturated) of the last :meth:`solve_u`, whose u was ``u``."""
        iterations, status_code = self.last_counts()
        return iterations, status_code, self.saturated(u)

    def last_counts(self) -> tuple[int, int]:
        """(iterations, status code) of the last solve: :meth:`last_report` without the
        saturation mask (which :meth:`saturated` gives for many u at once)."""
        return int(self._solver.results.info.iter), STATUS_CODES.get(self._report[0], -1)

    def saturated(self, u: np.ndarray) -> np.ndarray:
        """Which torques sit at a limit (within the QP's tolerance): ``u`` (..., N−1) → bool."""
        lower_tol, upper_tol = self._saturation_bounds
        return (u <= lower_tol) | (u >= upper_tol)

    @property
    def last_refinement(self) -> str:
        """How the last solve's u was obtained: ``""``, ``"polished"`` or ``"fallback"``."""
        return self._report[1]

    def result(self, u: np.ndarray, problem: TorqueQPProblem) -> QPResult:
        """The :class:`QPResult` of the last solve, whose solution is ``u``, for ``problem``."""
        info = self._solver.results.info
        status, refinement, proxqp_status, scale, raw = self._report
        if isinstance(raw, np.ndarray):  # ProxQP's answer, clipped to the box
            clipped = np.minimum(np.maximum(raw, problem.lower), problem.upper)
            shift = float(np.abs(u - clipped).max())
        else:
            shift = math.inf if raw is None else 0.0
        if problem.lower is self.lower and problem.upper is self.upper:
            lower_tol, upper_tol = self._saturation_bounds
        else:
            lower_tol, upper_tol = problem.lower + self._tol, problem.upper - self._tol
        return QPResult(
            u,
            status,
            STATUS_CODES.get(status, -1),
            int(info.iter),
            float(info.pri_res),
            float(info.dua_res),
            (u <= lower_tol) | (u >= upper_tol),
            problem,
            refinement,
            proxqp_status,
            scale,
            shift,
        )

    def __call__(self, P: np.ndarray, tau_osc: np.ndarray) -> QPResult:
        """Build and solve in one call."""
        return self.solve(self.build(P, tau_osc))
