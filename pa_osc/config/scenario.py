"""Scenarios: a robot, an initial state, a task, a law, QP settings and a duration, from YAML.

Schema (``configs/scenarios/*.yaml``; angles may be written as ``pi/2``-style
expressions, or given in degrees under ``q0_deg``)::

    name: pa2_stabilization
    description: free text
    robot: ../robots/pa2_y_cw.yaml     # relative to this file
    q0: [1.6, 0.9, 0.5]                # [rad]  (or q0_deg: [...])
    law: pd                            # pd (eq. 15) | id (eq. 20)
    gains: {kp: 50, kd: 50}            # number, pair (diagonal) or 2×2
    task: {type: setpoint, target: [1.7, -1.2]}
    #     {type: sinusoid, center: [-1, -1.5], amplitude: [0, 0.2], omega: pi, phase: 0}
    #     {type: waypoints, times: [0, 2], points: [[1, 1], [1.5, 0.5]]}
    secondary: {type: joint_range, joints: [1, 3, 4], lower: -pi, upper: pi, k0: 10, kv: 0}
    qp: {r: 1.0, mode: paper, eps_abs: 1.0e-10, eps_rel: 0, max_iter: 1000}
    torque_limit: 10.0                 # optional override of the robot's [N·m]
    duration: 20.0                     # [s]
    dt: 0.001                          # control period [s] (zero-order hold)
    substeps: 1                        # RK4 steps of the plant per control period
"""

from __future__ import annotations

import ast
import dataclasses
import math
import operator
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pa_osc.config.io import check_keys, load_yaml_mapping
from pa_osc.config.robot import Robot
from pa_osc.core.controller import OperationalSpaceController
from pa_osc.core.laws import InverseDynamicsLaw, Law, PDLaw, gain_matrix
from pa_osc.core.qp import QPSettings
from pa_osc.core.tasks import (
    JointRangeObjective,
    SetPoint,
    Sinusoid,
    Task,
    Waypoints,
    check_reachable,
)
from pa_osc.errors import ConfigError

__all__ = ["LAWS", "Scenario", "parse_angle"]

LAWS = ("pd", "id")

_OPERATORS: dict[type, Callable[..., float]] = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.USub: operator.neg,
    ast.UAdd: operator.pos,
}


def parse_angle(value: Any, *, where: str = "value") -> float:
    """A number, or an arithmetic expression in ``pi`` such as ``"pi/8"`` or ``"-3*pi/4"``."""
    if isinstance(value, bool):
        raise ConfigError(f"{where}: expected a number, got {value!r}")
    if isinstance(value, (int, float)):
        return float(value)
    if not isinstance(value, str):
        raise ConfigError(f"{where}: expected a number or an expression like pi/2, got {value!r}")

    def evaluate(node: ast.AST) -> float:
        if isinstance(node, ast.Expression):
            return evaluate(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
            return float(node.value)
        if isinstance(node, ast.Name) and node.id == "pi":
            return math.pi
        if isinstance(node, ast.BinOp) and type(node.op) in _OPERATORS:
            return _OPERATORS[type(node.op)](evaluate(node.left), evaluate(node.right))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _OPERATORS:
            return _OPERATORS[type(node.op)](evaluate(node.operand))
        raise ConfigError(f"{where}: {value!r} is not a number or an arithmetic expression in pi")

    try:
        tree = ast.parse(value.strip(), mode="eval")
    except SyntaxError:
        raise ConfigError(f"{where}: cannot parse {value!r}; write e.g. 1.57 or pi/2") from None
    try:
        return evaluate(tree)
    except (ZeroDivisionError, OverflowError) as exc:
        raise ConfigError(f"{where}: {value!r} has no finite value ({exc})") from None


def _angles(values: Any, *, where: str) -> np.ndarray:
    if not isinstance(values, (list, tuple)):
        raise ConfigError(f"{where}: expected a list of angles")
    return np.array([parse_angle(v, where=f"{where}[{i}]") for i, v in enumerate(values)])


def _numbers(values: Any, *, where: str, length: int | None = None) -> np.ndarray:
    if not isinstance(values, (list, tuple)):
        raise ConfigError(f"{where}: expected a list of numbers, got {values!r}")
    array = np.array([parse_angle(v, where=f"{where}[{i}]") for i, v in enumerate(values)])
    if length is not None and array.shape != (length,):
        raise ConfigError(f"{where}: expected {length} numbers, got {len(values)}")
    return array


_TASK_KEYS = {
    "setpoint": (("type", "target"), ()),
    "sinusoid": (("type", "center", "amplitude", "omega"), ("phase",)),
    "waypoints": (("type", "times", "points"), ()),
}


def _parse_task(data: Any, *, where: str) -> Task:
    if not isinstance(data, Mapping) or "type" not in data:
        raise ConfigError(f"{where}: expected a mapping with a 'type' ({', '.join(_TASK_KEYS)})")
    kind = data["type"]
    if kind not in _TASK_KEYS:
        raise ConfigError(f"{where}: task type {kind!r} is not one of {', '.join(_TASK_KEYS)}")
    required, optional = _TASK_KEYS[kind]
    check_keys(data, required=required, optional=optional, where=where)
    if kind == "setpoint":
        return SetPoint(_numbers(data["target"], where=f"{where}.target", length=2))
    if kind == "sinusoid":
        return Sinusoid(
            center=_numbers(data["center"], where=f"{where}.center", length=2),
            amplitude=_numbers(data["amplitude"], where=f"{where}.amplitude", length=2),
            omega=parse_angle(data["omega"], where=f"{where}.omega"),
            phase=parse_angle(data.get("phase", 0.0), where=f"{where}.phase"),
        )
    points = data["points"]
    if not isinstance(points, list):
        raise ConfigError(f"{where}.points: expected a list of [x, y] pairs")
    return Waypoints(
        times=_numbers(data["times"], where=f"{where}.times"),
        points=np.array(
            [_numbers(p, where=f"{where}.points[{i}]", length=2) for i, p in enumerate(points)]
        ),
    )


def _parse_secondary(data: Any, n: int, *, where: str) -> tuple[JointRangeObjective, float]:
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: expected a mapping with type: joint_range")
    check_keys(
        data,
        required=("type", "joints", "lower", "upper", "k0"),
        optional=("kv",),
        where=where,
    )
    if data["type"] != "joint_range":
        raise ConfigError(f"{where}: secondary type {data['type']!r} is not 'joint_range'")
    joints = data["joints"]
    if not isinstance(joints, list) or not all(isinstance(j, int) for j in joints):
        raise ConfigError(f"{where}.joints: expected a list of 1-based joint numbers")
    for j in joints:
        if not 1 <= j <= n:
            raise ConfigError(f"{where}.joints: joint {j} does not exist (joints are 1..{n})")

    def per_joint(key: str) -> tuple[float, ...]:
        value = data[key]
        if isinstance(value, list):
            values = _numbers(value, where=f"{where}.{key}", length=len(joints))
        else:
            values = np.full(len(joints), parse_angle(value, where=f"{where}.{key}"))
        return tuple(float(v) for v in values)

    objective = JointRangeObjective(
        joints=tuple(j - 1 for j in joints),
        lower=per_joint("lower"),
        upper=per_joint("upper"),
        k0=parse_angle(data["k0"], where=f"{where}.k0"),
    )
    return objective, parse_angle(data.get("kv", 0.0), where=f"{where}.kv")


def _qp_value(key: str, value: Any, source: str) -> Any:
    where = f"{source}: qp.{key}"
    if key == "mode":
        return str(value)
    if key == "warm_start":
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if key == "max_iter":
        if not isinstance(value, int) or isinstance(value, bool):
            raise ConfigError(f"{where}: expected a whole number, got {value!r}")
        return value
    return parse_angle(value, where=where)


def _whole(value: Any, *, where: str) -> int:
    if not isinstance(value, int) or isinstance(value, bool):
        raise ConfigError(f"{where}: expected a whole number ≥ 1, got {value!r}")
    return value


_SCENARIO_REQUIRED = ("name", "robot", "law", "gains", "task", "duration", "dt")
_SCENARIO_OPTIONAL = (
    "description",
    "q0",
    "q0_deg",
    "dq0",
    "secondary",
    "qp",
    "torque_limit",
    "substeps",
    "paper",
)


@dataclass(frozen=True)
class Scenario:
    """A complete simulation case.

    Attributes:
        name: scenario name.
        robot: the controller's (and by default the plant's) model.
        q0: initial joint angles in [rad], (N,).
        dq0: initial joint velocities in [rad/s], (N,) (zero: the method assumes rest).
        law: ``"pd"`` or ``"id"``.
        kp: 2×2 position gain.
        kd: 2×2 velocity gain.
        task: the end-effector reference.
        secondary: joint-range objective (ID law only), or None.
        kv: velocity feedback of the secondary task [1/s] (0: the paper's form).
        qp: QP settings.
        torque_limits: (u_min, u_max) in [N·m].
        duration: simulated time in [s].
        dt: control period in [s].
        substeps: RK4 steps per control period.
        description: free text.
        paper: the paper's published figures for this case (free-form mapping).
        source: file the scenario came from.
    """

    name: str
    robot: Robot = field(repr=False)
    q0: np.ndarray
    law: str
    kp: np.ndarray
    kd: np.ndarray
    task: Task
    duration: float
    dt: float
    dq0: np.ndarray | None = None
    secondary: JointRangeObjective | None = None
    kv: float = 0.0
    qp: QPSettings = field(default_factory=QPSettings)
    torque_limits: tuple[np.ndarray, np.ndarray] | None = None
    substeps: int = 1
    description: str = ""
    paper: Mapping[str, Any] = field(default_factory=dict)
    source: str = ""

    def __post_init__(self) -> None:
        where = self.source or self.name
        n = self.robot.n
        q0 = np.asarray(self.q0, dtype=float).reshape(-1)
        if q0.shape != (n,):
            raise ConfigError(f"{where}: q0 needs {n} angles (N = {n}), got {q0.shape[0]}")
        if not np.all(np.isfinite(q0)):
            raise ConfigError(f"{where}: q0 must be finite angles [rad], got {q0.tolist()}")
        object.__setattr__(self, "q0", q0)
        dq0 = np.zeros(n) if self.dq0 is None else np.asarray(self.dq0, float).reshape(-1)
        if dq0.shape != (n,):
            raise ConfigError(f"{where}: dq0 needs {n} velocities, got {dq0.shape[0]}")
        if not np.all(np.isfinite(dq0)):
            raise ConfigError(f"{where}: dq0 must be finite [rad/s], got {dq0.tolist()}")
        object.__setattr__(self, "dq0", dq0)
        if self.law not in LAWS:
            raise ConfigError(f"{where}: law {self.law!r} is not one of {', '.join(LAWS)}")
        if self.secondary is not None and self.law != "id":
            raise ConfigError(
                f"{where}: a secondary task needs the inverse-dynamics law (law: id), "
                "the PD law has no null-space term"
            )
        if self.secondary is not None and not all(0 <= j < n for j in self.secondary.joints):
            raise ConfigError(
                f"{where}: the secondary task names joints {list(self.secondary.joints)} "
                f"(0-based), but the arm has joints 0..{n - 1}"
            )
        for key in ("duration", "dt"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"{where}: {key} must be a number > 0 [s], got {value!r}")
        if self.dt > self.duration:
            raise ConfigError(f"{where}: dt = {self.dt} s exceeds duration = {self.duration} s")
        if int(self.substeps) < 1:
            raise ConfigError(f"{where}: substeps must be ≥ 1, got {self.substeps}")
        limits = self.torque_limits or self.robot.torque_limits
        lower = np.asarray(limits[0], float).reshape(-1)
        upper = np.asarray(limits[1], float).reshape(-1)
        if (
            lower.shape != (n - 1,)
            or upper.shape != (n - 1,)
            or np.any(np.isnan(lower) | np.isnan(upper))
            or np.any(lower > 0)
            or np.any(upper < 0)
            or np.any(lower >= upper)
        ):
            raise ConfigError(
                f"{where}: torque limits need {n - 1} entries each with u_min ≤ 0 ≤ u_max and "
                f"u_min < u_max, got u_min = {lower.tolist()}, u_max = {upper.tolist()} [N·m]; "
                "give torque_limit > 0 (it bounds |u|)"
            )
        object.__setattr__(self, "torque_limits", (lower, upper))
        check_reachable(self.task, self.robot.reach(), self.duration)

    @property
    def steps(self) -> int:
        """Number of control periods in the run."""
        return round(self.duration / self.dt)

    def make_law(self) -> Law:
        """The scenario's law, freshly built."""
        if self.law == "pd":
            return PDLaw(self.kp, self.kd)
        return InverseDynamicsLaw(self.kp, self.kd, secondary=self.secondary, kv=self.kv)

    def make_controller(self, robot: Robot | None = None) -> OperationalSpaceController:
        """A controller with ``reset()`` and ``torques(t, q, dq) -> u`` for any plant.

        Args:
            robot: the controller's model; default the scenario's robot.
        """
        return OperationalSpaceController(
            robot or self.robot,
            self.make_law(),
            self.task,
            qp=self.qp,
            torque_limits=self.torque_limits,
        )

    def with_overrides(self, **changes: Any) -> Scenario:
        """A copy with fields replaced and re-validated.

        Besides the fields, ``target=(x, y)`` replaces the task by a set-point,
        ``r=`` and ``mode=`` replace those QP settings, and ``torque_limit=`` sets
        symmetric limits (a number or one per motor).
        """
        changes = dict(changes)
        if "target" in changes:
            changes["task"] = SetPoint(np.asarray(changes.pop("target"), dtype=float))
        qp_changes = {k: changes.pop(k) for k in ("r", "mode", "eps_abs") if k in changes}
        if qp_changes:
            changes["qp"] = dataclasses.replace(self.qp, **qp_changes)
        if "torque_limit" in changes:
            limit = np.broadcast_to(
                np.asarray(changes.pop("torque_limit"), float), (self.robot.n - 1,)
            ).copy()
            changes["torque_limits"] = (-limit, limit)
        for key in ("kp", "kd"):
            if key in changes:
                changes[key] = gain_matrix(changes[key], key)
        unknown = [k for k in changes if k not in {f.name for f in dataclasses.fields(self)}]
        if unknown:
            raise ConfigError(f"unknown scenario override(s): {', '.join(unknown)}")
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str]) -> Scenario:
        """Load and validate a scenario file; errors name the file and the key."""
        path = Path(path)
        data = load_yaml_mapping(path)
        return cls.from_mapping(data, base_dir=path.parent, source=str(path))

    @classmethod
    def from_mapping(
        cls, data: Mapping[str, Any], *, base_dir: Path | None = None, source: str = "scenario"
    ) -> Scenario:
        """Validate a parsed scenario mapping (see the module docstring)."""
        check_keys(data, required=_SCENARIO_REQUIRED, optional=_SCENARIO_OPTIONAL, where=source)
        robot_path = Path(str(data["robot"]))
        if not robot_path.is_absolute() and base_dir is not None:
            robot_path = base_dir / robot_path
        robot = Robot.from_config(robot_path)
        if ("q0" in data) == ("q0_deg" in data):
            raise ConfigError(f"{source}: give exactly one of 'q0' [rad] or 'q0_deg' [deg]")
        if "q0" in data:
            q0 = _angles(data["q0"], where=f"{source}: q0")
        else:
            q0 = np.deg2rad(_angles(data["q0_deg"], where=f"{source}: q0_deg"))
        gains = data["gains"]
        if not isinstance(gains, Mapping):
            raise ConfigError(f"{source}: gains must be a mapping with kp and kd")
        check_keys(gains, required=("kp", "kd"), where=f"{source}: gains")
        secondary, kv = None, 0.0
        if data.get("secondary") is not None:
            secondary, kv = _parse_secondary(
                data["secondary"], robot.n, where=f"{source}: secondary"
            )
        qp_data = data.get("qp") or {}
        if not isinstance(qp_data, Mapping):
            raise ConfigError(f"{source}: qp must be a mapping")
        allowed_qp = [f.name for f in dataclasses.fields(QPSettings)]
        check_keys(qp_data, required=(), optional=allowed_qp, where=f"{source}: qp")
        try:
            qp = QPSettings(**{k: _qp_value(k, v, source) for k, v in qp_data.items()})
        except ConfigError as exc:
            if source in str(exc):
                raise
            raise ConfigError(f"{source}: {exc}") from None
        limits = None
        if "torque_limit" in data:
            raw = data["torque_limit"]
            try:
                values = np.broadcast_to(
                    np.asarray(raw if isinstance(raw, list) else [raw], dtype=float),
                    (robot.n - 1,),
                ).copy()
            except (TypeError, ValueError):
                raise ConfigError(
                    f"{source}: torque_limit must be a number > 0 [N·m] or {robot.n - 1} of "
                    f"them (one per motor), got {raw!r}"
                ) from None
            if np.any(values <= 0):
                raise ConfigError(
                    f"{source}: torque_limit must be > 0 [N·m] (it bounds |u|), got {raw!r}"
                )
            limits = (-values, values)
        return cls(
            name=str(data["name"]),
            robot=robot,
            q0=q0,
            dq0=None if "dq0" not in data else _numbers(data["dq0"], where=f"{source}: dq0"),
            law=str(data["law"]),
            kp=gain_matrix(gains["kp"], f"{source}: gains.kp"),
            kd=gain_matrix(gains["kd"], f"{source}: gains.kd"),
            task=_parse_task(data["task"], where=f"{source}: task"),
            secondary=secondary,
            kv=kv,
            qp=qp,
            torque_limits=limits,
            duration=parse_angle(data["duration"], where=f"{source}: duration"),
            dt=parse_angle(data["dt"], where=f"{source}: dt"),
            substeps=_whole(data.get("substeps", 1), where=f"{source}: substeps"),
            description=str(data.get("description", "")),
            paper=dict(data.get("paper") or {}),
            source=source,
        )
