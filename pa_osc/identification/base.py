"""The base (identifiable) parameters of an arm, found numerically.

Many of the 12 N full parameters never reach the joint torques of a planar horizontal
arm (m·c_z, I_xx, …, the mass and first moment of link 1) and others only in fixed
combinations (the mass of link i+1 enters through L_i² m_{i+1} in I_zz of link i). The
base parameters are a largest set of independent combinations: with W the regressor
stacked over random states, a QR decomposition with column pivoting of W (columns scaled
to unit norm) gives its rank r and r independent columns W_b; the other columns W_d are
W_b K_d (K_d by least squares, exact up to rounding), so::

    W θ = W_b (θ_b + K_d θ_d) = W_b β,        β = K θ

with K the (r, 12 N) map from the full parameters to the base ones (identity on the
independent columns). For a planar horizontal chain r = 3 N − 2 inertial ones (I_zz of
link 1 about its joint; I_zz, m·c_x and m·c_y of every further link, each with the
distal masses lumped in) plus the 2 N friction coefficients.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import scipy.linalg

from pa_osc.identification.regressor import parameter_names, regressor

__all__ = ["RANK_TOLERANCE", "BaseParameters", "base_parameters"]

RANK_TOLERANCE = 1e-8
"""A pivot |R_kk| below this fraction of the largest one ends the rank (unit-norm columns)."""


@dataclass(frozen=True)
class BaseParameters:
    """The base parameters β = K θ of an arm (see the module docstring).

    Attributes:
        independent: indices of the full parameters kept as base columns, ascending.
        K: the (r, 12 N) map from the full parameters θ to β, read-only.
        full_names: names of the 12 N full parameters (:func:`parameter_names`).
    """

    independent: np.ndarray
    K: np.ndarray
    full_names: tuple[str, ...]

    def __post_init__(self) -> None:
        for name in ("independent", "K"):
            array = np.array(getattr(self, name), copy=True)
            array.flags.writeable = False
            object.__setattr__(self, name, array)

    @property
    def rank(self) -> int:
        """The number r of base parameters."""
        return int(self.independent.size)

    @property
    def n(self) -> int:
        """Number of joints N."""
        return len(self.full_names) // 12

    @property
    def friction_rows(self) -> np.ndarray:
        """Indices into β of the 2 N friction coefficients (viscous, then Coulomb)."""
        return np.flatnonzero(self.independent >= 10 * self.n)

    def names(self) -> tuple[str, ...]:
        """One name per base parameter: the independent column's, with a ``R`` suffix
        when other parameters are lumped into it (``Izz_1R``)."""
        out = []
        for row, index in enumerate(self.independent):
            lumped = np.count_nonzero(np.abs(self.K[row]) > 0) > 1
            out.append(self.full_names[index] + ("R" if lumped else ""))
        return tuple(out)

    def expressions(self, digits: int = 4) -> tuple[str, ...]:
        """Each base parameter as a combination of full ones, e.g. ``Izz_1 + 0.04 m_2``."""
        out = []
        for row in self.K:
            terms = []
            for j in np.flatnonzero(row):
                coef = row[j]
                name = self.full_names[j]
                terms.append(name if np.isclose(coef, 1.0) else f"{coef:.{digits}g} {name}")
            out.append(" + ".join(terms).replace("+ -", "- "))
        return tuple(out)

    def of(self, theta: np.ndarray) -> np.ndarray:
        """β = K θ for full parameters θ, (12 N,) → (r,)."""
        return self.K @ np.asarray(theta, dtype=float)

    def columns(self, W: np.ndarray) -> np.ndarray:
        """The base regressor W_b: the independent columns of a full regressor W."""
        return W[:, self.independent]


def base_parameters(
    model: pin.Model,
    *,
    smoothing: float = 0.0,
    samples: int = 60,
    seed: int = 0,
    tolerance: float = RANK_TOLERANCE,
) -> BaseParameters:
    """The base parameters of an arm from its regressor at random states.

    Args:
        model: the arm's Pinocchio model (its kinematics decide the structure).
        smoothing: v_s in [rad/s] of the Coulomb columns (0: sign).
        samples: random states stacked; 60 gives 60 N rows, far more than 12 N columns.
        seed: the states' random seed (the result does not depend on it, only the
            choice of independent columns could).
        tolerance: rank threshold, see :data:`RANK_TOLERANCE`.
    """
    n = model.nv
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (samples, n))
    dq = rng.normal(0.0, 2.0, (samples, n))
    ddq = rng.normal(0.0, 5.0, (samples, n))
    W = regressor(model, q, dq, ddq, smoothing=smoothing)
    norms = np.linalg.norm(W, axis=0)
    scale = np.where(norms > 0, norms, 1.0)
    _, R, pivots = scipy.linalg.qr(W / scale, mode="economic", pivoting=True)
    diagonal = np.abs(np.diag(R))
    rank = int(np.count_nonzero(diagonal > tolerance * diagonal[0]))
    independent = np.sort(pivots[:rank])
    dependent = np.setdiff1d(np.arange(W.shape[1]), independent)
    K = np.zeros((rank, W.shape[1]))
    K[np.arange(rank), independent] = 1.0
    if dependent.size:
        Kd, *_ = np.linalg.lstsq(W[:, independent], W[:, dependent], rcond=None)
        Kd[np.abs(Kd) < 1e-10 * max(1.0, float(np.max(np.abs(Kd))))] = 0.0
        K[:, dependent] = Kd
    return BaseParameters(independent, K, parameter_names(n))
