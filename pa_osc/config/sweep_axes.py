"""Sweep axes: the names a sweep may vary, their values, and the random distributions.

Every value is normalized to plain JSON-able data by :func:`axis_value` with the
shared rules (:mod:`pa_osc.config.rules`): gains and torque limits obey the same
ranges as in scenario and robot files; relative link errors stay above −1 (the
plant's value stays > 0); friction is ≥ 0. Values may be written as ``pi/2``-style
expressions (:func:`pa_osc.config.expression.parse_expression`). Messages name ``where``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from pa_osc.config.budget import check_memory
from pa_osc.config.coerce import ANY, Range, check_keys, number, one_of, per_joint, vector
from pa_osc.config.expression import expressions, parse_expression
from pa_osc.config.robot_params import CONVENTIONS
from pa_osc.config.rules import ANGLE, DURATION, QP_WEIGHT, TORQUE_LIMIT, gain
from pa_osc.core.qp import QP_MODES
from pa_osc.errors import ConfigError

if TYPE_CHECKING:
    from pa_osc.config.sweep import SweepSpec

__all__ = [
    "AXES",
    "FIXED",
    "MISMATCH_AXES",
    "Distribution",
    "annulus_grid",
    "axis_value",
    "distribution",
    "fixed_value",
    "grid_values",
]

MISMATCH_AXES = ("mass_error", "length_error", "inertia_error")
"""Relative link-parameter errors of the plant (the controller keeps the nominal model)."""

AXES = (
    "q0",
    "target",
    "kp",
    "kd",
    "r",
    "mode",
    "law",
    "convention",
    "torque_limit",
    *MISMATCH_AXES,
    "viscous",
    "coulomb",
)
"""Names a grid, a random draw, a variant or the overrides may set."""

FIXED = ("duration", "dt", "substeps")
"""Overrides that apply to every row and are never swept."""
_STRING_AXES = {"mode": QP_MODES, "law": ("pd", "id"), "convention": CONVENTIONS}
_DISTRIBUTIONS = ("uniform", "log_uniform", "choice", "annulus")
_RELATIVE_ERROR = Range(
    -1.0, 1e3, low_open=True, fix="relative errors must be > -1 (the plant's value > 0)"
)
_FRICTION = Range(0.0, 1e6, fix="friction must be ≥ 0")
_MARGIN = Range(0.0, 1e3, unit="m")
_SPACING = Range(0.0, 1e3, low_open=True, unit="m")


def _number(value: Any, where: str, rule: Range = ANY) -> float:
    return number(parse_expression(value, where=where), where, rule)


def _vector(value: Any, length: int, where: str, rule: Range = ANY) -> list[float]:
    return list(vector(expressions(value, where), where, rule, length=length))


def fixed_value(key: str, value: Any, where: str) -> float | int | str:
    """An override of ``duration``, ``dt`` [s] or ``substeps`` (a count ≥ 1 or ``auto``)."""
    if key == "substeps":
        from pa_osc.config.scenario_sections import check_substeps

        return check_substeps(value, where)
    return _number(value, where, DURATION)


def annulus_grid(
    reach: tuple[float, float], spacing: float, margin: float = 0.0
) -> list[list[float]]:
    """Square-lattice targets inside the reachable annulus.

    Args:
        reach: (inner, outer) radius of the annulus in [m].
        spacing: lattice pitch in [m].
        margin: distance kept from both circles in [m].

    Returns:
        [x, y] points in [m], ordered by y then x.
    """
    inner, outer = reach[0] + margin, reach[1] - margin
    if not spacing > 0 or outer <= max(inner, 0.0):
        raise ConfigError(
            f"annulus_grid: spacing {spacing} m and margin {margin} m leave no targets in the "
            f"annulus {reach[0]:.4g} m ≤ |x| ≤ {reach[1]:.4g} m; use spacing > 0 and a smaller "
            "margin"
        )
    count = math.floor(outer / spacing)
    check_memory(
        (2 * count + 1) ** 2 * 200,  # a kept point is a list of two floats
        what=f"annulus_grid: spacing {spacing:g} m over |x| ≤ {outer:.4g} m is "
        f"{(2 * count + 1) ** 2:.3g} lattice points: it",
        fix="give a larger spacing",
    )
    ticks = np.arange(-count, count + 1) * spacing
    points = []
    for y in ticks:
        for x in ticks:
            radius = math.hypot(x, y)
            if inner - 1e-12 <= radius <= outer + 1e-12:
                points.append([round(float(x), 12), round(float(y), 12)])
    if not points:
        raise ConfigError(f"annulus_grid: spacing {spacing} m leaves no lattice point inside")
    return points


@dataclass(frozen=True)
class Distribution:
    kind: str
    args: Any
    where: str

    """A random axis: ``kind`` (uniform, log_uniform, choice, annulus), its arguments, where."""

    def draw(self, rng: np.random.Generator, axis: str, spec: SweepSpec) -> Any:
        if self.kind == "choice":
            return self.args[int(rng.integers(len(self.args)))]
        if self.kind == "annulus":
            inner, outer = spec.reach
            margin = self.args
            lo, hi = max(inner + margin, 0.0), outer - margin
            radius = math.sqrt(rng.uniform(lo * lo, hi * hi))
            angle = rng.uniform(-math.pi, math.pi)
            return [radius * math.cos(angle), radius * math.sin(angle)]
        lo, hi = self.args
        shape = axis_length(axis, spec.n)
        if shape is None and (isinstance(lo, list) or isinstance(hi, list)):
            shape = len(lo) if isinstance(lo, list) else len(hi)
        low = np.broadcast_to(np.asarray(lo, float), (shape or 1,))
        high = np.broadcast_to(np.asarray(hi, float), (shape or 1,))
        if self.kind == "uniform":
            values = rng.uniform(low, high)
        else:
            values = np.exp(rng.uniform(np.log(low), np.log(high)))
        out = [float(v) for v in values]
        return out if shape is not None else out[0]


def axis_length(axis: str, n: int) -> int | None:
    if axis in ("q0", *MISMATCH_AXES):
        return n
    if axis == "target":
        return 2
    return None


def axis_value(axis: str, value: Any, n: int, where: str) -> Any:
    """Normalize one axis value to plain JSON-able data, checking its type and range."""
    if axis in _STRING_AXES:
        return str(one_of(value, _STRING_AXES[axis], where))
    if axis == "q0":
        return _vector(value, n, where, ANGLE)
    if axis == "target":
        return _vector(value, 2, where)
    if axis in MISMATCH_AXES:
        values = per_joint(expressions(value, where), n, where, _RELATIVE_ERROR, what="link")
        return list(values) if isinstance(value, (list, tuple)) else values[0]
    if axis in ("kp", "kd"):
        return gain(expressions(value, where), where).tolist()
    if axis == "torque_limit":
        limits = per_joint(value, n - 1, where, TORQUE_LIMIT, first_joint=2, what="active joint")
        return list(limits) if isinstance(value, (list, tuple)) else limits[0]
    if axis == "r":
        return _number(value, where, QP_WEIGHT)
    if axis in ("viscous", "coulomb"):
        return _number(value, where, _FRICTION)
    raise ConfigError(f"{where}: unknown axis {axis!r}; the axes are {', '.join(AXES)}")


def grid_values(
    axis: str, values: Any, n: int, reach: tuple[float, float], where: str
) -> list[Any]:
    if axis == "target" and isinstance(values, Mapping):
        check_keys(values, required=("annulus_grid",), where=where)
        options = values["annulus_grid"]
        if not isinstance(options, Mapping):
            raise ConfigError(f"{where}.annulus_grid: expected {{spacing: s, margin: m}}")
        check_keys(options, required=("spacing",), optional=("margin",), where=where)
        spacing = _number(options["spacing"], f"{where}.spacing", _SPACING)
        margin = _number(options.get("margin", 0.0), f"{where}.margin", _MARGIN)
        return annulus_grid(reach, spacing, margin)
    if not isinstance(values, list) or not values:
        raise ConfigError(f"{where}: expected a non-empty list of values")
    if axis == "variant":
        variants = []
        names = set()
        for i, item in enumerate(values):
            item_where = f"{where}[{i}]"
            if not isinstance(item, Mapping) or "name" not in item:
                raise ConfigError(f"{item_where}: expected a mapping with a 'name' and axes")
            check_keys(item, required=("name",), optional=AXES, where=item_where)
            name = str(item["name"])
            if name in names:
                raise ConfigError(f"{item_where}: variant name {name!r} is used twice")
            names.add(name)
            normalized = {"name": name}
            for key, value in item.items():
                if key != "name":
                    normalized[key] = axis_value(key, value, n, f"{item_where}.{key}")
            variants.append(normalized)
        return variants
    return [axis_value(axis, value, n, f"{where}[{i}]") for i, value in enumerate(values)]


def distribution(axis: str, spec: Any, n: int, where: str) -> Distribution:
    if not isinstance(spec, Mapping) or len(spec) != 1:
        raise ConfigError(
            f"{where}: expected one distribution, e.g. {{uniform: [lo, hi]}}; "
            f"known: {', '.join(_DISTRIBUTIONS)}"
        )
    ((kind, args),) = spec.items()
    if kind not in _DISTRIBUTIONS:
        raise ConfigError(
            f"{where}: unknown distribution {kind!r}; known: {', '.join(_DISTRIBUTIONS)}"
        )
    if kind == "choice":
        if not isinstance(args, list) or not args:
            raise ConfigError(f"{where}.choice: expected a non-empty list of values")
        return Distribution(
            kind,
            [axis_value(axis, v, n, f"{where}.choice[{i}]") for i, v in enumerate(args)],
            where,
        )
    if kind == "annulus":
        if axis != "target":
            raise ConfigError(f"{where}: the annulus distribution is for target only")
        if not isinstance(args, Mapping):
            raise ConfigError(f"{where}.annulus: expected {{margin: m}}")
        check_keys(args, required=(), optional=("margin",), where=f"{where}.annulus")
        return Distribution(
            kind, _number(args.get("margin", 0.0), f"{where}.margin", _MARGIN), where
        )
    if axis in _STRING_AXES:
        raise ConfigError(f"{where}: {axis} takes a choice distribution, not {kind}")
    if not isinstance(args, list) or len(args) != 2:
        raise ConfigError(f"{where}.{kind}: expected [lo, hi]")
    bounds: list[Any] = []
    length = axis_length(axis, n)
    for label, bound in zip(("lo", "hi"), args, strict=True):
        if isinstance(bound, list):
            bounds.append(_vector(bound, length or len(bound), f"{where}.{kind}.{label}"))
        else:
            bounds.append(_number(bound, f"{where}.{kind}.{label}"))
    low = np.asarray(bounds[0], float)
    high = np.asarray(bounds[1], float)
    try:
        ordered = bool(
            np.all(np.broadcast_arrays(low, high)[0] <= np.broadcast_arrays(low, high)[1])
        )
    except ValueError:
        raise ConfigError(f"{where}.{kind}: lo and hi have different lengths") from None
    if not ordered:
        raise ConfigError(f"{where}.{kind}: every lo must be ≤ its hi, got {args!r}")
    if kind == "log_uniform" and np.any(low <= 0):
        raise ConfigError(f"{where}.log_uniform: bounds must be > 0, got {args!r}")
    return Distribution(kind, bounds, where)
