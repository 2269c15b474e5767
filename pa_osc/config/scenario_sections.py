"""The sections of a scenario file that build core objects: task, secondary task, QP.

Each function maps the keys of one section to the arguments of a core value object
(:mod:`pa_osc.core.tasks`, :mod:`pa_osc.core.qp`), evaluating ``pi/2``-style
expressions on the way (:func:`pa_osc.config.expression.parse_expression`). Key paths in
messages are relative to the file; :meth:`pa_osc.config.scenario.Scenario.from_mapping`
puts the file in front.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from pa_osc.config.coerce import (
    ANY,
    FieldError,
    Range,
    flag,
    integer,
    located,
    mapping,
    number,
    one_of,
    per_joint,
    vector,
)
from pa_osc.config.expression import expressions, parse_expression
from pa_osc.config.rules import ANGLE, GAIN, QP_WEIGHT, TORQUE_LIMIT
from pa_osc.core.objectives import JointRangeObjective
from pa_osc.core.qp import QP_MODES, QPSettings
from pa_osc.core.tasks import SetPoint, Sinusoid, Task, Waypoints, point_circle
from pa_osc.errors import ConfigError, preview

__all__ = [
    "SUBSTEPS_AUTO",
    "check_substeps",
    "null_space_damping",
    "parse_point_task",
    "parse_qp",
    "parse_secondary",
    "parse_task",
    "torque_box",
]

TASK_KEYS = {
    "setpoint": (("type", "target"), ()),
    "sinusoid": (("type", "center", "amplitude", "omega"), ("phase",)),
    "waypoints": (("type", "times", "points"), ()),
}
"""Task type → (required keys, optional keys)."""

_TOLERANCE = Range(0.0, 1.0, low_open=True, fix="give a solver tolerance in (0, 1]")
_RELATIVE_TOLERANCE = Range(0.0, 1.0, fix="give a relative tolerance in [0, 1]")
_RATE = Range(-1e6, 1e6, unit="rad/s")


def _numbers(value: Any, where: str, length: int | None = None) -> tuple[float, ...]:
    return vector(expressions(value, where), where, ANY, length=length)


def parse_task(data: Any, where: str = "task") -> Task:
    """A :class:`~pa_osc.core.tasks.Task` from ``{type: setpoint | sinusoid | waypoints, ...}``."""
    kinds = ", ".join(TASK_KEYS)
    if not isinstance(data, Mapping) or "type" not in data:
        raise ConfigError(f"{where}: expected a mapping with a 'type' ({kinds}), got {data!r}")
    kind = data["type"]
    if kind not in TASK_KEYS:
        raise ConfigError(f"{where}: task type {kind!r} is not one of {kinds}; give one of them")
    required, optional = TASK_KEYS[kind]
    mapping(data, where, required=required, optional=optional)
    with located("", where):
        if kind == "setpoint":
            return SetPoint(np.array(_numbers(data["target"], "target", 2)))
        if kind == "sinusoid":
            return Sinusoid(
                center=np.array(_numbers(data["center"], "center", 2)),
                amplitude=np.array(_numbers(data["amplitude"], "amplitude", 2)),
                omega=number(parse_expression(data["omega"], where="omega"), "omega", _RATE),
                phase=number(
                    parse_expression(data.get("phase", 0.0), where="phase"), "phase", ANGLE
                ),
            )
        points = data["points"]
        if not isinstance(points, list):
            raise ConfigError(f"points: expected a list of [x, y] pairs, got {points!r}")
        return Waypoints(
            times=np.array(_numbers(data["times"], "times")),
            points=np.array([_numbers(p, f"points[{i}]", 2) for i, p in enumerate(points)]),
        )


def parse_secondary(
    data: Any, n: int, where: str = "secondary"
) -> tuple[JointRangeObjective, float]:
    """The joint-range objective (``type: joint_range``) and its velocity gain ``kv``.

    Joints are 1-based in the file (1..N) and 0-based in the objective.
    """
    mapping(data, where, required=("type", "joints", "lower", "upper", "k0"), optional=("kv",))
    with located("", where):
        one_of(data["type"], ("joint_range",), "type")
        raw = data["joints"]
        if not isinstance(raw, list) or not raw:
            raise ConfigError(f"joints: expected a list of 1-based joint numbers, got {raw!r}")
        joints = tuple(integer(j, f"joints[{i}]", 1, n) for i, j in enumerate(raw))
        count = len(joints)

        def bounds(key: str) -> tuple[float, ...]:
            return per_joint(expressions(data[key], key), count, key, ANGLE, what="listed joint")

        k0 = number(parse_expression(data["k0"], where="k0"), "k0", GAIN)
        objective = JointRangeObjective(
            joints=tuple(j - 1 for j in joints), lower=bounds("lower"), upper=bounds("upper"), k0=k0
        )
        kv = parse_expression(data.get("kv", 0.0), where="kv")
    return objective, kv


def _qp_value(key: str, value: Any) -> Any:
    if key == "mode":
        return one_of(value, QP_MODES, key)
    if key == "warm_start":
        return flag(value, key)
    if key == "max_iter":
        return integer(value, key, 1, 10**6)
    rule = {"r": QP_WEIGHT, "eps_abs": _TOLERANCE, "eps_rel": _RELATIVE_TOLERANCE}[key]
    return number(parse_expression(value, where=key), key, rule)


def parse_qp(data: Any, where: str = "qp") -> QPSettings:
    """:class:`~pa_osc.core.qp.QPSettings` from ``{r, mode, eps_abs, eps_rel, max_iter, ...}``."""
    allowed = [f.name for f in dataclasses.fields(QPSettings)]
    mapping(data, where, optional=allowed)
    with located("", where):
        return QPSettings(**{key: _qp_value(key, value) for key, value in data.items()})


def torque_box(value: Any, count: int, where: str) -> tuple[np.ndarray, np.ndarray]:
    """Symmetric limits (−v, v) in [N·m] from one magnitude or one per motor."""
    limits = np.array(
        per_joint(value, count, where, TORQUE_LIMIT, first_joint=2, what="active joint")
    )
    return -limits, limits


SUBSTEPS_AUTO = "auto"
"""``substeps: auto``: the integrator chooses the RK4 substeps of every control period."""


def check_substeps(value: Any, where: str) -> int | str:
    """``value`` as a substep count: a whole number in 1..10⁶, or ``"auto"``."""
    if isinstance(value, str):
        if value.strip().lower() == SUBSTEPS_AUTO:
            return SUBSTEPS_AUTO
        raise FieldError(
            where, f"got {preview(value)}; give a whole number ≥ 1 or auto (the integrator chooses)"
        )
    return integer(value, where, 1, 10**6)


_NULL_SPACE_FORMS = ("none",)


def null_space_damping(data: Mapping[str, Any], kv: float = 0.0) -> float | None:
    """k_n from ``null_space_damping: <number>``, ``null_space: none`` (= 0) or the
    secondary task's velocity feedback ``kv`` [1/s] (> 0: the same gain), or None."""
    kv = number(kv, "secondary.kv", GAIN)
    damping = _null_space_key(data)
    if kv == 0.0:
        return damping
    if damping is not None and damping != kv:
        raise FieldError(
            "null_space_damping",
            f"{damping} and secondary.kv = {kv} name the same gain k_n [1/s]; give only "
            "null_space_damping",
        )
    return kv


def _null_space_key(data: Mapping[str, Any]) -> float | None:
    """k_n from ``null_space_damping: <number>`` or ``null_space: none`` (= 0), or None."""
    if "null_space" in data:
        if "null_space_damping" in data:
            raise FieldError(
                "null_space", "give null_space: none or null_space_damping: <number>, not both"
            )
        one_of(data["null_space"], _NULL_SPACE_FORMS, "null_space")
        return 0.0
    if "null_space_damping" not in data:
        return None
    return parse_expression(data["null_space_damping"], where="null_space_damping")


_POINT_TASKS = {
    "setpoint": (("target",), ()),
    "sinusoid": (("center", "amplitude", "omega"), ("phase",)),
    "circle": (("center", "radius", "omega"), ("axes",)),
}


def parse_point_task(data: Any, where: str = "task") -> Task:
    """A point task from ``{type: setpoint | sinusoid | circle, ...}`` (2-D or 3-D)."""
    if not isinstance(data, Mapping) or data.get("type") not in _POINT_TASKS:
        raise ConfigError(
            f"{where}: expected a mapping with type one of {', '.join(_POINT_TASKS)}, got {data!r}"
        )
    required, optional = _POINT_TASKS[data["type"]]
    mapping(data, where, required=("type", *required), optional=optional)
    with located("", where):
        if data["type"] == "setpoint":
            return SetPoint(np.array(vector(expressions(data["target"], "target"), "target")))
        center = np.array(vector(expressions(data["center"], "center"), "center"))
        omega = number(parse_expression(data["omega"], where="omega"), "omega")
        if data["type"] == "circle":
            axes = _circle_axes(data.get("axes", [0, 1]), len(center))
            radius = number(parse_expression(data["radius"], where="radius"), "radius")
            return point_circle(center, radius, omega, axes)
        amplitude = np.array(vector(expressions(data["amplitude"], "amplitude"), "amplitude"))
        phase = data.get("phase", 0.0)
        phase = (
            expressions(phase, "phase")
            if isinstance(phase, list)
            else parse_expression(phase, where="phase")
        )
        return Sinusoid(
            center, amplitude, omega, np.broadcast_to(np.asarray(phase, float), center.shape)
        )


def _circle_axes(value: Any, dim: int) -> tuple[int, int]:
    """The circle's two world axes: two different whole numbers in 0..dim − 1."""
    names = ", ".join(f"{i} = {'xyz'[i]}" for i in range(min(dim, 3)))
    fix = f"write e.g. axes: [0, 1] (two different axes among {names})"
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise FieldError("axes", f"expected two axis numbers, got {preview(value)}; {fix}")
    i, j = (integer(a, f"axes[{n}]", 0, dim - 1) for n, a in enumerate(value))
    if i == j:
        raise FieldError("axes", f"the two axes are the same ({i}); {fix}")
    return i, j
