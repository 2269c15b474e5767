"""Moved to :mod:`pa_osc.core.tasks`.

Kept so that existing imports keep working; new code imports from the module named here.
"""

from pa_osc.core.tasks import (
    CallableTask,
    JointRangeObjective,
    Reference,
    SetPoint,
    Sinusoid,
    Task,
    Waypoints,
    check_reachable,
)

__all__ = [
    "CallableTask",
    "JointRangeObjective",
    "Reference",
    "SetPoint",
    "Sinusoid",
    "Task",
    "Waypoints",
    "check_reachable",
]
