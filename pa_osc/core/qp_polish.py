"""ProxQP's answer made exact on the box: the band test, the active-set polish, the fallback.

ProxQP stops when its residuals pass its tolerance, which does not check
complementarity: at a box corner its u can lie a little inside a bound where the
optimum is on it (docs/mathematics.md, "Torque QP polish"). :class:`BoxPolish` is the
torque QP's exactness layer: where an entry of ProxQP's u lies within
:data:`POLISH_BAND` of a bound it guesses the active set from u, solves the reduced
system exactly (:mod:`pa_osc.core.active_set`: written out for two motors, on floats up
to four, by Sherman–Morrison on the rank-one Hessian above), verifies the KKT
conditions, and falls back on :func:`~pa_osc.core.box_qp.solve_box_qp`; where ProxQP
failed, that solver answers alone. Every answer comes with its report
``(status, refinement, ProxQP status, scale, ProxQP's u or 0 or None)``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pa_osc.core import active_set
from pa_osc.core.box_qp import solve_box_qp
from pa_osc.core.qp_values import QPSettings

__all__ = ["POLISH_BAND", "REFINEMENTS", "BoxPolish", "Report"]

POLISH_BAND = 1e-3
"""ProxQP's u is polished when an entry lies within this share of (u_max − u_min) of a
bound (ProxQP's stopping test leaves u up to ~1e-5 of the box inside a bound)."""

REFINEMENTS = ("", "polished", "fallback")
"""How the returned u was obtained: ProxQP's alone, polished, or the box solver alone."""

Report = tuple[str, str, str, float, Any]
"""(status, refinement, ProxQP's status, scale, ProxQP's u when the polish or the
fallback replaced it: 0 when it was not replaced, None for a non-finite iterate)."""


class BoxPolish:
    """The polish and the fallback of a torque QP with box ``lower`` ≤ u ≤ ``upper``.

    Args:
        lower: u_min in [N·m], (n,).
        upper: u_max in [N·m], (n,).
        settings: the QP's settings (mode and r give the Hessian's rank-one structure).
        unit: the multipliers' scale |H|·|u|max of the KKT tolerance.
        rank_one: H = BᵀPB with B = [0; I], so H = α I − β w wᵀ with w from P's first
            row (the torque QP of a PA^(N-1)); False for another selection B.
    """

    def __init__(
        self,
        lower: np.ndarray,
        upper: np.ndarray,
        settings: QPSettings,
        unit: float,
        rank_one: bool = True,
    ) -> None:
        self.lower, self.upper = lower, upper
        self.rank_one_hessian = rank_one
        self.n_active = lower.shape[0]
        self.paper = settings.mode == "paper"
        self.r = settings.r
        self.unit = unit
        self.band = self.band_of(lower, upper)
        self.band_arrays = (np.array(self.band[0]), np.array(self.band[1]))
        self.limit_lists = (lower.tolist(), upper.tolist())
        self.band_pairs = tuple(zip(*self.band, strict=True))  # (low, high) per motor

    @staticmethod
    def band_of(lower: np.ndarray, upper: np.ndarray) -> tuple[list[float], list[float]]:
        """The inner edges of the polish band, (lower + w, upper − w) as float lists."""
        width = POLISH_BAND * (upper - lower)
        return (lower + width).tolist(), (upper - width).tolist()

    def in_band(self, u: np.ndarray, lower: np.ndarray, upper: np.ndarray, own: bool) -> bool:
        """Whether an entry of ``u`` lies within the polish band of its bound."""
        if u.shape[0] > active_set.FLOAT_LIMIT:
            band_lower, band_upper = self.band_arrays if own else self.band_of(lower, upper)
            return bool((u < band_lower).any() or (u > band_upper).any())
        # on Python floats: at small N cheaper than two numpy compares
        pairs = self.band_pairs if own else tuple(zip(*self.band_of(lower, upper), strict=True))
        # a loop, not any(...): a generator costs more than the two compares
        for value, (low, high) in zip(u.tolist(), pairs, strict=True):
            if value < low or value > high:
                return True
        return False

    def polish(
        self,
        H: np.ndarray,
        g: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        x: np.ndarray,
        scale: float,
        P: np.ndarray | None,
        own_limits: bool,
    ) -> tuple[np.ndarray, Report]:
        """(u, report): the exact minimizer from ProxQP's answer ``x`` (unclipped; the
        solver's own array, which the report keeps), or ProxQP's clipped x if that fails.

        First the active set read off ``x`` (entries in the band on their bound), the
        reduced system solved, the KKT conditions checked: one matrix-vector product
        when every entry is on a bound, the common case at a corner. Only when that
        guess is wrong does :func:`~pa_osc.core.box_qp.solve_box_qp` iterate, from x
        clipped to the box.
        """
        # P is None only on the PA² kernel's path (two motors: no structure needed)
        structure = None
        if P is not None and self.rank_one_hessian and self.n_active > active_set.FLOAT_LIMIT:
            structure = self.rank_one(P, scale)
        if own_limits and structure is not None:  # the limits as float lists
            exact = active_set.guess_rank_one(
                H, g, self.limit_lists, self.band, x, self.unit, structure
            )
        elif own_limits and self.n_active == 2:  # the PA²'s two motors, written out
            exact = active_set.guess_two(H, g, self.limit_lists, self.band, x, self.unit)
        elif own_limits and self.n_active <= active_set.FLOAT_LIMIT:
            exact = active_set.guess_floats(H, g, self.limit_lists, self.band, x, self.unit)
        else:
            exact = self._guess(H, g, lower, upper, x, structure)
        if exact is None:
            u = np.minimum(np.maximum(x, lower), upper)
            solution = solve_box_qp(H, g, lower, upper, u, snap=POLISH_BAND)
            if not solution.converged:
                return u, ("PROXQP_SOLVED", "", "PROXQP_SOLVED", scale, 0)
            exact = np.array(solution.u)
        return exact, ("PROXQP_SOLVED", "polished", "PROXQP_SOLVED", scale, x)

    def rank_one(self, P: np.ndarray, scale: float) -> active_set.RankOne | None:
        """H = α I − β w wᵀ as the mode builds it from ``P`` (None if P₀₀ ≥ 1).

        With P = I − n nᵀ (:func:`~pa_osc.core.projection.projector`), P[1:, 1:] =
        I − w wᵀ for w = n[1:] = −P[0, 1:]/n₀ and n₀² = 1 − P₀₀. If ``P`` is another
        matrix the structure is wrong and the guess's certificate on the real H refuses
        it.
        """
        n0_sq = 1.0 - P.item(0, 0)
        if not n0_sq > 0.0:
            return None
        w = P[0, 1:] * (-1.0 / math.sqrt(n0_sq))
        beta = (2.0 * self.r if self.paper else 1.0) / scale
        return active_set.RankOne(1.0 / scale + beta if self.paper else beta, beta, w)

    def _guess(
        self,
        H: np.ndarray,
        g: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        u: np.ndarray,
        structure: active_set.RankOne | None,
    ) -> np.ndarray | None:
        """The minimizer on the active set of ``u``'s band entries if KKT holds there, else None."""
        if lower is self.lower and upper is self.upper:
            band, unit = self.band_arrays, self.unit
        else:
            width = POLISH_BAND * (upper - lower)
            band = (lower + width, upper - width)
            unit = float(np.abs(H).max()) * float(max(np.abs(lower).max(), np.abs(upper).max()))
        return active_set.guess(H, g, (lower, upper), band, u, unit, structure)

    def fallback(
        self,
        H: np.ndarray,
        g: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        u: np.ndarray,
        proxqp_status: str,
        scale: float,
    ) -> tuple[np.ndarray, Report]:
        """(u, report) when ProxQP failed: the exact box solver from ProxQP's clipped
        iterate ``u`` (or from nothing, if it is not finite)."""
        finite = bool(np.isfinite(u).all())
        exact = solve_box_qp(H, g, lower, upper, u if finite else None, snap=POLISH_BAND)
        status = "BOX_QP_SOLVED" if exact.converged else "BOX_QP_UNVERIFIED"
        return np.array(exact.u), (status, "fallback", proxqp_status, scale, u if finite else None)
