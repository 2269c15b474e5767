"""The torque QP (paper eq. 26) on ProxQP dense: τ_osc → motor torques u within limits.

With B the actuated columns of the identity (B = [0; I] for a PA^(N-1)), two modes:

* ``"paper"`` — eq. 26 as printed::

      min_u ½‖u‖² + r (Bu − τ)ᵀ P (Bu − τ)   s.t.  u_min ≤ u ≤ u_max
      H = I + 2r BᵀPB,  g = −2r BᵀPτ

  The ½‖u‖² damping shrinks u, so P(Bu − τ) ≠ 0 even far from the limits: the
  bias grows as r falls. Right when smaller torques matter more than exact
  realization (the paper's tuning, hardware with noisy τ).

* ``"exact"`` — realize the law exactly where the limits allow: minimize
  ‖P(Bu − τ)‖² first, then ‖u‖ among its minimizers. Because P B has full column
  rank, BᵀPB is positive definite and the first stage has a unique minimizer in the
  box, so the second stage never has a choice to make; the QP is
  ``H = BᵀPB, g = −BᵀPτ`` (eq. 26 in the limit r → ∞, rescaled). Without active
  limits it gives P B u = P τ exactly. Right for reproducing the closed-loop
  properties of the laws (ë + Kd ė + Kp e = 0).

Build separately from solve::

    qp = TorqueQP(range(1, n), lower, upper, QPSettings(mode="exact"))
    problem = qp.build(P, tau_osc)      # the inspectable TorqueQPProblem (H, g, box, ...)
    u = qp.solve(problem)               # ProxQP, scaled, polished onto the box
    result = qp.result(u, problem)      # the QPResult: status, iterations, realized, ...

The modules: :mod:`~pa_osc.core.qp.problem` (settings, B, the problem),
:mod:`~pa_osc.core.qp.solver` (ProxQP, the scale, :class:`TorqueQP`),
:mod:`~pa_osc.core.qp.polish` (the active-set guess, its KKT certificate, the exact
box solver), :mod:`~pa_osc.core.qp.result` (the named report and the result).
See docs/mathematics.md, "Torque QP" and "Torque QP polish".
"""

from pa_osc.core.qp.polish import POLISH_BAND, BoxSolution, kkt_violation, solve_box_qp
from pa_osc.core.qp.problem import QP_MODES, QPSettings, TorqueQPProblem
from pa_osc.core.qp.result import REFINEMENTS, STATUS_CODES, QPResult, SolveReport
from pa_osc.core.qp.solver import SCALE_RATIO, TorqueQP, proxqp_solver

__all__ = [
    "POLISH_BAND",
    "QP_MODES",
    "REFINEMENTS",
    "SCALE_RATIO",
    "STATUS_CODES",
    "BoxSolution",
    "QPResult",
    "QPSettings",
    "SolveReport",
    "TorqueQP",
    "TorqueQPProblem",
    "kkt_violation",
    "proxqp_solver",
    "solve_box_qp",
]
