"""Checks of a scenario's fields that span several of them (used by ``Scenario``'s constructor).

Each raises :class:`~pa_osc.config.coerce.FieldError` naming the key; the scenario
prefixes its file.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pa_osc.config.coerce import FieldError, Range, number, vector
from pa_osc.config.rules import DURATION, MAX_TORQUE
from pa_osc.core.tasks import JointRangeObjective, ManipulabilityObjective

__all__ = ["check_secondary", "check_timing", "check_torque_limits"]

_U_MIN = Range(-MAX_TORQUE, 0.0, unit="N·m", fix="give u_min ≤ 0 (torque_limit > 0 bounds |u|)")
_U_MAX = Range(0.0, MAX_TORQUE, unit="N·m", fix="give u_max ≥ 0 (torque_limit > 0 bounds |u|)")


def check_secondary(secondary: Any, law: str, n: int) -> None:
    """A secondary objective is one of the known kinds, needs the ID law, names real joints."""
    if not isinstance(secondary, JointRangeObjective | ManipulabilityObjective):
        raise FieldError(
            "secondary",
            f"expected a JointRangeObjective or ManipulabilityObjective, got {secondary!r}",
        )
    if law != "id":
        raise FieldError(
            "secondary",
            "a secondary task needs the inverse-dynamics law (law: id), "
            "the PD law has no null-space term",
        )
    if isinstance(secondary, JointRangeObjective) and not all(0 <= j < n for j in secondary.joints):
        raise FieldError(
            "secondary",
            f"the secondary task names joints {list(secondary.joints)} "
            f"(0-based), but the arm has joints 0..{n - 1}",
        )


def check_timing(duration: Any, dt: Any) -> tuple[float, float]:
    """(duration, dt) in [s], positive, with dt ≤ duration and dividing it."""
    duration = number(duration, "duration", DURATION)
    dt = number(dt, "dt", DURATION)
    if dt > duration:
        raise FieldError("dt", f"dt = {dt} s exceeds duration = {duration} s; shorten dt")
    periods = duration / dt
    if abs(periods - round(periods)) > 1e-9 * max(1.0, periods):
        whole = max(1, round(periods))
        raise FieldError(
            "dt",
            f"dt = {dt} s does not divide duration = {duration} s "
            f"({periods:.6g} periods); give dt = {duration / whole:.6g} s "
            f"({whole} periods) or duration = {whole * dt:.6g} s",
        )
    return duration, dt


def check_torque_limits(limits: Any, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(u_min, u_max) for N−1 motors: a pair of lists, u_min ≤ 0 ≤ u_max, u_min < u_max."""
    if not isinstance(limits, (tuple, list)) or len(limits) != 2:
        raise FieldError(
            "torque_limits", f"expected a pair (u_min, u_max), got {limits!r}; give two lists"
        )
    lower = np.array(vector(limits[0], "torque_limit (u_min)", _U_MIN, length=n - 1))
    upper = np.array(vector(limits[1], "torque_limit (u_max)", _U_MAX, length=n - 1))
    if np.any(lower >= upper):
        raise FieldError(
            "torque_limit",
            f"u_min < u_max is needed, got u_min = {lower.tolist()}, u_max = "
            f"{upper.tolist()} [N·m]; give torque_limit > 0 (it bounds |u|)",
        )
    return lower, upper
