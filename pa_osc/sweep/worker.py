"""One sweep row on a worker: rebuild the scenario from plain data, simulate, measure.

Nothing here receives or returns a Pinocchio object: the worker gets the spec payload
(:meth:`SweepSpec.to_payload`) and a row index, rebuilds what it needs (cached per
process), and returns a flat mapping of plain values, one per column of
:func:`columns`.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import socket
import tempfile
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pa_osc.config.sweep import SweepSpec
from pa_osc.config.sweep_axes import MISMATCH_AXES

if TYPE_CHECKING:
    from pa_osc.config.robot import Robot
    from pa_osc.config.scenario import Scenario
    from pa_osc.simulation import Plant, Rollout

__all__ = ["columns", "failed_row", "rollout_metrics", "run_row", "settle_time"]


def columns(n: int) -> dict[str, str]:
    """Column name → type (``int``, ``float``, ``bool``, ``str``) of a sweep table for N joints."""
    cols: dict[str, str] = {
        "row": "int",
        "seed": "int",
        "ok": "bool",
        "error": "str",
        "variant": "str",
        "law": "str",
        "convention": "str",
        "mode": "str",
        "r": "float",
        "kp_x": "float",
        "kp_y": "float",
        "kd_x": "float",
        "kd_y": "float",
    }
    cols.update({f"q0_{j}": "float" for j in range(1, n + 1)})
    cols.update({f"u_max_{j}": "float" for j in range(2, n + 1)})
    cols.update(
        {
            "target_x": "float",
            "target_y": "float",
            "x0_x": "float",
            "x0_y": "float",
            "reach_inner": "float",
            "reach_outer": "float",
        }
    )
    for axis in MISMATCH_AXES:
        cols.update({f"{axis}_{j}": "float" for j in range(1, n + 1)})
    cols.update(
        {
            "viscous": "float",
            "coulomb": "float",
            "duration": "float",
            "dt": "float",
            "substeps": "int",
            "tolerance": "float",
            # metrics
            "final_error": "float",
            "settle_time": "float",
            "max_abs_u": "float",
            "saturated_frac": "float",
            "min_sigma": "float",
            "final_sigma": "float",
            "stalled": "bool",
            "max_abs_p1": "float",
            "final_x": "float",
            "final_y": "float",
            "wall_time": "float",
            "cpu_time": "float",
            "params": "str",
            "worker": "str",
            "run_id": "str",
        }
    )
    return cols


def _empty_row(n: int, index: int) -> dict[str, Any]:
    defaults = {"int": -1, "float": math.nan, "bool": False, "str": ""}
    row = {name: defaults[kind] for name, kind in columns(n).items()}
    row["row"] = index
    row["substeps"] = 0
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return row


def failed_row(n: int, index: int, error: str, *, seed: int = -1) -> dict[str, Any]:
    """A row recording a rollout that could not run, with its error text."""
    row = _empty_row(n, index)
    row.update(seed=seed, ok=False, error=error)
    return row


def settle_time(t: np.ndarray, err: np.ndarray, tolerance: float) -> float:
    """First time in [s] after which ‖e‖ stays ≤ ``tolerance`` [m]; NaN if it never does."""
    outside = np.nonzero(~(err <= tolerance))[0]
    if outside.size == 0:
        return float(t[0])
    last = int(outside[-1])
    if last == len(t) - 1:
        return math.nan
    return float(t[last + 1])


def rollout_metrics(rollout: Rollout, tolerance: float) -> dict[str, Any]:
    """Per-rollout metrics of the sweep table (see docs/sweeps.md)."""
    from pa_osc.simulation import singular_stall

    return {
        "final_error": float(rollout.err[-1]),
        "settle_time": settle_time(rollout.t, rollout.err, tolerance),
        "max_abs_u": float(np.max(np.abs(rollout.u))),
        "saturated_frac": float(np.mean(np.any(rollout.saturated, axis=1))),
        "min_sigma": float(np.min(rollout.sigma_min)),
        "final_sigma": float(rollout.sigma_min[-1]),
        "stalled": bool(singular_stall(rollout)),
        "max_abs_p1": float(np.max(np.abs(rollout.p1))),
        "final_x": float(rollout.x[-1, 0]),
        "final_y": float(rollout.x[-1, 1]),
    }


@dataclass
class _Prepared:
    """Per-process cache of one spec: the base scenario and nominal robots by convention."""

    spec: SweepSpec
    base: Scenario
    robots: dict[str, Robot] = field(default_factory=dict)

    def robot(self, convention: str) -> Robot:
        from pa_osc.config.robot import Robot

        if convention not in self.robots:
            config = self.base.robot.config
            assert config is not None  # built from a RobotConfig in _prepare
            self.robots[convention] = Robot.from_config(
                dataclasses.replace(config, convention=convention)
            )
        return self.robots[convention]


_CACHE: dict[str, _Prepared] = {}


def _prepare(payload: Mapping[str, Any]) -> _Prepared:
    spec = SweepSpec.from_payload(payload)
    key = spec.key
    if key in _CACHE:
        return _CACHE[key]
    import yaml

    from pa_osc.config.io import atomic_write_text
    from pa_osc.config.scenario import Scenario

    # the scenario loader wants a robot file: write the shipped robot config locally
    robot_text = yaml.safe_dump(dict(spec.robot), sort_keys=False)
    robot_path = Path(tempfile.gettempdir()) / "pa_osc_sweep" / f"robot-{key}.yaml"
    if not robot_path.is_file():
        atomic_write_text(robot_path, robot_text)
    data = {**spec.scenario, "robot": str(robot_path)}
    base = Scenario.from_mapping(data, source=f"{spec.source}: base")
    prepared = _Prepared(spec=spec, base=base)
    config = base.robot.config
    if config is not None:
        prepared.robots[config.convention] = base.robot
    _CACHE.clear()  # one spec at a time per process
    _CACHE[key] = prepared
    return prepared


def _build(prepared: _Prepared, values: Mapping[str, Any]) -> tuple[Scenario, Plant]:
    from pa_osc.config.robot import Robot
    from pa_osc.config.robot_params import LinkParams
    from pa_osc.config.urdf import render_urdf
    from pa_osc.simulation import Friction, Plant

    base = prepared.base
    config = base.robot.config
    assert config is not None
    changes: dict[str, Any] = {}
    for key in ("q0", "target", "kp", "kd", "r", "mode", "law", "torque_limit", *_FIXED_KEYS):
        if key in values:
            changes[key] = values[key]
    convention = str(values.get("convention", config.convention))
    if convention != config.convention:
        changes["robot"] = prepared.robot(convention)
    if "kp" in changes:
        changes["kp"] = np.asarray(changes["kp"], float)
    if "kd" in changes:
        changes["kd"] = np.asarray(changes["kd"], float)
    scenario = base.with_overrides(**changes)

    n = config.n
    errors = {
        axis: np.broadcast_to(np.asarray(values.get(axis, 0.0), float), (n,))
        for axis in MISMATCH_AXES
    }
    plant_robot = scenario.robot
    if any(np.any(e) for e in errors.values()):
        links = tuple(
            LinkParams(
                mass=link.mass * (1 + errors["mass_error"][i]),
                length=link.length * (1 + errors["length_error"][i]),
                com=link.com * (1 + errors["length_error"][i]),
                inertia=link.inertia * (1 + errors["inertia_error"][i]),
                com_y=link.com_y * (1 + errors["length_error"][i]),
            )
            for i, link in enumerate(config.links)
        )
        plant_config = dataclasses.replace(config, convention=convention, links=links)
        plant_robot = Robot(
            render_urdf(plant_config, use_cache=False), config=plant_config, source="plant"
        )
    friction = Friction(
        viscous=float(values.get("viscous", 0.0)), coulomb=float(values.get("coulomb", 0.0))
    )
    return scenario, Plant(plant_robot, friction=friction)


_FIXED_KEYS = ("duration", "dt", "substeps")


def _describe(row: dict[str, Any], scenario: Scenario, values: Mapping[str, Any]) -> None:
    n = scenario.robot.n
    config = scenario.robot.config
    row["law"] = scenario.law
    row["convention"] = config.convention if config else ""
    row["mode"] = scenario.qp.mode
    row["r"] = float(scenario.qp.r)
    row["kp_x"], row["kp_y"] = (float(v) for v in np.diag(scenario.kp))
    row["kd_x"], row["kd_y"] = (float(v) for v in np.diag(scenario.kd))
    for j in range(n):
        row[f"q0_{j + 1}"] = float(scenario.q0[j])
    assert scenario.torque_limits is not None
    for j, limit in enumerate(scenario.torque_limits[1]):
        row[f"u_max_{j + 2}"] = float(limit)
    target = scenario.task.reference(0.0).x
    row["target_x"], row["target_y"] = float(target[0]), float(target[1])
    x0 = scenario.robot.ee_position(scenario.q0)
    row["x0_x"], row["x0_y"] = float(x0[0]), float(x0[1])
    row["reach_inner"], row["reach_outer"] = (float(v) for v in scenario.robot.reach())
    for axis in MISMATCH_AXES:
        errors = np.broadcast_to(np.asarray(values.get(axis, 0.0), float), (n,))
        for j in range(n):
            row[f"{axis}_{j + 1}"] = float(errors[j])
    row["viscous"] = float(values.get("viscous", 0.0))
    row["coulomb"] = float(values.get("coulomb", 0.0))
    row["duration"] = float(scenario.duration)
    row["dt"] = float(scenario.dt)
    row["substeps"] = scenario.substeps if isinstance(scenario.substeps, int) else 0  # 0: auto
    row["variant"] = str(values.get("variant", ""))


def run_row(payload: Mapping[str, Any], index: int) -> dict[str, Any]:
    """Run row ``index`` of the spec ``payload``; never raises for a failing rollout.

    Args:
        payload: :meth:`SweepSpec.to_payload` of the sweep.
        index: the row, 0 ≤ index < spec.rows.

    Returns:
        One value per column of :func:`columns`; a rollout that raised has ``ok``
        False and its error text in ``error``.
    """
    start, cpu_start = time.perf_counter(), time.process_time()
    n = int(payload["n"])
    row = _empty_row(n, index)
    row["tolerance"] = float(payload["tolerance"])
    try:
        prepared = _prepare(payload)
        seed, values = prepared.spec.row_values(index)
        row["seed"] = seed
        row["params"] = json.dumps(values, sort_keys=True)
        row["variant"] = str(values.get("variant", ""))
        scenario, plant = _build(prepared, values)
        _describe(row, scenario, values)
        from pa_osc.simulation import simulate

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # stalls are recorded in the 'stalled' column
            rollout = simulate(scenario, plant=plant)
        row.update(rollout_metrics(rollout, prepared.spec.tolerance))
        failure = rollout.meta.get("error")  # simulate keeps the rows before a failure
        row["ok"] = failure is None
        if failure is not None:
            row["error"] = f"{failure['type']}: {failure['message']} (t = {failure['t']:g} s)"
    except Exception as exc:  # a failing rollout is a result, not a crash
        row["ok"] = False
        row["error"] = f"{type(exc).__name__}: {exc}"
    row["wall_time"] = time.perf_counter() - start
    row["cpu_time"] = time.process_time() - cpu_start
    return row
