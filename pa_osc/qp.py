"""Moved to :mod:`pa_osc.core.qp`.

Kept so that existing imports keep working; new code imports from the module named here.
"""

from pa_osc.core.qp import QP_MODES, QPResult, QPSettings, TorqueQP, TorqueQPProblem

__all__ = ["QP_MODES", "QPResult", "QPSettings", "TorqueQP", "TorqueQPProblem"]
