"""Plant and closed loop for cyclic robots (floating bases: configuration nq ≠ velocity nv).

:class:`CyclicPlant` advances (q, v) by Runge–Kutta–Munthe-Kaas of order 4: the stages
live in the tangent space at the period's start, q_i = q ⊕ θ_i (``pinocchio.integrate``),
and each stage's velocity is pulled back to that tangent space with the inverse of
``pinocchio.dIntegrate`` (for a free flyer, the inverse of SE(3)'s right Jacobian), so
the quaternion stays unit and the method keeps order 4 on the group. Accelerations are
``pinocchio.aba`` with B u held (zero-order hold).

:func:`simulate_cyclic` runs a :class:`~pa_osc.config.cyclic_scenario.CyclicScenario`
and records a :class:`~pa_osc.simulation.rollout.Rollout` (the same ``.npz`` format):
q (T, nq), dq (T, nv), u (T, m), tau_osc (T, nv), x and x_des (T, d), p1 = ‖S M v‖, plus
the extras ``base_pose`` (T, 7: x, y, z, qx, qy, qz, qw of the root body in the world),
``centroidal_momentum`` (T, 6: Pinocchio's, linear then angular) and ``substeps``.
``meta`` adds ``kind: "cyclic"``, ``base``, ``nq``, ``nv``, ``k``, ``passive_joints``,
``actuated_joints``, ``task_dim``, ``urdf_path`` and ``package_dirs`` (for meshes).
"""

from __future__ import annotations

import time
import warnings
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from pa_osc.signals import Interrupted, signal_name
from pa_osc.simulation.integration import NonFiniteStateError
from pa_osc.simulation.rollout import Rollout
from pa_osc.simulation.simulate import SimulationFailedWarning, run_settings

if TYPE_CHECKING:
    from pa_osc.config.cyclic_scenario import CyclicScenario
    from pa_osc.core.cyclic_controller import CyclicDiagnostics
    from pa_osc.core.cyclic_model import CyclicRobotModel

__all__ = ["CyclicPlant", "simulate_cyclic"]

_ARG1 = pin.ArgumentPosition.ARG1


class CyclicPlant:
    """Forward dynamics of a :class:`CyclicRobotModel` with held motor torques, RKMK4.

    Args:
        robot: the robot simulated.
    """

    def __init__(self, robot: CyclicRobotModel) -> None:
        self.robot = robot
        self._data = robot.model.createData()

    def acceleration(self, q: np.ndarray, v: np.ndarray, u: np.ndarray) -> np.ndarray:
        """v̇ (nv,) under motor torques ``u`` [N·m] (m,)."""
        return pin.aba(self.robot.model, self._data, q, v, self.robot.B.dot(u))

    def step(
        self, q: np.ndarray, v: np.ndarray, u: np.ndarray, dt: float, substeps: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        """Advance (q, v) by ``dt`` [s] holding ``u``, in ``substeps`` RKMK4 steps."""
        model, data = self.robot.model, self._data
        tau = self.robot.B.dot(u)
        h = dt / substeps

        def tangent(theta: np.ndarray, velocity: np.ndarray) -> np.ndarray:
            # θ̇ with d/dt (q ⊕ θ) = velocity: solve dIntegrate/dθ · θ̇ = velocity
            jac = pin.dIntegrate(model, q, theta, _ARG1)
            return np.linalg.solve(jac, velocity)

        for _ in range(substeps):
            k1, a1 = v, pin.aba(model, data, q, v, tau)
            th2 = 0.5 * h * k1
            v2 = v + 0.5 * h * a1
            k2, a2 = tangent(th2, v2), pin.aba(model, data, pin.integrate(model, q, th2), v2, tau)
            th3 = 0.5 * h * k2
            v3 = v + 0.5 * h * a2
            k3, a3 = tangent(th3, v3), pin.aba(model, data, pin.integrate(model, q, th3), v3, tau)
            th4 = h * k3
            v4 = v + h * a3
            k4, a4 = tangent(th4, v4), pin.aba(model, data, pin.integrate(model, q, th4), v4, tau)
            theta = h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            q = pin.integrate(model, q, theta)
            v = v + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        if not (np.isfinite(q).all() and np.isfinite(v).all()):
            raise NonFiniteStateError(
                "the plant's state became non-finite over a control period; reduce dt or the gains"
            )
        return q, v


def simulate_cyclic(
    scenario: CyclicScenario,
    *,
    plant: CyclicPlant | None = None,
    on_step: Any = None,
) -> Rollout:
    """Run ``scenario`` in closed loop (zero-order hold, RKMK4) and record it.

    Args:
        scenario: the case.
        plant: the true plant; default the scenario's robot.
        on_step: called with the :class:`CyclicDiagnostics` of every control step.

    Returns:
        The rollout (see the module docstring for its channels, extras and meta). A
        controller or plant failure stops the run: the rows before it are kept and
        ``meta["error"]`` says what failed (with a :class:`SimulationFailedWarning`).
    """
    robot = scenario.robot
    plant = plant or CyclicPlant(robot)
    controller = scenario.make_controller()
    steps = scenario.steps
    q = np.array(scenario.q0, dtype=float)
    v = np.array(scenario.v0, dtype=float)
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
            _record(rows, t, q, v, u, d, robot)
            if on_step is not None:
                on_step(d)
            if k < steps:
                try:
                    q, v = plant.step(q, v, u, scenario.dt, scenario.substeps)
                except Exception as exc:  # recorded in meta
                    error = {"type": type(exc).__name__, "message": str(exc), "t": t}
                    break
    except KeyboardInterrupt as stop:  # Ctrl-C or a stop signal: keep the whole rows
        stopped = stop
        whole = min(len(values) for values in rows.values())
        for values in rows.values():
            del values[whole:]
    meta = _meta(scenario, time.perf_counter() - wall)
    if stopped is not None:
        meta["stopped"] = signal_name(stopped)
        raise Interrupted(stopped, _freeze(rows, robot, meta)) from None
    if error is not None:
        meta["error"] = error
        warnings.warn(
            f"the simulation of {scenario.name!r} stopped at t = {error['t']:.6g} s: "
            f"{error['type']}: {error['message']}",
            SimulationFailedWarning,
            stacklevel=2,
        )
    return _freeze(rows, robot, meta)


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


def _record(
    rows: dict[str, list[Any]],
    t: float,
    q: np.ndarray,
    v: np.ndarray,
    u: np.ndarray,
    d: CyclicDiagnostics,
    robot: CyclicRobotModel,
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
        "p1": d.momentum,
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


def _freeze(rows: dict[str, list[Any]], robot: CyclicRobotModel, meta: dict[str, Any]) -> Rollout:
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


def _meta(scenario: CyclicScenario, wall_time: float) -> dict[str, Any]:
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
