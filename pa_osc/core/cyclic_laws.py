"""Operational-space laws for k passive coordinates and a d-dimensional point task.

The same equations as :mod:`pa_osc.core.laws` (eqs. 15 and 20, the null-space damping
and the robust Λ), written with formed matrices for any k and d
(docs/mathematics.md, "Cyclic passive coordinates"); the PA^(N-1) kernels stay where
they are. Both laws use the measured velocity v (they hold for every momentum).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pa_osc.core.cyclic_projection import CyclicProjectedState
from pa_osc.core.laws import DEFAULT_NULL_SPACE_DAMPING, DEFAULT_SIGMA0
from pa_osc.core.tasks import Reference
from pa_osc.errors import ConfigError

__all__ = ["CyclicIDLaw", "CyclicLaw", "CyclicPDLaw", "robust_inverse_sym", "task_gain"]


def task_gain(value: float | list[float] | np.ndarray, dim: int, name: str = "gain") -> np.ndarray:
    """A d×d gain from a number (k I), d numbers (diagonal) or a d×d matrix; must be PSD."""
    array = np.asarray(value, dtype=float)
    if array.ndim == 0:
        matrix = float(array) * np.eye(dim)
    elif array.shape == (dim,):
        matrix = np.diag(array)
    elif array.shape == (dim, dim):
        matrix = array.copy()
    else:
        raise ConfigError(
            f"{name} must be a number, {dim} numbers or a {dim}×{dim} matrix, got {value!r}"
        )
    if not np.all(np.isfinite(matrix)) or np.linalg.eigvalsh(0.5 * (matrix + matrix.T))[0] < 0:
        raise ConfigError(f"{name} must be finite and positive semi-definite, got {value!r}")
    matrix.setflags(write=False)
    return matrix


def _truncated_reciprocal(mu: float, mu0: float) -> float:
    """f(μ) of :mod:`pa_osc.core.task_inverse`: 1/μ at and above μ₀, (2μ₀ − μ)/μ₀² below."""
    if mu >= mu0:
        return 1.0 / mu
    return (2.0 * mu0 - max(mu, 0.0)) / (mu0 * mu0)


def robust_inverse_sym(G: np.ndarray, mu0: float) -> tuple[np.ndarray, bool]:
    """Λ = f(G) for a symmetric PSD d×d G, f as in :mod:`pa_osc.core.task_inverse`.

    f(μ) = 1/μ for μ ≥ μ₀ and (2μ₀ − μ)/μ₀² below, on each eigen-direction; G⁻¹
    itself when every eigenvalue is ≥ μ₀ (then by a Cholesky solve).

    Returns:
        (Λ, truncated).
    """
    G = 0.5 * (G + G.T)
    mu, vectors = np.linalg.eigh(G)
    if mu[0] >= mu0 and mu[0] > 0.0:
        return np.linalg.inv(G), False
    f = np.array([_truncated_reciprocal(float(m), mu0) for m in mu])
    return (vectors * f).dot(vectors.T), True


class CyclicLaw:
    """A law: projected state + reference → τ_osc (nv,) in [N·m]."""

    def tau_osc(self, state: CyclicProjectedState, ref: Reference) -> np.ndarray:
        """The desired generalized force."""
        raise NotImplementedError


@dataclass(frozen=True)
class CyclicPDLaw(CyclicLaw):
    """Eq. 15: τ_osc = Jᵀ(Kp e − Kd Jx v), e = x_d − x.

    Attributes:
        kp: d×d position gain [N/m] (a number, d numbers or a matrix).
        kd: d×d damping gain [N·s/m].
        dim: task dimension d.
    """

    kp: np.ndarray
    kd: np.ndarray
    dim: int = 3

    def __post_init__(self) -> None:
        object.__setattr__(self, "kp", task_gain(self.kp, self.dim, "kp"))
        object.__setattr__(self, "kd", task_gain(self.kd, self.dim, "kd"))

    def tau_osc(self, state: CyclicProjectedState, ref: Reference) -> np.ndarray:
        """Eq. 15 with the measured velocity."""
        e = ref.x - state.x
        return state.J.T.dot(self.kp.dot(e) - self.kd.dot(state.dx))


@dataclass(frozen=True)
class CyclicIDLaw(CyclicLaw):
    """Eq. 20 with the null-space damping: exact task dynamics ë + Kd ė + Kp e = 0.

    G = J M̄⁻¹ Jᵀ = Jx N_c Jxᵀ, Λ = f(G) (truncated below μ₀ = σ₀²/tr(PMP)),
    F = Λ(ẍ_d + Kd(ẋ_d − Jx v) + Kp e + Jx M̄⁻¹ c̄ − J̇x v),
    τ_osc = Jᵀ F + (I − Jᵀ Λ Jx N_c) τ0 with τ0 = M̄ q̈0 + c̄, q̈0 = −k_n v.

    Attributes:
        kp: d×d position gain [1/s²].
        kd: d×d velocity gain [1/s].
        dim: task dimension d.
        null_space_damping: k_n [1/s] (0: τ0 = 0, the paper's form).
        sigma0: σ₀ [m/rad] of the robust Λ (0: the plain inverse).
    """

    kp: np.ndarray
    kd: np.ndarray
    dim: int = 3
    null_space_damping: float = DEFAULT_NULL_SPACE_DAMPING
    sigma0: float = DEFAULT_SIGMA0

    def __post_init__(self) -> None:
        object.__setattr__(self, "kp", task_gain(self.kp, self.dim, "kp"))
        object.__setattr__(self, "kd", task_gain(self.kd, self.dim, "kd"))
        for name in ("null_space_damping", "sigma0"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value >= 0.0):
                raise ConfigError(f"{name} must be a finite number ≥ 0, got {value!r}")
            object.__setattr__(self, name, value)

    def mobility(self, state: CyclicProjectedState) -> tuple[np.ndarray, bool]:
        """(Λ, truncated) at ``state``: the robust inverse of G = Jx N_c Jxᵀ."""
        Jx = state.terms.Jx
        G = Jx.dot(state.Nc).dot(Jx.T)
        mu0 = 0.0
        if self.sigma0 > 0.0:
            mu0 = self.sigma0**2 / float(np.trace(state.P.dot(state.terms.M).dot(state.P)))
        return robust_inverse_sym(G, mu0)

    def tau_osc(self, state: CyclicProjectedState, ref: Reference) -> np.ndarray:
        """Eq. 20 (+ the null-space damping)."""
        terms = state.terms
        Jx, v = terms.Jx, terms.dq
        Lambda, _ = self.mobility(state)
        # M̄⁻¹ = N_c + (I − P) (M̄ = PMP + (I − P), N_c = (PMP)⁺): no solve with M̄
        cbar = state.cbar
        mbar_inv_cbar = state.Nc.dot(cbar) + cbar - state.P.dot(cbar)
        bias = Jx.dot(mbar_inv_cbar) - terms.dJx.dot(v)
        e = ref.x - state.x
        de = ref.dx - Jx.dot(v)
        F = Lambda.dot(ref.ddx + self.kd.dot(de) + self.kp.dot(e) + bias)
        tau = state.J.T.dot(F)
        if self.null_space_damping == 0.0:
            return tau
        tau0 = state.Mbar.dot(-self.null_space_damping * v) + state.cbar
        JTsharp = Lambda.dot(Jx.dot(state.Nc))  # J^T# = Λ J M̄⁻¹ P = Λ Jx N_c
        return tau + tau0 - state.J.T.dot(JTsharp.dot(tau0))
