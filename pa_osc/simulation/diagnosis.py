"""What a finished rollout says about itself: divergence, the error reported, the failure.

Pure functions of a :class:`~pa_osc.simulation.rollout.Rollout` (no printing, no files),
like :func:`pa_osc.simulation.simulate.singular_stall`; the CLI prints what they return.

Runs with a momentum p1 ≠ 0 (docs/mathematics.md, "Non-zero momentum"): :func:`hold_summary`
for how long a hover held its tip, :func:`momentum_diagnosis` for the message a lost run
deserves.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from pa_osc.simulation.rollout import Rollout

__all__ = [
    "DIVERGE_ERROR",
    "DIVERGE_GROWTH",
    "DIVERGE_SATURATION",
    "P1_DRIFT",
    "HoldSummary",
    "ReportedError",
    "divergence",
    "failure",
    "hold_summary",
    "momentum_diagnosis",
    "momentum_drift",
    "reported_error",
]

DIVERGE_GROWTH = 2.0
"""The final ‖e‖ must exceed this multiple of the initial ‖e‖ to count as growing."""
DIVERGE_ERROR = 1e-3
"""... and exceed this [m] (a run that starts on its reference is not 'growing' from 0)."""
DIVERGE_SATURATION = 0.5
"""... while at least this fraction of the steps has a motor at its torque limit."""


P1_DRIFT = 1e-6
"""Largest change of p1 [kg·m²/s] a simulation may show before it is called inaccurate.

The true plant conserves p1 (joint 1 is passive and the arm is horizontal); the paper's
cases at dt = 1 ms keep it within 3.1e-9 kg·m²/s."""


def momentum_drift(rollout: Rollout) -> str:
    """A message if p1 changed by more than :data:`P1_DRIFT` over a simulation, else ''.

    p1 is conserved by the frictionless plant, so its change is integration error: a
    control period too long for RK4 (``dt: 0.3`` once drifted by 36.7 kg·m²/s).
    Only for simulations: friction on a rig or a plant with friction changes p1 for real.
    """
    rows = rollout.first_nonfinite()
    if rows is not None:
        rollout = rollout.head(rows)
    if len(rollout) < 2:
        return ""
    change = np.abs(np.asarray(rollout.p1) - float(rollout.p1[0]))
    worst = int(np.argmax(change))
    if not change[worst] > P1_DRIFT:
        return ""
    dt = rollout.meta.get("dt")
    period = f" (dt = {dt:g} s" if isinstance(dt, (int, float)) else " ("
    substeps = rollout.meta.get("substeps")
    if isinstance(substeps, int):
        period += f", {substeps} RK4 step{'s' if substeps > 1 else ''} per period"
    period += ")"
    return (
        f"p1, the momentum the true plant conserves, drifted by {change[worst]:.3g} kg·m²/s "
        f"by t = {float(rollout.t[worst]):.4g} s: the integration is too coarse{period}; "
        "shorten dt or raise substeps"
    )


def divergence(rollout: Rollout) -> str:
    """A message if the run diverged, else ''.

    The run diverged when its final ‖e‖ is above both :data:`DIVERGE_ERROR` and
    :data:`DIVERGE_GROWTH` × the initial ‖e‖ while the motors saturate (any active
    joint at its limit) in at least :data:`DIVERGE_SATURATION` of the steps: the
    torque limits cannot hold the arm on its task. Rows from the first non-finite
    state on are left out (they are reported by :func:`failure`).
    """
    rows = rollout.first_nonfinite()
    if rows is not None:
        rollout = rollout.head(rows)
    if len(rollout) < 2:
        return ""
    start, end = float(rollout.err[0]), float(rollout.err[-1])
    if not (end > DIVERGE_ERROR and end > DIVERGE_GROWTH * start):
        return ""
    saturated = float(np.mean(np.any(rollout.saturated, axis=1))) if rollout.n > 1 else 0.0
    if saturated < DIVERGE_SATURATION:
        return ""
    return (
        f"the run diverged: ‖e‖ grew from {start:.3g} m at t = {float(rollout.t[0]):.3g} s "
        f"to {end:.3g} m at t = {float(rollout.t[-1]):.3g} s while a motor was at its torque "
        f"limit in {100 * saturated:.0f}% of the steps; the limits cannot hold this task — "
        "lower the gains, raise torque_limit, start nearer the target or slow the reference"
    )


class ReportedError(NamedTuple):
    """The task error the summary quotes at a fixed time.

    Attributes:
        time: when ‖e‖ was read [s]: min(``at``, the run's end).
        error: ‖e‖ there [m].
        at_end: True when the run ended before ``at`` (so ``time`` is its end).
    """

    time: float
    error: float
    at_end: bool


def reported_error(rollout: Rollout, at: float = 10.0) -> ReportedError:
    """‖e‖ at ``at`` seconds [s], or at the end if the run is shorter (then ``at_end``)."""
    end = float(rollout.t[-1])
    if end < at:
        return ReportedError(end, rollout.final_error(), True)
    return ReportedError(at, rollout.error_at(at), False)


def failure(rollout: Rollout) -> str:
    """One line on why the run stopped early, or '' when it ran to its end.

    Reads ``rollout.meta["error"]`` (``{"type", "message", "t"}``, set by the
    simulation when a step failed) and, failing that, the first non-finite state.
    """
    error: Any = rollout.meta.get("error")
    if isinstance(error, dict):
        when = error.get("t")
        at = f" at t = {float(when):.4g} s" if isinstance(when, (int, float)) else ""
        kind = error.get("type") or "error"
        return f"the run failed{at}: {kind}: {error.get('message', '')}".rstrip(": ")
    if error:
        return f"the run failed: {error}"
    row = rollout.first_nonfinite()
    if row is not None:
        return (
            f"the state became non-finite at t = {float(rollout.t[row]):.4g} s "
            f"(row {row} of {len(rollout)}): the integration diverged; shorten dt or "
            "raise substeps, or lower the gains"
        )
    return ""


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
