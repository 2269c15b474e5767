"""Moved to :mod:`pa_osc.core.projection`.

Kept so that existing imports keep working; new code imports from the module named here.
"""

from pa_osc.core.projection import ProjectedState, project

__all__ = ["ProjectedState", "project"]
