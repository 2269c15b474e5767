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
    emulator: {...}                 # see :class:`EmulatorSpec`

:func:`load_rig` reads a file, loads the robot it names and cross-checks the two: every
URDF joint has one encoder, every active joint exactly one motor, no motor sits on the
passive joint, and no CAN id or encoder channel is used twice.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pa_osc.config.io import check_keys, load_yaml_mapping
from pa_osc.config.robot import Robot
from pa_osc.errors import ConfigError, ModelError

__all__ = [
    "ENCODER_SOURCES",
    "BusSpec",
    "ControllerSpec",
    "EmulatorSpec",
    "EncoderSpec",
    "JointSpec",
    "MotorSpec",
    "RigConfig",
    "SafetySpec",
    "load_rig",
]

ENCODER_SOURCES = ("spi", "emulated")
"""``spi``: an AS5047D on the Pi's SPI bus (channel = chip select); ``emulated``: the twin."""

BUS_INTERFACES = ("socketcan", "virtual", "udp_multicast")


def _number(value: Any, where: str, *, low: float | None = None, strict: bool = True) -> float:
    if isinstance(value, bool):
        raise ConfigError(f"{where}: expected a number, got {value!r}")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: expected a number, got {value!r}") from None
    if not math.isfinite(number):
        raise ConfigError(f"{where}: must be finite, got {value!r}")
    if low is not None and (number < low or (strict and number == low)):
        raise ConfigError(f"{where}: must be {'>' if strict else '≥'} {low:g}, got {value!r}")
    return number


def _integer(value: Any, where: str, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ConfigError(f"{where}: expected an integer in {low}..{high}, got {value!r}")
    if not low <= int(value) <= high:
        raise ConfigError(f"{where}: must lie in {low}..{high}, got {value}")
    return int(value)


def _direction(value: Any, where: str) -> int:
    if value not in (1, -1) or isinstance(value, bool):
        raise ConfigError(f"{where}: direction must be 1 or -1, got {value!r}")
    return int(value)


def _mapping(value: Any, where: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ConfigError(f"{where}: expected a mapping, got {type(value).__name__}")
    return value


@dataclass(frozen=True)
class EncoderSpec:
    """One joint encoder (AS5047D: 14 bit, 16384 counts per turn).

    The joint angle is ``q = direction · 2π (counts − zero_offset) / counts_per_turn`` in
    [rad], with ``counts`` tracked over several turns (see :mod:`pa_osc.hardware.mapping`).

    Attributes:
        source: one of :data:`ENCODER_SOURCES`.
        channel: SPI chip select (device number on the ``spi.bus``) or emulator channel.
        counts_per_turn: counts per mechanical turn of the joint.
        zero_offset: raw count at which the joint angle is zero, 0 ≤ offset < counts_per_turn.
        direction: +1 if counts grow with the joint angle, −1 if they fall.
    """

    source: str = "spi"
    channel: int = 0
    counts_per_turn: int = 16384
    zero_offset: int = 0
    direction: int = 1

    def __post_init__(self) -> None:
        if self.source not in ENCODER_SOURCES:
            raise ConfigError(
                f"encoder source {self.source!r} is not one of {', '.join(ENCODER_SOURCES)}"
            )
        if self.counts_per_turn < 2:
            raise ConfigError(f"counts_per_turn must be ≥ 2, got {self.counts_per_turn}")
        if not 0 <= self.zero_offset < self.counts_per_turn:
            raise ConfigError(
                f"zero_offset {self.zero_offset} must lie in 0..{self.counts_per_turn - 1}"
            )


@dataclass(frozen=True)
class MotorSpec:
    """One motor under a VESC controller on the CAN bus.

    Joint torque ``τ = direction · reduction · torque_constant · I`` in [N·m] for motor
    current ``I`` in [A]; joint angle ``q = direction · θ_motor / reduction``.

    Attributes:
        can_id: VESC controller id, 0..253 (254 is the host, 255 broadcast).
        torque_constant: k_t in [N·m/A] (for a BLDC, 60 / (2π KV) with KV in [rpm/V]).
        current_limit: largest |I| ever commanded in [A].
        direction: +1 if positive current drives the joint positive, −1 otherwise.
        reduction: joint/motor reduction n (τ_joint = n τ_motor), > 0.
        pole_pairs: motor pole pairs, for ERPM = pole_pairs · RPM.
    """

    can_id: int
    torque_constant: float
    current_limit: float
    direction: int = 1
    reduction: float = 1.0
    pole_pairs: int = 11

    @property
    def max_torque(self) -> float:
        """Joint torque at the current limit in [N·m]."""
        return self.torque_constant * self.current_limit * self.reduction


@dataclass(frozen=True)
class JointSpec:
    """A URDF joint on the rig: its encoder, and its motor if the joint is active."""

    name: str
    encoder: EncoderSpec
    motor: MotorSpec | None = None


@dataclass(frozen=True)
class SafetySpec:
    """The safety envelope; leaving it stops the run with zero current.

    Attributes:
        position_lower: lowest joint angle per joint in [rad], (N,).
        position_upper: highest joint angle per joint in [rad], (N,).
        velocity_limit: largest |q̇| per joint in [rad/s], (N,).
        max_torque: largest |u| per active joint in [N·m], (N−1,); the QP's box.
    """

    position_lower: tuple[float, ...]
    position_upper: tuple[float, ...]
    velocity_limit: tuple[float, ...]
    max_torque: tuple[float, ...]


@dataclass(frozen=True)
class ControllerSpec:
    """Gains of the PD law (eq. 15) and the torque QP on the rig.

    Attributes:
        kp: diagonal of Kp in [N/m], (2,).
        kd: diagonal of Kd in [N·s/m], (2,).
        r: QP weight r (dimensionless).
        qp_mode: ``"paper"`` or ``"exact"``.
    """

    kp: tuple[float, float] = (45.0, 60.0)
    kd: tuple[float, float] = (30.0, 30.0)
    r: float = 1.0
    qp_mode: str = "paper"


@dataclass(frozen=True)
class EmulatorSpec:
    """Physics and timing of the emulated rig (the twin).

    Attributes:
        viscous: viscous friction per joint in [N·m·s/rad], (N,).
        coulomb: Coulomb friction per joint in [N·m], (N,).
        friction_smoothing: speed below which Coulomb friction is smoothed, [rad/s].
        encoder_latency: age of an encoder sample when it is read, in [s].
        command_latency: CAN transit + VESC current-loop delay of SET_CURRENT, in [s].
        status_period: period of the VESC STATUS / STATUS_4 broadcast, in [s].
        physics_dt: integration step of the plant in [s].
        command_timeout: a VESC with no SET_CURRENT for this long releases the motor, [s].
        bus_voltage: supply voltage in [V] (for the reported duty cycle).
        q0: initial joint angles of the twin in [rad], (N,).
    """

    viscous: tuple[float, ...]
    coulomb: tuple[float, ...]
    friction_smoothing: float = 0.02
    encoder_latency: float = 0.0005
    command_latency: float = 0.0002
    status_period: float = 0.002
    physics_dt: float = 0.0005
    command_timeout: float = 0.5
    bus_voltage: float = 24.0
    q0: tuple[float, ...] = ()

    def without_friction(self) -> EmulatorSpec:
        """The same twin with every friction coefficient set to zero."""
        from dataclasses import replace

        zeros = (0.0,) * len(self.viscous)
        return replace(self, viscous=zeros, coulomb=zeros)


@dataclass(frozen=True)
class BusSpec:
    """The CAN bus (python-can): interface, channel and bit rate in [bit/s]."""

    interface: str = "socketcan"
    channel: str = "can0"
    bitrate: int = 1_000_000


@dataclass(frozen=True)
class RigConfig:
    """A validated rig config bound to its robot (see the module docstring).

    Attributes:
        robot: the arm the rig drives (:class:`pa_osc.model.Robot`).
        joints: one :class:`JointSpec` per URDF joint, base to tip.
        loop_rate: control rate in [Hz].
        staleness_timeout: largest age of an encoder sample or motor STATUS, in [s].
        velocity_filter: cutoff of the joint-velocity low-pass in [Hz].
        safety: the envelope.
        controller: gains.
        emulator: the twin's physics and timing.
        bus: the CAN bus.
        spi_bus: SPI bus number of the encoders (``/dev/spidev<bus>.<channel>``).
        spi_speed_hz: SPI clock in [Hz] (AS5047D: ≤ 10 MHz).
        source: the file it came from.
    """

    robot: Robot = field(compare=False, repr=False)
    joints: tuple[JointSpec, ...]
    loop_rate: float
    staleness_timeout: float
    velocity_filter: float
    safety: SafetySpec
    controller: ControllerSpec
    emulator: EmulatorSpec
    bus: BusSpec = BusSpec()
    spi_bus: int = 0
    spi_speed_hz: int = 1_000_000
    source: str = ""

    @property
    def n(self) -> int:
        """Number of joints N."""
        return len(self.joints)

    @property
    def period(self) -> float:
        """Control period in [s]."""
        return 1.0 / self.loop_rate

    @property
    def motors(self) -> tuple[MotorSpec, ...]:
        """The motors of the active joints, joints 2..N in order."""
        return tuple(j.motor for j in self.joints if j.motor is not None)

    def motor_name(self, motor: MotorSpec) -> str:
        """``"motor joint2 (VESC CAN id 23)"`` for messages."""
        joint = next(j.name for j in self.joints if j.motor is motor)
        return f"motor {joint} (VESC CAN id {motor.can_id})"

    def encoder_name(self, index: int, source: str | None = None) -> str:
        """``"encoder joint1 (spi channel 0)"`` for messages.

        Args:
            source: the backend actually read (e.g. ``"emulated"``); default the config's.
        """
        joint = self.joints[index]
        kind = source or joint.encoder.source
        return f"encoder {joint.name} ({kind} channel {joint.encoder.channel})"

    def torque_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """The QP's box (u_min, u_max) in [N·m]: the envelope, capped by each motor's reach."""
        cap = np.array(
            [min(t, m.max_torque) for t, m in zip(self.safety.max_torque, self.motors, strict=True)]
        )
        return -cap, cap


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
    "description",
)
_ENCODER_KEYS = ("source", "channel", "counts_per_turn", "zero_offset", "direction")
_MOTOR_KEYS = (
    "can_id",
    "torque_constant",
    "current_limit",
    "direction",
    "reduction",
    "pole_pairs",
)
_SAFETY_KEYS = ("position_limit", "velocity_limit", "max_torque")
_CONTROLLER_KEYS = ("kp", "kd", "r", "qp_mode")
_EMULATOR_KEYS = (
    "friction",
    "encoder_latency",
    "command_latency",
    "status_period",
    "physics_dt",
    "command_timeout",
    "bus_voltage",
    "q0",
)
_FRICTION_KEYS = ("viscous", "coulomb", "smoothing")


def _per_joint_map(value: Any, names: Sequence[str], where: str, *, what: str) -> dict[str, Any]:
    """A mapping joint name → value; every name must be given, no unknown names."""
    data = _mapping(value, where)
    for key in data:
        if key not in names:
            raise ConfigError(
                f"{where}: unknown joint {key!r}; the URDF's {what} joints are {', '.join(names)}"
            )
    for name in names:
        if name not in data:
            raise ConfigError(
                f"{where}: missing joint {name!r}; give a value for every one of {', '.join(names)}"
            )
    return dict(data)


def _vector(value: Any, count: int, where: str, *, low: float | None = None) -> tuple[float, ...]:
    items = list(value) if isinstance(value, (list, tuple)) else [value] * count
    if len(items) != count:
        raise ConfigError(f"{where}: give one number or {count}, got {len(items)}")
    return tuple(
        _number(item, f"{where}[{i}]", low=low, strict=False) for i, item in enumerate(items)
    )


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


def _parse_encoder(raw: Any, where: str) -> EncoderSpec:
    raw = _mapping(raw, where)
    check_keys(raw, required=("channel",), optional=_ENCODER_KEYS, where=where)
    source = str(raw.get("source", "spi"))
    if source not in ENCODER_SOURCES:
        raise ConfigError(f"{where}.source: {source!r} is not one of {', '.join(ENCODER_SOURCES)}")
    cpt = _integer(raw.get("counts_per_turn", 16384), f"{where}.counts_per_turn", 2, 2**31 - 1)
    return EncoderSpec(
        source=source,
        channel=_integer(raw["channel"], f"{where}.channel", 0, 255),
        counts_per_turn=cpt,
        zero_offset=_integer(raw.get("zero_offset", 0), f"{where}.zero_offset", 0, cpt - 1),
        direction=_direction(raw.get("direction", 1), f"{where}.direction"),
    )


def _parse_motor(raw: Any, where: str, default_reduction: float) -> MotorSpec:
    raw = _mapping(raw, where)
    check_keys(
        raw,
        required=("can_id", "torque_constant", "current_limit"),
        optional=_MOTOR_KEYS,
        where=where,
    )
    return MotorSpec(
        can_id=_integer(raw["can_id"], f"{where}.can_id", 0, 253),
        torque_constant=_number(raw["torque_constant"], f"{where}.torque_constant", low=0),
        current_limit=_number(raw["current_limit"], f"{where}.current_limit", low=0),
        direction=_direction(raw.get("direction", 1), f"{where}.direction"),
        reduction=_number(raw.get("reduction", default_reduction), f"{where}.reduction", low=0),
        pole_pairs=_integer(raw.get("pole_pairs", 11), f"{where}.pole_pairs", 1, 1000),
    )


def _parse_joints(raw: Any, robot: Robot, src: str) -> tuple[JointSpec, ...]:
    where = f"{src}: joints"
    data = _mapping(raw, where)
    names = robot.joint_names
    for name in data:
        if name not in names:
            raise ConfigError(
                f"{where}: {name!r} is not a joint of the URDF; its joints are {', '.join(names)}"
            )
    reductions = {t.joint: t.reduction for t in robot.transmissions}
    joints = []
    for name in names:
        if name not in data:
            raise ConfigError(
                f"{where}: URDF joint {name!r} has no entry; every joint needs an 'encoder'"
                + (" and, being active, a 'motor'" if name != robot.passive_joint else "")
            )
        entry_where = f"{where}.{name}"
        entry = _mapping(data[name], entry_where)
        check_keys(entry, required=("encoder",), optional=("encoder", "motor"), where=entry_where)
        encoder = _parse_encoder(entry["encoder"], f"{entry_where}.encoder")
        motor = None
        if name == robot.passive_joint:
            if "motor" in entry:
                raise ConfigError(
                    f"{entry_where}.motor: {name!r} is the passive joint (free bearing, URDF "
                    "effort 0); it cannot have a motor. Remove the 'motor' entry, or fix the "
                    "joint name it belongs to"
                )
        else:
            if "motor" not in entry:
                raise ConfigError(
                    f"{entry_where}: active joint {name!r} has no 'motor'; every URDF active "
                    "joint must map to exactly one motor (can_id, torque_constant, current_limit)"
                )
            motor = _parse_motor(entry["motor"], f"{entry_where}.motor", reductions.get(name, 1.0))
        joints.append(JointSpec(name=name, encoder=encoder, motor=motor))
    seen_ids: dict[int, str] = {}
    seen_channels: dict[tuple[str, int], str] = {}
    for joint in joints:
        key = (joint.encoder.source, joint.encoder.channel)
        if key in seen_channels:
            raise ConfigError(
                f"{where}.{joint.name}.encoder.channel: {key[0]} channel {key[1]} is already "
                f"used by {seen_channels[key]!r}; give each encoder its own channel"
            )
        seen_channels[key] = joint.name
        if joint.motor is None:
            continue
        if joint.motor.can_id in seen_ids:
            raise ConfigError(
                f"{where}.{joint.name}.motor.can_id: CAN id {joint.motor.can_id} is already used "
                f"by {seen_ids[joint.motor.can_id]!r}; each VESC needs its own controller id "
                "(VESC Tool → App Settings → General → Controller ID)"
            )
        seen_ids[joint.motor.can_id] = joint.name
    return tuple(joints)


def _parse_safety(raw: Any, joints: tuple[JointSpec, ...], src: str) -> SafetySpec:
    where = f"{src}: safety"
    data = _mapping(raw, where)
    check_keys(data, required=_SAFETY_KEYS, where=where)
    names = [j.name for j in joints]
    active = [j.name for j in joints if j.motor is not None]
    pos = _per_joint_map(data["position_limit"], names, f"{where}.position_limit", what="")
    lower, upper = [], []
    for name in names:
        item_where = f"{where}.position_limit.{name}"
        value = pos[name]
        if isinstance(value, (list, tuple)):
            if len(value) != 2:
                raise ConfigError(f"{item_where}: give |q| ≤ v as one number or [lower, upper]")
            lo, hi = (_number(v, item_where) for v in value)
            if not lo < hi:
                raise ConfigError(f"{item_where}: lower {lo} must be below upper {hi} [rad]")
        else:
            hi = _number(value, item_where, low=0)
            lo = -hi
        lower.append(lo)
        upper.append(hi)
    vel = _per_joint_map(data["velocity_limit"], names, f"{where}.velocity_limit", what="")
    torque = _per_joint_map(data["max_torque"], active, f"{where}.max_torque", what="active")
    return SafetySpec(
        position_lower=tuple(lower),
        position_upper=tuple(upper),
        velocity_limit=tuple(_number(vel[n], f"{where}.velocity_limit.{n}", low=0) for n in names),
        max_torque=tuple(_number(torque[n], f"{where}.max_torque.{n}", low=0) for n in active),
    )


def _parse_controller(raw: Any, src: str) -> ControllerSpec:
    where = f"{src}: controller"
    data = _mapping(raw, where)
    check_keys(data, required=("kp", "kd"), optional=_CONTROLLER_KEYS, where=where)
    kp = _vector(data["kp"], 2, f"{where}.kp", low=0)
    kd = _vector(data["kd"], 2, f"{where}.kd", low=0)
    mode = str(data.get("qp_mode", "paper"))
    if mode not in ("paper", "exact"):
        raise ConfigError(f"{where}.qp_mode: {mode!r} is not 'paper' or 'exact'")
    return ControllerSpec(
        kp=(kp[0], kp[1]),
        kd=(kd[0], kd[1]),
        r=_number(data.get("r", 1.0), f"{where}.r", low=0),
        qp_mode=mode,
    )


def _parse_emulator(raw: Any, n: int, src: str) -> EmulatorSpec:
    where = f"{src}: emulator"
    data = _mapping(raw if raw is not None else {}, where)
    check_keys(data, required=(), optional=_EMULATOR_KEYS, where=where)
    friction = _mapping(data.get("friction", {}), f"{where}.friction")
    check_keys(friction, required=(), optional=_FRICTION_KEYS, where=f"{where}.friction")
    defaults = EmulatorSpec(viscous=(), coulomb=())
    q0 = data.get("q0", [0.0] * n)
    if not isinstance(q0, (list, tuple)) or len(q0) != n:
        raise ConfigError(f"{where}.q0: give {n} joint angles [rad], one per joint")

    def timing(key: str, default: float, strict: bool = True) -> float:
        return _number(data.get(key, default), f"{where}.{key}", low=0, strict=strict)

    return EmulatorSpec(
        viscous=_vector(friction.get("viscous", 0.0), n, f"{where}.friction.viscous", low=0),
        coulomb=_vector(friction.get("coulomb", 0.0), n, f"{where}.friction.coulomb", low=0),
        friction_smoothing=_number(
            friction.get("smoothing", defaults.friction_smoothing),
            f"{where}.friction.smoothing",
            low=0,
        ),
        encoder_latency=timing("encoder_latency", defaults.encoder_latency, strict=False),
        command_latency=timing("command_latency", defaults.command_latency, strict=False),
        status_period=timing("status_period", defaults.status_period),
        physics_dt=timing("physics_dt", defaults.physics_dt),
        command_timeout=timing("command_timeout", defaults.command_timeout),
        bus_voltage=timing("bus_voltage", defaults.bus_voltage),
        q0=tuple(_number(v, f"{where}.q0[{i}]") for i, v in enumerate(q0)),
    )


def _parse_bus(raw: Any, src: str) -> BusSpec:
    where = f"{src}: bus"
    data = _mapping(raw if raw is not None else {}, where)
    check_keys(data, required=(), optional=("interface", "channel", "bitrate"), where=where)
    interface = str(data.get("interface", "socketcan"))
    if interface not in BUS_INTERFACES:
        raise ConfigError(
            f"{where}.interface: {interface!r} is not one of {', '.join(BUS_INTERFACES)}"
        )
    return BusSpec(
        interface=interface,
        channel=str(data.get("channel", "can0")),
        bitrate=_integer(data.get("bitrate", 1_000_000), f"{where}.bitrate", 10_000, 8_000_000),
    )


def rig_from_mapping(
    data: Mapping[str, Any], *, source: str = "rig config", base: Path | None = None
) -> RigConfig:
    """Validate a parsed rig YAML mapping; ``base`` resolves relative robot/URDF paths."""
    src = source
    check_keys(
        data,
        required=("joints", "loop_rate", "staleness_timeout", "safety", "controller"),
        optional=_RIG_KEYS,
        where=src,
    )
    robot = _load_robot(data, base or Path.cwd(), src)
    joints = _parse_joints(data["joints"], robot, src)
    loop_rate = _number(data["loop_rate"], f"{src}: loop_rate", low=0)
    staleness = _number(data["staleness_timeout"], f"{src}: staleness_timeout", low=0)
    if staleness < 1.0 / loop_rate:
        raise ConfigError(
            f"{src}: staleness_timeout = {staleness} s is shorter than one control period "
            f"({1.0 / loop_rate:g} s at loop_rate {loop_rate:g} Hz); make it at least a few periods"
        )
    spi = _mapping(data.get("spi", {}), f"{src}: spi")
    check_keys(spi, required=(), optional=("bus", "speed_hz"), where=f"{src}: spi")
    emulator = _parse_emulator(data.get("emulator"), robot.n, src)
    if emulator.status_period >= staleness:
        raise ConfigError(
            f"{src}: emulator.status_period = {emulator.status_period} s is not below "
            f"staleness_timeout = {staleness} s, so every motor would look stale; "
            "shorten the period or lengthen the timeout"
        )
    return RigConfig(
        robot=robot,
        joints=joints,
        loop_rate=loop_rate,
        staleness_timeout=staleness,
        velocity_filter=_number(
            data.get("velocity_filter", 40.0), f"{src}: velocity_filter", low=0
        ),
        safety=_parse_safety(data["safety"], joints, src),
        controller=_parse_controller(data["controller"], src),
        emulator=emulator,
        bus=_parse_bus(data.get("bus"), src),
        spi_bus=_integer(spi.get("bus", 0), f"{src}: spi.bus", 0, 255),
        spi_speed_hz=_integer(spi.get("speed_hz", 1_000_000), f"{src}: spi.speed_hz", 1, 10**7),
        source=src,
    )


def load_rig(path: str | os.PathLike[str]) -> RigConfig:
    """Read and validate ``configs/rigs/*.yaml`` together with the robot it names.

    Raises:
        ConfigError: naming the file, the key and the fix.
    """
    path = Path(path)
    return rig_from_mapping(load_yaml_mapping(path), source=str(path), base=path.parent)
