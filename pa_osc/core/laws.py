"""Operational-space laws (paper §III-A): projected state + reference → τ_osc.

A law knows nothing about the QP; :mod:`pa_osc.core.controller` chains
terms → projection → law → QP → u.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from pa_osc.core.projection import ProjectedState
from pa_osc.core.tasks import JointRangeObjective, Reference
from pa_osc.errors import ConfigError

__all__ = ["InverseDynamicsLaw", "Law", "PDLaw", "gain_matrix"]


def gain_matrix(value: float | list[float] | np.ndarray, name: str = "gain") -> np.ndarray:
    """A 2×2 gain from a scalar (k I), a pair (diag) or a 2×2 matrix; must be PSD."""
    array = np.asarray(value, dtype=float)
    if array.ndim == 0:
        matrix = float(array) * np.eye(2)
    elif array.shape == (2,):
        matrix = np.diag(array)
    elif array.shape == (2, 2):
        matrix = array.copy()
    else:
        raise ConfigError(f"{name} must be a number, two numbers or a 2×2 matrix, got {value!r}")
    if not np.all(np.isfinite(matrix)) or np.min(np.linalg.eigvalsh(0.5 * (matrix + matrix.T))) < 0:
        raise ConfigError(f"{name} must be finite and positive semi-definite, got {value!r}")
    matrix.flags.writeable = False
    return matrix


class Law(ABC):
    """An operational-space law: projected state + reference → τ_osc (N,) in [N·m].

    Attributes:
        uses_inverse_inertia: the law reads ``state.terms.Minv`` at every step, so the
            controller has :meth:`Robot.terms <pa_osc.model.Robot.terms>` compute M⁻¹
            in its pass rather than on first access.
    """

    uses_inverse_inertia: ClassVar[bool] = False

    @abstractmethod
    def tau_osc(self, state: ProjectedState, ref: Reference) -> np.ndarray:
        """The desired generalized force."""


@dataclass(frozen=True)
class PDLaw(Law):
    """PD stabilizer, eq. 15: τ_osc = Jᵀ Kp e − Jᵀ Kd J q̇, with e = x_d − x.

    Attributes:
        kp: position gain Kp, 2×2 in [N/m].
        kd: damping gain Kd, 2×2 in [N·s/m].
    """

    kp: np.ndarray
    kd: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "kp", gain_matrix(self.kp, "kp"))
        object.__setattr__(self, "kd", gain_matrix(self.kd, "kd"))

    def tau_osc(self, state: ProjectedState, ref: Reference) -> np.ndarray:
        """Eq. 15 (the reference velocity is not used: this is a stabilizer)."""
        J = state.J
        e = ref.x - state.x
        return J.T.dot(self.kp.dot(e) - self.kd.dot(J.dot(state.terms.dq)))


@dataclass(frozen=True)
class InverseDynamicsLaw(Law):
    """Inverse-dynamics tracker, eq. 20, with the null-space term of eq. 22.

    Λ = (J M̄⁻¹ Jᵀ)⁻¹, F = Λ(ẍ_d + Kd ė + Kp e) + Λ(J M̄⁻¹ c̄ − J̇ q̇),
    J^T# = Λ J M̄⁻¹ P, τ_osc = Jᵀ F + (I − Jᵀ J^T#) τ0,
    τ0 = M̄ q̈0 + c̄ with q̈0 = −k0 ∇²H q̇ (+ kv (q̇0 − q̇) if ``kv`` > 0).

    Attributes:
        kp: position gain Kp, 2×2 in [1/s²].
        kd: velocity gain Kd, 2×2 in [1/s].
        secondary: joint-range objective H for τ0, or None for τ0 = 0.
        kv: optional velocity feedback [1/s] pulling q̇ toward q̇0 = −k0 ∇H (0 in the
            paper's form, which feeds only d/dt q̇0 forward).
    """

    kp: np.ndarray
    kd: np.ndarray
    secondary: JointRangeObjective | None = None
    kv: float = 0.0
    _gains: tuple[float, ...] = field(init=False, repr=False, compare=False)
    uses_inverse_inertia: ClassVar[bool] = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "kp", gain_matrix(self.kp, "kp"))
        object.__setattr__(self, "kd", gain_matrix(self.kd, "kd"))
        if self.kv < 0:
            raise ConfigError(f"secondary-task kv must be ≥ 0 [1/s], got {self.kv}")
        # Kp and Kd as Python floats (kp00, kp01, kp10, kp11, kd00, ...), for tau_osc
        object.__setattr__(
            self, "_gains", tuple(self.kp.ravel().tolist() + self.kd.ravel().tolist())
        )

    def tau_osc(self, state: ProjectedState, ref: Reference) -> np.ndarray:
        """Eq. 20 with τ0 from eq. 22.

        M̄⁻¹ is never formed. Because A = e₁ᵀM, the constrained inverse inertia
        N_c = M⁻¹ − e₁e₁ᵀ/M₁₁ satisfies A N_c = 0, N_c = P N_c P and M̄ N_c b = b for
        every b in the range of P, while M̄ is the identity on the span of A⁺ (which J
        annihilates). Hence J M̄⁻¹ Jᵀ = Jx N_c Jxᵀ, J M̄⁻¹ c̄ = Jx N_c (h + M Ṗ q̇) and
        J M̄⁻¹ P = Jx N_c, with M⁻¹ from the terms (Pinocchio's ``computeMinverse``).

        Ṗ and J̇ are not formed either. With w = P q̇, J̇ q̇ = J̇x w + Jx Ṗ q̇, and
        N_c M = I − e₁A/M₁₁ with A Ṗ q̇ = −Ȧ w (A P = 0), so the bias term is
        J M̄⁻¹ c̄ − J̇ q̇ = Jx M⁻¹ h − J̇x w + Jx e₁ (Ȧ w − h₁)/M₁₁ with
        Ȧ w = (C w)₁ + (Cᵀ w)₁ (Ṁ = C + Cᵀ). Everything past the three N-vector
        products is 2-vector arithmetic, done on Python floats: at small N a numpy call
        on a (2,) array costs more than the arithmetic.
        """
        terms = state.terms
        C, dq, Jx = terms.C, terms.dq, terms.Jx
        h = C.dot(dq)  # = terms.h, without the deferred-field lookup
        w = state.P.dot(dq)  # P q̇ (= q̇ along admissible motion)
        JM = Jx.dot(terms.Minv)  # Jx M⁻¹
        (r00, r01), (r10, r11) = JM.dot(Jx.T).tolist()  # Jx M⁻¹ Jxᵀ
        jx, jy = Jx.item(0, 0), Jx.item(1, 0)  # Jx e₁
        inv_m11 = 1.0 / terms.M.item(0, 0)
        # Λ = (Jx N_c Jxᵀ)⁻¹
        l00, l01, l10, l11 = _inverse_2x2(
            r00 - jx * jx * inv_m11,
            r01 - jx * jy * inv_m11,
            r10 - jy * jx * inv_m11,
            r11 - jy * jy * inv_m11,
        )
        k = (C.dot(w).item(0) + w.dot(C).item(0) - h.item(0)) * inv_m11  # (Ȧ w − h₁)/M₁₁
        bx, by = JM.dot(h).tolist()  # Jx M⁻¹ h
        djx, djy = terms.dJx.dot(w).tolist()  # J̇x w
        vx, vy = Jx.dot(w).tolist()  # J q̇ = Jx P q̇
        (xdx, xdy), (xx, xy) = ref.x.tolist(), terms.x.tolist()
        ex, ey = xdx - xx, xdy - xy  # e = x_d − x
        dxdx, dxdy = ref.dx.tolist()
        dex, dey = dxdx - vx, dxdy - vy  # ė = ẋ_d − J q̇
        ax, ay = ref.ddx.tolist()
        kp00, kp01, kp10, kp11, kd00, kd01, kd10, kd11 = self._gains
        # ẍ_d + Kd ė + Kp e + J M̄⁻¹ c̄ − J̇ q̇
        fx = ax + kd00 * dex + kd01 * dey + kp00 * ex + kp01 * ey + bx - djx + jx * k
        fy = ay + kd10 * dex + kd11 * dey + kp10 * ex + kp11 * ey + by - djy + jy * k
        J = state.J
        tau = J.T.dot((l00 * fx + l01 * fy, l10 * fx + l11 * fy))  # Jᵀ Λ (…)
        if self.secondary is not None:
            dq0, ddq0 = self.secondary.desired_motion(terms.q, dq)
            if self.kv > 0:
                ddq0 = ddq0 + self.kv * (dq0 - dq)
            tau0 = state.Mbar.dot(ddq0) + state.cbar
            # (I − Jᵀ J^T#) τ0 with J^T# = Λ J M̄⁻¹ P = Λ Jx N_c
            JN = JM.copy()
            JN[:, 0] -= Jx[:, 0] * inv_m11  # Jx N_c
            Lambda = np.array([[l00, l01], [l10, l11]])
            tau = tau + tau0 - J.T.dot(Lambda.dot(JN.dot(tau0)))
        return tau


def _inverse_2x2(a: float, b: float, c: float, d: float) -> tuple[float, float, float, float]:
    """Inverse of [[a, b], [c, d]] as four floats; the pseudo-inverse when it is singular."""
    det = a * d - b * c
    scale = max(abs(a), abs(d), 1e-300)
    if abs(det) < 1e-12 * scale * scale:
        (a, b), (c, d) = np.linalg.pinv(np.array([[a, b], [c, d]]), rcond=1e-10).tolist()
        return a, b, c, d
    return d / det, -b / det, -c / det, a / det
