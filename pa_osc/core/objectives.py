"""Secondary objectives H(q) for the null-space term (paper eqs. 22–23).

The inverse-dynamics law's τ0 follows q̇0 = −k0 ∇H: :class:`JointRangeObjective` keeps
joints near the middle of their range (eq. 23), :class:`ManipulabilityObjective` keeps
the task Jacobian away from singularities; any :class:`NullSpaceObjective` will do.
(Re-exported from :mod:`pa_osc.core.tasks`, where they lived first.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np

from pa_osc.errors import ConfigError

if TYPE_CHECKING:
    from pa_osc.core.model import RobotModel

__all__ = ["JointRangeObjective", "ManipulabilityObjective", "NullSpaceObjective"]


@dataclass(frozen=True)
class JointRangeObjective:
    """H(q) = 1/(2n) Σ_{i∈S} ((q_i − q̄_i)/(q_M,i − q_m,i))², q̄ the mid-range (paper eq. 23).

    Attributes:
        joints: 0-based indices S of the joints kept in range.
        lower: q_m,i per joint in S in [rad].
        upper: q_M,i per joint in S in [rad].
        k0: gain k0 > 0 of q̇0 = −k0 ∇H.
    """

    joints: tuple[int, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    k0: float = 1.0
    _weights: np.ndarray = field(init=False, repr=False, compare=False)
    _mid: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.joints:
            raise ConfigError("joint-range objective needs at least one joint")
        if not (len(self.lower) == len(self.upper) == len(self.joints)):
            raise ConfigError("joint-range objective: give one lower and upper bound per joint")
        lower = np.asarray(self.lower, float)
        upper = np.asarray(self.upper, float)
        if np.any(upper <= lower):
            raise ConfigError(
                f"joint-range objective: every upper bound must exceed its lower bound, "
                f"got lower {lower.tolist()} and upper {upper.tolist()}"
            )
        if not self.k0 > 0:
            raise ConfigError(f"joint-range objective: k0 must be > 0, got {self.k0}")
        object.__setattr__(self, "_weights", 1.0 / (len(self.joints) * (upper - lower) ** 2))
        object.__setattr__(self, "_mid", 0.5 * (upper + lower))

    def value(self, q: np.ndarray) -> float:
        """H(q) (dimensionless)."""
        d = np.asarray(q)[list(self.joints)] - self._mid
        return 0.5 * float(np.sum(self._weights * d * d))

    def gradient(self, q: np.ndarray) -> np.ndarray:
        """∇H(q) in [1/rad], (N,)."""
        grad = np.zeros(len(q))
        grad[list(self.joints)] = self._weights * (np.asarray(q)[list(self.joints)] - self._mid)
        return grad

    def hessian_diagonal(self, n: int) -> np.ndarray:
        """Diagonal of ∇²H (constant: H is quadratic), (N,)."""
        diag = np.zeros(n)
        diag[list(self.joints)] = self._weights
        return diag

    def desired_motion(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """q̇0 = −k0 ∇H(q) and q̈0 = d/dt q̇0 = −k0 ∇²H q̇ (paper eq. 22)."""
        return -self.k0 * self.gradient(q), -self.k0 * self.hessian_diagonal(len(q)) * dq


class NullSpaceObjective(Protocol):
    """A secondary task for the null-space term of eq. 22: the motion it asks for."""

    def desired_motion(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """q̇0 in [rad/s] and q̈0 = d/dt q̇0 in [rad/s²] at ``q`` [rad], ``dq`` [rad/s]."""
        ...


@dataclass(frozen=True)
class ManipulabilityObjective:
    """H(q) = −½ log det(J Jᵀ), J = Jx P the constrained Jacobian: away from singularities.

    det(J Jᵀ) = σ₁² σ₂² vanishes at a constrained singularity, where [Jx; A] loses rank
    and an arm carrying a momentum p1 ≠ 0 with its tip held would need an unbounded
    speed (docs/mathematics.md, "Non-zero momentum"). q̇0 = −k0 ∇H climbs the
    manipulability; ∇H by central differences in q, q̈0 = d/dt q̇0 by central
    differences along q̇.

    Attributes:
        robot: the arm (its kinematics and inertia give J(q)).
        k0: gain k0 > 0 of q̇0 = −k0 ∇H in [rad²/s].
        step: the difference step in [rad].
    """

    robot: RobotModel = field(repr=False)
    k0: float = 1.0
    step: float = 1e-5

    def __post_init__(self) -> None:
        if not self.k0 > 0 or not math.isfinite(self.k0):
            raise ConfigError(f"manipulability objective: k0 must be > 0, got {self.k0}")
        if not 0 < self.step < 0.1:
            raise ConfigError(
                f"manipulability objective: step must be in (0, 0.1) rad, got {self.step}"
            )

    def value(self, q: np.ndarray) -> float:
        """H(q) = −½ log det(J Jᵀ) (dimensionless up to the log of [m²])."""
        q = np.asarray(q, dtype=float)
        terms = self.robot.terms(q, np.zeros_like(q))
        a = np.asarray(terms.M)[0]
        J = np.asarray(terms.Jx) - np.outer(np.asarray(terms.Jx).dot(a), a) / a.dot(a)
        det = float(np.linalg.det(J.dot(J.T)))
        return -0.5 * math.log(max(det, 1e-300))

    def gradient(self, q: np.ndarray) -> np.ndarray:
        """∇H(q) in [1/rad], (N,), by central differences."""
        q = np.asarray(q, dtype=float)
        grad = np.empty(q.shape[0])
        for i in range(q.shape[0]):
            dq = np.zeros_like(q)
            dq[i] = self.step
            grad[i] = (self.value(q + dq) - self.value(q - dq)) / (2 * self.step)
        return grad

    def desired_motion(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """q̇0 = −k0 ∇H(q) and q̈0 = −k0 d/dt ∇H(q) along q̇."""
        q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
        speed = float(np.linalg.norm(dq))
        if speed == 0.0:
            return -self.k0 * self.gradient(q), np.zeros_like(q)
        h = self.step / speed  # [s]: a step of ``step`` rad along q̇
        rate = (self.gradient(q + h * dq) - self.gradient(q - h * dq)) / (2 * h)
        return -self.k0 * self.gradient(q), -self.k0 * rate
