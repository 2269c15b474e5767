"""Moved to :mod:`pa_osc.config.sweep`.

Kept so that existing imports keep working; new code imports from :mod:`pa_osc.config.sweep`.
"""

from pa_osc.config.sweep import AXES, MISMATCH_AXES, SweepSpec, annulus_grid

__all__ = [
    "AXES",
    "MISMATCH_AXES",
    "SweepSpec",
    "annulus_grid",
]
