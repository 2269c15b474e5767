"""Moved to :mod:`pa_osc.tools.bench`.

Kept so that existing imports keep working; new code imports from :mod:`pa_osc.tools.bench`.
"""

from pa_osc.tools.bench import (
    LAWS,
    SIZES,
    BenchReport,
    CaseTiming,
    RolloutTiming,
    case_scenario,
    format_table,
    machine_info,
    measure_case,
    measure_rollout,
    run,
)

__all__ = [
    "LAWS",
    "SIZES",
    "BenchReport",
    "CaseTiming",
    "RolloutTiming",
    "case_scenario",
    "format_table",
    "machine_info",
    "measure_case",
    "measure_rollout",
    "run",
]
