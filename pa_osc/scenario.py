"""Moved to :mod:`pa_osc.config.scenario`.

Kept so that existing imports keep working; new code imports from :mod:`pa_osc.config.scenario`.
``parse_angle`` is the old name of :func:`pa_osc.config.coerce.parse_expression`.
"""

from pa_osc.config.scenario import LAWS, Scenario, parse_angle, parse_expression

__all__ = [
    "LAWS",
    "Scenario",
    "parse_angle",
    "parse_expression",
]
