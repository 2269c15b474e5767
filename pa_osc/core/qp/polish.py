"""ProxQP's answer made exact on the box: the active-set guess, its KKT certificate, the box solver.

For the strictly convex box QP  min ½ uᵀHu + gᵀu  s.t.  lower ≤ u ≤ upper, ProxQP stops
when its residuals pass its tolerance, which does not check complementarity: at a box
corner its u can lie a little inside a bound where the optimum is on it
(docs/mathematics.md, "Torque QP polish"). :class:`BoxPolish` is the torque QP's
exactness layer:

* where an entry of ProxQP's u lies within :data:`POLISH_BAND` of a bound,
  :func:`guess` takes that active set (each entry free, on its lower or on its upper
  bound), solves the reduced system H_ff u_f = −g_f − H_fb u_b exactly and certifies
  the KKT conditions (free entries in the box, the gradient r = H u + g pulling every
  fixed entry against its bound, to a tolerance relative to the data's scale);
* where that guess is wrong, :func:`solve_box_qp`, a primal active-set method
  (Nocedal & Wright, Algorithm 16.3), moves from it to the optimum in finitely many
  steps, every iterate feasible;
* where ProxQP failed, :func:`solve_box_qp` answers alone.

The reduced system is solved on Python floats (at m ≤ :data:`FLOAT_LIMIT` a numpy call
on a short array costs more than the arithmetic), or, where the Hessian is the identity
plus a rank-one term H = α I − β w wᵀ (one unactuated coordinate:
:meth:`~pa_osc.core.qp.problem.Selection.rank_one`), by Sherman–Morrison in O(m), with
no submatrix of H formed; the candidate is then certified against the real H (every
entry's KKT condition, the free ones' included), so a wrong structure is refused,
never returned.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pa_osc.core.qp.problem import RankOne
from pa_osc.core.qp.result import SolveReport

__all__ = [
    "FLOAT_LIMIT",
    "POLISH_BAND",
    "BoxPolish",
    "BoxSolution",
    "guess",
    "kkt_violation",
    "solve_box_qp",
]

POLISH_BAND = 1e-3
"""ProxQP's u is polished when an entry lies within this share of (u_max − u_min) of a
bound (ProxQP's stopping test leaves u up to ~1e-5 of the box inside a bound)."""

FLOAT_LIMIT = 4
"""Up to this many motors the band test runs on Python floats and the rank-one
structure is not looked for (the reduced system is as cheap)."""

Floats = np.ndarray | Sequence[float]
"""A vector as an array or as a sequence of Python floats."""

_FREE, _LOWER, _UPPER = 0, -1, 1
_make_report = SolveReport._make


def _floats(values: Floats) -> Sequence[float]:
    return values.tolist() if isinstance(values, np.ndarray) else values


def guess(
    H: np.ndarray,
    g: np.ndarray,
    limits: tuple[Floats, Floats],
    band: tuple[Floats, Floats],
    u: np.ndarray,
    unit: float,
    structure: RankOne | None = None,
) -> np.ndarray | None:
    """The minimizer on ``u``'s active set if KKT holds there, else None.

    Args:
        H: Hessian, (n, n), symmetric positive definite.
        g: gradient at u = 0, (n,).
        limits: (lower, upper) bounds, each (n,) (arrays or float lists).
        band: (lower + w, upper − w), the inner edges of the polish band, each (n,):
            an entry of ``u`` below the first or above the second is on its bound.
        u: ProxQP's answer, (n,).
        unit: the multipliers' scale |H|·|u|max; the KKT tolerance is
            1e-12 (max|g| + unit).
        structure: H = α I − β w wᵀ, if known: the reduced system by
            Sherman–Morrison, ρ = −g_f + β w_f (w_b · v_b),
            v_f = ρ/α + w_f β (w_f · ρ) / (α (α − β‖w_f‖²)), and every entry's KKT
            condition checked on the real ``H`` (so a wrong structure is refused).
            Without it the reduced system is solved on H's entries (written out for
            two entries, the PA²'s motors).
    """
    if structure is None and u.shape[0] == 2:
        return _on_two(H, g, limits, band, u, unit)
    values, gradient = u.tolist(), g.tolist()
    low, high = _floats(limits[0]), _floats(limits[1])
    band_lower, band_upper = _floats(band[0]), _floats(band[1])
    n = len(values)
    sides = [0] * n  # −1 on the lower bound, +1 on the upper, 0 free
    free = []
    for i in range(n):
        value = values[i]
        if value < band_lower[i]:
            values[i], sides[i] = low[i], -1
        elif value > band_upper[i]:
            values[i], sides[i] = high[i], 1
        else:
            free.append(i)
    tol = 1e-12 * (max(max(gradient), -min(gradient)) + unit)
    if structure is None:
        return _on_entries(H, gradient, low, high, values, sides, free, tol)
    return _on_rank_one(H, g, gradient, low, high, values, sides, free, tol, structure)


def _on_entries(
    H: np.ndarray,
    gradient: list[float],
    low: Sequence[float],
    high: Sequence[float],
    values: list[float],
    sides: list[int],
    free: list[int],
    tol: float,
) -> np.ndarray | None:
    """:func:`guess` on H's entries: H is read once, the loops written out (at n ≤ 4 a
    generator or a numpy call costs more than the sums)."""
    rows = H.tolist()
    n = len(values)
    if free:
        rhs = []  # −g_f − H_fb v_b
        for i in free:
            row, acc = rows[i], -gradient[i]
            for j in range(n):
                if sides[j]:
                    acc -= row[j] * values[j]
            rhs.append(acc)
        if len(free) <= 2:
            solved = _solve_small(H, free, rhs)
        else:
            solved = np.linalg.solve(H[np.ix_(free, free)], rhs).tolist()
        for i, value in zip(free, solved, strict=True):
            if not low[i] <= value <= high[i]:
                return None  # a free entry outside the box
            values[i] = value
    for i in range(n):
        side = sides[i]
        if side:
            row, r = rows[i], gradient[i]
            for j in range(n):
                r += row[j] * values[j]
            if side * r > tol:  # r < −tol on a lower bound, r > tol on an upper one
                return None  # a bound that pulls the wrong way: not the optimum
    return np.array(values)


def _on_two(
    H: np.ndarray,
    g: np.ndarray,
    limits: tuple[Floats, Floats],
    band: tuple[Floats, Floats],
    u: np.ndarray,
    unit: float,
) -> np.ndarray | None:
    """:func:`guess` on H's entries for two entries, written out: the same candidate
    and certificate as :func:`_on_entries` (to the bit, for a symmetric H) without loops
    or lists; ``pa-osc bench`` shows it at N = 3, where the PA² polishes most steps."""
    (h00, h01), (h10, h11) = H.tolist()
    g0, g1 = g.tolist()
    x0, x1 = u.tolist()
    (low0, low1), (high0, high1) = _floats(limits[0]), _floats(limits[1])
    (band_low0, band_low1), (band_high0, band_high1) = _floats(band[0]), _floats(band[1])
    side0 = (x0 > band_high0) - (x0 < band_low0)  # −1 on the lower bound, +1 upper, 0 free
    side1 = (x1 > band_high1) - (x1 < band_low1)
    v0 = low0 if side0 < 0 else high0
    v1 = low1 if side1 < 0 else high1
    if not side0 and not side1:  # both free: the unconstrained minimizer
        det = h00 * h11 - h01 * h10
        v0, v1 = (h01 * g1 - h11 * g0) / det, (h10 * g0 - h00 * g1) / det
        if not (low0 <= v0 <= high0 and low1 <= v1 <= high1):
            return None
    elif not side0:  # H_00 v_0 = −g_0 − H_01 v_1
        v0 = -(g0 + h01 * v1) / h00
        if not low0 <= v0 <= high0:
            return None  # a free entry outside the box
    elif not side1:
        v1 = -(g1 + h10 * v0) / h11
        if not low1 <= v1 <= high1:
            return None
    tol = 1e-12 * (max(g0, -g0, g1, -g1) + unit)
    r0 = h00 * v0 + h01 * v1 + g0
    r1 = h10 * v0 + h11 * v1 + g1
    # r < −tol on a lower bound or r > tol on an upper one: side · r > tol
    if side0 * r0 > tol or side1 * r1 > tol:
        return None  # a bound that pulls the wrong way: not the optimum
    return np.array((v0, v1))


def _on_rank_one(
    H: np.ndarray,
    g: np.ndarray,
    gradient: list[float],
    low: Sequence[float],
    high: Sequence[float],
    values: list[float],
    sides: list[int],
    free: list[int],
    tol: float,
    structure: RankOne,
) -> np.ndarray | None:
    """:func:`guess` for H = α I − β w wᵀ: the reduced solve in O(n), certified on ``H``."""
    alpha, beta, w = structure
    ws = w.tolist()
    n = len(values)
    if free:
        fixed_dot = 0.0  # w_b · v_b
        for i in range(n):
            if sides[i]:
                fixed_dot += ws[i] * values[i]
        pull = beta * fixed_dot
        rho = [pull * ws[i] - gradient[i] for i in free]
        w_rho = w_sq = 0.0
        for i, r in zip(free, rho, strict=True):
            w_i = ws[i]
            w_rho += w_i * r
            w_sq += w_i * w_i
        reduced = alpha - beta * w_sq  # > 0 for a positive definite H_ff
        if not reduced > 0.0:
            return None  # the structure does not describe a positive definite H
        along = beta * w_rho / (alpha * reduced)
        inverse = 1.0 / alpha
        for i, r in zip(free, rho, strict=True):
            value = r * inverse + ws[i] * along
            if not low[i] <= value <= high[i]:
                return None  # a free entry outside the box
            values[i] = value
    v = np.array(values)
    r_array = H.dot(v)
    r_array += g
    residual = r_array.tolist()
    for side, r in zip(sides, residual, strict=True):
        if side:
            if side * r > tol:  # r < −tol on a lower bound, r > tol on an upper one
                return None  # a bound that pulls the wrong way: not the optimum
        elif r > tol or r < -tol:
            return None  # a free entry off its stationary point: the structure is wrong
    return v


def _solve_small(H: np.ndarray, free: list[int], rhs: list[float]) -> list[float]:
    """H_ff⁻¹ rhs for one or two free entries, on Python floats (H_ff is SPD)."""
    if len(free) == 1:
        i = free[0]
        return [rhs[0] / H.item(i, i)]
    i, j = free
    a, b, d = H.item(i, i), H.item(i, j), H.item(j, j)
    det = a * d - b * b
    return [(d * rhs[0] - b * rhs[1]) / det, (a * rhs[1] - b * rhs[0]) / det]


@dataclass(frozen=True)
class BoxSolution:
    """The exact minimizer of a box QP.

    Attributes:
        u: the minimizer, (n,); active entries equal their bound exactly.
        active: −1 at the lower bound, +1 at the upper bound, 0 free, (n,) int.
        iterations: active-set changes made from the initial guess (0: the guess was
            right and one reduced solve sufficed).
        kkt: the KKT violation at ``u`` (see :func:`kkt_violation`), ≈ round-off.
        converged: the KKT conditions hold to the tolerance; False only if the
            iteration cap was hit (``u`` is then feasible and the best iterate).
    """

    u: np.ndarray
    active: np.ndarray
    iterations: int
    kkt: float
    converged: bool


def kkt_violation(
    H: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray, u: np.ndarray
) -> float:
    """The largest violation of the box QP's optimality conditions at ``u``, relative.

    With r = H u + g: a free entry needs r = 0, one at its lower bound r ≥ 0, one at
    its upper bound r ≤ 0, and every entry must lie in the box. Each violation is
    divided by the problem's scale (‖H‖·max|u|, ‖g‖, 1) so the number is
    dimensionless: round-off is ~1e-15.
    """
    r = H.dot(u) + g
    at_lower = u <= lower
    at_upper = u >= upper
    stationarity = np.where(at_lower, np.minimum(r, 0.0), np.where(at_upper, np.maximum(r, 0.0), r))
    infeasible = np.maximum(lower - u, 0.0) + np.maximum(u - upper, 0.0)
    scale = max(
        float(np.abs(H).max()) * max(float(np.abs(u).max()), 1.0),
        float(np.abs(g).max()),
        1.0,
    )
    box = max(float(np.abs(upper - lower).max()), 1e-300)
    return max(float(np.abs(stationarity).max()) / scale, float(infeasible.max()) / box)


def solve_box_qp(
    H: np.ndarray,
    g: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    guess: np.ndarray | None = None,
    *,
    snap: float = 1e-4,
    tol: float = 1e-12,
    max_iter: int | None = None,
) -> BoxSolution:
    """The exact minimizer of ½uᵀHu + gᵀu on [lower, upper], from an approximate ``guess``.

    Pure numpy; nothing raises for finite H and g.

    Args:
        H: Hessian, (n, n), symmetric positive definite.
        g: linear term, (n,).
        lower: lower bounds, (n,), lower < upper.
        upper: upper bounds, (n,).
        guess: an approximate solution (ProxQP's); the unconstrained minimizer clipped
            to the box if None.
        snap: entries of the guess within ``snap`` × (upper − lower) of a bound start
            on it.
        tol: relative tolerance of the multiplier signs and of a zero step.
        max_iter: cap on active-set changes (default 10 n + 10).

    Returns:
        The :class:`BoxSolution`; every iterate is feasible, so even a capped run
        returns torques inside the limits.
    """
    n = g.shape[0]
    width = upper - lower
    if guess is None:
        guess = np.linalg.solve(H, -g)
    u = np.clip(np.asarray(guess, dtype=float), lower, upper)
    active = np.zeros(n, dtype=np.int8)
    active[u <= lower + snap * width] = _LOWER
    active[u >= upper - snap * width] = _UPPER
    scale = max(float(np.abs(H).max()) * max(float(np.abs(u).max()), 1.0), float(np.abs(g).max()))
    scale = max(scale, 1e-300)
    cap = 10 * n + 10 if max_iter is None else max_iter
    changes = 0
    while True:
        u = np.where(active == _LOWER, lower, np.where(active == _UPPER, upper, u))
        free = active == _FREE
        r = H.dot(u) + g
        step = np.zeros(n)
        if free.any():
            step[free] = np.linalg.solve(H[np.ix_(free, free)], -r[free])
        if np.abs(step).max() <= tol * max(float(np.abs(u).max()), float(width.max())):
            # at the minimizer on the current working set: polish, then check the signs
            u = u + step
            r = H.dot(u) + g
            multipliers = np.where(active == _LOWER, r, np.where(active == _UPPER, -r, np.inf))
            worst = int(np.argmin(multipliers))
            if multipliers[worst] >= -tol * scale or changes >= cap:
                break
            active[worst] = _FREE  # this bound pulls the wrong way: release it
            changes += 1
            continue
        # move towards the working-set minimizer until a bound blocks
        alpha, blocking, side = 1.0, -1, _FREE
        for i in np.flatnonzero(free & (step != 0.0)):
            bound, which = (lower[i], _LOWER) if step[i] < 0 else (upper[i], _UPPER)
            reach = (bound - u[i]) / step[i]
            if reach < alpha:
                alpha, blocking, side = max(reach, 0.0), int(i), which
        u = np.clip(u + alpha * step, lower, upper)
        if blocking >= 0:
            active[blocking] = side
            changes += 1
            if changes >= cap:
                break
    u = np.where(active == _LOWER, lower, np.where(active == _UPPER, upper, u))
    kkt = kkt_violation(H, g, lower, upper, u)
    labels = active.astype(int)
    u.setflags(write=False)
    labels.setflags(write=False)
    return BoxSolution(u, labels, changes, kkt, kkt <= 1e-9)


class BoxPolish:
    """The band test, the polish and the fallback of a torque QP with box ``lower`` ≤ u ≤ ``upper``.

    Args:
        lower: u_min in [N·m], (m,).
        upper: u_max in [N·m], (m,).
        unit: the multipliers' scale |H|·|u|max of the KKT tolerance.
    """

    def __init__(self, lower: np.ndarray, upper: np.ndarray, unit: float) -> None:
        self.lower, self.upper = lower, upper
        self.m = lower.shape[0]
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
        if u.shape[0] > FLOAT_LIMIT:
            band_lower, band_upper = self.band_arrays if own else self.band_of(lower, upper)
            return bool((u < band_lower).any() or (u > band_upper).any())
        # on Python floats: at small m cheaper than two numpy compares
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
        structure: RankOne | None,
        own_limits: bool,
    ) -> tuple[np.ndarray, SolveReport]:
        """(u, report): the exact minimizer from ProxQP's answer ``x`` (unclipped; the
        solver's own array), or ProxQP's clipped x if that fails.

        First :func:`guess` on the active set read off ``x`` (one matrix-vector product
        when every entry is on a bound, the common case at a corner). Only when that
        guess is wrong does :func:`solve_box_qp` iterate, from x clipped to the box.
        """
        if own_limits:
            exact = guess(H, g, self.limit_lists, self.band, x, self.unit, structure)
        else:
            width = POLISH_BAND * (upper - lower)
            band = (lower + width, upper - width)
            unit = float(np.abs(H).max()) * float(max(np.abs(lower).max(), np.abs(upper).max()))
            exact = guess(H, g, (lower, upper), band, x, unit, structure)
        if exact is None:
            u = np.minimum(np.maximum(x, lower), upper)
            solution = solve_box_qp(H, g, lower, upper, u, snap=POLISH_BAND)
            if not solution.converged:
                return u, SolveReport(scale=scale)
            exact = np.array(solution.u)
        # positional, by _make: a little cheaper than the keyword-aware constructor
        report = _make_report(("PROXQP_SOLVED", "polished", "PROXQP_SOLVED", scale, x.copy()))
        return exact, report

    def fallback(
        self,
        H: np.ndarray,
        g: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        x: np.ndarray,
        proxqp_status: str,
        scale: float,
    ) -> tuple[np.ndarray, SolveReport]:
        """(u, report) when ProxQP failed: the exact box solver from ProxQP's iterate
        ``x`` clipped to the box (or from nothing, if it is not finite)."""
        u = np.minimum(np.maximum(x, lower), upper)
        finite = bool(np.isfinite(u).all())
        exact = solve_box_qp(H, g, lower, upper, u if finite else None, snap=POLISH_BAND)
        status = "BOX_QP_SOLVED" if exact.converged else "BOX_QP_UNVERIFIED"
        report = SolveReport(status, "fallback", proxqp_status, scale, x.copy())
        return np.array(exact.u), report
