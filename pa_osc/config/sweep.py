"""Sweep specs: a base scenario plus axes, as a grid and/or seeded random draws.

Schema (``configs/sweeps/*.yaml``; paths relative to the spec file)::

    name: pa2_workspace
    description: free text
    base: ../scenarios/pa2_stabilization.yaml   # a scenario file, or an inline scenario mapping
    seed: 0                    # spec seed; row i draws from SeedSequence([seed, i])
    tolerance: 1.0e-3          # [m] for the settling time (enter and stay within)
    overrides: {duration: 10, dt: 0.005, substeps: 5}   # applied to every row
    grid:                      # Cartesian product, in the order written, last axis fastest
      convention: [y_cw, y_ccw]
      variant:                 # linked overrides: one named mapping per value
        - {name: pd, law: pd}
        - {name: id, law: id, kp: 25, kd: 10}
      target: {annulus_grid: {spacing: 0.3, margin: 0.05}}
    random:                    # seeded draws, `count` rows per grid cell
      count: 20
      q0: {uniform: [-pi, pi]}
      target: {annulus: {margin: 0.05}}
      mass_error: {uniform: [-0.1, 0.1]}     # one draw per link

Axes (grid values, random distributions, overrides): ``q0`` [rad] (N angles),
``target`` [m] (x, y), ``kp``, ``kd`` (number or diagonal pair), ``r``, ``mode``
(``paper`` | ``exact``), ``law`` (``pd`` | ``id``), ``convention`` (``standard`` |
``y_cw`` | ``y_ccw``), ``torque_limit`` [N·m], and the plant-vs-model mismatch the
controller does not know: ``mass_error``, ``length_error``, ``inertia_error``
(relative: the plant's value is nominal × (1 + e); one number for every link or one
per link; a length error moves the COM with the link) and joint friction
``viscous`` [N·m·s/rad] and ``coulomb`` [N·m] (same on every joint, the passive one
too). ``duration``, ``dt`` and ``substeps`` may be overridden (not swept).

Distributions: ``{uniform: [lo, hi]}``, ``{log_uniform: [lo, hi]}`` (``lo``/``hi``
numbers or lists; per-joint axes draw one value per joint), ``{choice: [v, ...]}``,
and for ``target`` ``{annulus: {margin: m}}`` (uniform in area over the reachable
annulus shrunk by ``m`` [m]). A grid of targets over the annulus is
``{annulus_grid: {spacing: s, margin: m}}`` (square lattice with pitch ``s`` [m]).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pa_osc.config.io import check_keys, load_yaml_mapping
from pa_osc.config.robot import CONVENTIONS, RobotConfig
from pa_osc.errors import ConfigError

__all__ = [
    "AXES",
    "MISMATCH_AXES",
    "SweepSpec",
    "annulus_grid",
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

_FIXED = ("duration", "dt", "substeps")
_STRING_AXES = {"mode": ("paper", "exact"), "law": ("pd", "id"), "convention": CONVENTIONS}
_SPEC_REQUIRED = ("name", "base")
_SPEC_OPTIONAL = ("description", "seed", "tolerance", "overrides", "grid", "random")
_DISTRIBUTIONS = ("uniform", "log_uniform", "choice", "annulus")


def _number(value: Any, where: str) -> float:
    from pa_osc.config.scenario import parse_angle

    return parse_angle(value, where=where)


def _vector(value: Any, length: int, where: str, *, broadcast: bool) -> list[float]:
    if isinstance(value, (list, tuple)):
        if len(value) != length:
            raise ConfigError(f"{where}: expected {length} numbers, got {len(value)}")
        return [_number(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if not broadcast:
        raise ConfigError(f"{where}: expected a list of {length} numbers, got {value!r}")
    return [_number(value, where)] * length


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
class _Distribution:
    kind: str
    args: Any
    where: str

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
        shape = _axis_length(axis, spec.n)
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


def _axis_length(axis: str, n: int) -> int | None:
    if axis in ("q0", *MISMATCH_AXES):
        return n
    if axis == "target":
        return 2
    return None


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: base scenario data, fixed overrides, grid axes, random axes.

    Everything here is plain data (JSON-able), so a spec travels to worker processes
    and cluster nodes as it is; workers rebuild scenarios from it.

    Attributes:
        name: sweep name.
        scenario: the base scenario mapping, its ``robot`` key removed.
        robot: the base robot config mapping.
        n: number of joints N.
        reach: (inner, outer) radius of the nominal workspace annulus in [m].
        seed: spec seed.
        tolerance: settling tolerance on ‖e‖ in [m].
        overrides: values applied to every row.
        grid: axis name → list of values (normalized).
        count: random draws per grid cell.
        random: axis name → distribution, in draw order.
        description: free text.
        source: the spec file.
    """

    name: str
    scenario: Mapping[str, Any] = field(repr=False)
    robot: Mapping[str, Any] = field(repr=False)
    n: int
    reach: tuple[float, float]
    seed: int = 0
    tolerance: float = 1e-3
    overrides: Mapping[str, Any] = field(default_factory=dict)
    grid: Mapping[str, list[Any]] = field(default_factory=dict)
    count: int = 1
    random: Mapping[str, _Distribution] = field(default_factory=dict)
    description: str = ""
    source: str = ""

    # ------------------------------------------------------------------ shape
    @property
    def grid_shape(self) -> tuple[int, ...]:
        """Number of values of each grid axis, in order."""
        return tuple(len(values) for values in self.grid.values())

    @property
    def rows(self) -> int:
        """Total number of rollouts: grid cells × random draws per cell."""
        return math.prod(self.grid_shape) * self.count

    @property
    def key(self) -> str:
        """A content hash of everything that determines the rows (resume safety)."""
        payload = self.to_payload()
        for label in ("source", "description"):  # where the file is does not change rows
            payload.pop(label)
        payload["random"] = {k: v[:2] for k, v in payload["random"].items()}  # drop 'where'
        text = json.dumps(payload, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def row_values(self, index: int) -> tuple[int, dict[str, Any]]:
        """The seed and the axis values of row ``index`` (deterministic from the seed).

        Returns:
            (seed, values): ``seed`` a 32-bit integer derived from SeedSequence([spec
            seed, index]); ``values`` maps axis names (and ``variant``) to plain values.
        """
        if not 0 <= index < self.rows:
            raise ConfigError(f"{self.source}: row {index} does not exist (0..{self.rows - 1})")
        cell, _ = divmod(index, self.count)
        values: dict[str, Any] = dict(self.overrides)
        if self.grid:
            choices = np.unravel_index(cell, self.grid_shape)
            for (axis, options), choice in zip(self.grid.items(), choices, strict=True):
                value = options[int(choice)]
                if axis == "variant":
                    values.update({k: v for k, v in value.items() if k != "name"})
                    values["variant"] = value["name"]
                else:
                    values[axis] = value
        sequence = np.random.SeedSequence([self.seed, index])
        rng = np.random.default_rng(sequence)
        for axis, distribution in self.random.items():
            values[axis] = distribution.draw(rng, axis, self)
        return int(sequence.generate_state(1)[0]), values

    # ------------------------------------------------------------------ I/O
    def to_payload(self) -> dict[str, Any]:
        """Plain data from which :meth:`from_payload` rebuilds the spec on a worker."""
        return {
            "name": self.name,
            "scenario": dict(self.scenario),
            "robot": dict(self.robot),
            "n": self.n,
            "reach": list(self.reach),
            "seed": self.seed,
            "tolerance": self.tolerance,
            "overrides": dict(self.overrides),
            "grid": {k: list(v) for k, v in self.grid.items()},
            "count": self.count,
            "random": {k: [d.kind, d.args, d.where] for k, d in self.random.items()},
            "description": self.description,
            "source": self.source,
        }

    @classmethod
    def from_payload(cls, data: Mapping[str, Any]) -> SweepSpec:
        """Inverse of :meth:`to_payload`."""
        fields = {k: v for k, v in data.items() if not k.startswith("_")}
        fields["reach"] = tuple(fields["reach"])
        fields["random"] = {k: _Distribution(*v) for k, v in fields["random"].items()}
        return cls(**fields)

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str]) -> SweepSpec:
        """Load and validate a sweep spec; errors name the file and the key."""
        path = Path(path)
        data = load_yaml_mapping(path)
        return cls.from_mapping(data, base_dir=path.parent, source=str(path))

    @classmethod
    def from_mapping(
        cls, data: Mapping[str, Any], *, base_dir: Path | None = None, source: str = "sweep"
    ) -> SweepSpec:
        """Validate a parsed spec mapping (see the module docstring)."""
        check_keys(data, required=_SPEC_REQUIRED, optional=_SPEC_OPTIONAL, where=source)
        base_dir = base_dir or Path.cwd()
        scenario, robot_path = _load_base(data["base"], base_dir, source)
        robot_config = RobotConfig.from_yaml(robot_path)
        robot = _robot_mapping(robot_config)
        n = robot_config.n
        lengths = [link.length for link in robot_config.links]
        reach = (max(0.0, 2 * max(lengths) - sum(lengths)), float(sum(lengths)))

        seed = data.get("seed", 0)
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            raise ConfigError(f"{source}: seed must be a whole number ≥ 0, got {seed!r}")
        tolerance = _number(data.get("tolerance", 1e-3), f"{source}: tolerance")
        if not tolerance > 0:
            raise ConfigError(f"{source}: tolerance must be > 0 [m], got {tolerance}")

        overrides_raw = data.get("overrides") or {}
        if not isinstance(overrides_raw, Mapping):
            raise ConfigError(f"{source}: overrides must be a mapping of axis names to values")
        check_keys(
            overrides_raw, required=(), optional=(*AXES, *_FIXED), where=f"{source}: overrides"
        )
        overrides = {}
        for key, value in overrides_raw.items():
            where = f"{source}: overrides.{key}"
            if key in _FIXED:
                number = _number(value, where)
                if key == "substeps":
                    if number != int(number) or number < 1:
                        raise ConfigError(f"{where}: expected a whole number ≥ 1, got {value!r}")
                    number = int(number)
                overrides[key] = number
            else:
                overrides[key] = _value(key, value, n, where)

        grid_raw = data.get("grid") or {}
        if not isinstance(grid_raw, Mapping):
            raise ConfigError(f"{source}: grid must be a mapping of axis names to value lists")
        check_keys(grid_raw, required=(), optional=(*AXES, "variant"), where=f"{source}: grid")
        grid: dict[str, list[Any]] = {}
        for axis, values in grid_raw.items():
            grid[axis] = _grid_values(axis, values, n, reach, f"{source}: grid.{axis}")

        random_raw = data.get("random") or {}
        if not isinstance(random_raw, Mapping):
            raise ConfigError(f"{source}: random must be a mapping with count and axes")
        check_keys(random_raw, required=(), optional=("count", *AXES), where=f"{source}: random")
        count = random_raw.get("count", 1)
        if not isinstance(count, int) or isinstance(count, bool) or count < 1:
            raise ConfigError(f"{source}: random.count must be a whole number ≥ 1, got {count!r}")
        random = {
            axis: _distribution(axis, spec, n, f"{source}: random.{axis}")
            for axis, spec in random_raw.items()
            if axis != "count"
        }
        both = sorted(set(grid) & set(random))
        if both:
            raise ConfigError(
                f"{source}: axis {', '.join(both)} is in both grid and random; keep it in one"
            )
        return cls(
            name=str(data["name"]),
            scenario=scenario,
            robot=robot,
            n=n,
            reach=reach,
            seed=seed,
            tolerance=tolerance,
            overrides=overrides,
            grid=grid,
            count=count,
            random=random,
            description=str(data.get("description", "")),
            source=source,
        )


def _load_base(base: Any, base_dir: Path, source: str) -> tuple[dict[str, Any], Path]:
    if isinstance(base, str):
        scenario_path = Path(base)
        if not scenario_path.is_absolute():
            scenario_path = base_dir / scenario_path
        scenario = load_yaml_mapping(scenario_path)
        scenario_dir = scenario_path.parent
    elif isinstance(base, Mapping):
        scenario = dict(base)
        scenario_dir = base_dir
    else:
        raise ConfigError(
            f"{source}: base must be a scenario file path or an inline scenario mapping"
        )
    if "robot" not in scenario:
        raise ConfigError(f"{source}: base scenario: missing required key 'robot'")
    robot_path = Path(str(scenario.pop("robot")))
    if not robot_path.is_absolute():
        robot_path = scenario_dir / robot_path
    return scenario, robot_path


def _robot_mapping(config: RobotConfig) -> dict[str, Any]:
    return {
        "name": config.name,
        "convention": config.convention,
        "torque_limit": list(config.torque_limits),
        "reduction": list(config.reductions),
        "position_limit": config.position_limit,
        "velocity_limit": config.velocity_limit,
        "width": config.width,
        "description": config.description,
        "links": [
            {"mass": lk.mass, "length": lk.length, "com": lk.com, "inertia": lk.inertia}
            for lk in config.links
        ],
    }


def _value(axis: str, value: Any, n: int, where: str) -> Any:
    """Normalize one axis value to plain JSON-able data, checking its type and range."""
    if axis in _STRING_AXES:
        allowed = _STRING_AXES[axis]
        if value not in allowed:
            raise ConfigError(f"{where}: {value!r} is not one of {', '.join(allowed)}")
        return str(value)
    if axis == "q0":
        return _vector(value, n, where, broadcast=False)
    if axis == "target":
        return _vector(value, 2, where, broadcast=False)
    if axis in MISMATCH_AXES:
        values = _vector(value, n, where, broadcast=True)
        if any(v <= -1 for v in values):
            raise ConfigError(f"{where}: relative errors must be > -1 (the plant's value > 0)")
        return values if isinstance(value, (list, tuple)) else values[0]
    if axis in ("kp", "kd"):
        if isinstance(value, (list, tuple)):
            values = _vector(value, 2, where, broadcast=False)
        else:
            values = [_number(value, where)]
        if any(v <= 0 for v in values):
            raise ConfigError(f"{where}: gains must be > 0, got {value!r}")
        return values if len(values) == 2 else values[0]
    if axis == "torque_limit":
        if isinstance(value, (list, tuple)):
            values = _vector(value, n - 1, where, broadcast=False)
        else:
            values = [_number(value, where)]
        if any(v <= 0 for v in values):
            raise ConfigError(f"{where}: torque limits must be > 0 [N·m], got {value!r}")
        return values if isinstance(value, (list, tuple)) else values[0]
    number = _number(value, where)
    if axis == "r" and not number > 0:
        raise ConfigError(f"{where}: r must be > 0, got {value!r}")
    if axis in ("viscous", "coulomb") and number < 0:
        raise ConfigError(f"{where}: friction must be ≥ 0, got {value!r}")
    return number


def _grid_values(
    axis: str, values: Any, n: int, reach: tuple[float, float], where: str
) -> list[Any]:
    if axis == "target" and isinstance(values, Mapping):
        check_keys(values, required=("annulus_grid",), where=where)
        options = values["annulus_grid"]
        if not isinstance(options, Mapping):
            raise ConfigError(f"{where}.annulus_grid: expected {{spacing: s, margin: m}}")
        check_keys(options, required=("spacing",), optional=("margin",), where=where)
        spacing = _number(options["spacing"], f"{where}.spacing")
        margin = _number(options.get("margin", 0.0), f"{where}.margin")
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
                    normalized[key] = _value(key, value, n, f"{item_where}.{key}")
            variants.append(normalized)
        return variants
    return [_value(axis, value, n, f"{where}[{i}]") for i, value in enumerate(values)]


def _distribution(axis: str, spec: Any, n: int, where: str) -> _Distribution:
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
        return _Distribution(
            kind, [_value(axis, v, n, f"{where}.choice[{i}]") for i, v in enumerate(args)], where
        )
    if kind == "annulus":
        if axis != "target":
            raise ConfigError(f"{where}: the annulus distribution is for target only")
        if not isinstance(args, Mapping):
            raise ConfigError(f"{where}.annulus: expected {{margin: m}}")
        check_keys(args, required=(), optional=("margin",), where=f"{where}.annulus")
        return _Distribution(kind, _number(args.get("margin", 0.0), f"{where}.margin"), where)
    if axis in _STRING_AXES:
        raise ConfigError(f"{where}: {axis} takes a choice distribution, not {kind}")
    if not isinstance(args, list) or len(args) != 2:
        raise ConfigError(f"{where}.{kind}: expected [lo, hi]")
    bounds: list[Any] = []
    length = _axis_length(axis, n)
    for label, bound in zip(("lo", "hi"), args, strict=True):
        if isinstance(bound, list):
            bounds.append(
                _vector(bound, length or len(bound), f"{where}.{kind}.{label}", broadcast=False)
            )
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
    return _Distribution(kind, bounds, where)
