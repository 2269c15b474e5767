"""Rig part specs: frozen value objects for the parts of a rig, each checking itself.

Encoders, motors, joints, the safety envelope, the controller gains, the emulator and
the CAN bus. :class:`pa_osc.config.rig_config.RigConfig` binds them to a robot and
cross-checks them; :mod:`pa_osc.config.rig` reads them from YAML. Messages name the
key inside the part (``motor: can_id: ...``); the loader puts the file and the
enclosing key in front. Shared ranges are in :mod:`pa_osc.config.rules`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from pa_osc.config.coerce import (
    FieldError,
    Range,
    flag,
    integer,
    located,
    number,
    one_of,
    text,
    vector,
)
from pa_osc.config.friction import JointFriction
from pa_osc.config.rules import (
    ANGLE,
    COMPENSATION_ERROR,
    GAIN,
    QP_WEIGHT,
    REDUCTION,
    TORQUE_LIMIT,
)
from pa_osc.config.rules import COMPENSATION_ERROR_RANGE as _COMPENSATION_ERROR
from pa_osc.core.momentum import check_momentum_mode
from pa_osc.core.qp import QP_MODES

_SIGMA0 = Range(0.0, 1e3, unit="m/rad", fix="give σ₀ ≥ 0 (0: the plain inverse of eq. 20)")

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
    "SafetySpec",
]

ENCODER_SOURCES = ("spi", "emulated")
"""``spi``: an AS5047D on the Pi's SPI bus (channel = chip select); ``emulated``: the twin."""

BUS_INTERFACES = ("socketcan", "virtual", "udp_multicast")
"""python-can interfaces the rig may use."""

DIRECTIONS = (1, -1)

_TORQUE_CONSTANT = Range(0.0, 1e3, low_open=True, unit="N·m/A", fix="give k_t = 60 / (2π KV)")
_CURRENT = Range(0.0, 1e4, low_open=True, unit="A", fix="give the largest |I| to command")
_SPEED_LIMIT = Range(0.0, 1e6, low_open=True, unit="rad/s")
_LATENCY = Range(0.0, 1.0, unit="s", fix="give a delay in [0, 1] s")
_PERIOD = Range(0.0, 1.0, low_open=True, unit="s", fix="give a period in (0, 1] s")
_TIMEOUT = Range(0.0, 1e3, low_open=True, unit="s")
_SMOOTHING = Range(0.0, 1e3, low_open=True, unit="rad/s")
_VOLTAGE = Range(0.0, 1e3, low_open=True, unit="V")


def _set(obj: object, name: str, value: object) -> None:
    object.__setattr__(obj, name, value)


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
        with located("encoder"):
            one_of(self.source, ENCODER_SOURCES, "source")
            integer(self.channel, "channel", 0, 255)
            cpt = integer(self.counts_per_turn, "counts_per_turn", 2, 2**31 - 1)
            integer(self.zero_offset, "zero_offset", 0, cpt - 1)
            one_of(self.direction, DIRECTIONS, "direction")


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

    def __post_init__(self) -> None:
        with located("motor"):
            integer(self.can_id, "can_id", 0, 253)
            _set(
                self,
                "torque_constant",
                number(self.torque_constant, "torque_constant", _TORQUE_CONSTANT),
            )
            _set(self, "current_limit", number(self.current_limit, "current_limit", _CURRENT))
            one_of(self.direction, DIRECTIONS, "direction")
            _set(self, "reduction", number(self.reduction, "reduction", REDUCTION))
            integer(self.pole_pairs, "pole_pairs", 1, 1000)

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

    def __post_init__(self) -> None:
        text(self.name, "name", empty=False)
        if not isinstance(self.encoder, EncoderSpec):
            raise FieldError(
                f"joints.{self.name}.encoder", f"expected an EncoderSpec, got {self.encoder!r}"
            )
        if self.motor is not None and not isinstance(self.motor, MotorSpec):
            raise FieldError(
                f"joints.{self.name}.motor", f"expected a MotorSpec or None, got {self.motor!r}"
            )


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

    def __post_init__(self) -> None:
        with located("safety"):
            lower = vector(self.position_lower, "position_limit (lower)", ANGLE)
            n = len(lower)
            upper = vector(self.position_upper, "position_limit (upper)", ANGLE, length=n)
            for i, (lo, hi) in enumerate(zip(lower, upper, strict=True)):
                if not lo < hi:
                    raise FieldError(
                        f"position_limit[{i}]",
                        f"lower {lo} must be below upper {hi} [rad]; give |q| ≤ v as one "
                        "number or [lower, upper] with lower < upper",
                    )
            _set(self, "position_lower", lower)
            _set(self, "position_upper", upper)
            _set(
                self,
                "velocity_limit",
                vector(self.velocity_limit, "velocity_limit", _SPEED_LIMIT, length=n),
            )
            _set(
                self,
                "max_torque",
                vector(self.max_torque, "max_torque", TORQUE_LIMIT, length=n - 1),
            )


@dataclass(frozen=True)
class ControllerSpec:
    """Gains of the PD law (eq. 15) and the torque QP on the rig.

    Attributes:
        kp: diagonal of Kp in [N/m], (2,).
        kd: diagonal of Kd in [N·s/m], (2,).
        r: QP weight r (dimensionless).
        qp_mode: ``"paper"`` or ``"exact"``.
        null_space_damping: k_n of the inverse-dynamics law's null-space damping in
            [1/s] (None: the law's default; file: ``null_space: none`` for 0). The rig
            runs the PD law (eq. 15), which has no null-space term, and a PA² arm has no
            self-motion: the key is checked, and has no effect on PA².
        sigma0: σ₀ of the inverse-dynamics law's robust Λ in [m/rad] (None: the law's
            default); like ``null_space_damping``, no effect on the PD law.
        momentum: the law's momentum mode: ``"measured"`` (p1 = A q̇ from the filtered
            velocity, the default), ``"zero"`` (the paper's p1 = 0) or p1 [kg·m²/s].
        friction_compensation: add the robot config's ``friction:``
            (:meth:`~pa_osc.config.rig.RigConfig.compensation_friction`; refused without
            it) on the active joints to
            the QP's torques, clipped to the box
            (:class:`~pa_osc.simulation.compensation.FrictionFeedForward`); off by default.
        friction_compensation_error: e_c in [m]: the feed-forward in full while the task
            error is at most e_c, none beyond 2 e_c (default 0.01); None (``null``): always
            in full.
    """

    kp: tuple[float, float] = (45.0, 60.0)
    kd: tuple[float, float] = (30.0, 30.0)
    r: float = 1.0
    qp_mode: str = "paper"
    null_space_damping: float | None = None
    sigma0: float | None = None
    momentum: str | float = "measured"
    friction_compensation: bool = False
    friction_compensation_error: float | None = COMPENSATION_ERROR

    def __post_init__(self) -> None:
        with located("controller"):
            flag(self.friction_compensation, "friction_compensation")
            if self.friction_compensation_error is not None:
                where = "friction_compensation_error"
                value = number(self.friction_compensation_error, where, _COMPENSATION_ERROR)
                _set(self, where, value)
            kp = vector(self.kp, "kp", GAIN, length=2)
            kd = vector(self.kd, "kd", GAIN, length=2)
            _set(self, "kp", (kp[0], kp[1]))
            _set(self, "kd", (kd[0], kd[1]))
            _set(self, "r", number(self.r, "r", QP_WEIGHT))
            one_of(self.qp_mode, QP_MODES, "qp_mode")
            if self.null_space_damping is not None:
                damping = number(self.null_space_damping, "null_space_damping", GAIN)
                _set(self, "null_space_damping", damping)
            if self.sigma0 is not None:
                _set(self, "sigma0", number(self.sigma0, "sigma0", _SIGMA0))
            with located("", "momentum"):
                _set(self, "momentum", check_momentum_mode(self.momentum))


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

    def __post_init__(self) -> None:
        with located("emulator"):
            with located("", "friction"):
                friction = JointFriction(self.viscous, self.coulomb)
            n = friction.n
            _set(self, "viscous", friction.viscous)
            _set(self, "coulomb", friction.coulomb)
            smoothing = number(self.friction_smoothing, "friction.smoothing", _SMOOTHING)
            _set(self, "friction_smoothing", smoothing)
            for name, rule in (
                ("encoder_latency", _LATENCY),
                ("command_latency", _LATENCY),
                ("status_period", _PERIOD),
                ("physics_dt", _PERIOD),
                ("command_timeout", _TIMEOUT),
                ("bus_voltage", _VOLTAGE),
            ):
                _set(self, name, number(getattr(self, name), name, rule))
            q0 = vector(self.q0, "q0", ANGLE)
            if q0 and len(q0) != n:
                raise FieldError("q0", f"give {n} joint angles [rad], one per joint, got {len(q0)}")
            _set(self, "q0", q0)

    @property
    def friction(self) -> JointFriction:
        """The twin's viscous and Coulomb friction per joint."""
        return JointFriction(self.viscous, self.coulomb)

    def without_friction(self) -> EmulatorSpec:
        """The same twin with every friction coefficient set to zero."""
        zeros = (0.0,) * len(self.viscous)
        return replace(self, viscous=zeros, coulomb=zeros)


@dataclass(frozen=True)
class BusSpec:
    """The CAN bus (python-can): interface, channel and bit rate in [bit/s]."""

    interface: str = "socketcan"
    channel: str = "can0"
    bitrate: int = 1_000_000

    def __post_init__(self) -> None:
        with located("bus"):
            one_of(self.interface, BUS_INTERFACES, "interface")
            text(self.channel, "channel", empty=False)
            integer(self.bitrate, "bitrate", 10_000, 8_000_000)


# --- preflight (docs/hardware.md "Preflight, planning and tracking") ---------------------

_FACTOR = Range(1.0, 1e3, fix="give a factor ≥ 1 (1: trust the model fully)")
_SETTLE = Range(0.0, 1e4, unit="s", fix="give the shortest run length to judge")
_TOLERANCE = Range(0.0, 10.0, low_open=True, unit="m", fix="give the largest final error to accept")


@dataclass(frozen=True)
class PreflightSpec:
    """What the model run before every rig run must show, and the gains of its fallback.

    Attributes:
        tolerance: largest accepted final end-effector error in [m] (18 mm, the paper's
            bound on its rig trials).
        id_kp: diagonal of Kp of the inverse-dynamics law (eq. 20) that tracks a
            minimum-jerk move in [1/s²], (2,).
        id_kd: diagonal of Kd of that law in [1/s], (2,).
        settle: shortest run [s] whose final error is judged against ``tolerance``; a
            shorter run (a bring-up test) is checked for the envelope, the QP and stalls.
        safety_factor: a model run that ends at rest (a step, a move) must end within
            ``tolerance / safety_factor`` (≥ 1: the model is an estimate; the twin once
            ended 37 mm off a model run that ended 16 mm off); tracking is judged on
            ``tolerance``.
    """

    tolerance: float = 0.018
    id_kp: tuple[float, float] = (100.0, 100.0)
    id_kd: tuple[float, float] = (20.0, 20.0)
    settle: float = 2.0
    safety_factor: float = 2.0

    def __post_init__(self) -> None:
        with located("preflight"):
            _set(self, "safety_factor", number(self.safety_factor, "safety_factor", _FACTOR))
            _set(self, "tolerance", number(self.tolerance, "tolerance", _TOLERANCE))
            _set(self, "settle", number(self.settle, "settle", _SETTLE))
            kp = vector(self.id_kp, "id_kp", GAIN, length=2)
            kd = vector(self.id_kd, "id_kd", GAIN, length=2)
            _set(self, "id_kp", (kp[0], kp[1]))
            _set(self, "id_kd", (kd[0], kd[1]))
