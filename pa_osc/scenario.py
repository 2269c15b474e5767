"""Moved to :mod:`pa_osc.config.scenario`.

Kept so that existing imports keep working; new code imports from :mod:`pa_osc.config.scenario`.
"""

from pa_osc.config.scenario import LAWS, Scenario, parse_angle

__all__ = [
    "LAWS",
    "Scenario",
    "parse_angle",
]
