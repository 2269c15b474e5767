"""A rig config bound to its robot: the parts of :mod:`pa_osc.config.rig_specs` cross-checked.

Every URDF joint has one encoder, every active joint exactly one motor, no motor sits
on the passive joint, no CAN id or encoder channel is used twice, the safety envelope
and the emulator have one entry per joint, and the timing is consistent (a stale
sample is older than one control period; the motors report faster than that).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pa_osc.config.coerce import FieldError, Range, integer, located, number, text
from pa_osc.config.friction import JointFriction
from pa_osc.config.rig_specs import (
    BusSpec,
    ControllerSpec,
    EmulatorSpec,
    JointSpec,
    MotorSpec,
    PreflightSpec,
    SafetySpec,
)
from pa_osc.config.robot import Robot
from pa_osc.config.scenario_checks import compensation_friction
from pa_osc.core.model import RobotModel

__all__ = ["RigConfig"]

_RATE = Range(0.0, 1e5, low_open=True, unit="Hz")
_STALENESS = Range(0.0, 1e3, low_open=True, unit="s")


def _set(obj: object, name: str, value: object) -> None:
    object.__setattr__(obj, name, value)


@dataclass(frozen=True)
class RigConfig:
    """A validated rig config bound to its robot (see the module docstring).

    Attributes:
        robot: the arm the rig drives (:class:`pa_osc.config.robot.Robot`).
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
        preflight: what the model run before every run must show (tolerance, ID gains).
        plant: the twin's true plant when it differs from ``robot`` (``emulator.plant``),
            else None; same joints as ``robot``. See :attr:`twin_robot`.
    """

    robot: Robot = field(compare=False, repr=False)
    joints: tuple[JointSpec, ...]
    loop_rate: float
    staleness_timeout: float
    velocity_filter: float
    safety: SafetySpec
    controller: ControllerSpec
    emulator: EmulatorSpec
    bus: BusSpec = field(default_factory=BusSpec)
    spi_bus: int = 0
    spi_speed_hz: int = 1_000_000
    source: str = ""
    preflight: PreflightSpec = field(default_factory=PreflightSpec)
    plant: Robot | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        with located(self.source or "rig config"):
            self._check()

    def _check(self) -> None:
        if not (isinstance(self.robot, RobotModel) and self.robot.planar_chain):
            raise FieldError("robot", f"expected a PA^(N-1) arm Robot, got {self.robot!r}")
        _set(self, "joints", _check_joints(tuple(self.joints), self.robot))
        n = len(self.joints)
        loop_rate = number(self.loop_rate, "loop_rate", _RATE)
        staleness = number(self.staleness_timeout, "staleness_timeout", _STALENESS)
        if staleness < 1.0 / loop_rate:
            raise FieldError(
                "staleness_timeout",
                f"{staleness} s is shorter than one control period ({1.0 / loop_rate:g} s at "
                f"loop_rate {loop_rate:g} Hz); make it at least a few periods",
            )
        _set(self, "loop_rate", loop_rate)
        _set(self, "staleness_timeout", staleness)
        _set(self, "velocity_filter", number(self.velocity_filter, "velocity_filter", _RATE))
        for key, kind in (
            ("safety", SafetySpec),
            ("controller", ControllerSpec),
            ("emulator", EmulatorSpec),
            ("bus", BusSpec),
        ):
            if not isinstance(getattr(self, key), kind):
                raise FieldError(key, f"expected a {kind.__name__}, got {getattr(self, key)!r}")
        if len(self.safety.position_lower) != n:
            raise FieldError(
                "safety",
                f"gives limits for {len(self.safety.position_lower)} joints, the arm has {n}",
            )
        if len(self.emulator.viscous) != n or len(self.emulator.q0) not in (0, n):
            raise FieldError(
                "emulator", f"friction and q0 need {n} entries, one per joint (N = {n})"
            )
        if self.emulator.status_period >= staleness:
            raise FieldError(
                "emulator.status_period",
                f"{self.emulator.status_period} s is not below staleness_timeout = "
                f"{staleness} s, so every motor would look stale; shorten the period or "
                "lengthen the timeout",
            )
        if self.plant is not None and (
            not (isinstance(self.plant, RobotModel) and self.plant.planar_chain)
            or self.plant.joint_names != self.robot.joint_names
            or self.plant.passive_joint != self.robot.passive_joint
        ):
            raise FieldError(
                "emulator.plant",
                "the twin's plant must be a Robot with the robot's joints "
                f"({', '.join(self.robot.joint_names)}), got {self.plant!r}",
            )
        if self.controller.friction_compensation:
            compensation_friction(self.robot, "controller.friction_compensation")
        integer(self.spi_bus, "spi.bus", 0, 255)
        integer(self.spi_speed_hz, "spi.speed_hz", 1, 10**7)
        text(self.source, "source")

    @property
    def n(self) -> int:
        """Number of joints N."""
        return len(self.joints)

    @property
    def twin_robot(self) -> Robot:
        """The arm the twin simulates: ``emulator.plant`` if given, else ``robot``."""
        return self.plant if self.plant is not None else self.robot

    def model_friction(self) -> JointFriction:
        """The preflight plant's friction guess per joint (not what is fed forward).

        The robot config's ``friction:``; a rig whose robot config gives none (all zero)
        and whose twin is the robot itself (no ``emulator.plant``) falls back to
        ``emulator.friction``, the twin's, as before robot configs had friction: the
        preflight then simulates a plant with some friction rather than none. Friction
        compensation never uses this fallback (:meth:`compensation_friction`).
        """
        config = self.robot.config
        own = config.friction if config is not None else None
        own = own or JointFriction.zero(self.n)
        if not own.is_zero() or self.plant is not None:
            return own
        return self.emulator.friction

    def compensation_friction(self) -> JointFriction:
        """What ``controller.friction_compensation`` feeds forward: the robot config's
        ``friction:`` only (on hardware the emulator's values describe no real arm).

        Raises:
            ConfigError: on ``controller.friction_compensation`` when the robot config has
                no (or an all-zero) ``friction:`` (the constructor refuses such a rig
                with compensation on).
        """
        with located(self.source or "rig config"):
            return compensation_friction(self.robot, "controller.friction_compensation")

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


def _check_joints(joints: tuple[JointSpec, ...], robot: RobotModel) -> tuple[JointSpec, ...]:
    """The joints in URDF order, after the cross-checks against ``robot``."""
    names = list(robot.joint_names)
    by_name: dict[str, JointSpec] = {}
    for joint in joints:
        if not isinstance(joint, JointSpec):
            raise FieldError("joints", f"expected JointSpec entries, got {joint!r}")
        if joint.name not in names:
            raise FieldError(
                "joints",
                f"{joint.name!r} is not a joint of the URDF; its joints are {', '.join(names)}",
            )
        if joint.name in by_name:
            raise FieldError("joints", f"joint {joint.name!r} is given twice; give it once")
        by_name[joint.name] = joint
    for name in names:
        if name not in by_name:
            raise FieldError(
                "joints",
                f"URDF joint {name!r} has no entry; every joint needs an 'encoder'"
                + (" and, being active, a 'motor'" if name != robot.passive_joint else ""),
            )
        joint = by_name[name]
        if name == robot.passive_joint and joint.motor is not None:
            raise FieldError(
                f"joints.{name}.motor",
                f"{name!r} is the passive joint (free bearing, URDF effort 0); it cannot "
                "have a motor. Remove the 'motor' entry, or fix the joint name it belongs to",
            )
        if name != robot.passive_joint and joint.motor is None:
            raise FieldError(
                f"joints.{name}",
                f"active joint {name!r} has no 'motor'; every URDF active joint must map to "
                "exactly one motor (can_id, torque_constant, current_limit)",
            )
    ordered = tuple(by_name[name] for name in names)
    seen_ids: dict[int, str] = {}
    seen_channels: dict[tuple[str, int], str] = {}
    for joint in ordered:
        key = (joint.encoder.source, joint.encoder.channel)
        if key in seen_channels:
            raise FieldError(
                f"joints.{joint.name}.encoder.channel",
                f"{key[0]} channel {key[1]} is already used by {seen_channels[key]!r}; give "
                "each encoder its own channel",
            )
        seen_channels[key] = joint.name
        if joint.motor is None:
            continue
        if joint.motor.can_id in seen_ids:
            raise FieldError(
                f"joints.{joint.name}.motor.can_id",
                f"CAN id {joint.motor.can_id} is already used by "
                f"{seen_ids[joint.motor.can_id]!r}; each VESC needs its own controller id "
                "(VESC Tool → App Settings → General → Controller ID)",
            )
        seen_ids[joint.motor.can_id] = joint.name
    return ordered
