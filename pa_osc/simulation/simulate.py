"""Closed-loop simulation: a controller against the true plant, recorded as a Rollout."""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from pa_osc.core.controller import OperationalSpaceController
from pa_osc.core.model import RobotModel
from pa_osc.errors import ConfigError, preview
from pa_osc.signals import Interrupted, signal_name
from pa_osc.simulation.integration import IntegrationWarning, Integrator
from pa_osc.simulation.plant import Plant
from pa_osc.simulation.rollout import Rollout, RolloutBuffer

if TYPE_CHECKING:
    from pa_osc.config.cyclic_scenario import CyclicScenario
    from pa_osc.config.scenario import Scenario
    from pa_osc.core.controller import ControlStep

__all__ = ["SimulationFailedWarning", "SingularityWarning", "simulate", "singular_stall"]

SINGULAR_SIGMA = 1e-3
"""σ_min(J) below this counts as a constrained singularity."""
STALL_ERROR = 1e-3
"""A final ‖e‖ above this [m] at a singularity counts as a stall."""


class SingularityWarning(UserWarning):
    """The run ended with e ≠ 0 at a constrained singularity (J rank-deficient)."""


class SimulationFailedWarning(UserWarning):
    """The controller raised or the plant diverged: the run stopped early (see meta["error"])."""


def simulate(
    scenario: Scenario | CyclicScenario | str | os.PathLike[str],
    *,
    plant: Plant | None = None,
    progress: bool = False,
    on_step: Callable[[ControlStep], None] | Callable[[Any], None] | None = None,
) -> Rollout:
    """Run ``scenario`` in closed loop against the original dynamics (eq. 2).

    The controller runs every ``scenario.dt`` seconds and its torques are held
    (zero-order hold) while the plant advances by RK4: ``scenario.substeps`` steps per
    period, or as many as the period needs under ``substeps: auto`` (see
    :class:`~pa_osc.simulation.integration.Integrator`; the count used is the extra
    channel ``substeps``). Each period calls the lean
    :meth:`~pa_osc.core.controller.OperationalSpaceController.torques`
    and records its :meth:`~pa_osc.core.controller.OperationalSpaceController.diagnostics`
    (the same numbers :meth:`~pa_osc.core.controller.OperationalSpaceController.step`
    returns); the full :class:`ControlStep` is built only for ``on_step``.

    Nothing computed is lost: if the controller raises, or the plant's state becomes
    non-finite, the run stops there and the rollout holds every row before the failure,
    with ``meta["error"] = {"type", "message", "t"}`` (the exception's class name, its
    message, the time [s] of the failed step) and a :class:`SimulationFailedWarning`.
    Ctrl-C (or SIGTERM/SIGHUP under :func:`pa_osc.signals.stop_on_signals`) raises
    :class:`pa_osc.signals.Interrupted`, whose ``partial`` is the rollout of the rows
    computed so far (``meta["stopped"]`` names the signal).
    ``meta`` also records the integrator's report (``p1_drift_max``,
    ``energy_residual_max``, ``substeps_max``, ...); a drift past
    :data:`~pa_osc.simulation.integration.P1_DRIFT_BOUND` warns
    (:class:`~pa_osc.simulation.integration.IntegrationWarning`).

    A :class:`~pa_osc.config.cyclic_scenario.CyclicScenario` (a floating base or named
    passive joints) runs in :func:`~pa_osc.simulation.cyclic.simulate_cyclic` instead
    (``on_step`` then receives its
    :class:`~pa_osc.core.cyclic_controller.CyclicDiagnostics`; ``plant`` must be None).
    With ``scenario.friction_compensation`` the robot config's ``friction:`` on the
    active joints is added to the QP's torques and the sum clipped to the torque box
    (:class:`~pa_osc.simulation.compensation.FrictionFeedForward`); the controller itself
    is unchanged.

    Args:
        scenario: the case to run, or its YAML file, or the name of a shipped one.
        plant: the true plant; default the scenario's robot without friction.
        progress: show a progress bar (tqdm) on the terminal.
        on_step: called with every :class:`ControlStep` (its exceptions propagate).

    Returns:
        The rollout, one row per control step from t = 0 to t = duration (or to the
        failure).
    """
    if isinstance(scenario, (str, os.PathLike)):  # a file or a shipped name
        from pa_osc.config.cyclic_scenario import load_scenario

        scenario = load_scenario(scenario)
    if not hasattr(scenario, "make_controller"):
        raise ConfigError(
            f"scenario must be a Scenario, a scenario YAML file or a shipped name "
            f"(e.g. 'pa2_stabilization'), got {type(scenario).__name__} {preview(scenario)}"
        )
    if not isinstance(scenario.robot, RobotModel):
        from pa_osc.simulation.cyclic import simulate_cyclic

        return simulate_cyclic(scenario, on_step=on_step)
    plant = plant or Plant(scenario.robot)
    controller = scenario.make_controller()
    if scenario.friction_compensation:
        controller = _compensated(scenario, controller)
    controller.reset()
    steps = scenario.steps
    dt = scenario.dt
    buffer = RolloutBuffer(steps + 1, scenario.robot.n, extra={"substeps": ()})
    q = scenario.q0.copy()
    dq = np.asarray(scenario.dq0, dtype=float).copy()
    integrator = Integrator(plant, dt, scenario.substeps, q, dq)
    error: dict[str, object] | None = None
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=steps + 1, unit="step", desc=scenario.name, mininterval=0.5)
    # the operational-space controller itself hands over a lean record (σ_min, ‖e‖ and
    # the saturation follow for the whole run at once); wrappers give diagnostics
    lean = type(controller) is OperationalSpaceController
    take: Callable[[], Any] = controller.record if lean else controller.diagnostics
    store: Callable[..., None] = buffer.append_record if lean else buffer.append_step
    wall = time.perf_counter()
    stopped: KeyboardInterrupt | None = None
    try:
        for k in range(steps + 1):
            t = k * dt
            try:
                u = controller.torques(t, q, dq)  # the lean step; its numbers follow
                d = take()
            except Exception as exc:  # recorded in meta, warned below
                error = _error(exc, t)
                break
            failure = None
            used = 0
            if k < steps:
                try:
                    q_next, dq_next = integrator.advance(q, dq, u, t)
                except Exception as exc:  # recorded in meta, warned below
                    failure = exc
                used = integrator.last_substeps
            store(q, dq, d, substeps=used)
            if on_step is not None:
                step = controller.last  # built on demand from what torques() kept
                if step is not None:
                    on_step(step)
            if bar is not None:
                bar.update(1)
            if failure is not None:
                error = _error(failure, t)
                break
            if k < steps:
                q, dq = q_next, dq_next
    except KeyboardInterrupt as stop:  # Ctrl-C or a stop signal: keep the rows computed
        stopped = stop
    finally:
        if bar is not None:
            bar.close()
    if lean:
        buffer.complete_records(controller.saturated)
    report = integrator.report()
    meta = _meta(scenario, time.perf_counter() - wall)
    meta.update(report.as_meta())
    if error is not None:
        meta["error"] = error
    if stopped is not None:
        meta["stopped"] = signal_name(stopped)
    rollout = buffer.freeze(meta=meta)
    if stopped is not None:
        raise Interrupted(stopped, rollout) from None
    if error is not None:
        warnings.warn(
            f"the simulation of {scenario.name!r} stopped at t = {error['t']:.6g} s: "
            f"{error['type']}: {error['message']}; the rollout holds the {len(rollout)} "
            "rows computed before it (meta['error'] says what failed)",
            SimulationFailedWarning,
            stacklevel=2,
        )
    drift = report.drift_message()
    if drift:
        warnings.warn(drift, IntegrationWarning, stacklevel=2)
    stall = singular_stall(rollout)
    if stall:
        warnings.warn(stall, SingularityWarning, stacklevel=2)
    return rollout


def _compensated(scenario: Scenario, controller: Any) -> Any:
    """``controller`` with the robot config's friction fed forward on the active joints."""
    from pa_osc.config.scenario_checks import compensation_friction
    from pa_osc.simulation.compensation import FrictionFeedForward

    # Scenario refuses friction_compensation without the robot config's friction:
    model = compensation_friction(scenario.robot, "friction_compensation")
    return FrictionFeedForward.of(
        controller, model, controller.torque_limits, scenario.friction_compensation_error
    )


def _error(exc: BaseException, t: float) -> dict[str, object]:
    """The agreed ``meta["error"]`` record of a failure at time ``t`` [s]."""
    return {"type": type(exc).__name__, "message": str(exc), "t": float(t)}


def run_settings(scenario: Scenario | CyclicScenario) -> dict[str, object]:
    """The run's settings as rollout metadata: law, QP, timing and task (both kinds of
    scenario)."""
    return {
        "law": scenario.law,
        "qp_mode": scenario.qp.mode,
        "r": scenario.qp.r,
        "dt": scenario.dt,
        "substeps": scenario.substeps,
        "duration": scenario.duration,
        "task": type(scenario.task).__name__,
        "setpoint": bool(scenario.task.is_setpoint),
    }


def _meta(scenario: Scenario, wall_time: float) -> dict[str, object]:
    robot = scenario.robot
    return {
        "source": "simulation",
        "scenario": scenario.name,
        "scenario_file": scenario.source,
        "robot_name": robot.name,
        "robot_urdf": robot.urdf,
        "ee_frame": robot.ee_frame,
        "convention": robot.config.convention if robot.config else "",
        **run_settings(scenario),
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
