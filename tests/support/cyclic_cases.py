"""Shared cyclic robots for tests/test_cyclic_*.py (built once; treat as read-only)."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pinocchio as pin

from pa_osc import Robot
from pa_osc.core.model import RobotModel
from tests.support.erd_robots import require_robots

ROOT = Path(__file__).resolve().parents[2]
PLANAR_URDF = ROOT / "configs/robots/space_planar3.urdf"


@functools.cache
def planar_space_robot() -> RobotModel:
    """The 3-link arm on a 10 kg satellite free in the plane (k = 3)."""
    return Robot.from_config(ROOT / "configs/robots/space_planar3.yaml")


@functools.cache
def ur5_space_robot() -> RobotModel:
    """The UR5 on a 200 kg free-flying satellite (k = 6); skips without example-robot-data."""
    require_robots()
    return Robot.from_config(ROOT / "configs/robots/space_ur5.yaml")


def random_state(robot: RobotModel, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A seeded random configuration (nq,) and velocity (nv,)."""
    rng = np.random.default_rng(seed)
    q = pin.integrate(robot.model, pin.neutral(robot.model), rng.uniform(-np.pi, np.pi, robot.nv))
    return q, rng.uniform(-1.0, 1.0, robot.nv)
