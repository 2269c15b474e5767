"""Moved: the laws to :mod:`pa_osc.core.laws`, the controller to :mod:`pa_osc.core.controller`.

Kept so that existing imports keep working; new code imports from the module named here.
"""

from pa_osc.core.controller import ControlStep, OperationalSpaceController, StepDiagnostics
from pa_osc.core.laws import InverseDynamicsLaw, Law, PDLaw, gain_matrix

__all__ = [
    "ControlStep",
    "InverseDynamicsLaw",
    "Law",
    "OperationalSpaceController",
    "PDLaw",
    "StepDiagnostics",
    "gain_matrix",
]
