"""The scenario keys for a non-zero initial momentum: ``momentum`` and the PA² hold check.

``momentum: p1`` picks the initial velocity q̇0 = P dq0 + A⁺ p1 (the admissible part of
``dq0`` plus the least-norm velocity with momentum p1). A PA² set-point with p1 ≠ 0 is
refused at load when the self-motion loop of its target makes the hold impossible
(:mod:`pa_osc.core.self_motion`; docs/mathematics.md, "Non-zero momentum").
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from pa_osc.config.coerce import FieldError, Range, located, mapping, number, one_of
from pa_osc.config.expression import parse_expression
from pa_osc.config.rules import GAIN
from pa_osc.core.model import RobotModel
from pa_osc.core.momentum import velocity_with_momentum as _velocity
from pa_osc.core.objectives import ManipulabilityObjective
from pa_osc.core.self_motion import hold_obstruction
from pa_osc.core.tasks import Task

__all__ = [
    "HOLD_TOLERANCE",
    "MOMENTUM",
    "check_hold_with_momentum",
    "is_manipulability",
    "parse_manipulability",
    "velocity_with_momentum",
]

MOMENTUM = Range(-1e4, 1e4, unit="kg·m²/s", fix="give the initial momentum p1 = A q̇0")
HOLD_TOLERANCE = 1e-9
"""Momentum magnitude [kg·m²/s] below which a set-point counts as started at p1 = 0."""


def velocity_with_momentum(
    robot: RobotModel,
    q0: Sequence[float] | np.ndarray,
    p1: float,
    dq0: Sequence[float] | np.ndarray,
) -> np.ndarray:
    """q̇0 = P dq0 + A⁺ p1 at ``q0`` [rad], in [rad/s], (N,)."""
    q = np.asarray(q0, dtype=float)
    M = np.array(robot.terms(q, np.zeros_like(q)).M)
    return _velocity(M, np.asarray(dq0, dtype=float), p1)


def check_hold_with_momentum(
    robot: RobotModel, q0: np.ndarray, dq0: np.ndarray, task: Task, key: str = "momentum"
) -> None:
    """Refuse a PA² set-point that starts with a momentum it cannot carry.

    Raises:
        FieldError: N = 3, the task is a set-point, |p1| > :data:`HOLD_TOLERANCE` and
            A t changes sign around the self-motion loop of the target.
    """
    if robot.n != 3 or not task.is_setpoint:
        return
    terms = robot.terms(np.asarray(q0, dtype=float), np.asarray(dq0, dtype=float))
    p1 = float(np.asarray(terms.M)[0].dot(dq0))
    if abs(p1) <= HOLD_TOLERANCE:
        return
    target = task.reference(0.0).x
    found = hold_obstruction(robot, q0, target)
    if found.sign_changes == 0:
        return
    q = ", ".join(f"{v:.3f}" for v in found.q)
    raise FieldError(
        key,
        f"PA² cannot hold the tip still with p1 = {p1:.4g} kg·m²/s: with the tip fixed at "
        f"({target[0]:g}, {target[1]:g}) m the arm can move only along its self-motion "
        f"direction t, and A t changes sign {found.sign_changes} times around that loop "
        f"(A t = 0 at q = ({q}) rad), so the speed p1/(A t) needed there is unbounded; "
        "start at rest (momentum: 0, or a dq0 with A q̇ = 0), track a moving target, or "
        "use an arm with N ≥ 4 joints",
    )


def is_manipulability(data: Any) -> bool:
    """Whether a ``secondary:`` section asks for ``type: manipulability``."""
    return isinstance(data, Mapping) and data.get("type") == "manipulability"


def parse_manipulability(
    data: Any, robot: RobotModel, where: str = "secondary"
) -> tuple[ManipulabilityObjective, float]:
    """``{type: manipulability, k0, kv}`` → the objective and its velocity gain kv [1/s]."""
    mapping(data, where, required=("type", "k0"), optional=("kv",))
    with located("", where):
        one_of(data["type"], ("manipulability",), "type")
        k0 = number(parse_expression(data["k0"], where="k0"), "k0", GAIN)
        if not k0 > 0:
            raise FieldError("k0", f"must be > 0, got {k0}; give the gain of q̇0 = −k0 ∇H")
        kv = parse_expression(data.get("kv", 0.0), where="kv")
    return ManipulabilityObjective(robot, k0=k0), kv
