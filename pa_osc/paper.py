"""Moved to :mod:`pa_osc.tools.paper`.

Kept so that existing imports keep working; new code imports from :mod:`pa_osc.tools.paper`.
"""

from pa_osc.tools.paper import (
    CASES,
    CaseResult,
    evaluate,
    format_comparison,
    format_table,
    run_case,
    run_cases,
)

__all__ = [
    "CASES",
    "CaseResult",
    "evaluate",
    "format_comparison",
    "format_table",
    "run_case",
    "run_cases",
]
