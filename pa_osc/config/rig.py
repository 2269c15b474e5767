"""Rig configs (``configs/rigs/*.yaml``): which URDF joint is read by which encoder and
driven by which motor, the loop rate, the safety envelope and the emulator's physics.

Layout (every key is checked; an unknown key is refused with the allowed ones)::

    robot: ../robots/pa2_rig.yaml   # robot config, relative to this file (or `urdf:`)
    loop_rate: 500                  # [Hz]
    staleness_timeout: 0.02         # [s] oldest acceptable encoder sample / motor STATUS
    velocity_filter: 40.0           # [Hz] cutoff of the joint-velocity low-pass
    bus: {interface: socketcan, channel: can0, bitrate: 1000000}
    spi: {bus: 0, speed_hz: 1000000}
    joints:
      joint1:
        encoder: {source: spi, channel: 0, counts_per_turn: 16384, zero_offset: 0,
                  direction: 1}
      joint2:
        encoder: {...}
        motor: {can_id: 23, torque_constant: 0.0251, current_limit: 12.0, direction: 1}
                # reduction: defaults to the URDF <transmission> of the joint
    safety:
      position_limit: {joint1: 12.0, joint2: 2.8, joint3: 2.8}  # [rad]: |q| ≤ v or [lo, hi]
      velocity_limit: {joint1: 20.0, joint2: 20.0, joint3: 20.0} # [rad/s]
      max_torque: {joint2: 0.3, joint3: 0.1}                     # [N·m]
    controller: {kp: [45, 60], kd: [30, 30], r: 1.0, qp_mode: paper}
                # friction_compensation: true adds the robot config's friction: (which
                # it needs) near the target (friction_compensation_error, default 0.01 m)
    emulator: {...}                 # see :class:`EmulatorSpec`

The twin's true plant (``emulator.plant``) may differ from the controller's model
(``robot``)::

    emulator:
      plant: ../robots/pa2_rig_true.yaml   # a robot config: same joints, other parameters
      friction: {smoothing: 0.02}          # viscous/coulomb here win over the plant's

Without ``plant`` the twin simulates ``robot`` itself. The twin's friction is, key by key,
``emulator.friction.viscous`` / ``.coulomb`` when given, else the ``friction:`` of the
twin's robot config (the plant's, or the robot's without a plant), else zero. The
preflight plant's friction guess is :meth:`RigConfig.model_friction` (the robot config's,
else the twin's when the twin is the robot); what compensation feeds forward is the robot
config's ``friction:`` only (:meth:`RigConfig.compensation_friction`).

:func:`load_rig` reads a file, loads the robot it names and maps each section to its
spec (:mod:`pa_osc.config.rig_specs`). The specs check their values, and
:class:`RigConfig` (:mod:`pa_osc.config.rig_config`) cross-checks them against the
robot: every URDF joint has one encoder, every active joint exactly one motor, no motor
sits on the passive joint, and no CAN id or encoder channel is used twice. Every name
is importable from here.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from pa_osc.config.coerce import FieldError, Range, check_keys, located, mapping, number, one_of
from pa_osc.config.friction import FRICTION_KEYS, JointFriction
from pa_osc.config.io import load_yaml_mapping
from pa_osc.config.reference import resolve
from pa_osc.config.rig_config import RigConfig
from pa_osc.config.rig_specs import (
    BUS_INTERFACES,
    ENCODER_SOURCES,
    BusSpec,
    ControllerSpec,
    EmulatorSpec,
    EncoderSpec,
    JointSpec,
    MotorSpec,
    PreflightSpec,
    SafetySpec,
)
from pa_osc.config.robot import Robot
from pa_osc.config.rules import ANGLE
from pa_osc.errors import ConfigError, ModelError, preview

__all__ = [
    "BUS_INTERFACES",
    "ENCODER_SOURCES",
    "BusSpec",
    "ControllerSpec",
    "EmulatorSpec",
    "EncoderSpec",
    "JointSpec",
    "MotorSpec",
    "PreflightSpec",
    "RigConfig",
    "SafetySpec",
    "load_rig",
    "rig_from_mapping",
]

_RIG_REQUIRED = ("joints", "loop_rate", "staleness_timeout", "safety", "controller")
_RIG_KEYS = (
    "robot",
    "urdf",
    "loop_rate",
    "staleness_timeout",
    "velocity_filter",
    "bus",
    "spi",
    "joints",
    "safety",
    "controller",
    "emulator",
    "preflight",
    "description",
)
_ENCODER_KEYS = ("source", "channel", "counts_per_turn", "zero_offset", "direction")
_MOTOR_REQUIRED = ("can_id", "torque_constant", "current_limit")
_MOTOR_KEYS = (*_MOTOR_REQUIRED, "direction", "reduction", "pole_pairs")
_SAFETY_KEYS = ("position_limit", "velocity_limit", "max_torque")
_CONTROLLER_KEYS = (
    "kp",
    "kd",
    "r",
    "qp_mode",
    "null_space_damping",
    "null_space",
    "sigma0",
    "momentum",
    "friction_compensation",
    "friction_compensation_error",
)
_EMULATOR_KEYS = (
    "plant",
    "friction",
    "encoder_latency",
    "command_latency",
    "status_period",
    "physics_dt",
    "command_timeout",
    "bus_voltage",
    "q0",
)
_FRICTION_KEYS = (*FRICTION_KEYS, "smoothing")
_PREFLIGHT_KEYS = ("tolerance", "id_kp", "id_kd", "settle", "safety_factor")
_SYMMETRIC_LIMIT = Range(0.0, ANGLE.high, low_open=True, unit="rad", fix="give |q| ≤ v with v > 0")


def _per_joint_map(value: Any, names: Sequence[str], where: str, *, what: str) -> list[Any]:
    """The values of a mapping joint name → value, in ``names`` order; all names, no others."""
    data = mapping(value, where, check=False)
    for key in data:
        if key not in names:
            raise ConfigError(
                f"{where}: unknown joint {key!r}; the URDF's {what}joints are {', '.join(names)}"
            )
    for name in names:
        if name not in data:
            raise ConfigError(
                f"{where}: missing joint {name!r}; give a value for every one of {', '.join(names)}"
            )
    return [data[name] for name in names]


def _load_robot(data: Mapping[str, Any], base: Path, src: str) -> Robot:
    if ("robot" in data) == ("urdf" in data):
        raise ConfigError(
            f"{src}: give exactly one of 'robot' (a robot config YAML) or 'urdf' (a URDF file), "
            "as a path relative to the rig config"
        )
    key = "robot" if "robot" in data else "urdf"
    path = Path(str(data[key]))
    if not path.is_absolute():
        path = base / path
    try:
        if key == "robot":
            return Robot.from_config(path)
        return Robot.from_urdf(path)
    except (ConfigError, ModelError) as exc:
        raise ConfigError(f"{src}: key {key!r} = {data[key]!r}: {exc}") from exc


def _joints(raw: Any, robot: Robot, src: str) -> tuple[JointSpec, ...]:
    data = mapping(raw, f"{src}: joints", check=False)
    reductions = {t.joint: t.reduction for t in robot.transmissions}
    joints = []
    for name, entry in data.items():
        where = f"joints.{name}"
        entry = mapping(entry, f"{src}: {where}", required=("encoder",), optional=("motor",))
        encoder = mapping(
            entry["encoder"],
            f"{src}: {where}.encoder",
            required=("channel",),
            optional=_ENCODER_KEYS,
        )
        with located(src, f"{where}.encoder"):
            encoder_spec = EncoderSpec(**encoder)
        motor_spec = None
        if "motor" in entry:
            motor = mapping(
                entry["motor"],
                f"{src}: {where}.motor",
                required=_MOTOR_REQUIRED,
                optional=_MOTOR_KEYS,
            )
            with located(src, f"{where}.motor"):
                motor_spec = MotorSpec(**{"reduction": reductions.get(name, 1.0), **motor})
        with located(src):
            joints.append(JointSpec(name=str(name), encoder=encoder_spec, motor=motor_spec))
    return tuple(joints)


def _safety(raw: Any, robot: Robot, src: str) -> SafetySpec:
    where = "safety"
    data = mapping(raw, f"{src}: {where}", required=_SAFETY_KEYS)
    names = list(robot.joint_names)
    active = [name for name in names if name != robot.passive_joint]
    lower, upper = [], []
    positions = _per_joint_map(
        data["position_limit"], names, f"{src}: {where}.position_limit", what=""
    )
    for name, value in zip(names, positions, strict=True):
        item = f"{where}.position_limit.{name}"
        if isinstance(value, (list, tuple)):
            if len(value) != 2:
                raise ConfigError(f"{src}: {item}: give |q| ≤ v as one number or [lower, upper]")
            lower.append(value[0])
            upper.append(value[1])
        else:
            with located(src):
                limit = number(value, item, _SYMMETRIC_LIMIT)
            lower.append(-limit)
            upper.append(limit)
    with located(src, where):
        return SafetySpec(
            position_lower=tuple(lower),
            position_upper=tuple(upper),
            velocity_limit=tuple(
                _per_joint_map(
                    data["velocity_limit"], names, f"{src}: {where}.velocity_limit", what=""
                )
            ),
            max_torque=tuple(
                _per_joint_map(
                    data["max_torque"], active, f"{src}: {where}.max_torque", what="active "
                )
            ),
        )


def _broadcast(value: Any, n: int) -> Any:
    return value if isinstance(value, (list, tuple)) else [value] * n


def _plant(raw: Any, robot: Robot, base: Path, src: str) -> Robot | None:
    """The twin's true plant (``emulator.plant``, a robot config), or None for the robot."""
    if not isinstance(raw, Mapping) or "plant" not in raw:
        return None
    value = raw["plant"]
    if not isinstance(value, str) or not value:
        raise ConfigError(
            f"{src}: emulator.plant: expected the path of a robot config YAML (relative to "
            f"the rig config), got {preview(value)}"
        )
    path = Path(value)
    if not path.is_absolute():
        path = base / path
    try:
        plant = Robot.from_config(path)
    except (ConfigError, ModelError) as exc:
        raise ConfigError(f"{src}: emulator.plant = {preview(value)}: {exc}") from exc
    if plant.joint_names != robot.joint_names or plant.passive_joint != robot.passive_joint:
        raise ConfigError(
            f"{src}: emulator.plant = {preview(value)} has joints {', '.join(plant.joint_names)} "
            f"(passive {plant.passive_joint}), the robot has {', '.join(robot.joint_names)} "
            f"(passive {robot.passive_joint}); the twin's plant must be the same arm with "
            "other parameters"
        )
    return plant


def _emulator(raw: Any, twin: Robot, src: str) -> EmulatorSpec:
    """The emulator section; friction per key from ``emulator.friction``, else ``twin``'s."""
    where = f"{src}: emulator"
    data = mapping(raw if raw is not None else {}, where, optional=_EMULATOR_KEYS)
    friction = mapping(data.get("friction", {}), f"{where}.friction", optional=_FRICTION_KEYS)
    defaults = {k: v for k, v in data.items() if k not in ("friction", "q0", "plant")}
    n = twin.n
    with located(src, "emulator.friction"):
        given = JointFriction.from_mapping(friction, n, f"{where}.friction")
    own = twin.config.friction if twin.config is not None else None
    own = own or JointFriction.zero(n)
    with located(src, "emulator"):
        return EmulatorSpec(
            viscous=given.viscous if "viscous" in friction else own.viscous,
            coulomb=given.coulomb if "coulomb" in friction else own.coulomb,
            **({"friction_smoothing": friction["smoothing"]} if "smoothing" in friction else {}),
            **defaults,
            q0=data.get("q0", [0.0] * n),
        )


def rig_from_mapping(
    data: Mapping[str, Any], *, source: str = "rig config", base: Path | None = None
) -> RigConfig:
    """Map a parsed rig YAML mapping to a :class:`RigConfig`; ``base`` resolves relative paths."""
    src = source
    check_keys(data, required=_RIG_REQUIRED, optional=_RIG_KEYS, where=src)
    robot = _load_robot(data, base or Path.cwd(), src)
    joints = _joints(data["joints"], robot, src)
    spi = mapping(data.get("spi", {}), f"{src}: spi", optional=("bus", "speed_hz"))
    controller = mapping(
        data["controller"], f"{src}: controller", required=("kp", "kd"), optional=_CONTROLLER_KEYS
    )
    bus = mapping(
        data.get("bus") or {}, f"{src}: bus", optional=("interface", "channel", "bitrate")
    )
    safety = _safety(data["safety"], robot, src)
    plant = _plant(data.get("emulator"), robot, base or Path.cwd(), src)
    emulator = _emulator(data.get("emulator"), plant or robot, src)
    with located(src, "controller"):
        controller = dict(controller)
        if "null_space" in controller:
            if "null_space_damping" in controller:
                raise FieldError(
                    "null_space",
                    "give null_space: none or null_space_damping: <number>, not both",
                )
            one_of(controller.pop("null_space"), ("none",), "null_space")
            controller["null_space_damping"] = 0.0
        controller_spec = ControllerSpec(
            **{
                **controller,
                "kp": _broadcast(controller["kp"], 2),
                "kd": _broadcast(controller["kd"], 2),
            }
        )
    with located(src, "bus"):
        bus_spec = BusSpec(**bus)
    preflight = _preflight(data.get("preflight"), src)
    with located(src):
        return RigConfig(
            robot=robot,
            joints=joints,
            loop_rate=data["loop_rate"],
            staleness_timeout=data["staleness_timeout"],
            velocity_filter=data.get("velocity_filter", 40.0),
            safety=safety,
            controller=controller_spec,
            emulator=emulator,
            bus=bus_spec,
            spi_bus=spi.get("bus", 0),
            spi_speed_hz=spi.get("speed_hz", 1_000_000),
            source=src,
            preflight=preflight,
            plant=plant,
        )


def _preflight(raw: Any, src: str) -> PreflightSpec:
    """The optional ``preflight:`` section (tolerance [m], the ID law's gains)."""
    data = mapping(raw if raw is not None else {}, f"{src}: preflight", optional=_PREFLIGHT_KEYS)
    for key in ("id_kp", "id_kd"):
        if key in data:
            data = {**data, key: _broadcast(data[key], 2)}
    with located(src, "preflight"):
        return PreflightSpec(**data)


def load_rig(path: str | os.PathLike[str]) -> RigConfig:
    """Read and validate ``configs/rigs/*.yaml`` together with the robot it names.

    Raises:
        ConfigError: naming the file, the key and the fix.
    """
    path = resolve(path, "rigs")
    return rig_from_mapping(load_yaml_mapping(path), source=str(path), base=path.parent)
