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

from pa_osc.config.coerce import (
    FieldError,
    Range,
    check_keys,
    integer,
    located,
    mapping,
    number,
    text,
    vector,
)
from pa_osc.config.expression import parse_expression
from pa_osc.config.io import load_yaml_mapping, relative_path
from pa_osc.config.reference import resolve
from pa_osc.config.robot_params import RobotConfig
from pa_osc.config.rules import joint_count
from pa_osc.config.sweep_axes import (
    AXES,
    FIXED,
    Distribution,
    axis_value,
    distribution,
    fixed_value,
    grid_values,
)
from pa_osc.errors import ConfigError

__all__ = ["SweepSpec"]

_SPEC_REQUIRED = ("name", "base")
_SPEC_OPTIONAL = ("description", "seed", "tolerance", "overrides", "grid", "random")
_TOLERANCE = Range(0.0, 1e3, low_open=True, unit="m", fix="give the settling tolerance > 0 in [m]")
_REACH = Range(0.0, 1e6, unit="m")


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
    random: Mapping[str, Distribution] = field(default_factory=dict)
    description: str = ""
    source: str = ""

    def __post_init__(self) -> None:
        src = self.source or "sweep"
        with located(src):
            text(self.name, "name", empty=False)
            joint_count(integer(self.n, "n"), "n")
            inner, outer = vector(self.reach, "reach", _REACH, length=2)
            if not inner < outer:
                raise FieldError("reach", f"inner {inner} m must be below outer {outer} m")
            object.__setattr__(self, "reach", (inner, outer))
            integer(self.seed, "seed", 0)
            object.__setattr__(self, "tolerance", number(self.tolerance, "tolerance", _TOLERANCE))
            if isinstance(self.count, bool) or not isinstance(self.count, int) or self.count < 1:
                raise FieldError(
                    "random",
                    f"count must be a whole number ≥ 1, got {self.count!r}; give the number "
                    "of draws per grid cell",
                )
            mapping(self.scenario, "base", check=False)
            mapping(self.robot, "robot", check=False)
            text(self.description, "description")
        overrides = mapping(self.overrides, f"{src}: overrides", optional=(*AXES, *FIXED))
        normalized = {}
        for key, value in overrides.items():
            where = f"{src}: overrides.{key}"
            if key in FIXED:
                normalized[key] = fixed_value(key, value, where)
            else:
                normalized[key] = axis_value(key, value, self.n, where)
        object.__setattr__(self, "overrides", normalized)
        grid = mapping(self.grid, f"{src}: grid", optional=(*AXES, "variant"))
        object.__setattr__(
            self,
            "grid",
            {
                axis: grid_values(axis, values, self.n, self.reach, f"{src}: grid.{axis}")
                for axis, values in grid.items()
            },
        )
        random = mapping(self.random, f"{src}: random", optional=AXES)
        object.__setattr__(
            self,
            "random",
            {
                axis: spec
                if isinstance(spec, Distribution)
                else distribution(axis, spec, self.n, f"{src}: random.{axis}")
                for axis, spec in random.items()
            },
        )
        both = sorted(set(self.grid) & set(self.random))
        if both:
            raise ConfigError(
                f"{src}: axis {', '.join(both)} is in both grid and random; keep it in one"
            )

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
        for axis, draw in self.random.items():
            values[axis] = draw.draw(rng, axis, self)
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
        fields["random"] = {k: Distribution(*v) for k, v in fields["random"].items()}
        return cls(**fields)

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str]) -> SweepSpec:
        """Load and validate a sweep spec (or a shipped one by name); errors name the
        file and the key."""
        path = resolve(path, "sweeps")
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
        robot_config = RobotConfig.from_yaml(robot_path)  # its errors name the robot file
        lengths = [link.length for link in robot_config.links]
        random = dict(mapping(data.get("random") or {}, f"{source}: random", check=False))
        count = random.pop("count", 1)
        with located(source):
            return cls(
                name=data["name"],
                scenario=scenario,
                robot=_robot_mapping(robot_config),
                n=robot_config.n,
                reach=(max(0.0, 2 * max(lengths) - sum(lengths)), float(sum(lengths))),
                seed=data.get("seed", 0),
                tolerance=parse_expression(data.get("tolerance", 1e-3), where="tolerance"),
                overrides=data.get("overrides") or {},
                grid=data.get("grid") or {},
                count=count,
                random=random,
                description=data.get("description", ""),
                source=source,
            )


def _load_base(base: Any, base_dir: Path, source: str) -> tuple[dict[str, Any], Path]:
    if isinstance(base, str):
        scenario_path = relative_path(base, base_dir)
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
        "links": [lk.to_mapping() for lk in config.links],
    }
