"""Scenarios for cyclic robots (free-floating bases, named passive joints), from YAML.

Schema (``configs/scenarios/*.yaml`` whose ``robot`` is a cyclic robot config, one with
a ``base`` key: :mod:`pa_osc.config.cyclic_robot`)::

    name: space_planar_track
    robot: ../robots/space_planar3.yaml
    q0: [0.3, 1.2, 0.9]            # [rad] the joints after the base (the base starts
                                   # at the origin, at rest: zero momentum), or all nq
                                   # coordinates (planar base: x, y, cos θ, sin θ first;
                                   # free: x, y, z, qx, qy, qz, qw)
    law: id                        # pd (eq. 15) | id (eq. 20)
    gains: {kp: 25, kd: 10}        # number, d numbers (diagonal) or d×d
    task: {type: setpoint, target: [1.0, 1.2]}          # d = 2 or 3 numbers [m]
    #     {type: sinusoid, center: [...], amplitude: [...], omega: 1.0, phase: [...]}
    #     {type: circle, center: [...], radius: 0.2, omega: 1.0, axes: [0, 1]}
    null_space_damping: 20.0       # k_n [1/s] (ID law); 0: none
    sigma0: 1.0e-2                 # σ₀ [m/rad] of the robust Λ (ID law)
    qp: {mode: exact}              # as for PA^(N-1) scenarios
    torque_limit: 10.0             # optional override [N·m]
    duration: 10.0                 # [s]
    dt: 0.002                      # control period [s] (zero-order hold)
    substeps: 1                    # RKMK4 steps per control period

:func:`load_scenario` reads either kind: a :class:`~pa_osc.config.scenario.Scenario` for
a PA^(N-1) arm, a :class:`CyclicScenario` otherwise.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pa_osc.config.coerce import (
    ANY,
    FieldError,
    check_keys,
    expression,
    expressions,
    integer,
    located,
    mapping,
    number,
    one_of,
    per_joint,
    text,
    vector,
)
from pa_osc.config.cyclic_robot import is_cyclic_robot_file, load_cyclic_robot
from pa_osc.config.io import load_yaml_mapping, relative_path
from pa_osc.config.reference import resolve
from pa_osc.config.rules import ANGLE, DURATION, GAIN, TORQUE_LIMIT
from pa_osc.config.scenario import Scenario
from pa_osc.config.scenario_sections import parse_qp
from pa_osc.core.cyclic_controller import CyclicController
from pa_osc.core.cyclic_laws import CyclicIDLaw, CyclicLaw, CyclicPDLaw
from pa_osc.core.cyclic_model import CyclicRobotModel
from pa_osc.core.laws import DEFAULT_NULL_SPACE_DAMPING, DEFAULT_SIGMA0
from pa_osc.core.point_tasks import PointSinusoid, PointTarget, point_circle
from pa_osc.core.qp import QPSettings
from pa_osc.core.tasks import Task
from pa_osc.errors import ConfigError, preview

__all__ = ["CyclicScenario", "is_cyclic_scenario_file", "load_scenario", "parse_point_task"]

_REQUIRED = ("name", "robot", "q0", "law", "gains", "task", "duration", "dt")
_OPTIONAL = (
    "description",
    "null_space_damping",
    "sigma0",
    "qp",
    "torque_limit",
    "substeps",
)
_TASKS = {
    "setpoint": (("target",), ()),
    "sinusoid": (("center", "amplitude", "omega"), ("phase",)),
    "circle": (("center", "radius", "omega"), ("axes",)),
}


@dataclass(frozen=True)
class CyclicScenario:
    """A simulation case for a :class:`~pa_osc.core.cyclic_model.CyclicRobotModel`.

    Attributes:
        name: scenario name.
        robot: the model (controller and plant).
        q0: initial configuration (nq,) (base at the origin unless given in full).
        v0: initial velocity (nv,) (default rest: zero momentum).
        law: ``"pd"`` or ``"id"``.
        kp, kd: task gains (a number, d numbers or d×d).
        task: a point task of dimension ``robot.task_dim``.
        duration: [s].
        dt: control period [s].
        substeps: RKMK4 steps per period (≥ 1).
        null_space_damping: k_n [1/s] (ID law).
        sigma0: σ₀ [m/rad] (ID law).
        qp: QP settings.
        torque_limits: (u_min, u_max) [N·m], (m,) each; default the robot's.
        description: free text.
        source: the file it came from.
    """

    name: str
    robot: CyclicRobotModel = field(repr=False)
    q0: np.ndarray
    law: str
    kp: Any
    kd: Any
    task: Task
    duration: float
    dt: float
    v0: np.ndarray | None = None
    substeps: int = 1
    null_space_damping: float = DEFAULT_NULL_SPACE_DAMPING
    sigma0: float = DEFAULT_SIGMA0
    qp: QPSettings = field(default_factory=QPSettings)
    torque_limits: tuple[np.ndarray, np.ndarray] | None = None
    description: str = ""
    source: str = ""

    def __post_init__(self) -> None:
        with located(self.source or self.name):
            text(self.name, "name", empty=False)
            robot = self.robot
            object.__setattr__(self, "q0", _initial_configuration(self.q0, robot))
            v0 = np.zeros(robot.nv) if self.v0 is None else np.asarray(self.v0, dtype=float)
            if v0.shape != (robot.nv,):
                raise ConfigError(f"v0: expected {robot.nv} velocities, got {v0.shape}")
            object.__setattr__(self, "v0", v0)
            one_of(self.law, ("pd", "id"), "law")
            dim = getattr(self.task, "dim", 2)
            if dim != robot.task_dim:
                raise ConfigError(
                    f"task: a {dim}-D task for a robot whose task is {robot.task_dim}-D; give "
                    f"{robot.task_dim} numbers per point"
                )
            for key in ("duration", "dt"):
                object.__setattr__(self, key, number(getattr(self, key), key, DURATION))
            periods = self.duration / self.dt
            if abs(periods - round(periods)) > 1e-9 * max(1.0, periods):
                raise ConfigError(
                    f"dt: {self.dt} s does not divide duration = {self.duration} s; give a "
                    "dt that does"
                )
            object.__setattr__(self, "substeps", integer(self.substeps, "substeps", 1, 10**4))
            limits = self.torque_limits or robot.torque_limits
            object.__setattr__(
                self, "torque_limits", (np.asarray(limits[0]), np.asarray(limits[1]))
            )
            self.make_law()  # checks the gains, k_n and σ₀

    @property
    def steps(self) -> int:
        """Number of control periods."""
        return round(self.duration / self.dt)

    def make_law(self) -> CyclicLaw:
        """The scenario's law, freshly built."""
        dim = self.robot.task_dim
        if self.law == "pd":
            return CyclicPDLaw(self.kp, self.kd, dim)
        return CyclicIDLaw(self.kp, self.kd, dim, self.null_space_damping, self.sigma0)

    def make_controller(self) -> CyclicController:
        """A controller with ``torques(t, q, v) -> u``."""
        return CyclicController(
            self.robot, self.make_law(), self.task, qp=self.qp, torque_limits=self.torque_limits
        )

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str]) -> CyclicScenario:
        """Load a scenario file, or a shipped one by name (see the module docstring)."""
        path = resolve(path, "scenarios")
        data = load_yaml_mapping(path)
        return cls.from_mapping(data, base_dir=path.parent, source=str(path))

    @classmethod
    def from_mapping(
        cls, data: Mapping[str, Any], *, base_dir: Path | None = None, source: str = "scenario"
    ) -> CyclicScenario:
        """Validate a parsed scenario mapping."""
        check_keys(data, required=_REQUIRED, optional=_OPTIONAL, where=source)
        robot = load_cyclic_robot(relative_path(data["robot"], base_dir))
        with located(source):
            gains = mapping(data["gains"], "gains", required=("kp", "kd"))
            limits = None
            if "torque_limit" in data:
                box = np.array(
                    per_joint(
                        data["torque_limit"], len(robot.actuated), "torque_limit", TORQUE_LIMIT
                    )
                )
                limits = (-box, box)
            return cls(
                name=data["name"],
                robot=robot,
                q0=np.array(expressions(data["q0"], "q0"), dtype=float),
                law=data["law"],
                kp=expressions(gains["kp"], "gains.kp"),
                kd=expressions(gains["kd"], "gains.kd"),
                task=parse_point_task(data["task"]),
                duration=expression(data["duration"], where="duration"),
                dt=expression(data["dt"], where="dt"),
                substeps=data.get("substeps", 1),
                null_space_damping=number(
                    data.get("null_space_damping", DEFAULT_NULL_SPACE_DAMPING),
                    "null_space_damping",
                    GAIN,
                ),
                sigma0=number(data.get("sigma0", DEFAULT_SIGMA0), "sigma0", GAIN),
                qp=parse_qp(data.get("qp") or {}),
                torque_limits=limits,
                description=str(data.get("description", "")),
                source=source,
            )

    def with_overrides(self, **changes: Any) -> CyclicScenario:
        """A copy with fields replaced (``mode=`` replaces the QP mode)."""
        import dataclasses

        if "mode" in changes:
            changes["qp"] = dataclasses.replace(self.qp, mode=changes.pop("mode"))
        return dataclasses.replace(self, **changes)


def parse_point_task(data: Any, where: str = "task") -> Task:
    """A point task from ``{type: setpoint | sinusoid | circle, ...}`` (2-D or 3-D)."""
    if not isinstance(data, Mapping) or data.get("type") not in _TASKS:
        raise ConfigError(
            f"{where}: expected a mapping with type one of {', '.join(_TASKS)}, got {data!r}"
        )
    required, optional = _TASKS[data["type"]]
    mapping(data, where, required=("type", *required), optional=optional)
    with located("", where):
        if data["type"] == "setpoint":
            return PointTarget(np.array(vector(expressions(data["target"], "target"), "target")))
        center = np.array(vector(expressions(data["center"], "center"), "center"))
        omega = number(expression(data["omega"], where="omega"), "omega")
        if data["type"] == "circle":
            axes = _circle_axes(data.get("axes", [0, 1]), len(center))
            radius = number(expression(data["radius"], where="radius"), "radius")
            return point_circle(center, radius, omega, axes)
        amplitude = np.array(vector(expressions(data["amplitude"], "amplitude"), "amplitude"))
        phase = data.get("phase", 0.0)
        phase = (
            expressions(phase, "phase")
            if isinstance(phase, list)
            else expression(phase, where="phase")
        )
        return PointSinusoid(center, amplitude, omega, np.asarray(phase, dtype=float))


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


def _initial_configuration(value: Any, robot: CyclicRobotModel) -> np.ndarray:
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


def is_cyclic_scenario_file(path: str | os.PathLike[str]) -> bool:
    """True for a scenario YAML whose ``robot`` is a cyclic robot config."""
    path = Path(path)
    data = load_yaml_mapping(path)
    robot = data.get("robot")
    return robot is not None and is_cyclic_robot_file(relative_path(robot, path.parent))


def load_scenario(path: str | os.PathLike[str]) -> Scenario | CyclicScenario:
    """A PA^(N-1) :class:`~pa_osc.config.scenario.Scenario` or a :class:`CyclicScenario`,
    from a file or the name of a shipped one (``"pa2_stabilization"``)."""
    path = resolve(path, "scenarios")
    if is_cyclic_scenario_file(path):
        return CyclicScenario.from_yaml(path)
    return Scenario.from_yaml(path)
