"""The torque QP's solver: ProxQP dense, built once, updated in place, warm-started.

:class:`TorqueQP` builds the inspectable :class:`~pa_osc.core.qp.problem.TorqueQPProblem`
(:meth:`TorqueQP.build`) and solves it (:meth:`TorqueQP.solve`, the one solve: the
control step's and a user's). Every solve answers for finite data
(docs/mathematics.md, "Torque QP polish"):

* data far outside the box (‖g‖ ≫ ‖H‖·|u|max, e.g. τ_osc = 1e16 N·m) is scaled,
  H/s and g/s, before ProxQP sees it: the minimizer is the same, ProxQP's absolute
  tolerance is met;
* where ProxQP's u has an entry within :data:`~pa_osc.core.qp.polish.POLISH_BAND` of a
  bound, the answer is polished (:class:`~pa_osc.core.qp.polish.BoxPolish`), so u
  equals the bound exactly when the optimum lies on it;
* where ProxQP does not report success (MAX_ITER, …), the exact box solver answers
  alone (``status = "BOX_QP_SOLVED"``).

Only non-finite data raises :class:`~pa_osc.errors.QPError`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import proxsuite

from pa_osc.core.qp.polish import FLOAT_LIMIT, BoxPolish
from pa_osc.core.qp.problem import QPSettings, Selection, TorqueQPProblem, checked_limits
from pa_osc.core.qp.result import PROXQP_SOLVED, QPResult, SolveReport
from pa_osc.errors import QPError

__all__ = ["SCALE_RATIO", "TorqueQP", "proxqp_solver"]

SCALE_RATIO = 1e3
"""The data is scaled when ‖g‖ exceeds this many times max|H|·max|u_limit|."""

_SOLVED = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
_make_problem = TorqueQPProblem._make  # a little cheaper than the keyword-aware constructor


def proxqp_solver(m: int, settings: QPSettings) -> Any:
    """A ProxQP dense solver for m variables with box constraints and ``settings``.

    The one place the torque QP's solver is configured (tolerances, iteration cap,
    warm start from the previous result); :mod:`pa_osc.tools.bench` times the same one.

    Args:
        m: number of motors.
        settings: the QP settings.
    """
    solver = proxsuite.proxqp.dense.QP(m, 0, 0, True)
    solver_settings = solver.settings
    solver_settings.eps_abs = settings.eps_abs
    solver_settings.eps_rel = settings.eps_rel
    solver_settings.max_iter = int(settings.max_iter)
    solver_settings.verbose = False
    if settings.warm_start:
        solver_settings.initial_guess = (
            proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        )
    return solver


class TorqueQP:
    """The QP of eq. 26 for the motors B selects, built once and updated in place.

    Args:
        actuated: the actuated velocity indices, B's columns (m,): ``range(1, n)``
            for a PA^(N-1), the robot's ``actuated`` for a cyclic robot.
        lower: u_min in [N·m], (m,); every entry ≤ 0 ≤ upper.
        upper: u_max in [N·m], (m,).
        settings: mode, weight and tolerances.

    Attributes:
        report: the :class:`~pa_osc.core.qp.result.SolveReport` of the last solve.
        scale_threshold: the gᵀg above which the data is scaled before ProxQP (see
            :data:`SCALE_RATIO`).
    """

    def __init__(
        self,
        actuated: Sequence[int] | np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        settings: QPSettings | None = None,
    ) -> None:
        self.settings = settings or QPSettings()
        self.selection = Selection(actuated)
        self.actuated = self.selection.indices
        m = self.m = self.selection.m
        self.lower, self.upper = checked_limits(lower, upper, m)
        self._solver = proxqp_solver(m, self.settings)
        self._initialized = False
        self._solver_lower, self._solver_upper = self.lower, self.upper
        self._eye = np.eye(m)
        self._mode = self.settings.mode
        self._paper = self._mode == "paper"
        # ±2r as 0-d arrays: numpy multiplies an array by a 0-d array faster than by a
        # Python float (no scalar conversion), with the same IEEE product
        self._two_r = np.array(2.0 * self.settings.r)
        self._minus_two_r = np.array(-2.0 * self.settings.r)
        r2 = self._r2 = 2.0 * self.settings.r
        self._tol = 10 * self.settings.eps_abs + 1e-12
        self._saturation_bounds = (self.lower + self._tol, self.upper - self._tol)
        # |H| entries are ≤ 1 (exact: H = BᵀPB, P an orthogonal projector) or ≤ 1 + 2r
        # (paper); with |u| ≤ u_abs, scale when gᵀg > scale_threshold
        u_abs = float(max(np.abs(self.lower).max(), np.abs(self.upper).max()))
        self._h_abs = 1.0 + r2 if self._paper else 1.0
        self._scale_unit = self._h_abs * u_abs
        self.scale_threshold = (SCALE_RATIO * self._scale_unit) ** 2
        self._box = BoxPolish(self.lower, self.upper, self._scale_unit)
        self.report: SolveReport = PROXQP_SOLVED

    def build(self, P: np.ndarray, tau_osc: np.ndarray) -> TorqueQPProblem:
        """The QP for projector ``P`` (nv, nv) and desired force ``tau_osc`` (nv,) [N·m]."""
        selection = self.selection
        tau_osc = np.asarray(tau_osc, dtype=float)
        g = P[selection.rows].dot(tau_osc)  # Bᵀ P τ
        if self._paper:
            H = np.multiply(selection.block(P), self._two_r)
            H += self._eye
            g *= self._minus_two_r
        else:
            H = selection.block(P)  # Bᵀ P B (a view of P for a contiguous B), copied by ProxQP
            np.negative(g, out=g)
        return _make_problem((H, g, self.lower, self.upper, tau_osc, P, self._mode, self.actuated))

    def solve(self, problem: TorqueQPProblem, checked: bool = False) -> np.ndarray:
        """u (m,) in [N·m] for ``problem``, warm-started from the previous solve.

        How u was obtained is :attr:`report`; :meth:`result` gives the full
        :class:`~pa_osc.core.qp.result.QPResult`, until the next solve.

        Args:
            problem: the problem, from :meth:`build` (or made as it makes one).
            checked: the caller checked that the data is finite with gᵀg ≤
                :attr:`scale_threshold` and that the problem has this QP's limits (the
                PA² float step does, on floats): the screen is skipped.

        Raises:
            QPError: ``problem`` has non-finite data; carries the problem.
        """
        H, g, lower, upper = problem[:4]
        scale = 1.0
        if checked:
            own_limits = True
        else:
            own_limits = lower is self.lower and upper is self.upper
            # a NaN or inf anywhere reaches gᵀg: for a built problem H and g come from
            # the same P (g = ±c BᵀPτ), and a non-finite entry of H = c BᵀPB (+ I) or of
            # τ makes g non-finite; another problem's data is checked in full
            gg = g.dot(g)
            if not (gg <= self.scale_threshold and own_limits):  # large, inf, NaN, not own
                H, g, scale = self._screen(problem, gg, own_limits)
        solver = self._solver
        if self._initialized and lower is self._solver_lower and upper is self._solver_upper:
            solver.update(H=H, g=g, update_preconditioner=False)
        else:
            # First solve, or a problem with other limits: a fresh solver. Updating the
            # box in place is not enough: a warm start keeps the old active set's
            # multipliers, which pass ProxQP's residual test at the old solution.
            if self._initialized:
                solver = self._solver = proxqp_solver(self.m, self.settings)
            solver.init(H, g, None, None, None, None, None, lower, upper)
            self._initialized = True
            self._solver_lower, self._solver_upper = lower, upper
        solver.solve()
        results = solver.results
        x = results.x  # a view into the solver's storage: copied or replaced below
        box = self._box
        if results.info.status != _SOLVED:
            u, self.report = box.fallback(H, g, lower, upper, x, results.info.status.name, scale)
            return u
        if box.in_band(x, lower, upper, own_limits):
            structure = None
            P = problem.P
            if P is not None and self.m > FLOAT_LIMIT:
                # H/s = α I − β w wᵀ where B leaves one coordinate unactuated
                beta = (self._r2 if self._paper else 1.0) / scale
                alpha = 1.0 / scale + beta if self._paper else beta
                structure = self.selection.rank_one(P, alpha, beta)
            u, self.report = box.polish(H, g, lower, upper, x, scale, structure, own_limits)
            return u
        self.report = PROXQP_SOLVED if scale == 1.0 else SolveReport(scale=scale)
        return x.copy()  # every entry inside the band, so inside the box

    def _screen(
        self, problem: TorqueQPProblem, gg: float, own_limits: bool
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """(H, g, s) for ProxQP: the data checked, and divided by s where it lies far
        outside the box, so that ProxQP's absolute tolerance can be met (the same
        minimizer)."""
        H, g, lower, upper = problem[:4]
        if not own_limits or not math.isfinite(gg):
            self._check_finite(H, g, problem)
        scale = self._scale(g, gg, lower, upper, own_limits)
        if scale > 1.0:
            return H / scale, g / scale, scale
        return H, g, scale

    def _check_finite(self, H: np.ndarray, g: np.ndarray, problem: TorqueQPProblem) -> None:
        """Raise :class:`QPError` naming the cause if H or g has a NaN or an infinity."""
        if np.isfinite(H).all() and np.isfinite(g).all():
            return  # finite data whose gᵀg overflowed: it is scaled
        raise QPError(
            "the torque QP has non-finite data (τ_osc or P contains NaN or inf); "
            "the state or the law diverged: check the gains, the time step and "
            "whether the arm passed through a singularity",
            problem=problem,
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
            unit = self._h_abs * float(max(np.abs(lower).max(), np.abs(upper).max()))
        if gg <= (SCALE_RATIO * unit) ** 2:
            return 1.0
        if math.isfinite(gg):
            return math.sqrt(gg) / unit
        return float(np.abs(g).max()) / unit  # gᵀg overflowed

    @property
    def iterations(self) -> int:
        """ProxQP's iterations in the last solve."""
        return int(self._solver.results.info.iter)

    def saturated(self, u: np.ndarray) -> np.ndarray:
        """Which torques sit at a limit (within the QP's tolerance): ``u`` (..., m) → bool."""
        lower_tol, upper_tol = self._saturation_bounds
        return (u <= lower_tol) | (u >= upper_tol)

    def result(self, u: np.ndarray, problem: TorqueQPProblem) -> QPResult:
        """The :class:`~pa_osc.core.qp.result.QPResult` of the last solve, which answered
        ``u`` to ``problem``."""
        info = self._solver.results.info
        report = self.report
        if problem.lower is self.lower and problem.upper is self.upper:
            lower_tol, upper_tol = self._saturation_bounds
        else:
            lower_tol, upper_tol = problem.lower + self._tol, problem.upper - self._tol
        return QPResult(
            u,
            report.status,
            report.status_code,
            int(info.iter),
            float(info.pri_res),
            float(info.dua_res),
            (u <= lower_tol) | (u >= upper_tol),
            problem,
            report.refinement,
            report.proxqp_status,
            report.scale,
            report.polish_shift(u, problem.lower, problem.upper),
        )
