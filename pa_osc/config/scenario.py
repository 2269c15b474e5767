"""Scenarios: a robot, an initial state, a task, a law, QP settings and a duration, from YAML.

Schema (``configs/scenarios/*.yaml``; angles may be written as ``pi/2``-style
expressions, or given in degrees under ``q0_deg``)::

    name: pa2_stabilization
    description: free text
    robot: ../robots/pa2_y_cw.yaml     # relative to this file; a .urdf works too
    q0: [1.6, 0.9, 0.5]                # [rad]  (or q0_deg: [...])
    law: pd                            # pd (eq. 15) | id (eq. 20)
    gains: {kp: 50, kd: 50}            # number, pair (diagonal) or 2×2
    task: {type: setpoint, target: [1.7, -1.2]}
    #     {type: sinusoid, center: [-1, -1.5], amplitude: [0, 0.2], omega: pi, phase: 0}
    #     {type: waypoints, times: [0, 2], points: [[1, 1], [1.5, 0.5]]}
    secondary: {type: joint_range, joints: [1, 3, 4], lower: -pi, upper: pi, k0: 10}
    null_space_damping: 2.0            # k_n [1/s] (ID law); or null_space: none (the paper's)
    null_space_form: plain             # plain (q̈0 = −k_n q̇, default) | dissipative (ID law)
    sigma0: 1.0e-3                     # σ₀ [m/rad] of the robust Λ (ID law); 0: plain inverse
    #          {type: manipulability, k0: 0.1, kv: 2}   (away from constrained singularities)
    qp: {r: 1.0, mode: paper, eps_abs: 1.0e-10, eps_rel: 0, max_iter: 1000}
    torque_limit: 10.0                 # optional override of the robot's [N·m]
    duration: 20.0                     # [s]
    dt: 0.001                          # control period [s] (zero-order hold)
    substeps: auto                     # RK4 steps per control period: auto (default) or ≥ 1
    dq0: [0.002, 0, 0]                 # optional initial velocity [rad/s]
    momentum: 0.01                     # optional p1 = A q̇0 [kg·m²/s]: q̇0 = P dq0 + A⁺ p1
    law_momentum: measured             # measured (p1 = A q̇ each step) | zero (the paper's)

A scenario whose ``robot`` is a URDF-based config (a ``base`` key, :mod:`pa_osc.config.robot`:
a floating base or named passive joints) is the same :class:`Scenario`, with these keys::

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
    null_space_form: plain         # plain (default) | dissipative (ID law)
    sigma0: 1.0e-2                 # σ₀ [m/rad] of the robust Λ (ID law)
    qp: {mode: exact}
    torque_limit: 10.0             # optional override [N·m]
    duration: 10.0                 # [s]
    dt: 0.002                      # control period [s] (zero-order hold)
    substeps: 1                    # RKMK4 steps per control period

:class:`Scenario` checks every field in its constructor with the shared rules
(:mod:`pa_osc.config.rules`: bounded gains, durations, angles and torque limits;
booleans and strings are not numbers); :meth:`Scenario.from_mapping` only maps keys to
fields, evaluates the ``pi/2``-style expressions and puts the file in front of errors.
"""

from __future__ import annotations

import dataclasses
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
    one_of,
    per_joint,
    text,
    vector,
)
from pa_osc.config.expression import expressions, parse_expression
from pa_osc.config.io import load_yaml_mapping, relative_path
from pa_osc.config.reference import resolve
from pa_osc.config.robot import Robot, names_a_base
from pa_osc.config.rules import (
    ANGLE,
    COMPENSATION_ERROR,
    DURATION,
    GAIN,
    QP_WEIGHT,
    TORQUE_LIMIT,
    VELOCITY,
    check_gain,
)
from pa_osc.config.scenario_checks import (
    check_compensation,
    check_secondary,
    check_timing,
    check_torque_limits,
    initial_configuration,
)
from pa_osc.config.scenario_momentum import (
    MOMENTUM as _MOMENTUM,
)
from pa_osc.config.scenario_momentum import (
    check_hold_with_momentum,
    is_manipulability,
    parse_manipulability,
    velocity_with_momentum,
)
from pa_osc.config.scenario_sections import (
    SUBSTEPS_AUTO,
    check_substeps,
    null_space_damping,
    parse_point_task,
    parse_qp,
    parse_secondary,
    parse_task,
    torque_box,
)
from pa_osc.core.controller import OperationalSpaceController
from pa_osc.core.laws import (
    DEFAULT_NULL_SPACE_DAMPING,
    DEFAULT_SIGMA0,
    InverseDynamicsLaw,
    Law,
    NullSpaceForm,
    PDLaw,
    check_null_space_form,
)
from pa_osc.core.model import RobotModel
from pa_osc.core.momentum import check_momentum_mode
from pa_osc.core.objectives import JointRangeObjective, ManipulabilityObjective
from pa_osc.core.qp import QP_MODES, QPSettings
from pa_osc.core.tasks import SetPoint, Task, check_reachable
from pa_osc.errors import ConfigError

__all__ = ["LAWS", "Scenario"]

LAWS = ("pd", "id")


_SCENARIO_REQUIRED = ("name", "robot", "law", "gains", "task", "duration", "dt")
_SCENARIO_OPTIONAL = (
    "description",
    "q0",
    "q0_deg",
    "dq0",
    "momentum",
    "law_momentum",
    "secondary",
    "qp",
    "torque_limit",
    "substeps",
    "paper",
    "null_space_damping",
    "null_space",
    "null_space_form",
    "sigma0",
    "friction_compensation",
    "friction_compensation_error",
)

_URDF_REQUIRED = ("name", "robot", "q0", "law", "gains", "task", "duration", "dt")
_URDF_OPTIONAL = (
    "description",
    "null_space_damping",
    "null_space_form",
    "sigma0",
    "qp",
    "torque_limit",
    "substeps",
)
"""The keys of a scenario whose robot is a URDF-based config (a ``base`` key)."""
_SIGMA0 = Range(0.0, 1e3, unit="m/rad", fix="give σ₀ ≥ 0 (0: the plain inverse of eq. 20)")


@dataclass(frozen=True)
class Scenario:
    """A complete simulation case.

    Attributes:
        name: scenario name.
        robot: the controller's (and by default the plant's) model.
        q0: initial joint angles in [rad], (N,).
        dq0: initial joint velocities in [rad/s], (N,) (zero: the method assumes rest).
        law: ``"pd"`` or ``"id"``.
        momentum: the initial momentum p1 [kg·m²/s], or None for dq0 as given; with a
            value, dq0 becomes P dq0 + A⁺ p1 (its admissible part plus the least-norm
            velocity with that momentum).
        law_momentum: the law's momentum mode, ``"measured"`` (default), ``"zero"``
            (the paper's p1 = 0) or a given p1 [kg·m²/s] (:mod:`pa_osc.core.momentum`).
        kp: 2×2 position gain in [N/m] (given as a number, a diagonal pair or 2×2;
            stored as a read-only 2×2 matrix).
        kd: 2×2 velocity gain in [N·s/m] (as ``kp``).
        task: the end-effector reference.
        secondary: joint-range objective (ID law only), or None.
        null_space_damping: k_n of the ID law's null-space damping [1/s] (file:
            ``null_space_damping``, or the secondary task's velocity feedback
            ``secondary.kv``); None: :data:`~pa_osc.core.laws.DEFAULT_NULL_SPACE_DAMPING`;
            0: the paper's form (file: ``null_space: none``).
        null_space_form: the ID law's damping without a secondary objective,
            ``"plain"`` (default, q̈0 = −k_n q̇) or ``"dissipative"``
            (:class:`~pa_osc.core.laws.InverseDynamicsLaw`); the PD law refuses
            ``"dissipative"``.
        sigma0: σ₀ of the ID law's robust Λ [m/rad]; None:
            :data:`~pa_osc.core.laws.DEFAULT_SIGMA0`; 0: the plain inverse.
        qp: QP settings.
        torque_limits: (u_min, u_max) in [N·m].
        duration: simulated time in [s].
        dt: control period in [s].
        substeps: RK4 steps per control period (≥ 1), or ``"auto"`` (the default): as
            many per period as keep the plant's momentum p1 honest (see
            :mod:`pa_osc.simulation.integration`).
        description: free text.
        paper: the paper's published figures for this case (free-form mapping).
        source: file the scenario came from.
        friction_compensation: add the robot config's ``friction:`` on the active joints
            to the QP's torques (:func:`pa_osc.simulation.simulate`); off by default.
        friction_compensation_error: e_c in [m]: the feed-forward in full while the task
            error is at most e_c, none beyond 2 e_c (default 0.01, as in rigs); None
            (``null``): always in full.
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
    secondary: JointRangeObjective | ManipulabilityObjective | None = None
    null_space_damping: float | None = None
    null_space_form: NullSpaceForm = "plain"
    sigma0: float | None = None
    qp: QPSettings = field(default_factory=QPSettings)
    torque_limits: tuple[np.ndarray, np.ndarray] | None = None
    substeps: int | str = SUBSTEPS_AUTO
    description: str = ""
    paper: Mapping[str, Any] = field(default_factory=dict)
    source: str = ""
    momentum: float | None = None
    law_momentum: str | float = "measured"
    friction_compensation: bool = False
    friction_compensation_error: float | None = COMPENSATION_ERROR

    def __post_init__(self) -> None:
        with located(self.source or self.name or "scenario"):
            self._check()

    def _check(self) -> None:
        text(self.name, "name", empty=False)
        if not isinstance(self.robot, RobotModel):
            raise FieldError("robot", f"expected a Robot, got {type(self.robot).__name__}")
        if not self.robot.planar_chain:
            self._check_urdf_robot()
            return
        n = self.robot.n
        object.__setattr__(self, "q0", np.array(vector(self.q0, "q0", ANGLE, length=n)))
        dq0 = np.zeros(n) if self.dq0 is None else vector(self.dq0, "dq0", VELOCITY, length=n)
        object.__setattr__(self, "dq0", np.array(dq0))
        if self.momentum is not None:
            p1 = number(self.momentum, "momentum", _MOMENTUM)
            object.__setattr__(self, "momentum", p1)
            object.__setattr__(self, "dq0", velocity_with_momentum(self.robot, self.q0, p1, dq0))
        with located("", "law_momentum"):
            object.__setattr__(self, "law_momentum", check_momentum_mode(self.law_momentum))
        one_of(self.law, LAWS, "law")
        self._check_null_space_form()
        error = check_compensation(
            self.robot, self.friction_compensation, self.friction_compensation_error
        )
        object.__setattr__(self, "friction_compensation_error", error)
        object.__setattr__(self, "kp", check_gain(self.kp, "gains.kp"))
        object.__setattr__(self, "kd", check_gain(self.kd, "gains.kd"))
        if not isinstance(self.task, Task):
            raise FieldError("task", f"expected a Task, got {type(self.task).__name__}")
        if self.secondary is not None:
            check_secondary(self.secondary, self.law, n)
        if self.null_space_damping is not None:
            damping = number(self.null_space_damping, "null_space_damping", GAIN)
            object.__setattr__(self, "null_space_damping", damping)
        if self.sigma0 is not None:
            object.__setattr__(self, "sigma0", number(self.sigma0, "sigma0", _SIGMA0))
        if not isinstance(self.qp, QPSettings):
            raise FieldError("qp", f"expected QPSettings, got {type(self.qp).__name__}")
        duration, dt = check_timing(self.duration, self.dt)
        object.__setattr__(self, "duration", duration)
        object.__setattr__(self, "dt", dt)
        object.__setattr__(self, "substeps", check_substeps(self.substeps, "substeps"))
        limits = self.robot.torque_limits if self.torque_limits is None else self.torque_limits
        object.__setattr__(self, "torque_limits", check_torque_limits(limits, n))
        text(self.description, "description")
        if not isinstance(self.paper, Mapping):
            raise FieldError("paper", f"expected a mapping, got {self.paper!r}")
        text(self.source, "source")
        check_reachable(self.task, self.robot.reach(), self.duration)
        key = "dq0" if self.momentum is None else "momentum"
        check_hold_with_momentum(self.robot, self.q0, np.asarray(self.dq0), self.task, key)

    def _check_urdf_robot(self) -> None:
        """The checks for a robot other than a PA^(N-1) arm (a URDF-based config)."""
        robot = self.robot
        arm_only = {
            "secondary": self.secondary is not None,
            "momentum": self.momentum is not None,
            "law_momentum": self.law_momentum != "measured",
            "friction_compensation": bool(self.friction_compensation),
        }
        for key, given in arm_only.items():
            if given:
                raise FieldError(key, "needs a PA^(N-1) arm robot; drop it for this robot")
        object.__setattr__(self, "q0", initial_configuration(self.q0, robot))
        v0 = np.zeros(robot.nv) if self.dq0 is None else np.asarray(self.dq0, dtype=float)
        if v0.shape != (robot.nv,):
            raise ConfigError(f"v0: expected {robot.nv} velocities, got {v0.shape}")
        object.__setattr__(self, "dq0", v0)
        one_of(self.law, LAWS, "law")
        self._check_null_space_form()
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
                f"dt: {self.dt} s does not divide duration = {self.duration} s; give a dt that does"
            )
        substeps = 1 if self.substeps == SUBSTEPS_AUTO else self.substeps
        object.__setattr__(self, "substeps", integer(substeps, "substeps", 1, 10**4))
        if self.null_space_damping is None:
            object.__setattr__(self, "null_space_damping", DEFAULT_NULL_SPACE_DAMPING)
        if self.sigma0 is None:
            object.__setattr__(self, "sigma0", DEFAULT_SIGMA0)
        limits = self.torque_limits or robot.torque_limits
        object.__setattr__(self, "torque_limits", (np.asarray(limits[0]), np.asarray(limits[1])))
        self.make_law()  # checks the gains, k_n and σ₀

    def _check_null_space_form(self) -> None:
        """``null_space_form`` is one of the law's, and not ``"dissipative"`` for the PD law."""
        with located("", "null_space_form"):
            check_null_space_form(self.null_space_form)
        if self.law == "pd" and self.null_space_form != "plain":
            raise FieldError(
                "null_space_form",
                f"{self.null_space_form} needs the inverse-dynamics law (law: id), the PD law "
                "has no null-space term; drop the key or give law: id",
            )

    @property
    def steps(self) -> int:
        """Number of control periods in the run."""
        return round(self.duration / self.dt)

    def make_law(self) -> Law:
        """The scenario's law, freshly built (for the robot's task dimension)."""
        dim = self.robot.task_dim
        if self.law == "pd":
            return PDLaw(self.kp, self.kd, momentum=self.law_momentum, dim=dim)
        return InverseDynamicsLaw(
            self.kp,
            self.kd,
            secondary=self.secondary,
            null_space_damping=self.null_space_damping,
            sigma0=DEFAULT_SIGMA0 if self.sigma0 is None else self.sigma0,
            momentum=self.law_momentum,
            dim=dim,
            null_space_form=self.null_space_form,
        )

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
        where = self.source or self.name
        with located(where, "override"):
            qp_changes = {k: changes.pop(k) for k in ("r", "mode", "eps_abs") if k in changes}
            if "r" in qp_changes:
                qp_changes["r"] = number(qp_changes["r"], "r", QP_WEIGHT)
            if "mode" in qp_changes:
                one_of(qp_changes["mode"], QP_MODES, "mode")
            if qp_changes:
                changes["qp"] = dataclasses.replace(self.qp, **qp_changes)
            if "torque_limit" in changes:
                changes["torque_limits"] = torque_box(
                    changes.pop("torque_limit"), len(self.robot.actuated), "torque_limit"
                )
        fields = [f.name for f in dataclasses.fields(self)]
        unknown = [k for k in changes if k not in fields]
        if unknown:
            raise ConfigError(
                f"{where}: unknown scenario override(s): {', '.join(unknown)}; the fields are "
                f"{', '.join(fields)}, and target, r, mode, eps_abs, torque_limit"
            )
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str]) -> Scenario:
        """Load and validate a scenario file (or a shipped one by name); errors name the
        file and the key."""
        path = resolve(path, "scenarios")
        data = load_yaml_mapping(path)
        return cls.from_mapping(data, base_dir=path.parent, source=str(path))

    @classmethod
    def from_mapping(
        cls, data: Mapping[str, Any], *, base_dir: Path | None = None, source: str = "scenario"
    ) -> Scenario:
        """Validate a parsed scenario mapping (see the module docstring)."""
        if isinstance(data, Mapping) and "robot" in data:
            robot_path = relative_path(data["robot"], base_dir)
            if names_a_base(robot_path):
                return cls._from_urdf_robot_mapping(data, robot_path, source)
        check_keys(data, required=_SCENARIO_REQUIRED, optional=_SCENARIO_OPTIONAL, where=source)
        robot_path = relative_path(data["robot"], base_dir)
        if robot_path.suffix.lower() == ".urdf":  # a URDF: its passive joint has effort 0
            robot = Robot.from_urdf(robot_path)
        else:
            robot = Robot.from_config(robot_path)  # its errors name the robot file
        with located(source):
            if ("q0" in data) == ("q0_deg" in data):
                raise ConfigError("give exactly one of 'q0' [rad] or 'q0_deg' [deg]")
            if "q0" in data:
                q0 = expressions(data["q0"], "q0")
            else:
                degrees = vector(expressions(data["q0_deg"], "q0_deg"), "q0_deg")
                q0 = np.deg2rad(degrees).tolist()
            gains = mapping(data["gains"], "gains", required=("kp", "kd"))
            secondary: JointRangeObjective | ManipulabilityObjective | None = None
            kv = 0.0
            if is_manipulability(data.get("secondary")):
                secondary, kv = parse_manipulability(data["secondary"], robot)
            elif data.get("secondary") is not None:
                secondary, kv = parse_secondary(data["secondary"], robot.n)
            return cls(
                name=data["name"],
                robot=robot,
                q0=q0,
                dq0=None if "dq0" not in data else expressions(data["dq0"], "dq0"),
                momentum=(
                    None
                    if "momentum" not in data
                    else parse_expression(data["momentum"], where="momentum")
                ),
                law_momentum=data.get("law_momentum", "measured"),
                law=data["law"],
                kp=expressions(gains["kp"], "gains.kp"),
                kd=expressions(gains["kd"], "gains.kd"),
                task=parse_task(data["task"]),
                secondary=secondary,
                null_space_damping=null_space_damping(data, kv),
                null_space_form=data.get("null_space_form", "plain"),
                sigma0=None
                if "sigma0" not in data
                else parse_expression(data["sigma0"], where="sigma0"),
                qp=parse_qp(data.get("qp") or {}),
                torque_limits=(
                    torque_box(data["torque_limit"], robot.n - 1, "torque_limit")
                    if "torque_limit" in data
                    else None
                ),
                duration=parse_expression(data["duration"], where="duration"),
                dt=parse_expression(data["dt"], where="dt"),
                substeps=data.get("substeps", SUBSTEPS_AUTO),
                description=data.get("description", ""),
                paper=dict(mapping(data.get("paper") or {}, "paper", check=False)),
                source=source,
                friction_compensation=data.get("friction_compensation", False),
                friction_compensation_error=data.get(
                    "friction_compensation_error", COMPENSATION_ERROR
                ),
            )

    @classmethod
    def _from_urdf_robot_mapping(
        cls, data: Mapping[str, Any], robot_path: Path, source: str
    ) -> Scenario:
        """A scenario whose robot is a URDF-based config (a ``base`` key; module docstring)."""
        check_keys(data, required=_URDF_REQUIRED, optional=_URDF_OPTIONAL, where=source)
        robot = Robot.from_config(robot_path)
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
                duration=parse_expression(data["duration"], where="duration"),
                dt=parse_expression(data["dt"], where="dt"),
                substeps=data.get("substeps", 1),
                null_space_damping=number(
                    data.get("null_space_damping", DEFAULT_NULL_SPACE_DAMPING),
                    "null_space_damping",
                    GAIN,
                ),
                null_space_form=data.get("null_space_form", "plain"),
                sigma0=number(data.get("sigma0", DEFAULT_SIGMA0), "sigma0", GAIN),
                qp=parse_qp(data.get("qp") or {}),
                torque_limits=limits,
                description=str(data.get("description", "")),
                source=source,
            )
