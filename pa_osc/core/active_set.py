"""The exact box-QP minimizer on a guessed active set, with its KKT certificate.

For the strictly convex box QP  min ½ uᵀHu + gᵀu  s.t.  lower ≤ u ≤ upper, a guess of
the active set (each entry free, on its lower or on its upper bound) gives a candidate:
the fixed entries on their bounds, the free ones from the reduced system
H_ff u_f = −g_f − H_fb u_b. It is *the* minimizer exactly when the KKT conditions hold:
the free entries lie in the box and the gradient r = H u + g pulls every fixed entry
against its bound (r_i ≥ 0 on a lower, r_i ≤ 0 on an upper bound, to a tolerance
relative to the data's scale). :class:`~pa_osc.core.qp.TorqueQP` reads the guess off
ProxQP's answer (entries within the polish band of a bound are on it) and polishes
with it.

Two implementations of the same arithmetic: :func:`guess_floats` on Python floats (at
N − 1 ≤ :data:`FLOAT_LIMIT` a numpy call on a short array costs more than the
arithmetic) and :func:`guess_arrays` with boolean masks and one reduced solve.

The torque QP's Hessian is the identity plus a rank-one term, H = α I − β w wᵀ
(H = P[1:, 1:] with P = I − n nᵀ, so w = n[1:]; docs/mathematics.md, "Torque QP
polish"). :func:`guess_rank_one` uses it: the reduced system is solved by
Sherman–Morrison in O(n) on Python floats, with no submatrix of H formed, and the
candidate is certified against the real H (every entry's KKT condition, the free ones'
included), so a wrong structure is refused, never returned.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

__all__ = [
    "FLOAT_LIMIT",
    "RankOne",
    "guess",
    "guess_arrays",
    "guess_floats",
    "guess_rank_one",
    "guess_two",
]

FLOAT_LIMIT = 4
"""Up to this many motors the guess runs on Python floats, above it on arrays."""


Floats = np.ndarray | Sequence[float]
"""A vector as an array or as a sequence of Python floats."""


class RankOne(NamedTuple):
    """The structure H = α I − β w wᵀ of a box QP's Hessian (α > 0, α − β‖w‖² > 0).

    Attributes:
        alpha: α.
        beta: β.
        w: w, (n,).
    """

    alpha: float
    beta: float
    w: np.ndarray


def guess(
    H: np.ndarray,
    g: np.ndarray,
    limits: tuple[np.ndarray, np.ndarray],
    band: tuple[np.ndarray, np.ndarray],
    u: np.ndarray,
    unit: float,
    structure: RankOne | None = None,
) -> np.ndarray | None:
    """The minimizer on ``u``'s active set if KKT holds there, else None.

    Args:
        H: Hessian, (n, n), symmetric positive definite.
        g: gradient at u = 0, (n,).
        limits: (lower, upper) bounds, each (n,).
        band: (lower + w, upper − w), the inner edges of the polish band, each (n,):
            an entry of ``u`` below the first or above the second is on its bound.
        u: ProxQP's (clipped) answer, (n,).
        unit: the multipliers' scale |H|·|u|max; the KKT tolerance is
            1e-12 (max|g| + unit).
        structure: H = α I − β w wᵀ, if known: above :data:`FLOAT_LIMIT` entries the
            O(n) :func:`guess_rank_one` is used.
    """
    if u.shape[0] <= FLOAT_LIMIT:
        return guess_floats(H, g, limits, band, u, unit)
    if structure is not None:
        return guess_rank_one(H, g, limits, band, u, unit, structure)
    return guess_arrays(H, g, limits, band, u, unit)


def guess_floats(
    H: np.ndarray,
    g: np.ndarray,
    limits: tuple[Floats, Floats],
    band: tuple[Floats, Floats],
    u: np.ndarray,
    unit: float,
) -> np.ndarray | None:
    """:func:`guess` on Python floats (small n): ``limits`` and ``band`` may be given as
    float lists (the torque QP keeps its own so); H and g are read once, and the loops
    are written out (at n ≤ 4 a generator or a numpy call costs more than the sums)."""
    values = u.tolist()
    low, high = _floats(limits[0]), _floats(limits[1])
    band_lower, band_upper = _floats(band[0]), _floats(band[1])
    rows, gradient = H.tolist(), g.tolist()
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
    tol = 1e-12 * (max(max(gradient), -min(gradient)) + unit)
    for i in range(n):
        side = sides[i]
        if side:
            row, r = rows[i], gradient[i]
            for j in range(n):
                r += row[j] * values[j]
            if (side < 0 and r < -tol) or (side > 0 and r > tol):
                return None  # a bound that pulls the wrong way: not the optimum
    return np.array(values)


def guess_two(
    H: np.ndarray,
    g: np.ndarray,
    limits: tuple[Floats, Floats],
    band: tuple[Floats, Floats],
    u: np.ndarray,
    unit: float,
) -> np.ndarray | None:
    """:func:`guess_floats` for two entries (the PA²'s motors), written out: the same
    candidate and certificate without loops or lists (at least one entry is in the
    band, as where the torque QP polishes)."""
    (h00, h01), (h10, h11) = H.tolist()
    g0, g1 = g.tolist()
    x0, x1 = u.tolist()
    (low0, low1), (high0, high1) = _floats(limits[0]), _floats(limits[1])
    (band_low0, band_low1), (band_high0, band_high1) = _floats(band[0]), _floats(band[1])
    side0 = -1 if x0 < band_low0 else (1 if x0 > band_high0 else 0)
    side1 = -1 if x1 < band_low1 else (1 if x1 > band_high1 else 0)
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
    if (side0 < 0 and r0 < -tol) or (side0 > 0 and r0 > tol):
        return None  # a bound that pulls the wrong way: not the optimum
    if (side1 < 0 and r1 < -tol) or (side1 > 0 and r1 > tol):
        return None
    return np.array((v0, v1))


def _floats(values: Floats) -> Sequence[float]:
    return values.tolist() if isinstance(values, np.ndarray) else values


def guess_arrays(
    H: np.ndarray,
    g: np.ndarray,
    limits: tuple[np.ndarray, np.ndarray],
    band: tuple[np.ndarray, np.ndarray],
    u: np.ndarray,
    unit: float,
) -> np.ndarray | None:
    """:func:`guess` with boolean masks and one reduced solve (large n)."""
    lower, upper = limits
    on_lower = u < band[0]
    on_upper = u > band[1]
    v = np.where(on_lower, lower, u)
    np.copyto(v, upper, where=on_upper)
    free = np.flatnonzero(~(on_lower | on_upper)).tolist()
    if free:
        v[free] = 0.0
        # H_ff v_f = −g_f − H_fb v_b, with v_f = 0 in the product
        rhs = -g[free] - H[free].dot(v)
        if len(free) <= 2:  # the usual case at a corner: closed form on floats
            values = _solve_small(H, free, rhs.tolist())
        else:
            values = np.linalg.solve(H[np.ix_(free, free)], rhs).tolist()
        low, high = lower.tolist(), upper.tolist()
        for i, value in zip(free, values, strict=True):
            if not low[i] <= value <= high[i]:
                return None  # a free entry outside the box
        v[free] = values
    r = H.dot(v)
    r += g
    tol = 1e-12 * (max(g.max().item(), -g.min().item()) + unit)
    if (r[on_lower] < -tol).any() or (r[on_upper] > tol).any():
        return None  # a bound that pulls the wrong way: not the optimum
    return v


def guess_rank_one(
    H: np.ndarray,
    g: np.ndarray,
    limits: tuple[Floats, Floats],
    band: tuple[Floats, Floats],
    u: np.ndarray,
    unit: float,
    structure: RankOne,
) -> np.ndarray | None:
    """:func:`guess` for H = α I − β w wᵀ: the reduced solve in O(n), certified on ``H``.

    On the free entries f, with the fixed ones v_b on their bounds,
    (α I − β w_f w_fᵀ) v_f = ρ with ρ = −g_f + β w_f (w_b · v_b), whose solution by
    Sherman–Morrison is v_f = ρ/α + w_f β (w_f · ρ) / (α (α − β‖w_f‖²)): sums over the
    entries, on Python floats, with no submatrix of H. Then r = H v + g from the real
    ``H`` (one product): every free |r_i| and every fixed entry's multiplier sign must
    pass the tolerance, so the answer is the minimizer of the QP given, whatever
    ``structure`` claimed.
    """
    alpha, beta, w = structure
    values, ws, gradient = u.tolist(), w.tolist(), g.tolist()
    low, high = _floats(limits[0]), _floats(limits[1])
    band_lower, band_upper = _floats(band[0]), _floats(band[1])
    n = len(values)
    sides = [0] * n  # −1 on the lower bound, +1 on the upper, 0 free
    free = []
    fixed_dot = 0.0  # w_b · v_b
    for i in range(n):
        value = values[i]
        if value < band_lower[i]:
            value = values[i] = low[i]
            sides[i] = -1
            fixed_dot += ws[i] * value
        elif value > band_upper[i]:
            value = values[i] = high[i]
            sides[i] = 1
            fixed_dot += ws[i] * value
        else:
            free.append(i)
    if free:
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
    tol = 1e-12 * (max(max(gradient), -min(gradient)) + unit)
    for i in range(n):
        side, r = sides[i], residual[i]
        if side < 0:
            if r < -tol:
                return None  # a bound that pulls the wrong way: not the optimum
        elif side > 0:
            if r > tol:
                return None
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
