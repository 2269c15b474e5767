"""The rig log: a :class:`pa_osc.simulation.Rollout` with the rig's extras and metadata.

Channels as a simulation's, plus ``extra/counts`` (raw encoder counts),
``extra/current_cmd`` and ``extra/current_meas`` [A], ``extra/erpm``,
``extra/encoder_age`` [s], the real times of what happened: ``extra/sample_t`` [s] (the
run time at which each joint's encoder sample was taken, (N,)) and ``extra/send_t`` [s]
(the run time right after the step's SET_CURRENT frames went out; NaN in a dry run), and
with an emulated rig ``extra/q_true`` [rad]. ``t`` is the time the step woke, so with
jitter ``q`` belongs to ``sample_t``, not to ``t``. Logs written before these two
channels existed are read without them (:mod:`pa_osc.identification.logs` then falls
back to ``t``). The metadata
(:func:`log_meta`) holds what a replay needs (``source: "rig"``, the URDF text,
``ee_frame``) and what the run was: target, gains, the fault that stopped it with its
evidence, the motors the final zero current could not reach, and the loop's timing.

:func:`check_log_path` refuses a log path that cannot be written before anything is
opened; :func:`save_log` saves at the end and, if that still fails (disk full, the
directory gone), saves to a fallback file in the temporary directory instead.
"""

from __future__ import annotations

import math
import os
import tempfile
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pa_osc.config.rig import RigConfig
from pa_osc.errors import OutputError
from pa_osc.hardware.errors import RigError, RigFault
from pa_osc.hardware.timing import TimingReport

__all__ = [
    "MAX_LOG_BYTES",
    "bytes_per_step",
    "check_log_path",
    "extra_shapes",
    "log_meta",
    "log_row",
    "save_log",
]

MAX_LOG_BYTES = 2**30
"""The most memory a run's log may take (1 GiB: over 2 h of a PA² rig at 500 Hz)."""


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
        "sample_t": (n,),
        "send_t": (),
    }
    if truth:
        shapes["q_true"] = (n,)
    return shapes


def log_row(
    t: float,
    q: Any,
    dq: Any,
    step: Any,
    counts: Any,
    ages: Any,
    currents: Any,
    states: Sequence[Any],
    dry_run: bool,
) -> dict[str, Any]:
    """One log row (``step_time``, ``sample_t``, ``send_t`` and ``q_true`` are the
    caller's to add).

    Args:
        t: run time [s]; ``q`` [rad], ``dq`` [rad/s] the joint state the loop used.
        step: the controller's :class:`~pa_osc.core.controller.ControlStep`.
        counts: raw encoder counts; ``ages`` the sample ages [s].
        currents: the motor currents [A] computed (not sent in a dry run).
        states: each motor's :class:`~pa_osc.hardware.transport.MotorState`.
        dry_run: nothing was sent, so the commanded currents are logged as zero.
    """
    return {
        "t": t,
        "q": q,
        "dq": dq,
        "u": step.u,
        "tau_osc": step.tau_osc,
        "x": step.x,
        "x_des": step.x_des,
        "err": step.err,
        "p1": step.p1,
        "sigma_min": step.sigma_min,
        "qp_iters": step.qp.iterations,
        "qp_status": step.qp.status_code,
        "saturated": step.qp.saturated,
        "counts": counts,
        "current_cmd": np.zeros(len(currents)) if dry_run else currents,
        "current_meas": [s.status.current if s.status else np.nan for s in states],
        "erpm": [s.status.erpm if s.status else np.nan for s in states],
        "encoder_age": float(np.max(ages)),
    }


def bytes_per_step(n: int, *, truth: bool) -> int:
    """Memory one logged step takes for an N-joint arm, in bytes."""
    floats = 1 + n + n + (n - 1) + n + 2 + 2 + 1 + 1 + 1 + 1  # the channels; ints below
    floats += sum(math.prod(shape) for shape in extra_shapes(n, truth=truth).values())
    return 8 * floats + 2 * 4 + (n - 1)


def _probe(directory: Path) -> str | None:
    """Why no file can be created in ``directory`` (tried for real), or None."""
    try:
        fd, name = tempfile.mkstemp(prefix=".pa-osc-probe-", dir=directory)
    except OSError as exc:
        return exc.strerror or str(exc)
    os.close(fd)
    os.unlink(name)
    return None


def check_log_path(path: str | os.PathLike[str], *, what: str = "--log") -> Path:
    """Refuse a log path that cannot be written, before anything is opened.

    The path must not be a directory, and the nearest existing folder above it must be a
    directory in which a file can be created (tried, so a read-only file system or a
    missing permission shows here and not after the run).

    Args:
        path: the log file (``.npz``).
        what: how the caller names the path in the message.

    Raises:
        RigError: naming the path, the cause and the fix.
    """
    path = Path(path)
    if path.is_dir():
        raise RigError(
            f"{what} {path} is a directory; give a file name, e.g. {path / 'rig-run.npz'}"
        )
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise RigError(f"{what} {path}: {parent} is a file, not a folder; choose another path")
    why = _probe(parent)
    if why is not None:
        raise RigError(
            f"{what} {path}: cannot create files in {parent} ({why}); choose a writable folder"
        )
    return path


def save_log(
    rollout: Any, path: Path, *, fallback_dir: str | None = None
) -> tuple[Path | None, str]:
    """Save the log to ``path``, or, if that fails, to a fallback file.

    Args:
        rollout: the log.
        path: where it should go.
        fallback_dir: the fallback's folder (default the system's temporary directory).

    Returns:
        ``(where it was saved or None, a note saying what went wrong, or "")``.
    """
    try:
        return rollout.save(path), ""
    except (OSError, OutputError) as exc:
        first = _reason(exc)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    folder = Path(fallback_dir or tempfile.gettempdir())
    fallback = folder / f"pa-osc-rig-{stamp}-{os.getpid()}.npz"
    try:
        saved = rollout.save(fallback)
    except (OSError, OutputError) as exc:
        return None, (
            f"the log could not be saved to {path} ({first}) nor to {fallback} ({_reason(exc)})"
        )
    return saved, f"the log could not be saved to {path} ({first}); saved it to {saved} instead"


def _reason(exc: BaseException) -> str:
    """The operating system's word for a failed write (``Rollout.save`` wraps it)."""
    cause = exc.__cause__ if isinstance(exc, OutputError) else exc
    if isinstance(cause, OSError) and cause.strerror:
        return cause.strerror
    return str(exc)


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
