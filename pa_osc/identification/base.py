"""The base (identifiable) parameters of an arm, found numerically.

Many of the 12 N full parameters never reach the joint torques of a planar horizontal
arm (m·c_z, I_xx, …, the mass and first moment of link 1) and others only in fixed
combinations (the mass of link i+1 enters through L_i² m_{i+1} in I_zz of link i). The
base parameters are a largest set of independent combinations: with W the regressor
stacked over random states and its columns scaled to unit norm, a QR decomposition
(Gram–Schmidt) that takes the columns in a preferred order (:data:`PREFERENCE`: friction,
then the inertias about the joints, the first moments, …, the masses last) keeps a
column when it is independent of those kept (remainder above :data:`RANK_TOLERANCE`).
That gives the rank r and r independent columns W_b; the other columns W_d are W_b K_d
(K_d by least squares, exact up to rounding), so::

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

from pa_osc.identification.regressor import INERTIAL_NAMES, parameter_names, regressor

__all__ = ["PREFERENCE", "RANK_TOLERANCE", "BaseParameters", "base_parameters"]

RANK_TOLERANCE = 1e-8
"""A unit-norm column whose remainder, orthogonal to the columns kept, is below this is
dependent on them."""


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


PREFERENCE = ("Izz", "mx", "my", "Iyy", "Ixx", "Ixy", "Ixz", "Iyz", "mz", "m")
"""The order in which the inertial columns are offered as base columns (friction first):
the inertias about the joints and the first moments are kept, the masses lumped into them."""


def _preferred_order(n: int) -> list[int]:
    friction = list(range(10 * n, 12 * n))
    inertial = [10 * link + INERTIAL_NAMES.index(kind) for kind in PREFERENCE for link in range(n)]
    return friction + inertial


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
        seed: the states' random seed (the result does not depend on it).
        tolerance: rank threshold, see :data:`RANK_TOLERANCE`.
    """
    n = model.nv
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (samples, n))
    dq = rng.normal(0.0, 2.0, (samples, n))
    ddq = rng.normal(0.0, 5.0, (samples, n))
    W = regressor(model, q, dq, ddq, smoothing=smoothing)
    norms = np.linalg.norm(W, axis=0)
    basis = np.zeros((W.shape[0], 0))
    chosen = []
    for j in _preferred_order(n):
        if norms[j] == 0:
            continue
        column = W[:, j] / norms[j]
        for _ in range(2):  # Gram-Schmidt twice: orthogonal to rounding
            column = column - basis @ (basis.T @ column)
        remainder = float(np.linalg.norm(column))
        if remainder > tolerance:
            basis = np.column_stack([basis, column / remainder])
            chosen.append(j)
    independent = np.array(sorted(chosen), dtype=int)
    rank = independent.size
    dependent = np.setdiff1d(np.arange(W.shape[1]), independent)
    K = np.zeros((rank, W.shape[1]))
    K[np.arange(rank), independent] = 1.0
    if dependent.size:
        Kd, *_ = np.linalg.lstsq(W[:, independent], W[:, dependent], rcond=None)
        Kd[np.abs(Kd) < 1e-10 * max(1.0, float(np.max(np.abs(Kd))))] = 0.0
        K[:, dependent] = Kd
    return BaseParameters(independent, K, parameter_names(n))
