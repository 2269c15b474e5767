"""Runs with a momentum p1 ≠ 0: how long the tip held, and why a run was lost.

Pure functions of a :class:`~pa_osc.simulation.rollout.Rollout`
(docs/mathematics.md, "Non-zero momentum"): :func:`hold_summary` for a hover,
:func:`momentum_diagnosis` for the message a lost run deserves.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from pa_osc.simulation.rollout import Rollout

__all__ = ["HoldSummary", "hold_summary", "momentum_diagnosis"]

SINGULAR = 1e-3
"""σ_min(J) [m] below which a posture counts as a constrained singularity."""


class HoldSummary(NamedTuple):
    """How a run held its tip within ``tolerance`` of the reference.

    Attributes:
        tolerance: the radius in [m].
        held_from: the time [s] from which ‖e‖ < tolerance to the end, or None.
        held_for: duration [s] of that final stretch (0 if the run ends outside).
        longest: the longest stretch [s] with ‖e‖ < tolerance.
        p1: the momentum at the end in [kg·m²/s].
        min_sigma: min σ_min(J) over the run in [m] (→ 0 at a constrained singularity).
        max_speed: max |q̇| over the run in [rad/s].
    """

    tolerance: float
    held_from: float | None
    held_for: float
    longest: float
    p1: float
    min_sigma: float
    max_speed: float


def _error(run: Rollout) -> np.ndarray:
    return np.linalg.norm(np.asarray(run.x_des) - np.asarray(run.x), axis=1)


def hold_summary(run: Rollout, tolerance: float = 1e-4) -> HoldSummary:
    """Where and for how long ‖e‖ stayed below ``tolerance`` [m]."""
    t = np.asarray(run.t)
    inside = _error(run) < tolerance
    edges = np.diff(np.concatenate([[0], inside.astype(np.int8), [0]]))
    starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
    longest = max(
        (float(t[end - 1] - t[start]) for start, end in zip(starts, ends, strict=True)), default=0.0
    )
    held_from: float | None = None
    held_for = 0.0
    if inside.size and inside[-1]:
        held_from = float(t[starts[-1]])
        held_for = float(t[-1]) - held_from
    return HoldSummary(
        tolerance,
        held_from,
        held_for,
        longest,
        float(np.asarray(run.p1)[-1]),
        float(np.min(run.sigma_min)),
        float(np.max(np.abs(run.dq))),
    )


def momentum_diagnosis(run: Rollout, goal: float, tolerance: float = 1e-9) -> str | None:
    """Why a run with p1 ≠ 0 ended with ‖e‖ > ``goal`` [m], or None if nothing to say.

    Names p1, the time the error last left ``goal`` and, when the arm passed a
    constrained singularity (σ_min(J) < 1e-3 m), where: a law that carries p1 at a
    singularity needs an unbounded speed there.
    """
    p1 = float(np.asarray(run.p1)[0])
    error = _error(run)
    if abs(p1) <= tolerance or error.size == 0 or error[-1] <= goal:
        return None
    t = np.asarray(run.t)
    inside = np.nonzero(error <= goal)[0]
    lost = float(t[inside[-1] + 1]) if inside.size and inside[-1] + 1 < t.size else float(t[0])
    message = (
        f"the run carried p1 = {p1:.4g} kg·m²/s and ended {error[-1]:.3g} m from the "
        f"reference (goal {goal:g} m); the error last exceeded the goal from t = {lost:.3f} s"
    )
    sigma = np.asarray(run.sigma_min)
    low = np.nonzero(sigma < SINGULAR)[0]
    if low.size:
        message += (
            f"; σ_min(J) fell to {float(np.min(sigma)):.2g} m at t = {float(t[low[0]]):.3f} s: "
            "at a constrained singularity the momentum needs an unbounded speed"
        )
    else:
        message += f"; σ_min(J) stayed ≥ {float(np.min(sigma)):.2g} m (check the torque limits)"
    return message
