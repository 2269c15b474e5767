"""Rig logs as identification data: angles, motor currents → joint torques, the truth.

A rig log is read as the plain ``.npz`` file it is (the format of
:mod:`pa_osc.simulation.rollout`, the channels of :mod:`pa_osc.hardware.rig_log`): ``t``,
``q``, ``extra/current_cmd`` and ``extra/current_meas`` [A] and the ``meta`` JSON with
the arm's URDF. Motor current I becomes joint torque ``direction · reduction · k_t · I``
(the rig config's motors, the inverse of what the runner commands).

Timing. A log that carries the real times (``extra/sample_t``, ``extra/send_t``: every
log of the current rig) is first put on a uniform grid (:func:`uniform`): the angles
interpolated from the times they were sampled, the torque the zero-order hold of each
command from its send time + ``delay`` (the command latency) averaged as the second
difference sees it; jitter in the loop then moves nothing in time. An older log without
them: the command of row k is held from ``t_k + delay`` to ``t_{k+1} + delay`` (``delay``
the latency from the angle sample to the torque, 0 by default) and the torque at the
sample times is the held signal's linear interpolation between the middles of its steps.
Either way the torque then passes the angles' zero-phase filter (:mod:`.filtering`), as
does the Coulomb column.
"""

from __future__ import annotations

import json
import math
import zipfile
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from pa_osc.config.rig_specs import MotorSpec
from pa_osc.config.robot_params import LinkParams
from pa_osc.errors import ConfigError, RolloutError
from pa_osc.identification.filtering import differentiate, lowpass, wide_velocity
from pa_osc.identification.physical import link_parameters
from pa_osc.identification.regressor import coulomb_sign

__all__ = [
    "CURRENTS",
    "MIN_DURATION",
    "RigLog",
    "Samples",
    "check_robot",
    "default_delay",
    "joint_torques",
    "log_problems",
    "read_rig_log",
    "samples",
    "stack",
    "truth_lengths",
    "truth_parameters",
    "uniform",
]

CURRENTS = ("cmd", "meas")
"""``cmd``: the commanded currents (``extra/current_cmd``, clipped, 1 mA resolution);
``meas``: the VESCs' reported ones (``extra/current_meas``, 0.1 A resolution)."""


MIN_DURATION = 10.0
"""Shortest log (all logs together) ``rig identify`` fits without ``--force``, in [s]:
three periods of ``rig excite``'s default 3 s excitation, plus the filter's edges."""


@dataclass(frozen=True)
class RigLog:
    """The parts of a rig log identification reads.

    Attributes:
        path: the file.
        t: times [s], (T,); ``q`` joint angles [rad], (T, N).
        current: motor currents [A] of joints 2..N, (T, N−1).
        meta: the log's metadata.
        sample_t: the time each joint's angle was sampled [s], (T, N), or None (a log
            written before the rig logged it: the angles are then taken at ``t``).
        send_t: the time each row's currents were sent [s], (T,), or None.
    """

    path: Path
    t: np.ndarray
    q: np.ndarray
    current: np.ndarray
    meta: Mapping[str, Any]
    sample_t: np.ndarray | None = None
    send_t: np.ndarray | None = None

    @property
    def timed(self) -> bool:
        """Whether the log carries the real sample and send times."""
        return self.sample_t is not None and self.send_t is not None


@dataclass(frozen=True)
class Samples:
    """States and torques for the regression: (T, N) each, τ zero on the passive joint.

    ``sign`` holds the Coulomb columns' values: the low-passed tanh(q̇ / v_s) of a
    wide-band velocity (see :mod:`.filtering`, parallel filtering).
    """

    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray
    sign: np.ndarray


def _not_a_log(path: Path, why: str) -> RolloutError:
    return RolloutError(
        f"{path}: {why}; give a log written by `pa-osc rig run --log` or `pa-osc rig excite`"
    )


def read_rig_log(path: str | Path, current: str = "cmd") -> RigLog:
    """Read a rig log's angles, currents and metadata (rows up to the first non-finite).

    Args:
        path: the ``.npz`` log.
        current: which currents, one of :data:`CURRENTS`.

    Raises:
        RolloutError: the file is missing, not an ``.npz`` rig log, or holds no
            commanded torque (a dry run).
    """
    path = Path(path)
    if current not in CURRENTS:
        raise ConfigError(f"current must be one of {', '.join(CURRENTS)}, got {current!r}")
    if not path.is_file():
        raise _not_a_log(path, "no such file" if not path.exists() else "not a file")
    try:
        with np.load(path, allow_pickle=False) as data:
            files = set(data.files)
            if "meta" not in files:
                raise _not_a_log(path, "no 'meta' entry, not a pa_osc log")
            meta = json.loads(str(data["meta"][()]))
            key = f"extra/current_{current}"
            missing = [k for k in ("t", "q", key) if k not in files]
            if missing:
                raise _not_a_log(path, f"no {', '.join(missing)} channel, not a rig log")
            t, q, amps = (np.asarray(data[k], dtype=float) for k in ("t", "q", key))
            sample_t = send_t = None
            if {"extra/sample_t", "extra/send_t"} <= files:
                sample_t = np.asarray(data["extra/sample_t"], dtype=float)
                send_t = np.asarray(data["extra/send_t"], dtype=float)
    except RolloutError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        raise _not_a_log(path, f"cannot read it as an .npz archive ({type(exc).__name__})") from exc
    if not isinstance(meta, dict) or meta.get("source") != "rig":
        raise _not_a_log(path, "its metadata does not say source: rig")
    if meta.get("dry_run"):
        raise _not_a_log(path, "a dry run (nothing was commanded, so no torque to fit)")
    if q.ndim != 2 or t.shape != (q.shape[0],) or amps.shape != (q.shape[0], q.shape[1] - 1):
        raise _not_a_log(path, f"channels of inconsistent shapes t {t.shape}, q {q.shape}")
    bad = ~(np.isfinite(q).all(axis=1) & np.isfinite(amps).all(axis=1) & np.isfinite(t))
    if sample_t is not None and send_t is not None:
        if sample_t.shape != q.shape or send_t.shape != t.shape:
            raise _not_a_log(path, f"sample_t {sample_t.shape} or send_t {send_t.shape} "
                             f"not of the shapes of q {q.shape} and t {t.shape}")  # fmt: skip
        bad |= ~(np.isfinite(sample_t).all(axis=1) & np.isfinite(send_t))
    rows = int(np.argmax(bad)) if bad.any() else t.size
    cut = slice(0, rows)
    return RigLog(
        path,
        t[cut],
        q[cut],
        amps[cut],
        meta,
        None if sample_t is None else sample_t[cut],
        None if send_t is None else send_t[cut],
    )


def log_problems(logs: Sequence[RigLog], min_duration: float = MIN_DURATION) -> list[str]:
    """Why these logs cannot be trusted for identification (empty when they can).

    Each entry names the cause and the fix: a run that a fault or a signal stopped, a
    journal recovered after a crash (the motion and the torque may have been cut anywhere),
    a log (all logs together) shorter than ``min_duration`` seconds.
    """
    problems = []
    for log in logs:
        fault = log.meta.get("fault")
        if isinstance(fault, Mapping):
            kind = fault.get("kind", "fault")
            at = fault.get("t")
            when = f" at t = {float(at):.3g} s" if isinstance(at, (int, float)) else ""
            what = "a signal" if kind == "signal" else f"a {kind} fault"
            problems.append(
                f"{log.path}: the run was stopped by {what}{when} ({fault.get('message', '')!s}"
                "), so its end is not the excitation that was planned; record it again to the "
                "end with `pa-osc rig excite`"
            )
        if log.meta.get("complete") is False:
            problems.append(
                f"{log.path}: a log recovered from a crashed run's journal (incomplete); "
                "record it again with `pa-osc rig excite`"
            )
    duration = sum(float(log.t[-1] - log.t[0]) if log.t.size > 1 else 0.0 for log in logs)
    if duration < min_duration:
        problems.append(
            f"the logs last {duration:.3g} s, too short to identify (at least "
            f"{min_duration:g} s); record a longer excitation: `pa-osc rig excite RIG.yaml "
            "--duration 30`"
        )
    return problems


def check_robot(log: RigLog, model: pin.Model, rig: str) -> None:
    """Refuse a log recorded on an arm with other kinematics than ``model``'s.

    Raises:
        ConfigError: naming both arms' joint counts and link lengths.
    """
    try:
        logged = pin.buildModelFromXML(str(log.meta.get("robot_urdf", "")))
    except Exception as exc:  # Pinocchio raises RuntimeError, ValueError, ...
        raise _not_a_log(log.path, "its metadata holds no readable robot_urdf") from exc
    mine, theirs = _geometry(model), _geometry(logged)
    if mine.shape != theirs.shape or not np.allclose(mine, theirs, atol=1e-9):
        raise ConfigError(
            f"{log.path} was recorded on another arm ({logged.nv} joints, joint placements "
            f"{np.round(theirs, 4).tolist()}) than the robot of {rig} ({model.nv} joints, "
            f"{np.round(mine, 4).tolist()}); give the rig config the log was recorded with"
        )


def _geometry(model: pin.Model) -> np.ndarray:
    rows = []
    for j in range(1, model.njoints):
        placement = model.jointPlacements[j]
        rows.append(np.concatenate([placement.translation, placement.rotation.reshape(-1)]))
    return np.array(rows)


def default_delay(emulator: Any, emulated: bool, timed: bool) -> float:
    """The default ``delay`` of :func:`samples` from a rig config's ``emulator`` [s].

    Without the real times (``timed`` False) the encoder + command latency, from an
    angle's row time to its torque: 0.7 ms on the PA² rig; with them only the command
    latency, from the send time to the torque (0.2 ms). For the emulated twin each is
    rounded up to its physics step (a command takes effect at the start of a step, an
    encoder sample is stamped at one): 1.0 ms and 0.5 ms.
    """
    latencies = [emulator.command_latency]
    if not timed:
        latencies.insert(0, emulator.encoder_latency)
    if not emulated:
        return float(sum(latencies))
    step = emulator.physics_dt
    return float(sum(math.ceil(v / step - 1e-9) * step for v in latencies))


def joint_torques(current: np.ndarray, motors: Sequence[MotorSpec]) -> np.ndarray:
    """Joint torques [N·m], (T, N), zero on the passive joint, from currents (T, N−1) [A]."""
    gains = np.array([m.direction * m.reduction * m.torque_constant for m in motors])
    current = np.asarray(current, dtype=float)
    return np.hstack([np.zeros((current.shape[0], 1)), current * gains])


def samples(
    log: RigLog,
    motors: Sequence[MotorSpec],
    *,
    cutoff: float,
    smoothing: float,
    delay: float = 0.0,
) -> Samples:
    """The filtered states and aligned torques of one log (see the module docstring).

    Args:
        log: the log.
        motors: the rig's motors, joints 2..N.
        cutoff: the zero-phase low-pass cutoff in [Hz].
        smoothing: v_s in [rad/s] of the Coulomb model tanh(q̇ / v_s) (0: sign).
        delay: latency in [s] from an angle sample to its torque.
    """
    held = joint_torques(log.current, motors)
    if log.timed:
        t, q, at_samples = uniform(log, held, delay)
    else:
        t, q = log.t, log.q
        steps = np.diff(log.t)
        middles = log.t + delay + np.append(steps, steps[-1] if steps.size else 0.0) / 2
        at_samples = np.column_stack(
            [np.interp(log.t, middles, held[:, j]) for j in range(held.shape[1])]
        )
    motion = differentiate(t, q, cutoff)
    tau = lowpass(t, at_samples, cutoff)[motion.keep]
    tau[:, 0] = 0.0
    sign = coulomb_sign(wide_velocity(t, q, cutoff), smoothing)
    sign = lowpass(t, sign, cutoff)[motion.keep]
    return Samples(motion.q, motion.dq, motion.ddq, tau, sign)


def uniform(
    log: RigLog, held: np.ndarray, delay: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A timed log on a uniform grid: ``(t, q, τ)`` with t spaced by the median step.

    The angles are linearly interpolated from the times they were sampled
    (``sample_t``, per joint; a sample read twice counts once), so a late or skipped
    period moves no angle in time. The torque is the zero-order hold of each row's
    command from ``send_t + delay`` to the next row's, averaged over the triangle of
    half-width Δt around each grid time: exactly what the three-point second difference
    of a double integrator under that torque sees (see :mod:`.filtering`).

    Args:
        log: a log with :attr:`RigLog.timed`.
        held: the joint torques [N·m] of each row's command, (T, N).
        delay: the latency [s] from a command's send time to its torque.
    """
    if log.sample_t is None or log.send_t is None:
        raise ConfigError(f"{log.path}: no sample_t and send_t channels to put on a grid")
    dt = float(np.median(np.diff(log.t)))
    first = max(float(np.max(log.sample_t[0])), float(log.send_t[0] + delay) + dt)
    last = float(np.min(log.sample_t[-1])) - dt
    if not (np.isfinite(dt) and dt > 0 and last > first):
        raise ConfigError(
            f"{log.path}: its sample times span no time (from {first:g} to {last:g} s); "
            "record the log again"
        )
    grid = first + dt * np.arange(int((last - first) / dt) + 1)
    q = np.empty((grid.size, log.q.shape[1]))
    for j in range(log.q.shape[1]):
        stamps = log.sample_t[:, j]
        fresh = np.concatenate([[True], stamps[1:] > np.maximum.accumulate(stamps)[:-1]])
        q[:, j] = np.interp(grid, stamps[fresh], log.q[fresh, j])
    starts = log.send_t + delay
    order = np.concatenate([[True], starts[1:] > np.maximum.accumulate(starts)[:-1]])
    starts, held = starts[order], held[order]
    tau = (_hold_integral2(starts, held, grid + dt) - 2 * _hold_integral2(starts, held, grid)
           + _hold_integral2(starts, held, grid - dt)) / dt**2  # fmt: skip
    return grid, q, tau


def _hold_integral2(starts: np.ndarray, held: np.ndarray, at: np.ndarray) -> np.ndarray:
    """G(at) = ∫∫ u of the zero-order hold u = held[k] on [starts[k], starts[k+1]) (and
    held[-1] after the last start), from starts[0]; (len(at), N)."""
    spans = np.diff(starts)[:, None]
    first = np.concatenate([np.zeros((1, held.shape[1])), np.cumsum(held[:-1] * spans, axis=0)])
    second = np.concatenate(
        [
            np.zeros((1, held.shape[1])),
            np.cumsum(first[:-1] * spans + held[:-1] * spans**2 / 2, axis=0),
        ]
    )
    k = np.clip(np.searchsorted(starts, at, side="right") - 1, 0, starts.size - 1)
    s = (at - starts[k])[:, None]
    return np.asarray(second[k] + first[k] * s + held[k] * s**2 / 2)


def stack(parts: Sequence[Samples]) -> Samples:
    """The samples of several logs, one after the other."""
    names = ("q", "dq", "ddq", "tau", "sign")
    return Samples(*(np.vstack([getattr(p, k) for p in parts]) for k in names))


def truth_parameters(meta: Mapping[str, Any], lengths: Sequence[float]) -> np.ndarray | None:
    """The true full parameters θ (12 N) an emulated twin's log records, or None.

    Read from ``meta["twin"]`` (:meth:`pa_osc.hardware.emulator.RigTwin.truth_meta`):
    ``links`` (each link's mass [kg], COM [m] (``com``, ``com_y``), inertia about the COM
    [kg·m²] and the plant's own ``length`` [m]; logs without it take the given ``lengths``), and
    ``friction`` (``viscous``, ``coulomb`` per joint). θ itself (per link, about its own
    joint) does not depend on the lengths; its base combinations do (Izz_1 + l_1² (m_2 +
    m_3), ...), and they are formed with the model's, which the fit takes as known: when
    the plant's lengths differ (:func:`truth_lengths`; ``rig identify`` notes it), the
    inertial errors vs truth include that difference.
    """
    twin = meta.get("twin")
    if not isinstance(twin, Mapping) or not isinstance(twin.get("links"), list):
        return None
    links = twin["links"]
    if len(links) != len(lengths):
        return None
    true_links = [
        LinkParams(
            mass=lk["mass"],
            length=float(lk.get("length", length)),
            com=lk["com"],
            inertia=lk["inertia"],
            com_y=lk.get("com_y", 0.0),
        )
        for lk, length in zip(links, lengths, strict=True)
    ]
    friction = twin.get("friction") or {}
    n = len(lengths)
    viscous = np.asarray(friction.get("viscous", np.zeros(n)), dtype=float)
    coulomb = np.asarray(friction.get("coulomb", np.zeros(n)), dtype=float)
    return np.concatenate([link_parameters(true_links), viscous, coulomb])


def truth_lengths(meta: Mapping[str, Any]) -> list[float] | None:
    """The twin's true link lengths [m] (``meta["twin"]["links"][i]["length"]``), or None
    when the log records none (not a twin's, or an older log)."""
    twin = meta.get("twin")
    links = twin.get("links") if isinstance(twin, Mapping) else None
    if not isinstance(links, list) or not all("length" in lk for lk in links):
        return None
    return [float(lk["length"]) for lk in links]
