"""Far targets of a PA² arm: paths planned in the motors' joint space, ended at the target.

With joint 1 free, a PA² arm moved from rest keeps its momentum p₁ = M₁ q̇ = 0 (up to
friction), so q̇₁ = −(M₁₂ q̇₂ + M₁₃ q̇₃)/M₁₁: the motors' path (q₂, q₃)(s) fixes where
joint 1 turns, and the end effector's path fixes the motors' one (two motors, two task
coordinates, no null space left). Which posture the arm reaches a target in, and whether
it leaves the envelope on the way, depends on the path, not only on the target.

:func:`plan_joint_paths` searches two-segment paths start → via → end in the (q₂, q₃) box
of the envelope, with the end on the circle |x| = |target| and the via point on a grid:
the joint-1 turn of each is the line integral of the 1-form above, tabulated on a grid
(M depends only on q₂, q₃); it keeps the paths that end at the target's angle and stay
clear of constrained singularities (σ_min(J P), also tabulated). :class:`JointPathTask`
turns one into an end-effector reference: the forward kinematics of the path, each
segment timed rest to rest with a minimum-jerk blend, plus a blend that closes what is
left of the angle to the target. The preflight (:mod:`pa_osc.hardware.preflight_model`)
then checks it with the dynamics, friction and limits. Planar PA² arms only (N = 3).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from pa_osc.config.rig import RigConfig
from pa_osc.core.projection import projector, sigma_min
from pa_osc.core.tasks import Reference, Task

__all__ = ["JointPath", "JointPathTask", "angle_gap", "plan_joint_paths"]

GRID = 73
"""Points per axis of the (q₂, q₃) tables."""
SAMPLES = 48
"""Samples per path segment for the joint-1 integral."""
SIGMA_FLOOR = 0.02
"""Smallest σ_min(J P) [m] a planned path may pass through."""
MARGIN = 0.25
"""Distance [rad] the planned path keeps from the position limits of the motors' joints."""
RESIDUAL_MAX = 0.35
"""Largest angle [rad] about the base a planned path may leave to the closing blend."""


class _Tables(NamedTuple):
    q2: np.ndarray
    q3: np.ndarray
    a: np.ndarray  # M₁₂/M₁₁
    b: np.ndarray  # M₁₃/M₁₁
    sigma: np.ndarray  # σ_min(J P) [m]
    radius: np.ndarray  # |x| [m]
    angle: np.ndarray  # angle of x at q₁ = 0 [rad]


@functools.lru_cache(maxsize=4)
def _tables(config: RigConfig) -> _Tables:
    robot = config.robot
    lo = np.array(config.safety.position_lower[1:]) + MARGIN
    hi = np.array(config.safety.position_upper[1:]) - MARGIN
    q2 = np.linspace(max(lo[0], -math.pi), min(hi[0], math.pi), GRID)
    q3 = np.linspace(max(lo[1], -math.pi), min(hi[1], math.pi), GRID)
    model, data, ee = robot.model, robot.model.createData(), robot.ee_frame_id
    shape = (GRID, GRID)
    a, b, sigma, radius, angle = (np.zeros(shape) for _ in range(5))
    for i, v2 in enumerate(q2):
        for j, v3 in enumerate(q3):
            q = np.array([0.0, v2, v3])
            M = pin.crba(model, data, q)
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            J = pin.getFrameJacobian(model, data, ee, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:2]
            x = data.oMf[ee].translation[:2]
            a[i, j], b[i, j] = M[0, 1] / M[0, 0], M[0, 2] / M[0, 0]
            sigma[i, j] = sigma_min(J @ projector(M)[0])
            radius[i, j], angle[i, j] = math.hypot(x[0], x[1]), math.atan2(x[1], x[0])
    return _Tables(q2, q3, a, b, sigma, radius, np.unwrap(np.unwrap(angle, axis=0), axis=1))


def _lookup(tables: _Tables, grid: np.ndarray, p2: np.ndarray, p3: np.ndarray) -> np.ndarray:
    """Bilinear interpolation of a table at (p2, p3) (any shape, clipped to the grid)."""
    q2, q3 = tables.q2, tables.q3
    f2 = np.clip((p2 - q2[0]) / (q2[1] - q2[0]), 0, GRID - 1 - 1e-9)
    f3 = np.clip((p3 - q3[0]) / (q3[1] - q3[0]), 0, GRID - 1 - 1e-9)
    i, j = f2.astype(int), f3.astype(int)
    u, v = f2 - i, f3 - j
    return (
        grid[i, j] * (1 - u) * (1 - v)
        + grid[i + 1, j] * u * (1 - v)
        + grid[i, j + 1] * (1 - u) * v
        + grid[i + 1, j + 1] * u * v
    )


@dataclass(frozen=True)
class JointPath:
    """A motors' path start → via → end, with what it does to joint 1.

    Attributes:
        knots: (q₂, q₃) at the start, the via point and the end in [rad], (3, 2).
        q1_end: joint 1 at the end in [rad].
        residual: angle [rad] from the path's end-effector end to the target, about the base.
        sigma: smallest σ_min(J P) along the path in [m].
        length: joint-space length of the path in [rad].
    """

    knots: np.ndarray
    q1_end: float
    residual: float
    sigma: float
    length: float


def _segments(knots: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Samples (…, K, 2) along consecutive straight segments and their increments."""
    s = np.linspace(0.0, 1.0, SAMPLES + 1)
    starts, ends = knots[..., :-1, :], knots[..., 1:, :]
    mid = (s[:-1] + s[1:]) / 2
    points = starts[..., :, None, :] + (ends - starts)[..., :, None, :] * mid[:, None]
    steps = (ends - starts)[..., :, None, :] / SAMPLES * np.ones((SAMPLES, 1))
    shape = (*knots.shape[:-2], -1, 2)
    return points.reshape(shape), steps.reshape(shape)


def _straight(tables: _Tables, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, ...]:
    """Joint-1 turn [rad], smallest σ_min(J P) [m] and length [rad] of straight segments
    from ``a`` to ``b`` (broadcast, (…, 2) each)."""
    a, b = np.broadcast_arrays(a, b)
    mid = (np.arange(SAMPLES) + 0.5) / SAMPLES
    points = a[..., None, :] + (b - a)[..., None, :] * mid[:, None]
    step = (b - a)[..., None, :] / SAMPLES
    p2, p3 = points[..., 0], points[..., 1]
    turn = -np.sum(
        _lookup(tables, tables.a, p2, p3) * step[..., 0]
        + _lookup(tables, tables.b, p2, p3) * step[..., 1],
        axis=-1,
    )
    sigma = np.min(_lookup(tables, tables.sigma, p2, p3), axis=-1)
    return turn, sigma, np.linalg.norm(b - a, axis=-1)


def _circle_ends(tables: _Tables, r_target: float) -> np.ndarray:
    """(q₂, q₃) points where |x| = r_target, per q₃ column of the table (every other one)."""
    ends = []
    for j, v3 in enumerate(tables.q3):
        column = tables.radius[:, j] - r_target
        for i in np.nonzero(np.sign(column[:-1]) != np.sign(column[1:]))[0]:
            w = column[i] / (column[i] - column[i + 1])
            ends.append((tables.q2[i] + w * (tables.q2[i + 1] - tables.q2[i]), v3))
    return np.array(ends).reshape(-1, 2)[::2]


def plan_joint_paths(
    config: RigConfig,
    q0: np.ndarray,
    target: np.ndarray,
    *,
    keep: int = 4,
    vias: int = 9,
    residual_max: float = RESIDUAL_MAX,
) -> list[JointPath]:
    """The best ``keep`` motors' paths from ``q0`` [rad] to the target (x, y) [m], best first.

    Paths with one via point (start → via → end) and with two (start → via → via → end,
    which can loop to turn joint 1 further) are searched; the joint-1 turn, the smallest
    σ_min(J P) and the length of a path are sums and minima over its straight segments,
    each computed once. Returns an empty list for an arm other than PA² or when no path
    ends within ``residual_max`` [rad] of the target's angle clear of singularities (pass
    ``math.inf`` to get the closest ones anyway: :func:`angle_gap`).
    """
    if config.n != 3:
        return []
    tables = _tables(config)
    r_target = float(np.hypot(*target))
    phi_target = math.atan2(target[1], target[0])
    ends = _circle_ends(tables, r_target)
    if not len(ends):
        return []
    g2 = np.linspace(tables.q2[0], tables.q2[-1], vias)
    g3 = np.linspace(tables.q3[0], tables.q3[-1], vias)
    via = np.stack(np.meshgrid(g2, g3, indexing="ij"), -1).reshape(-1, 2)
    start = np.asarray(q0[1:], float)
    first = _straight(tables, start, via)  # (V,)
    middle = _straight(tables, via[:, None], via[None, :])  # (V, V)
    last = _straight(tables, via[:, None], ends[None, :])  # (V, E)
    psi_end = _lookup(tables, tables.angle, ends[:, 0], ends[:, 1])  # (E,)
    candidates: list[tuple[np.ndarray, np.ndarray, np.ndarray, Callable[..., list]]] = []
    # one via: (V, E)
    turn = first[0][:, None] + last[0]
    sigma = np.minimum(first[1][:, None], last[1])
    length = first[2][:, None] + last[2]
    candidates.append((turn, sigma, length, lambda v, e: [start, via[v], ends[e]]))
    # two vias: (V, V, E)
    turn2 = first[0][:, None, None] + middle[0][:, :, None] + last[0][None, :, :]
    sigma2 = np.minimum(
        np.minimum(first[1][:, None, None], middle[1][:, :, None]), last[1][None, :, :]
    )
    length2 = first[2][:, None, None] + middle[2][:, :, None] + last[2][None, :, :]
    candidates.append((turn2, sigma2, length2, lambda v, w, e: [start, via[v], via[w], ends[e]]))
    found = []
    for turn_, sigma_, length_, knots_of in candidates:
        q1_end = q0[0] + turn_
        residual = (phi_target - (q1_end + psi_end) + math.pi) % (2 * math.pi) - math.pi
        score = np.abs(residual) * 4.0 + 0.05 * length_
        score[(sigma_ < SIGMA_FLOOR) | (np.abs(residual) > residual_max)] = np.inf
        for flat in np.argsort(score, axis=None)[:keep]:
            index = np.unravel_index(flat, score.shape)
            if not np.isfinite(score[index]):
                break
            path = JointPath(
                np.array(knots_of(*index)),
                float(q1_end[index]),
                float(residual[index]),
                float(sigma_[index]),
                float(length_[index]),
            )
            found.append((float(score[index]), path))
    found.sort(key=lambda item: item[0])
    return [path for _, path in found[:keep]]


def angle_gap(config: RigConfig, q0: np.ndarray, target: np.ndarray) -> float:
    """The smallest angle [rad] about the base between the target and where a two-segment
    motors' path inside the envelope can bring the end effector on the target's circle
    (0: the target is reachable that way; ``inf``: no such path clears the singularities).
    """
    paths = plan_joint_paths(config, q0, target, keep=1, residual_max=math.inf)
    return abs(paths[0].residual) if paths else math.inf


def _blend(tau: np.ndarray) -> np.ndarray:
    tau = np.clip(tau, 0.0, 1.0)
    return tau**3 * (10 - 15 * tau + 6 * tau**2)


@dataclass(frozen=True)
class JointPathTask(Task):
    """The end-effector reference of a :class:`JointPath`, ending exactly at the target.

    Each segment is timed rest to rest (minimum jerk) over its share of ``duration`` [s];
    joint 1 follows the momentum constraint; a minimum-jerk blend over the whole move adds
    the difference between the path's last point and the target. Tabulated at ``dt`` [s]
    (the loop period), derivatives by central differences, held after the end.

    Attributes:
        config: the rig (its model).
        q0: the start [rad], (3,).
        path: the planned motors' path.
        target: (x, y) in [m].
        duration: length of the move in [s].
        dt: tabulation step in [s].
    """

    config: RigConfig = field(repr=False)
    q0: np.ndarray
    path: JointPath
    target: np.ndarray
    duration: float
    dt: float
    _table: tuple[np.ndarray, np.ndarray, np.ndarray] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        knots = self.path.knots
        lengths = np.linalg.norm(np.diff(knots, axis=0), axis=1)
        shares = np.maximum(lengths, 1e-6) / np.sum(np.maximum(lengths, 1e-6))
        bounds = np.concatenate([[0.0], np.cumsum(shares)]) * self.duration
        t = np.arange(0.0, self.duration + 2.5 * self.dt, self.dt)
        qa = np.repeat(knots[:1], len(t), axis=0)
        for k in range(len(lengths)):
            s = _blend((t - bounds[k]) / (bounds[k + 1] - bounds[k]))
            qa = qa + s[:, None] * (knots[k + 1] - knots[k])
        tables = _tables(self.config)
        mid = 0.5 * (qa[1:] + qa[:-1])
        dqa = np.diff(qa, axis=0)
        dq1 = -(
            _lookup(tables, tables.a, mid[:, 0], mid[:, 1]) * dqa[:, 0]
            + _lookup(tables, tables.b, mid[:, 0], mid[:, 1]) * dqa[:, 1]
        )
        q1 = float(self.q0[0]) + np.concatenate([[0.0], np.cumsum(dq1)])
        robot = self.config.robot
        x = np.array(
            [robot.ee_position(np.array([a, b, c])) for a, (b, c) in zip(q1, qa, strict=True)]
        )
        close = np.asarray(self.target, float) - x[-1]
        x = x + _blend(t / self.duration)[:, None] * close
        x[0] = robot.ee_position(np.asarray(self.q0, float))
        dx = np.gradient(x, self.dt, axis=0)
        ddx = np.gradient(dx, self.dt, axis=0)
        dx[-2:] = ddx[-3:] = 0.0
        for array in (x, dx, ddx):
            array.flags.writeable = False
        object.__setattr__(self, "_table", (x, dx, ddx))

    def reference(self, t: float) -> Reference:
        """The tabulated x_d, ẋ_d, ẍ_d nearest below ``t`` [s] (exact at the loop's instants)."""
        x, dx, ddx = self._table
        k = min(max(round(t / self.dt), 0), len(x) - 1)
        if t > self.duration:
            return Reference(np.asarray(self.target, float), dx[-1], ddx[-1])
        return Reference(x[k], dx[k], ddx[k])
