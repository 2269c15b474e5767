"""The torque QP as data: its settings, its selection B, and one inspectable problem.

    min_u ½ uᵀHu + gᵀu   s.t.  lower ≤ u ≤ upper

with B the columns ``actuated`` of the identity (nv × m): ``"paper"`` mode
H = I + 2r BᵀPB, g = −2r BᵀPτ; ``"exact"`` mode H = BᵀPB, g = −BᵀPτ
(docs/mathematics.md, "Torque QP"). :class:`~pa_osc.core.qp.solver.TorqueQP` builds
a :class:`TorqueQPProblem` and solves it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from pa_osc.errors import ConfigError

__all__ = [
    "QP_MODES",
    "QPSettings",
    "RankOne",
    "Selection",
    "TorqueQPProblem",
    "checked_limits",
]

QP_MODES = ("paper", "exact")


@dataclass(frozen=True)
class QPSettings:
    """Settings of the torque QP.

    Attributes:
        r: weight r > 0 of the realization error in paper mode (dimensionless).
        mode: ``"paper"`` or ``"exact"`` (see :mod:`pa_osc.core.qp`).
        eps_abs: ProxQP absolute tolerance on the residuals.
        eps_rel: ProxQP relative tolerance.
        max_iter: ProxQP iteration cap; when it is reached the exact box solver
            answers instead.
        warm_start: start each solve from the previous solution.
    """

    r: float = 1.0
    mode: str = "paper"
    eps_abs: float = 1e-10
    eps_rel: float = 0.0
    max_iter: int = 1000
    warm_start: bool = True

    def __post_init__(self) -> None:
        if self.mode not in QP_MODES:
            raise ConfigError(f"qp mode {self.mode!r} is not one of {', '.join(QP_MODES)}")
        if not (np.isfinite(self.r) and self.r > 0):
            raise ConfigError(f"qp weight r must be a finite number > 0, got {self.r!r}")
        if not self.eps_abs > 0 or self.eps_rel < 0:
            raise ConfigError(
                f"qp tolerances must be eps_abs > 0 and eps_rel ≥ 0, got {self.eps_abs}, "
                f"{self.eps_rel}"
            )
        if int(self.max_iter) < 1:
            raise ConfigError(f"qp max_iter must be ≥ 1, got {self.max_iter}")


class TorqueQPProblem(NamedTuple):
    """One instance of the QP: min ½ uᵀHu + gᵀu s.t. lower ≤ u ≤ upper.

    A named tuple, not a dataclass: the control step builds one every step.

    Attributes:
        H: Hessian, (m, m) (in exact mode a view of ``P``'s actuated block).
        g: linear term, (m,).
        lower: u_min in [N·m], (m,).
        upper: u_max in [N·m], (m,).
        tau_osc: the desired generalized force in [N·m], (nv,).
        P: the projector it was built with, (nv, nv); None for the PA² float step's
            problem, which forms no P (give it with ``_replace(P=...)`` for
            :attr:`~pa_osc.core.qp.result.QPResult.realized`).
        mode: "paper" or "exact".
        actuated: the actuated velocity indices (B's columns), (m,) int.
    """

    H: np.ndarray
    g: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    tau_osc: np.ndarray
    P: np.ndarray | None
    mode: str
    actuated: np.ndarray


class RankOne(NamedTuple):
    """The structure H = α I − β w wᵀ of a box QP's Hessian (α > 0, α − β‖w‖² > 0).

    Attributes:
        alpha: α.
        beta: β.
        w: w, (m,).
    """

    alpha: float
    beta: float
    w: np.ndarray


class Selection:
    """B = the columns ``actuated`` of the identity: BᵀPB and BᵀPτ without forming B.

    A contiguous run of indices (the PA^(N-1)'s 1…N−1) is read as a slice, so that
    BᵀPB is a view of P; any other set by index arrays.

    Args:
        actuated: the actuated velocity indices, (m,), distinct and ≥ 0.

    Raises:
        ConfigError: the indices are empty, repeated or negative.
    """

    def __init__(self, actuated: Sequence[int] | np.ndarray) -> None:
        indices = np.array(actuated, dtype=int).reshape(-1)
        if indices.size == 0 or len(set(indices.tolist())) != indices.size or indices.min() < 0:
            raise ConfigError(
                f"the actuated indices must be distinct velocity indices ≥ 0, got "
                f"{indices.tolist()}; give the columns of B, e.g. range(1, n) for a PA^(N-1)"
            )
        indices.flags.writeable = False
        self.indices = indices
        self.m = int(indices.size)
        first = int(indices[0])
        contiguous = indices.tolist() == list(range(first, first + self.m))
        self.rows: slice | np.ndarray = slice(first, first + self.m) if contiguous else indices
        self._block: tuple[slice, slice] | tuple[np.ndarray, np.ndarray] = (
            (self.rows, self.rows) if contiguous else np.ix_(indices, indices)  # type: ignore[assignment]
        )
        self._index_sum = int(indices.sum())

    def block(self, P: np.ndarray) -> np.ndarray:
        """BᵀPB, (m, m): a view of ``P`` for a contiguous selection."""
        return P[self._block]

    def apply(self, u: np.ndarray, nv: int) -> np.ndarray:
        """B u, (nv,)."""
        Bu = np.zeros(nv)
        Bu[self.indices] = u
        return Bu

    def rank_one(self, P: np.ndarray, alpha: float, beta: float) -> RankOne | None:
        """H = α I − β w wᵀ when B leaves one coordinate p unactuated, else None.

        With one unactuated coordinate P = I − n nᵀ (an orthogonal projector of rank
        nv − 1, :func:`~pa_osc.core.projection.projector`), so BᵀPB = I − w wᵀ for
        w = Bᵀn = −P[p, actuated]/n_p and n_p² = 1 − P_pp: a property of the data, read
        off P. If P is another matrix the structure is wrong, and the polish's
        certificate on the real H refuses it.
        """
        nv = P.shape[0]
        if nv != self.m + 1:
            return None  # k ≠ 1 passive coordinates: BᵀPB − I has rank k
        p = nv * (nv - 1) // 2 - self._index_sum  # the one index not actuated
        n_sq = 1.0 - P.item(p, p)
        if not n_sq > 0.0:
            return None
        w = P[p, self.rows] * (-1.0 / math.sqrt(n_sq))
        return RankOne(alpha, beta, w)


def checked_limits(lower: np.ndarray, upper: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """(u_min, u_max) as read-only float arrays of m entries, u_min ≤ 0 ≤ u_max, u_min < u_max.

    Raises:
        ConfigError: naming the entries and how to give them.
    """
    lower = np.array(lower, dtype=float).reshape(-1)
    upper = np.array(upper, dtype=float).reshape(-1)
    if lower.shape != (m,) or upper.shape != (m,):
        raise ConfigError(
            f"torque limits need {m} entries each (one per motor), got "
            f"{lower.shape[0]} and {upper.shape[0]}"
        )
    if np.any(lower > 0) or np.any(upper < 0) or np.any(lower >= upper):
        raise ConfigError(
            f"torque limits must satisfy u_min ≤ 0 ≤ u_max and u_min < u_max, got "
            f"u_min = {lower.tolist()}, u_max = {upper.tolist()} [N·m]; "
            "give the limits as (−|u|max, +|u|max)"
        )
    lower.flags.writeable = False
    upper.flags.writeable = False
    return lower, upper
