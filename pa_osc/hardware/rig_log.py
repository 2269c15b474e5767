"""The rig log: a :class:`pa_osc.simulation.Rollout` with the rig's extras and metadata.

Channels as a simulation's, plus ``extra/counts`` (raw encoder counts),
``extra/current_cmd`` and ``extra/current_meas`` [A], ``extra/erpm``,
``extra/encoder_age`` [s], and with an emulated rig ``extra/q_true`` [rad]. The metadata
(:func:`log_meta`) holds what a replay needs (``source: "rig"``, the URDF text,
``ee_frame``) and what the run was: target, gains, the fault that stopped it with its
evidence, the motors the final zero current could not reach, and the loop's timing.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from pa_osc.config.rig import RigConfig
from pa_osc.hardware.errors import RigFault
from pa_osc.hardware.timing import TimingReport

__all__ = ["extra_shapes", "log_meta"]


def extra_shapes(n: int, *, truth: bool) -> dict[str, tuple[int, ...]]:
    """The per-step shapes of the rig's extra channels for an N-joint arm.

    Args:
        n: number of joints N.
        truth: the emulated rig's true angles are logged (``q_true``).
    """
    shapes: dict[str, tuple[int, ...]] = {
        "counts": (n,),
        "current_cmd": (n - 1,),
        "current_meas": (n - 1,),
        "erpm": (n - 1,),
        "encoder_age": (),
    }
    if truth:
        shapes["q_true"] = (n,)
    return shapes


def log_meta(
    config: RigConfig,
    target: Sequence[float],
    *,
    dry_run: bool,
    fault: RigFault | None,
    zero_failures: Sequence[str] = (),
    timing: TimingReport | None = None,
    meta: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The metadata of a rig log (JSON-ready).

    Args:
        config: the rig config that ran.
        target: the end-effector set-point (x, y) in [m].
        dry_run: nothing but the final zero current was sent.
        fault: what stopped the run, or None for a clean end.
        zero_failures: motors the final zero current could not reach.
        timing: the loop's timing, when the run got that far.
        meta: extra entries from the caller (they win over the ones here).
    """
    robot = config.robot
    lower, upper = config.torque_limits()
    return {
        "source": "rig",
        "robot_urdf": robot.urdf,
        "ee_frame": robot.ee_frame,
        "scenario": f"rig:{robot.name}",
        "dt": config.period,
        "torque_limits": [lower.tolist(), upper.tolist()],
        "rig_config": config.source,
        "target": [float(v) for v in target],
        "kp": list(config.controller.kp),
        "kd": list(config.controller.kd),
        "qp_mode": config.controller.qp_mode,
        "r": config.controller.r,
        "dry_run": dry_run,
        "can_ids": [m.can_id for m in config.motors],
        "fault": None if fault is None else fault.as_dict(),
        "zero_failures": list(zero_failures),
        "timing": timing.as_dict() if timing is not None else None,
        **(meta or {}),
    }
