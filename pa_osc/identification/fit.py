"""Least squares on the base parameters: the estimate, its uncertainty and the refusal of
a log that does not excite the arm enough.

With the base regressor W_b stacked over the samples and the measured torques τ (zero
on the passive joint's rows), two passes:

1. ordinary least squares β₀ = argmin ‖W_b β − τ‖, whose residuals give each joint's
   residual standard deviation σ_j;
2. weighted least squares with every row of joint j divided by σ_j (so a joint with
   noisier torques counts less), β̂ = argmin ‖D (W_b β − τ)‖.

The covariance of β̂ is s² (W_bᵀ D² W_b)⁻¹ with s² the weighted residual variance
‖D (W_b β̂ − τ)‖² / (m − r), m rows and r base parameters; the standard deviations are
the square roots of its diagonal. The excitation is judged by the condition number of
D W_b with its columns scaled to unit norm (so the units of the parameters do not
enter): above :data:`MAX_CONDITION` the log is refused.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pa_osc.errors import ConfigError
from pa_osc.identification.base import BaseParameters, base_parameters
from pa_osc.identification.regressor import regressor

__all__ = [
    "MAX_CONDITION",
    "ExcitationError",
    "Identification",
    "condition_number",
    "identify",
]

MAX_CONDITION = 1000.0
"""Largest accepted condition number of the (column-scaled, weighted) base regressor."""

_SIGMA_FLOOR = 1e-12
"""Relative floor of a joint's residual σ_j (noise-free data has σ_j ≈ 0)."""


class ExcitationError(ConfigError):
    """The data do not excite the arm enough to identify its base parameters.

    Attributes:
        condition: the base regressor's condition number (inf when rank deficient).
    """

    def __init__(self, message: str, condition: float) -> None:
        super().__init__(message)
        self.condition = condition


@dataclass(frozen=True)
class Identification:
    """The identified base parameters and the fit's statistics.

    Attributes:
        base: the base-parameter structure (names, the map K).
        estimate: β̂, (r,), in SI units (kg·m², kg·m, N·m·s/rad, N·m).
        std: standard deviations of β̂, (r,).
        condition: condition number of the scaled, weighted base regressor.
        residual_rms: RMS of τ − W_b β̂ per joint in [N·m], (N,).
        torque_rms: RMS of the measured torques per joint in [N·m], (N,).
        samples: the number of samples (states) used.
        smoothing: v_s in [rad/s] of the Coulomb model tanh(q̇ / v_s).
    """

    base: BaseParameters
    estimate: np.ndarray
    std: np.ndarray
    condition: float
    residual_rms: np.ndarray
    torque_rms: np.ndarray
    samples: int
    smoothing: float

    def __post_init__(self) -> None:
        for name in ("estimate", "std", "residual_rms", "torque_rms"):
            array = np.array(getattr(self, name), dtype=float, copy=True)
            array.flags.writeable = False
            object.__setattr__(self, name, array)

    @property
    def names(self) -> tuple[str, ...]:
        """The base parameters' names."""
        return self.base.names()

    @property
    def viscous(self) -> np.ndarray:
        """Identified viscous friction b_j per joint in [N·m·s/rad], (N,)."""
        return self.estimate[self.base.friction_rows[: self.base.n]]

    @property
    def coulomb(self) -> np.ndarray:
        """Identified Coulomb friction c_j per joint in [N·m], (N,)."""
        return self.estimate[self.base.friction_rows[self.base.n :]]

    def errors(self, truth: np.ndarray) -> np.ndarray:
        """Relative errors (β̂ − β) / |β| against true base parameters β, (r,).

        NaN where the true parameter is zero (m·c_y of a link whose COM lies on its
        axis): compare those in absolute terms, ``estimate - truth``, against ``std``.
        """
        truth = np.asarray(truth, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            relative = (self.estimate - truth) / np.abs(truth)
        return np.asarray(np.where(truth != 0, relative, np.nan))


def condition_number(W_base: np.ndarray) -> float:
    """Condition number of a base regressor with its columns scaled to unit norm.

    Returns inf if a column is zero or the matrix is rank deficient.
    """
    norms = np.linalg.norm(W_base, axis=0)
    if W_base.shape[0] < W_base.shape[1] or np.any(norms == 0):
        return float("inf")
    singular = np.linalg.svd(W_base / norms, compute_uv=False)
    return float("inf") if singular[-1] == 0 else float(singular[0] / singular[-1])


def _refuse(condition: float, limit: float, samples: int, rank: int) -> ExcitationError:
    shown = "infinite (rank deficient)" if not np.isfinite(condition) else f"{condition:.3g}"
    return ExcitationError(
        f"too little excitation: the base regressor's condition number is {shown}, above "
        f"{limit:g} ({samples} samples, {rank} base parameters); record a longer, richer "
        "excitation: move every joint, the passive one included, with larger amplitudes "
        "and more frequencies (pa-osc rig excite), or merge more logs",
        condition,
    )


def identify(
    model: pin.Model,
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    tau: np.ndarray,
    *,
    smoothing: float = 0.0,
    max_condition: float = MAX_CONDITION,
    weighted: bool = True,
    base: BaseParameters | None = None,
    sign: np.ndarray | None = None,
) -> Identification:
    """Identify the base parameters and the friction of an arm from sampled states.

    Args:
        model: the arm's Pinocchio model (its kinematics; the inertias are not used).
        q: joint angles in [rad], (T, N); ``dq`` [rad/s], ``ddq`` [rad/s²] alike.
        tau: joint torques in [N·m], (T, N), column 0 (the passive joint) zero.
        smoothing: v_s in [rad/s] of the Coulomb model tanh(q̇ / v_s) (0: sign).
        max_condition: refuse data whose condition number is above this.
        weighted: the second, per-joint weighted pass (see the module docstring).
        base: the base parameters, if already computed (:func:`base_parameters`).
        sign: (T, N) values of the Coulomb columns instead of tanh(q̇ / v_s) (the
            filtered sign of :func:`pa_osc.identification.logs.samples`).

    Raises:
        ExcitationError: the condition number exceeds ``max_condition``.
        ConfigError: ``tau`` does not have the shape of ``q``.
    """
    n = model.nv
    tau = np.asarray(tau, dtype=float)
    if tau.shape != np.shape(q):
        raise ConfigError(
            f"tau must have the shape of q, (T, {n}), got {tau.shape} and {np.shape(q)}"
        )
    base = base or base_parameters(model, smoothing=smoothing)
    Wb = base.columns(regressor(model, q, dq, ddq, smoothing=smoothing, sign=sign))
    y = tau.reshape(-1)
    samples = tau.shape[0]
    condition = condition_number(Wb)
    if not condition <= max_condition:
        raise _refuse(condition, max_condition, samples, base.rank)
    beta, *_ = np.linalg.lstsq(Wb, y, rcond=None)
    weights = np.ones(n)
    if weighted:
        sigma = np.sqrt(np.mean((Wb @ beta - y).reshape(samples, n) ** 2, axis=0))
        floor = _SIGMA_FLOOR * max(float(np.sqrt(np.mean(y**2))), 1e-300)
        weights = 1.0 / np.maximum(sigma, floor)
    rows = np.tile(weights, samples)
    Ww, yw = Wb * rows[:, None], y * rows
    condition = condition_number(Ww)
    if not condition <= max_condition:
        raise _refuse(condition, max_condition, samples, base.rank)
    beta, *_ = np.linalg.lstsq(Ww, yw, rcond=None)
    dof = max(yw.size - base.rank, 1)
    s2 = float(np.sum((Ww @ beta - yw) ** 2)) / dof
    cov = s2 * np.linalg.inv(Ww.T @ Ww)
    residual = (Wb @ beta - y).reshape(samples, n)
    return Identification(
        base=base,
        estimate=beta,
        std=np.sqrt(np.maximum(np.diag(cov), 0.0)),
        condition=condition,
        residual_rms=np.sqrt(np.mean(residual**2, axis=0)),
        torque_rms=np.sqrt(np.mean(tau**2, axis=0)),
        samples=samples,
        smoothing=smoothing,
    )
