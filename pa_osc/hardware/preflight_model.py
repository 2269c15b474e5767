"""Preflight on the model: the requested run, simulated before any current flows.

:func:`simulate_run` plays a rig run on the rig's model — its envelope (positions and
velocities), its torque box, its loop rate, its gains, the model's friction estimate and
the loop's velocity filter — from the measured start, with the controller's lean step
(:meth:`~pa_osc.core.controller.OperationalSpaceController.torques`) and the plant's RK4
(:class:`~pa_osc.simulation.Plant`). It stops at the first violation and says which joint
or quantity, when and why (:class:`Verdict`). :mod:`pa_osc.hardware.planning` builds the
alternatives on top of it.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pa_osc.config.rig import RigConfig
from pa_osc.core.controller import OperationalSpaceController
from pa_osc.core.laws import DEFAULT_SIGMA0, InverseDynamicsLaw, Law, PDLaw
from pa_osc.core.qp import QPSettings
from pa_osc.core.tasks import Task
from pa_osc.errors import PaOscError
from pa_osc.hardware.mapping import VelocityFilter
from pa_osc.simulation import Friction, Plant
from pa_osc.simulation.compensation import FrictionFeedForward
from pa_osc.simulation.rollout import Rollout
from pa_osc.simulation.rollout_buffer import RolloutBuffer

__all__ = ["LAWS", "SINGULAR_SIGMA", "Verdict", "make_law", "rig_controller", "simulate_run"]

LAWS = ("pd", "id")
"""``pd``: the PD law (eq. 15) with the rig's ``controller`` gains; ``id``: the
inverse-dynamics law (eq. 20) with the ``preflight`` section's gains."""

SINGULAR_SIGMA = 1e-3
"""σ_min(J) below this at the end of a run short of its target counts as a stall."""


@dataclass(frozen=True)
class Verdict:
    """What the model run showed.

    Attributes:
        ok: the run stays in the envelope and ends within the tolerance.
        kind: ``"ok"``, ``"position"``, ``"velocity"``, ``"qp"``, ``"stall"`` or ``"error"``.
        reason: one sentence: which joint or quantity, when, and why ("" when ok).
        t: run time of the violation (or the end) in [s].
        final_error: ‖x_d − x‖ at the last simulated step in [m].
        max_error_last_half: largest ‖x_d − x‖ over the second half of the run in [m].
        peak_torque: largest |u| / u_max over the run (1 = at the box).
        law: the law simulated (``pd`` or ``id``).
        task: the task simulated.
        steps: control steps simulated.
        elapsed: wall time of the simulation in [s].
        rollout: the simulated run (when asked for), else None.
    """

    ok: bool
    kind: str
    reason: str
    t: float
    final_error: float
    max_error_last_half: float
    peak_torque: float
    law: str
    task: Task
    steps: int
    elapsed: float
    rollout: Rollout | None = None


def make_law(config: RigConfig, law: str) -> Law:
    """The rig's law ``pd`` (controller gains) or ``id`` (preflight gains).

    Both take the controller section's momentum mode; the ID law also its null-space
    damping and σ₀ (the law's defaults where the config leaves them out).
    """
    controller = config.controller
    if law == "pd":
        return PDLaw(
            kp=np.diag(controller.kp), kd=np.diag(controller.kd), momentum=controller.momentum
        )
    if law == "id":
        spec = config.preflight
        return InverseDynamicsLaw(
            kp=np.diag(spec.id_kp),
            kd=np.diag(spec.id_kd),
            momentum=controller.momentum,
            null_space_damping=controller.null_space_damping,
            sigma0=DEFAULT_SIGMA0 if controller.sigma0 is None else controller.sigma0,
        )
    raise PaOscError(f"unknown law {law!r}; give one of {', '.join(LAWS)}")


def rig_controller(config: RigConfig, task: Task, law: str = "pd") -> Any:
    """The controller a rig run uses: the law, the task, the QP, the envelope's torque box.

    An :class:`~pa_osc.core.controller.OperationalSpaceController`; with
    ``controller.friction_compensation`` it is wrapped in a
    :class:`~pa_osc.simulation.compensation.FrictionFeedForward` of the robot config's
    ``friction:`` (:meth:`~pa_osc.config.rig.RigConfig.compensation_friction`; so the
    preflight simulates the compensated run the rig makes).
    """
    spec = config.controller
    controller = OperationalSpaceController(
        config.robot,
        law=make_law(config, law),
        task=task,
        qp=QPSettings(r=spec.r, mode=spec.qp_mode),
        torque_limits=config.torque_limits(),
    )
    if not spec.friction_compensation:
        return controller
    return FrictionFeedForward.of(
        controller,
        config.compensation_friction(),
        config.torque_limits(),
        spec.friction_compensation_error,
    )


def _friction(config: RigConfig) -> Friction:
    """The model's friction estimate (:meth:`RigConfig.model_friction`), smoothed as the twin's."""
    model = config.model_friction()
    return Friction(model.viscous, model.coulomb, config.emulator.friction_smoothing)


def simulate_run(
    config: RigConfig,
    q0: Sequence[float],
    task: Task,
    duration: float,
    *,
    law: str = "pd",
    record: bool = False,
    friction: bool = True,
    substeps: int = 1,
    controller: Any = None,
) -> Verdict:
    """Simulate a rig run on the model and judge it (see the module docstring).

    Args:
        config: the rig config (envelope, torque box, loop rate, gains, friction).
        q0: the measured start [rad], (N,); the arm starts at rest.
        task: the reference to follow.
        duration: run length in [s].
        law: ``pd`` or ``id``.
        record: keep the simulated run as a :class:`Rollout` (for ``rig plan``).
        friction: include the model's friction estimate
            (:meth:`~pa_osc.config.rig.RigConfig.model_friction`: the robot config's
            ``friction:``, else the twin's ``emulator.friction`` when the twin is the model).
        substeps: RK4 steps per control period (default 1: on the PA² rig one RK4 step per
            2 ms period ends within 0.03 mm of four, the twin's ``physics_dt``, at half
            the cost).
        controller: a controller to simulate instead of the law's (``reset``,
            ``torques(t, q, dq)``, ``diagnostics()``): the excitation's joint-space PD
            (:class:`~pa_osc.hardware.excitation.JointPD`); ``task`` is then what the end
            of the run is judged against.

    A run shorter than ``preflight.settle`` is not refused for its final error (it cannot
    have settled, nor stalled), only for leaving the envelope or a failing QP.

    Returns:
        The :class:`Verdict`; refusals are verdicts, not exceptions.
    """
    start = time.perf_counter()
    n = config.n
    dt = config.period
    steps = max(1, round(duration / dt))
    plant = Plant(config.robot, _friction(config) if friction else None)
    if controller is None:
        controller = rig_controller(config, task, law)
    controller.reset()
    lower = np.array(config.safety.position_lower)
    upper = np.array(config.safety.position_upper)
    vmax = np.array(config.safety.velocity_limit)
    umax = np.abs(config.torque_limits()[1])
    names = [j.name for j in config.joints]
    velocity = VelocityFilter(n, config.velocity_filter)
    buffer = RolloutBuffer(steps + 1, n) if record else None
    q = np.array(q0, dtype=float)
    dq_true = np.zeros(n)
    dq = velocity.update(0.0, q)
    errors = np.full(steps + 1, np.nan)
    peak, kind, reason, t = 0.0, "ok", "", 0.0
    for k in range(steps + 1):
        t = k * dt
        bad = np.nonzero((q < lower) | (q > upper))[0]
        if bad.size:
            i = int(bad[0])
            kind = "position"
            reason = (
                f"{names[i]} would reach {q[i]:+.3f} rad at t = {t:.3f} s, outside the "
                f"envelope [{lower[i]:g}, {upper[i]:g}] rad (safety.position_limit)"
            )
            break
        fast = np.nonzero(np.abs(dq) > vmax)[0]
        if fast.size:
            i = int(fast[0])
            kind = "velocity"
            reason = (
                f"{names[i]} would move at {dq[i]:+.2f} rad/s at t = {t:.3f} s, beyond "
                f"{vmax[i]:g} rad/s (safety.velocity_limit)"
            )
            break
        try:
            u = controller.torques(t, q, dq)
        except PaOscError as exc:
            kind, reason = "qp", f"the torque QP would fail at t = {t:.3f} s: {exc}"
            break
        if not np.all(np.isfinite(u)):
            kind, reason = "qp", f"the controller would return non-finite torques at t = {t:.3f} s"
            break
        d = controller.diagnostics()
        errors[k] = d.err
        peak = max(peak, float(np.max(np.abs(u) / umax)))
        if buffer is not None:
            buffer.append(
                t=t, q=q, dq=dq, u=u, tau_osc=d.tau_osc, x=d.x, x_des=d.x_des, err=d.err,
                p1=d.p1, sigma_min=d.sigma_min, qp_iters=d.qp_iterations,
                qp_status=d.qp_status, saturated=d.saturated, step_time=d.compute_time,
            )  # fmt: skip
        if k < steps:
            q, dq_true = plant.step(q, dq_true, u, dt, substeps)
            dq = velocity.update(t + dt, q)
    done = errors[~np.isnan(errors)]
    final = float(done[-1]) if done.size else float("nan")
    half = errors[steps // 2 :]
    half = half[~np.isnan(half)]
    last_half = float(np.max(half)) if half.size else float("nan")
    judged = duration >= config.preflight.settle  # a short bring-up run: no final check
    spec = config.preflight
    # a run that ends at rest (step, move) must settle with margin; tracking to the end of
    # a moving reference is judged on the tolerance itself
    at_rest = not np.any(task.reference(duration).dx)
    limit = spec.tolerance / (spec.safety_factor if at_rest else 1.0)
    if kind == "ok" and judged and not final <= limit:
        sigma = controller.diagnostics().sigma_min
        if sigma < SINGULAR_SIGMA:
            kind = "stall"
            reason = (
                f"the end effector would stall {final * 1e3:.1f} mm from the target at a "
                f"constrained singularity (σ_min(J) = {sigma:.1e} at t = {t:.2f} s)"
            )
        else:
            kind = "error"
            reason = (
                f"the end effector would end {final * 1e3:.1f} mm from the target at "
                f"t = {t:.2f} s, beyond {limit * 1e3:g} mm (preflight.tolerance "
                f"{spec.tolerance * 1e3:g} mm"
                + (f" / safety_factor {spec.safety_factor:g})" if at_rest else ")")
            )
    rollout = None
    if buffer is not None:
        rollout = buffer.freeze(
            meta={
                "source": "preflight",
                "robot_urdf": config.robot.urdf,
                "ee_frame": config.robot.ee_frame,
                "law": law,
                "task": type(task).__name__,
                "dt": dt,
                "duration": duration,
            }
        )
    return Verdict(
        ok=kind == "ok",
        kind=kind,
        reason=reason,
        t=t,
        final_error=final,
        max_error_last_half=last_half,
        peak_torque=peak,
        law=law,
        task=task,
        steps=steps,
        elapsed=time.perf_counter() - start,
        rollout=rollout,
    )


def describe_task(task: Any) -> str:
    """A short human name of a task (for messages)."""
    name = type(task).__name__
    if hasattr(task, "target"):
        x, y = task.target
        return f"a step to ({x:+.4f}, {y:+.4f}) m"
    if name == "MinimumJerk":
        x, y = task.goal
        return f"a {task.duration:.2g} s minimum-jerk move to ({x:+.4f}, {y:+.4f}) m"
    if name == "Waypoints":
        via = " → ".join(f"({p[0]:+.3f}, {p[1]:+.3f})" for p in task.points)
        return f"waypoints {via} m"
    return f"the {name.lower()} task"
