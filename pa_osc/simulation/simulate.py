"""Closed-loop simulation: a controller against the true plant, recorded as a Rollout.

One :func:`simulate` for every scenario. A PA^(N-1) arm runs on
:class:`~pa_osc.simulation.integration.Integrator` (RK4 with the float fast path of a
PA², ``substeps: auto``, the p1 and energy watch). Any other robot (a floating base or
named passive joints) runs on :class:`~pa_osc.simulation.integration.GroupPlant`
(RKMK4 on the configuration's Lie group) and records the same ``.npz`` format:
q (T, nq), dq (T, nv), u (T, m), tau_osc (T, nv), x and x_des (T, d), p1 = ‖S M v‖, plus
the extras ``base_pose`` (T, 7: x, y, z, qx, qy, qz, qw of the root body in the world),
``centroidal_momentum`` (T, 6: Pinocchio's, linear then angular) and ``substeps``;
``meta`` adds ``kind: "cyclic"``, ``base``, ``nq``, ``nv``, ``k``, ``passive_joints``,
``actuated_joints``, ``task_dim``, ``urdf_path`` and ``package_dirs`` (for meshes).
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from pa_osc.core.controller import OperationalSpaceController
from pa_osc.errors import ConfigError, preview
from pa_osc.signals import Interrupted, signal_name
from pa_osc.simulation.integration import GroupPlant, IntegrationWarning, Integrator
from pa_osc.simulation.plant import Plant
from pa_osc.simulation.rollout import Rollout
from pa_osc.simulation.rollout_buffer import RolloutBuffer

if TYPE_CHECKING:
    from pa_osc.config.scenario import Scenario
    from pa_osc.core.controller import ControlStep
    from pa_osc.core.model import RobotModel
    from pa_osc.core.step_work import StepDiagnostics

__all__ = ["SimulationFailedWarning", "SingularityWarning", "simulate", "singular_stall"]

SINGULAR_SIGMA = 1e-3
"""σ_min(J) below this counts as a constrained singularity."""
STALL_ERROR = 1e-3
"""A final ‖e‖ above this [m] at a singularity counts as a stall."""
STALL_BAND = 0.05
"""A run has settled from the row on after which ‖e‖ stays within this fraction of its
final value."""


class SingularityWarning(UserWarning):
    """The run ended with e ≠ 0 at a constrained singularity (J rank-deficient)."""


class SimulationFailedWarning(UserWarning):
    """The controller raised or the plant diverged: the run stopped early (see meta["error"])."""


def simulate(
    scenario: Scenario | str | os.PathLike[str],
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

    A scenario whose robot is not a PA^(N-1) arm (a floating base or named passive
    joints) runs on the configuration's Lie group instead (:class:`GroupPlant`, RKMK4)
    (``on_step`` then receives its
    :class:`~pa_osc.core.step_work.StepDiagnostics`; ``plant`` must be None).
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
        from pa_osc.config.scenario import Scenario

        scenario = Scenario.from_yaml(scenario)
    if not hasattr(scenario, "make_controller"):
        raise ConfigError(
            f"scenario must be a Scenario, a scenario YAML file or a shipped name "
            f"(e.g. 'pa2_stabilization'), got {type(scenario).__name__} {preview(scenario)}"
        )
    if not scenario.robot.planar_chain:
        return _simulate_on_group(scenario, on_step=on_step)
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
    # a controller whose step is the operational-space controller's own hands over a
    # lean record (σ_min, ‖e‖ and the saturation follow for the whole run at once);
    # wrappers and controllers with a step of their own give diagnostics
    lean = getattr(type(controller), "torques", None) is OperationalSpaceController.torques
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


def run_settings(scenario: Scenario) -> dict[str, object]:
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
    """A message if the run settled with e ≠ 0 at a constrained singularity, else ''.

    The run stalls when its final ‖e‖ exceeds :data:`STALL_ERROR` and σ_min(J) is below
    :data:`SINGULAR_SIGMA` either at its end or somewhere in its settled tail: the
    trailing rows whose ‖e‖ stays within :data:`STALL_BAND` × the final ‖e‖ of it. (A
    PD arm can stall without resting at the singularity: the tip stays put while the arm
    rocks through it, σ_min(J) dipping to 1e-8 and back.) The message names the final
    error, the law's likely cause and the times: when σ_min(J) last crossed below the
    threshold and the configuration there (ending at the singularity), or when the
    error settled and when σ_min(J) was least (passing through it).
    """
    if len(rollout) == 0 or not rollout.err[-1] > STALL_ERROR:
        return ""
    sigma = np.asarray(rollout.sigma_min, dtype=float)
    err = np.asarray(rollout.err, dtype=float)
    final = float(err[-1])
    advice = _stall_advice(str(rollout.meta.get("law", "pd")))
    if sigma[-1] < SINGULAR_SIGMA:
        above = np.nonzero(sigma >= SINGULAR_SIGMA)[0]
        index = min(int(above[-1] + 1) if above.size else 0, len(rollout) - 1)
        q = ", ".join(f"{v:.4f}" for v in rollout.q[index])
        return (
            f"the run ended {final:.3g} m from the target at a constrained "
            f"singularity: σ_min(J) = {sigma[-1]:.2e} since t = {rollout.t[index]:.3f} s, "
            f"at q = [{q}] rad; {advice}"
        )
    moved = np.nonzero(~(np.abs(err - final) <= STALL_BAND * final))[0]
    settled = int(moved[-1] + 1) if moved.size else 0
    tail = sigma[settled:]
    if not tail.size or not np.nanmin(tail) < SINGULAR_SIGMA:
        return ""
    least = settled + int(np.nanargmin(tail))
    below = float(np.mean(tail < SINGULAR_SIGMA))
    q = ", ".join(f"{v:.4f}" for v in rollout.q[least])
    return (
        f"the run ended {final:.3g} m from the target, stalled there since "
        f"t = {rollout.t[settled]:.3f} s (‖e‖ within {100 * STALL_BAND:g}% of its final "
        f"value) at a constrained singularity it keeps passing: σ_min(J) fell to "
        f"{sigma[least]:.2e} at t = {rollout.t[least]:.3f} s, at q = [{q}] rad, and was "
        f"below {SINGULAR_SIGMA:g} in {100 * below:.1f}% of the steps since; {advice}"
    )


def _stall_advice(law: str) -> str:
    """Why the ``law`` (``"pd"`` or ``"id"``) can stall at a constrained singularity, and
    what to try."""
    if law == "id":
        return (
            "along the singular direction the inverse-dynamics law (eq. 20, robust Λ) "
            "commands only a fraction of the task acceleration — try another initial "
            "posture, another convention, or a reference that avoids the singularity"
        )
    return (
        "the PD law (eq. 15) can settle where J is rank-deficient — "
        "try the inverse-dynamics law, another initial posture, or another convention"
    )


def _simulate_on_group(
    scenario: Scenario,
    *,
    plant: GroupPlant | None = None,
    on_step: Any = None,
) -> Rollout:
    """Run ``scenario`` in closed loop (zero-order hold, RKMK4) and record it.

    Args:
        scenario: the case.
        plant: the true plant; default the scenario's robot.
        on_step: called with the :class:`StepDiagnostics` of every control step.

    Returns:
        The rollout (see the module docstring for its channels, extras and meta). A
        controller or plant failure stops the run: the rows before it are kept and
        ``meta["error"]`` says what failed (with a :class:`SimulationFailedWarning`).
    """
    robot = scenario.robot
    plant = plant or GroupPlant(robot)
    controller = scenario.make_controller()
    steps = scenario.steps
    q = np.array(scenario.q0, dtype=float)
    v = np.array(scenario.dq0, dtype=float)
    rows: dict[str, list[Any]] = {name: [] for name in _ROW_NAMES}
    error: dict[str, object] | None = None
    wall = time.perf_counter()
    stopped: KeyboardInterrupt | None = None
    try:
        for k in range(steps + 1):
            t = k * scenario.dt
            try:
                u = controller.torques(t, q, v)
                d = controller.diagnostics()
            except Exception as exc:  # recorded in meta
                error = {"type": type(exc).__name__, "message": str(exc), "t": t}
                break
            _group_row(rows, t, q, v, u, d, robot)
            if on_step is not None:
                on_step(d)
            if k < steps:
                try:
                    q, v = plant.step(q, v, u, scenario.dt, int(scenario.substeps))
                except Exception as exc:  # recorded in meta
                    error = {"type": type(exc).__name__, "message": str(exc), "t": t}
                    break
    except KeyboardInterrupt as stop:  # Ctrl-C or a stop signal: keep the whole rows
        stopped = stop
        whole = min(len(values) for values in rows.values())
        for values in rows.values():
            del values[whole:]
    meta = _group_meta(scenario, time.perf_counter() - wall)
    if stopped is not None:
        meta["stopped"] = signal_name(stopped)
        raise Interrupted(stopped, _group_rollout(rows, robot, meta)) from None
    if error is not None:
        meta["error"] = error
        warnings.warn(
            f"the simulation of {scenario.name!r} stopped at t = {error['t']:.6g} s: "
            f"{error['type']}: {error['message']}",
            SimulationFailedWarning,
            stacklevel=2,
        )
    return _group_rollout(rows, robot, meta)


_ROW_NAMES = [
    "t",
    "q",
    "dq",
    "u",
    "tau_osc",
    "x",
    "x_des",
    "err",
    "p1",
    "sigma_min",
    "qp_iters",
    "qp_status",
    "saturated",
    "step_time",
    "base_pose",
    "centroidal_momentum",
]


def _group_row(
    rows: dict[str, list[Any]],
    t: float,
    q: np.ndarray,
    v: np.ndarray,
    u: np.ndarray,
    d: StepDiagnostics,
    robot: RobotModel,
) -> None:
    values = {
        "t": t,
        "q": q,
        "dq": v,
        "u": u,
        "tau_osc": d.tau_osc,
        "x": d.x,
        "x_des": d.x_des,
        "err": d.err,
        "p1": d.p1,
        "sigma_min": d.sigma_min,
        "qp_iters": d.qp_iterations,
        "qp_status": d.qp_status,
        "saturated": d.saturated,
        "step_time": d.compute_time,
        "base_pose": robot.base_pose(q),
        "centroidal_momentum": robot.centroidal_momentum(q, v),
    }
    for name, value in values.items():
        rows[name].append(np.array(value, copy=True))


def _group_rollout(rows: dict[str, list[Any]], robot: RobotModel, meta: dict[str, Any]) -> Rollout:
    d, m = robot.task_dim, len(robot.actuated)
    shapes = {
        "q": (robot.nq,),
        "dq": (robot.nv,),
        "u": (m,),
        "tau_osc": (robot.nv,),
        "x": (d,),
        "x_des": (d,),
        "saturated": (m,),
        "base_pose": (7,),
        "centroidal_momentum": (6,),
    }
    arrays = {}
    for name, values in rows.items():
        shape = shapes.get(name, ())
        arrays[name] = np.array(values).reshape((len(values), *shape))
    arrays["qp_iters"] = arrays["qp_iters"].astype(np.int32)
    arrays["qp_status"] = arrays["qp_status"].astype(np.int32)
    arrays["saturated"] = arrays["saturated"].astype(bool)
    extra = {
        "base_pose": arrays.pop("base_pose"),
        "centroidal_momentum": arrays.pop("centroidal_momentum"),
        "substeps": np.full(len(rows["t"]), float(meta["substeps"])),
    }
    return Rollout(**arrays, meta=meta, extra=extra)


def _group_meta(scenario: Scenario, wall_time: float) -> dict[str, Any]:
    robot = scenario.robot
    return {
        "source": "simulation",
        "kind": "cyclic",
        "scenario": scenario.name,
        "scenario_file": scenario.source,
        "robot_name": robot.name,
        "robot_urdf": robot.urdf,
        "urdf_path": robot.urdf_path or "",
        "package_dirs": list(robot.package_dirs),
        "ee_frame": robot.ee_frame,
        "base": robot.base,
        "root_joint": robot.base,  # what the mesh replay (pa_osc.viz.replay_inputs) reads
        "nq": robot.nq,
        "nv": robot.nv,
        "k": robot.k,
        "passive_joints": list(robot.passive_names),
        "actuated_joints": list(robot.actuated_names),
        "task_dim": robot.task_dim,
        **run_settings(scenario),
        "torque_limits": [
            np.asarray(b).tolist() for b in scenario.torque_limits or robot.torque_limits
        ],
        "wall_time": wall_time,
        "convention": "",
    }
