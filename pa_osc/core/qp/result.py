"""What a torque-QP solve reports: the named :class:`SolveReport` and the full :class:`QPResult`.

:class:`~pa_osc.core.qp.solver.TorqueQP` keeps the :class:`SolveReport` of its last
solve (how u was obtained: ProxQP's answer, polished, or the box solver alone);
:meth:`~pa_osc.core.qp.solver.TorqueQP.result` joins it with the solver's counts and
the problem into a :class:`QPResult` (docs/mathematics.md, "Torque QP polish").
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from pa_osc.core.qp.problem import TorqueQPProblem

__all__ = ["REFINEMENTS", "STATUS_CODES", "QPResult", "SolveReport"]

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

REFINEMENTS = ("", "polished", "fallback")
"""How the returned u was obtained: ProxQP's alone, polished, or the box solver alone."""


class SolveReport(NamedTuple):
    """How one solve's u was obtained (a named tuple: a solve at a bound makes one).

    Attributes:
        status: ``PROXQP_SOLVED`` (ProxQP's answer, perhaps polished),
            ``BOX_QP_SOLVED`` (ProxQP failed; the exact box solver answered, KKT
            verified) or ``BOX_QP_UNVERIFIED`` (its iteration cap was hit).
        refinement: ``""`` (ProxQP's u), ``"polished"`` or ``"fallback"``.
        proxqp_status: ProxQP's own status name.
        scale: the factor s the data was divided by before ProxQP (1: not scaled).
        proxqp_u: ProxQP's own iterate (m,) when the polish or the fallback replaced
            it (perhaps not finite), None when u is ProxQP's answer.
    """

    status: str = "PROXQP_SOLVED"
    refinement: str = ""
    proxqp_status: str = "PROXQP_SOLVED"
    scale: float = 1.0
    proxqp_u: np.ndarray | None = None

    @property
    def status_code(self) -> int:
        """0 for solved; see :data:`STATUS_CODES`."""
        return STATUS_CODES.get(self.status, -1)

    def polish_shift(self, u: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
        """max |u − ProxQP's iterate clipped to [lower, upper]| in [N·m] (inf if that is
        not finite, 0 when u is ProxQP's answer)."""
        raw = self.proxqp_u
        if raw is None:
            return 0.0
        clipped = np.minimum(np.maximum(raw, lower), upper)
        if not np.isfinite(clipped).all():
            return math.inf  # a NaN iterate: the box solver started from nothing
        return float(np.abs(u - clipped).max())


PROXQP_SOLVED = SolveReport()
"""The report of a solve whose u is ProxQP's answer on unscaled data (the common case)."""


@dataclass(frozen=True)
class QPResult:
    """Solution of one torque QP.

    Attributes:
        u: motor torques in [N·m], (m,), inside the limits.
        status: the report's status (see :class:`SolveReport`).
        status_code: 0 for solved; see ``STATUS_CODES``.
        iterations: ProxQP iterations.
        primal_residual: ProxQP's primal residual.
        dual_residual: ProxQP's dual residual.
        saturated: which torques sit at a limit (within tolerance), (m,) bool.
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
        """The residual P(Bu − τ_osc) in [N·m], (nv,), zero when the law is realized exactly.

        Computed on first access; a ``ValueError`` where the problem was built without its
        projector (the PA² float step's problem).
        """
        problem = self.problem
        if problem.P is None:
            raise ValueError("this problem was built without its projector P")
        Bu = np.zeros(problem.tau_osc.shape[0])
        Bu[problem.actuated] = self.u
        realized = problem.P.dot(Bu - problem.tau_osc)
        realized.setflags(write=False)
        return realized

    @property
    def realization_error(self) -> float:
        """‖P(Bu − τ_osc)‖ in [N·m]."""
        return float(np.linalg.norm(self.realized))
