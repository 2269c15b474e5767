"""Task references x_d(t), ẋ_d(t), ẍ_d(t); the secondary objectives (paper eq. 23) are
in :mod:`pa_osc.core.objectives`."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from pa_osc.errors import ConfigError, TargetError

if TYPE_CHECKING:
    pass

__all__ = [
    "CallableTask",
    "MinimumJerk",
    "Reference",
    "SetPoint",
    "Sinusoid",
    "Task",
    "Waypoints",
    "check_reachable",
    "point_circle",
]


def _vec2(value: Sequence[float] | np.ndarray, name: str) -> np.ndarray:
    array = np.asarray(value, dtype=float).reshape(-1)
    if array.shape != (2,) or not np.all(np.isfinite(array)):
        raise ConfigError(f"{name} must be two finite numbers (x, y) in [m], got {value!r}")
    array.flags.writeable = False
    return array


def _point(value: Sequence[float] | np.ndarray, name: str, dim: int | None = None) -> np.ndarray:
    """A task point: (x, y) as :func:`_vec2`, or (x, y, z) for a spatial task, read-only."""
    array = np.array(value, dtype=float).reshape(-1)
    if dim is not None and array.shape[0] != dim:
        raise ConfigError(f"{name} must have {dim} entries like the center, got {value!r}")
    if array.shape == (3,) and np.all(np.isfinite(array)):
        array.setflags(write=False)
        return array
    return _vec2(array if array.shape == (2,) else value, name)


class Reference(NamedTuple):
    """The desired end-effector motion at one instant (a hot record: one per control step).

    Attributes:
        x: position x_d in [m], (2,).
        dx: velocity ẋ_d in [m/s], (2,).
        ddx: acceleration ẍ_d in [m/s²], (2,).
    """

    x: np.ndarray
    dx: np.ndarray
    ddx: np.ndarray


_ZERO2 = np.zeros(2)
_ZERO2.flags.writeable = False


def _frozen_zeros(d: int) -> np.ndarray:
    zero = np.zeros(d)
    zero.setflags(write=False)
    return zero


class Task(ABC):
    """An end-effector reference; subclasses define :meth:`reference`.

    A point task has the dimension d of its points (:attr:`dim`): 2 for planar robots
    (the PA^(N-1) arms), 3 for spatial ones.
    """

    @property
    def dim(self) -> int:
        """Task dimension d (2 unless the task says otherwise)."""
        return 2

    @abstractmethod
    def reference(self, t: float) -> Reference:
        """x_d, ẋ_d, ẍ_d at time ``t`` [s]."""

    def reference_values(self, t: float) -> tuple[float, float, float, float, float, float]:
        """:meth:`reference` as six floats (x_d, y_d, ẋ_d, ẏ_d, ẍ_d, ÿ_d) in [m], [m/s],
        [m/s²]: what the PA² float step reads (tasks may compute them without arrays)."""
        x, dx, ddx = self.reference(t)
        (x0, x1), (v0, v1), (a0, a1) = x.tolist(), dx.tolist(), ddx.tolist()
        return x0, x1, v0, v1, a0, a1

    @property
    def is_setpoint(self) -> bool:
        """True for a constant target (a stabilization task)."""
        return False

    def sample_positions(self, duration: float, count: int = 200) -> np.ndarray:
        """x_d at ``count`` instants over [0, duration] in [m], (count, 2)."""
        return np.array([self.reference(t).x for t in np.linspace(0.0, duration, count)])


@dataclass(frozen=True)
class SetPoint(Task):
    """A constant target: x_d = target, ẋ_d = ẍ_d = 0 (stabilization).

    Attributes:
        target: (x, y) in [m] in the base frame, or (x, y, z) in the world frame for a
            spatial task.
    """

    target: np.ndarray
    _reference: Reference = field(init=False, repr=False, compare=False)
    _values: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        target = _point(self.target, "set-point target")
        object.__setattr__(self, "target", target)
        zero = _ZERO2 if target.shape == (2,) else _frozen_zeros(target.shape[0])
        object.__setattr__(self, "_reference", Reference(target, zero, zero))
        object.__setattr__(self, "_values", (*target.tolist(), 0.0, 0.0, 0.0, 0.0))

    def reference(self, t: float) -> Reference:
        """The constant target (the same read-only record at every ``t``)."""
        return self._reference

    def reference_values(self, t: float) -> tuple[float, float, float, float, float, float]:
        """The constant target and zeros, as floats (a 2-D target)."""
        return self._values  # type: ignore[return-value]  # six for a 2-D target

    @property
    def is_setpoint(self) -> bool:
        """Always True."""
        return True

    @property
    def dim(self) -> int:
        """Task dimension d."""
        return int(self.target.shape[0])


@dataclass(frozen=True)
class Sinusoid(Task):
    """x_d(t) = center + amplitude ⊙ sin(ω t + φ), per axis (the paper's tracking tasks).

    A circle of radius r in the (x, y) plane: amplitude (r, r), phase (π/2, 0)
    (:func:`point_circle`).

    Attributes:
        center: offset in [m], (d,) (d = 2, or 3 for a spatial task).
        amplitude: per-axis amplitude in [m], (d,).
        omega: angular frequency ω in [rad/s].
        phase: phase φ in [rad]: one number, or one per axis, (d,).
    """

    center: np.ndarray
    amplitude: np.ndarray
    omega: float
    phase: float | np.ndarray = 0.0
    _floats: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        center = _point(self.center, "sinusoid center")
        object.__setattr__(self, "center", center)
        amplitude = _point(self.amplitude, "sinusoid amplitude", center.shape[0])
        object.__setattr__(self, "amplitude", amplitude)
        phase = np.asarray(self.phase, dtype=float)
        if not (math.isfinite(self.omega) and np.all(np.isfinite(phase))):
            raise ConfigError(
                f"sinusoid omega [rad/s] and phase [rad] must be finite, got {self.omega!r} "
                f"and {self.phase!r}"
            )
        if phase.ndim:  # one phase per axis
            phase = np.broadcast_to(phase, center.shape).copy()
            phase.setflags(write=False)
            object.__setattr__(self, "phase", phase)
            object.__setattr__(self, "omega", float(self.omega))
            object.__setattr__(self, "_floats", ())
            return
        # center and amplitude as Python floats, for reference()
        object.__setattr__(self, "_floats", (*center.tolist(), *amplitude.tolist()))

    @property
    def dim(self) -> int:
        """Task dimension d."""
        return int(self.center.shape[0])

    def reference(self, t: float) -> Reference:
        """Position, velocity and acceleration of the sinusoid at ``t`` [s]."""
        if len(self._floats) != 4:  # per-axis phases or a 3-D task: on arrays
            arg = self.omega * t + np.asarray(self.phase)
            s, c = np.sin(arg), np.cos(arg)
            a, w = self.amplitude, self.omega
            return Reference(self.center + a * s, a * w * c, -a * w * w * s)
        # on Python floats: three small arrays built once cost less than six numpy ops
        x0, x1, v0, v1, a0, a1 = self.reference_values(t)
        return Reference(np.array((x0, x1)), np.array((v0, v1)), np.array((a0, a1)))

    def reference_values(self, t: float) -> tuple[float, float, float, float, float, float]:
        """:meth:`reference` on floats."""
        if len(self._floats) != 4:
            return super().reference_values(t)
        cx, cy, ax, ay = self._floats
        w, arg = self.omega, self.omega * t + self.phase
        s, c = math.sin(arg), math.cos(arg)
        wc, wws = w * c, -w * w * s
        return cx + ax * s, cy + ay * s, ax * wc, ay * wc, ax * wws, ay * wws


@dataclass(frozen=True)
class Waypoints(Task):
    """Minimum-jerk segments through waypoints, at rest at each one, held after the last.

    Attributes:
        times: strictly increasing arrival times in [s], (K,), the first usually 0.
        points: positions in [m], (K, 2).
    """

    times: np.ndarray
    points: np.ndarray

    def __post_init__(self) -> None:
        times = np.array(self.times, dtype=float).reshape(-1)  # copies: the task is frozen
        points = np.array(self.points, dtype=float)
        if points.ndim != 2 or points.shape[1] != 2 or points.shape[0] != times.shape[0]:
            raise ConfigError("waypoints need K times and K (x, y) points")
        if times.shape[0] < 1 or np.any(np.diff(times) <= 0):
            raise ConfigError(f"waypoint times must be strictly increasing, got {times.tolist()}")
        if not (np.all(np.isfinite(times)) and np.all(np.isfinite(points))):
            raise ConfigError("waypoint times [s] and points [m] must be finite numbers")
        times.flags.writeable = False
        points.flags.writeable = False
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "points", points)

    def reference(self, t: float) -> Reference:
        """Minimum-jerk interpolation between the surrounding waypoints."""
        times, points = self.times, self.points
        if t <= times[0]:
            return Reference(points[0].copy(), _ZERO2, _ZERO2)
        if t >= times[-1]:
            return Reference(points[-1].copy(), _ZERO2, _ZERO2)
        k = int(np.searchsorted(times, t, side="right")) - 1
        span = times[k + 1] - times[k]
        s = (t - times[k]) / span
        delta = points[k + 1] - points[k]
        blend = 10 * s**3 - 15 * s**4 + 6 * s**5
        dblend = (30 * s**2 - 60 * s**3 + 30 * s**4) / span
        ddblend = (60 * s - 180 * s**2 + 120 * s**3) / span**2
        return Reference(points[k] + blend * delta, dblend * delta, ddblend * delta)


@dataclass(frozen=True)
class CallableTask(Task):
    """A user function ``t -> (x_d, ẋ_d, ẍ_d)``, each (2,) in [m], [m/s], [m/s²]."""

    function: Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]

    def reference(self, t: float) -> Reference:
        """Whatever the function returns, as arrays."""
        x, dx, ddx = self.function(t)
        return Reference(np.asarray(x, float), np.asarray(dx, float), np.asarray(ddx, float))


# --- minimum-jerk transfer (the rig's far targets, docs/hardware.md "Preflight") ---------


@dataclass(frozen=True)
class MinimumJerk(Task):
    """A rest-to-rest minimum-jerk move from ``start`` to ``goal``, held at both ends.

    x_d(t) = start + (goal − start) s(τ), τ = (t − t0)/T clipped to [0, 1],
    s = 10τ³ − 15τ⁴ + 6τ⁵, so ẋ_d = (goal − start) s'(τ)/T and ẍ_d = (goal − start) s''(τ)/T².
    Peak speed 1.875 ‖goal − start‖/T, peak acceleration 5.77 ‖goal − start‖/T².

    Attributes:
        start: position at t ≤ t0 in [m], (2,).
        goal: position at t ≥ t0 + duration in [m], (2,).
        t0: start time of the move in [s].
        duration: length T of the move in [s], > 0.
    """

    start: np.ndarray
    goal: np.ndarray
    t0: float = 0.0
    duration: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _vec2(self.start, "minimum-jerk start"))
        object.__setattr__(self, "goal", _vec2(self.goal, "minimum-jerk goal"))
        if not (math.isfinite(self.t0) and math.isfinite(self.duration) and self.duration > 0):
            raise ConfigError(
                f"minimum-jerk t0 [s] must be finite and duration [s] > 0, got t0 = {self.t0!r}, "
                f"duration = {self.duration!r}"
            )

    def reference(self, t: float) -> Reference:
        """x_d, ẋ_d, ẍ_d of the blend at ``t`` [s] (at rest outside [t0, t0 + T])."""
        span = self.duration
        tau = (t - self.t0) / span
        if tau <= 0.0:
            return Reference(self.start, _ZERO2, _ZERO2)
        if tau >= 1.0:
            return Reference(self.goal, _ZERO2, _ZERO2)
        delta = self.goal - self.start
        t2 = tau * tau
        blend = t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2)
        dblend = 30.0 * t2 * (1.0 - 2.0 * tau + t2) / span
        ddblend = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2) / (span * span)
        return Reference(self.start + blend * delta, dblend * delta, ddblend * delta)


def check_reachable(
    task: Task, reach: tuple[float, float], duration: float, *, margin: float = 1e-9
) -> None:
    """Refuse a task whose positions leave the workspace annulus.

    Args:
        task: the reference.
        reach: (inner, outer) radius of the annulus in [m] (``Robot.reach()``).
        duration: the run's length in [s].

    Raises:
        TargetError: naming the first unreachable point and the annulus.
    """
    inner, outer = reach
    for t, point in zip(
        np.linspace(0.0, duration, 200), task.sample_positions(duration), strict=True
    ):
        radius = float(np.linalg.norm(point))
        if radius > outer + margin or radius < inner - margin:
            raise TargetError(
                f"the target ({point[0]:.4g}, {point[1]:.4g}) m at t = {t:.3g} s is "
                f"{radius:.4g} m from joint 1, outside the reachable annulus "
                f"{inner:.4g} m ≤ |x| ≤ {outer:.4g} m; move the target inside it"
            )


def point_circle(
    center: Sequence[float] | np.ndarray,
    radius: float,
    omega: float,
    axes: tuple[int, int] = (0, 1),
) -> Sinusoid:
    """A circle of ``radius`` [m] about ``center`` in the plane of two world ``axes``.

    It starts at center + radius·e_axes[0] and turns from axes[0] towards axes[1] at
    ``omega`` [rad/s].
    """
    center_array = _point(center, "circle center")
    d = center_array.shape[0]
    if not (np.isfinite(radius) and radius > 0):
        raise ConfigError(f"circle radius must be > 0 [m], got {radius!r}")
    i, j = axes
    if not (0 <= i < d and 0 <= j < d and i != j):
        raise ConfigError(f"circle axes must be two different axes among 0..{d - 1}, got {axes!r}")
    amplitude = np.zeros(d)
    amplitude[[i, j]] = radius
    phase = np.zeros(d)
    phase[i] = np.pi / 2
    return Sinusoid(center_array, amplitude, omega, phase)
