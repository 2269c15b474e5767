"""The joint-torque regressor of a PA^(N-1) arm with viscous and Coulomb friction columns.

The inverse dynamics of the plant with joint friction (:class:`pa_osc.simulation.Friction`)
are linear in the dynamic parameters::

    B u = M(q) q̈ + C(q, q̇) q̇ + τ_f(q̇) = Y(q, q̇, q̈) π + F(q̇) φ

``Y`` is Pinocchio's joint-torque regressor (``pin.computeJointTorqueRegressor``), N rows
and 10 columns per link, ``π`` the links' dynamic parameters
(``model.inertias[i].toDynamicParameters()``: m, m·c_x, m·c_y, m·c_z, I_xx, I_xy, I_yy,
I_xz, I_yz, I_zz, the inertia about the joint frame's origin). ``F`` holds one viscous
column (q̇_j on row j) and one Coulomb column (tanh(q̇_j / v_s) on row j, the plant's
smoothed sign; ``v_s = 0`` gives sign(q̇_j)) per joint, the passive joint included;
``φ = (b_1..b_N, c_1..c_N)``. Row 1 is the passive joint: there ``B u`` is zero, so the row
says that the link dynamics and the joint-1 friction balance, which is what identifies
them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from pa_osc.errors import ModelError

__all__ = [
    "INERTIAL_NAMES",
    "coulomb_sign",
    "dynamic_parameters",
    "friction_columns",
    "link_dynamic_parameters",
    "parameter_names",
    "regressor",
]

INERTIAL_NAMES = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
"""Pinocchio's order of the 10 dynamic parameters of one link (inertia about the joint)."""


def parameter_names(n: int) -> tuple[str, ...]:
    """Names of the 12 N full parameters: ``m_1 … Izz_N``, then ``fv_1 … fv_N``,
    ``fc_1 … fc_N`` (links and joints numbered from 1 at the base)."""
    inertial = [f"{name}_{i}" for i in range(1, n + 1) for name in INERTIAL_NAMES]
    return (
        *inertial,
        *(f"fv_{i}" for i in range(1, n + 1)),
        *(f"fc_{i}" for i in range(1, n + 1)),
    )


def link_dynamic_parameters(model: pin.Model) -> np.ndarray:
    """The 10 N dynamic parameters of the model's links, in the regressor's order."""
    return np.concatenate(
        [np.asarray(model.inertias[j].toDynamicParameters()) for j in range(1, model.njoints)]
    )


def dynamic_parameters(
    model: pin.Model, viscous: Sequence[float] = (), coulomb: Sequence[float] = ()
) -> np.ndarray:
    """The 12 N full parameters π, φ of a model and its joint friction.

    Args:
        model: the arm's Pinocchio model (its link inertias are read).
        viscous: b_j in [N·m·s/rad], one per joint (empty: none).
        coulomb: c_j in [N·m], one per joint (empty: none).
    """
    n = model.nv
    b = np.zeros(n) if len(viscous) == 0 else np.asarray(viscous, dtype=float)
    c = np.zeros(n) if len(coulomb) == 0 else np.asarray(coulomb, dtype=float)
    if b.shape != (n,) or c.shape != (n,):
        raise ModelError(
            f"friction needs {n} viscous and {n} Coulomb coefficients, one per joint, got "
            f"{b.size} and {c.size}"
        )
    return np.concatenate([link_dynamic_parameters(model), b, c])


def coulomb_sign(dq: np.ndarray, smoothing: float) -> np.ndarray:
    """The Coulomb term's smoothed sign tanh(q̇ / v_s) (sign(q̇) for ``smoothing`` 0)."""
    dq = np.asarray(dq, dtype=float)
    return np.sign(dq) if smoothing == 0 else np.tanh(dq / smoothing)


def friction_columns(
    dq: np.ndarray, smoothing: float, sign: np.ndarray | None = None
) -> np.ndarray:
    """F(q̇) for one state: (N, 2N), viscous then Coulomb columns (see the module docstring).

    Args:
        dq: joint velocities in [rad/s], (N,).
        smoothing: v_s in [rad/s] of the Coulomb term tanh(q̇ / v_s); 0 for sign(q̇).
        sign: the Coulomb columns' values instead of tanh(q̇ / v_s) (a filtered sign,
            see :func:`pa_osc.identification.logs.samples`).
    """
    dq = np.asarray(dq, dtype=float)
    values = coulomb_sign(dq, smoothing) if sign is None else np.asarray(sign, dtype=float)
    return np.hstack([np.diag(dq), np.diag(values)])


def regressor(
    model: pin.Model,
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    *,
    smoothing: float,
    sign: np.ndarray | None = None,
) -> np.ndarray:
    """The stacked regressor [Y F] of T samples: (T N, 12 N), sample-major rows.

    Row ``k N + j`` is joint j+1 at sample k, so ``regressor(...) @ θ`` reshaped to
    (T, N) is the joint torques in [N·m] that the parameters θ give.

    Args:
        model: the arm's Pinocchio model (only its kinematics matter).
        q: joint angles in [rad], (T, N); ``dq`` [rad/s] and ``ddq`` [rad/s²] alike.
        smoothing: v_s in [rad/s] of the Coulomb term (0: sign).
        sign: (T, N) values of the Coulomb columns instead of tanh(q̇ / v_s).

    Raises:
        ModelError: the arrays do not have shape (T, N).
    """
    n = model.nv
    q, dq, ddq = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (q, dq, ddq))
    if not (q.shape == dq.shape == ddq.shape) or q.shape[1] != n:
        raise ModelError(
            f"q, dq and ddq must all have shape (T, {n}) for this {n}-joint arm, got "
            f"{q.shape}, {dq.shape} and {ddq.shape}"
        )
    if sign is not None and np.shape(sign) != q.shape:
        raise ModelError(f"sign must have the shape of q, {q.shape}, got {np.shape(sign)}")
    data = model.createData()
    out = np.zeros((q.shape[0] * n, 12 * n))
    for k in range(q.shape[0]):
        rows = slice(k * n, (k + 1) * n)
        out[rows, : 10 * n] = pin.computeJointTorqueRegressor(model, data, q[k], dq[k], ddq[k])
        out[rows, 10 * n :] = friction_columns(dq[k], smoothing, None if sign is None else sign[k])
    return out
