"""What a finished rollout says about itself: divergence, the error reported, the failure.

Pure functions of a :class:`~pa_osc.simulation.rollout.Rollout` (no printing, no files),
like :func:`pa_osc.simulation.simulate.singular_stall`; the CLI prints what they return.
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
    "ReportedError",
    "divergence",
    "failure",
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
