"""Operational-space laws (paper §III-A): projected state + reference → τ_osc.

A law knows nothing about the QP; :mod:`pa_osc.core.controller` chains
terms → projection → law → QP → u. One law family for any passive set and task
dimension d (2-D or 3-D points): for a PA^(N-1) arm (S = e₁ᵀ, d = 2) the laws run their
fast kernels on the step's plain arrays; for any other robot the same equations with
formed matrices (docs/mathematics.md, "Laws" and "Cyclic passive coordinates"). The
tests hold the kernels to eqs. 15, 20 and 22 as printed.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import ClassVar, Literal

import numpy as np

from pa_osc.core.momentum import MomentumMode, assumed_velocity, check_momentum_mode
from pa_osc.core.null_space_damping import dissipative_damping, formed_dissipative_damping
from pa_osc.core.objectives import NullSpaceObjective
from pa_osc.core.projection import ProjectedState
from pa_osc.core.step_work import StepArrays
from pa_osc.core.task_inverse import (
    eigenvalue_threshold,
    inverse_2x2,
    robust_inverse,
    robust_inverse_sym,
)
from pa_osc.core.tasks import Reference
from pa_osc.errors import ConfigError

__all__ = [
    "DEFAULT_NULL_SPACE_DAMPING",
    "DEFAULT_SIGMA0",
    "NULL_SPACE_FORMS",
    "InverseDynamicsLaw",
    "Law",
    "NullSpaceForm",
    "PDLaw",
    "check_null_space_form",
    "gain_matrix",
    "inverse_dynamics_bound",
]

DEFAULT_NULL_SPACE_DAMPING = 20.0
"""Default gain k_n of the null-space damping q̈0 = … + k_n (q̇0 − q̇), in [1/s].

The task dynamics do not see it; 0 gives the paper's form. Chosen on the random
campaign: docs/mathematics.md, "Null-space damping", has the table.
"""

NullSpaceForm = Literal["plain", "dissipative"]
"""The null-space damping without a secondary objective: ``"plain"``, q̈0 = −k_n q̇
(the default), or ``"dissipative"``, q̈0 = −k_n q̇ − M̄⁻¹ Ḃ (q̇ − ½ N q̇)."""

NULL_SPACE_FORMS: tuple[NullSpaceForm, ...] = ("plain", "dissipative")
"""The values of ``null_space_form``, the default first. Why plain is the default:
docs/mathematics.md, "Null-space damping"."""

DEFAULT_SIGMA0 = 1e-2
"""Default threshold σ₀ on σ_min(J) in [m/rad] below which Λ is truncated.

The paper's cases state σ₀ = 0. Why this value, and the bound on ‖τ_osc‖ it gives:
docs/mathematics.md, "Singular passages".
"""


def gain_matrix(
    value: float | list[float] | np.ndarray, name: str = "gain", dim: int = 2
) -> np.ndarray:
    """A d×d gain from a scalar (k I), d numbers (diag) or a d×d matrix; must be PSD."""
    array = np.asarray(value, dtype=float)
    if array.ndim == 0:
        matrix = float(array) * np.eye(dim)
    elif array.shape == (dim,):
        matrix = np.diag(array)
    elif array.shape == (dim, dim):
        matrix = array.copy()
    else:
        count = "two" if dim == 2 else str(dim)
        raise ConfigError(
            f"{name} must be a number, {count} numbers or a {dim}×{dim} matrix, got {value!r}"
        )
    if not np.all(np.isfinite(matrix)) or np.min(np.linalg.eigvalsh(0.5 * (matrix + matrix.T))) < 0:
        raise ConfigError(f"{name} must be finite and positive semi-definite, got {value!r}")
    matrix.flags.writeable = False
    return matrix


class Law(ABC):
    """An operational-space law: projected state + reference → τ_osc (N,) in [N·m].

    Subclasses define :meth:`tau_osc`; a law may also override :meth:`tau_osc_arrays`,
    which the control step of a PA^(N-1) arm calls, to work on the step's plain arrays
    without building the value objects (it must return the same τ_osc).

    Attributes:
        uses_inverse_inertia: the law reads M⁻¹ at every step, so the control step has
            Pinocchio compute it in its pass (``computeMinverse``).
    """

    uses_inverse_inertia: ClassVar[bool] = False

    @property
    def float_kernel(self) -> str | None:
        """The PA² float step (:mod:`~pa_osc.core.pa2_kernel`) that computes this law's
        τ_osc, ``"pd"`` or ``"id"``, or None (the default: the law's own methods run)."""
        return None

    @abstractmethod
    def tau_osc(self, state: ProjectedState, ref: Reference) -> np.ndarray:
        """The desired generalized force."""

    def tau_osc_arrays(self, arrays: StepArrays, ref: Reference) -> np.ndarray:
        """τ_osc from the control step's arrays; by default :meth:`tau_osc` on their state."""
        return self.tau_osc(arrays.state(), ref)


@dataclass(frozen=True)
class PDLaw(Law):
    """PD stabilizer, eq. 15: τ_osc = Jᵀ Kp e − Jᵀ Kd Jx v, with e = x_d − x.

    v is the velocity the law assumes (:mod:`pa_osc.core.momentum`): q̇ itself by
    default, so it damps the true tip velocity; P q̇ (the paper's J q̇) with
    ``momentum="zero"``.

    Attributes:
        kp: position gain Kp, d×d in [N/m] (a number, d numbers or a matrix).
        kd: damping gain Kd, d×d in [N·s/m].
        momentum: ``"measured"`` (p1 = A q̇ each step), ``"zero"`` (the paper's p1 = 0)
            or a given p1 in [kg·m²/s]; robots other than a PA^(N-1) arm take
            ``"measured"`` only.
        dim: task dimension d (2 or 3).
    """

    kp: np.ndarray
    kd: np.ndarray
    momentum: MomentumMode = "measured"
    dim: int = 2
    _gains: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "kp", gain_matrix(self.kp, "kp", self.dim))
        object.__setattr__(self, "kd", gain_matrix(self.kd, "kd", self.dim))
        object.__setattr__(self, "momentum", check_momentum_mode(self.momentum))
        object.__setattr__(self, "_gains", _float_gains(self.kp, self.kd))

    @property
    def float_kernel(self) -> str | None:
        """``"pd"`` with measured momentum and eq. 15 as written here (a subclass that
        overrides the step's formulas runs its own), else None."""
        if self.momentum == "measured" and _own_formulas(self, PDLaw):
            return "pd"
        return None

    def tau_osc(self, state: ProjectedState, ref: Reference) -> np.ndarray:
        """Eq. 15 (the reference velocity is not used: this is a stabilizer)."""
        if _arm_kernel(state, self.dim):
            return self.tau_osc_arrays(StepArrays.of_state(state, minverse=False), ref)
        _measured_only(self.momentum)
        e = ref.x - state.x
        return state.J.T.dot(self.kp.dot(e) - self.kd.dot(state.dx))

    def tau_osc_arrays(self, arrays: StepArrays, ref: Reference) -> np.ndarray:
        """Eq. 15 on the step's arrays: the 2-vectors on Python floats (at small N a numpy
        call on a (2,) array costs more than its arithmetic)."""
        J = arrays.J
        w = assumed_velocity(self.momentum, arrays.dq, arrays.P, arrays.M)
        vx, vy = arrays.Jx.dot(w).tolist()  # Jx v
        xdx, xdy = ref.x.tolist()
        ex, ey = xdx - arrays.xx, xdy - arrays.xy  # e = x_d − x
        kp00, kp01, kp10, kp11, kd00, kd01, kd10, kd11 = self._gains
        fx = kp00 * ex + kp01 * ey - (kd00 * vx + kd01 * vy)
        fy = kp10 * ex + kp11 * ey - (kd10 * vx + kd11 * vy)
        return J.T.dot((fx, fy))  # Jᵀ (Kp e − Kd Jx v)


@dataclass(frozen=True)
class InverseDynamicsLaw(Law):
    """Inverse-dynamics tracker, eq. 20, with the null-space term of eq. 22.

    Λ = f(J M̄⁻¹ Jᵀ) (the inverse, truncated below μ₀ = σ₀²/tr(PMP):
    :func:`~pa_osc.core.task_inverse.robust_inverse`), F = Λ(ẍ_d + Kd ė + Kp e) +
    Λ(Jx M̄⁻¹ c̄ − J̇x v), ė = ẋ_d − Jx v, J^T# = Λ J M̄⁻¹ P,
    τ_osc = Jᵀ F + (I − Jᵀ J^T#) τ0, τ0 = M̄ q̈0 + c̄ with q̈0 = d/dt q̇0 + k_n (q̇0 − q̇),
    q̇0 = −k0 ∇H (the secondary objective's) or 0 without one. With k_n = 0 and no
    secondary objective τ0 = 0, and with σ₀ = 0 Λ = (J M̄⁻¹ Jᵀ)⁻¹: the paper's form
    (docs/mathematics.md, "Null-space damping" and "Singular passages").

    At N = 3 the damping alone (no secondary objective) is skipped where Λ is not
    truncated: there P(I − Jᵀ J^T#) = 0, so it would only add a vector along Aᵀ that
    the QP ignores.

    v is the velocity the law assumes (:mod:`pa_osc.core.momentum`) and c̄ takes Ȧ v:
    with the default ``momentum="measured"``, v = q̇ and the law holds for every p1;
    with ``"zero"`` it is the paper's law (v = P q̇), exact only at p1 = 0
    (docs/mathematics.md, "Non-zero momentum"). τ0 uses the measured c̄ in every mode.

    For robots other than a PA^(N-1) arm (any passive set, d = 2 or 3) the same law
    with formed matrices: G = J M̄⁻¹ Jᵀ = Jx N_c Jxᵀ, Λ = f(G) (truncated below μ₀),
    F = Λ(ẍ_d + Kd(ẋ_d − Jx v) + Kp e + Jx M̄⁻¹ c̄ − J̇x v), τ_osc = Jᵀ F +
    (I − Jᵀ Λ Jx N_c) τ0 with τ0 = M̄ q̈0 + c̄, q̈0 = −k_n v (measured momentum, no
    secondary objective).

    Attributes:
        kp: position gain Kp, d×d in [1/s²].
        kd: velocity gain Kd, d×d in [1/s].
        secondary: the objective H for τ0 (joint range, eq. 23, or any
            :class:`~pa_osc.core.objectives.NullSpaceObjective`), or None (q̇0 = 0).
        null_space_damping: k_n in [1/s]; None: :data:`DEFAULT_NULL_SPACE_DAMPING`;
            0: the paper's form.
        null_space_form: the damping without a secondary objective: ``"plain"``
            (default), q̈0 = −k_n q̇, or ``"dissipative"``, q̈0 = −k_n q̇ − M̄⁻¹ Ḃ (q̇ − ½ N q̇)
            of :mod:`~pa_osc.core.null_space_damping` where a self-motion exists and Λ is
            exact (elsewhere the plain one).
        sigma0: σ₀ in [m/rad], the σ_min(J) below which Λ is truncated (0: never).
        momentum: ``"measured"`` (p1 = A q̇ each step), ``"zero"`` (the paper's p1 = 0)
            or a given p1 in [kg·m²/s]; robots other than a PA^(N-1) arm take
            ``"measured"`` only.
        dim: task dimension d (2 or 3).
    """

    kp: np.ndarray
    kd: np.ndarray
    secondary: NullSpaceObjective | None = None
    null_space_damping: float | None = None
    sigma0: float = DEFAULT_SIGMA0
    momentum: MomentumMode = "measured"
    dim: int = 2
    null_space_form: NullSpaceForm = "plain"
    _gains: tuple[float, ...] = field(init=False, repr=False, compare=False)
    _damping: float = field(init=False, repr=False, compare=False)
    _sigma0_sq: float = field(init=False, repr=False, compare=False)
    uses_inverse_inertia: ClassVar[bool] = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "kp", gain_matrix(self.kp, "kp", self.dim))
        object.__setattr__(self, "kd", gain_matrix(self.kd, "kd", self.dim))
        object.__setattr__(self, "_damping", self._resolve_damping())
        sigma0 = float(self.sigma0)
        if not (math.isfinite(sigma0) and sigma0 >= 0.0):
            raise ConfigError(
                f"sigma0 must be a finite number ≥ 0 [m/rad], got {self.sigma0!r}; give 0 "
                f"for the plain inverse of eq. 20 or e.g. {DEFAULT_SIGMA0}"
            )
        object.__setattr__(self, "sigma0", sigma0)
        object.__setattr__(self, "_sigma0_sq", sigma0 * sigma0)
        object.__setattr__(self, "momentum", check_momentum_mode(self.momentum))
        check_null_space_form(self.null_space_form)
        # Kp and Kd as Python floats (kp00, kp01, kp10, kp11, kd00, ...), for the kernel
        object.__setattr__(self, "_gains", _float_gains(self.kp, self.kd))

    def _resolve_damping(self) -> float:
        """k_n from ``null_space_damping``, checked."""
        value = self.null_space_damping
        if value is None:
            return DEFAULT_NULL_SPACE_DAMPING
        if not (math.isfinite(value) and value >= 0.0):
            raise ConfigError(
                f"null_space_damping must be a finite number ≥ 0 [1/s], got {value!r}; give 0 "
                f"for the paper's form or e.g. {DEFAULT_NULL_SPACE_DAMPING}"
            )
        return float(value)

    @property
    def float_kernel(self) -> str | None:
        """``"id"`` with measured momentum, no secondary objective and eq. 20 as written
        here (a subclass that overrides the step's formulas runs its own), else None."""
        if (
            self.momentum == "measured"
            and self.secondary is None
            and _own_formulas(self, InverseDynamicsLaw)
        ):
            return "id"
        return None

    @property
    def damping(self) -> float:
        """The null-space damping gain k_n in use, in [1/s]."""
        return self._damping

    def tau_osc(self, state: ProjectedState, ref: Reference) -> np.ndarray:
        """Eq. 20 with τ0 from eq. 22: :meth:`tau_osc_arrays` on the state's arrays.

        M⁻¹ is the terms' (:attr:`Terms.Minv <pa_osc.core.model.Terms.Minv>`).
        """
        if not _arm_kernel(state, self.dim):
            return self._formed(state, ref)
        arrays = StepArrays.of_state(state, minverse=True)
        tau, (JM, h), Lambda, truncated = self._task_force(arrays, ref)
        if self._skips_null_space(state.terms.q.shape[0], truncated):
            return tau
        return self._null_space(tau, arrays, JM, h, Lambda, truncated)

    def _formed(self, state: ProjectedState, ref: Reference) -> np.ndarray:
        """Eq. 20 (+ the null-space damping) with formed matrices, for any passive set."""
        _measured_only(self.momentum)
        if self.secondary is not None:
            raise ConfigError(
                "a secondary objective (eq. 22) needs a PA^(N-1) arm; drop it for this robot"
            )
        terms = state.terms
        Jx, v = terms.Jx, terms.dq
        Lambda, truncated = self.mobility(state)
        # M̄⁻¹ = N_c + (I − P) (M̄ = PMP + (I − P), N_c = (PMP)⁺): no solve with M̄
        cbar = state.cbar
        mbar_inv_cbar = state.Nc.dot(cbar) + cbar - state.P.dot(cbar)
        bias = Jx.dot(mbar_inv_cbar) - terms.dJx.dot(v)
        e = ref.x - state.x
        de = ref.dx - Jx.dot(v)
        F = Lambda.dot(ref.ddx + self.kd.dot(de) + self.kp.dot(e) + bias)
        tau = state.J.T.dot(F)
        if self._damping == 0.0:
            return tau
        self_motion = v.shape[0] - state.A.shape[0] - Jx.shape[0]  # dim of N's range
        if truncated or self_motion <= 0 or self.null_space_form == "plain":
            ddq0 = -self._damping * v
        else:
            ddq0 = formed_dissipative_damping(state, Lambda, self._damping)
        tau0 = state.Mbar.dot(ddq0) + state.cbar
        JTsharp = Lambda.dot(Jx.dot(state.Nc))  # J^T# = Λ J M̄⁻¹ P = Λ Jx N_c
        return tau + tau0 - state.J.T.dot(JTsharp.dot(tau0))

    def mobility(self, state: ProjectedState) -> tuple[np.ndarray, bool]:
        """(Λ, truncated) at ``state``: the robust inverse of G = Jx N_c Jxᵀ, formed."""
        Jx = state.terms.Jx
        G = Jx.dot(state.Nc).dot(Jx.T)
        mu0 = 0.0
        if self.sigma0 > 0.0:
            mu0 = self._sigma0_sq / float(np.trace(state.P.dot(state.terms.M).dot(state.P)))
        return robust_inverse_sym(G, mu0)

    def tau_osc_arrays(self, arrays: StepArrays, ref: Reference) -> np.ndarray:
        """Eq. 20 (+ eq. 22) on the step's arrays, with the M⁻¹ of the step's pass."""
        tau, (JM, h), Lambda, truncated = self._task_force(arrays, ref)
        if self.secondary is None and (
            self._damping == 0.0 or (not truncated and arrays.q.shape[0] == 3)
        ):
            return tau  # _skips_null_space, inline
        return self._null_space(tau, arrays, JM, h, Lambda, truncated)

    def _skips_null_space(self, n: int, truncated: bool) -> bool:
        """τ0 = 0 (no secondary objective, no damping), or damping alone at N = 3 where
        the exact Λ makes P(I − Jᵀ J^T#) = 0."""
        if self.secondary is not None:
            return False
        return self._damping == 0.0 or (n == 3 and not truncated)

    def mu0(self, M: np.ndarray) -> float:
        """The eigenvalue threshold μ₀ = σ₀²/tr(PMP) at inertia ``M`` [kg·m²] (0 if σ₀ = 0)."""
        return eigenvalue_threshold(self.sigma0, M)

    def tau_bound(self, state: ProjectedState, ref: Reference) -> float:
        """An upper bound on ‖τ_osc‖ [N·m] at ``state``, finite for every finite state if σ₀ > 0.

        ‖τ_osc‖ ≤ ‖J‖ (2/μ₀) (‖f‖ + ‖J M̄⁻¹ P τ0‖) + ‖τ0‖, with f = ẍ_d + Kd ė + Kp e +
        J M̄⁻¹ c̄ − J̇ q̇ and ‖Λ‖ ≤ 2/μ₀ = 2 tr(PMP)/σ₀² (docs/mathematics.md, "Singular
        passages"). Computed through M̄⁻¹ (slow: for diagnostics and tests).
        """
        return inverse_dynamics_bound(
            state,
            ref,
            self.kp,
            self.kd,
            self.secondary,
            self._applied_damping(state),
            self.sigma0,
            self.momentum,
            self.null_space_form,
        )

    def _applied_damping(self, state: ProjectedState) -> float:
        """k_n as the kernel applies it at ``state`` (0 where :meth:`_skips_null_space`)."""
        if self.secondary is None and state.terms.q.shape[0] == 3:
            # the kernel's N = 3 rule: damping alone only where Λ is truncated
            _, _, _, truncated = self._task_force(
                StepArrays.of_state(state, minverse=True), _ZERO_REF
            )
            return self._damping if truncated else 0.0
        return self._damping

    def _task_force(
        self, arrays: StepArrays, ref: Reference
    ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray], tuple[float, float, float, float], bool]:
        """Jᵀ F of eq. 20 (τ0 = 0), (Jx M⁻¹, h = C q̇) and Λ for the null-space term, and
        whether the robust inverse truncated Λ.

        M̄⁻¹ is never formed. Because A = e₁ᵀM, the constrained inverse inertia
        N_c = M⁻¹ − e₁e₁ᵀ/M₁₁ satisfies A N_c = 0, N_c = P N_c P and M̄ N_c b = b for
        every b in the range of P, while M̄ is the identity on the span of A⁺ (which J
        annihilates). Hence J M̄⁻¹ Jᵀ = Jx N_c Jxᵀ, J M̄⁻¹ c̄ = Jx N_c (h + M Ṗ q̇) and
        J M̄⁻¹ P = Jx N_c.

        Ṗ and J̇ are not formed either. With c̄ = P h + (I − P M) A⁺ Ȧ w and
        N_c M = I − e₁A/M₁₁, the bias term is
        Jx M̄⁻¹ c̄ − J̇x w = Jx M⁻¹ h − J̇x w + Jx e₁ (Ȧ w − h₁)/M₁₁ for the velocity w the
        law assumes (q̇ measured, P q̇ at the paper's p1 = 0, where it is J M̄⁻¹ c̄ − J̇ q̇), with
        Ȧ w = (C w)₁ + (Cᵀ w)₁ (Ṁ = C + Cᵀ). Everything past the N-vector products is
        2-vector arithmetic, done on Python floats: at small N a numpy call on a (2,)
        array costs more than the arithmetic.
        """
        C, dq, Jx = arrays.C, arrays.dq, arrays.Jx
        h = C.dot(dq)
        w = assumed_velocity(self.momentum, dq, arrays.P, arrays.M)  # q̇, P q̇ or P q̇ + A⁺p
        Minv = arrays.Minv
        if Minv is None:  # a caller that did not ask the pass for M⁻¹
            Minv = arrays.terms().Minv
        JM = Jx.dot(Minv)  # Jx M⁻¹
        (r00, r01), (r10, r11) = JM.dot(Jx.T).tolist()  # Jx M⁻¹ Jxᵀ
        jx, jy = Jx.item(0, 0), Jx.item(1, 0)  # Jx e₁
        inv_m11 = 1.0 / arrays.M.item(0, 0)
        # G = Jx N_c Jxᵀ; Λ = G⁻¹ where μ₂(G) ≥ μ₀, else the truncated inverse
        g00 = r00 - jx * jx * inv_m11
        g01 = r01 - jx * jy * inv_m11
        g10 = r10 - jy * jx * inv_m11
        g11 = r11 - jy * jy * inv_m11
        truncated, mu0 = False, 0.0
        if self.sigma0 > 0.0:
            # μ₂ ≥ μ₀ ⟺ det ≥ μ₀ μ₁ (μ₂ = det/μ₁)
            mu1 = 0.5 * (g00 + g11) + math.hypot(0.5 * (g00 - g11), 0.5 * (g01 + g10))
            # μ₀ = σ₀²/tr(PMP), with tr(PMP) = tr(PM) = Σᵢⱼ Pᵢⱼ Mᵢⱼ (P² = P, M = Mᵀ)
            mu0 = self._sigma0_sq / float(np.vdot(arrays.P, arrays.M))
            truncated = not g00 * g11 - g01 * g10 >= mu0 * mu1
        if truncated:
            l00, l01, l11, _ = robust_inverse(g00, 0.5 * (g01 + g10), g11, mu0)
            Lambda = (l00, l01, l01, l11)
        else:
            Lambda = inverse_2x2(g00, g01, g10, g11)
        l00, l01, l10, l11 = Lambda
        # (Ȧ w − h₁)/M₁₁ with Ȧ w = (C w)₁ + (Cᵀ w)₁; for w = q̇ (C w)₁ is h₁
        cw = 0.0 if w is dq else C[0].dot(w).item() - h.item(0)
        k = (cw + C[:, 0].dot(w).item()) * inv_m11
        bx, by = JM.dot(h).tolist()  # Jx M⁻¹ h
        djx, djy = arrays.dJx.dot(w).tolist()  # J̇x w
        vx, vy = Jx.dot(w).tolist()  # ẋ = Jx w
        xdx, xdy = ref.x.tolist()
        ex, ey = xdx - arrays.xx, xdy - arrays.xy  # e = x_d − x
        dxdx, dxdy = ref.dx.tolist()
        dex, dey = dxdx - vx, dxdy - vy  # ė = ẋ_d − Jx w
        ax, ay = ref.ddx.tolist()
        kp00, kp01, kp10, kp11, kd00, kd01, kd10, kd11 = self._gains
        # ẍ_d + Kd ė + Kp e + Jx M̄⁻¹ c̄ − J̇x w
        fx = ax + kd00 * dex + kd01 * dey + kp00 * ex + kp01 * ey + bx - djx + jx * k
        fy = ay + kd10 * dex + kd11 * dey + kp10 * ex + kp11 * ey + by - djy + jy * k
        tau = arrays.J.T.dot((l00 * fx + l01 * fy, l10 * fx + l11 * fy))  # Jᵀ Λ (…)
        return tau, (JM, h), Lambda, truncated

    def _null_space(
        self,
        tau: np.ndarray,
        arrays: StepArrays,
        JM: np.ndarray,
        h: np.ndarray,
        Lambda: tuple[float, float, float, float],
        truncated: bool = False,
    ) -> np.ndarray:
        """τ + (I − Jᵀ J^T#) τ0 with τ0 = M̄ q̈0 + c̄ and J^T# = Λ J M̄⁻¹ P = Λ Jx N_c.

        q̈0 = d/dt q̇0 + k_n (q̇0 − q̇): the secondary objective's q̇0 (eq. 22); without
        one, the plain q̈0 = −k_n q̇, or with ``null_space_form="dissipative"``
        q̈0 = −k_n q̇ − M̄⁻¹ Ḃ (q̇ − ½ N q̇) of
        :func:`~pa_osc.core.null_space_damping.dissipative_damping` (N ≥ 4, Λ exact; the
        plain −k_n q̇ where Λ is truncated or at N = 3).
        M̄, c̄ and P are never used as matrices. With a = Aᵀ (M's first row, = M e₁),
        s = Ȧ q̇ = h₁ + (Cᵀ q̇)₁ (the measured velocity, every momentum mode; Ṁ = C + Cᵀ)
        and σ = (a·q̈0 + s)/‖a‖²: M̄ q̈0 + c̄ = P (M (P q̈0 − A⁺s) + h) + (I − P) q̈0 + A⁺s
        = ι + a (σ − a·ι/‖a‖²) with ι = M q̈0 − σ M a + h, since P q̈0 − A⁺s = q̈0 − σ a.
        Jx N_c annihilates a (N_c M e₁ = 0), so J^T# τ0 = Λ Jx N_c ι, and
        Jx N_c ι = Jx M⁻¹ ι − Jx e₁ ι₁/M₁₁: matrix-vector products and 2-vector floats.
        """
        dq, M = arrays.dq, arrays.M
        k_n = self._damping
        if self.secondary is not None:
            dq0, ddq0 = self.secondary.desired_motion(arrays.q, dq)
            if k_n > 0:
                ddq0 = ddq0 + k_n * (dq0 - dq)
        elif truncated or dq.shape[0] == 3 or self.null_space_form == "plain":
            ddq0 = dq * -k_n  # q̇0 = 0: damp the self-motion
        else:  # q̇0 = 0: the self-motion's energy decays at 2 k_n, whatever the task does
            ddq0 = dissipative_damping(arrays, Lambda, k_n)
        a = M[0]
        a_sq = a.dot(a).item()
        s = h.item(0) + arrays.C[:, 0].dot(dq).item()  # Ȧ q̇ = (C q̇)₁ + (Cᵀ q̇)₁
        sigma = (a.dot(ddq0).item() + s) / a_sq
        inner = M.dot(ddq0)
        inner -= M.dot(a) * sigma
        inner += h  # ι = M (P q̈0 − A⁺s) + h
        tau0 = a * (sigma - a.dot(inner).item() / a_sq)
        tau0 += inner  # M̄ q̈0 + c̄
        bx, by = JM.dot(inner).tolist()
        first = inner.item(0) / M.item(0, 0)
        jx, jy = bx - arrays.Jx.item(0, 0) * first, by - arrays.Jx.item(1, 0) * first
        l00, l01, l10, l11 = Lambda
        tau0 -= arrays.J.T.dot((l00 * jx + l01 * jy, l10 * jx + l11 * jy))  # (I − Jᵀ J^T#) τ0
        tau0 += tau
        return tau0


def check_null_space_form(form: object) -> NullSpaceForm:
    """``form`` if it is one of :data:`NULL_SPACE_FORMS`, else a ConfigError naming them."""
    if form not in NULL_SPACE_FORMS:
        raise ConfigError(
            f"null_space_form must be 'plain' or 'dissipative', got {form!r}; give 'plain' "
            "(the default, q̈0 = −k_n q̇) or 'dissipative' (the self-motion's energy decays "
            'at 2 k_n; docs/mathematics.md, "Null-space damping")'
        )
    return form


def _float_gains(kp: np.ndarray, kd: np.ndarray) -> tuple[float, ...]:
    """Kp and Kd of a 2-D task as Python floats (kp00, kp01, kp10, kp11, kd00, ...), else ()."""
    if kp.shape != (2, 2):
        return ()
    return tuple(kp.ravel().tolist() + kd.ravel().tolist())


def _own_formulas(law: Law, owner: type[Law]) -> bool:
    """``law`` computes τ_osc with ``owner``'s methods (its class overrides neither)."""
    kind = type(law)
    return kind.tau_osc is owner.tau_osc and kind.tau_osc_arrays is owner.tau_osc_arrays


def _arm_kernel(state: ProjectedState, dim: int) -> bool:
    """The state is a PA^(N-1) arm's (S = e₁ᵀ) with a 2-D task: the float kernels apply."""
    if state.x.shape[0] != dim:
        raise ConfigError(
            f"the law is for a {dim}-D task but the robot's task is {state.x.shape[0]}-D; "
            f"give the law dim={state.x.shape[0]}"
        )
    return dim == 2 and state.passive == (0,)


def _measured_only(momentum: MomentumMode) -> None:
    if momentum != "measured":
        raise ConfigError(
            f"momentum={momentum!r} needs a PA^(N-1) arm; give momentum='measured' for this robot"
        )


_ZERO_REF = Reference(np.zeros(2), np.zeros(2), np.zeros(2))


def _assumed_velocity(state: ProjectedState, momentum: MomentumMode) -> np.ndarray:
    """The velocity a law in mode ``momentum`` uses, formed: q̇, P q̇ or P q̇ + A⁺ p."""
    dq = state.terms.dq
    if momentum == "measured":
        return np.array(dq)
    if momentum == "zero":
        return state.P @ dq
    return state.P @ dq + state.A_pinv[:, 0] * float(momentum)


def inverse_dynamics_bound(
    state: ProjectedState,
    ref: Reference,
    kp: np.ndarray,
    kd: np.ndarray,
    secondary: NullSpaceObjective | None,
    kv: float,
    sigma0: float,
    momentum: MomentumMode = "measured",
    null_space_form: NullSpaceForm = "plain",
) -> float:
    """The bound ‖J‖ (2/μ₀) (‖f‖ + ‖J M̄⁻¹ P τ0‖) + ‖τ0‖ on ‖τ_osc‖ of eq. 20, in [N·m].

    f = ẍ_d + Kd ė + Kp e + Jx M̄⁻¹ c̄_v − J̇x v (v the velocity the law assumes,
    c̄_v = P h + (I − P M) A⁺ Ȧ v), τ0 = M̄ q̈0 + c̄ with q̈0 = d/dt q̇0 + kv (q̇0 − q̇)
    (none without a secondary objective and damping; with ``null_space_form=
    "dissipative"`` the damping of
    :func:`~pa_osc.core.null_space_damping.formed_dissipative_damping` where the law uses
    it: no secondary objective, a self-motion, Λ exact), μ₀ = σ₀²/tr(PMP). It holds because
    ‖Λ‖ ≤ 2/μ₀ for the truncated inverse (docs/mathematics.md, "Singular passages");
    infinite when σ₀ = 0. Formed through M̄⁻¹: for diagnostics and tests.
    """
    if sigma0 <= 0.0:
        return float("inf")
    P, M, Mbar = state.P, state.terms.M, state.Mbar
    mu0 = sigma0**2 / float(np.trace(P @ M @ P))
    Jx, dJx = state.terms.Jx, state.terms.dJx
    q, dq = state.terms.q, state.terms.dq
    v = _assumed_velocity(state, momentum)
    Mbar_inv = np.linalg.inv(Mbar)
    f = ref.ddx + kd @ (ref.dx - Jx @ v) + kp @ (ref.x - state.x)
    f = f + Jx @ Mbar_inv @ state.bias_at(v) - dJx @ v
    null = free = 0.0
    if secondary is not None or kv != 0.0:
        if secondary is None:
            dq0, ddq0 = np.zeros(q.shape[0]), np.zeros(q.shape[0])
        else:
            dq0, ddq0 = secondary.desired_motion(q, dq)
        ddq0 = ddq0 + kv * (dq0 - dq)
        self_motion = dq.shape[0] - state.k - Jx.shape[0]
        if secondary is None and null_space_form == "dissipative" and self_motion > 0:
            G = state.J @ Mbar_inv @ state.J.T
            if np.linalg.eigvalsh(0.5 * (G + G.T))[0] >= mu0:  # Λ exact: the law's damping
                ddq0 = formed_dissipative_damping(state, np.linalg.inv(G), kv)
        tau0 = Mbar @ ddq0 + state.cbar
        null = float(np.linalg.norm(state.J @ Mbar_inv @ P @ tau0))
        free = float(np.linalg.norm(tau0))
    norm_J = float(np.linalg.norm(state.J, 2))
    return norm_J * (2.0 / mu0) * (float(np.linalg.norm(f)) + null) + free
