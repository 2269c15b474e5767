"""Reference formulas the library's kernels are held to (test support, not the library).

:func:`formed_projection` is the projection of docs/mathematics.md, "Cyclic passive
coordinates", with every matrix formed for any passive set S (A = S M, A⁺ = Aᵀ(AAᵀ)⁻¹,
P = I − A⁺A, ...), written independently of :func:`pa_osc.core.projection.project`.

:func:`pd_reference` and :func:`inverse_dynamics_reference` are eqs. 15, 20 and 22 as
printed: plain, readable, slow. :class:`~pa_osc.core.laws.PDLaw` and
:class:`~pa_osc.core.laws.InverseDynamicsLaw` run kernels rearranged for speed (no M̄⁻¹,
no Ṗ, 2-vectors on Python floats); these compute the same τ_osc the way
docs/mathematics.md ("Laws", "Null-space damping", "Singular passages") writes it, with
explicit inverses and an eigen-decomposition for the truncated Λ, from the fields of a
:class:`~pa_osc.core.projection.ProjectedState`; ``tests/core/test_core_reference_laws.py``
compares the two at random states.
"""

from __future__ import annotations

from collections.abc import Sequence
from types import SimpleNamespace

import numpy as np

from pa_osc.core.model import Terms
from pa_osc.core.objectives import NullSpaceObjective
from pa_osc.core.projection import ProjectedState
from pa_osc.core.tasks import Reference


def formed_projection(terms: Terms, passive: Sequence[int]) -> SimpleNamespace:
    """A, Ȧ, A⁺, P, Ṗ, M̄, c̄, J, J̇, N_c and the momenta A v at ``terms``, all formed."""
    rows = [int(i) for i in passive]
    M, C, v, Jx = np.asarray(terms.M), np.asarray(terms.C), terms.dq, terms.Jx
    n = M.shape[0]
    A = M[rows]
    Adot = (C + C.T)[rows]
    A_pinv = A.T @ np.linalg.inv(A @ A.T)
    P = np.eye(n) - A_pinv @ A
    X = A_pinv @ Adot @ P
    Pdot = -(X + X.T)
    Mbar = P @ M @ P + np.eye(n) - P
    g = A_pinv @ Adot @ v
    cbar = P @ (C @ v) + g - P @ M @ g
    Minv = np.linalg.inv(M)
    S = np.eye(n)[rows]
    Nc = Minv - S.T @ np.linalg.inv(S @ M @ S.T) @ S
    return SimpleNamespace(
        A=A,
        Adot=Adot,
        A_pinv=A_pinv,
        P=P,
        Pdot=Pdot,
        Mbar=Mbar,
        cbar=cbar,
        J=Jx @ P,
        Jdot=terms.dJx @ P + Jx @ Pdot,
        Minv=Minv,
        Nc=Nc,
        momentum=A @ v,
    )


def assumed_velocity_reference(state: ProjectedState, momentum: str | float) -> np.ndarray:
    """The velocity a law in mode ``momentum`` uses, in [rad/s], (N,).

    ``"measured"``: q̇; ``"zero"``: P q̇; a number p: P q̇ + A⁺ p
    (docs/mathematics.md, "Non-zero momentum").
    """
    dq = state.terms.dq
    if momentum == "measured":
        return np.array(dq)
    if momentum == "zero":
        return state.P @ dq
    return state.P @ dq + state.A_pinv[:, 0] * float(momentum)


def pd_reference(
    state: ProjectedState,
    ref: Reference,
    kp: np.ndarray,
    kd: np.ndarray,
    momentum: str | float = "measured",
) -> np.ndarray:
    """Eq. 15: τ_osc = Jᵀ Kp e − Jᵀ Kd Jx v with e = x_d − x, in [N·m], (N,).

    Args:
        state: the projected state.
        ref: the reference (only x_d is used).
        kp: position gain Kp, 2×2 in [N/m].
        kd: damping gain Kd, 2×2 in [N·s/m].
        momentum: the law's mode; v is :func:`assumed_velocity_reference` (at
            ``"zero"``, Jx v = J q̇ of eq. 15 as printed).
    """
    J, Jx = state.J, state.terms.Jx
    v = assumed_velocity_reference(state, momentum)
    e = ref.x - state.x
    return J.T @ kp @ e - J.T @ kd @ Jx @ v


def truncated_lambda(state: ProjectedState, sigma0: float) -> tuple[np.ndarray, float]:
    """Λ = f(J M̄⁻¹ Jᵀ) by eigen-decomposition, and μ₀ = σ₀² / tr(P M P).

    f(μ) = 1/μ for μ ≥ μ₀ and (2μ₀ − μ)/μ₀² below (σ₀ = 0: the plain inverse).

    Args:
        state: the projected state.
        sigma0: threshold on σ_min(J) in [m/rad].
    """
    P, M = state.P, state.terms.M
    G = state.J @ np.linalg.inv(state.Mbar) @ state.J.T
    if sigma0 <= 0.0:
        return np.linalg.inv(G), 0.0
    mu0 = sigma0**2 / float(np.trace(P @ M @ P))
    mu, V = np.linalg.eigh(0.5 * (G + G.T))
    f = np.where(mu >= mu0, 1.0 / np.maximum(mu, mu0), (2.0 * mu0 - np.maximum(mu, 0.0)) / mu0**2)
    if np.all(mu >= mu0):
        return np.linalg.inv(G), mu0
    return V @ np.diag(f) @ V.T, mu0


def _is_truncated(state: ProjectedState, sigma0: float) -> bool:
    """μ₂(J M̄⁻¹ Jᵀ) < μ₀ = σ₀²/tr(PMP): the robust inverse truncates Λ (never at σ₀ = 0)."""
    if sigma0 <= 0.0:
        return False
    G = state.J @ np.linalg.inv(state.Mbar) @ state.J.T
    mu0 = sigma0**2 / float(np.trace(state.P @ state.terms.M @ state.P))
    return bool(np.linalg.eigvalsh(0.5 * (G + G.T))[0] < mu0)


def _pieces(
    state: ProjectedState,
    ref: Reference,
    kp: np.ndarray,
    kd: np.ndarray,
    secondary: NullSpaceObjective | None,
    null_space_damping: float,
    momentum: str | float,
    Lambda: np.ndarray | None = None,
    null_space_form: str = "plain",
) -> tuple[np.ndarray, np.ndarray | None]:
    """f = ẍ_d + Kd ė + Kp e + Jx M̄⁻¹ c̄_v − J̇x v and τ0 (None when τ0 = 0).

    v is the velocity the law assumes (:func:`assumed_velocity_reference`) and
    c̄_v = P h + (I − P M) A⁺ Ȧ v; τ0 uses the measured c̄ in every mode. The damping
    alone (no secondary objective) is q̈0 = −k_n q̇ with ``null_space_form="plain"``;
    with ``"dissipative"``, at N ≥ 4 and when ``Lambda`` (the exact Λ) is given,
    q̈0 = −k_n q̇ − :func:`dissipative_term_reference` (the plain one without it: Λ
    truncated).
    """
    Mbar, cbar = state.Mbar, state.cbar
    Jx, dJx = state.terms.Jx, state.terms.dJx
    q, dq = state.terms.q, state.terms.dq
    v = assumed_velocity_reference(state, momentum)
    e = ref.x - state.x
    de = ref.dx - Jx @ v
    f = ref.ddx + kd @ de + kp @ e + Jx @ np.linalg.inv(Mbar) @ state.bias_at(v) - dJx @ v
    if secondary is None and null_space_damping == 0.0:
        return f, None
    n = q.shape[0]
    if secondary is None:
        dq0, ddq0 = np.zeros(n), np.zeros(n)
    else:
        dq0, ddq0 = secondary.desired_motion(q, dq)
    ddq0 = ddq0 + null_space_damping * (dq0 - dq)
    if secondary is None and null_space_form == "dissipative" and n > 3 and Lambda is not None:
        ddq0 = ddq0 - dissipative_term_reference(state, Lambda)
    return f, Mbar @ ddq0 + cbar


def dissipative_term_reference(state: ProjectedState, Lambda: np.ndarray) -> np.ndarray:
    """M̄⁻¹ Ḃ (q̇ − ½ v), v = (I − J̄ J) q̇, J̄ = M̄⁻¹ Jᵀ Λ, B = M̄ − Jᵀ Λ J: the coupling
    term of the dissipative damping (:mod:`pa_osc.core.null_space_damping`), through
    M̄⁻¹ and the projection's Ṗ and J̇, with Λ̇ = −Λ Ġ Λ."""
    P, Pdot, J, Jdot = state.P, state.Pdot, state.J, state.Jdot
    M, Mdot, dq = state.terms.M, state.terms.Mdot, state.terms.dq
    Mbar_inv = np.linalg.inv(state.Mbar)
    dMbar = Pdot @ M @ P + P @ Mdot @ P + P @ M @ Pdot - Pdot
    dG = Jdot @ Mbar_inv @ J.T + J @ Mbar_inv @ Jdot.T - J @ Mbar_inv @ dMbar @ Mbar_inv @ J.T
    dLambda = -Lambda @ dG @ Lambda
    Bdot = dMbar - Jdot.T @ Lambda @ J - J.T @ dLambda @ J - J.T @ Lambda @ Jdot
    v = dq - Mbar_inv @ J.T @ Lambda @ J @ dq
    return Mbar_inv @ Bdot @ (dq - 0.5 * v)


def inverse_dynamics_reference(
    state: ProjectedState,
    ref: Reference,
    kp: np.ndarray,
    kd: np.ndarray,
    secondary: NullSpaceObjective | None = None,
    kv: float = 0.0,
    sigma0: float = 0.0,
    momentum: str | float = "measured",
    null_space_form: str = "plain",
) -> np.ndarray:
    """Eq. 20 with the null-space term of eq. 22, through M̄⁻¹, in [N·m], (N,).

    Λ = (J M̄⁻¹ Jᵀ)⁻¹ (truncated below μ₀ when σ₀ > 0), F = Λ(ẍ_d + Kd ė + Kp e) +
    Λ(Jx M̄⁻¹ c̄_v − J̇x v), ė = ẋ_d − Jx v (v the velocity the law assumes; at p1 = 0
    and ``"zero"``: J M̄⁻¹ c̄ − J̇ q̇ and ẋ_d − J q̇ as printed), J^T# = Λ J M̄⁻¹ P,
    τ_osc = Jᵀ F + (I − Jᵀ J^T#) τ0, τ0 = M̄ q̈0 + c̄ with q̈0 = d/dt q̇0 + kv (q̇0 − q̇),
    q̇0 = −k0 ∇H(q) (0 without a secondary objective: q̈0 = −kv q̇; with
    ``null_space_form="dissipative"``, at N ≥ 4 with Λ exact, q̈0 = −kv q̇ − M̄⁻¹ Ḃ (q̇ − ½ v));
    τ0 = 0 when there is neither a secondary objective nor damping.

    Args:
        state: the projected state.
        ref: the reference x_d, ẋ_d, ẍ_d.
        kp: position gain Kp, 2×2 in [1/s²].
        kd: velocity gain Kd, 2×2 in [1/s].
        secondary: the joint-range objective H, or None (q̇0 = 0).
        kv: the null-space damping k_n in [1/s] (0: the paper's form).
        sigma0: the truncation threshold σ₀ on σ_min(J) in [m/rad] (0: plain inverse).
        momentum: the law's mode, ``"measured"``, ``"zero"`` or p1 in [kg·m²/s]
            (:func:`assumed_velocity_reference`).
        null_space_form: the law's ``"plain"`` or ``"dissipative"`` damping.
    """
    J, P, Mbar = state.J, state.P, state.Mbar
    Lambda, _ = truncated_lambda(state, sigma0)
    exact = None if _is_truncated(state, sigma0) else Lambda
    f, tau0 = _pieces(state, ref, kp, kd, secondary, kv, momentum, exact, null_space_form)
    tau = J.T @ Lambda @ f
    if tau0 is None:
        return tau
    J_dyn_inv_T = Lambda @ J @ np.linalg.inv(Mbar) @ P  # J^T#
    return tau + (np.eye(state.n) - J.T @ J_dyn_inv_T) @ tau0
