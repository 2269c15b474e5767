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

__all__ = ["inverse_dynamics_reference", "pd_reference"]


def pd_reference(
    state: ProjectedState, ref: Reference, kp: np.ndarray, kd: np.ndarray
) -> np.ndarray:
    """Eq. 15: τ_osc = Jᵀ Kp e − Jᵀ Kd J q̇ with e = x_d − x, in [N·m], (N,).

    Args:
        state: the projected state.
        ref: the reference (only x_d is used).
        kp: position gain Kp, 2×2 in [N/m].
        kd: damping gain Kd, 2×2 in [N·s/m].
    """
    J, dq = state.J, state.terms.dq
    e = ref.x - state.x
    return J.T @ kp @ e - J.T @ kd @ J @ dq


def inverse_dynamics_reference(
    state: ProjectedState,
    ref: Reference,
    kp: np.ndarray,
    kd: np.ndarray,
    secondary: JointRangeObjective | None = None,
    kv: float = 0.0,
) -> np.ndarray:
    """Eq. 20 with the null-space term of eq. 22, through M̄⁻¹, in [N·m], (N,).

    Λ = (J M̄⁻¹ Jᵀ)⁻¹, F = Λ(ẍ_d + Kd ė + Kp e) + Λ(J M̄⁻¹ c̄ − J̇ q̇), ė = ẋ_d − J q̇,
    J^T# = Λ J M̄⁻¹ P, τ_osc = Jᵀ F + (I − Jᵀ J^T#) τ0, τ0 = M̄ q̈0 + c̄ with
    q̇0 = −k0 ∇H(q), q̈0 = −k0 ∇²H q̇ (+ kv (q̇0 − q̇)).

    Args:
        state: the projected state.
        ref: the reference x_d, ẋ_d, ẍ_d.
        kp: position gain Kp, 2×2 in [1/s²].
        kd: velocity gain Kd, 2×2 in [1/s].
        secondary: the joint-range objective H, or None for τ0 = 0.
        kv: velocity feedback toward q̇0 in [1/s] (0: the paper's form).
    """
    J, Jdot, P, Mbar, cbar = state.J, state.Jdot, state.P, state.Mbar, state.cbar
    q, dq = state.terms.q, state.terms.dq
    Mbar_inv = np.linalg.inv(Mbar)
    Lambda = np.linalg.inv(J @ Mbar_inv @ J.T)
    e = ref.x - state.x
    de = ref.dx - J @ dq
    F = Lambda @ (ref.ddx + kd @ de + kp @ e) + Lambda @ (J @ Mbar_inv @ cbar - Jdot @ dq)
    tau = J.T @ F
    if secondary is None:
        return tau
    n = q.shape[0]
    dq0 = -secondary.k0 * secondary.gradient(q)
    ddq0 = -secondary.k0 * secondary.hessian_diagonal(n) * dq + kv * (dq0 - dq)
    tau0 = Mbar @ ddq0 + cbar
    J_dyn_inv_T = Lambda @ J @ Mbar_inv @ P  # J^T#
    return tau + (np.eye(n) - J.T @ J_dyn_inv_T) @ tau0
