"""Eqs. 15, 20 and 22 as printed: plain, readable, slow; the fast laws are held to them.

:class:`~pa_osc.core.laws.PDLaw` and :class:`~pa_osc.core.laws.InverseDynamicsLaw` run
kernels rearranged for speed (no M̄⁻¹, no Ṗ, 2-vectors on Python floats). The functions
here compute the same τ_osc the way docs/mathematics.md ("Laws") writes it, with
explicit inverses, from the fields of a :class:`~pa_osc.core.projection.ProjectedState`;
``tests/test_core_reference_laws.py`` compares the two at random states.
"""

from __future__ import annotations

import numpy as np

from pa_osc.core.projection import ProjectedState
from pa_osc.core.tasks import JointRangeObjective, Reference

__all__ = ["assumed_velocity_reference", "inverse_dynamics_reference", "pd_reference"]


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


def inverse_dynamics_reference(
    state: ProjectedState,
    ref: Reference,
    kp: np.ndarray,
    kd: np.ndarray,
    secondary: JointRangeObjective | None = None,
    kv: float = 0.0,
    momentum: str | float = "measured",
) -> np.ndarray:
    """Eq. 20 with the null-space term of eq. 22, through M̄⁻¹, in [N·m], (N,).

    For the velocity v the law assumes (:func:`assumed_velocity_reference`) and
    c̄_v = P h + (I − P M) A⁺ Ȧ v: Λ = (J M̄⁻¹ Jᵀ)⁻¹,
    F = Λ(ẍ_d + Kd ė + Kp e) + Λ(Jx M̄⁻¹ c̄_v − J̇x v), ė = ẋ_d − Jx v (at p1 = 0 and
    ``"zero"``: J M̄⁻¹ c̄ − J̇ q̇ and ẋ_d − J q̇ as printed),
    J^T# = Λ J M̄⁻¹ P, τ_osc = Jᵀ F + (I − Jᵀ J^T#) τ0, τ0 = M̄ q̈0 + c̄ with
    q̇0 = −k0 ∇H(q), q̈0 = −k0 ∇²H q̇ (+ kv (q̇0 − q̇)).

    Args:
        state: the projected state.
        ref: the reference x_d, ẋ_d, ẍ_d.
        kp: position gain Kp, 2×2 in [1/s²].
        kd: velocity gain Kd, 2×2 in [1/s].
        secondary: the joint-range objective H, or None for τ0 = 0.
        kv: velocity feedback toward q̇0 in [1/s] (0: the paper's form).
        momentum: the law's mode, ``"measured"``, ``"zero"`` or p1 in [kg·m²/s]; τ0
            uses the measured c̄ in every mode.
    """
    J, P, Mbar, cbar = state.J, state.P, state.Mbar, state.cbar
    Jx, dJx = state.terms.Jx, state.terms.dJx
    q, dq = state.terms.q, state.terms.dq
    v = assumed_velocity_reference(state, momentum)
    Mbar_inv = np.linalg.inv(Mbar)
    Lambda = np.linalg.inv(J @ Mbar_inv @ J.T)
    e = ref.x - state.x
    de = ref.dx - Jx @ v
    bias = Jx @ Mbar_inv @ state.bias_at(v) - dJx @ v
    F = Lambda @ (ref.ddx + kd @ de + kp @ e) + Lambda @ bias
    tau = J.T @ F
    if secondary is None:
        return tau
    n = q.shape[0]
    dq0 = -secondary.k0 * secondary.gradient(q)
    ddq0 = -secondary.k0 * secondary.hessian_diagonal(n) * dq + kv * (dq0 - dq)
    tau0 = Mbar @ ddq0 + cbar
    J_dyn_inv_T = Lambda @ J @ Mbar_inv @ P  # J^T#
    return tau + (np.eye(n) - J.T @ J_dyn_inv_T) @ tau0
