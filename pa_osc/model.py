"""Moved: the model is :mod:`pa_osc.core.model`; :class:`Robot` is in :mod:`pa_osc.config.robot`.

Kept so that existing imports keep working; new code imports from the module named here.
"""

from pa_osc.config.robot import Robot
from pa_osc.core.model import RobotModel, Terms, Transmission

__all__ = ["Robot", "RobotModel", "Terms", "Transmission"]
