"""Checks of a scenario's fields that span several of them (used by ``Scenario``'s constructor).

Each raises :class:`~pa_osc.config.coerce.FieldError` naming the key; the scenario
prefixes its file.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pa_osc.config.coerce import ANY, FieldError, Range, flag, number, vector
from pa_osc.config.friction import JointFriction
from pa_osc.config.rules import ANGLE, COMPENSATION_ERROR_RANGE, DURATION, MAX_TORQUE
from pa_osc.core.objectives import JointRangeObjective, ManipulabilityObjective

__all__ = [
    "check_compensation",
    "check_secondary",
    "check_timing",
    "check_torque_limits",
    "compensation_friction",
    "initial_configuration",
]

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


def check_compensation(robot: Any, compensate: Any, error: Any) -> float | None:
    """The scenario's ``friction_compensation`` (a boolean, refused without the robot
    config's ``friction:``, see :func:`compensation_friction`) and its e_c in [m] (or None).
    """
    if flag(compensate, "friction_compensation"):
        compensation_friction(robot, "friction_compensation")
    if error is None:
        return None
    return number(error, "friction_compensation_error", COMPENSATION_ERROR_RANGE)


def compensation_friction(robot: Any, key: str) -> JointFriction:
    """The robot config's ``friction:``, what friction compensation feeds forward.

    Also used by :class:`~pa_osc.config.rig.RigConfig` (``key`` is
    ``controller.friction_compensation`` there).

    Raises:
        FieldError: on ``key`` when the robot is a URDF or its config has no (or an all-zero)
            ``friction:`` key: compensation would silently add nothing.
    """
    config = getattr(robot, "config", None)
    friction = config.friction if config is not None else None
    if friction is None or friction.is_zero():
        what = "is a URDF (no robot config)" if config is None else "config has no friction: key"
        raise FieldError(
            key,
            f"true, but the robot {what}, so there is no friction to feed forward; add "
            "friction: (viscous, coulomb per joint) to the robot config, e.g. the one "
            "`pa-osc rig identify` writes, or set it to false",
        )
    return friction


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


def initial_configuration(value: Any, robot: Any) -> np.ndarray:
    """q0 as (nq,): the joints after the base (the base at the origin), or all nq numbers."""
    joints = robot.nq - robot.base_nq
    items = vector(value, "q0", ANY)
    layout = {
        "fixed": "",
        "planar": " (x, y, cos θ, sin θ of the base, then the joints)",
        "free": " (x, y, z and the quaternion qx, qy, qz, qw of the base, then the joints)",
    }[robot.base]
    if len(items) == robot.nq and robot.base_nq:
        q0 = np.array(items)
        orientation = q0[2 : robot.base_nq]
        if abs(np.linalg.norm(orientation) - 1.0) > 1e-6:
            raise FieldError(
                "q0",
                f"the base orientation {orientation.tolist()} is not of unit length; "
                "give cos θ, sin θ (planar) or a unit quaternion (free)",
            )
        return q0
    if len(items) != joints:
        raise FieldError(
            "q0",
            f"expected {joints} joint angles [rad] after the base (which starts at the origin) "
            f"or all {robot.nq} coordinates{layout}, got {len(items)}; give {joints} numbers",
        )
    return robot.neutral(vector(items, "q0", ANGLE))
