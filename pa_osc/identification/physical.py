"""From identified base parameters back to physically consistent link parameters.

A robot config describes link i by its mass m_i, length L_i, COM (c_i, c_y,i) in the link
frame (c along the link's axis, c_y beside it; any finite values) and its inertia I_i
about the COM (:class:`pa_osc.config.robot_params.LinkParams`); the lengths are known (the
kinematics the regressor was built on) and kept. The other 4 N unknowns
θ = (m, c, c_y, I) are fitted so that their base parameters K π(θ) match the identified β̂::

    min_θ  Σ_k ((K π(θ) − β̂)_k / s_k)²  +  λ² Σ_j ((θ_j − θ⁰_j) / s⁰_j)²
    s.t.   (1 − b) m⁰ ≤ m ≤ (1 + b) m⁰,   (1 − b) I⁰ ≤ I ≤ (1 + b) I⁰,
           c⁰ − b L ≤ c ≤ c⁰ + b L,   c_y⁰ − b L ≤ c_y ≤ c_y⁰ + b L

over the inertial base parameters, with s_k = max(abs(β̂_k), abs(β⁰_k)) (relative errors;
for a parameter the estimate holds at zero, m·c_y of links on their axes, the largest
abs(β⁰) of its unit), θ⁰ the estimate the rig's robot config holds, s⁰ its scale (m⁰, L,
L, I⁰), b the stated bound (default 0.5: ±50 %) and λ = 1e-4 a weak pull towards θ⁰.
The planar regressor sees, per link, the inertia about its joint and the first moments
m·c and m·c_y; the base parameters fix 3 N − 2 combinations of the 4 N unknowns (I_zz
about each joint with the distal masses lumped in, m·c + L·(distal masses) and m·c_y of
links 2..N; link 1's first moments and every mass alone are invisible); the pull picks,
among the parameter sets that match, the one nearest the estimate. An off-axis COM
(m·c_y ≠ 0) is matched by c_y, a counterweight by c < 0. The bounds make every result
physical (m > 0, I > 0); what the fit cannot match (a bound that binds) is reported as
the mismatch. ``scipy.optimize.least_squares`` (trust-region reflective) solves it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import scipy.optimize

from pa_osc.config.robot_params import LinkParams
from pa_osc.errors import ConfigError
from pa_osc.identification.base import BaseParameters

__all__ = ["DEFAULT_BOUND", "PhysicalFit", "fit_links", "link_parameters"]

DEFAULT_BOUND = 0.5
"""Default bound b: masses and inertias within ±50 % of the estimate, each COM coordinate
within ±0.5 L of it."""

PRIOR_WEIGHT = 1e-4
"""λ, the weight of the pull towards the estimate (relative units)."""


@dataclass(frozen=True)
class PhysicalFit:
    """Link parameters whose base parameters match the identified ones (see the module).

    Attributes:
        links: the fitted link parameters, base to tip.
        base: their inertial base parameters K π(θ̂), (r_I,).
        mismatch: (K π(θ̂) − β̂) / s per inertial base parameter, (r_I,) (relative).
        at_bound: names of the link parameters that ended on a bound.
    """

    links: tuple[LinkParams, ...]
    base: np.ndarray
    mismatch: np.ndarray
    at_bound: tuple[str, ...]

    @property
    def max_mismatch(self) -> float:
        """The largest relative mismatch."""
        return float(np.max(np.abs(self.mismatch))) if self.mismatch.size else 0.0


def link_parameters(links: Sequence[LinkParams]) -> np.ndarray:
    """The 10 N dynamic parameters of links as the URDF template builds them.

    Body frame at the joint, the COM at (c, c_y, 0); the template gives the COM inertia
    diag(10⁻³ I, I, I) (a thin link).
    """
    out = []
    for link in links:
        rotational = np.diag([1e-3 * link.inertia, link.inertia, link.inertia])
        inertia = pin.Inertia(link.mass, np.array([link.com, link.com_y, 0.0]), rotational)
        out.append(np.asarray(inertia.toDynamicParameters()))
    return np.concatenate(out)


def _links(theta: np.ndarray, lengths: np.ndarray) -> tuple[LinkParams, ...]:
    n = lengths.size
    m, c, side, inertia = (theta[k * n : (k + 1) * n] for k in range(4))
    return tuple(
        LinkParams(
            mass=float(m[i]),
            length=float(lengths[i]),
            com=float(c[i]),
            inertia=float(inertia[i]),
            com_y=float(side[i]),
        )
        for i in range(n)
    )


def _scales(kinds: np.ndarray, target: np.ndarray, beta0: np.ndarray) -> np.ndarray:
    """s_k: max(abs(β̂_k), abs(β⁰_k)), or for a parameter the estimate holds at zero (m·c_y)
    the largest abs(β⁰) of the same unit (mass, first moment or inertia)."""
    group = np.select([kinds == 0, kinds <= 3], [0, 1], 2)
    scale = np.maximum(np.abs(target), np.abs(beta0))
    for g in np.unique(group):
        same = group == g
        fallback = float(np.max(np.abs(beta0[same])))
        scale[same & (beta0 == 0)] = fallback if fallback > 0 else 1.0
    return scale


def fit_links(
    base: BaseParameters,
    estimate: np.ndarray,
    prior: Sequence[LinkParams],
    *,
    bound: float = DEFAULT_BOUND,
) -> PhysicalFit:
    """Fit link masses, COMs and inertias to identified base parameters.

    Args:
        base: the base-parameter structure.
        estimate: β̂, all r base parameters (the friction rows are ignored here).
        prior: the links of the rig's robot config: the lengths, the starting point and
            the centre of the bounds.
        bound: b in (0, 1), see the module docstring.

    Raises:
        ConfigError: ``bound`` outside (0, 1), or ``prior`` of the wrong length.
    """
    n = base.n
    if not 0 < bound < 1:
        raise ConfigError(f"the bound must lie in (0, 1) (a fraction of the estimate), got {bound}")
    if len(prior) != n:
        raise ConfigError(f"the robot config has {len(prior)} links, the data {n} joints")
    rows = np.setdiff1d(np.arange(base.rank), base.friction_rows)
    K = base.K[rows, : 10 * n]
    target = np.asarray(estimate, dtype=float)[rows]
    lengths = np.array([link.length for link in prior])
    theta0 = np.concatenate(
        [
            [lk.mass for lk in prior],
            [lk.com for lk in prior],
            [lk.com_y for lk in prior],
            [lk.inertia for lk in prior],
        ]
    )
    beta0 = K @ link_parameters(prior)
    scale = _scales(base.independent[rows] % 10, target, beta0)
    theta_scale = np.concatenate([theta0[:n], lengths, lengths, theta0[3 * n :]])
    lower = np.concatenate(
        [
            (1 - bound) * theta0[:n],
            theta0[n : 3 * n] - bound * np.tile(lengths, 2),
            (1 - bound) * theta0[3 * n :],
        ]
    )
    upper = np.concatenate(
        [
            (1 + bound) * theta0[:n],
            theta0[n : 3 * n] + bound * np.tile(lengths, 2),
            (1 + bound) * theta0[3 * n :],
        ]
    )

    def residual(theta: np.ndarray) -> np.ndarray:
        fitted = K @ link_parameters(_links(theta, lengths))
        pull = PRIOR_WEIGHT * (theta - theta0) / theta_scale
        return np.concatenate([(fitted - target) / scale, pull])

    solution = scipy.optimize.least_squares(
        residual,
        theta0,
        bounds=(lower, upper),
        x_scale=theta_scale,
        xtol=1e-14,
        ftol=1e-14,
        gtol=1e-14,
        max_nfev=2000,
    )
    theta = solution.x
    links = _links(theta, lengths)
    fitted = K @ link_parameters(links)
    kinds = ("mass", "com", "com_y", "inertia")
    names = [f"{kind}_{i + 1}" for kind in kinds for i in range(n)]
    span = upper - lower
    binding = (theta - lower <= 1e-9 * span) | (upper - theta <= 1e-9 * span)
    return PhysicalFit(
        links=links,
        base=fitted,
        mismatch=(fitted - target) / scale,
        at_bound=tuple(name for name, hit in zip(names, binding, strict=True) if hit),
    )
