"""UR5 and Panda from the example-robot-data wheel, and a synthetic floating-base motion."""

from __future__ import annotations

import importlib.metadata
import math
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest


def _installed() -> bool:
    try:
        importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return False
    return True


SKIP_REASON = "example-robot-data is not installed (pip install 'pa_osc[robots]')"
needs_robots = pytest.mark.skipif(not _installed(), reason=SKIP_REASON)
"""Marks a test (or a parameter) that loads an example-robot-data arm."""


def require_robots() -> None:
    """Skip the calling test unless the example-robot-data wheel is installed."""
    if not _installed():
        pytest.skip(SKIP_REASON)


ROBOTS = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand"),
}


def erd_urdf(name: str) -> Path:
    """A URDF shipped by the example-robot-data wheel (skip when it is missing)."""
    return erd_file(ROBOTS[name][0])


def erd_file(relative: str) -> Path:
    """A file of the example-robot-data wheel whose path ends with ``relative`` (skip
    when the wheel or the file is missing)."""
    try:
        files = importlib.metadata.files("example-robot-data") or []
    except importlib.metadata.PackageNotFoundError:
        pytest.skip(SKIP_REASON)
    for file in files:
        if str(file).endswith(relative):
            return Path(str(file.locate()))
    pytest.skip(f"example-robot-data ships no {relative}")


def drifting_q(model: Any, t: np.ndarray, root: str) -> np.ndarray:
    """The base drifting and turning, each joint swinging at its own rate."""
    q = np.zeros((len(t), model.nq))
    start = {"free": 7, "planar": 4, "fixed": 0}[root]
    rates = 0.4 + 0.3 * np.arange(model.nq - start)
    for k, tk in enumerate(t):
        if root == "free":
            turn = pin.rpy.rpyToMatrix(0.3 * tk, -0.2 * tk, 0.5 * tk)
            q[k, :7] = pin.SE3ToXYZQUAT(pin.SE3(turn, np.array([0.2, -0.1, 0.05]) * tk))
        elif root == "planar":
            q[k, :4] = [0.15 * tk, -0.1 * tk, math.cos(0.6 * tk), math.sin(0.6 * tk)]
        q[k, start:] = 0.8 * np.sin(rates * tk + 0.3)
    return q
