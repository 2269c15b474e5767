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

The QP is built once per controller and updated in place with a warm start.
:meth:`TorqueQP.build` returns the inspectable :class:`TorqueQPProblem`;
:meth:`TorqueQP.solve` solves it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import proxsuite

from pa_osc.errors import ConfigError, QPError

__all__ = ["QP_MODES", "QPResult", "QPSettings", "TorqueQP", "TorqueQPProblem"]

QP_MODES = ("paper", "exact")

_STATUS_CODES = {
    "PROXQP_SOLVED": 0,
    "PROXQP_MAX_ITER_REACHED": 1,
    "PROXQP_PRIMAL_INFEASIBLE": 2,
    "PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE": 3,
    "PROXQP_DUAL_INFEASIBLE": 4,
    "PROXQP_NOT_RUN": 5,
}


@dataclass(frozen=True)
class QPSettings:
    """Settings of the torque QP.

    Attributes:
        r: weight r > 0 of the realization error in paper mode (dimensionless).
        mode: ``"paper"`` or ``"exact"`` (see the module docstring).
        eps_abs: ProxQP absolute tolerance on the residuals.
        eps_rel: ProxQP relative tolerance.
        max_iter: ProxQP iteration cap; reaching it raises :class:`QPError`.
        warm_start: start each solve from the previous solution.
    """

    r: float = 1.0
    mode: str = "paper"
    eps_abs: float = 1e-10
    eps_rel: float = 0.0
    max_iter: int = 1000
    warm_start: bool = True

    def __post_init__(self) -> None:
        if self.mode not in QP_MODES:
            raise ConfigError(f"qp mode {self.mode!r} is not one of {', '.join(QP_MODES)}")
        if not (np.isfinite(self.r) and self.r > 0):
            raise ConfigError(f"qp weight r must be a finite number > 0, got {self.r!r}")
        if not self.eps_abs > 0 or self.eps_rel < 0:
            raise ConfigError(
                f"qp tolerances must be eps_abs > 0 and eps_rel ≥ 0, got {self.eps_abs}, "
                f"{self.eps_rel}"
            )
        if int(self.max_iter) < 1:
            raise ConfigError(f"qp max_iter must be ≥ 1, got {self.max_iter}")


@dataclass(frozen=True, init=False)
class TorqueQPProblem:
    """One instance of the QP: min ½ uᵀHu + gᵀu s.t. lower ≤ u ≤ upper.

    Attributes:
        H: Hessian, (N−1, N−1).
        g: linear term, (N−1,).
        lower: u_min in [N·m], (N−1,).
        upper: u_max in [N·m], (N−1,).
        tau_osc: the desired generalized force in [N·m], (N,).
        P: the projector it was built with, (N, N).
        mode: "paper" or "exact".
    """

    H: np.ndarray
    g: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    tau_osc: np.ndarray
    P: np.ndarray
    mode: str

    def __init__(
        self,
        H: np.ndarray,
        g: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        tau_osc: np.ndarray,
        P: np.ndarray,
        mode: str,
    ) -> None:
        # written straight into __dict__: the same frozen instance the generated
        # __init__ builds through object.__setattr__, field by field, at twice the cost
        self.__dict__.update(H=H, g=g, lower=lower, upper=upper, tau_osc=tau_osc, P=P, mode=mode)


@dataclass(frozen=True, init=False)
class QPResult:
    """Solution of one torque QP.

    Attributes:
        u: motor torques in [N·m], (N−1,), inside the limits.
        status: ProxQP status name (``PROXQP_SOLVED`` on success).
        status_code: 0 for solved; see ``_STATUS_CODES``.
        iterations: ProxQP iterations.
        primal_residual: ProxQP's primal residual.
        dual_residual: ProxQP's dual residual.
        realized: P(Bu − τ_osc) in [N·m], (N,): zero when the law is realized exactly.
        saturated: which torques sit at a limit (within tolerance), (N−1,) bool.

    :meth:`TorqueQP.solve` computes ``realized`` on first access (the control loop does
    not read it); it reads the same either way. Constructing the class directly takes
    all fields.
    """

    u: np.ndarray
    status: str
    status_code: int
    iterations: int
    primal_residual: float
    dual_residual: float
    realized: np.ndarray
    saturated: np.ndarray

    def __init__(
        self,
        u: np.ndarray,
        status: str,
        status_code: int,
        iterations: int,
        primal_residual: float,
        dual_residual: float,
        realized: np.ndarray,
        saturated: np.ndarray,
    ) -> None:
        # written straight into __dict__: the same frozen instance the generated
        # __init__ builds through object.__setattr__, field by field, at twice the cost
        self.__dict__.update(
            u=u,
            status=status,
            status_code=status_code,
            iterations=iterations,
            primal_residual=primal_residual,
            dual_residual=dual_residual,
            realized=realized,
            saturated=saturated,
        )

    def __getattr__(self, name: str) -> np.ndarray:
        # called only for attributes not in __dict__: realized, deferred by TorqueQP.solve
        fields = self.__dict__
        if name == "realized" and "_realize" in fields:
            P, B, tau_osc = fields.pop("_realize")
            realized = P.dot(B.dot(fields["u"]) - tau_osc)
            fields["realized"] = realized
            return realized
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    @property
    def realization_error(self) -> float:
        """‖P(Bu − τ_osc)‖ in [N·m]."""
        return float(np.linalg.norm(self.realized))


class TorqueQP:
    """The QP of eq. 26 for an arm with N−1 motors, built once and updated in place.

    Args:
        n_active: number of motors N−1.
        lower: u_min in [N·m], (N−1,); every entry ≤ 0 ≤ upper.
        upper: u_max in [N·m], (N−1,).
        settings: mode, weight and tolerances.
    """

    def __init__(
        self,
        n_active: int,
        lower: np.ndarray,
        upper: np.ndarray,
        settings: QPSettings | None = None,
    ) -> None:
        self.settings = settings or QPSettings()
        self.n_active = n_active
        self.lower, self.upper = self._check_limits(lower, upper, n_active)
        self._solver = self._new_solver()
        self._initialized = False
        self._solver_lower, self._solver_upper = self.lower, self.upper
        self._B = np.vstack([np.zeros((1, n_active)), np.eye(n_active)])
        self._eye = np.eye(n_active)
        # ±2r as 0-d arrays: numpy multiplies an array by a 0-d array faster than by a
        # Python float (no scalar conversion), with the same IEEE product
        self._two_r = np.array(2.0 * self.settings.r)
        self._minus_two_r = np.array(-2.0 * self.settings.r)
        tol = 10 * self.settings.eps_abs + 1e-12
        self._saturation_bounds = (self.lower + tol, self.upper - tol)

    def _new_solver(self) -> Any:
        """A ProxQP dense solver with box constraints and this QP's settings."""
        solver = proxsuite.proxqp.dense.QP(self.n_active, 0, 0, True)
        solver_settings = solver.settings
        solver_settings.eps_abs = self.settings.eps_abs
        solver_settings.eps_rel = self.settings.eps_rel
        solver_settings.max_iter = int(self.settings.max_iter)
        solver_settings.verbose = False
        if self.settings.warm_start:
            solver_settings.initial_guess = (
                proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            )
        return solver

    @staticmethod
    def _check_limits(
        lower: np.ndarray, upper: np.ndarray, n_active: int
    ) -> tuple[np.ndarray, np.ndarray]:
        lower = np.array(lower, dtype=float).reshape(-1)
        upper = np.array(upper, dtype=float).reshape(-1)
        if lower.shape != (n_active,) or upper.shape != (n_active,):
            raise ConfigError(
                f"torque limits need {n_active} entries each (one per motor), got "
                f"{lower.shape[0]} and {upper.shape[0]}"
            )
        if np.any(lower > 0) or np.any(upper < 0) or np.any(lower >= upper):
            raise ConfigError(
                f"torque limits must satisfy u_min ≤ 0 ≤ u_max and u_min < u_max, got "
                f"u_min = {lower.tolist()}, u_max = {upper.tolist()} [N·m]; "
                "give the limits as (−|u|max, +|u|max)"
            )
        lower.flags.writeable = False
        upper.flags.writeable = False
        return lower, upper

    def build(self, P: np.ndarray, tau_osc: np.ndarray) -> TorqueQPProblem:
        """The QP for projector ``P`` (N, N) and desired force ``tau_osc`` (N,) [N·m]."""
        tau_osc = np.asarray(tau_osc, dtype=float)
        # B = [0; I] selects the active joints: Bᵀ P B = P[1:, 1:], Bᵀ P τ = (P τ)[1:]
        BtPB = P[1:, 1:]
        BtPtau = P[1:].dot(tau_osc)
        if self.settings.mode == "paper":
            H = self._two_r * BtPB
            H += self._eye
            g = BtPtau
            g *= self._minus_two_r
        else:
            H = BtPB.copy()
            g = np.negative(BtPtau, out=BtPtau)
        return TorqueQPProblem(H, g, self.lower, self.upper, tau_osc, P, self.settings.mode)

    def solve(self, problem: TorqueQPProblem) -> QPResult:
        """Solve ``problem`` with ProxQP, warm-started from the previous solve.

        Raises:
            QPError: the solver did not report success; carries the problem.
        """
        # a NaN or inf anywhere in H or g reaches gᵀHg: a cheap screen before the exact test
        if not math.isfinite(problem.g.dot(problem.H.dot(problem.g))) and not (
            np.isfinite(problem.H).all() and np.isfinite(problem.g).all()
        ):
            raise QPError(
                "the torque QP has non-finite data (τ_osc or P contains NaN or inf); "
                "the state or the law diverged: check the gains, the time step and "
                "whether the arm passed through a singularity",
                problem=problem,
                status="INVALID_DATA",
            )
        same_box = problem.lower is self._solver_lower and problem.upper is self._solver_upper
        if self._initialized and same_box:
            solver = self._solver
            solver.update(H=problem.H, g=problem.g, update_preconditioner=False)
        else:
            # First solve, or a problem built with other limits: a fresh solver. Updating
            # the box in place is not enough: a warm start keeps the old active set's
            # multipliers, which pass ProxQP's residual test at the old solution.
            if self._initialized:
                self._solver = self._new_solver()
            solver = self._solver
            solver.init(
                problem.H, problem.g, None, None, None, None, None, problem.lower, problem.upper
            )
            self._initialized = True
            self._solver_lower, self._solver_upper = problem.lower, problem.upper
        solver.solve()
        results = solver.results
        info = results.info
        status = info.status.name
        if status != "PROXQP_SOLVED":
            raise QPError(
                f"the torque QP did not solve: {status} after {info.iter} iterations "
                f"(primal residual {info.pri_res:.3g}, dual residual {info.dua_res:.3g}); "
                "raise qp.max_iter or loosen qp.eps_abs, or check τ_osc for NaN or huge values "
                f"(max |τ_osc| = {np.max(np.abs(problem.tau_osc)):.3g} N·m)",
                problem=problem,
                status=status,
            )
        u = np.maximum(results.x, problem.lower)  # a fresh array, clipped in place
        np.minimum(u, problem.upper, out=u)
        if problem.lower is self.lower and problem.upper is self.upper:
            lower_tol, upper_tol = self._saturation_bounds
        else:
            tol = 10 * self.settings.eps_abs + 1e-12
            lower_tol, upper_tol = problem.lower + tol, problem.upper - tol
        saturated = (u <= lower_tol) | (u >= upper_tol)
        result = QPResult.__new__(QPResult)  # realized = P(Bu − τ_osc) follows on first access
        result.__dict__.update(
            u=u,
            status=status,
            status_code=_STATUS_CODES.get(status, -1),
            iterations=int(info.iter),
            primal_residual=float(info.pri_res),
            dual_residual=float(info.dua_res),
            saturated=saturated,
            _realize=(problem.P, self._B, problem.tau_osc),
        )
        return result

    def __call__(self, P: np.ndarray, tau_osc: np.ndarray) -> QPResult:
        """Build and solve in one call."""
        return self.solve(self.build(P, tau_osc))
