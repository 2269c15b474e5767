"""The value objects of the torque QP: its settings, one problem, one result.

:mod:`pa_osc.core.qp` builds and solves the problem; these are what it takes and gives
(docs/mathematics.md, "Torque QP" and "Torque QP polish").
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from pa_osc.errors import ConfigError

__all__ = [
    "QP_MODES",
    "STATUS_CODES",
    "QPResult",
    "QPSettings",
    "TorqueQPProblem",
    "checked_limits",
]

QP_MODES = ("paper", "exact")

STATUS_CODES = {
    "PROXQP_SOLVED": 0,
    "BOX_QP_SOLVED": 0,
    "BOX_QP_UNVERIFIED": 6,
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
        max_iter: ProxQP iteration cap; when it is reached the exact box solver
            answers instead.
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


@dataclass(frozen=True)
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


@dataclass(frozen=True)
class QPResult:
    """Solution of one torque QP.

    Attributes:
        u: motor torques in [N·m], (N−1,), inside the limits.
        status: ``PROXQP_SOLVED`` (ProxQP's answer, perhaps polished),
            ``BOX_QP_SOLVED`` (ProxQP failed; the exact box solver answered, KKT
            verified) or ``BOX_QP_UNVERIFIED`` (its iteration cap was hit: u is
            feasible, the best iterate).
        status_code: 0 for solved; see ``STATUS_CODES``.
        iterations: ProxQP iterations.
        primal_residual: ProxQP's primal residual.
        dual_residual: ProxQP's dual residual.
        saturated: which torques sit at a limit (within tolerance), (N−1,) bool.
        problem: the problem that was solved (P and τ_osc for :attr:`realized`).
        refinement: ``""`` (ProxQP's u), ``"polished"`` or ``"fallback"``.
        proxqp_status: ProxQP's own status name.
        scale: the factor s the data was divided by before ProxQP (1: not scaled).
        polish_shift: max |u − ProxQP's clipped u| in [N·m]: how far the polish or the
            fallback moved the answer (0 when ProxQP's u was returned).
    """

    u: np.ndarray
    status: str
    status_code: int
    iterations: int
    primal_residual: float
    dual_residual: float
    saturated: np.ndarray
    problem: TorqueQPProblem = field(repr=False, compare=False)
    refinement: str = ""
    proxqp_status: str = "PROXQP_SOLVED"
    scale: float = 1.0
    polish_shift: float = 0.0

    @functools.cached_property
    def realized(self) -> np.ndarray:
        """P(Bu − τ_osc) in [N·m], (N,): zero when the law is realized exactly (on first access)."""
        problem = self.problem
        Bu = np.zeros(problem.tau_osc.shape[0])
        Bu[1:] = self.u  # B = [0; I]
        realized = problem.P.dot(Bu - problem.tau_osc)
        realized.setflags(write=False)
        return realized

    @property
    def realization_error(self) -> float:
        """‖P(Bu − τ_osc)‖ in [N·m]."""
        return float(np.linalg.norm(self.realized))


def checked_limits(
    lower: np.ndarray, upper: np.ndarray, n_active: int
) -> tuple[np.ndarray, np.ndarray]:
    """(u_min, u_max) as read-only float arrays of N−1 entries, u_min ≤ 0 ≤ u_max, u_min < u_max.

    Raises:
        ConfigError: naming the entries and how to give them.
    """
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
