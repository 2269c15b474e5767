"""Synthetic data for the identification tests: random planar chains, an excited run of
the plant with friction, and a rig log written in the rig-log format.

The run: the active joints track multisine joint references through a joint PD
(u = K_p (q_ref − q) − K_d q̇, clipped), held over each period (zero-order hold) while
the plant (ABA + RK4 with viscous + smoothed Coulomb friction on every joint) moves;
the passive joint swings by reaction.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from pa_osc import Robot, RobotConfig
from pa_osc.config.robot_params import LinkParams
from pa_osc.simulation import CHANNELS, Friction, Plant


def random_chain(
    n: int, rng: np.random.Generator, *, torque_limit: float = 5.0, off_axis: bool = False
) -> RobotConfig:
    """N links with random lengths, masses, COMs and inertias; the COMs on the link, or
    with ``off_axis`` at x in [−0.3 L, 1.2 L] and y in [−0.3 L, 0.3 L]."""
    links = []
    for _ in range(n):
        length = rng.uniform(0.1, 0.5)
        mass = rng.uniform(0.05, 1.0)
        com = rng.uniform(-0.3, 1.2) if off_axis else rng.uniform(0.1, 0.9)
        links.append(
            LinkParams(
                mass=mass,
                length=length,
                com=com * length,
                inertia=mass * length**2 * rng.uniform(0.02, 0.15),
                com_y=rng.uniform(-0.3, 0.3) * length if off_axis else 0.0,
            )
        )
    return RobotConfig(
        name=f"chain{n}", convention="standard", links=tuple(links), torque_limits=torque_limit
    )


def random_friction(n: int, rng: np.random.Generator, smoothing: float = 0.02) -> Friction:
    """Viscous and Coulomb friction of a few mN·m on every joint."""
    return Friction(
        viscous=rng.uniform(5e-4, 3e-3, n), coulomb=rng.uniform(2e-3, 8e-3, n), smoothing=smoothing
    )


def excite(
    robot: Robot,
    friction: Friction,
    *,
    duration: float = 10.0,
    dt: float = 0.002,
    amplitude: float = 1.0,
    frequencies: tuple[float, ...] = (0.3, 0.7, 1.3),
    gains: tuple[float, float] = (0.6, 0.03),
    torque_limit: float = 0.3,
    seed: int = 0,
    counts_per_turn: int = 0,
    encoder_latency: float = 0.0,
    command_latency: float = 0.0,
    physics_dt: float = 0.0005,
) -> dict[str, np.ndarray]:
    """An excited run: ``t`` (T,), ``q`` (T, N) as logged, ``q_true``, ``dq`` and ``u``
    (T, N−1), commanded at t_k and applied from t_k + ``command_latency``.

    Args:
        amplitude: joint reference amplitude [rad] of each active joint.
        frequencies: the multisine's frequencies [Hz] (random phases, seeded).
        gains: the joint PD gains K_p [N·m/rad], K_d [N·m·s/rad].
        torque_limit: |u| clip [N·m].
        counts_per_turn: quantize the logged angles as the encoders do (0: exact).
        encoder_latency: age [s] of the logged angle (the twin's SPI read).
        command_latency: delay [s] from a command to its torque (CAN + current loop).
        physics_dt: the plant's RK4 step [s]; the latencies are rounded to it.
    """
    rng = np.random.default_rng(seed)
    n = robot.n
    plant = Plant(robot, friction)
    steps = round(duration / dt)
    fine = round(dt / physics_dt)
    lag_q, lag_u = round(encoder_latency / physics_dt), round(command_latency / physics_dt)
    t = np.arange(steps) * dt
    phases = rng.uniform(0, 2 * np.pi, (n - 1, len(frequencies)))
    weights = rng.uniform(0.5, 1.0, (n - 1, len(frequencies)))
    weights /= weights.sum(axis=1, keepdims=True)
    q, dq = np.zeros(n), np.zeros(n)
    history = [q.copy()] * (lag_q + 1)
    Q, QT, DQ = np.zeros((steps, n)), np.zeros((steps, n)), np.zeros((steps, n))
    U = np.zeros((steps, n - 1))
    kp, kd = gains
    applied = np.zeros(n - 1)
    for k in range(steps):
        arg = 2 * np.pi * np.outer(np.ones(n - 1), frequencies) * t[k] + phases
        ref = amplitude * np.sum(weights * np.sin(arg), axis=1)
        seen = history[-1 - lag_q]
        if counts_per_turn:
            step = 2 * np.pi / counts_per_turn
            seen = np.floor(seen / step) * step
        u = np.clip(kp * (ref - seen[1:]) - kd * dq[1:], -torque_limit, torque_limit)
        Q[k], QT[k], DQ[k], U[k] = seen, q, dq, u
        for i in range(fine):
            if i == lag_u:
                applied = u
            q, dq = plant.step(q, dq, applied, physics_dt)
            history = [*history[-lag_q:], q.copy()] if lag_q else [q.copy()]
    return {"t": t, "q": Q, "q_true": QT, "dq": DQ, "u": U}


def write_rig_log(
    path: Path,
    robot: Robot,
    run: dict[str, np.ndarray],
    *,
    torque_constant: float = 0.0251,
    q: np.ndarray | None = None,
    meta: dict[str, Any] | None = None,
) -> Path:
    """Write ``run`` as a rig log (the channels of pa_osc.simulation.rollout, the rig's
    extras, the metadata of pa_osc.hardware.rig_log), currents = u / k_t."""
    t, u = run["t"], run["u"]
    steps, n = run["q"].shape
    arrays: dict[str, np.ndarray] = {}
    for name in CHANNELS:
        arrays[name] = np.zeros(steps)
    arrays.update(
        t=t,
        q=run["q"] if q is None else q,
        dq=run["dq"],
        u=u,
        tau_osc=np.zeros((steps, n)),
        x=np.zeros((steps, 2)),
        x_des=np.zeros((steps, 2)),
        qp_iters=np.zeros(steps, dtype=np.int32),
        qp_status=np.zeros(steps, dtype=np.int32),
        saturated=np.zeros((steps, n - 1), dtype=bool),
    )
    current = u / torque_constant
    arrays["extra/current_cmd"] = current
    arrays["extra/current_meas"] = np.round(current, 1)
    arrays["extra/counts"] = np.zeros((steps, n))
    info = {
        "format": "pa_osc.rollout",
        "version": 1,
        "source": "rig",
        "robot_urdf": robot.urdf,
        "ee_frame": robot.ee_frame,
        "dt": float(t[1] - t[0]),
        "dry_run": False,
        **(meta or {}),
    }
    arrays["meta"] = np.array(json.dumps(info))
    np.savez_compressed(path, **arrays)  # type: ignore[arg-type]
    return path
