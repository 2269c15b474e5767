"""Can a PA² hold its tip still while it carries a momentum p1? The self-motion loop.

With the tip fixed at x_d, a 3-joint planar arm moves only along t = null(Jx) (the
self-motion direction, Jx t = 0), so q̇ = s t and p1 = A q̇ = s (A t). Carrying p1 ≠ 0
needs the speed s = p1 / (A t); if A t changes sign around the closed self-motion
loop of x_d, s is unbounded where A t = 0 and the hold is impossible
(docs/mathematics.md, "Non-zero momentum"). :func:`self_motion_loop` traces the loop
numerically (any link parameters and angle convention), :func:`hold_obstruction`
reports where A t vanishes.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from pa_osc.core.model import RobotModel

__all__ = ["HoldObstruction", "hold_obstruction", "self_motion_loop"]


class HoldObstruction(NamedTuple):
    """Where a PA² with its tip held at the target cannot carry a momentum.

    Attributes:
        q: a configuration on the self-motion loop where A t = 0, in [rad], (3,).
        sign_changes: how often A t changes sign around the loop (0: the hold is possible).
        min_ratio: min over the loop of |A t| / (‖A‖ ‖t‖) (0 where A t vanishes).
    """

    q: np.ndarray
    sign_changes: int
    min_ratio: float


def _tip(robot: RobotModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    terms = robot.terms(q, np.zeros_like(q))
    return np.array(terms.x), np.array(terms.Jx), np.array(terms.M[0])


def _onto(robot: RobotModel, q: np.ndarray, target: np.ndarray, iterations: int = 50) -> np.ndarray:
    """q moved by Gauss–Newton (least-norm steps) until its tip is at ``target``."""
    q = np.array(q, dtype=float)
    for _ in range(iterations):
        x, Jx, _ = _tip(robot, q)
        error = target - x
        if np.linalg.norm(error) < 1e-12:
            break
        q += np.linalg.lstsq(Jx, error, rcond=None)[0]
    return q


def self_motion_loop(
    robot: RobotModel, q_start: np.ndarray, target: np.ndarray, step: float = 0.02
) -> np.ndarray:
    """Configurations around the self-motion loop of ``target`` [m], from near ``q_start``.

    Predictor–corrector along t = Jx₀ × Jx₁ (normalized), Newton back onto the tip;
    stops when the path closes (back within 2 ``step`` of its start after half a turn)
    or after 20 000 steps. Returns (K, 3) in [rad]. For N = 3 only.
    """
    q = _onto(robot, q_start, np.asarray(target, dtype=float))
    start, path = q.copy(), [q.copy()]
    travelled = 0.0
    for _ in range(20000):
        _, Jx, _ = _tip(robot, q)
        t = np.cross(Jx[0], Jx[1])
        norm = float(np.linalg.norm(t))
        if norm < 1e-9:
            break  # a kinematic singularity: the loop degenerates here
        q = _onto(robot, q + step * t / norm, target, iterations=8)
        path.append(q.copy())
        travelled += step
        if travelled > 4 * step and np.linalg.norm(_wrap(q - start)) < 2 * step:
            break
    return np.array(path)


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2 * np.pi) - np.pi


def hold_obstruction(robot: RobotModel, q_start: np.ndarray, target: np.ndarray) -> HoldObstruction:
    """Where A t vanishes around the self-motion loop of ``target`` (a PA², N = 3)."""
    path = self_motion_loop(robot, q_start, target)
    ratios = []
    for q in path:
        _, Jx, a = _tip(robot, q)
        t = np.cross(Jx[0], Jx[1])
        ratios.append(float(a.dot(t)) / max(float(np.linalg.norm(a) * np.linalg.norm(t)), 1e-300))
    values = np.array(ratios)
    changes = int(np.count_nonzero(np.sign(values[1:]) != np.sign(values[:-1])))
    where = int(np.argmin(np.abs(values)))
    return HoldObstruction(path[where].copy(), changes, float(np.min(np.abs(values))))
