"""Closed-loop simulation: a controller against the true plant, recorded as a Rollout."""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from pa_osc.simulation.plant import Plant
from pa_osc.simulation.rollout import Rollout, RolloutBuffer

if TYPE_CHECKING:
    from pa_osc.config.scenario import Scenario
    from pa_osc.core.controller import ControlStep

__all__ = ["SingularityWarning", "simulate", "singular_stall"]

SINGULAR_SIGMA = 1e-3
"""σ_min(J) below this counts as a constrained singularity."""
STALL_ERROR = 1e-3
"""A final ‖e‖ above this [m] at a singularity counts as a stall."""


class SingularityWarning(UserWarning):
    """The run ended with e ≠ 0 at a constrained singularity (J rank-deficient)."""


def simulate(
    scenario: Scenario,
    *,
    plant: Plant | None = None,
    progress: bool = False,
    on_step: Callable[[ControlStep], None] | None = None,
) -> Rollout:
    """Run ``scenario`` in closed loop against the original dynamics (eq. 2).

    The controller runs every ``scenario.dt`` seconds and its torques are held
    (zero-order hold) while the plant advances by ``scenario.substeps`` RK4 steps.
    Each period calls the lean :meth:`~pa_osc.core.controller.OperationalSpaceController.torques`
    and records its :meth:`~pa_osc.core.controller.OperationalSpaceController.diagnostics`
    (the same numbers :meth:`~pa_osc.core.controller.OperationalSpaceController.step`
    returns); the full :class:`ControlStep` is built only for ``on_step``.

    Args:
        scenario: the case to run.
        plant: the true plant; default the scenario's robot without friction.
        progress: show a progress bar (tqdm) on the terminal.
        on_step: called with every :class:`ControlStep`.

    Returns:
        The rollout, one row per control step from t = 0 to t = duration.
    """
    plant = plant or Plant(scenario.robot)
    controller = scenario.make_controller()
    controller.reset()
    steps = scenario.steps
    dt, substeps = scenario.dt, int(scenario.substeps)
    buffer = RolloutBuffer(steps + 1, scenario.robot.n)
    q = scenario.q0.copy()
    dq = np.asarray(scenario.dq0, dtype=float).copy()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=steps + 1, unit="step", desc=scenario.name, mininterval=0.5)
    wall = time.perf_counter()
    try:
        for k in range(steps + 1):
            t = k * dt
            u = controller.torques(t, q, dq)  # the lean step; its numbers follow
            d = controller.diagnostics()
            buffer.append(
                t=t,
                q=q,
                dq=dq,
                u=u,
                tau_osc=d.tau_osc,
                x=d.x,
                x_des=d.x_des,
                err=d.err,
                p1=d.p1,
                sigma_min=d.sigma_min,
                qp_iters=d.qp_iterations,
                qp_status=d.qp_status,
                saturated=d.saturated,
                step_time=d.compute_time,
            )
            if on_step is not None:
                step = controller.last  # built on demand from what torques() kept
                if step is not None:
                    on_step(step)
            if k < steps:
                q, dq = plant.step(q, dq, u, dt, substeps)
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    rollout = buffer.freeze(meta=_meta(scenario, time.perf_counter() - wall))
    stall = singular_stall(rollout)
    if stall:
        warnings.warn(stall, SingularityWarning, stacklevel=2)
    return rollout


def _meta(scenario: Scenario, wall_time: float) -> dict[str, object]:
    robot = scenario.robot
    task = scenario.task
    return {
        "source": "simulation",
        "scenario": scenario.name,
        "scenario_file": scenario.source,
        "robot_name": robot.name,
        "robot_urdf": robot.urdf,
        "ee_frame": robot.ee_frame,
        "convention": robot.config.convention if robot.config else "",
        "law": scenario.law,
        "qp_mode": scenario.qp.mode,
        "r": scenario.qp.r,
        "dt": scenario.dt,
        "substeps": scenario.substeps,
        "duration": scenario.duration,
        "task": type(task).__name__,
        "setpoint": bool(task.is_setpoint),
        "torque_limits": [np.asarray(v).tolist() for v in scenario.torque_limits or ()],
        "wall_time": wall_time,
        "paper": dict(scenario.paper),
    }


def singular_stall(rollout: Rollout) -> str:
    """A message if the run ended with e ≠ 0 at a constrained singularity, else ''.

    The run stalls when the final ‖e‖ exceeds :data:`STALL_ERROR` while σ_min(J)
    is below :data:`SINGULAR_SIGMA`; the message names when σ_min(J) last crossed
    below the threshold and the configuration there.
    """
    if len(rollout) == 0:
        return ""
    if rollout.err[-1] <= STALL_ERROR or rollout.sigma_min[-1] >= SINGULAR_SIGMA:
        return ""
    above = np.nonzero(rollout.sigma_min >= SINGULAR_SIGMA)[0]
    index = int(above[-1] + 1) if above.size else 0
    index = min(index, len(rollout) - 1)
    q = ", ".join(f"{v:.4f}" for v in rollout.q[index])
    return (
        f"the run ended {rollout.err[-1]:.3g} m from the target at a constrained "
        f"singularity: σ_min(J) = {rollout.sigma_min[-1]:.2e} since t = {rollout.t[index]:.3f} s, "
        f"at q = [{q}] rad; the PD law (eq. 15) can settle where J is rank-deficient — "
        "try the inverse-dynamics law, another initial posture, or another convention"
    )
